//! Checkpoint and resume: a system saved mid-run (through JSON, as the
//! checkpoint file holds it) and restored into a system built from the
//! same inputs continues bit for bit — at 1 and 2 threads, across
//! neighbour rebuilds and bond failures; and `compress --resume` gives the
//! curve, events and readings of the uninterrupted run.

use crate::common;
use common::pressed_aggregate;
use shsdem::dem::laws::{LinearContactState, ParallelBondState};
use shsdem::dem::{Simulation, SolverParams, SystemState};

fn solver(threads: usize) -> SolverParams {
    SolverParams {
        threads,
        ..Default::default()
    }
}

/// Every persistent number of the system, as JSON (f64 written exactly).
fn fingerprint(s: &Simulation) -> String {
    serde_json::to_string(&s.save_state()).unwrap()
}

#[test]
fn restored_system_continues_bit_for_bit_at_one_and_two_threads() {
    for (save_threads, resume_threads) in [(1, 1), (1, 2), (2, 1)] {
        let (mut straight, _) = pressed_aggregate(400, solver(1));
        straight.run(6000).unwrap();
        let (mut first, _) = pressed_aggregate(400, solver(save_threads));
        first.run(3000).unwrap();
        let text = serde_json::to_string(&first.save_state()).unwrap();
        let saved: SystemState<LinearContactState, ParallelBondState> =
            serde_json::from_str(&text).unwrap();
        let (mut resumed, _) = pressed_aggregate(400, solver(resume_threads));
        resumed.restore_state(saved).unwrap();
        assert_eq!(resumed.step_count(), 3000);
        resumed.run(3000).unwrap();
        // the scene does what the test needs: rebuilds and failures after
        // the checkpoint
        assert!(straight.neighbor_builds() > first.neighbor_builds());
        let broken = |s: &Simulation| s.save_state().bonds.iter().filter(|b| !b.intact).count();
        assert!(
            broken(&straight) > broken(&first),
            "no failure after the checkpoint"
        );
        assert!(
            fingerprint(&resumed) == fingerprint(&straight),
            "threads {save_threads} -> {resume_threads}: the resumed run differs"
        );
    }
}

#[test]
fn a_checkpoint_of_another_system_is_refused_by_name() {
    let (first, _) = pressed_aggregate(400, solver(1));
    let (mut other, _) = pressed_aggregate(300, solver(1));
    let e = other
        .restore_state(first.save_state())
        .unwrap_err()
        .to_string();
    assert!(e.contains("particles 400") && e.contains("300"), "{e}");
}

// -- the command line

use common::shsdem;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn pack(dir: &Path) -> std::path::PathBuf {
    common::pack_file(dir, 256, 1, 200)
}

/// The run's arguments (the same for every run of a test).
const RUN: [&str; 7] = [
    "--strain-max",
    "0.1",
    "--wall-velocity",
    "0.02",
    "--quiet",
    "--bond-stress-at",
    "0.03,0.09",
];

/// `compress` of the test's run, with `extra` arguments.
fn compress_cmd(packing: &Path, out: &Path, extra: &[&str]) -> Command {
    let args: Vec<&str> = RUN.iter().chain(extra).copied().collect();
    common::compress_command(packing, out, &args)
}

fn compress(packing: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    compress_cmd(packing, out, extra)
        .output()
        .expect("run shsdem")
}

/// The outputs that must be bit-identical, and the summary's numbers
/// (its wall time left out).
fn outputs(dir: &Path) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = [
        "curve.csv",
        "events.csv",
        "bond_stress_0.030.csv",
        "bond_stress_0.090.csv",
    ]
    .iter()
    .map(|f| {
        (
            f.to_string(),
            std::fs::read_to_string(dir.join(f)).unwrap_or_else(|_| panic!("{f}")),
        )
    })
    .collect();
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for k in [
        "status",
        "E",
        "sigma_c",
        "strain_c",
        "lambda",
        "steps",
        "dt",
        "strain_reached",
        "z_c0",
    ] {
        v.push((k.to_string(), s[k].to_string()));
    }
    v
}

