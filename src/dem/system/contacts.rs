//! Contact evaluation inside the pair pass: the contacts of intact bonded
//! pairs from the bond's kinematics ([`BondedContacts`], a [`BondSink`]),
//! and the other listed pairs in blocks ([`eval_contacts`]), four at a time
//! through `ContactLaw::evaluate4` where they can, each exactly as alone.

use super::Slot;
use super::bonds::BondSink;
use super::chunks::NO_PAIR;
use super::kinematics::{copy_lane, sphere_pair, sphere_pair_d, sphere_pair4_d};
use super::pairs::{Acc, ContactSlices, PairCtx};
use crate::dem::laws::{BondLaw, ContactLaw, PairForce, PairKinematics, PairKinematics4};
use nalgebra::Vector3;

/// The contacts of intact bonded pairs, evaluated in the bond pass with the
/// bond's kinematics (the same bits the contact pass would compute): the
/// pairs to evaluate (in range, or live) are staged lane by lane and go
/// through [`ContactLaw::evaluate4`] four at a time, the rest (fewer than
/// four at the end) one by one.
pub(super) struct BondedContacts<'c, 'a, 'f, C: ContactLaw, B> {
    pub(super) ctx: &'c PairCtx<'c, C, B>,
    pub(super) c: &'c mut ContactSlices<'a, C::State>,
    pub(super) acc: &'c mut Acc<'f>,
    pub(super) pend: PairKinematics4,
    /// Local pair indices of the staged lanes (increasing).
    pub(super) pend_p: [usize; 4],
    pub(super) pend_ij: [(usize, usize); 4],
    pub(super) pend_far: [bool; 4],
    pub(super) n: usize,
}

impl<C: ContactLaw, B> BondedContacts<'_, '_, '_, C, B> {
    /// Listed pair `pair` (global), separation `d`: its local index and
    /// whether it is out of range, or None when there is nothing to do (not
    /// listed; out of range and not live, as in [`eval_contacts`]).
    #[inline(always)]
    fn select(&self, pair: u32, r1: f64, r2: f64, d: &Vector3<f64>) -> Option<(usize, bool)> {
        if pair == NO_PAIR {
            return None;
        }
        let p = pair as usize - self.c.base;
        let cut = r1 + r2 + self.ctx.cl.range(r1, r2);
        let far = d.norm_squared() >= cut * cut;
        (!far || self.c.live[p]).then_some((p, far))
    }

    /// Evaluate four pairs with kinematics `k4` (local indices `q` increasing).
    #[inline(always)]
    fn eval4(
        ctx: &PairCtx<'_, C, B>,
        c: &mut ContactSlices<'_, C::State>,
        acc: &mut Acc<'_>,
        k4: &PairKinematics4,
        q: [usize; 4],
        ij: [(usize, usize); 4],
        far: [bool; 4],
    ) {
        let (st, bx, dt) = (ctx.st, ctx.bx, ctx.dt);
        let kin = |l: usize| sphere_pair(st, bx, ctx.flow, ij[l].0, ij[l].1, dt);
        let [s0, s1, s2, s3] = four_mut(c.states, q);
        let o4 = ctx.cl.evaluate4([s0, s1, s2, s3], k4, kin);
        store4(c.out, c.live, acc, q, ij, far, k4, &o4);
    }
}

