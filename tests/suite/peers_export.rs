//! The export to the peers: the data file read back reproduces the packing
//! exactly (positions to the bit, groups, diameters, densities, bonds and
//! rest lengths), the parameter file carries the mapped coefficients, and
//! the bpm mapping equals the native bpm law's coefficients.

use crate::common;
use common::shsdem_with_env;
use shsdem::dem::MaterialParams;
use shsdem::dem::laws::{BpmCoeffs, BpmParams, BpmRotational};
use shsdem::experiment::params::BondLawKind;
use shsdem::experiment::{ExperimentParams, prepare_with};
use shsdem::peers::datafile::read_data_file;
use shsdem::peers::{Peer, PeerScene, export};
use shsdem::shs::Packing;

fn packing() -> Packing {
    common::sampled_packing(128, 0.3, 0.13, 5, 200)
}

fn scene(law: BondLawKind) -> (PeerScene, ExperimentParams) {
    let p = packing();
    let mut params = ExperimentParams::default();
    params.bond = params.bond.with_law(law);
    params.compression.strain_max = 0.05;
    let spec = prepare_with(
        &p,
        &params,
        BpmRotational::from_params(&BpmParams::of_beam(&params.bond.beam(), false)),
    )
    .unwrap();
    (PeerScene::of(&spec, &params), params)
}

#[test]
fn data_files_read_back_reproduce_the_scene_exactly() {
    let (sc, _) = scene(BondLawKind::Bpm);
    assert!(sc.bonds.len() > 100, "{} bonds", sc.bonds.len());
    assert!(sc.types.contains(&2) && sc.types.contains(&3));
    for peer in [Peer::Lammps, Peer::LammpsDebian, Peer::Liggghts] {
        let dir = tempfile::tempdir().unwrap();
        let files = export(&sc, peer, dir.path(), "test").unwrap();
        assert!(files.iter().any(|f| f.ends_with("in.compress")));
        let d = read_data_file(&dir.path().join("data.compress")).unwrap();
        assert_eq!(d.positions, sc.positions, "{peer:?}: positions bit for bit");
        assert_eq!(d.types, sc.types);
        assert!(d.diameters.iter().all(|&x| x == 2.0 * sc.radius));
        assert!(d.densities.iter().all(|&x| x == sc.density));
        assert_eq!(d.bounds[0], [0.0, sc.lx]);
        assert_eq!(d.bounds[2], [sc.zlo, sc.zhi]);
        assert_eq!(d.bonds.len(), sc.bonds.len());
        for (a, b) in d.bonds.iter().zip(&sc.bonds) {
            assert_eq!((a.i, a.j), (b.i, b.j));
            if peer == Peer::Lammps {
                assert!(
                    a.rest_length.is_nan(),
                    "bpm/sphere data has no rest lengths"
                );
            } else {
                assert_eq!(a.rest_length, b.rest_length, "rest length bit for bit");
            }
        }
        if peer == Peer::Liggghts {
            assert!(dir.path().join("top_wall.stl").is_file());
        }
    }
}

#[test]
fn bpm_mapping_equals_the_native_bpm_law_and_is_written() {
    let (sc, params) = scene(BondLawKind::Bpm);
    // the native law's coefficients of a bond equal the exported ones
    let law = BpmRotational::from_params(&BpmParams::of_beam(&params.bond.beam(), false));
    let c = law.coeffs_for(sc.radius, sc.radius);
    let m = sc.bpm;
    for (a, b) in [
        (m.kr, c.kr),
        (m.ks, c.ks),
        (m.kt, c.kt),
        (m.kb, c.kb),
        (m.fcr, c.fcr),
        (m.fcs, c.fcs),
        (m.tct, c.tct),
        (m.tcb, c.tcb),
    ] {
        assert!((a - b).abs() <= 1e-12 * b.abs(), "{a} vs {b}");
    }
    // peers.md numbers for R = 0.5 mm, Table I
    let m = BpmCoeffs::from_params(&MaterialParams::default().parallel_bond(), 0.5e-3, 0.5e-3);
    assert!((m.kr - 1963.5).abs() < 0.05 && (m.ks - 755.19).abs() < 0.01);
    assert!((m.tct / 2.4544e-5 - 1.0).abs() < 1e-4 && (m.tcb / 1.2272e-5 - 1.0).abs() < 1e-4);
    let dir = tempfile::tempdir().unwrap();
    export(&sc, Peer::Lammps, dir.path(), "test").unwrap();
    let text = std::fs::read_to_string(dir.path().join("params.in")).unwrap();
    let line = |name: &str| {
        text.lines()
            .find(|l| l.split_whitespace().nth(1) == Some(name))
            .unwrap_or_else(|| panic!("no variable {name}"))
            .split_whitespace()
            .nth(3)
            .unwrap()
            .parse::<f64>()
            .unwrap()
    };
    assert_eq!(line("Kr"), sc.bpm.kr);
    assert_eq!(line("Tct"), sc.bpm.tct);
    assert_eq!(line("dt"), sc.dt);
    assert_eq!(line("steps") as u64, sc.steps);
    assert_eq!(line("kn"), sc.contact.kn);
    assert!(text.contains("variable smooth           string no"));
}

