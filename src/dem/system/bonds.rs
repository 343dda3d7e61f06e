//! The bond pass: every intact bond evaluated by its law, four at a time
//! (kinematics in SIMD lanes, `BondLaw::evaluate4`), into its own slot; a
//! [`BondSink`] takes the kinematics of each intact bond for the contact of
//! the same pair. After the pass, the failures of the step are recorded
//! serially.

use super::chunks::MIN_LEN;
use super::kinematics::{Flow, sphere_pair, sphere_pair4_d};
use super::{Bond, FailureEvent, System};
use crate::dem::laws::{BondLaw, ContactLaw, PairForce, PairKinematics, PairKinematics4};
use crate::dem::state::ParticleState;
use crate::space::PeriodicBox;
use nalgebra::Vector3;
use rayon::prelude::*;

/// The bond pass alone (the benchmark hook [`System::bench_bond_pass`]; a
/// step evaluates bonds in [`pair_region`](super::pairs::pair_region)).
/// Returns true when some bond failed.
fn bond_pass<B: BondLaw>(
    all: BondSlices<'_, B::State>,
    st: &ParticleState,
    bx: &PeriodicBox,
    bl: &B,
    dt: f64,
) -> bool {
    all.bonds
        .par_chunks_mut(MIN_LEN)
        .zip(all.out.par_chunks_mut(MIN_LEN))
        .zip(all.point.par_chunks_mut(MIN_LEN))
        .zip(all.pair.par_chunks(MIN_LEN))
        .map(|(((bonds, out), point), pair)| {
            let bonds = BondSlices {
                bonds,
                out,
                point,
                pair,
                start: 0, // (not split)
            };
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx") {
                // SAFETY: the CPU has AVX (checked just above).
                return unsafe { eval_bonds_avx(bl, st, bx, dt, bonds) };
            }
            eval_bonds(bl, st, bx, None, dt, bonds, &mut ())
        })
        .reduce(|| false, |a, b| a || b)
}

/// [`eval_bonds`] compiled with AVX (as [`pair_leaf_avx`](super::pairs::pair_leaf_avx)).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn eval_bonds_avx<B: BondLaw>(
    bl: &B,
    st: &ParticleState,
    bx: &PeriodicBox,
    dt: f64,
    bonds: BondSlices<'_, B::State>,
) -> bool {
    eval_bonds(bl, st, bx, None, dt, bonds, &mut ())
}

/// What the bond pass does with the kinematics of each intact bond besides
/// the bond law: nothing (`()`, the bench hook), or the contact of the pair
/// ([`BondedContacts`](super::contacts::BondedContacts)).
pub(super) trait BondSink {
    /// Four intact bonds: kinematics in lanes, pairs, separations, and their
    /// listed contact pairs (global indices,
    /// [`NO_PAIR`](super::chunks::NO_PAIR) when not listed).
    fn quad(
        &mut self,
        k4: &PairKinematics4,
        ij: [(usize, usize); 4],
        d: [&Vector3<f64>; 4],
        pair: [u32; 4],
    );
    /// One intact bond (pair (i, j), kinematics `k`).
    fn one(&mut self, k: &PairKinematics, i: usize, j: usize, pair: u32);
    /// After the last bond.
    fn finish(&mut self);
    /// The loads `f` of bond (i, j) (evaluated, possibly failed: then zero).
    fn deposit(&mut self, i: usize, j: usize, f: &PairForce);
}

impl BondSink for () {
    #[inline(always)]
    fn quad(
        &mut self,
        _: &PairKinematics4,
        _: [(usize, usize); 4],
        _: [&Vector3<f64>; 4],
        _: [u32; 4],
    ) {
    }
    #[inline(always)]
    fn one(&mut self, _: &PairKinematics, _: usize, _: usize, _: u32) {}
    #[inline(always)]
    fn finish(&mut self) {}
    #[inline(always)]
    fn deposit(&mut self, _: usize, _: usize, _: &PairForce) {}
}

