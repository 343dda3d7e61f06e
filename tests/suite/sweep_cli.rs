//! `shsdem sweep`: cases run and recorded, resumable after a kill, a
//! changed file reruns only what changed, a failing case does not stop the
//! others, identical cases run once, `--case` and `--emit slurm`.

use crate::common;
use common::shsdem;
use std::path::Path;

/// Tiny cases (N = 128, 100 passes, to strain 0.04): ~1 s each.
const SWEEP: &str = r#"
[sweep]
name = "t"
[defaults]
n = 128
passes = 100
seeds = [1, 2]
[defaults.params]
compression.strain_max = 0.04
compression.wall_speed = 0.02
[[group]]
name = "points"
points = [[0.3, 0.13], [0.35, 0.13]]
[[group]]
name = "soft"
points = [[0.3, 0.13]]
seeds = [1]
[[group.variant]]
label = "soft"
params = { material = { bond_modulus = 5e6 } }
[[group.variant]]
label = "table1"
params = { material = { bond_modulus = 1e7 } }
"#;

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(args: &[&str]) -> (bool, String) {
    let o = shsdem(args);
    let text = format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert_ne!(o.status.code(), Some(101), "panic: {text}");
    (o.status.success(), text)
}

fn records(out: &Path) -> Vec<serde_json::Value> {
    let mut v: Vec<serde_json::Value> = std::fs::read_dir(out.join("cases"))
        .unwrap()
        .flatten()
        .filter(|e| !e.file_name().to_string_lossy().starts_with('.'))
        .map(|e| {
            serde_json::from_str(&std::fs::read_to_string(e.path().join("record.json")).unwrap())
                .unwrap()
        })
        .collect();
    v.sort_by_key(|r| r["case"]["index"].as_u64());
    v
}