impl<C: ContactLaw, B> BondSink for BondedContacts<'_, '_, '_, C, B> {
    #[inline(always)]
    fn quad(
        &mut self,
        k4: &PairKinematics4,
        ij: [(usize, usize); 4],
        d: [&Vector3<f64>; 4],
        pair: [u32; 4],
    ) {
        // explicit lanes: `array::map` is not always inlined
        let sel = |l: usize| self.select(pair[l], k4.r1.0[l], k4.r2.0[l], d[l]);
        let sel = [sel(0), sel(1), sel(2), sel(3)];
        if self.n == 0 {
            if let [Some(a), Some(b), Some(c), Some(e)] = sel {
                // all four: straight from the bond's lanes
                Self::eval4(
                    self.ctx,
                    self.c,
                    self.acc,
                    k4,
                    [a.0, b.0, c.0, e.0],
                    ij,
                    [a.1, b.1, c.1, e.1],
                );
                return;
            }
        }
        for (l, s) in sel.into_iter().enumerate() {
            if let Some((p, far)) = s {
                let n = self.n;
                copy_lane(&mut self.pend, n, k4, l);
                self.pend_p[n] = p;
                self.pend_ij[n] = ij[l];
                self.pend_far[n] = far;
                self.n = n + 1;
                if self.n == 4 {
                    Self::eval4(
                        self.ctx,
                        self.c,
                        self.acc,
                        &self.pend,
                        self.pend_p,
                        self.pend_ij,
                        self.pend_far,
                    );
                    self.n = 0;
                }
            }
        }
    }

    #[inline(always)]
    fn one(&mut self, k: &PairKinematics, i: usize, j: usize, pair: u32) {
        let st = self.ctx.st;
        let d = self.ctx.bx.delta_wrapped(&st.position[i], &st.position[j]);
        if let Some((p, far)) = self.select(pair, k.r1, k.r2, &d) {
            contact_one_k(self.ctx.cl, self.c, self.acc, p, (i, j), k, far);
        }
    }

    #[inline(always)]
    fn finish(&mut self) {
        let (st, bx, dt) = (self.ctx.st, self.ctx.bx, self.ctx.dt);
        for l in 0..self.n {
            let (i, j) = self.pend_ij[l];
            let k = sphere_pair(st, bx, self.ctx.flow, i, j, dt);
            let (p, far) = (self.pend_p[l], self.pend_far[l]);
            contact_one_k(self.ctx.cl, self.c, self.acc, p, (i, j), &k, far);
        }
        self.n = 0;
    }

    #[inline(always)]
    fn deposit(&mut self, i: usize, j: usize, f: &PairForce) {
        self.acc.deposit(i, j, f);
    }
}

/// The outcomes `o4` of four pairs (local indices `q`, out of range `far`,
/// kinematics `k4`) into their slots.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn store4(
    out: &mut [Slot],
    live: &mut [bool],
    acc: &mut Acc<'_>,
    q: [usize; 4],
    ij: [(usize, usize); 4],
    far: [bool; 4],
    k4: &PairKinematics4,
    o4: &crate::dem::laws::ContactOutcome4,
) {
    let ratio = (-k4.gap).max_f64(0.0) / k4.r1.min(k4.r2);
    for (l, &p) in q.iter().enumerate() {
        let dissipated = o4.dissipated.0[l];
        let slot = Slot {
            force: PairForce {
                force: o4.force.lane(l),
                torque1: o4.torque1.lane(l),
                torque2: o4.torque2.lane(l),
            },
            energy: o4.energy.0[l],
            dissipated,
            overlap_ratio: ratio.0[l],
        };
        acc.contact(ij[l].0, ij[l].1, &slot);
        out[p] = slot;
        live[p] = !far[l] || dissipated != 0.0;
    }
}

