//! `compression.until = "failure"` (`compress --until failure`, issue 12):
//! the run stops once sigma_c is established, and every reading that
//! depends on the curve up to there is the one a run to strain_max gives.

use crate::common;
use shsdem::analysis::readings::{ReadingOptions, readings};
use shsdem::experiment::{
    CompressionRun, CurveColumns, ExperimentParams, RunStatus, Silent, Until, analyse, compress,
    prepare,
};
use shsdem::shs::Packing;
use std::sync::atomic::AtomicBool;

fn packing() -> Packing {
    common::sampled_packing(256, 0.3, 0.13, 3, 600)
}

fn run(p: &Packing, until: Until) -> (CompressionRun, ExperimentParams, f64) {
    let mut pr = ExperimentParams::default();
    pr.compression.wall_speed = 0.02;
    pr.compression.strain_max = 0.3;
    pr.compression.output_strain_interval = 5e-4;
    pr.compression.bond_stress_strains = vec![];
    pr.compression.until = until;
    let mut spec = prepare(p, &pr).unwrap();
    let run = compress(&mut spec, &pr, &AtomicBool::new(false), &mut Silent);
    assert_eq!(run.status, RunStatus::Completed);
    (run, pr, spec.info.phi0)
}

#[test]
fn stops_after_sigma_c_with_the_full_runs_readings() {
    let p = packing();
    let (full, pf, phi0) = run(&p, Until::StrainMax);
    let (short, ps, _) = run(&p, Until::Failure);
    let strain_end = |r: &CompressionRun| r.rows.last().unwrap().strain;

    // the full run fails well before its end, so the test can tell
    let af = analyse(&full, &prepare(&p, &pf).unwrap().info, &pf);
    let sf = af.strength.clone().unwrap();
    assert!(sf.drop_found, "the reference run has a sustained drop");
    let drop_strain = full.rows[sf.drop_index.unwrap()].strain;
    assert!(drop_strain < 0.2, "drop at {drop_strain}");

    // it stopped at the end of the sustain window, not before, not much later
    let sustain = ps.analysis.drop_sustain_strain;
    let row = ps.compression.output_strain_interval;
    let end = strain_end(&short);
    assert!(
        end >= drop_strain + sustain - 1e-9 && end <= drop_strain + sustain + 1.5 * row,
        "stopped at {end}, drop at {drop_strain}, sustain {sustain}"
    );
    assert!(end < 0.7 * strain_end(&full));

    // the same steps: its rows are a prefix of the full run's, bit for bit
    assert!(short.rows.len() < full.rows.len());
    for (a, b) in short.rows.iter().zip(&full.rows) {
        assert_eq!(a, b);
    }

    // E, sigma_c and the first failure as the full run reads them
    let as_ = analyse(&short, &prepare(&p, &ps).unwrap().info, &ps);
    assert_eq!(
        as_.modulus.as_ref().unwrap().modulus,
        af.modulus.as_ref().unwrap().modulus
    );
    assert_eq!(as_.strength.as_ref().unwrap(), &sf);
    let opts = ReadingOptions::default();
    let read = |r: &CompressionRun| {
        let c = CurveColumns::of(&r.rows);
        readings(&c.strain, &c.stress, &c.phi, &c.broken, phi0, &opts)
    };
    let (rf, rs) = (read(&full), read(&short));
    assert_eq!(rs.e_tangent, rf.e_tangent);
    assert_eq!(rs.e_secant, rf.e_secant);
    assert_eq!(rs.e_initial, rf.e_initial);
    assert_eq!(rs.sigma_c_sustained, rf.sigma_c_sustained);
    assert_eq!(rs.sigma_c_first_drop, rf.sigma_c_first_drop);
    assert_eq!(rs.first_failure, rf.first_failure);

    // lambda is not measured, and the summary says why
    assert!(as_.consolidation.is_none());
    assert!(
        as_.notes
            .iter()
            .any(|n| n.contains("lambda: not measured") && n.contains("until")),
        "{:?}",
        as_.notes
    );
}
