//! Bond bookkeeping through failures. After a failure the solver moves the
//! broken bonds of each particle chunk behind the intact ones (so groups of
//! four bonds stay intact for the SIMD lanes); the public view stays by id:
//! `bonds()`, `bond_report`, `bond_force` and the failure events name the
//! same bonds as when they were built, and the run is the same for any
//! thread count.

use crate::common;

use nalgebra::Vector3;
use shsdem::dem::{FailureEvent, SolverParams};

struct Outcome {
    positions: Vec<Vector3<f64>>,
    events: Vec<FailureEvent>,
    forces: Vec<Vector3<f64>>,
}

/// A bonded aggregate (N = 400, phi = 0.3) pressed by a fast wall
/// ([`common::pressed_aggregate`]), so that bonds fail in many chunks;
/// checks the id view and returns the end state.
fn pressed(threads: usize) -> Outcome {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let (mut sim, _) = common::pressed_aggregate(400, SolverParams::default());
        let built: Vec<(u32, u32)> = sim.bonds().map(|b| (b.i, b.j)).collect();
        let mut events = Vec::new();
        for _ in 0..6 {
            sim.run(1000).unwrap();
            events.extend(sim.drain_failure_events());
        }
        let broken = sim.broken_bonds();
        assert!(broken >= 30, "only {broken} bonds failed");
        // the id view is the build order
        let now: Vec<(u32, u32)> = sim.bonds().map(|b| (b.i, b.j)).collect();
        assert_eq!(now, built);
        // one event per broken bond, naming it by id
        assert_eq!(events.len(), broken);
        let mut seen = vec![false; built.len()];
        for e in &events {
            assert!(!seen[e.bond], "bond {} failed twice", e.bond);
            seen[e.bond] = true;
            assert_eq!(built[e.bond], (e.i as u32, e.j as u32));
        }
        // the loads by id belong to that bond: zero when broken, and for an
        // intact bond the force on j splits into the reported normal force
        // along the current normal and the reported shear force (1e-9: the
        // rounding of one projection)
        let st = sim.state();
        let mut forces = Vec::new();
        for (id, b) in sim.bonds().enumerate() {
            assert_eq!(seen[id], !b.intact, "bond {id}");
            let f = sim.bond_force(id).force;
            forces.push(f);
            if !b.intact {
                assert_eq!(f, Vector3::zeros());
                continue;
            }
            let rep = sim.bond_report(id);
            let d = sim
                .periodic_box()
                .min_image(st.position[b.j as usize] - st.position[b.i as usize]);
            let n = d / d.norm();
            let scale = f.norm().max(1e-30);
            assert!(
                (f.dot(&n).abs() - rep.normal_force.abs()).abs() <= 1e-9 * scale,
                "bond {id}: normal {} vs reported {}",
                f.dot(&n),
                rep.normal_force
            );
            let shear = f - n * f.dot(&n);
            assert!(
                (shear.norm() - rep.shear_force.norm()).abs() <= 1e-9 * scale,
                "bond {id}: shear {} vs reported {}",
                shear.norm(),
                rep.shear_force.norm()
            );
        }
        Outcome {
            positions: st.position.clone(),
            events,
            forces,
        }
    })
}

#[test]
fn bonds_keep_their_ids_through_failures_for_any_thread_count() {
    let a = pressed(1);
    let b = pressed(2);
    assert_eq!(a.positions, b.positions);
    assert_eq!(a.forces, b.forces);
    let ids = |o: &Outcome| {
        o.events
            .iter()
            .map(|e| (e.step, e.bond))
            .collect::<Vec<_>>()
    };
    assert_eq!(ids(&a), ids(&b));
}
