//! `shsdem compress` end to end: the files, their columns and keys, the
//! plots, the dump, bad input that leaves nothing behind, Ctrl-C.

use crate::common;
use common::shsdem;
use std::path::Path;
use std::process::Command;

fn small_packing(dir: &Path) -> std::path::PathBuf {
    common::pack_file(dir, 128, 2, 100)
}

fn header(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect()
}

#[test]
fn compress_writes_every_output() {
    let dir = tempfile::tempdir().unwrap();
    let p = small_packing(dir.path());
    let out = dir.path().join("run");
    let o = shsdem(&[
        "compress",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--strain-max",
        "0.2",
        "--wall-velocity",
        "0.02",
        "--bond-stress-at",
        "0.05,0.15",
        "--dump-every",
        "5000",
        "--quiet",
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("E       ="), "{stdout}");
    // the known gap beside the paper's fit: N = 128 reads the smallest
    // measured N, 256 (E 6.33x the fit there)
    assert!(
        stdout.contains("known gap: ") && stdout.contains("at N = 256 expect ~6.3x"),
        "{stdout}"
    );
    let cols = header(&out.join("curve.csv"));
    for c in [
        "step",
        "time",
        "strain",
        "stress",
        "phi",
        "z_c",
        "bonds",
        "broken_tension",
        "broken_shear",
        "kinetic_energy",
    ] {
        assert!(cols.iter().any(|x| x == c), "curve.csv lacks {c}: {cols:?}");
    }
    let ev = header(&out.join("events.csv"));
    for c in [
        "time",
        "strain",
        "i",
        "j",
        "mode",
        "x",
        "y",
        "z",
        "sigma_t_max",
        "sigma_s_max",
        "utilisation",
        "criterion",
        "energy",
    ] {
        assert!(ev.iter().any(|x| x == c), "events.csv lacks {c}: {ev:?}");
    }
    for s in ["0.050", "0.150"] {
        let cols = header(&out.join(format!("bond_stress_{s}.csv")));
        assert!(cols.contains(&"tension_ratio".to_string()), "{cols:?}");
        assert!(cols.contains(&"shear_ratio".to_string()), "{cols:?}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for k in [
        "E",
        "sigma_c",
        "strain_c",
        "phi_c",
        "lambda",
        "lambda_r2",
        "z_c0",
        "phi0",
        "nu_c0",
        "steps",
        "dt",
        "wall_seconds",
        "ns_per_particle_step",
        "params",
        "program",
        "status",
    ] {
        assert!(summary.get(k).is_some(), "summary.json lacks {k}");
    }
    assert_eq!(summary["status"], "completed");
    assert_eq!(summary["packing"]["seed"], 2);
    let gap = &summary["known_gap"];
    assert_eq!(gap["nearest_n"], 256, "{gap}");
    assert_eq!(gap["large_n"], 16384, "{gap}");
    assert!(
        (gap["law_prefactor_ratio"].as_f64().unwrap() - 6.41e-3 / 1.92e-3).abs() < 1e-12,
        "{gap}"
    );
    assert_eq!(gap["source"], "validation/prefactor_gap.md");
    assert!(summary["E"].as_f64().unwrap() > 0.0);
    assert!(summary["program"].as_str().unwrap().starts_with("shsdem "));
    // the layout's version, as the packing file has one
    assert_eq!(summary["format"], 1, "summary.json's `format`");
    for f in ["stress_strain", "coordination"] {
        for ext in ["png", "svg"] {
            let path = out.join(format!("{f}.{ext}"));
            assert!(
                std::fs::metadata(&path).unwrap().len() > 1000,
                "{}",
                path.display()
            );
        }
    }
    let dump = std::fs::read_to_string(out.join("dump.lammpstrj")).unwrap();
    let frames = dump.matches("ITEM: TIMESTEP").count();
    let steps = summary["steps"].as_u64().unwrap();
    assert_eq!(
        frames as u64,
        steps / 5000 + 1,
        "one frame per 5000 steps and step 0"
    );
    assert!(dump.contains("ITEM: ATOMS id type radius x y z"));
    // nothing temporary left
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            !name.contains(".tmp") && !name.ends_with(".partial"),
            "{name}"
        );
    }
}

/// `demo` prints the same known-gap line (a 128-sphere demo, a short run).
#[test]
fn demo_states_the_known_gap() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let o = shsdem(&[
        "demo",
        "--n",
        "128",
        "--out",
        out.to_str().unwrap(),
        "--strain-max",
        "0.05",
        "--wall-velocity",
        "0.02",
        "--quiet",
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("known gap: ") && stdout.contains("validation/prefactor_gap.md"),
        "{stdout}"
    );
}

#[test]
fn bad_inputs_name_the_problem_and_leave_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let p = small_packing(dir.path());
    let not_packing = dir.path().join("x.json");
    std::fs::write(&not_packing, "{\"hello\": 1}").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![dir.path().join("missing.json").display().to_string()],
            "missing.json",
        ),
        (vec![not_packing.display().to_string()], "x.json"),
        (
            vec![
                p.display().to_string(),
                "--wall-velocity".into(),
                "-0.01".into(),
            ],
            "wall_speed",
        ),
        (
            vec![p.display().to_string(), "--strain-max".into(), "0".into()],
            "strain_max",
        ),
        (
            vec![
                p.display().to_string(),
                "--strain-max".into(),
                "-0.1".into(),
            ],
            "strain_max",
        ),
    ];
    for (k, (args, needle)) in cases.into_iter().enumerate() {
        let out = dir.path().join(format!("out{k}"));
        let mut a: Vec<String> = vec!["compress".into()];
        a.extend(args);
        a.extend(["--out".into(), out.display().to_string(), "--quiet".into()]);
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = shsdem(&refs);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{a:?} succeeded");
        assert!(err.contains(needle), "{a:?}: {err}");
        assert!(!out.exists(), "{a:?} created {}", out.display());
    }
}

#[test]
fn ctrl_c_leaves_a_consistent_partial_output() {
    let dir = tempfile::tempdir().unwrap();
    let p = small_packing(dir.path());
    let out = dir.path().join("run");
    let child = common::compress_command(&p, &out, &["--strain-max", "0.9", "--quiet"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // wait until the run is under way (its staging directory beside the
    // output exists)
    let staging = dir.path().join(format!(".run.staging-{}", child.id()));
    let t0 = std::time::Instant::now();
    while !staging.exists() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let k = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let o = child.wait_with_output().unwrap();
    assert!(!o.status.success(), "an interrupted run exits non-zero");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("interrupted"), "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "interrupted");
    let reached = summary["strain_reached"].as_f64().unwrap();
    assert!(reached > 0.0 && reached < 0.9, "{reached}");
    let curve = std::fs::read_to_string(out.join("curve.csv")).unwrap();
    let rows = curve.lines().count() - 1;
    let last: Vec<&str> = curve.lines().last().unwrap().split(',').collect();
    let strain_last: f64 = last[2].parse().unwrap();
    assert!(
        (strain_last - reached).abs() < 1e-12,
        "{strain_last} vs {reached}"
    );
    assert!(rows > 1);
}
