//! A native run continued in a peer from its checkpoint (`shsdem export
//! --checkpoint`): the exported files hold the checkpoint's state to the
//! bit (positions, velocities, angular velocities, orientations, the
//! intact bonds with their reference state, the remaining steps), and each
//! peer continues the native curve from there: Debian LAMMPS with harmonic
//! bonds whose rest lengths are in the data file, LAMMPS BPM with the bond
//! references taken at creation (`run 0`) before `state.in` sets the
//! checkpoint's state. The peer tests need `./validation/setup.sh` (run by
//! CI) and fail without it.

use crate::common;
use common::{pack_file, shsdem};
use shsdem::experiment::CompressionCheckpoint;
use shsdem::peers::datafile::read_data_file;
use shsdem::peers::{Peer, PeerScene, export_checkpoint, run_peer};
use std::path::{Path, PathBuf};

/// A compression of `law` to `strain_max` that keeps its checkpoint at
/// `every` (the next one would lie past the end); returns the checkpoint
/// path and the native curve (step, strain, stress).
fn checkpointed_run(
    dir: &Path,
    law: &str,
    strain_max: f64,
    every: f64,
) -> (PathBuf, Vec<(u64, f64, f64)>) {
    let p = pack_file(dir, 256, 1, 300);
    let out = dir.join(format!("native-{law}"));
    // the peers' friction bound, as `validate` runs the native side
    let params = dir.join("peer.toml");
    std::fs::write(&params, "[material]\ncoulomb_normal = \"total\"\n").unwrap();
    let (sm, ev) = (strain_max.to_string(), every.to_string());
    let o = shsdem(&[
        "compress",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--bond-law",
        law,
        "--strain-max",
        &sm,
        "--checkpoint-every",
        &ev,
        "--params",
        params.to_str().unwrap(),
        "--threads",
        "1",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("curve.csv")).unwrap();
    let rows = text
        .lines()
        .skip(1)
        .map(|l| {
            let w: Vec<&str> = l.split(',').collect();
            (
                w[0].parse().unwrap(),
                w[2].parse().unwrap(),
                w[3].parse().unwrap(),
            )
        })
        .collect();
    (dir.join(format!("native-{law}.checkpoint.json")), rows)
}

fn export(cp_path: &Path, peer: Peer, dir: &Path) -> (CompressionCheckpoint, PeerScene) {
    let cp = CompressionCheckpoint::load(cp_path).unwrap();
    let (scene, _) = export_checkpoint(&cp, "test", peer, dir).unwrap();
    (cp, scene)
}

/// The rows of a 3-vector field of the checkpoint's particles.
fn field(cp: &CompressionCheckpoint, name: &str) -> Vec<[f64; 3]> {
    cp.system["particles"][name]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let a = p.as_array().unwrap();
            [0, 1, 2].map(|k| a[k].as_f64().unwrap())
        })
        .collect()
}

/// `set atom` lines of state.in: (position, velocity, omega, axis + degrees).
fn state_in(path: &Path) -> Vec<[f64; 13]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| l.starts_with("set atom"))
        .map(|l| {
            let nums: Vec<f64> = l
                .split_whitespace()
                .filter_map(|w| w.parse::<f64>().ok())
                .skip(1) // the atom id
                .collect();
            assert_eq!(nums.len(), 13, "{l}");
            std::array::from_fn(|k| nums[k])
        })
        .collect()
}

