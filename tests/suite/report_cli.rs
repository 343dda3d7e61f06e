//! `shsdem sweep` then `shsdem report` end to end on a tiny real sweep (two
//! state points, N = 128, 100 passes, to strain 0.1), and the CLI's errors.

use std::path::Path;
use std::process::{Command, Output};

/// The binary under test (`SHSDEM_BIN` runs the tests against another build).
fn binary() -> std::path::PathBuf {
    std::env::var_os("SHSDEM_BIN")
        .map(Into::into)
        .unwrap_or_else(|| env!("CARGO_BIN_EXE_shsdem").into())
}

fn shsdem(args: &[&str]) -> Output {
    Command::new(binary())
        .args(args)
        .output()
        .expect("run shsdem")
}

fn text(o: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

const SWEEP: &str = r#"
[sweep]
name = "tiny"
description = "two state points, N = 128"
[defaults]
n = 128
passes = 100
seeds = [1, 2]
[defaults.params]
compression.strain_max = 0.1
compression.wall_speed = 0.02
compression.bond_stress_strains = [0.05]
[[group]]
name = "points"
points = [[0.3, 0.13], [0.35, 0.14]]
report.kind = "scaling"
"#;

#[test]
fn sweep_then_report() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("tiny.toml");
    std::fs::write(&cfg, SWEEP).unwrap();
    let out = dir.path().join("out");
    let o = shsdem(&[
        "sweep",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let t0 = std::time::Instant::now();
    let o = shsdem(&["report", out.to_str().unwrap()]);
    let secs = t0.elapsed().as_secs_f64();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("4 cases: 4 complete, 0 failed, 0 missing"),
        "{t}"
    );
    assert!(t.contains("E/E_b (tangent) vs nu_c0"), "{t}");
    assert!(t.contains("report.md"), "{t}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("# Sweep report: tiny"), "{md}");
    assert!(md.contains("tiny.toml"));
    // provenance: the build that made the cases' records, with their count
    let runs_row = md
        .lines()
        .find(|l| l.starts_with("| cases run by |"))
        .unwrap_or_else(|| panic!("no 'cases run by' row\n{md}"));
    assert!(
        runs_row.contains("shsdem ") && runs_row.contains(" (4)"),
        "{runs_row}"
    );
    // the known gap against the paper's fit, on the terminal and in the report
    assert!(
        t.contains("known gap: ") && t.contains("validation/prefactor_gap.md"),
        "{t}"
    );
    assert!(md.contains("known gap: "), "{md}");
    // every record.json carries its format
    for case in std::fs::read_dir(out.join("cases")).unwrap() {
        let r: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(case.unwrap().path().join("record.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(r["format"], 1, "record.json's `format`: {r}");
    }
    // the commit recorded is shsdem's own build's, not the HEAD of the
    // repository the command runs in (it was)
    let elsewhere = tempfile::tempdir().unwrap();
    let git = |a: &[&str]| {
        let ok = Command::new("git")
            .args(["-c", "user.name=t", "-c", "user.email=t@t"])
            .args(a)
            .current_dir(elsewhere.path())
            .output()
            .unwrap();
        assert!(ok.status.success(), "git {a:?}");
    };
    git(&["init", "-q"]);
    git(&["commit", "-q", "--allow-empty", "-m", "another project"]);
    let o = Command::new(binary())
        .args(["report", out.to_str().unwrap(), "--replicates", "10"])
        .current_dir(elsewhere.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let row = md
        .lines()
        .find(|l| l.starts_with("| git commit |"))
        .unwrap_or_else(|| panic!("no 'git commit' row\n{md}"));
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    assert_eq!(cells[2], shsdem::io::git_commit(), "{row}");
    // two state points: a fit, OLS quoted and the reason given (fewer than
    // analysis::scaling::MIN_CLUSTERS = 5)
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let fits = j["outcome"]["scaling"][0]["fits"].as_array().unwrap();
    let e = fits
        .iter()
        .find(|f| {
            f["quantity"] == "E"
                && f["reading"] == "tangent"
                && f["abscissa"] == "nu_c0"
                && f["verdict_only"] == false
        })
        .unwrap();
    assert_eq!(e["used"], 4, "{e}");
    assert!(e["fit"]["exponent"].as_f64().unwrap().is_finite(), "{e}");
    assert!(e["fit"]["exponent_boot"].is_null(), "{e}");
    let why = e["fit"]["bootstrap_withheld"].as_str().unwrap_or_default();
    assert!(why.contains("2 state points, fewer than 5"), "{e}");
    assert!(md.contains("OLS quoted"), "{md}");
    for stem in [
        "fig01_py_diagram",
        "fig03_zc_shs_vs_py",
        "fig07_bond_stress_pdf",
        "fig08a_points-N128-grip-base",
        "fig05_points-N128-grip-base_all_state_points",
    ] {
        let p = out.join("figures").join(format!("{stem}.png"));
        assert!(
            std::fs::metadata(&p)
                .map(|m| m.len() > 2000)
                .unwrap_or(false),
            "{}: {md}",
            p.display()
        );
    }
    assert!(secs < 30.0, "report took {secs} s");

    // a figure the earlier report drew (listed in its report.json) and this
    // one does not is removed; a file of the user's in figures/ is kept
    let json_path = out.join("report.json");
    let mut j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json_path).unwrap()).unwrap();
    let old = out.join("figures/fig99_drawn_before.png");
    std::fs::write(&old, b"old figure").unwrap();
    j["outcome"]["figures"]
        .as_array_mut()
        .unwrap()
        .push(old.to_str().unwrap().into());
    std::fs::write(&json_path, j.to_string()).unwrap();
    let mine = out.join("figures/my_notes.png");
    std::fs::write(&mine, b"the user's").unwrap();
    let o = shsdem(&["report", out.to_str().unwrap(), "--replicates", "100"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        !old.exists(),
        "the earlier report's stale figure is still there"
    );
    assert!(mine.exists(), "a file the report never wrote was removed");
    assert!(out.join("figures/fig01_py_diagram.png").exists());
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("fig99_drawn_before.png"), "{md}");

    // --out elsewhere: the Markdown there, its figures beside it
    let other = dir.path().join("elsewhere/r.md");
    std::fs::create_dir_all(other.parent().unwrap()).unwrap();
    let o = shsdem(&[
        "report",
        out.to_str().unwrap(),
        "--out",
        other.to_str().unwrap(),
        "--replicates",
        "100",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(other.exists() && dir.path().join("elsewhere/r.json").exists());
    assert!(
        dir.path()
            .join("elsewhere/figures/fig01_py_diagram.svg")
            .exists()
    );
}

#[test]
fn report_of_a_non_sweep_directory_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let o = shsdem(&["report", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("sweep.json"), "{}", text(&o));
    let o = shsdem(&[
        "report",
        Path::new("/nonexistent/x").to_str().unwrap(),
        "--replicates",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
}

/// `--against OTHER`: the same cases of another sweep, reading by reading.
/// Against itself every difference is zero; against a run with another
/// time step the E differences are small but not zero, and the section
/// names the sweep it compares with.
#[test]
fn report_against_another_sweep_case_by_case() {
    let dir = tempfile::tempdir().unwrap();
    let a_cfg = dir.path().join("a.toml");
    std::fs::write(&a_cfg, SWEEP).unwrap();
    let b_cfg = dir.path().join("b.toml");
    std::fs::write(
        &b_cfg,
        SWEEP
            .replace("name = \"tiny\"", "name = \"tiny-f0.9\"")
            .replace(
                "compression.strain_max = 0.1",
                "compression.strain_max = 0.1\nsolver.dt_factor = 0.9",
            ),
    )
    .unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for (cfg, out) in [(&a_cfg, &a), (&b_cfg, &b)] {
        let o = shsdem(&[
            "sweep",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let section = |dir: &Path, other: &Path| -> String {
        let md = dir.join("against.md");
        let o = shsdem(&[
            "report",
            dir.to_str().unwrap(),
            "--out",
            md.to_str().unwrap(),
            "--against",
            other.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let s = std::fs::read_to_string(md).unwrap();
        let at = s.find("## Case by case against").expect("the section");
        s[at..].to_string()
    };
    let same = section(&a, &a);
    let row = same
        .lines()
        .find(|l| l.starts_with("| points | E tangent | 4 |"))
        .unwrap_or_else(|| panic!("{same}"));
    assert!(row.contains("| 0 % | 0 % | 0 % |"), "{row}");
    assert!(
        same.contains("0 complete cases here have no complete twin"),
        "{same}"
    );
    let other = section(&b, &a);
    assert!(other.contains("sweep `tiny`"), "{other}");
    let row = other
        .lines()
        .find(|l| l.starts_with("| points | E tangent | 4 |"))
        .unwrap_or_else(|| panic!("{other}"));
    assert!(!row.contains("| 0 % | 0 % | 0 % |"), "{row}");
    // a missing directory is an error that names the flag's argument
    let o = shsdem(&[
        "report",
        a.to_str().unwrap(),
        "--out",
        dir.path().join("x.md").to_str().unwrap(),
        "--against",
        dir.path().join("nowhere").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("nowhere"), "{}", text(&o));
}
