//! The static failure path (sigma_c by static equilibria with bonds
//! removed one by one) on a small SHS packing (N = 256 at the paper's
//! reference point): its bookkeeping against the rules it claims to
//! follow, and its first failure against the static load path's.
//! The comparison with the explicit sigma_c is tests/suite/study_statics.rs.

use crate::common;
use shsdem::analysis::{ReadingOptions, compressive_strength_at_failure};
use shsdem::experiment::{ExperimentParams, prepare};
use shsdem::statics::{
    FailurePathOptions, StaticsOptions, specimen_failure_path, specimen_modulus,
};

#[test]
fn failure_path_follows_its_rules_on_a_small_packing() {
    let pk = common::sampled_packing(256, 0.3, 0.13, 3, 300);
    let mut p = ExperimentParams::default();
    p.compression.bond_stress_strains = vec![];
    let spec = prepare(&pk, &p).unwrap();
    let opts = FailurePathOptions::default();
    let mut seen = 0;
    let f = specimen_failure_path(&spec, &opts, |_| seen += 1).unwrap();
    println!(
        "sigma_c {:?}, first drop {:?}, {} of {} bonds broken, {} equilibria, {} factorisations, \
         {:.2} s, ended: {}",
        f.sigma_c,
        f.sigma_c_first_drop,
        f.broken,
        f.bonds,
        f.solves,
        f.factorizations,
        f.seconds,
        f.end
    );
    for e in f.events.iter().take(10) {
        println!("{e:?}");
    }
    assert!(seen > 0, "progress is reported");
    let first = f.points[0];
    assert_eq!((first.strain, first.stress, first.broken), (0.0, 0.0, 0));
    for w in f.points.windows(2) {
        assert!(
            w[1].strain >= w[0].strain && w[1].broken >= w[0].broken,
            "{w:?}"
        );
        // removing a bond at fixed platen does not stiffen the network
        if w[1].broken > w[0].broken {
            assert_eq!(w[1].strain, w[0].strain);
            assert!(w[1].stress <= w[0].stress * (1.0 + 1e-9), "{w:?}");
        }
    }
    assert_eq!(f.broken, f.events.len());
    assert!(f.broken >= 1 && f.broken <= opts.max_failures);
    // an avalanche opens at the bond the step located (at its strength to
    // the accuracy of interpolating the loads within a step), the others
    // fail beyond their strength
    let e0 = f.events[0];
    assert!((e0.overload - 1.0).abs() < 1e-3, "{e0:?}");
    for w in f.events.windows(2) {
        if w[1].strain == w[0].strain {
            assert!(w[1].overload >= 1.0, "{w:?}");
        }
    }
    // sigma_c is the explicit reading's rule on the path's equilibria
    let s: Vec<f64> = f.points.iter().map(|p| p.strain).collect();
    let y: Vec<f64> = f.points.iter().map(|p| p.stress).collect();
    let b: Vec<usize> = f.points.iter().map(|p| p.broken).collect();
    let rule =
        compressive_strength_at_failure(&s, &y, &b, &ReadingOptions::default().strength).unwrap();
    let sc = f.sigma_c.expect("the path reaches sigma_c");
    assert!(rule.drop_found);
    assert_eq!((rule.sigma_c, rule.strain_c), (sc.stress, sc.strain));
    assert!(f.end.contains("sigma_c established"), "{}", f.end);
    // the first failure is the static load path's (the same laws; the
    // steps differ, so the contacts' shear history does by a little)
    let m = specimen_modulus(&spec, &StaticsOptions::default()).unwrap();
    let pf = m.path_failure.expect("the load path fails");
    println!(
        "first failure: path {:.6e} / {:.6e} Pa, failure path {:.6e} / {:.6e} Pa",
        pf.strain, pf.stress, e0.strain, e0.stress
    );
    assert!((e0.strain / pf.strain - 1.0).abs() < 3e-3, "{pf:?} {e0:?}");
    assert!((e0.stress / pf.stress - 1.0).abs() < 3e-3, "{pf:?} {e0:?}");
    assert!(sc.stress >= e0.stress);
}
