//! `--accuracy paper|fast` (issue 12): the presets set the documented
//! protocol, over a parameter file and under the individual flags.

use crate::common;
use common::shsdem;
use shsdem::experiment::params::{FAST_DT_FACTOR, FAST_WALL_SPEED};
use shsdem::experiment::{Accuracy, ExperimentParams, Until};

#[test]
fn presets_set_the_documented_protocol() {
    let mut p = ExperimentParams::default();
    p.compression.wall_speed = 0.3;
    p.solver.dt_factor = 0.1;
    Accuracy::Fast.apply(&mut p);
    assert_eq!(p.compression.wall_speed, 0.02);
    assert_eq!((FAST_WALL_SPEED, FAST_DT_FACTOR), (0.02, 0.9));
    assert_eq!(p.solver.dt_factor, 0.9);
    assert_eq!(p.compression.until, Until::Failure);
    Accuracy::TwoSpeed.apply(&mut p);
    assert_eq!(p.compression.wall_speed, 0.01);
    assert_eq!(p.solver.dt_factor, 0.9);
    assert_eq!(p.compression.until, Until::StrainMax);
    let c = p.compression.consolidation.expect("a consolidation speed");
    assert_eq!((c.speed, c.ramp_strain), (0.2, 0.02));
    p.validate().unwrap();
    p.compression.consolidation = None;
    Accuracy::Paper.apply(&mut p);
    let d = ExperimentParams::default();
    assert_eq!(p.compression.wall_speed, 0.01);
    assert_eq!(p.solver.dt_factor, d.solver.dt_factor);
    assert_eq!(p.compression.until, Until::StrainMax);
}

fn summary_params(args: &[&str]) -> serde_json::Value {
    summary_params_to("0.01", args)
}

/// The parameters a run to `strain` (strain_max) records.
fn summary_params_to(strain: &str, args: &[&str]) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let pk = d.join("p.json");
    let o = shsdem(&[
        "pack",
        "--n",
        "128",
        "--passes",
        "50",
        "--seed",
        "3",
        "--out",
        pk.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let params = d.join("slow.toml");
    std::fs::write(&params, "[compression]\nwall_speed = 0.005\n").unwrap();
    let out = d.join("run");
    let mut a = vec![
        "compress",
        pk.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--strain-max",
        strain,
        "--quiet",
        "--params",
        params.to_str().unwrap(),
    ];
    a.extend_from_slice(args);
    let o = shsdem(&a);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    s["params"].clone()
}

#[test]
fn the_flag_is_over_the_file_and_under_the_other_flags() {
    let p = summary_params(&["--accuracy", "fast"]);
    assert_eq!(p["compression"]["wall_speed"], 0.02);
    assert_eq!(p["compression"]["until"], "failure");
    assert_eq!(p["solver"]["dt_factor"], 0.9);
    let p = summary_params(&[
        "--accuracy",
        "fast",
        "--wall-velocity",
        "0.03",
        "--until",
        "strain-max",
    ]);
    assert_eq!(p["compression"]["wall_speed"], 0.03);
    assert_eq!(p["compression"]["until"], "strain_max");
    assert_eq!(p["solver"]["dt_factor"], 0.9);
    let p = summary_params_to("0.05", &["--accuracy", "two-speed"]);
    assert_eq!(p["compression"]["wall_speed"], 0.01);
    assert_eq!(p["compression"]["until"], "strain_max");
    assert_eq!(p["compression"]["consolidation"]["speed"], 0.2);
    assert_eq!(p["solver"]["dt_factor"], 0.9);
    let p = summary_params(&[]);
    assert_eq!(p["compression"]["wall_speed"], 0.005);
}
