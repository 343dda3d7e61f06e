//! `shsdem study statics --quick`: the static tangent against the explicit
//! runs of the same packing, end to end (N = 256, one packing, ~1 s).
//!
//! At N = 256, (0.3, 0.13), seed 3 the static tangent was measured +2.2 %
//! above the explicit small-strain slope (strain 0.001-0.004 of a run at
//! 0.002 m/s) and -3.9 % below the explicit E (10-90 % tangent, the
//! paper's protocol): the explicit curve softens by 6 % between its first
//! rows and its E window, which a small-strain solve cannot follow. The
//! bands below are those numbers with a margin; a wrong stiffness in the
//! assembly or a slope read off the wrong window leaves them.

use crate::common;
use common::{num, read_csv_rows, shsdem};

/// `study statics --quick` with `extra` flags into `out`: its one row.
fn quick_study(out: &std::path::Path, extra: &[&str]) -> common::CsvRow {
    let mut args = vec![
        "study",
        "statics",
        "--quick",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--jobs", "2", "--quiet"]);
    let o = shsdem(&args);
    assert!(
        o.status.success(),
        "study failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let mut rows = read_csv_rows(&out.join("statics.csv"));
    assert_eq!(rows.len(), 1, "{rows:?}");
    rows.remove(0)
}

#[test]
fn quick_statics_study_compares_static_tangent_with_explicit_slopes() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("st");
    let row = &quick_study(&out, &[]);
    let num = |k: &str| num(row, k);
    let (e_static, e_small, e_tangent) = (num("e_static"), num("e_small"), num("e_tangent"));
    // static against the small-strain slope: measured +2.2 %
    let small = e_static / e_small - 1.0;
    assert!(
        (-0.02..0.05).contains(&small),
        "static / small-strain - 1 = {small}"
    );
    // static against the explicit E: measured -3.9 %
    let tangent = e_static / e_tangent - 1.0;
    assert!(
        (-0.07..0.0).contains(&tangent),
        "static / explicit E - 1 = {tangent}"
    );
    // the slow run's first rows are a straight line
    assert!(num("e_small_r2") > 0.99, "{row:?}");
    // the full explicit run reached its first failure, the static tangent
    // predicts one in the linear regime
    assert!(num("explicit_failure_strain") > 0.0);
    assert!(num("static_failure_strain") > 0.0);
    assert!(num("dofs") > 0.0 && num("factorizations") >= 1.0);
    let md = std::fs::read_to_string(out.join("statics.md")).unwrap();
    assert!(md.contains("static / small-strain"), "{md}");
    assert!(out.join("figures/statics_ratio.png").is_file());

    // a bad window is refused by name before anything runs
    let o = shsdem(&[
        "study",
        "statics",
        "--quick",
        "--out",
        out.to_str().unwrap(),
        "--window",
        "0.004",
        "0.001",
        "--quiet",
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--window"), "{err}");
}

/// `--peak`: the static failure path's sigma_c beside the explicit one.
/// Measured at N = 256, (0.3, 0.13), seed 3: +7.3 % (6131 against
/// 5711 Pa), the static path stiffer before its first failure as its load
/// path is (docs/statics.md); the band is that number with a margin, and
/// a path that broke no bond, or read its peak by another rule, leaves it.
#[test]
fn quick_statics_study_with_the_failure_path() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("st");
    let row = &quick_study(&out, &["--peak"]);
    let num = |k: &str| num(row, k);
    let err = num("peak_sigma_c") / num("explicit_sigma_c") - 1.0;
    assert!(
        (0.0..0.15).contains(&err),
        "static / explicit sigma_c - 1 = {err}"
    );
    assert!(num("peak_broken") >= 1.0, "{row:?}");
    assert!(num("peak_first_failure_stress") <= num("peak_sigma_c"));
    assert!(
        row["peak_end"].contains("sigma_c established"),
        "{}",
        row["peak_end"]
    );
    let md = std::fs::read_to_string(out.join("statics.md")).unwrap();
    assert!(
        md.contains("The static failure path against the explicit sigma_c"),
        "{md}"
    );
    assert!(out.join("figures/statics_peak.png").is_file());
}
