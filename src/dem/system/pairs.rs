//! The pair pass: bonds and listed contact pairs in one parallel region,
//! split recursively by fixed chunks of body-1 particles (`rayon::join`
//! over a fixed tree, so the same sums for any thread count). Each chunk
//! (a leaf) evaluates its bonds with the contacts of their pairs, then the
//! other listed pairs, into their slots, and adds every interaction at once
//! into the bodies that lie in the chunk ([`Acc`]); the loads on a body 2 of
//! another chunk are added by the particle pass from the slots.

use super::bonds::{BondSlices, eval_bonds};
use super::chunks::CHUNK;
use super::contacts::{BondedContacts, eval_contacts};
use super::kinematics::{Flow, zero_kinematics4};
use super::{Slot, System};
use crate::dem::laws::{BondLaw, ContactLaw, PairForce};
use crate::dem::state::ParticleState;
use crate::space::PeriodicBox;
use nalgebra::Vector3;

/// Shared inputs of the pair passes.
pub(super) struct PairCtx<'a, C, B> {
    pub(super) st: &'a ParticleState,
    pub(super) bx: &'a PeriodicBox,
    /// The cell's velocity gradient while it deforms.
    pub(super) flow: Flow<'a>,
    pub(super) bl: &'a B,
    pub(super) cl: &'a C,
    pub(super) dt: f64,
    pub(super) bond_cut: &'a [u32],
    pub(super) pair_cut: &'a [u32],
    pub(super) free_cut: &'a [u32],
}

/// A contiguous range of listed contact pairs with their states and slots.
pub(super) struct ContactSlices<'a, S> {
    /// Global index of the first pair of the range.
    pub(super) base: usize,
    pub(super) pairs: &'a [(u32, u32)],
    pub(super) states: &'a mut [S],
    pub(super) out: &'a mut [Slot],
    pub(super) live: &'a mut [bool],
    /// Global indices of the pairs of the range without an intact bond
    /// (evaluated by the contact pass; the others by the bond pass).
    pub(super) free: &'a [u32],
    /// Index of `free[0]` in `System::free_pairs`.
    pub(super) free_start: usize,
}

impl<'a, S> ContactSlices<'a, S> {
    /// Split before the first pair with body 1 in particle chunk `c`
    /// (`cut`, `free_cut`: `System::pair_cut`, `System::free_cut`).
    pub(super) fn split(self, c: usize, cut: &[u32], free_cut: &[u32]) -> (Self, Self) {
        let k = cut[c] as usize - self.base;
        let (q0, q1) = self.pairs.split_at(k);
        let (s0, s1) = self.states.split_at_mut(k);
        let (o0, o1) = self.out.split_at_mut(k);
        let (l0, l1) = self.live.split_at_mut(k);
        let kf = free_cut[c] as usize - self.free_start;
        let (f0, f1) = self.free.split_at(kf);
        (
            Self {
                base: self.base,
                pairs: q0,
                states: s0,
                out: o0,
                live: l0,
                free: f0,
                free_start: self.free_start,
            },
            Self {
                base: self.base + k,
                pairs: q1,
                states: s1,
                out: o1,
                live: l1,
                free: f1,
                free_start: self.free_start + kf,
            },
        )
    }
}

/// Forces and torques of a range of particles (whole chunks), accumulated
/// by the pair pass: an interaction adds into body 1 (always in the chunk
/// of the pass) and into body 2 when it is in the same chunk (the others
/// from their slots, see [`Csr`](crate::dem::neighbor::Csr)); and the
/// dissipation and largest overlap of the contacts, each booked by its
/// body 1.
pub(super) struct Acc<'a> {
    /// Index of the first particle.
    pub(super) base: usize,
    pub(super) force: &'a mut [Vector3<f64>],
    pub(super) torque: &'a mut [Vector3<f64>],
    pub(super) dissipated: f64,
    pub(super) max_overlap: f64,
}

impl<'a> Acc<'a> {
    /// Split before particle chunk `c`.
    fn split(self, c: usize) -> (Self, Self) {
        let k = c * CHUNK - self.base;
        let (f0, f1) = self.force.split_at_mut(k);
        let (t0, t1) = self.torque.split_at_mut(k);
        (
            Acc {
                base: self.base,
                force: f0,
                torque: t0,
                dissipated: 0.0,
                max_overlap: 0.0,
            },
            Acc {
                base: self.base + k,
                force: f1,
                torque: t1,
                dissipated: 0.0,
                max_overlap: 0.0,
            },
        )
    }

    /// The loads `f` of pair (i, j) (i in the range) into its bodies.
    #[inline(always)]
    pub(super) fn deposit(&mut self, i: usize, j: usize, f: &PairForce) {
        let a = i - self.base;
        self.force[a] -= f.force;
        self.torque[a] += f.torque1;
        let b = j.wrapping_sub(self.base);
        if b < self.force.len() {
            self.force[b] += f.force;
            self.torque[b] += f.torque2;
        }
    }

    /// A contact slot of pair (i, j): its loads, dissipation and overlap.
    #[inline(always)]
    pub(super) fn contact(&mut self, i: usize, j: usize, s: &Slot) {
        self.deposit(i, j, &s.force);
        self.dissipated += s.dissipated;
        self.max_overlap = self.max_overlap.max(s.overlap_ratio);
    }
}

