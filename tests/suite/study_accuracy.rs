//! `shsdem study accuracy --quick`: the speed/accuracy study end to end
//! (the CI variant, N = 256 and 512, ~5 s): accuracy.csv has every case
//! with its error against its knob's reference, a time step past the
//! explicit limit is stopped and says by which check, a wall speed that
//! breaks the quasi-static assumption is wrong *and reported*, a rerun
//! recomputes nothing, and `sweep --reuse` copies cases with the same
//! inputs from another sweep directory.

use crate::common;
use common::{CsvRow, num, read_csv_rows as read_csv, shsdem};

type Row = CsvRow;

fn row<'a>(rows: &'a [Row], group: &str, setting: &str) -> &'a Row {
    rows.iter()
        .find(|r| r["group"] == group && r["setting"] == setting)
        .unwrap_or_else(|| panic!("no row {group}/{setting} in {rows:?}"))
}

#[test]
fn quick_accuracy_study_tabulates_reports_instability_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("acc");
    let o = shsdem(&[
        "study",
        "accuracy",
        "--quick",
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "2",
        "--quiet",
    ]);
    assert!(
        o.status.success(),
        "study failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let rows = read_csv(&out.join("accuracy.csv"));
    // 2 wall speeds + 3 dt factors + 2 N, one seed
    assert_eq!(rows.len(), 7, "{rows:?}");
    for r in &rows {
        if r["setting"] == r["reference"] {
            assert_eq!(num(r, "e_tangent_error"), 0.0, "reference {r:?}");
            assert_eq!(r["guard"], "ok");
        }
    }
    // dt factor 3 is past the explicit limit (~1.1): stopped by a guard,
    // within the first few hundred steps, with the check named
    let f3 = row(&rows, "time-step factor", "f3");
    assert_eq!(f3["status"], "unstable", "{f3:?}");
    assert_eq!(f3["guard"], "stopped");
    assert!(num(f3, "steps") < 1000.0, "{f3:?}");
    assert!(
        f3["reason"].contains("overlap") || f3["reason"].contains("energy"),
        "the reason names the check: {:?}",
        f3["reason"]
    );
    // dt factor 1.2 is inside the limit: E tangent within 1 % of f 0.6
    // (explicit integration error is far below that at dt << contact period;
    // measured 0.12 %)
    let f12 = row(&rows, "time-step factor", "f1.2");
    assert_eq!(f12["guard"], "ok");
    assert!(num(f12, "e_tangent_error").abs() < 0.01, "{f12:?}");
    assert!(num(f12, "steps") < 0.55 * num(row(&rows, "time-step factor", "f0.6"), "steps"));
    // 0.08 m/s breaks the quasi-static assumption at N = 256 (E off by > 5 %,
    // measured 6.5 %): the run must say so (guard "warned", not "silent")
    let v = row(&rows, "wall speed", "v0.08");
    assert!(num(v, "e_tangent_error").abs() > 0.05, "{v:?}");
    assert_eq!(v["guard"], "warned", "{v:?}");
    // what decides is the run's validity verdicts, not its notes: the
    // converged reference notes why it has no lambda (too short a curve
    // past failure) and carries no warning
    let reference = std::fs::read_dir(out.join("cases"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.to_string_lossy().contains("-f0.6-"))
        .expect("the f0.6 case");
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(reference.join("record.json")).unwrap())
            .unwrap();
    let m = &rec["measured"];
    assert!(m["notes"].to_string().contains("lambda:"), "{m}");
    assert_eq!(m["warnings"], serde_json::json!([]), "{m}");
    assert_eq!(m["quasi_static"], true, "{m}");
    // the report and its figures
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Accuracy against cost"));
    assert!(
        md.contains("shsdem study accuracy --quick"),
        "the command is quoted"
    );
    for f in ["accuracy_pareto.png", "accuracy_stability.svg"] {
        assert!(out.join("figures").join(f).is_file(), "{f}");
    }

    // a rerun recomputes nothing: every record is the same, seconds included
    let before = std::fs::read_to_string(out.join("accuracy.csv")).unwrap();
    let o = shsdem(&[
        "study",
        "accuracy",
        "--quick",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success());
    assert_eq!(
        std::fs::read_to_string(out.join("accuracy.csv")).unwrap(),
        before
    );

    // another sweep with the same cases copies them instead of running them
    let cfg = out.join("accuracy_quick.toml");
    let other = tmp.path().join("other");
    let o = shsdem(&[
        "sweep",
        cfg.to_str().unwrap(),
        "--out",
        other.to_str().unwrap(),
        "--reuse",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout} {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("7 complete cases with the same inputs copied"),
        "{stdout}"
    );
    assert!(stdout.contains("0 run now"), "{stdout}");
}