#[test]
fn the_scene_is_the_native_runs_scene() {
    let (sc, params) = scene(BondLawKind::Bpm);
    // steps and rows as the native compress computes them
    let h0 = sc.height;
    let c = &params.compression;
    assert_eq!(
        sc.steps,
        (c.strain_max * h0 / (c.wall_speed * sc.dt)).ceil() as u64
    );
    assert!(sc.wall_bottom < 0.0 && sc.wall_top > h0);
    // the top wall moves with the top grips, R outside the face
    assert!((sc.wall_top - h0 - sc.radius).abs() < 1e-12);
    // every bond's rest length is the initial minimum-image distance, within the gap rule
    for b in &sc.bonds {
        assert!(b.i < b.j);
        assert!(b.rest_length <= 2.0 * sc.radius * (1.0 + c.bond_gap_ratio) + 1e-12);
    }
}

#[test]
fn bad_peer_requests_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("p.json");
    packing().save(&p).unwrap();
    let ps = p.to_str().unwrap();
    let out = dir.path().join("out");
    let os = out.to_str().unwrap();
    // a law the peer cannot run
    let o = shsdem_with_env(
        &[
            "export",
            ps,
            "--to",
            "liggghts",
            "--bond-law",
            "bpm",
            "--out",
            os,
        ],
        &[],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("bond_law bpm") && err.contains("--bond-law central"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written on refusal");
    // a missing peer names the setup script (and fails: no silent skip)
    let o = shsdem_with_env(
        &[
            "validate",
            "--peer",
            "lammps",
            ps,
            "--out",
            os,
            "--strain-max",
            "0.01",
            "--quiet",
        ],
        &[("SHSDEM_PEERS_VENV", "/nonexistent/venv")],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("validation/setup.sh"), "{err}");
    // ranks > 1 only for LAMMPS BPM
    let o = shsdem_with_env(
        &[
            "validate", "--peer", "liggghts", ps, "--out", os, "--ranks", "2", "--quiet",
        ],
        &[],
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("ranks = 2"));
    assert!(!out.exists(), "nothing written on refusal");
    // a LAMMPS without bpm/sphere (Debian's 7Jan2022 on PATH) is named
    // with its version before anything is written; it failed inside the run
    use std::os::unix::fs::PermissionsExt;
    let venv = dir.path().join("oldvenv");
    std::fs::create_dir_all(venv.join("bin")).unwrap();
    std::fs::write(
        venv.join("bin/lmp"),
        "#!/bin/sh\necho 'Large-scale Atomic/Molecular Massively Parallel Simulator - 7 Jan 2022'\n\
         echo '* Atom styles:'\necho '  atomic bond hybrid sphere'\n",
    )
    .unwrap();
    std::fs::set_permissions(venv.join("bin/lmp"), std::fs::Permissions::from_mode(0o755)).unwrap();
    let o = shsdem_with_env(
        &["validate", "--peer", "lammps", ps, "--out", os, "--quiet"],
        &[("SHSDEM_PEERS_VENV", venv.to_str().unwrap())],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    for w in [
        "7 Jan 2022",
        "bpm/sphere",
        "oldvenv/bin/lmp",
        "validation/setup.sh",
    ] {
        assert!(err.contains(w), "lacks {w:?}: {err}");
    }
    assert!(!out.exists(), "nothing written on refusal");
}

/// `export --to lammps --bond-law pfc` runs bpm/rotational: it says so on
/// the screen and at the top of the script and params.in (the summed
/// criterion, sigma_c 24-34 % lower), not only as "bond law pfc" in a
/// header; `--bond-law bpm` says nothing of it. Flags that do nothing for
/// an export are refused by name; the "run it" hint names how to install
/// the peer when none is found.
#[test]
fn export_says_what_it_runs_and_refuses_idle_flags() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("p.json");
    packing().save(&p).unwrap();
    let ps = p.to_str().unwrap();
    let none = [("SHSDEM_PEERS_VENV", "/nonexistent/venv")];
    for (law, swapped) in [("pfc", true), ("bpm", false)] {
        let out = dir.path().join(law);
        let o = shsdem_with_env(
            &[
                "export",
                ps,
                "--to",
                "lammps",
                "--bond-law",
                law,
                "--out",
                out.to_str().unwrap(),
            ],
            &none,
        );
        let (so, se) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        assert!(o.status.success(), "{se}");
        let script = std::fs::read_to_string(out.join("in.compress")).unwrap();
        let params = std::fs::read_to_string(out.join("params.in")).unwrap();
        for (what, text) in [
            ("screen", se.to_string()),
            ("in.compress", script),
            ("params.in", params),
        ] {
            let says = text.contains("summed criterion") && text.contains("24 % and 34 % lower");
            assert_eq!(says, swapped, "{law}, {what}:\n{text}");
        }
        assert!(
            so.contains("no lammps found on this machine") && so.contains("./validation/setup.sh"),
            "{so}"
        );
    }
    for flag in [
        &["--threads", "2"][..],
        &["--dump-every", "10"],
        &["--quiet"],
    ] {
        let out = dir.path().join("idle");
        let mut a = vec![
            "export",
            ps,
            "--to",
            "lammps",
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(flag);
        let o = shsdem_with_env(&a, &none);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{flag:?}: {err}");
        assert!(
            err.contains(flag[0]) && err.contains("nothing for `export`"),
            "{flag:?}: {err}"
        );
        assert!(!out.exists(), "{flag:?}: an output was written");
    }
}
