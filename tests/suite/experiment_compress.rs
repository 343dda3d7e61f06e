//! The compression experiment: quasi-static response, the no-percolation
//! report, interruption, the seating rule, reproducibility.

use crate::common;
use shsdem::dem::System;
use shsdem::dem::laws::{LinearContact, ParallelBond};
use shsdem::experiment::probes::VirialStress;
use shsdem::experiment::{CurveRow, Observer};
use shsdem::experiment::{
    ExperimentParams, RunStatus, Seating, Silent, analyse, compress, prepare,
};
use shsdem::shs::Packing;
use std::sync::atomic::AtomicBool;

fn packing(n: usize, phi: f64, tau: f64, seed: u64, passes: u64) -> Packing {
    common::sampled_packing(n, phi, tau, seed, passes)
}

fn params(speed: f64, strain_max: f64) -> ExperimentParams {
    let mut p = ExperimentParams::default();
    p.compression.wall_speed = speed;
    p.compression.strain_max = strain_max;
    p.compression.output_strain_interval = 5e-4;
    p.compression.bond_stress_strains = vec![];
    p
}

/// E and sigma_c change by less than 2 % when the wall speed is halved
/// (issue 4). N = 256 at the paper's reference point, to 1.5x the strain of
/// the first failure at the default speed.
#[test]
fn quasi_static_when_wall_speed_is_halved() {
    let p = packing(256, 0.3, 0.13, 3, 600);
    let mut results = Vec::new();
    for speed in [0.01, 0.005] {
        let pr = params(speed, 0.2);
        let mut spec = prepare(&p, &pr).unwrap();
        assert!(spec.info.spanning);
        let run = compress(&mut spec, &pr, &AtomicBool::new(false), &mut Silent);
        assert_eq!(run.status, RunStatus::Completed);
        // failure events name the packing's spheres: each failed pair was
        // within the bond gap rule in the packing (the specimen's own order
        // is spatial; a sphere named by that order would be a random one)
        assert!(!run.events.is_empty());
        let d_bond = 2.0 * p.radius * (1.0 + pr.compression.bond_gap_ratio);
        for e in &run.events {
            let (a, b) = (p.positions[e.i], p.positions[e.j]);
            let d: f64 = (0..3)
                .map(|k| {
                    let x = (b[k] - a[k]).rem_euclid(1.0);
                    x.min(1.0 - x).powi(2)
                })
                .sum::<f64>()
                .sqrt();
            assert!(
                d <= d_bond * (1.0 + 1e-9),
                "event {e:?}: packing distance {d}"
            );
        }
        let a = analyse(&run, &spec.info, &pr);
        let e = a.modulus.expect("E").modulus;
        let s = a.strength.expect("sigma_c");
        assert!(s.drop_found, "no failure before strain 0.2");
        results.push((e, s.sigma_c, s.strain_c));
    }
    let (e1, s1, c1) = results[0];
    let (e2, s2, c2) = results[1];
    let de = (e2 / e1 - 1.0).abs();
    let ds = (s2 / s1 - 1.0).abs();
    println!(
        "v 0.01: E {e1:.5e} sigma_c {s1:.5e} at {c1:.4}; v 0.005: E {e2:.5e} sigma_c {s2:.5e} at {c2:.4}; dE {de:.2e} dsigma {ds:.2e}"
    );
    assert!(de < 0.02, "E changed by {de}");
    assert!(ds < 0.02, "sigma_c changed by {ds}");
}

/// tau far above the percolation line: no bonded cluster spans the platens,
/// and E, sigma_c, lambda are reported undefined with the reason.
#[test]
fn no_spanning_cluster_is_reported() {
    let p = packing(128, 0.2, 3.0, 1, 100);
    let pr = params(0.01, 0.01);
    let mut spec = prepare(&p, &pr).unwrap();
    assert!(!spec.info.spanning);
    assert!(spec.info.largest_cluster_fraction < 0.5);
    let run = compress(&mut spec, &pr, &AtomicBool::new(false), &mut Silent);
    let a = analyse(&run, &spec.info, &pr);
    assert!(a.modulus.is_none() && a.strength.is_none() && a.consolidation.is_none());
    assert!(
        a.notes[0].contains("no bonded cluster spans"),
        "{:?}",
        a.notes
    );
}

