//! The deforming periodic cell against closed forms: free spheres ride the
//! affine field, a simple cubic bonded lattice under uniaxial and isotropic
//! strain gives sigma = (kn + kn_b A) eps / a plus its dashpot, the cell
//! stress is the virial, the energy account closes, no contact is missed in
//! a sheared dense packing, and a cell run resumes bit for bit at any
//! thread count.

use nalgebra::{Matrix3, Vector3};
use rand::{RngExt, SeedableRng};
use shsdem::dem::{MaterialParams, ParticleSpec, Simulation, SolverParams, SystemBuilder};
use shsdem::experiment::probes::VirialStress;
use shsdem::space::PeriodicBox;
use std::f64::consts::PI;

pub const R: f64 = 0.01;

/// A periodic simple cubic lattice of n^3 touching spheres (spacing 2R),
/// every neighbour pair bonded, in a cube of side 2Rn.
pub fn lattice(n: usize, threads: usize) -> (Simulation, f64) {
    let a = 2.0 * R;
    let bx = PeriodicBox::cube(a * n as f64);
    let id = |i: usize, j: usize, k: usize| (k * n + j) * n + i;
    let mut specs = Vec::new();
    let mut bonds = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let p = Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * a;
                specs.push(ParticleSpec::new(p, R));
                bonds.push((id(i, j, k), id((i + 1) % n, j, k)));
                bonds.push((id(i, j, k), id(i, (j + 1) % n, k)));
                bonds.push((id(i, j, k), id(i, j, (k + 1) % n)));
            }
        }
    }
    let bonds = bonds
        .into_iter()
        .map(|(i, j): (usize, usize)| (i.min(j), i.max(j)))
        .collect::<Vec<_>>();
    let sim = SystemBuilder::new(bx)
        .solver(SolverParams {
            threads,
            ..SolverParams::default()
        })
        .particles(specs)
        .bonds(bonds)
        .build()
        .unwrap();
    (sim, a)
}

/// kn of the contact and kn_b A of the bond between two spheres of radius R.
pub fn stiffnesses(m: &MaterialParams) -> (f64, f64) {
    let rb = m.bond_radius_ratio * R;
    let kb = m.bond_modulus / (2.0 * R) * PI * rb * rb;
    let kn = PI * R * m.contact_modulus / 2.0;
    (kn, kb)
}

