//! SIGKILL at chosen moments of a run into a directory holding a complete
//! earlier run: afterwards the directory holds the earlier run intact
//! (same files, same bytes), never a mixture; what killed runs leave
//! beside it is tidied by the next start.

use crate::common;
use common::shsdem;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A process id no process can have (above Linux's largest pid_max).
const DEAD_PID: u32 = 4_194_305;

fn small_packing(dir: &Path) -> std::path::PathBuf {
    common::pack_file(dir, 128, 2, 100)
}

/// Every file of `dir` with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

/// A complete short run into `out`.
fn complete_run(p: &Path, out: &Path) {
    let o = shsdem(&[
        "compress",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--strain-max",
        "0.01",
        "--wall-velocity",
        "0.05",
        "--threads",
        "1",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A long run into `out` (~20 s on one core, far past the last kill at
/// 3 s; to strain 0.9 at the default speed it took 2 s on a fast core and
/// stopped at 0.84 by the overlap check, so the test raced it): with a
/// dump, which is opened as the run starts, so a run writing into `out`
/// directly changes it at once.
fn spawn_long_run(p: &Path, out: &Path) -> Child {
    let args = [
        "--strain-max",
        "0.5",
        "--wall-velocity",
        "0.0005",
        "--dump-every",
        "50",
        "--output-interval",
        "0.0005",
        "--threads",
        "1",
        "--quiet",
    ];
    common::compress_command(p, out, &args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

fn kill9(mut child: Child) {
    let k = Command::new("kill")
        .args(["-KILL", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let status = child.wait().unwrap();
    assert!(!status.success(), "the run ended before it was killed");
}

/// Names in `parent` other than `keep`.
fn others(parent: &Path, keep: &[&str]) -> Vec<String> {
    std::fs::read_dir(parent)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect()
}

#[test]
fn sigkill_mid_run_leaves_the_earlier_run_intact() {
    let dir = tempfile::tempdir().unwrap();
    let p = small_packing(dir.path());
    let runs = dir.path().join("runs");
    std::fs::create_dir(&runs).unwrap();
    let out = runs.join("run");
    complete_run(&p, &out);
    let before = snapshot(&out);
    assert!(before.contains_key("summary.json") && before.contains_key("curve.csv"));
    // fixed kill moments after the start: while the specimen is built,
    // just after the first frames, well into the stepping
    for delay_ms in [150, 400, 900, 1800, 3000] {
        let child = spawn_long_run(&p, &out);
        std::thread::sleep(Duration::from_millis(delay_ms));
        kill9(child);
        let after = snapshot(&out);
        assert_eq!(
            after.keys().collect::<Vec<_>>(),
            before.keys().collect::<Vec<_>>(),
            "files changed by a run killed after {delay_ms} ms"
        );
        assert!(
            after == before,
            "bytes changed by a run killed after {delay_ms} ms"
        );
    }
    // a completed run replaces the directory and removes what the killed
    // runs left beside it
    complete_run(&p, &out);
    assert_eq!(others(&runs, &["run"]), Vec::<String>::new());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed");
    assert!(!out.join("dump.lammpstrj").exists());
}

#[test]
fn a_run_killed_between_the_renames_is_undone_at_the_next_start() {
    let dir = tempfile::tempdir().unwrap();
    let p = small_packing(dir.path());
    let runs = dir.path().join("runs");
    std::fs::create_dir(&runs).unwrap();
    let out = runs.join("run");
    complete_run(&p, &out);
    let before = snapshot(&out);
    // what a process killed between the two renames of its commit leaves:
    // the earlier run moved aside, its own complete staging directory
    let old = runs.join(format!(".run.old-{DEAD_PID}"));
    std::fs::rename(&out, &old).unwrap();
    let stale = runs.join(format!(".run.staging-{DEAD_PID}"));
    std::fs::create_dir(&stale).unwrap();
    std::fs::write(stale.join("curve.csv"), "step\n").unwrap();
    // the next run restores the earlier one as it starts; killed then, it
    // leaves that
    let child = spawn_long_run(&p, &out);
    let own = runs.join(format!(".run.staging-{}", child.id()));
    let t0 = Instant::now();
    while !own.exists() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(own.exists(), "no staging directory {}", own.display());
    kill9(child);
    assert!(snapshot(&out) == before, "the earlier run was not restored");
    assert!(!old.exists() && !stale.exists());
}

/// A short run into `out` that completes in about a second.
fn spawn_short_run(p: &Path, out: &Path) -> Child {
    let args = [
        "--strain-max",
        "0.03",
        "--wall-velocity",
        "0.05",
        "--threads",
        "1",
        "--quiet",
    ];
    common::compress_command(p, out, &args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// The kill test: SIGKILL at 20 pseudo-random moments (a fixed
/// seed) spread over twice the life of a short run, from before the
/// specimen exists to after the run ended, into a directory holding a
/// complete earlier run. After each, the directory holds the earlier run
/// byte for byte, or a complete new run (the file set of a new run and a
/// completed summary at the new strain) — never a mixture.
#[test]
fn sigkill_at_random_moments_leaves_old_or_complete_new_never_a_mixture() {
    let dir = tempfile::tempdir().unwrap();
    let p = small_packing(dir.path());
    let runs = dir.path().join("runs");
    std::fs::create_dir(&runs).unwrap();
    let out = runs.join("run");
    complete_run(&p, &out);
    let old = snapshot(&out);
    // how long a new run takes, and what it leaves
    let reference = runs.join("reference");
    let t0 = Instant::now();
    let status = spawn_short_run(&p, &reference).wait().unwrap();
    let duration = t0.elapsed();
    assert!(status.success());
    // a new run's files are those bytes, but for the wall time in its summary
    let new_run = snapshot(&reference);
    std::fs::remove_dir_all(&reference).unwrap();
    assert_ne!(new_run["curve.csv"], old["curve.csv"]);
    let mut rng: u64 = 0x9e37_79b9_7f4a_7c15;
    let (mut kept_old, mut got_new) = (0, 0);
    let mut current = old.clone();
    for k in 0..20 {
        rng = rng
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let fraction = (rng >> 11) as f64 / (1u64 << 53) as f64;
        // over 2 run times: a run killed later than the reference took
        // completes even when the machine is busier than when the
        // reference ran (at 1.3 all 20 kills once landed before the end)
        let delay = duration.mul_f64(2.0 * fraction);
        let mut child = spawn_short_run(&p, &out);
        std::thread::sleep(delay);
        let _ = Command::new("kill")
            .args(["-KILL", &child.id().to_string()])
            .status();
        let _ = child.wait();
        let after = snapshot(&out);
        if after == current {
            kept_old += 1;
            continue;
        }
        // not the earlier run: it must be a complete new one
        assert_eq!(
            after.keys().collect::<Vec<_>>(),
            new_run.keys().collect::<Vec<_>>(),
            "kill {k} after {delay:?}: another set of files"
        );
        for (name, bytes) in &after {
            if name != "summary.json" {
                assert!(
                    *bytes == new_run[name],
                    "kill {k} after {delay:?}: {name} is not the new run's (a mixture)"
                );
            }
        }
        let summary: serde_json::Value =
            serde_json::from_slice(&after["summary.json"]).expect("a whole summary.json");
        assert_eq!(summary["status"], "completed", "kill {k} after {delay:?}");
        let reached = summary["strain_reached"].as_f64().unwrap();
        // to within one step of the new run's strain_max
        assert!((reached - 0.03).abs() < 1e-5, "kill {k}: strain {reached}");
        got_new += 1;
        current = after;
    }
    // the moments covered both outcomes (the spread is over 2 run times)
    assert!(kept_old > 0 && got_new > 0, "old {kept_old}, new {got_new}");
    // the next start tidies what the killed runs left beside the directory
    complete_run(&p, &out);
    assert_eq!(others(&runs, &["run"]), Vec::<String>::new());
}

/// Issue 30, item 2: a run into the directory of an earlier run replaces
/// only what the program wrote there. The user's notes, a subfolder and
/// the input packing put into it stay (before, the whole directory was
/// replaced and they were gone); a file of the user's under the name of a
/// new output stays as NAME.earlier. A commit killed while it carried them
/// has them put back at the next start.
#[test]
fn a_new_run_replaces_only_the_files_the_program_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let p = small_packing(dir.path());
    let out = dir.path().join("run");
    complete_run(&p, &out);
    std::fs::write(out.join("notes.txt"), "my notes").unwrap();
    std::fs::create_dir(out.join("extra")).unwrap();
    std::fs::write(out.join("extra/f.txt"), "mine").unwrap();
    std::fs::copy(&p, out.join("input.json")).unwrap();
    // the earlier run had no dump: a user file of that name
    std::fs::write(out.join("dump.lammpstrj"), "user's").unwrap();
    let before = std::fs::read(out.join("summary.json")).unwrap();
    let o = shsdem(&[
        "compress",
        out.join("input.json").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--strain-max",
        "0.01",
        "--wall-velocity",
        "0.05",
        "--dump-every",
        "1000",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let after = snapshot_tree(&out);
    assert_eq!(after["notes.txt"], b"my notes");
    assert_eq!(after["extra/f.txt"], b"mine");
    assert_eq!(after["input.json"], std::fs::read(&p).unwrap());
    assert_eq!(after["dump.lammpstrj.earlier"], b"user's");
    assert!(after["dump.lammpstrj"].starts_with(b"ITEM: TIMESTEP"));
    assert_ne!(after["summary.json"], before, "the run's own files are new");
    assert!(!after.contains_key(".shsdem-kept"));
    let own = String::from_utf8(after[".shsdem-files"].clone()).unwrap();
    assert!(
        own.lines().any(|l| l == "curve.csv") && !own.contains("notes.txt"),
        "{own}"
    );

    // a commit killed after it carried the notes into its staging
    let stale = dir.path().join(format!(".run.staging-{DEAD_PID}"));
    std::fs::create_dir(&stale).unwrap();
    std::fs::rename(out.join("notes.txt"), stale.join("notes.txt")).unwrap();
    std::fs::write(stale.join(".shsdem-kept"), "notes.txt\tnotes.txt\n").unwrap();
    complete_run(&p, &out);
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"my notes");
    assert!(!stale.exists());
}

/// Issue 30, item 2: an output that is, or holds, the working directory
/// or the home directory is refused, and nothing changes (before,
/// `--out "$PWD"` inside an earlier run's directory replaced it, with the
/// input packing and the notes in it).
#[test]
fn an_output_holding_the_working_or_home_directory_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = small_packing(dir.path());
    let out = dir.path().join("run");
    complete_run(&p, &out);
    std::fs::copy(&p, out.join("g.json")).unwrap();
    std::fs::create_dir(out.join("sub")).unwrap();
    let before = snapshot_tree(dir.path());
    let compress = |cwd: &Path, target: &Path, home: &Path| {
        Command::new(env!("CARGO_BIN_EXE_shsdem"))
            .current_dir(cwd)
            .env("HOME", home)
            .arg("compress")
            .arg(out.join("g.json"))
            .args(["--strain-max", "0.01", "--quiet", "--out"])
            .arg(target)
            .output()
            .unwrap()
    };
    let elsewhere = dir.path().join("elsewhere");
    for (cwd, target, home, what) in [
        (
            out.clone(),
            out.clone(),
            elsewhere.clone(),
            "is the working directory",
        ),
        (
            out.join("sub"),
            out.clone(),
            elsewhere.clone(),
            "contains the working directory",
        ),
        (
            out.clone(),
            out.clone(),
            out.clone(),
            "is the working directory",
        ),
        (
            dir.path().to_path_buf(),
            out.clone(),
            out.join("sub"),
            "contains the home directory",
        ),
    ] {
        let o = compress(&cwd, &target, &home);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains(what), "{what}: {err}");
        assert!(snapshot_tree(dir.path()) == before, "{what}: files changed");
    }
}

/// Every file under `dir` (relative names) with its bytes.
fn snapshot_tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}