/// Evaluate a range of bonds (four at a time, see below) into their slots,
/// handing the kinematics of intact bonds to `sink`.
/// Returns true when some bond failed.
#[inline(always)]
pub(super) fn eval_bonds<B: BondLaw, K: BondSink>(
    bl: &B,
    st: &ParticleState,
    bx: &PeriodicBox,
    flow: Flow<'_>,
    dt: f64,
    bonds: BondSlices<'_, B::State>,
    sink: &mut K,
) -> bool {
    let mut failed = false;
    // the outcome into the bond's slots; true when it failed
    let record = |b: &mut Bond<B::State>,
                  out: &mut PairForce,
                  point: &mut Vector3<f64>,
                  k: &PairKinematics,
                  o: crate::dem::laws::BondOutcome| {
        *out = o.force;
        if let Some(f) = o.failure {
            // still `intact` until the serial pass of this step records it
            b.failure = Some(f);
            *point = k.contact_point();
            return true;
        }
        false
    };
    // Four bonds at a time: their kinematics (square roots and divisions, a
    // long dependency chain) are computed side by side, so the core overlaps
    // them, and the law evaluates them together (`BondLaw::evaluate4`: the
    // parallel bond runs them in SIMD lanes); each bond is still evaluated
    // exactly as alone.
    let mut bi = bonds.bonds.chunks_exact_mut(4);
    let mut oi = bonds.out.chunks_exact_mut(4);
    let mut pi = bonds.point.chunks_exact_mut(4);
    let mut qi = bonds.pair.chunks_exact(4);
    for (((b4, o4), p4), q4) in (&mut bi).zip(&mut oi).zip(&mut pi).zip(&mut qi) {
        let ([b0, b1, b2, b3], [o0, o1, o2, o3], [p0, p1, p2, p3]) = (b4, o4, p4) else {
            unreachable!("chunks of four")
        };
        let ij = [
            (b0.i as usize, b0.j as usize),
            (b1.i as usize, b1.j as usize),
            (b2.i as usize, b2.j as usize),
            (b3.i as usize, b3.j as usize),
        ];
        let pair = [q4[0], q4[1], q4[2], q4[3]];
        let mut k4 = None;
        if b0.intact && b1.intact && b2.intact && b3.intact {
            let x = &st.position;
            let dl = [
                bx.delta_wrapped(&x[ij[0].0], &x[ij[0].1]),
                bx.delta_wrapped(&x[ij[1].0], &x[ij[1].1]),
                bx.delta_wrapped(&x[ij[2].0], &x[ij[2].1]),
                bx.delta_wrapped(&x[ij[3].0], &x[ij[3].1]),
            ];
            let dr = [&dl[0], &dl[1], &dl[2], &dl[3]];
            k4 = sphere_pair4_d(st, flow, ij, dr, dt);
            if let Some(k4) = &k4 {
                sink.quad(k4, ij, dr, pair);
            }
        }
        if let Some(k4) = k4 {
            let kin = |l: usize| sphere_pair(st, bx, flow, ij[l].0, ij[l].1, dt);
            let f = bl.evaluate4(
                [&mut b0.state, &mut b1.state, &mut b2.state, &mut b3.state],
                &k4,
                kin,
                [&mut *o0, &mut *o1, &mut *o2, &mut *o3],
                [
                    &mut b0.failure,
                    &mut b1.failure,
                    &mut b2.failure,
                    &mut b3.failure,
                ],
            );
            for (l, o) in [&*o0, &*o1, &*o2, &*o3].into_iter().enumerate() {
                sink.deposit(ij[l].0, ij[l].1, o);
            }
            if f {
                // (rare) the contact points of the failed bonds
                failed = true;
                for (l, (b, point)) in [(b0, p0), (b1, p1), (b2, p2), (b3, p3)]
                    .into_iter()
                    .enumerate()
                {
                    if b.failure.is_some() {
                        *point = kin(l).contact_point();
                    }
                }
            }
        } else {
            for (l, (b, out, point)) in [(b0, o0, p0), (b1, o1, p1), (b2, o2, p2), (b3, o3, p3)]
                .into_iter()
                .enumerate()
            {
                if b.intact {
                    let (i, j) = (b.i as usize, b.j as usize);
                    let k = sphere_pair(st, bx, flow, i, j, dt);
                    sink.one(&k, i, j, pair[l]);
                    let o = bl.evaluate(&mut b.state, &k);
                    failed |= record(b, out, point, &k, o);
                    sink.deposit(i, j, out);
                }
            }
        }
    }
    for (((b, out), point), &q) in bi
        .into_remainder()
        .iter_mut()
        .zip(oi.into_remainder().iter_mut())
        .zip(pi.into_remainder().iter_mut())
        .zip(qi.remainder())
    {
        if b.intact {
            let (i, j) = (b.i as usize, b.j as usize);
            let k = sphere_pair(st, bx, flow, i, j, dt);
            sink.one(&k, i, j, q);
            let o = bl.evaluate(&mut b.state, &k);
            failed |= record(b, out, point, &k, o);
            sink.deposit(i, j, out);
        }
    }
    sink.finish();
    failed
}

