//! Local damping acts on free spheres only (issue 15). The spheres gripped by
//! a platen move as prescribed and the platen reaction is read from the
//! forces on them, so a damping force there reads as stress: the moving top
//! platen then reported (1 + alpha) times the bottom's reaction.

use crate::common;
use common::shsdem;

fn run(args: &[&str]) {
    let o = shsdem(args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The columns `names` of a CSV file, row by row.
fn columns(path: &std::path::Path, names: &[&str]) -> Vec<Vec<f64>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().clone();
    let idx: Vec<usize> = names
        .iter()
        .map(|n| {
            h.iter()
                .position(|c| c == *n)
                .unwrap_or_else(|| panic!("no {n}"))
        })
        .collect();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            idx.iter().map(|&k| rec[k].parse().unwrap()).collect()
        })
        .collect()
}

/// In the elastic regime (strain up to 0.03, before the first bond failure)
/// at the default wall speed with local damping alpha = 0.7, after the
/// start-up wave (strain >= 0.01), the top and bottom platen reactions agree
/// within 2 % on average and 5 % in every row. Measured: 1.012 on average,
/// worst row 3.1 % (without damping 1.001 and 3.5 %: the rows fluctuate with
/// the waves; the 1 % left by damping is the damping of the free spheres,
/// which move down at up to the wall's speed). Damping the gripped spheres
/// too gave 1.88 on average.
#[test]
fn platen_reactions_agree_under_local_damping() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("p.json");
    let p_str = p.to_str().unwrap();
    run(&[
        "pack", "--n", "256", "--phi", "0.3", "--tau", "0.13", "--seed", "3", "--passes", "300",
        "--out", p_str,
    ]);
    let params = dir.path().join("damping.toml");
    std::fs::write(&params, "[solver]\nlocal_damping = 0.7\n").unwrap();
    let out = dir.path().join("c");
    run(&[
        "compress",
        p_str,
        "--out",
        out.to_str().unwrap(),
        "--strain-max",
        "0.03",
        "--params",
        params.to_str().unwrap(),
    ]);
    let events = std::fs::read_to_string(out.join("events.csv")).unwrap();
    assert_eq!(
        events.lines().count(),
        1,
        "a bond failed: not elastic\n{events}"
    );
    let rows = columns(
        &out.join("curve.csv"),
        &["strain", "stress", "stress_bottom"],
    );
    let loaded: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] >= 0.01).collect();
    assert!(loaded.len() >= 20, "{} loaded rows", loaded.len());
    let sum = |k: usize| loaded.iter().map(|r| r[k]).sum::<f64>();
    let ratio = sum(1) / sum(2);
    let worst = loaded
        .iter()
        .map(|r| (r[1] / r[2] - 1.0).abs())
        .fold(0.0f64, f64::max);
    println!(
        "{} rows at strain >= 0.01: mean top/bottom {ratio:.5}, worst row {worst:.2e}",
        loaded.len()
    );
    assert!((ratio - 1.0).abs() < 0.02, "mean top/bottom {ratio}");
    assert!(worst < 0.05, "a row's top/bottom differs by {worst}");
}