/// The directory of the case whose record has index `k`.
fn case_dir(out: &Path, k: u64) -> std::path::PathBuf {
    std::fs::read_dir(out.join("cases"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| {
            std::fs::read_to_string(p.join("record.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                .is_some_and(|r| r["case"]["index"] == k)
        })
        .unwrap_or_else(|| panic!("no case {k} in {}", out.display()))
}

/// A PID that ran a moment ago and no longer does.
fn dead_pid() -> u32 {
    let mut c = std::process::Command::new("true").spawn().unwrap();
    let pid = c.id();
    c.wait().unwrap();
    pid
}

fn mtime(p: &Path) -> std::time::SystemTime {
    std::fs::metadata(p).unwrap().modified().unwrap()
}

#[test]
fn sweep_runs_resumes_and_reruns_only_changes() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "s.toml", SWEEP);
    let out = dir.path().join("out");
    let (ok, text) = run(&[
        "sweep",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(ok, "{text}");
    let recs = records(&out);
    assert_eq!(recs.len(), 6, "2 points x 2 seeds + 2 variants");
    for r in &recs {
        assert!(r["error"].is_null(), "{r}");
        let m = &r["measured"];
        assert!(m["e_tangent"].as_f64().unwrap() > 0.0, "{m}");
        assert!(m["nu_c0"].as_f64().unwrap() > 0.0);
    }
    // the soft variant is softer (E linear in E_b)
    let e = |k: usize| recs[k]["measured"]["e_tangent"].as_f64().unwrap();
    assert!(e(4) < 0.7 * e(5), "soft {} vs table1 {}", e(4), e(5));
    // packings shared by the cases that need them: 4 distinct for 6 cases
    let packs = std::fs::read_dir(out.join("packings"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".json"))
        .count();
    assert_eq!(packs, 4);

    // a killed run: one case directory gone, a staging directory of a
    // process that no longer runs left (the old naming, PID only, too)
    let victim = case_dir(&out, 1);
    std::fs::remove_dir_all(&victim).unwrap();
    let dead = dead_pid();
    let left = [
        out.join(format!(
            "cases/.staging-{}~{dead}@{}",
            victim.file_name().unwrap().to_string_lossy(),
            shsdem::ownership::host_name()
        )),
        out.join(format!("cases/.staging-c0001-x-{dead}")),
    ];
    for d in &left {
        std::fs::create_dir_all(d).unwrap();
    }
    let keep = case_dir(&out, 0);
    let t0 = mtime(&keep.join("record.json"));
    let (ok, text) = run(&[
        "sweep",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    assert!(
        text.contains("1 run now") && text.contains("5 skipped"),
        "{text}"
    );
    assert!(victim.join("record.json").exists());
    for d in &left {
        assert!(!d.exists(), "{} left", d.display());
    }
    assert_eq!(
        mtime(&keep.join("record.json")),
        t0,
        "complete case untouched"
    );

    // a changed variant reruns only its case
    let changed = SWEEP.replace("bond_modulus = 5e6", "bond_modulus = 6e6");
    let cfg2 = write(dir.path(), "s2.toml", &changed);
    let (ok, text) = run(&[
        "sweep",
        cfg2.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    assert!(
        text.contains("1 run now") && text.contains("5 skipped"),
        "{text}"
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(m["cases"].as_array().unwrap().len(), 6);
}

#[test]
fn failing_case_is_recorded_and_others_complete() {
    let dir = tempfile::tempdir().unwrap();
    // a platen so slow that the run would take more steps than the limit:
    // refused when the case starts (after its packing), the other runs
    let text = r#"
[defaults]
n = 128
passes = 50
[defaults.params]
compression.strain_max = 0.02
compression.wall_speed = 0.02
[[group]]
name = "g"
points = [[0.3, 0.13]]
[[group.variant]]
label = "ok"
[[group.variant]]
label = "slow"
params = { compression = { wall_speed = 1e-12 } }
"#;
    let cfg = write(dir.path(), "f.toml", text);
    let out = dir.path().join("out");
    let o = shsdem(&[
        "sweep",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success(),
        "a failed case makes the exit non-zero: {stderr}"
    );
    assert!(stderr.contains("1 of 2 cases failed"), "{stderr}");
    // issue 30, item 7: why, one line on stderr even with --quiet and no
    // terminal
    let line = stderr
        .lines()
        .find(|l| l.starts_with("case 1 (") && l.contains("failed:"))
        .unwrap_or_else(|| panic!("no failure line in {stderr}"));
    assert!(line.contains("refusing a run"), "{line}");
    let recs = records(&out);
    assert!(recs[0]["error"].is_null());
    let err = recs[1]["error"].as_str().unwrap();
    assert!(err.contains("wall_speed"), "{err}");
}

/// Issue 30, item 7: what the sampler would refuse, and values of the
/// wrong type, are refused when the file is read, naming the group and
/// the key; nothing is written.
#[test]
fn bad_sweep_entries_are_refused_by_group_and_key_when_read() {
    let dir = tempfile::tempdir().unwrap();
    for (body, needles) in [
        ("points = [[0.3, -1.0]]", vec!["group 'g'", "tau", "-1"]),
        ("points = [[0.9, 0.13]]", vec!["group 'g'", "phi", "0.9"]),
        (
            "points = [[0.3, 0.13]]\nn = 8",
            vec!["group 'g'", "n = 8", "more spheres"],
        ),
        (
            "points = [[0.3, 0.13]]\npasses = 99999999999",
            vec!["group 'g'", "passes"],
        ),
        (
            "points = [[0.3, 0.13, 0.5]]",
            vec!["group 'g'", "points[0]", "pair"],
        ),
        (
            "points = [[0.3, 0.13]]\nn = 64.5",
            vec!["group 'g'", "n = 64.5", "whole number"],
        ),
        (
            "points = [[0.3, 0.13]]\npasses = -3",
            vec!["group 'g'", "passes = -3"],
        ),
        (
            "points = [[0.3, 0.13]]\n[[group]]\nname = \"g\"\npoints = [[0.3, 0.14]]",
            vec!["group[1].name", "two groups of one name"],
        ),
    ] {
        let cfg = write(
            dir.path(),
            "bad.toml",
            &format!("[[group]]\nname = \"g\"\n{body}\n"),
        );
        let out = dir.path().join("out");
        for extra in [&["--dry-run"][..], &[]] {
            let mut args = vec![
                "sweep",
                cfg.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ];
            args.extend_from_slice(extra);
            let o = shsdem(&args);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{body}: {err}");
            for n in &needles {
                assert!(err.contains(n), "{body}: no {n:?} in {err}");
            }
            assert!(!out.exists(), "{body}: {} written", out.display());
        }
    }
}

#[test]
fn identical_cases_run_once_and_case_k_runs_alone() {
    let dir = tempfile::tempdir().unwrap();
    let text = r#"
[defaults]
n = 128
passes = 50
[defaults.params]
compression.strain_max = 0.02
compression.wall_speed = 0.02
[[group]]
name = "a"
points = [[0.3, 0.13]]
[[group]]
name = "b"
points = [[0.3, 0.13], [0.35, 0.13]]
"#;
    let cfg = write(dir.path(), "d.toml", text);
    let out = dir.path().join("out");
    // case 2 alone
    let (ok, msg) = run(&[
        "sweep",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--case",
        "2",
    ]);
    assert!(ok, "{msg}");
    assert_eq!(records(&out).len(), 1);
    assert_eq!(records(&out)[0]["case"]["index"], 2);
    let (ok, msg) = run(&[
        "sweep",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--case",
        "3",
    ]);
    assert!(!ok && msg.contains("valid: 0 to 2"), "{msg}");
    // case 1 is case 0's twin (same hash): run alone after case 0 (a Slurm
    // task), it is copied, not rerun (a rerun would differ at least in its
    // measured wall seconds)
    for k in ["0", "1"] {
        let (ok, msg) = run(&[
            "sweep",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--case",
            k,
        ]);
        assert!(ok, "{msg}");
    }
    let recs = records(&out);
    assert_eq!(recs.len(), 3);
    assert_eq!(recs[0]["measured"], recs[1]["measured"]);
    assert_eq!(recs[1]["case"]["index"], 1);
    // the rest (nothing left): a full run keeps them
    let (ok, msg) = run(&[
        "sweep",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{msg}");
    let recs = records(&out);
    assert_eq!(recs.len(), 3);
    assert_eq!(recs[0]["case"]["hash"], recs[1]["case"]["hash"]);
    assert_eq!(recs[0]["measured"], recs[1]["measured"]);
    assert_eq!(recs[1]["case"]["group"], "b");
}

/// Twins by resolved inputs within one sweep: variants of two groups that
/// both equal the default protocol, one leaving the wall speed to the
/// defaults and one spelling it out (other tables, other hashes), run once;
/// the other is copied (a rerun would differ at least in its measured wall
/// seconds). A variant with another speed runs.
#[test]
fn variants_that_resolve_alike_run_once() {
    let dir = tempfile::tempdir().unwrap();
    let text = r#"
[defaults]
n = 128
passes = 50
[defaults.params]
compression.strain_max = 0.02
compression.wall_speed = 0.02
[[group]]
name = "speed"
points = [[0.3, 0.13]]
[[group.variant]]
label = "v0.02"
params = { compression = { wall_speed = 0.02 } }
[[group.variant]]
label = "v0.04"
params = { compression = { wall_speed = 0.04 } }
[[group]]
name = "damping"
points = [[0.3, 0.13]]
[[group.variant]]
label = "d0"
params = { solver = { local_damping = 0.0 } }
"#;
    let cfg = write(dir.path(), "t.toml", text);
    let out = dir.path().join("out");
    let (ok, msg) = run(&[
        "sweep",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{msg}");
    let recs = records(&out);
    assert_eq!(recs.len(), 3);
    assert_ne!(recs[0]["case"]["hash"], recs[2]["case"]["hash"]);
    assert_eq!(
        recs[0]["measured"], recs[2]["measured"],
        "d0 copied from v0.02"
    );
    assert_eq!(recs[2]["case"]["group"], "damping");
    assert_ne!(recs[0]["measured"], recs[1]["measured"], "v0.04 ran");
}

#[test]
fn emit_slurm_writes_an_array_of_case_tasks() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "s.toml", SWEEP);
    let out = dir.path().join("out dir");
    let emit = |extra: &[&str]| {
        let mut args = vec![
            "sweep",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--emit",
            "slurm",
        ];
        args.extend_from_slice(extra);
        run(&args)
    };
    let (ok, msg) = emit(&[
        "--sbatch",
        "time=02:00:00",
        "--sbatch",
        "account=proj 42",
        "--then-report",
    ]);
    assert!(ok, "{msg}");
    let script = std::fs::read_to_string(out.join("sweep.slurm")).unwrap();
    assert!(script.starts_with("#!/bin/bash\n"), "{script}");
    let directive = |script: &str, key: &str| {
        script
            .lines()
            .find_map(|l| l.strip_prefix(&format!("#SBATCH --{key}=")))
            .unwrap_or_else(|| panic!("no --{key} in\n{script}"))
            .to_string()
    };
    assert_eq!(directive(&script, "array"), "0-5");
    assert_eq!(directive(&script, "cpus-per-task"), "1");
    assert_eq!(directive(&script, "time"), "02:00:00");
    assert_eq!(directive(&script, "account"), "\"proj 42\"");
    assert_eq!(directive(&script, "open-mode"), "append");
    let out_abs = std::path::absolute(&out).unwrap();
    assert_eq!(
        directive(&script, "output"),
        format!("\"{}/slurm/%A_%a.out\"", out_abs.display()),
        "the log path quoted (it has a space)"
    );
    // the tasks read a frozen copy of the sweep, not the file a user edits
    let exec = script.lines().find(|l| l.starts_with("exec ")).unwrap();
    assert!(exec.contains(" sweep ") && exec.contains("--case \"$SLURM_ARRAY_TASK_ID\""));
    let frozen = exec
        .split('\'')
        .find(|w| w.contains("/slurm/sweep-") && w.ends_with(".toml"))
        .unwrap_or_else(|| panic!("no frozen sweep in {exec}"));
    assert_eq!(std::fs::read_to_string(frozen).unwrap(), SWEEP);
    assert!(!exec.contains(cfg.to_str().unwrap()), "{exec}");
    // the report job and the script that submits both
    let report = std::fs::read_to_string(out.join("report.slurm")).unwrap();
    assert!(report.contains(" report '"), "{report}");
    assert_eq!(directive(&report, "time"), "02:00:00");
    let submit = std::fs::read_to_string(out.join("submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterany:"), "{submit}");
    assert!(msg.contains("submit.sh"), "{msg}");
    assert!(
        !out.join("cases").read_dir().unwrap().any(|_| true),
        "nothing run"
    );
    // site options the array sets itself are refused by name
    let (ok, msg) = emit(&["--sbatch", "array=0-3"]);
    assert!(
        !ok && msg.contains("--sbatch") && msg.contains("array"),
        "{msg}"
    );

    // two cases done: the array holds the other four only
    for k in ["1", "4"] {
        let (ok, msg) = run(&[
            "sweep",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--case",
            k,
            "--quiet",
        ]);
        assert!(ok, "{msg}");
    }
    let (ok, msg) = emit(&[]);
    assert!(ok, "{msg}");
    let script = std::fs::read_to_string(out.join("sweep.slurm")).unwrap();
    assert_eq!(directive(&script, "array"), "0,2-3,5");
}

/// `--reuse`: a case spelled with an explicit default (another hash) is
/// the same case as one that leaves it out, and is copied from the other
/// sweep with its measurements; a case with other inputs is run.
#[test]
fn reuse_copies_twins_with_the_same_resolved_inputs_from_another_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let a_cfg = write(
        tmp.path(),
        "a.toml",
        r#"
[sweep]
name = "a"
[defaults]
n = 128
passes = 100
seeds = [1]
[defaults.params]
compression.strain_max = 0.03
compression.wall_speed = 0.02
[[group]]
name = "points"
points = [[0.3, 0.13]]
"#,
    );
    let b_cfg = write(
        tmp.path(),
        "b.toml",
        r#"
[sweep]
name = "b"
[defaults]
n = 128
passes = 100
seeds = [1]
[defaults.params]
compression.strain_max = 0.03
compression.wall_speed = 0.02
[[group]]
name = "r_b"
points = [[0.3, 0.13]]
[[group.variant]]
label = "rb0.5"
params = { material = { bond_radius_ratio = 0.5 } }
[[group.variant]]
label = "rb0.4"
params = { material = { bond_radius_ratio = 0.4 } }
"#,
    );
    let (a, b) = (tmp.path().join("A"), tmp.path().join("B"));
    let (ok, _) = run(&[
        "sweep",
        a_cfg.to_str().unwrap(),
        "--out",
        a.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(ok);
    let (ok, text) = run(&[
        "sweep",
        b_cfg.to_str().unwrap(),
        "--out",
        b.to_str().unwrap(),
        "--reuse",
        a.to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    assert!(
        text.contains("1 complete cases with the same inputs copied"),
        "{text}"
    );
    assert!(text.contains("1 run now"), "{text}");
    let (ra, rb) = (records(&a), records(&b));
    let find = |rs: &[serde_json::Value], v: &str| {
        rs.iter()
            .find(|r| r["case"]["variant"] == v)
            .unwrap_or_else(|| panic!("no {v}"))
            .clone()
    };
    let (base, copy, other) = (find(&ra, "base"), find(&rb, "rb0.5"), find(&rb, "rb0.4"));
    // the copy carries the original's measurements (wall seconds included)
    // under its own case, hash and directory
    assert_eq!(copy["measured"], base["measured"]);
    assert_ne!(copy["case"]["hash"], base["case"]["hash"]);
    assert_eq!(copy["case"]["group"], "r_b");
    assert_ne!(
        other["measured"]["e_tangent"],
        base["measured"]["e_tangent"]
    );
}

/// A file that runs another's groups under an overlay: the cases carry
/// the overlay, the manifest stands alone (the report reads it), and an
/// empty overlay reproduces the base's cases so `--reuse` copies them.
#[test]
fn a_base_file_runs_another_sweep_under_an_overlay() {
    let tmp = tempfile::tempdir().unwrap();
    let base = r#"
[sweep]
name = "base"
[defaults]
n = 128
passes = 100
seeds = [1]
[defaults.params]
compression.strain_max = 0.03
compression.wall_speed = 0.02
[[group]]
name = "points"
points = [[0.3, 0.13]]
"#;
    std::fs::create_dir(tmp.path().join("studies")).unwrap();
    write(tmp.path(), "base.toml", base);
    let fast = write(
        tmp.path(),
        "studies/fast.toml",
        r#"
[sweep]
name = "fast"
[[base]]
file = "../base.toml"
params = { compression = { wall_speed = 0.04 } }
"#,
    );
    let same = write(tmp.path(), "same.toml", "[[base]]\nfile = \"base.toml\"\n");
    let (a, f, s) = (
        tmp.path().join("A"),
        tmp.path().join("F"),
        tmp.path().join("S"),
    );
    let base_cfg = tmp.path().join("base.toml");
    for (cfg, out) in [(&base_cfg, &a), (&fast, &f)] {
        let (ok, text) = run(&[
            "sweep",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(ok, "{text}");
    }
    let (ra, rf) = (records(&a), records(&f));
    assert_eq!(rf.len(), 1);
    let case: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            std::fs::read_dir(f.join("cases"))
                .unwrap()
                .flatten()
                .find(|e| !e.file_name().to_string_lossy().starts_with('.'))
                .unwrap()
                .path()
                .join("case.json"),
        )
        .unwrap(),
    )
    .unwrap();
    assert_eq!(case["params"]["compression"]["wall_speed"], 0.04, "{case}");
    assert_eq!(case["params"]["compression"]["strain_max"], 0.03, "{case}");
    // a faster platen: fewer steps to the same strain
    assert!(
        rf[0]["measured"]["steps"].as_u64().unwrap() < ra[0]["measured"]["steps"].as_u64().unwrap()
    );
    // the manifest holds the resolved sweep, not a reference to base.toml
    let manifest = std::fs::read_to_string(f.join("sweep.json")).unwrap();
    assert!(!manifest.contains("base.toml"), "{manifest}");
    let (ok, text) = run(&["report", f.to_str().unwrap()]);
    assert!(ok, "{text}");
    assert!(
        std::fs::read_to_string(f.join("report.md"))
            .unwrap()
            .contains("1 complete"),
        "report"
    );
    // an empty overlay is the base itself: its case is copied, not rerun
    let (ok, text) = run(&[
        "sweep",
        same.to_str().unwrap(),
        "--out",
        s.to_str().unwrap(),
        "--reuse",
        a.to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    assert!(
        text.contains("1 complete cases with the same inputs copied"),
        "{text}"
    );
    assert_eq!(records(&s)[0]["measured"], ra[0]["measured"]);
}

/// Eight tiny cases (2 points x 4 seeds), ~1 s each.
const EIGHT: &str = r#"
[sweep]
name = "shared"
[defaults]
n = 128
passes = 100
seeds = [1, 2, 3, 4]
[defaults.params]
compression.strain_max = 0.04
compression.wall_speed = 0.02
[[group]]
name = "points"
points = [[0.3, 0.13], [0.35, 0.13]]
"#;

fn run_now(text: &str) -> usize {
    text.lines()
        .find_map(|l| {
            l.split_once(" run now,")
                .map(|(n, _)| n.trim().parse().unwrap())
        })
        .unwrap_or_else(|| panic!("no 'run now' in {text}"))
}

/// What a sweep directory's cases/ holds besides case directories.
fn leftovers(out: &Path) -> Vec<String> {
    std::fs::read_dir(out.join("cases"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect()
}

/// Issue 30, item 1: three sweep processes on one directory at once (what
/// a Slurm array or two terminals do), with dry runs while they run. Every
/// case is run exactly once, by one of them, and completes whole; nothing
/// is left behind. Before the claims, each start removed the others'
/// staging (cases recorded without case.json, failed, or aborted), and
/// every process ran every case.
#[test]
fn concurrent_sweeps_share_a_directory_and_run_every_case_once() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "e.toml", EIGHT);
    let out = dir.path().join("out");
    let spawn = || {
        std::process::Command::new(env!("CARGO_BIN_EXE_shsdem"))
            .args([
                "sweep",
                cfg.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--jobs",
                "1",
            ])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let children: Vec<_> = (0..3).map(|_| spawn()).collect();
    let mut dry_runs = 0;
    let t0 = std::time::Instant::now();
    while out.join("sweep.json").exists() || t0.elapsed().as_secs() < 2 {
        let (ok, text) = run(&[
            "sweep",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--dry-run",
        ]);
        assert!(ok, "dry run: {text}");
        dry_runs += 1;
        let done = text.lines().filter(|l| l.contains("  done  ")).count();
        if done == 8 || t0.elapsed().as_secs() > 120 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(150));
    }
    let mut total = 0;
    for c in children {
        let o = c.wait_with_output().unwrap();
        let text = format!(
            "{}\n{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(o.status.success(), "{text}");
        total += run_now(&text);
    }
    assert!(
        dry_runs >= 2,
        "the dry runs ran beside the sweeps ({dry_runs})"
    );
    assert_eq!(total, 8, "every case run once, by one process");
    let recs = records(&out);
    assert_eq!(recs.len(), 8);
    for (k, r) in recs.iter().enumerate() {
        assert_eq!(r["case"]["index"], k as u64);
        assert!(r["error"].is_null(), "{r}");
        let d = case_dir(&out, k as u64);
        for f in ["case.json", "record.json", "curve.csv", "summary.json"] {
            assert!(d.join(f).is_file(), "{} lacks {f}", d.display());
        }
    }
    assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
}

/// Issue 30, items 5 and 1: a case interrupted mid-run (SIGINT, as a
/// Slurm preemption's SIGTERM) leaves its checkpoint; the next run
/// continues from it, and its curve is the uninterrupted run's, byte for
/// byte.
#[test]
fn an_interrupted_case_continues_from_its_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let text = EIGHT
        .replace("seeds = [1, 2, 3, 4]", "seeds = [1]")
        .replace("[[0.3, 0.13], [0.35, 0.13]]", "[[0.3, 0.13]]")
        .replace("strain_max = 0.04", "strain_max = 0.2");
    let cfg = write(dir.path(), "one.toml", &text);
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let (ok, msg) = run(&[
        "sweep",
        cfg.to_str().unwrap(),
        "--out",
        b.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(ok, "{msg}");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_shsdem"))
        .args([
            "sweep",
            cfg.to_str().unwrap(),
            "--out",
            a.to_str().unwrap(),
            "--quiet",
            // a checkpoint every 0.05 strain whatever the wall time (the
            // default waits 2 min, longer than this case)
            "--checkpoint-minutes",
            "0",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let resume = || {
        std::fs::read_dir(a.join("cases"))
            .ok()?
            .flatten()
            .find(|e| e.file_name().to_string_lossy().starts_with(".resume-"))
            .map(|e| e.path())
    };
    let t0 = std::time::Instant::now();
    while resume().is_none() {
        assert!(t0.elapsed().as_secs() < 60, "no checkpoint written");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: signalling our own child
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let o = child.wait_with_output().unwrap();
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && msg.contains("interrupted"), "{msg}");
    assert!(resume().is_some(), "the checkpoint stays");
    assert!(
        records(&a).is_empty(),
        "an interrupted case is not recorded"
    );
    let (ok, msg) = run(&["sweep", cfg.to_str().unwrap(), "--out", a.to_str().unwrap()]);
    assert!(ok, "{msg}");
    assert!(
        msg.contains("continues from its checkpoint at strain"),
        "{msg}"
    );
    assert!(
        resume().is_none(),
        "the checkpoint goes with the case's end"
    );
    assert_eq!(
        std::fs::read(case_dir(&a, 0).join("curve.csv")).unwrap(),
        std::fs::read(case_dir(&b, 0).join("curve.csv")).unwrap(),
        "resumed curve = uninterrupted curve"
    );
}

/// Issue 30, items 6 and 9: a case is found by its group, label and hash,
/// not its position: a group added before it (every index moves) reruns
/// nothing, and directories an earlier version named by index are taken
/// over. A finished case whose curve.csv is gone runs again; a packing
/// file replaced by another is refused by name.
#[test]
fn cases_are_found_by_name_not_position_and_stale_files_are_caught() {
    let dir = tempfile::tempdir().unwrap();
    let two = EIGHT.replace("seeds = [1, 2, 3, 4]", "seeds = [1]");
    let cfg = write(dir.path(), "two.toml", &two);
    let out = dir.path().join("out");
    let sweep = |cfg: &Path| {
        run(&[
            "sweep",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let (ok, msg) = sweep(&cfg);
    assert!(ok && run_now(&msg) == 2, "{msg}");
    // a group before the others: indices 0, 1 become 1, 2
    let moved = two.replace(
        "[[group]]\nname = \"points\"",
        "[[group]]\nname = \"first\"\npoints = [[0.3, 0.14]]\n[[group]]\nname = \"points\"",
    );
    let cfg2 = write(dir.path(), "moved.toml", &moved);
    let (ok, msg) = sweep(&cfg2);
    assert!(ok, "{msg}");
    assert!(run_now(&msg) == 1 && msg.contains("2 skipped"), "{msg}");
    assert_eq!(records(&out).len(), 3);
    // directories of an earlier version, named cINDEX-LABEL-HASH
    for k in 0..3 {
        let d = case_dir(&out, k);
        let name = d.file_name().unwrap().to_string_lossy().into_owned();
        let (_group, rest) = name.split_once('-').unwrap();
        std::fs::rename(&d, out.join("cases").join(format!("c{k:04}-{rest}"))).unwrap();
    }
    let (ok, msg) = sweep(&cfg2);
    assert!(ok, "{msg}");
    assert!(
        run_now(&msg) == 0 && msg.contains("3 case directories named"),
        "{msg}"
    );
    let d = case_dir(&out, 2);
    assert!(
        d.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("points-")
    );
    // a finished case without its curve is not finished
    std::fs::remove_file(d.join("curve.csv")).unwrap();
    let (ok, msg) = sweep(&cfg2);
    assert!(ok && run_now(&msg) == 1, "{msg}");
    assert!(d.join("curve.csv").is_file());
    // a packing replaced by another file: the cases that need it fail,
    // naming it, and the file is left as it is
    let packs = out.join("packings");
    let json: Vec<_> = std::fs::read_dir(&packs)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    let (p0, p1) = (&json[0], &json[1]);
    std::fs::copy(p1, p0).unwrap();
    std::fs::remove_dir_all(out.join("cases")).unwrap();
    let (ok, msg) = sweep(&cfg2);
    assert!(!ok, "{msg}");
    assert!(
        msg.contains("the packing file was replaced") && msg.contains(&*p0.to_string_lossy()),
        "{msg}"
    );
    assert_eq!(std::fs::read(p0).unwrap(), std::fs::read(p1).unwrap());
}
