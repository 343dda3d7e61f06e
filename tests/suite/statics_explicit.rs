//! The static modulus against the explicit compression on a small SHS
//! packing (N = 256 at the paper's reference point).
//!
//! The initial tangent is 3.9 % below the explicit E here (4.5 % on
//! N = 2048) and 2.2 % above the explicit curve's small-strain slope
//! (tests/suite/study_statics.rs): the explicit curve softens between its first
//! rows and its E window. The window-matched fit of the small-strain load
//! path is far above it (the small-strain path stiffens as contacts close,
//! the explicit curve much less; see docs/statics.md). The test pins the
//! tangent to the band measured so that a regression in the assembly (a
//! missing spring, a wrong lever) shows.

use crate::common;
use shsdem::experiment::{ExperimentParams, RunStatus, Silent, analyse, compress, prepare};
use shsdem::shs::Packing;
use shsdem::statics::{StaticsOptions, specimen_modulus};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

fn packing() -> Packing {
    common::sampled_packing(256, 0.3, 0.13, 3, 300)
}

#[test]
fn static_modulus_matches_explicit_on_small_packing() {
    let pk = packing();
    let mut p = ExperimentParams::default();
    p.compression.strain_max = 0.1;
    p.compression.bond_stress_strains = vec![];
    let spec = prepare(&pk, &p).unwrap();
    let t = Instant::now();
    let opts = StaticsOptions {
        row_strain_interval: p.compression.output_strain_interval,
        ..Default::default()
    };
    let st = specimen_modulus(&spec, &opts).unwrap();
    let static_seconds = t.elapsed().as_secs_f64();

    let mut spec = prepare(&pk, &p).unwrap();
    let t = Instant::now();
    let run = compress(&mut spec, &p, &AtomicBool::new(false), &mut Silent);
    let explicit_seconds = t.elapsed().as_secs_f64();
    assert_eq!(run.status, RunStatus::Completed);
    let a = analyse(&run, &spec.info, &p);
    let e_explicit = a.modulus.as_ref().expect("explicit E").modulus;
    let first = run.events.first().expect("a bond fails before strain 0.1");

    let w = st.window_modulus.as_ref().expect("window-matched E");
    let pf = st.path_failure.expect("a bond fails on the path");
    let tf = st
        .tangent_failure
        .expect("a bond fails in the linear regime");
    println!(
        "explicit E {e_explicit:.5e} Pa ({explicit_seconds:.2} s); static: window {:.5e} Pa \
         ({:+.2} %), tangent {:.5e} Pa ({:+.2} %), {static_seconds:.3} s, {} factorisations",
        w.modulus,
        100.0 * (w.modulus / e_explicit - 1.0),
        st.tangent_modulus,
        100.0 * (st.tangent_modulus / e_explicit - 1.0),
        st.factorizations,
    );
    println!(
        "first failure: explicit strain {:.5} bond {} ({}-{}) {}; path {:.5} bond {} ({}-{}) {:?}; \
         tangent {:.5} bond {}",
        first.strain,
        first.bond,
        first.i,
        first.j,
        first.mode,
        pf.strain,
        pf.bond,
        pf.i,
        pf.j,
        pf.mode,
        tf.strain,
        tf.bond
    );
    println!("spheres {:?}, contacts {:?}", st.spheres, st.contacts);
    // measured -3.9 %: a band of 6 % below and 1 % above
    let tangent = st.tangent_modulus / e_explicit - 1.0;
    assert!((-0.06..0.01).contains(&tangent), "{tangent}");
    // the path stiffens as contacts close
    assert!(w.modulus > st.tangent_modulus);
    // the first failure of the linear regime within 20 % of the explicit
    // run's (measured -14.5 %)
    assert!((tf.strain / first.strain - 1.0).abs() < 0.2);
    // the tangent alone (`modulus --tangent-only`) is the same solve
    let only = specimen_modulus(
        &prepare(&pk, &p).unwrap(),
        &StaticsOptions {
            path: false,
            ..opts.clone()
        },
    )
    .unwrap();
    assert_eq!(only.tangent_modulus, st.tangent_modulus);
    assert_eq!(only.tangent_failure, st.tangent_failure);
    assert_eq!(only.path.len(), 1);
    assert!(only.window_modulus.is_none() && only.path_failure.is_none());
    // the path's platen reactions balance (static equilibrium)
    for q in &st.path[1..] {
        assert!((q.stress_bottom / q.stress - 1.0).abs() < 1e-9, "{q:?}");
    }
}
