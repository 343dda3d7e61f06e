//! The `pack` command end to end: the file, the JSON line, reproducibility,
//! and bad input that must leave existing files alone.

use crate::common;
use common::shsdem;
use shsdem::shs::Packing;
use std::path::Path;
use std::process::Output;

fn small_pack(out: &Path, seed: &str) -> Output {
    shsdem(&[
        "pack",
        "--n",
        "256",
        "--phi",
        "0.2",
        "--tau",
        "0.2",
        "--seed",
        seed,
        "--passes",
        "40",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ])
}

#[test]
fn json_line_and_packing_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.json");
    let o = small_pack(&out, "5");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON line");
    for key in [
        "n", "phi", "tau", "seed", "passes", "z_c", "z_py", "seconds",
    ] {
        assert!(line.get(key).is_some(), "JSON line lacks `{key}`: {line}");
    }
    let p = Packing::load(&out).unwrap();
    assert_eq!(
        (p.format.as_str(), p.version, p.n, p.seed),
        ("shs-packing", 1, 256, 5)
    );
    assert_eq!(line["z_c"].as_f64().unwrap(), p.z_c);
    assert_eq!(p.z_c, 2.0 * p.contacts.len() as f64 / p.n as f64);
    // the diameter follows from n and phi in the unit box
    let d = 2.0 * p.radius;
    let phi = p.n as f64 * std::f64::consts::PI * d.powi(3) / 6.0;
    assert!((phi / 0.2 - 1.0).abs() < 1e-12);
    // contacts are exact, and the per-pass diagnostics exist
    let bx = shsdem::space::PeriodicBox::cube(1.0);
    let c = p.centres();
    for &[i, j] in &p.contacts {
        let r = bx.delta(&c[i], &c[j]).norm();
        assert!(
            (r / d - 1.0).abs() < 1e-9,
            "contact {i}-{j} at r/d = {}",
            r / d
        );
    }
    let diag = std::fs::read_to_string(dir.path().join("p.passes.csv")).unwrap();
    assert!(diag.lines().next().unwrap().contains("z_c"));
    assert_eq!(diag.lines().count(), 41, "header + one row per pass");
}

#[test]
fn same_seed_same_bytes_other_seed_other_packing() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        dir.path().join("a.json"),
        dir.path().join("b.json"),
        dir.path().join("c.json"),
    );
    for (f, s) in [(&a, "9"), (&b, "9"), (&c, "10")] {
        assert!(small_pack(f, s).status.success());
    }
    let (ba, bb, bc) = (
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        std::fs::read(&c).unwrap(),
    );
    assert_eq!(ba, bb, "same seed must give the same bytes");
    assert_ne!(ba, bc, "another seed must give another packing");
}

#[test]
fn bad_input_names_the_parameter_and_keeps_existing_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("keep.json");
    std::fs::write(&out, "precious").unwrap();
    for (args, name) in [
        (vec!["--n", "1"], "n"),
        (vec!["--n", "70000"], "n"),
        (vec!["--phi", "0"], "phi"),
        (vec!["--phi", "0.6"], "phi"),
        (vec!["--phi", "NaN"], "phi"),
        (vec!["--tau", "0"], "tau"),
        (vec!["--tau=-1"], "tau"),
        (vec!["--n", "4", "--phi", "0.3"], "phi"),
    ] {
        let mut all = vec!["pack", "--out", out.to_str().unwrap()];
        all.extend(args.iter());
        let o = shsdem(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} was accepted");
        assert!(
            err.contains(&format!("`{name}`")),
            "{args:?}: error does not name `{name}`: {err}"
        );
        assert!(
            err.contains("must be"),
            "{args:?}: error gives no range: {err}"
        );
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious");
    }
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "a refused run left a file"
    );
}

/// `--out` through a symbolic link writes the link's target and keeps the
/// link (the old temporary-file rename replaced the link by a file and left
/// the target as it was); a relative link and a link to a link both resolve.
#[test]
fn out_through_a_symlink_writes_its_target() {
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("data").join("real.json");
    std::fs::create_dir(real.parent().unwrap()).unwrap();
    std::fs::write(&real, "old").unwrap();
    let link = dir.path().join("link.json");
    std::os::unix::fs::symlink("data/real.json", &link).unwrap();
    let link2 = dir.path().join("link2.json");
    std::os::unix::fs::symlink(&link, &link2).unwrap();
    let o = small_pack(&link2, "5");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for l in [&link, &link2] {
        assert!(
            std::fs::symlink_metadata(l)
                .unwrap()
                .file_type()
                .is_symlink(),
            "{} is no longer a link",
            l.display()
        );
    }
    let p = Packing::load(&real).expect("the target holds the packing");
    assert_eq!(p.n, 256);
    // the diagnostics file goes beside the name given, as before
    assert!(dir.path().join("link2.passes.csv").is_file());
}

#[test]
fn packing_load_refuses_other_files() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("x.json");
    std::fs::write(&f, r#"{"format": "something-else"}"#).unwrap();
    let e = Packing::load(&f).unwrap_err().to_string();
    assert!(e.contains("not a packing file"), "{e}");
    std::fs::write(&f, "not json").unwrap();
    assert!(
        Packing::load(&f)
            .unwrap_err()
            .to_string()
            .contains("not JSON")
    );
    assert!(Packing::load(&dir.path().join("missing.json")).is_err());
}