/// A stop request ends the run at once with a consistent partial curve.
#[test]
fn interruption_keeps_a_consistent_partial_curve() {
    let p = packing(128, 0.3, 0.13, 2, 100);
    let pr = params(0.01, 0.1);
    let mut spec = prepare(&p, &pr).unwrap();
    let run = compress(&mut spec, &pr, &AtomicBool::new(true), &mut Silent);
    assert!(matches!(run.status, RunStatus::Interrupted { .. }));
    assert_eq!(run.rows.len(), 1, "only the initial row");
    assert_eq!(run.steps, 0);
}

/// Grip seating: the spheres cut by the box faces move with the platens,
/// the walls touch none of them, bonds across the z face are dropped, and
/// the load is carried from the first rows (toe below one output interval
/// of strain); touch seating starts with a convex toe.
#[test]
fn grip_seating_has_no_toe_and_touch_seating_reports_one() {
    let p = packing(256, 0.3, 0.13, 3, 600);
    let r = p.radius;
    let pr = params(0.01, 0.08);
    let mut spec = prepare(&p, &pr).unwrap();
    let info = spec.info.clone();
    assert_eq!(info.height, 1.0);
    assert!((info.phi0 - 0.3).abs() < 1e-12);
    // every SHS contact that does not cross the z face is bonded (gap 0)
    let inside = p
        .contacts
        .iter()
        .filter(|c| {
            let dz = p.positions[c[0]][2].rem_euclid(1.0) - p.positions[c[1]][2].rem_euclid(1.0);
            dz.abs() < 0.5
        })
        .count();
    let crossing = p.contacts.len() - inside;
    assert!(crossing > 0, "some contacts cross the z face");
    // (the specimen orders the spheres spatially: packing indices through
    // `packing_index`)
    let pk = &spec.packing_index;
    // a permutation, and sphere k of the specimen is packing sphere pk[k]
    let mut seen = vec![false; p.n];
    for (k, &i) in pk.iter().enumerate() {
        assert!(!seen[i]);
        seen[i] = true;
        let x = spec.sim.state().position[k];
        for a in 0..3 {
            assert_eq!(x[a], p.positions[i][a].rem_euclid(1.0));
        }
    }
    let bonded: std::collections::HashSet<(usize, usize)> = spec
        .sim
        .bonds()
        .map(|b| {
            let (i, j) = (pk[b.i as usize], pk[b.j as usize]);
            (i.min(j), i.max(j))
        })
        .collect();
    for c in &p.contacts {
        let dz = p.positions[c[0]][2].rem_euclid(1.0) - p.positions[c[1]][2].rem_euclid(1.0);
        assert_eq!(
            bonded.contains(&(c[0].min(c[1]), c[0].max(c[1]))),
            dz.abs() < 0.5,
            "contact {c:?}"
        );
    }
    let expected_grips = p
        .positions
        .iter()
        .filter(|x| x[2].rem_euclid(1.0) < r || x[2].rem_euclid(1.0) > 1.0 - r)
        .count();
    assert_eq!(info.grip_bottom + info.grip_top, expected_grips);
    let walls = spec.sim.walls().to_vec();
    for (i, x) in spec.sim.state().position.iter().enumerate() {
        for w in &walls {
            assert!(
                w.distance(x) >= r - 1e-12,
                "sphere {i} overlaps a wall at the start"
            );
        }
    }
    let run = compress(&mut spec, &pr, &AtomicBool::new(false), &mut Silent);
    let a = analyse(&run, &info, &pr);
    let m = a.modulus.expect("E");
    let toe_grip = -m.intercept / m.modulus;
    let mut pt = params(0.01, 0.12);
    pt.compression.seating = Seating::Touch;
    let mut spec_t = prepare(&p, &pt).unwrap();
    let run_t = compress(&mut spec_t, &pt, &AtomicBool::new(false), &mut Silent);
    let mt = analyse(&run_t, &spec_t.info, &pt).modulus.expect("E touch");
    let toe_touch = -mt.intercept / mt.modulus;
    println!(
        "grip: E {:.4e} toe {toe_grip:.4}; touch: E {:.4e} toe {toe_touch:.4}",
        m.modulus, mt.modulus
    );
    assert!(toe_grip.abs() < 5e-3, "grip toe {toe_grip}");
    assert!(
        toe_touch > toe_grip,
        "touch toe {toe_touch} vs grip {toe_grip}"
    );
}

