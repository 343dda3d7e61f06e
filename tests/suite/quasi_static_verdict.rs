//! The quasi-static verdict of a compression's E and sigma_c (issue 13
//! item 7): the kinetic over elastic energy in the intact window, bounded
//! by QUASI_STATIC_BOUND, and a non-positive E, reported in the analysis
//! instead of a bare number.

use crate::common;
use shsdem::experiment::summary::QUASI_STATIC_BOUND;
use shsdem::experiment::{ExperimentParams, Silent, analyse, compress, prepare};
use shsdem::shs::Packing;
use std::sync::atomic::AtomicBool;

fn packing() -> Packing {
    common::sampled_packing(256, 0.3, 0.13, 1, 300)
}

fn analysed(p: &Packing, speed: f64) -> shsdem::experiment::CurveAnalysis {
    let mut pr = ExperimentParams::default();
    pr.compression.wall_speed = speed;
    pr.compression.strain_max = 0.08;
    pr.compression.output_strain_interval = 5e-4;
    pr.compression.bond_stress_strains = vec![];
    let mut spec = prepare(p, &pr).unwrap();
    let run = compress(&mut spec, &pr, &AtomicBool::new(false), &mut Silent);
    analyse(&run, &spec.info, &pr)
}

#[test]
fn paper_rate_is_quasi_static_and_a_fast_platen_is_flagged() {
    let p = packing();
    // the paper's 0.01 m/s: ~1e-3, an order below the bound
    let slow = analysed(&p, 0.01);
    let r = slow.kinetic_to_elastic.unwrap();
    assert!(r < 0.1 * QUASI_STATIC_BOUND, "ratio {r}");
    assert_eq!(slow.quasi_static, Some(true));
    assert!(!slow.notes.iter().any(|n| n.contains("quasi-static")));
    // 0.3 m/s (E ~half the quasi-static one): flagged with the cause
    let fast = analysed(&p, 0.3);
    let r = fast.kinetic_to_elastic.unwrap();
    assert!(r > QUASI_STATIC_BOUND, "ratio {r}");
    assert_eq!(fast.quasi_static, Some(false));
    assert!(
        fast.notes
            .iter()
            .any(|n| n.contains("not quasi-static") && n.contains("wall speed")),
        "{:?}",
        fast.notes
    );
}

#[test]
fn a_non_positive_modulus_is_not_quasi_static() {
    // 1 m/s: the platen outruns the load (E < 0 measured on this packing)
    let a = analysed(&packing(), 1.0);
    let e = a.modulus.as_ref().map(|m| m.modulus);
    assert!(e.is_some_and(|e| e <= 0.0), "E {e:?}");
    assert_eq!(a.quasi_static, Some(false));
    assert!(a.notes.iter().any(|n| n.contains("not a modulus")));
}

#[test]
fn a_time_step_factor_past_the_limit_is_warned() {
    use shsdem::experiment::summary::DT_FACTOR_LIMIT;
    let p = packing();
    let run_at = |f: f64| {
        let mut pr = ExperimentParams::default();
        pr.compression.wall_speed = 0.05;
        pr.compression.strain_max = 0.02;
        pr.compression.bond_stress_strains = vec![];
        pr.solver.dt_factor = f;
        let mut spec = prepare(&p, &pr).unwrap();
        let run = compress(&mut spec, &pr, &AtomicBool::new(false), &mut Silent);
        analyse(&run, &spec.info, &pr)
    };
    let warned =
        |a: &shsdem::experiment::CurveAnalysis| a.notes.iter().any(|n| n.starts_with("time step"));
    assert!(!warned(&run_at(0.6)));
    assert!(!warned(&run_at(DT_FACTOR_LIMIT)));
    let a = run_at(1.05 * DT_FACTOR_LIMIT);
    assert!(warned(&a), "{:?}", a.notes);
}
