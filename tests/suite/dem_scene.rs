//! The `shsdem scene` command end to end.

use std::path::Path;
use std::process::Command;

fn scene(path: &Path, out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_shsdem"))
        .arg("scene")
        .arg(path)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn example_scene_breaks_the_bond_in_tension() {
    let dir = tempfile::tempdir().unwrap();
    let ex = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/two_bonded_spheres.json");
    let o = scene(&ex, dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fin: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("final.json")).unwrap())
            .unwrap();
    assert_eq!(fin["status"], "ok");
    assert_eq!(fin["broken_bonds"], 1);
    assert_eq!(fin["bonds"][0]["failure_mode"], "tension");
    let ev = &fin["failure_events"][0];
    // Pulled at 0.01 m/s from contact: breaks at a stretch of 0.2 R = 2 mm, t = 0.2 s
    // (within one step: dt = 1.4e-4 s).
    let t = ev["time"].as_f64().unwrap();
    let dt = fin["dt"].as_f64().unwrap();
    assert!(t >= 0.2 - 1e-9 && t < 0.2 + 1.01 * dt, "t = {t}");
    let traj = std::fs::read_to_string(dir.path().join("trajectory.csv")).unwrap();
    let lines: Vec<&str> = traj.lines().collect();
    assert_eq!(lines[0], "step,time,id,x,y,z,vx,vy,vz,wx,wy,wz");
    assert_eq!(lines.len(), 1 + 1 + 2000 / 50); // header, step 0, every 50 steps
}

#[test]
fn bad_input_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            r#"{"particles": [{"position": [0.5,0.5,0.5], "radius": 0.01, "colour": 1}], "steps": 1}"#,
            "colour",
        ),
        (
            r#"{"particles": [{"position": [0.5,0.5,0.5]}], "steps": 1}"#,
            "radius",
        ),
        (
            r#"{"particles": [{"position": [0.5,0.5,0.5], "radius": 0.01}]}"#,
            "steps",
        ),
        (
            r#"{"particles": [{"position": [0.5,0.5,0.5], "radius": 0.01}], "steps": 1, "material": {"restitution": 2.0}}"#,
            "restitution",
        ),
        (
            r#"{"particles": [{"position": [0.5,0.5,0.5], "radius": 0.01}], "steps": 1, "solver": {"dt_factr": 0.2}}"#,
            "dt_factr",
        ),
    ];
    for (k, (text, field)) in cases.iter().enumerate() {
        let p = dir.path().join(format!("bad{k}.json"));
        std::fs::write(&p, text).unwrap();
        let o = scene(&p, &dir.path().join(format!("out{k}")));
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(field), "case {k}: {err}");
        assert!(!dir.path().join(format!("out{k}/final.json")).exists());
    }
}

#[test]
fn unstable_scene_keeps_last_good_state() {
    let dir = tempfile::tempdir().unwrap();
    // Two spheres colliding head-on with a time step 10x the default factor's limit.
    let text = r#"{
      "particles": [
        {"position": [0.48, 0.5, 0.5], "radius": 0.01, "velocity": [1.0, 0, 0]},
        {"position": [0.52, 0.5, 0.5], "radius": 0.01, "velocity": [-1.0, 0, 0]}
      ],
      "bonds": {"gap_ratio": null},
      "solver": {"dt_factor": 6.0},
      "steps": 1000, "output_interval": 1
    }"#;
    let p = dir.path().join("unstable.json");
    std::fs::write(&p, text).unwrap();
    let o = scene(&p, &dir.path().join("out"));
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("unstable") && err.contains("dt_factor"),
        "{err}"
    );
    let fin: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/final.json")).unwrap())
            .unwrap();
    assert_eq!(fin["status"], "unstable");
    assert!(fin["message"].as_str().unwrap().contains("check"));
    // the saved state is finite (the last good snapshot)
    for p in fin["particles"].as_array().unwrap() {
        for c in p["position"].as_array().unwrap() {
            assert!(c.as_f64().unwrap().is_finite());
        }
    }
}