/// A contiguous range of bonds with their outputs.
pub(super) struct BondSlices<'a, S> {
    pub(super) bonds: &'a mut [Bond<S>],
    pub(super) out: &'a mut [PairForce],
    pub(super) point: &'a mut [Vector3<f64>],
    /// Their listed contact pairs (`System::bond_pair`).
    pub(super) pair: &'a [u32],
    /// Global index of the first bond.
    pub(super) start: usize,
}

impl<'a, S> BondSlices<'a, S> {
    /// Split before the first bond with body 1 in particle chunk `c`
    /// (`cut`: `System::bond_cut`).
    pub(super) fn split(self, c: usize, cut: &[u32]) -> (Self, Self) {
        let k = cut[c] as usize - self.start;
        let (b0, b1) = self.bonds.split_at_mut(k);
        let (o0, o1) = self.out.split_at_mut(k);
        let (p0, p1) = self.point.split_at_mut(k);
        let (q0, q1) = self.pair.split_at(k);
        (
            Self {
                bonds: b0,
                out: o0,
                point: p0,
                pair: q0,
                start: self.start,
            },
            Self {
                bonds: b1,
                out: o1,
                point: p1,
                pair: q1,
                start: self.start + k,
            },
        )
    }
}

impl<C: ContactLaw, B: BondLaw> System<C, B> {
    /// Benchmark hook: run only the bond pass of a step (parallel, as in
    /// [`System::step`]) `reps` times. Bond states advance (by zero when the
    /// particles are at rest); use it on a clone.
    #[doc(hidden)]
    pub fn bench_bond_pass(&mut self, reps: usize) {
        self.run_in_pool(|s| {
            for _ in 0..reps {
                s.bond_pass();
            }
        })
    }

    /// Returns true when some bond failed in this pass.
    fn bond_pass(&mut self) -> bool {
        bond_pass(
            BondSlices {
                bonds: &mut self.bonds,
                out: &mut self.scratch.bond_out,
                point: &mut self.scratch.bond_failure_point,
                pair: &self.scratch.bond_pair,
                start: 0,
            },
            &self.state,
            &self.bx,
            &self.bond_law,
            self.dt,
        )
    }

    /// Record the bonds that failed in this step's pass (serial; called only
    /// when some bond failed): each becomes broken, its loads zero, its
    /// energy released and an event logged. Then the broken bonds leave the
    /// groups of four and the contacts of the failed bonds go to the
    /// contact pass.
    pub(super) fn record_failures(&mut self) {
        let bx = self.bx;
        for (idx, b) in self.bonds.iter_mut().enumerate() {
            if let (true, Some(f)) = (b.intact, b.failure) {
                let cp = self.scratch.bond_failure_point[idx];
                b.intact = false;
                self.energy.released_by_failures += f.energy;
                self.scratch.bond_out[idx] = PairForce::default();
                self.events.push(FailureEvent {
                    step: self.step,
                    time: self.time,
                    bond: self.bond_id[idx] as usize,
                    i: b.i as usize,
                    j: b.j as usize,
                    mode: f.mode,
                    contact_point: bx.wrap(cp),
                    sigma_t_max: f.sigma_t_max,
                    sigma_s_max: f.sigma_s_max,
                    criterion: f.criterion,
                    utilisation: f.utilisation,
                    energy: f.energy,
                });
            }
        }
        self.compact_bonds();
        self.map_bonded_pairs();
    }
}