/// What a pair region returns: a bond failed, the dissipation and largest
/// overlap of its contacts.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct PairTotals {
    pub(super) failed: bool,
    pub(super) dissipated: f64,
    pub(super) max_overlap: f64,
}

/// Evaluate the bonds and contact pairs whose body 1 lies in the particle
/// chunks `chunks` (halving recursively with `rayon::join`; no allocation).
/// Returns true when some bond failed.
fn pair_region<C: ContactLaw, B: BondLaw>(
    ctx: &PairCtx<'_, C, B>,
    chunks: std::ops::Range<usize>,
    bonds: BondSlices<'_, B::State>,
    contacts: ContactSlices<'_, C::State>,
    acc: Acc<'_>,
) -> PairTotals {
    if chunks.len() > 1 {
        let mid = chunks.start + chunks.len() / 2;
        let (b0, b1) = bonds.split(mid, ctx.bond_cut);
        let (c0, c1) = contacts.split(mid, ctx.pair_cut, ctx.free_cut);
        let (a0, a1) = acc.split(mid);
        let (t0, t1) = rayon::join(
            || pair_region(ctx, chunks.start..mid, b0, c0, a0),
            || pair_region(ctx, mid..chunks.end, b1, c1, a1),
        );
        // (a fixed tree of chunks: the same sums for any thread count)
        return PairTotals {
            failed: t0.failed || t1.failed,
            dissipated: t0.dissipated + t1.dissipated,
            max_overlap: t0.max_overlap.max(t1.max_overlap),
        };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX (checked just above).
        return unsafe { pair_leaf_avx(ctx, bonds, contacts, acc) };
    }
    pair_leaf(ctx, bonds, contacts, acc)
}

/// [`pair_leaf`] compiled with AVX: the batched bond kernel gets 4-lane
/// registers. No FMA and no reassociation, so every operation rounds as in
/// the baseline build (bit-identical results).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn pair_leaf_avx<C: ContactLaw, B: BondLaw>(
    ctx: &PairCtx<'_, C, B>,
    bonds: BondSlices<'_, B::State>,
    contacts: ContactSlices<'_, C::State>,
    acc: Acc<'_>,
) -> PairTotals {
    pair_leaf(ctx, bonds, contacts, acc)
}

/// The bonds and contact pairs of one chunk of body-1 particles: the bonds
/// with the contacts of their pairs, then the other listed pairs.
#[inline(always)]
fn pair_leaf<C: ContactLaw, B: BondLaw>(
    ctx: &PairCtx<'_, C, B>,
    bonds: BondSlices<'_, B::State>,
    mut contacts: ContactSlices<'_, C::State>,
    mut acc: Acc<'_>,
) -> PairTotals {
    let (st, bx, dt) = (ctx.st, ctx.bx, ctx.dt);
    acc.force.fill(Vector3::zeros());
    acc.torque.fill(Vector3::zeros());
    let mut sink = BondedContacts {
        ctx,
        c: &mut contacts,
        acc: &mut acc,
        pend: zero_kinematics4(),
        pend_p: [0; 4],
        pend_ij: [(0, 0); 4],
        pend_far: [false; 4],
        n: 0,
    };
    let failed = eval_bonds(ctx.bl, st, bx, ctx.flow, dt, bonds, &mut sink);
    eval_contacts(ctx, contacts, &mut acc);
    PairTotals {
        failed,
        dissipated: acc.dissipated,
        max_overlap: acc.max_overlap,
    }
}

impl<C: ContactLaw, B: BondLaw> System<C, B> {
    /// Every bond and listed contact pair into its slot and at once into
    /// `force` and `torque` (the state's, moved out for the pass) of the
    /// bodies in the chunk of its body 1.
    pub(super) fn pair_pass(
        &mut self,
        force: &mut [Vector3<f64>],
        torque: &mut [Vector3<f64>],
    ) -> PairTotals {
        let st = &self.state;
        // Bonds and contacts in one parallel region, split by contiguous
        // ranges of body 1 aligned with the particle chunks of the other
        // passes, so that a thread mostly reads the particles it moved.
        let ctx = PairCtx {
            st,
            bx: &self.bx,
            flow: self.cell.as_ref().map(|c| &c.velocity_gradient),
            bl: &self.bond_law,
            cl: &self.contact_law,
            dt: self.dt,
            bond_cut: &self.scratch.bond_cut,
            pair_cut: &self.scratch.pair_cut,
            free_cut: &self.scratch.free_cut,
        };
        let chunks = st.len().div_ceil(CHUNK);
        pair_region(
            &ctx,
            0..chunks,
            BondSlices {
                bonds: &mut self.bonds,
                out: &mut self.scratch.bond_out,
                point: &mut self.scratch.bond_failure_point,
                pair: &self.scratch.bond_pair,
                start: 0,
            },
            ContactSlices {
                base: 0,
                pairs: self.neighbors.pairs(),
                states: &mut self.contact_states,
                out: &mut self.scratch.contact_out,
                live: &mut self.contact_live,
                free: &self.scratch.free_pairs,
                free_start: 0,
            },
            Acc {
                base: 0,
                force,
                torque,
                dissipated: 0.0,
                max_overlap: 0.0,
            },
        )
    }
}