#[test]
fn compress_killed_mid_run_resumes_to_the_uninterrupted_result() {
    let tmp = tempfile::tempdir().unwrap();
    let p = pack(tmp.path());
    let straight = tmp.path().join("straight");
    let o = compress(&p, &straight, &["--threads", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // a run at 2 threads with checkpoints, killed once one exists
    let killed = tmp.path().join("killed");
    let ckpt = tmp.path().join("killed.checkpoint.json");
    let mut child = compress_cmd(
        &p,
        &killed,
        &["--threads", "2", "--checkpoint-every", "0.01"],
    )
    .stdout(Stdio::null())
    .stderr(Stdio::null())
    .spawn()
    .unwrap();
    let t0 = Instant::now();
    while !ckpt.exists() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(150));
    let _ = Command::new("kill")
        .args(["-KILL", &child.id().to_string()])
        .status();
    let status = child.wait().unwrap();
    assert!(
        !status.success(),
        "the run ended before the kill: make it longer"
    );
    assert!(!killed.exists(), "a killed run left its output directory");
    let cp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&ckpt).unwrap()).expect("a whole checkpoint");
    let at = cp["strain"].as_f64().unwrap();
    assert!(at > 0.0 && at < 0.1, "checkpoint at strain {at}");
    // resumed at 1 thread: the uninterrupted run's outputs, bit for bit
    let resumed = tmp.path().join("resumed");
    let o = shsdem(&[
        "compress",
        "--resume",
        ckpt.to_str().unwrap(),
        "--out",
        resumed.to_str().unwrap(),
        "--threads",
        "1",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("resuming"));
    assert_eq!(
        outputs(&resumed),
        outputs(&straight),
        "resumed from strain {at}"
    );
}

#[test]
fn resume_refuses_parameter_flags_and_foreign_files() {
    let tmp = tempfile::tempdir().unwrap();
    let p = pack(tmp.path());
    let out = tmp.path().join("run");
    let o = compress(&p, &out, &["--checkpoint-every", "0.04"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ckpt = tmp.path().join("run.checkpoint.json");
    assert!(
        ckpt.is_file(),
        "the last checkpoint stays after a completed run"
    );
    // a completed run's last checkpoint resumes to the same result
    let again = tmp.path().join("again");
    let o = shsdem(&[
        "compress",
        "--resume",
        ckpt.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(outputs(&again), outputs(&out));
    // parameters cannot change on resume
    let o = shsdem(&[
        "compress",
        "--resume",
        ckpt.to_str().unwrap(),
        "--out",
        tmp.path().join("x").to_str().unwrap(),
        "--strain-max",
        "0.2",
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("--strain-max") && e.contains("--resume"), "{e}");
    // an edited checkpoint is refused: its parameters would be recorded in
    // summary.json but not used (the solver state was computed from the
    // old ones); the old program resumed it
    let text = std::fs::read_to_string(&ckpt).unwrap();
    let cp: serde_json::Value = serde_json::from_str(&text).unwrap();
    let refused = |edit: &dyn Fn(&mut serde_json::Value), name: &str, wants: &[&str]| {
        let mut v = cp.clone();
        edit(&mut v);
        let file = tmp.path().join(format!("{name}.checkpoint.json"));
        std::fs::write(&file, serde_json::to_string_pretty(&v).unwrap()).unwrap();
        let o = shsdem(&[
            "compress",
            "--resume",
            file.to_str().unwrap(),
            "--out",
            tmp.path().join(name).to_str().unwrap(),
            "--quiet",
        ]);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{name}: {e}");
        for w in wants.iter().chain(&[file.to_str().unwrap()]) {
            assert!(e.contains(w), "{name}: the message lacks {w:?}: {e}");
        }
        assert!(
            !tmp.path().join(name).exists(),
            "{name}: an output was made"
        );
    };
    let edited = ["edited or damaged", "`checksum`"];
    refused(
        &|v| {
            let f = v["params"]["solver"]["dt_factor"].as_f64().unwrap();
            v["params"]["solver"]["dt_factor"] = serde_json::json!(f * 0.5);
        },
        "dt",
        &edited,
    );
    refused(
        &|v| {
            let e = v["params"]["bond"]["modulus"].as_f64().unwrap();
            v["params"]["bond"]["modulus"] = serde_json::json!(e * 2.0);
        },
        "modulus",
        &edited,
    );
    refused(
        &|v| v["packing"]["positions"][3][0] = serde_json::json!(0.5),
        "moved",
        &edited,
    );
    // the embedded packing is checked by the packing rules, even with a
    // checksum made to match
    refused(
        &|v| {
            v["packing"]["positions"][3] = v["packing"]["positions"][4].clone();
            v["checksum"] = serde_json::json!(shsdem::experiment::checkpoint::content_checksum(v));
        },
        "overlap",
        &["its `packing`", "overlap"],
    );
    refused(
        &|v| {
            v["format"] = serde_json::json!(1);
            v.as_object_mut().unwrap().remove("checksum");
        },
        "old",
        &["checkpoint format 1", "no checksum"],
    );
    // a file that is not a checkpoint is refused by name
    let o = shsdem(&[
        "compress",
        "--resume",
        p.to_str().unwrap(),
        "--out",
        tmp.path().join("y").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("not a compression checkpoint"), "{e}");
    // a bad interval names the flag
    let o = compress(&p, &tmp.path().join("z"), &["--checkpoint-every", "0"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--checkpoint-every"));
    assert!(
        !tmp.path().join("x").exists()
            && !tmp.path().join("y").exists()
            && !tmp.path().join("z").exists()
    );
}