/// The contact dashpot c_n = 2 beta sqrt(m_c kn) of two lattice spheres
/// of mass `mass`, beta = -ln e / sqrt(pi^2 + ln^2 e).
pub fn dashpot(m: &MaterialParams, mass: f64) -> f64 {
    let (kn, _) = stiffnesses(m);
    let l = m.restitution.ln();
    let beta = -l / (PI * PI + l * l).sqrt();
    2.0 * beta * (0.5 * mass * kn).sqrt()
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// Spheres far apart (no contact, no bond) at rest keep their fractional
/// coordinates while the cell stretches, compresses and shears, and the
/// cell matrix is the product of the steps' (I + L dt).
#[test]
fn free_spheres_ride_the_affine_field() {
    let l0 = 0.2;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut specs = Vec::new();
    for k in 0..3 {
        for j in 0..3 {
            for i in 0..3 {
                let jitter = Vector3::new(rng.random(), rng.random(), rng.random()) * 0.01;
                let p = (Vector3::new(i as f64, j as f64, k as f64) * (1.0 / 3.0)
                    + Vector3::repeat(0.1)
                    + jitter)
                    * l0;
                specs.push(ParticleSpec::new(p, 0.004));
            }
        }
    }
    let mut sim = SystemBuilder::new(PeriodicBox::cube(l0))
        .particles(specs)
        .build()
        .unwrap();
    let s0: Vec<Vector3<f64>> = sim
        .state()
        .position
        .iter()
        .map(|x| sim.periodic_box().fractional(x))
        .collect();
    let dt = sim.dt();
    let steps = 2000;
    // strain rates such that the cell reaches ~1-4 % in each component
    let rate = 0.02 / (steps as f64 * dt);
    let l = Matrix3::new(
        rate,
        0.5 * rate,
        -rate,
        0.0,
        -2.0 * rate,
        1.5 * rate,
        0.0,
        0.0,
        rate,
    );
    sim.set_velocity_gradient(l).unwrap();
    let mut h = PeriodicBox::cube(l0).matrix();
    for _ in 0..steps {
        sim.step().unwrap();
        h = (Matrix3::identity() + l * dt) * h;
    }
    let bx = *sim.periodic_box();
    assert!(bx.is_tilted());
    assert!(
        (bx.matrix() - h).norm() < 1e-15 * l0,
        "{} vs {h}",
        bx.matrix()
    );
    for (x, s) in sim.state().position.iter().zip(&s0) {
        let mut ds = bx.fractional(x) - s;
        ds.apply(|c| *c -= c.round());
        assert!(ds.norm() < 1e-12, "moved off the affine field by {ds}");
    }
    assert_eq!(sim.energies().work_cell, 0.0);
}

/// Uniaxial strain (L_zz = -rate) of the lattice: every sphere stays on
/// the affine field by symmetry, so sigma_zz is
/// ((kn + kn_b A) (a0 - a) + c_n rate a) / a0^2 (the contact dashpot
/// c_n = 2 beta sqrt(m_c kn) on the closing speed rate a is what the
/// loading rate adds: 0.2 % here), sigma_xx and sigma_yy are zero (central
/// springs, no lateral strain), and there is no kinetic part.
#[test]
fn a_lattice_under_uniaxial_strain_follows_the_closed_form() {
    let (mut sim, a0) = lattice(4, 1);
    let m = MaterialParams::default();
    let (kn, kb) = stiffnesses(&m);
    let steps = 3000;
    let rate = 1e-3 / (steps as f64 * sim.dt());
    sim.set_velocity_gradient(Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -rate))
        .unwrap();
    sim.run(steps).unwrap();
    let lz0 = a0 * 4.0;
    let a = sim.periodic_box().lengths[2] / 4.0;
    let strain = 1.0 - sim.periodic_box().lengths[2] / lz0;
    assert!(rel(strain, 1e-3) < 1e-3, "strain {strain}");
    let dashpot = dashpot(&m, sim.state().mass[0]) * rate * a;
    let want = ((kn + kb) * (a0 - a) + dashpot) / (a0 * a0);
    let s = sim.cell_stress();
    println!(
        "uniaxial strain {strain:.6e}: sigma_zz {:.9e} Pa, closed form {want:.9e} Pa \
         (dashpot {:.3e} of it), sigma_xx {:.3e} Pa",
        s[(2, 2)],
        dashpot / (want * a0 * a0),
        s[(0, 0)]
    );
    assert!(rel(s[(2, 2)], want) < 1e-6);
    for (r, c) in [(0, 0), (1, 1), (0, 1), (0, 2), (1, 2)] {
        assert!(
            s[(r, c)].abs() < 1e-9 * want,
            "sigma_{r}{c} = {}",
            s[(r, c)]
        );
    }
    // the probe measures the same tensor from the public accessors
    let probe = VirialStress::measure(&sim, sim.periodic_box().volume());
    assert!((probe.tensor - s).norm() < 1e-9 * want);
    // the cell's work is stored in bonds and contacts or dissipated by the dashpot
    let e = sim.energies();
    let stored = e.bond_elastic + e.contact_elastic + e.kinetic_translational;
    let closed = e.work_cell - stored - e.dissipated;
    println!(
        "work {:.6e} J, stored {stored:.6e} J, dissipated {:.3e} J",
        e.work_cell, e.dissipated
    );
    assert!(e.work_cell > 0.0);
    assert!(
        closed.abs() < 1e-5 * e.work_cell,
        "energy account off by {closed:e} J"
    );
}

/// Isotropic strain of the lattice: the same modulus on each axis.
#[test]
fn a_lattice_under_isotropic_strain_has_one_modulus() {
    let (mut sim, a0) = lattice(4, 1);
    let steps = 2000;
    let rate = 5e-4 / (steps as f64 * sim.dt());
    sim.set_velocity_gradient(Matrix3::identity() * -rate)
        .unwrap();
    sim.run(steps).unwrap();
    let s = sim.cell_stress();
    let strain: Vec<f64> = (0..3)
        .map(|k| 1.0 - sim.periodic_box().lengths[k] / (4.0 * a0))
        .collect();
    for k in 0..3 {
        let e = s[(k, k)] / strain[k];
        let e0 = s[(0, 0)] / strain[0];
        println!(
            "axis {k}: sigma {:.9e} Pa at strain {:.6e}: {e:.9e} Pa",
            s[(k, k)],
            strain[k]
        );
        assert!(rel(e, e0) < 1e-9, "axis {k}: {e} vs {e0}");
    }
    assert!(s[(0, 1)].abs() + s[(0, 2)].abs() + s[(1, 2)].abs() < 1e-9 * s[(0, 0)]);
}

