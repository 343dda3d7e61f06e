//! The contact active set: two bonded touching pairs, one pushed together
//! (its contact closes in parallel with the bond) and one pulled apart (its
//! contact must stay open), against the hand solution; and the floppy parts
//! (a rattler, a floating bonded pair) left out.

use nalgebra::Vector3;
use shsdem::dem::{MaterialParams, ParticleSpec, SystemBuilder};
use shsdem::experiment::setup::Member;
use shsdem::space::PeriodicBox;
use shsdem::statics::{ContactState, EquilibriumSolver, Motion, Network, NetworkOptions, Start};
use std::f64::consts::PI;

const R: f64 = 0.01;

#[test]
fn tension_contact_opens_compression_contact_closes() {
    let m = MaterialParams::default();
    let rb = m.bond_radius_ratio * R;
    let kb = m.bond_modulus / (2.0 * R) * PI * rb * rb; // kn_b A
    let kn = PI * R * m.contact_modulus / 2.0;
    let p = 2.0; // N
    let x = |x: f64, y: f64| Vector3::new(x, y, 0.5);
    // pair A: 0 held, 1 pushed towards 0; pair B: 2 held, 3 pulled away
    let mut specs = vec![
        ParticleSpec::new(x(0.3, 0.3), R),
        ParticleSpec::new(x(0.3 + 2.0 * R, 0.3), R),
        ParticleSpec::new(x(0.3, 0.6), R),
        ParticleSpec::new(x(0.3 + 2.0 * R, 0.6), R),
        // a rattler and a floating bonded pair: held by nothing
        ParticleSpec::new(x(0.7, 0.3), R),
        ParticleSpec::new(x(0.7, 0.6), R),
        ParticleSpec::new(x(0.7 + 2.0 * R, 0.6), R),
    ];
    specs[1].external_force = -Vector3::x() * p;
    specs[3].external_force = Vector3::x() * p;
    let bx = PeriodicBox {
        lengths: [1.0; 3],
        periodic: [true, true, false],
        tilt: [0.0; 3],
    };
    let sim = SystemBuilder::new(bx)
        .material(m)
        .particles(specs)
        .bonds([(0, 1), (2, 3), (5, 6)])
        .build()
        .unwrap();
    let mut member = vec![Member::Free; 7];
    member[0] = Member::Bottom;
    member[2] = Member::Bottom;
    let net = Network::new(&sim, &member, &NetworkOptions::default()).unwrap();
    assert_eq!(net.spheres.floppy, 3);
    assert_eq!(net.spheres.dangling, 2);
    assert_eq!(net.dofs, 12);
    assert_eq!(net.motion[4], Motion::Excluded);
    // the floating pair's contact is not modelled; the two held pairs' are
    assert_eq!(net.contacts.len(), 2);
    let contact_of = |a: usize| {
        net.contacts
            .iter()
            .position(|c| c.link.a.min(c.link.b) == a)
            .unwrap()
    };
    let (ca, cb) = (contact_of(0), contact_of(2));
    let free = |i: usize| match net.motion[i] {
        Motion::Free(d) => d,
        _ => panic!("sphere {i} is free"),
    };
    let mut solver = EquilibriumSolver::new(&net).unwrap();
    let zero = vec![ContactState::default(); net.contacts.len()];
    // from both closed (the tangent's start) and from both open
    for start in [Start::Tangent, Start::Step] {
        let eq = solver
            .solve(0.0, 1.0, &zero, &vec![0.0; net.dofs], start, 10)
            .unwrap();
        let u1 = eq.q[free(1)];
        let u3 = eq.q[free(3)];
        println!(
            "{start:?}: u1 = {u1:.6e} m (hand {:.6e}), u3 = {u3:.6e} m (hand {:.6e}), {} iterations",
            -p / (kb + kn),
            p / kb,
            eq.iterations
        );
        assert!((u1 / (-p / (kb + kn)) - 1.0).abs() < 1e-9);
        assert!((u3 / (p / kb) - 1.0).abs() < 1e-9);
        assert!(eq.contacts[ca].active && !eq.contacts[cb].active);
        assert!(
            eq.iterations >= 2,
            "the wrong first guess must be corrected"
        );
        // the closed contact carries its share: P kn / (kn_b A + kn)
        let share = p * kn / (kb + kn);
        assert!((eq.contacts[ca].normal_force / share - 1.0).abs() < 1e-9);
        // nothing moves sideways or turns
        for d in [free(1), free(3)] {
            for c in 1..6 {
                assert!(
                    eq.q[d + c].abs() < 1e-12 * u3.abs() / R,
                    "dof {c}: {}",
                    eq.q[d + c]
                );
            }
        }
    }
}
