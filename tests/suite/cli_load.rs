//! `shsdem load` end to end on a small SHS packing: every named test runs
//! and writes the curve with the full tensors, the events and a summary
//! with its readings; the unconfined test holds its lateral stresses near
//! zero; bad input names the flag and writes nothing.

use crate::common;
use common::{num, read_csv_rows, shsdem};

#[test]
fn every_test_writes_its_curve_and_readings() {
    let dir = tempfile::tempdir().unwrap();
    let p = common::pack_file(dir.path(), 256, 3, 200);
    let p = p.to_str().unwrap();
    for (test, extra) in [
        ("oedometric", vec![]),
        ("isotropic", vec![]),
        ("triaxial", vec!["--confining", "100"]),
        ("unconfined", vec![]),
        ("tension", vec!["--confined"]),
        ("shear", vec![]),
    ] {
        let out = dir.path().join(test);
        let mut args = vec![
            "load",
            p,
            "--test",
            test,
            "--out",
            out.to_str().unwrap(),
            "--strain-max",
            "0.005",
            "--quiet",
        ];
        args.extend(extra);
        let o = shsdem(&args);
        assert!(
            o.status.success(),
            "{test}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let rows = read_csv_rows(&out.join("curve.csv"));
        assert!(rows.len() > 5, "{test}: {} rows", rows.len());
        for c in ["xx", "yy", "zz", "yz", "xz", "xy"] {
            assert!(
                rows[0].contains_key(&format!("strain_{c}")),
                "{test}: strain_{c}"
            );
            assert!(
                rows[0].contains_key(&format!("stress_{c}")),
                "{test}: stress_{c}"
            );
        }
        let last = rows.last().unwrap();
        // the strain to go counts from the main phase (after a consolidation)
        let start = match test {
            "triaxial" | "shear" => rows
                .iter()
                .find(|r| r["consolidating"] == "false")
                .map(|r| num(r, "strain"))
                .unwrap(),
            _ => 0.0,
        };
        let went = num(last, "strain") - start;
        // (the first row of the main phase is up to a row interval into it)
        assert!((went - 0.005).abs() < 6e-4, "{test}: went {went}");
        assert!(
            num(last, "stress") > 0.0,
            "{test}: the test's stress is positive along it"
        );
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(s["status"]["status"], "completed", "{test}");
        assert!(
            s["readings"]["modulus"].as_f64().unwrap() > 0.0,
            "{test}: {}",
            s["readings"]
        );
        assert!(s["program"].as_str().unwrap().starts_with("shsdem"));
        assert!(out.join("curve.png").exists() && out.join("events.csv").exists());
        if test == "unconfined" {
            // the lateral stresses stay a small part of the axial one
            let axial = num(last, "stress_zz");
            assert!(num(last, "stress_xx").abs() < 0.1 * axial, "{last:?}");
            assert!(s["readings"]["poisson_ratio"].as_f64().unwrap() > 0.0);
        }
        if test == "triaxial" {
            assert!((num(last, "stress_xx") - 100.0).abs() < 10.0, "{last:?}");
        }
    }
}

#[test]
fn bad_load_input_names_the_flag_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let p = common::pack_file(dir.path(), 128, 2, 100);
    let out = dir.path().join("never");
    let o = shsdem(&[
        "load",
        p.to_str().unwrap(),
        "--test",
        "triaxial",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--confining"));
    let o = shsdem(&[
        "load",
        p.to_str().unwrap(),
        "--test",
        "shear",
        "--confining",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("--confining applies to --test triaxial"));
    let o = shsdem(&[
        "load",
        p.to_str().unwrap(),
        "--test",
        "oedometric",
        "--strain-rate=-1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("strain_rate"));
    assert!(!out.exists());
}