/// The listed pairs of a range (body 1 in one chunk) that have no intact bond.
#[inline(always)]
pub(super) fn eval_contacts<C: ContactLaw, B: BondLaw>(
    ctx: &PairCtx<'_, C, B>,
    mut contacts: ContactSlices<'_, C::State>,
    acc: &mut Acc<'_>,
) {
    let (st, bx, dt) = (ctx.st, ctx.bx, ctx.dt);
    let cl = ctx.cl;
    // Contacts in blocks of `BLOCK` pairs: first the cheap range test
    // of the whole block (no branch), keeping the pairs to evaluate; then
    // those four at a time (`ContactLaw::evaluate4`, kinematics in lanes),
    // the rest one by one. Each pair is evaluated exactly as alone.
    const BLOCK: usize = 64;
    let free = contacts.free;
    let base = contacts.base;
    let nf = free.len();
    let mut fb = 0;
    while fb < nf {
        let end = (fb + BLOCK).min(nf);
        let mut keep = [0u8; BLOCK];
        let mut seps = [Vector3::zeros(); BLOCK];
        let mut far_bits: u64 = 0;
        let mut cnt = 0;
        for o in 0..end - fb {
            let p = free[fb + o] as usize - base;
            let (i, j) = contacts.pairs[p];
            let (i, j) = (i as usize, j as usize);
            let (r1, r2) = (st.radius[i], st.radius[j]);
            let cut = r1 + r2 + cl.range(r1, r2);
            let d = bx.delta_wrapped(&st.position[i], &st.position[j]);
            let far = d.norm_squared() >= cut * cut;
            far_bits |= (far as u64) << o;
            seps[o] = d;
            // Out of range and already out last step, with nothing left in
            // the slot: nothing to do (the law saw the separating step, reset
            // its state and booked its last dissipation then).
            keep[cnt] = o as u8;
            cnt += (!far || contacts.live[p]) as usize;
        }
        let lp = |o: usize| free[fb + o] as usize - base;
        let mut quads = keep[..cnt].chunks_exact(4);
        for q in &mut quads {
            let q = [q[0] as usize, q[1] as usize, q[2] as usize, q[3] as usize];
            let ps = [lp(q[0]), lp(q[1]), lp(q[2]), lp(q[3])];
            let pr = |p: usize| {
                let (i, j) = contacts.pairs[p];
                (i as usize, j as usize)
            };
            let ij = [pr(ps[0]), pr(ps[1]), pr(ps[2]), pr(ps[3])];
            let fr = |o: usize| far_bits >> o & 1 != 0;
            let far = [fr(q[0]), fr(q[1]), fr(q[2]), fr(q[3])];
            let k4 = sphere_pair4_d(
                st,
                ctx.flow,
                ij,
                [&seps[q[0]], &seps[q[1]], &seps[q[2]], &seps[q[3]]],
                dt,
            );
            let Some(k4) = k4 else {
                for (l, &o) in q.iter().enumerate() {
                    contact_one(ctx, &mut contacts, acc, ps[l], seps[o], far[l]);
                }
                continue;
            };
            let kin = |l: usize| {
                sphere_pair_d(
                    st,
                    ctx.flow,
                    ij[l].0,
                    ij[l].1,
                    st.position[ij[l].0],
                    seps[q[l]],
                    dt,
                )
            };
            let [s0, s1, s2, s3] = four_mut(contacts.states, ps);
            let o4 = cl.evaluate4([s0, s1, s2, s3], &k4, kin);
            store4(contacts.out, contacts.live, acc, ps, ij, far, &k4, &o4);
        }
        for &o in quads.remainder() {
            let o = o as usize;
            let far = far_bits >> o & 1 != 0;
            contact_one(ctx, &mut contacts, acc, lp(o), seps[o], far);
        }
        fb = end;
    }
}

/// Four distinct items of `s` at strictly increasing indices `q`.
#[inline(always)]
fn four_mut<T>(s: &mut [T], q: [usize; 4]) -> [&mut T; 4] {
    let (a, r) = s[q[0]..].split_first_mut().expect("index");
    let (b, r) = r[q[1] - q[0] - 1..].split_first_mut().expect("index");
    let (c, r) = r[q[2] - q[1] - 1..].split_first_mut().expect("index");
    let d = &mut r[q[3] - q[2] - 1];
    [a, b, c, d]
}

/// Evaluate listed pair `p` (local index; separation `d`, out of range or
/// not) into its slot.
#[inline(always)]
fn contact_one<C: ContactLaw, B: BondLaw>(
    ctx: &PairCtx<'_, C, B>,
    contacts: &mut ContactSlices<'_, C::State>,
    acc: &mut Acc<'_>,
    p: usize,
    d: Vector3<f64>,
    far: bool,
) {
    let st = ctx.st;
    let (i, j) = contacts.pairs[p];
    let (i, j) = (i as usize, j as usize);
    let k = sphere_pair_d(st, ctx.flow, i, j, st.position[i], d, ctx.dt);
    contact_one_k(ctx.cl, contacts, acc, p, (i, j), &k, far);
}

/// Evaluate listed pair `p` (local index) with kinematics `k` into its slot.
#[inline(always)]
fn contact_one_k<C: ContactLaw>(
    cl: &C,
    contacts: &mut ContactSlices<'_, C::State>,
    acc: &mut Acc<'_>,
    p: usize,
    (i, j): (usize, usize),
    k: &PairKinematics,
    far: bool,
) {
    let o = cl.evaluate(&mut contacts.states[p], k);
    let slot = Slot {
        force: o.force,
        energy: o.energy,
        dissipated: o.dissipated,
        overlap_ratio: (-k.gap).max(0.0) / k.r1.min(k.r2),
    };
    acc.contact(i, j, &slot);
    contacts.out[p] = slot;
    contacts.live[p] = !far || o.dissipated != 0.0;
}
