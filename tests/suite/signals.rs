//! Signals: SIGTERM stops a run like Ctrl-C, and a stop request is seen
//! within a row interval (not only between rows): the run writes its
//! outputs with status `interrupted` and exits non-zero.

use crate::common;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn small_packing(dir: &Path) -> std::path::PathBuf {
    common::pack_file(dir, 128, 2, 100)
}

/// A compression to strain 0.9 at 0.002 m/s with one row at the end
/// (~13 s in a release build on one core, ~0.07 of strain per second:
/// far longer than the test waits; at 0.01 m/s with rows 0.3 apart the
/// first row came within the 1 s the test waits).
fn spawn_long_run(p: &Path, out: &Path) -> Child {
    common::compress_command(
        p,
        out,
        &[
            "--strain-max",
            "0.9",
            "--wall-velocity",
            "0.002",
            "--output-interval",
            "0.9",
            "--threads",
            "1",
            "--quiet",
        ],
    )
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap()
}

/// Send `signal` once the run prints its specimen line... (the binary
/// prints it when stepping starts) plus `after`, and return the exit
/// output and how long the run took to stop after the signal.
fn signal_and_wait(
    mut child: Child,
    signal: &str,
    after: Duration,
) -> (std::process::Output, Duration) {
    use std::io::{BufRead, BufReader};
    let stdout = child.stdout.take().unwrap();
    let mut lines = BufReader::new(stdout).lines();
    let first = lines.next().expect("a specimen line").unwrap();
    assert!(first.starts_with("specimen:"), "{first}");
    std::thread::sleep(after);
    let k = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let t0 = Instant::now();
    let o = child.wait_with_output().unwrap();
    (o, t0.elapsed())
}

fn check_interrupted(out: &Path, o: &std::process::Output, took: Duration) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success(),
        "an interrupted run exits non-zero: {err}"
    );
    assert!(err.contains("interrupted"), "{err}");
    // one stop check (256 steps of 128 spheres) and the output files
    assert!(
        took < Duration::from_secs(10),
        "stopped {took:?} after the signal"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "interrupted");
    let reached = summary["strain_reached"].as_f64().unwrap();
    // stopped before the first scheduled row at 0.9
    assert!(reached > 0.0 && reached < 0.9, "{reached}");
    let curve = std::fs::read_to_string(out.join("curve.csv")).unwrap();
    let last: Vec<&str> = curve.lines().last().unwrap().split(',').collect();
    let strain_last: f64 = last[2].parse().unwrap();
    assert!(
        (strain_last - reached).abs() < 1e-12,
        "{strain_last} vs {reached}"
    );
}

#[test]
fn sigterm_mid_row_interval_writes_an_interrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let p = small_packing(dir.path());
    let out = dir.path().join("run");
    let child = spawn_long_run(&p, &out);
    let (o, took) = signal_and_wait(child, "-TERM", Duration::from_secs(1));
    check_interrupted(&out, &o, took);
}

#[test]
fn sigint_mid_row_interval_writes_an_interrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let p = small_packing(dir.path());
    let out = dir.path().join("run");
    let child = spawn_long_run(&p, &out);
    let (o, took) = signal_and_wait(child, "-INT", Duration::from_secs(1));
    check_interrupted(&out, &o, took);
}

/// A stand-in for the LAMMPS BPM peer: a venv whose `bin/lmp` answers `-h`
/// as LAMMPS 22 Jul 2025 with `bpm/sphere`, and otherwise writes its pid
/// and sleeps `secs` (a peer run that is still going when the signal comes).
fn fake_peer_venv(dir: &Path, secs: u32) -> std::path::PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let venv = dir.join("venv");
    std::fs::create_dir_all(venv.join("bin")).unwrap();
    let lmp = venv.join("bin/lmp");
    std::fs::write(
        &lmp,
        format!(
            "#!/bin/sh\n\
             if [ \"$1\" = \"-h\" ]; then\n\
             echo 'Large-scale Atomic/Molecular Massively Parallel Simulator - 22 Jul 2025'\n\
             echo '* Atom styles:'\n\
             echo '  atomic bond bpm/sphere sphere'\n\
             exit 0\n\
             fi\n\
             echo $$ > peer.pid\n\
             exec sleep {secs}\n"
        ),
    )
    .unwrap();
    std::fs::set_permissions(&lmp, std::fs::Permissions::from_mode(0o755)).unwrap();
    venv
}

/// `validate` forwards SIGINT and SIGTERM to the peer: the peer's process
/// is gone at once, the command ends within a few seconds saying
/// `interrupted`, and no native run is started (it stopped 2-7 s late,
/// after the peer's own end, and reported a 0-step native run). The peer
/// is a stand-in (no LAMMPS needed), sleeping 20 s: the old binary waited
/// for it.
#[test]
fn validate_forwards_signals_to_the_peer_and_reports_interrupted() {
    for signal in ["-TERM", "-INT"] {
        let dir = tempfile::tempdir().unwrap();
        let p = small_packing(dir.path());
        let venv = fake_peer_venv(dir.path(), 20);
        let out = dir.path().join("val");
        let child = Command::new(common::shsdem_bin())
            .args(["validate", "--peer", "lammps"])
            .arg(&p)
            .arg("--out")
            .arg(&out)
            .args(["--strain-max", "0.01", "--quiet"])
            .env("SHSDEM_PEERS_VENV", &venv)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let pid_file = out.join("lammps").join("peer.pid");
        let t0 = Instant::now();
        let peer_pid = loop {
            if let Some(pid) = std::fs::read_to_string(&pid_file)
                .ok()
                .and_then(|t| t.trim().parse::<u32>().ok())
            {
                break pid;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "the peer never started"
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        std::thread::sleep(Duration::from_millis(300));
        let k = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(k.success());
        let t1 = Instant::now();
        let o = child.wait_with_output().unwrap();
        let took = t1.elapsed();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{signal}: exit 0: {err}");
        assert!(
            err.contains("interrupted") && err.contains("signal"),
            "{signal}: {err}"
        );
        // SIGTERM to the peer's group at once, SIGKILL 2 s later
        assert!(
            took < Duration::from_secs(4),
            "{signal}: stopped after {took:?}"
        );
        let alive = Command::new("kill")
            .args(["-0", &peer_pid.to_string()])
            .stderr(Stdio::null())
            .status()
            .unwrap()
            .success();
        assert!(!alive, "{signal}: the peer (pid {peer_pid}) still runs");
        assert!(
            !out.join("native").join("summary.json").exists(),
            "{signal}: a native run was started after the signal"
        );
    }
}
