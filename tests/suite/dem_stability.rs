//! Stability limit, determinism across thread counts, parameter validation.

use crate::common;
use common::*;
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shsdem::Error;
use shsdem::dem::testpack::{radius_for, random_aggregate};
use shsdem::dem::{MaterialParams, ParticleSpec, Simulation, SolverParams, SystemBuilder, Wall};
use shsdem::space::PeriodicBox;

/// A compressed random bonded cluster between walls, Table I, random velocities.
fn scene(n: usize, seed: u64, solver: SolverParams, mat: MaterialParams) -> Simulation {
    let bx = PeriodicBox {
        lengths: [1.0; 3],
        periodic: [true, true, false],
        tilt: [0.0; 3],
    };
    let r = radius_for(n, 0.3, 1.0);
    let pos = random_aggregate(n, r, &bx, 0.0, 1.0, seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let specs: Vec<ParticleSpec> = pos
        .iter()
        .map(|p| {
            let mut s = ParticleSpec::new(*p, r);
            s.velocity = Vector3::new(
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
            ) * 0.2;
            s
        })
        .collect();
    let zmin = pos.iter().map(|p| p.z).fold(f64::INFINITY, f64::min) - r;
    let zmax = pos.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max) + r;
    SystemBuilder::new(bx)
        .material(mat)
        .solver(solver)
        .particles(specs)
        .bonds_by_gap(0.015)
        .wall(Wall::bottom(zmin, 0.0))
        .wall(Wall::top(zmax - 0.05 * r, -0.02))
        .build()
        .unwrap()
}

fn first_unstable(f: f64, steps: u64, mat: &MaterialParams) -> Option<Error> {
    let mut s = scene(
        300,
        5,
        SolverParams {
            dt_factor: f,
            ..Default::default()
        },
        mat.clone(),
    );
    s.run(steps).err()
}

#[test]
fn stability_limit_detected_and_default_safe() {
    let mat = MaterialParams::default();
    // Scan for the measured limit (printed; used to justify DEFAULT_DT_FACTOR).
    let mut limit = None;
    for f in [0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.2, 1.4, 1.7, 2.0] {
        if first_unstable(f, 3000, &mat).is_some() {
            limit = Some(f);
            break;
        }
    }
    println!("first unstable dt_factor in the scan: {limit:?}");
    // Well above the limit: stopped with a message naming the check and the fix.
    let err = first_unstable(3.0, 3000, &mat).expect("f = 3 must be unstable");
    let msg = err.to_string();
    println!("{msg}");
    assert!(matches!(err, Error::Unstable { .. }));
    assert!(msg.contains("check") && msg.contains("dt_factor"), "{msg}");
    // The default stays bounded over a long run (kinetic energy below its start:
    // the walls put in little, the dashpots dissipate).
    let mut s = scene(300, 5, SolverParams::default(), mat.clone());
    let e0 = s.energies().mechanical() + 1e-300;
    let mut e_max: f64 = 0.0;
    for _ in 0..20 {
        s.run(1000).unwrap();
        let e = s.energies();
        e_max = e_max.max(e.mechanical());
    }
    let e = s.energies();
    println!(
        "default f: E0 {e0:.3e}, max E {e_max:.3e}, work in {:.3e}",
        e.work_walls + e.work_external
    );
    assert!(e_max < e0 + e.work_walls.abs() + e.work_external.abs() + 1e-12);
    let lim = limit.expect("no instability found up to f = 2");
    assert!(shsdem::dem::DEFAULT_DT_FACTOR <= 0.5 * lim);
}

#[test]
fn bit_identical_for_1_and_2_threads() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut s = scene(800, 9, SolverParams::default(), MaterialParams::default());
            s.run(300).unwrap();
            (
                s.state().position.clone(),
                s.state().angular_velocity.clone(),
                s.energies().work_walls,
                s.energies().mechanical(),
            )
        })
    };
    let a = run(1);
    let b = run(2);
    assert!(a.2 != 0.0, "walls never touched");
    for (p, q) in a.0.iter().zip(&b.0) {
        assert_eq!(p, q);
    }
    assert_eq!(a.1, b.1);
    assert_eq!(a.2.to_bits(), b.2.to_bits());
    assert_eq!(a.3.to_bits(), b.3.to_bits());
}

