//! The static solve against closed forms: a simple cubic bonded lattice
//! between grips (E from the bond and contact stiffnesses) and the bonded
//! cantilever (the discrete chain result of `tests/suite/dem_cantilever.rs`).

use nalgebra::Vector3;
use shsdem::dem::{MaterialParams, ParticleSpec, Simulation, SystemBuilder};
use shsdem::experiment::setup::Member;
use shsdem::space::PeriodicBox;
use shsdem::statics::{
    ContactState, EquilibriumSolver, Motion, Network, NetworkOptions, Start, StaticsOptions,
    static_modulus,
};
use std::f64::consts::PI;

const R: f64 = 0.01;

/// kn_b A and kn at Table I for two spheres of radius R.
fn stiffnesses(m: &MaterialParams) -> (f64, f64) {
    let rb = m.bond_radius_ratio * R;
    let kn_b = m.bond_modulus / (2.0 * R);
    let kn = PI * R * m.contact_modulus / 2.0;
    (kn_b * PI * rb * rb, kn)
}

/// A simple cubic lattice of 3 x 3 columns (periodic in x and y) and `nz`
/// layers at spacing a = 2R (1 + gap), every neighbour pair bonded; bottom
/// layer gripped by the fixed platen, top layer by the moving one.
fn lattice(nz: usize, gap: f64) -> (Simulation, Vec<Member>, f64, f64, f64) {
    let a = 2.0 * R * (1.0 + gap);
    let nxy = 3;
    let l = nxy as f64 * a;
    let bx = PeriodicBox {
        lengths: [l, l, 1.0],
        periodic: [true, true, false],
        tilt: [0.0; 3],
    };
    let id = |i: usize, j: usize, k: usize| (k * nxy + j) * nxy + i;
    let mut specs = Vec::new();
    let mut member = Vec::new();
    for k in 0..nz {
        for j in 0..nxy {
            for i in 0..nxy {
                let p = Vector3::new(
                    a * (i as f64 + 0.5),
                    a * (j as f64 + 0.5),
                    0.3 + a * k as f64,
                );
                specs.push(ParticleSpec::new(p, R));
                member.push(match k {
                    0 => Member::Bottom,
                    k if k == nz - 1 => Member::Top,
                    _ => Member::Free,
                });
            }
        }
    }
    let mut bonds = Vec::new();
    for k in 0..nz {
        for j in 0..nxy {
            for i in 0..nxy {
                bonds.push((id(i, j, k), id((i + 1) % nxy, j, k)));
                bonds.push((id(i, j, k), id(i, (j + 1) % nxy, k)));
                if k + 1 < nz {
                    bonds.push((id(i, j, k), id(i, j, k + 1)));
                }
            }
        }
    }
    let sim = SystemBuilder::new(bx)
        .particles(specs)
        .bonds(bonds)
        .build()
        .unwrap();
    let height = a * (nz - 1) as f64;
    (sim, member, height, l * l, a)
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// Each column is a chain of nz - 1 springs kn_b A in series between the
/// grips; by symmetry the layers translate rigidly (no lateral motion, no
/// rotation), so the horizontal bonds carry nothing and
/// sigma = (columns) kn_b A delta / (nz - 1) / (3a)^2, eps = delta / ((nz - 1) a):
/// E = kn_b A / a. With touching spheres the contact (kn = pi E_u R / 2)
/// closes in parallel with every vertical bond: E = (kn_b A + kn) / a.
#[test]
fn simple_cubic_lattice_modulus() {
    let m = MaterialParams::default();
    let (kb, kn) = stiffnesses(&m);
    for (gap, parallel) in [(0.01, 0.0), (0.0, kn)] {
        let (sim, member, h, area, a) = lattice(6, gap);
        let r = static_modulus(&sim, &member, h, area, &StaticsOptions::default()).unwrap();
        let expected = (kb + parallel) / a;
        println!(
            "lattice gap {gap}: E = {:.12e} Pa vs {expected:.12e} Pa ({} contacts closed)",
            r.tangent_modulus, r.contacts.active_tangent
        );
        assert!(rel(r.tangent_modulus, expected) < 1e-9);
        // vertical bonds between grips: 9 per layer gap
        let closed = if parallel > 0.0 { 9 * 5 } else { 0 };
        assert_eq!(r.contacts.active_tangent, closed);
        assert_eq!(r.contacts.slipping_tangent, 0);
        assert_eq!(r.spheres.load_bearing, 9 * 4);
        assert_eq!(r.spheres.floppy, 0);
        // compressed bonds with no bending never reach a strength
        assert!(r.tangent_failure.is_none());
        // the path reproduces the tangent until the first gap closes
        // (gap 0.01: at strain 0.01 / 1.01)
        let p = &r.path[1];
        assert!(rel(p.stress / p.strain, expected) < 1e-9, "{p:?}");
        assert!(rel(p.stress_bottom, p.stress) < 1e-9);
    }
}

/// The discrete bonded chain under a tip load (derivation in
/// tests/suite/dem_cantilever.rs): theta_m - theta_{m-1} = P (n - m + 1/2) L / (kn_b I),
/// shear P / (ks_b A) per bond, w_n = sum [P/(ks_b A) + (theta_m + theta_{m-1}) L/2].
fn discrete_tip_deflection(n: usize, p: f64, l: f64, kb: f64, ksa: f64) -> f64 {
    let mut theta = vec![0.0; n + 1];
    for m in 1..=n {
        theta[m] = theta[m - 1] + p * ((n - m) as f64 + 0.5) * l / kb;
    }
    (1..=n)
        .map(|m| p / ksa + (theta[m] + theta[m - 1]) * l / 2.0)
        .sum()
}

#[test]
fn bonded_cantilever_tip_deflection() {
    let mat = MaterialParams::default();
    let rb = mat.bond_radius_ratio * R;
    let kn_b = mat.bond_modulus / (2.0 * R);
    let ks_b = kn_b / mat.bond_kappa();
    let (area, inertia) = (PI * rb * rb, PI * rb.powi(4) / 4.0);
    let n = 5;
    let l = 2.0 * R * 1.01;
    let p = 0.3;
    let expected = discrete_tip_deflection(n, p, l, kn_b * inertia, ks_b * area);
    let x0 = Vector3::new(0.3, 0.5, 0.5);
    let mut specs: Vec<ParticleSpec> = (0..=n)
        .map(|m| ParticleSpec::new(x0 + Vector3::x() * (m as f64 * l), R))
        .collect();
    specs[n].external_force = -Vector3::z() * p;
    let bx = PeriodicBox {
        lengths: [1.0; 3],
        periodic: [true, true, false],
        tilt: [0.0; 3],
    };
    let sim = SystemBuilder::new(bx)
        .material(mat)
        .particles(specs)
        .bonds((1..=n).map(|m| (m - 1, m)))
        .build()
        .unwrap();
    let mut member = vec![Member::Free; n + 1];
    member[0] = Member::Bottom;
    let net = Network::new(&sim, &member, &NetworkOptions::default()).unwrap();
    assert_eq!(net.spheres.dangling, n);
    assert_eq!(net.spheres.load_bearing, 0);
    let mut solver = EquilibriumSolver::new(&net).unwrap();
    let zero = vec![ContactState::default(); net.contacts.len()];
    let eq = solver
        .solve(0.0, 1.0, &zero, &vec![0.0; net.dofs], Start::Step, 10)
        .unwrap();
    let Motion::Free(d) = net.motion[n] else {
        panic!("tip is free")
    };
    let w = -eq.q[d + 2];
    println!("cantilever: tip {w:.12e} m vs discrete {expected:.12e} m");
    assert!(rel(w, expected) < 1e-9);
    // the 1 % gaps stay open: bending does not change them to first order
    assert_eq!(eq.active_contacts(), 0);
    // the clamp carries the load: reaction on the held sphere
    assert!(rel(eq.reaction_bottom, p) < 1e-9, "{}", eq.reaction_bottom);
}

/// A failed bond leaves its pair's contact: in the touching lattice with
/// the 9 vertical bonds of one layer gap broken, each column is nz - 2
/// springs kn_b A + kn in series with one contact kn, so
/// E = (nz - 1) / a / ((nz - 2) / (kn_b A + kn) + 1 / kn). A ground spring
/// of 1e-9 kn on every unknown moves E by about that fraction.
#[test]
fn broken_bonds_leave_the_contact_in_series() {
    let m = MaterialParams::default();
    let (kb, kn) = stiffnesses(&m);
    let nz = 6;
    let (sim, member, h, area, a) = lattice(nz, 0.0);
    let net = Network::new(&sim, &member, &NetworkOptions::default()).unwrap();
    let z0 = sim.state().position[0].z;
    // the vertical bonds between layers 2 and 3
    let layer = |i: usize| ((sim.state().position[i].z - z0) / a).round() as usize;
    let cut: Vec<usize> = (0..net.bonds.len())
        .filter(|&k| {
            let l = &net.bonds[k].link;
            let (la, lb) = (layer(l.a), layer(l.b));
            la.min(lb) == 2 && la.max(lb) == 3
        })
        .collect();
    assert_eq!(cut.len(), 9, "one vertical bond per column");
    let zero = vec![ContactState::default(); net.contacts.len()];
    let none = vec![0.0; net.dofs];
    let expected = (nz - 1) as f64 / a / ((nz - 2) as f64 / (kb + kn) + 1.0 / kn);
    for ground in [0.0, 1e-9 * kn] {
        let mut solver = EquilibriumSolver::with_ground(&net, ground).unwrap();
        for &k in &cut {
            solver.break_bond(k);
        }
        assert!(solver.is_broken(cut[0]) && !solver.is_broken(0));
        let eq = solver
            .solve(h, 0.0, &zero, &none, Start::Tangent, 20)
            .unwrap();
        let e = eq.reaction_top / area;
        println!("broken layer, ground {ground:.3e} N/m: E = {e:.12e} Pa vs {expected:.12e} Pa");
        let tol = if ground == 0.0 { 1e-9 } else { 1e-6 };
        assert!(rel(e, expected) < tol, "E {e} vs {expected}");
        assert!(rel(eq.reaction_bottom, eq.reaction_top) < tol);
        // the broken bonds carry nothing, the others the column force
        for (k, l) in eq.bonds.iter().enumerate() {
            if cut.contains(&k) {
                assert_eq!(l.normal_force, 0.0);
            }
        }
    }
    // against the intact lattice: E drops as the closed form says
    let intact = (kb + kn) / a;
    assert!(expected < intact);
}
