//! The experiment is generic over the contact law as it is over the bond
//! law (issue 14, step 2): a contact law defined outside the crate runs the
//! whole compression (specimen, loop, probes, analysis) through
//! `prepare_with_laws` with no change to the experiment. A law that
//! delegates every call to the linear contact, but leaves the batched
//! kernel to the trait's default (four scalar evaluations), must give the
//! linear contact's curve bit for bit: that checks the generic path and,
//! on the way, that the linear contact's four-lane kernel is its scalar
//! law in a real run (rebuilds, closing and opening contacts, failures).

use crate::common;
use shsdem::dem::laws::{
    ContactLaw, ContactOutcome, LinearContact, LinearContactState, PairKind, PairKinematics,
    ParallelBond, Stiffness,
};
use shsdem::experiment::{
    CompressionRun, ExperimentParams, RunStatus, Silent, analyse, compress, prepare,
    prepare_with_laws,
};
use std::sync::atomic::AtomicBool;

/// The linear contact, called one pair at a time.
struct OneByOne(LinearContact);

impl ContactLaw for OneByOne {
    type State = LinearContactState;
    fn evaluate(&self, state: &mut Self::State, k: &PairKinematics) -> ContactOutcome {
        self.0.evaluate(state, k)
    }
    fn stiffness(&self, kind: PairKind, r1: f64, r2: f64) -> Stiffness {
        self.0.stiffness(kind, r1, r2)
    }
    fn range(&self, r1: f64, r2: f64) -> f64 {
        self.0.range(r1, r2)
    }
}

/// The linear contact with its forces, torques and energies scaled by
/// `self.1`: another law, as far as the experiment can tell.
struct Scaled(LinearContact, f64);

impl ContactLaw for Scaled {
    type State = LinearContactState;
    fn evaluate(&self, state: &mut Self::State, k: &PairKinematics) -> ContactOutcome {
        let mut o = self.0.evaluate(state, k);
        o.force.force *= self.1;
        o.force.torque1 *= self.1;
        o.force.torque2 *= self.1;
        o.energy *= self.1;
        o.dissipated *= self.1;
        o
    }
    fn stiffness(&self, kind: PairKind, r1: f64, r2: f64) -> Stiffness {
        let s = self.0.stiffness(kind, r1, r2);
        Stiffness {
            normal: s.normal * self.1,
            shear: s.shear * self.1,
            rotation: s.rotation * self.1,
        }
    }
    fn range(&self, r1: f64, r2: f64) -> f64 {
        self.0.range(r1, r2)
    }
}

fn params() -> ExperimentParams {
    let mut p = ExperimentParams::default();
    p.compression.wall_speed = 0.02;
    p.compression.strain_max = 0.15;
    p.compression.bond_stress_strains = vec![];
    p
}

fn run_with<C: ContactLaw>(contact: C) -> CompressionRun {
    let packing = common::sampled_packing(256, 0.3, 0.13, 3, 600);
    let p = params();
    let bond = ParallelBond::from_params(&p.bond.beam());
    let mut spec = prepare_with_laws(&packing, &p, contact, bond).unwrap();
    let run = compress(&mut spec, &p, &AtomicBool::new(false), &mut Silent);
    assert_eq!(run.status, RunStatus::Completed);
    run
}

#[test]
fn a_contact_law_from_outside_runs_the_compression() {
    let p = params();
    let packing = common::sampled_packing(256, 0.3, 0.13, 3, 600);
    let mut spec = prepare(&packing, &p).unwrap();
    let linear = compress(&mut spec, &p, &AtomicBool::new(false), &mut Silent);
    let info = spec.info.clone();

    // the same law through the generic path and the scalar kernel
    let one_by_one = run_with(OneByOne(LinearContact::from_params(p.contact.linear())));
    assert_eq!(one_by_one.steps, linear.steps);
    assert!(
        linear.rows.last().unwrap().broken() > 0,
        "no failure: the test needs some"
    );
    assert!(
        one_by_one.rows == linear.rows,
        "the one-by-one linear contact differs from the linear contact"
    );
    assert_eq!(one_by_one.events.len(), linear.events.len());

    // another law: the experiment measures a different curve with it
    let stiffer = run_with(Scaled(LinearContact::from_params(p.contact.linear()), 4.0));
    assert_ne!(stiffer.rows, linear.rows);
    let e = |r: &CompressionRun| analyse(r, &info, &p).modulus.unwrap().modulus;
    // contacts in parallel with the bonds carry part of E (about half at
    // this point with Table I, validation/prefactor_gap.md section 5), so a
    // 4x stiffer contact must raise it by more than the round-off
    let (e1, e4) = (e(&linear), e(&stiffer));
    eprintln!("E {e1} -> {e4}, dt {} -> {}", linear.dt, stiffer.dt);
    assert!(e4 > 1.1 * e1, "E {e1} -> {e4} with a 4x stiffer contact");
    // and a smaller time step: the contact sets it (4x the bond's normal
    // stiffness at Table I)
    assert!(stiffer.dt < linear.dt, "dt {} -> {}", linear.dt, stiffer.dt);
}