fn name_of(e: Error) -> &'static str {
    match e {
        Error::InvalidParameter { name, .. } => name,
        other => panic!("expected InvalidParameter, got {other}"),
    }
}

#[test]
fn bad_parameters_are_named() {
    let base = || {
        SystemBuilder::new(unit_box()).particle(ParticleSpec::new(Vector3::new(0.5, 0.5, 0.5), R))
    };
    let cases: Vec<(&str, SystemBuilder)> = vec![
        (
            "restitution",
            base().material(MaterialParams {
                restitution: 1.5,
                ..Default::default()
            }),
        ),
        (
            "bond_modulus",
            base().material(MaterialParams {
                bond_modulus: -1.0,
                ..Default::default()
            }),
        ),
        (
            "friction",
            base().material(MaterialParams {
                friction: f64::NAN,
                ..Default::default()
            }),
        ),
        (
            "bond_radius_ratio",
            base().material(MaterialParams {
                bond_radius_ratio: 0.0,
                ..Default::default()
            }),
        ),
        (
            "dt_factor",
            base().solver(SolverParams {
                dt_factor: 0.0,
                ..Default::default()
            }),
        ),
        (
            "local_damping",
            base().solver(SolverParams {
                local_damping: 1.0,
                ..Default::default()
            }),
        ),
        (
            "particle.radius",
            base().particle(ParticleSpec::new(Vector3::zeros(), -1.0)),
        ),
        ("bonds", base().bond(0, 0)),
        (
            "wall.normal",
            base().wall(Wall {
                point: Vector3::zeros(),
                normal: Vector3::new(0.0, 0.0, 0.5),
                velocity: Vector3::zeros(),
            }),
        ),
        (
            // a wall across the periodic x axis
            "wall.normal",
            base().wall(Wall::new(
                Vector3::zeros(),
                Vector3::new(1.0, 0.0, 1.0),
                Vector3::zeros(),
            )),
        ),
        (
            "box.lengths",
            SystemBuilder::new(PeriodicBox {
                lengths: [0.04, 1.0, 1.0],
                periodic: [true, true, false],
                tilt: [0.0; 3],
            })
            .particle(ParticleSpec::new(Vector3::new(0.01, 0.5, 0.5), R)),
        ),
    ];
    for (name, b) in cases {
        let err = b
            .build()
            .err()
            .unwrap_or_else(|| panic!("{name}: accepted"));
        assert_eq!(name_of(err), name);
    }
}

/// The Verlet-skin neighbour list never misses a contact: after a compression
/// with a thin skin (many rebuilds), the touching pairs it reports equal a
/// brute-force search over all pairs with the minimum image.
#[test]
fn neighbour_list_misses_no_contact() {
    let solver = SolverParams {
        skin_ratio: 0.05,
        ..Default::default()
    };
    let mut s = scene(400, 13, solver, MaterialParams::default());
    let bx = *s.periodic_box();
    for _ in 0..10 {
        s.run(300).unwrap();
        let st = s.state();
        let mut brute = Vec::new();
        for i in 0..st.len() {
            for j in i + 1..st.len() {
                if bx.delta(&st.position[i], &st.position[j]).norm() < st.radius[i] + st.radius[j] {
                    brute.push((i, j));
                }
            }
        }
        let mut listed: Vec<(usize, usize)> = s.contact_forces().map(|(p, _)| p).collect();
        listed.sort();
        assert_eq!(listed, brute);
    }
    assert!(
        s.neighbor_builds() > 3,
        "only {} builds",
        s.neighbor_builds()
    );
    assert!(s.touching_contacts() > 0);
}