/// The same packing and parameters give the same curve, bit for bit.
#[test]
fn same_inputs_same_curve() {
    let p = packing(128, 0.3, 0.13, 4, 100);
    let pr = params(0.02, 0.02);
    let mut a = prepare(&p, &pr).unwrap();
    let mut b = prepare(&p, &pr).unwrap();
    let ra = compress(&mut a, &pr, &AtomicBool::new(false), &mut Silent);
    let rb = compress(&mut b, &pr, &AtomicBool::new(false), &mut Silent);
    let sa: Vec<f64> = ra.rows.iter().map(|r| r.stress).collect();
    let sb: Vec<f64> = rb.rows.iter().map(|r| r.stress).collect();
    assert_eq!(sa, sb);
    assert!(sa.last().unwrap() > &0.0);
}

/// Two stress measures agree (issue 27): in a touch-seated compression,
/// at every row past the toe (platen stress above 0.3 of its largest), the
/// virial stress of the spheres ([`VirialStress`], bonds and contacts with
/// their branch vectors) over the volume between the planes through the
/// centres of the spheres touching the walls, A (H - 2R), equals the
/// platens' stress (mean of top and bottom) within 1 %. The identity is
/// exact in static equilibrium (each wall contact's branch vector is R);
/// what is left is inertia, so halving the wall speed shrinks it (measured:
/// largest 0.93 % at 0.01 m/s, 0.57 % at 0.005, 0.22 % at 0.0025). A dense,
/// sticky state point (0.35, 0.10), N = 256, where touch seating loads the
/// network within 1.5 % strain; at (0.3, 0.13) this small specimen stays
/// in its toe to 3 %.
#[test]
fn virial_stress_of_the_bulk_equals_the_platen_stress() {
    struct Virial {
        area: f64,
        height: f64,
        radius: f64,
        /// (strain, platen stress, virial sigma_zz, kinetic part)
        seen: Vec<(f64, f64, f64, f64)>,
    }
    impl Observer for Virial {
        fn row(&mut self, rows: &[CurveRow], sim: &System<LinearContact, ParallelBond>) {
            let r = rows.last().unwrap();
            let h = self.height * (1.0 - r.strain);
            let v = VirialStress::measure(sim, self.area * (h - 2.0 * self.radius));
            let platen = 0.5 * (r.stress + r.stress_bottom);
            self.seen
                .push((r.strain, platen, v.tensor[(2, 2)], v.kinetic[(2, 2)]));
        }
    }
    let p = packing(256, 0.35, 0.1, 3, 600);
    // the largest relative difference past the toe at a wall speed
    let largest = |speed: f64| {
        let mut pr = params(speed, 0.03);
        pr.compression.seating = Seating::Touch;
        let mut spec = prepare(&p, &pr).unwrap();
        let mut obs = Virial {
            area: spec.info.area,
            height: spec.info.height,
            radius: spec.info.radius,
            seen: Vec::new(),
        };
        let run = compress(&mut spec, &pr, &AtomicBool::new(false), &mut obs);
        assert_eq!(run.status, RunStatus::Completed);
        let peak = obs.seen.iter().map(|s| s.1).fold(0.0, f64::max);
        assert!(peak > 2e3, "loaded: largest platen stress {peak} Pa");
        let mut worst: f64 = 0.0;
        let mut compared = 0;
        for &(strain, platen, zz, kinetic) in &obs.seen {
            if platen < 0.3 * peak {
                continue; // the toe: contacts still closing
            }
            compared += 1;
            let rel = (zz / platen - 1.0).abs();
            assert!(
                rel < 0.01,
                "{speed} m/s, strain {strain}: virial sigma_zz {zz} Pa vs platens {platen} Pa"
            );
            assert!(kinetic.abs() < 1e-3 * zz, "kinetic part {kinetic} Pa");
            worst = worst.max(rel);
        }
        assert!(compared >= 20, "only {compared} rows compared");
        worst
    };
    let (fast, slow) = (largest(0.005), largest(0.0025));
    assert!(
        slow < 0.6 * fast,
        "the difference is inertia: {slow} at 0.0025 m/s vs {fast} at 0.005"
    );
}