/// A dense random packing of unbonded spheres, compressed and sheared: the
/// Verlet list, rebuilt by the deformed-cell rule, misses no touching pair.
#[test]
fn a_sheared_dense_packing_misses_no_contact() {
    let l0 = 0.16;
    let n_side = 7;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let mut specs = Vec::new();
    let sp = l0 / n_side as f64;
    for k in 0..n_side {
        for j in 0..n_side {
            for i in 0..n_side {
                let jitter = Vector3::new(rng.random(), rng.random(), rng.random()) * 0.1 * sp;
                let p =
                    Vector3::new(i as f64 + 0.45, j as f64 + 0.45, k as f64 + 0.45) * sp + jitter;
                let r = 0.5 * sp * (0.9 + 0.15 * rng.random::<f64>());
                specs.push(ParticleSpec::new(p, r));
            }
        }
    }
    let mut sim = SystemBuilder::new(PeriodicBox::cube(l0))
        .particles(specs)
        .build()
        .unwrap();
    let steps = 4000;
    let rate = 0.06 / (steps as f64 * sim.dt());
    sim.set_velocity_gradient(Matrix3::new(
        -0.3 * rate,
        0.0,
        rate,
        0.0,
        -0.3 * rate,
        0.4 * rate,
        0.0,
        0.0,
        -0.5 * rate,
    ))
    .unwrap();
    let mut checked = 0;
    for _ in 0..steps / 200 {
        sim.run(200).unwrap();
        let st = sim.state();
        let bx = sim.periodic_box();
        let mut touching = 0;
        for i in 0..st.len() {
            for j in i + 1..st.len() {
                if bx.delta(&st.position[i], &st.position[j]).norm() < st.radius[i] + st.radius[j] {
                    touching += 1;
                }
            }
        }
        assert_eq!(sim.touching_contacts(), touching);
        checked += touching;
    }
    assert!(checked > 500, "only {checked} touching pairs checked");
    assert!(sim.periodic_box().is_tilted());
}

/// A cell run stopped half way, saved, restored into a fresh system and
/// continued gives the bits of the run straight through, at 1 and 2 threads.
#[test]
fn a_cell_run_resumes_bit_for_bit_at_any_thread_count() {
    let rate_of = |sim: &Simulation| 2e-3 / (2000.0 * sim.dt());
    let grad =
        |rate: f64| Matrix3::new(0.0, 0.0, 0.7 * rate, 0.0, 0.2 * rate, 0.0, 0.0, 0.0, -rate);
    let bits = |sim: &Simulation| {
        let st = sim.state();
        st.position
            .iter()
            .chain(&st.velocity)
            .chain(&st.angular_velocity)
            .flat_map(|v| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
            .chain(sim.cell_stress().iter().map(|c| c.to_bits()))
            .collect::<Vec<u64>>()
    };
    let (mut straight, _) = lattice(4, 1);
    let g = grad(rate_of(&straight));
    straight.set_velocity_gradient(g).unwrap();
    straight.run(1000).unwrap();
    for threads in [1, 2] {
        let (mut first, _) = lattice(4, threads);
        first.set_velocity_gradient(g).unwrap();
        first.run(500).unwrap();
        let saved = serde_json::to_string(&first.save_state()).unwrap();
        let (mut resumed, _) = lattice(4, threads);
        resumed
            .restore_state(serde_json::from_str(&saved).unwrap())
            .unwrap();
        assert!(resumed.is_cell());
        resumed.run(500).unwrap();
        assert_eq!(bits(&resumed), bits(&straight), "{threads} threads");
        assert_eq!(resumed.periodic_box(), straight.periodic_box());
    }
}

/// What a fixed box cannot follow is refused with the reason.
#[test]
fn a_gradient_the_cell_cannot_follow_is_refused() {
    let (mut sim, _) = lattice(4, 1);
    let lower = Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
    let e = sim.set_velocity_gradient(lower).unwrap_err().to_string();
    assert!(e.contains("L_zx") && e.contains("upper triangular"), "{e}");
    let open = PeriodicBox::orthorhombic([0.2, 0.2, 0.2], [true, true, false]);
    let mut walled = SystemBuilder::new(open)
        .particle(ParticleSpec::new(Vector3::new(0.1, 0.1, 0.1), R))
        .build()
        .unwrap();
    let e = walled
        .set_velocity_gradient(Matrix3::identity())
        .unwrap_err()
        .to_string();
    assert!(e.contains("periodic on every axis"), "{e}");
}
