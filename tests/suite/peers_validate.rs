//! Cross-code validation against the real peers (installed by
//! `./validation/setup.sh`; these tests FAIL, they do not skip, when a peer
//! is missing): a small packing compressed by the native solver and by
//! LAMMPS BPM, LIGGGHTS and Debian LAMMPS, within the stated tolerances;
//! and LAMMPS BPM on 1 and 2 MPI ranks giving the same curve.

use crate::common;
use common::shsdem;
use shsdem::analysis::strength::StrengthOptions;
use shsdem::dem::laws::{BpmParams, BpmRotational};
use shsdem::experiment::{ExperimentParams, prepare_with};
use shsdem::peers::compare::{checks, compare};
use shsdem::peers::{Peer, PeerScene, export, find_executable, run_peer};
use shsdem::shs::Packing;
use std::path::{Path, PathBuf};

/// N = 256 at (0.3, 0.13), seed 3: 421 bonds, first failure near strain 0.064.
fn packing(dir: &Path) -> PathBuf {
    let p = dir.join("p256.json");
    let o = shsdem(&[
        "pack",
        "--n",
        "256",
        "--seed",
        "3",
        "--passes",
        "1000",
        "--out",
        p.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    p
}

fn validate(peer: &str, strain: &str, extra: &[&str]) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let p = packing(dir.path());
    let out = dir.path().join("v");
    let mut args = vec![
        "validate",
        "--peer",
        peer,
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--strain-max",
        strain,
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = shsdem(&args);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "validate --peer {peer} failed (a missing peer: run ./validation/setup.sh)\n{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for f in ["metrics.json", "overlay.png", "native/curve.csv"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    println!("{stdout}");
    m
}

fn metric(m: &serde_json::Value, k: &str) -> f64 {
    m["metrics"][k]
        .as_f64()
        .unwrap_or_else(|| panic!("metric {k} missing: {m}"))
}

#[test]
fn native_bpm_matches_lammps_bpm() {
    let m = validate("lammps", "0.1", &[]);
    assert_eq!(m["bond_law"], "bpm");
    assert_eq!(m["pass"], true);
    // the tolerances, asserted on the numbers themselves
    assert!(metric(&m, "e_rel_diff") < 0.01);
    assert!(metric(&m, "nrmse") < 0.02);
    assert!(metric(&m, "first_failure_rel_diff") < 0.05);
    assert!(metric(&m, "sigma_c_rel_diff") < 0.05);
    // failure happened inside the run, so the failure metrics were tested
    assert!(metric(&m, "first_failure_native") < 0.1);
    let b = &m["metrics"]["broken_at"];
    assert!(
        b.as_array()
            .unwrap()
            .iter()
            .any(|x| x["native"].as_u64().unwrap() > 0)
    );
}

#[test]
fn native_central_matches_liggghts() {
    let m = validate("liggghts", "0.05", &[]);
    assert_eq!(m["bond_law"], "central");
    assert!(metric(&m, "nrmse") < 0.05);
}

#[test]
fn native_central_matches_debian_lammps() {
    let m = validate("lammps-debian", "0.05", &[]);
    assert_eq!(m["bond_law"], "central");
    assert!(metric(&m, "nrmse") < 0.05);
}

#[test]
fn native_pfc_vs_lammps_bpm_is_reported() {
    // no tolerance (the failure criteria differ), but the metrics exist and
    // the elastic part agrees (same stiffnesses)
    let m = validate("lammps", "0.03", &["--bond-law", "pfc"]);
    assert_eq!(m["bond_law"], "pfc");
    assert_eq!(m["checks"].as_array().unwrap().len(), 0);
    assert!(metric(&m, "e_rel_diff") < 0.02, "{m}");
    assert!(m["differences"].to_string().contains("summed criterion"));
}

#[test]
fn lammps_bpm_on_two_mpi_ranks_gives_the_same_curve() {
    find_executable(Peer::Lammps).expect("LAMMPS BPM: run ./validation/setup.sh");
    let dir = tempfile::tempdir().unwrap();
    let packing = Packing::load(&packing(dir.path())).unwrap();
    let mut params = ExperimentParams::default();
    params.bond = params
        .bond
        .with_law(shsdem::experiment::params::BondLawKind::Bpm);
    params.compression.strain_max = 0.08;
    params.compression.output_strain_interval = 1e-4;
    let spec = prepare_with(
        &packing,
        &params,
        BpmRotational::from_params(&BpmParams::default()),
    )
    .unwrap();
    let scene = PeerScene::of(&spec, &params);
    let run = |ranks: usize| {
        let d = dir.path().join(format!("np{ranks}"));
        export(&scene, Peer::Lammps, &d, "mpi test").unwrap();
        run_peer(Peer::Lammps, &d, &scene, ranks).unwrap().curve
    };
    let one = run(1);
    let two = run(2);
    let m = compare(&one, &two, &StrengthOptions::default(), &[0.07], (0.0, 0.0));
    println!("{m:?}");
    assert!(m.rows_compared > 700);
    assert!(m.first_failure_native.is_some(), "a bond breaks in the run");
    assert!(checks(&m, true, false).iter().all(|c| c.pass), "{m:?}");
}