#[test]
fn the_exported_files_hold_the_checkpoints_state() {
    let dir = tempfile::tempdir().unwrap();
    let (cp_path, rows) = checkpointed_run(dir.path(), "bpm", 0.03, 0.015);
    let e = dir.path().join("export");
    let (cp, scene) = export(&cp_path, Peer::Lammps, &e);
    let c = scene.continuation.as_ref().expect("a continuation");
    assert_eq!(c.step0, cp.step);
    assert!(cp.step > 0 && cp.strain > 0.0);
    let last = rows.last().unwrap().0;
    assert_eq!(
        c.step0 + scene.steps,
        last,
        "the remaining steps end the run"
    );
    // the data file: the spheres where the bonds were created (what a
    // plain export of the packing writes), and the intact bonds
    let plain = dir.path().join("plain");
    let o = shsdem(&[
        "export",
        dir.path().join("p.json").to_str().unwrap(),
        "--to",
        "lammps",
        "--bond-law",
        "bpm",
        "--out",
        plain.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = read_data_file(&e.join("data.compress")).unwrap();
    let d0 = read_data_file(&plain.join("data.compress")).unwrap();
    assert_eq!(d.positions, d0.positions);
    let intact = cp.loop_state.rows.last().unwrap().bonds;
    assert_eq!(d.bonds.len(), intact);
    assert!(intact > 0 && intact <= d0.bonds.len());
    // state.in: the checkpoint's state, to the bit (orientations through
    // the axis-angle LAMMPS reads, to 1e-15)
    let st = state_in(&e.join("state.in"));
    let (x, v, w) = (
        field(&cp, "position"),
        field(&cp, "velocity"),
        field(&cp, "angular_velocity"),
    );
    assert_eq!(st.len(), x.len());
    for k in 0..st.len() {
        assert_eq!(st[k][0..3], x[k], "position {k}");
        assert_eq!(st[k][3..6], v[k], "velocity {k}");
        assert_eq!(st[k][6..9], w[k], "angular velocity {k}");
        let q = &cp.system["particles"]["orientation"][k];
        let q: Vec<f64> = q
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_f64().unwrap())
            .collect();
        let h = 0.5 * st[k][12].to_radians();
        // nalgebra writes a quaternion as [i, j, k, w]
        let back = [
            st[k][9] * h.sin(),
            st[k][10] * h.sin(),
            st[k][11] * h.sin(),
            h.cos(),
        ];
        for a in 0..4 {
            assert!(
                (back[a] - q[a]).abs() < 1e-15,
                "orientation {k}: {back:?} vs {q:?}"
            );
        }
    }
    assert!(v.iter().any(|v| v[0] != 0.0), "free spheres move");
    assert!(w.iter().any(|w| w[0] != 0.0), "and turn");
    // the wall where it stands; what is lost, said in params.in
    assert_eq!(
        scene.wall_top,
        cp.system["walls"][1]["z"].as_f64().unwrap(),
        "the top wall where it stands"
    );
    let params = std::fs::read_to_string(e.join("params.in")).unwrap();
    assert!(params.contains(&format!("variable step0            equal {}", cp.step)));
    assert!(params.contains("contact tangential history"), "{params}");
    assert!(
        !params.contains("friction bound"),
        "the run used the peers' bound"
    );
}

#[test]
fn checkpoint_export_refusals_name_the_cause() {
    let dir = tempfile::tempdir().unwrap();
    let (cp_path, _) = checkpointed_run(dir.path(), "pfc", 0.01, 0.005);
    let out = dir.path().join("x");
    let cp = cp_path.to_str().unwrap();
    let o = shsdem(&[
        "export",
        "--checkpoint",
        cp,
        "--to",
        "liggghts",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("bond law pfc") && err.contains("--to lammps"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");
    let o = shsdem(&[
        "export",
        "--checkpoint",
        cp,
        "--to",
        "lammps",
        "--out",
        out.to_str().unwrap(),
        "--wall-velocity",
        "0.02",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("--wall-velocity"), "{err}");
    assert!(!out.exists(), "nothing written");
}

/// (strain, native stress, peer stress) at the peer's rows, the native
/// rows from the checkpoint on (same steps).
fn paired(
    native: &[(u64, f64, f64)],
    scene: &PeerScene,
    peer: &shsdem::peers::compare::Curve,
) -> Vec<(f64, f64, f64)> {
    let step0 = scene.continuation.as_ref().unwrap().step0;
    peer.step
        .iter()
        .zip(&peer.stress)
        .filter_map(|(&s, &sp)| {
            native
                .iter()
                .find(|r| r.0 == step0 + s)
                .map(|r| (r.1, r.2, sp))
        })
        .collect()
}

/// The largest native stress of the rows, and the RMS difference of the
/// two curves over it.
fn nrmse(rows: &[(f64, f64, f64)]) -> (f64, f64) {
    let scale = rows.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
    let rmse = (rows.iter().map(|r| (r.2 - r.1).powi(2)).sum::<f64>() / rows.len() as f64).sqrt();
    (scale, rmse / scale)
}

#[test]
fn debian_lammps_continues_a_central_run() {
    let dir = tempfile::tempdir().unwrap();
    let (cp_path, native) = checkpointed_run(dir.path(), "central", 0.1, 0.06);
    let e = dir.path().join("export");
    let (cp, scene) = export(&cp_path, Peer::LammpsDebian, &e);
    // the data file holds the checkpoint's configuration and each bond's
    // rest length at creation (its whole state)
    let d = read_data_file(&e.join("data.compress")).unwrap();
    assert_eq!(d.positions, field(&cp, "position"));
    let v: Vec<[f64; 3]> = d.velocities.iter().map(|r| [r[0], r[1], r[2]]).collect();
    assert_eq!(v, field(&cp, "velocity"));
    let created = shsdem::peers::PeerScene::of_any(
        &shsdem::experiment::AnySpecimen::prepare(&cp.packing, &cp.params).unwrap(),
        &cp.params,
    );
    assert_eq!(
        d.bonds, created.bonds,
        "no central bond breaks; rest lengths at creation"
    );
    let run = run_peer(Peer::LammpsDebian, &e, &scene, 1).unwrap();
    let rows = paired(&native, &scene, &run.curve);
    assert!(rows.len() > 50, "{} rows paired", rows.len());
    // the strains of the peer's curve are the native ones
    let c0 = scene.continuation.as_ref().unwrap();
    assert!((run.curve.strain[0] - c0.strain0).abs() < 1e-12);
    // the curve goes on where the native one was: the same tolerance as
    // the central validation of a whole run (tests/suite/peers_validate.rs),
    // relative to the largest stress of the window
    let (scale, e) = nrmse(&rows);
    assert!(e < 0.05, "nrmse {e} over {} rows", rows.len());
    // and starts on it (the state is the checkpoint's, bonds included)
    assert!(
        (rows[0].2 - rows[0].1).abs() < 0.02 * scale,
        "{:?}",
        rows[0]
    );
}

#[test]
fn lammps_bpm_continues_a_bpm_run() {
    let dir = tempfile::tempdir().unwrap();
    let (cp_path, native) = checkpointed_run(dir.path(), "bpm", 0.03, 0.015);
    let e = dir.path().join("export");
    let (cp, scene) = export(&cp_path, Peer::Lammps, &e);
    let run = run_peer(Peer::Lammps, &e, &scene, 1).unwrap();
    let rows = paired(&native, &scene, &run.curve);
    assert!(rows.len() > 20, "{} rows paired", rows.len());
    assert_eq!(rows[0].0, cp.strain, "the peer's step 0 is the checkpoint");
    // the curve goes on where the native one was: within the tolerance of
    // the bpm validation of a whole run (nrmse 2 %, tests/suite/peers_validate.rs).
    // Only the contact shear forces restart at zero: the first row is ~10 %
    // low and the gap decays as the contacts shear again (when written:
    // 1.9 % at most past the first fifth of the window, 0.2 % at its end)
    let (_, e) = nrmse(&rows);
    assert!(e < 0.02, "nrmse {e} over {} rows", rows.len());
    for r in &rows[rows.len() / 5..] {
        assert!(
            (r.2 / r.1 - 1.0).abs() < 0.025,
            "strain {}: peer {} native {}",
            r.0,
            r.2,
            r.1
        );
    }
    let end = rows[rows.len() - 1];
    assert!((end.2 / end.1 - 1.0).abs() < 0.01, "{end:?}");
    // and it would not without the bond references: their stress is most
    // of the native one
    assert!(rows[0].2 > 0.5 * rows[0].1, "{:?}", rows[0]);
}
