//! Cantilever: a straight chain of n + 1 bonded spheres, sphere 0 clamped, a
//! transverse tip load P on sphere n, static deflection against the discrete
//! spring-chain result.
//!
//! Derivation (small deflections, linear). Centres at x_m = m L (L = 2R + g,
//! g the 1 % gap that keeps the parallel contacts open); bond m joins spheres
//! m-1 and m with its contact point at (m - 1/2) L. Let w_m be the deflection
//! along P and theta_m the rotation (positive when it moves the +x side of a
//! sphere along P). Cutting through bond m, the part m..n carries the shear
//! force P and the moment of P about the contact point,
//!     M_m = P (n - m + 1/2) L.
//! The bending spring gives the relative rotation
//!     theta_m - theta_{m-1} = M_m / (kn_b I),
//! the shear spring the relative displacement of the contact point, seen from
//! sphere m (offset -L/2) and from sphere m-1 (offset +L/2),
//!     (w_m - theta_m L/2) - (w_{m-1} + theta_{m-1} L/2) = P / (ks_b A).
//! With w_0 = theta_0 = 0 the tip deflection is
//!     w_n = sum_{m=1..n} [ P/(ks_b A) + (theta_m + theta_{m-1}) L/2 ],
//!     theta_m = sum_{k=1..m} P (n - k + 1/2) L / (kn_b I).
//! (For large n this tends to the Timoshenko beam P l^3/(3 E_b I') + shear.)

use crate::common;
use common::*;
use nalgebra::Vector3;
use shsdem::dem::{MaterialParams, ParticleSpec, SolverParams, SystemBuilder};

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
fn cantilever_tip_deflection() {
    let mat = MaterialParams::default();
    let b = bond_const(&mat);
    let n = 5;
    let l = 2.0 * R * 1.01;
    let unit = discrete_tip_deflection(n, 1.0, l, b.kn * b.i, b.ks * b.a);
    let p = 0.01 * R / unit; // tip deflection 1 % of R: linear regime
    let expected = p * unit;
    let solver = SolverParams {
        local_damping: 0.7,
        ..Default::default()
    };
    let x0 = Vector3::new(0.3, 0.5, 0.5);
    let mut specs: Vec<ParticleSpec> = (0..=n)
        .map(|m| ParticleSpec::new(x0 + Vector3::x() * (m as f64 * l), R))
        .collect();
    specs[0].fixed_translation = true;
    specs[0].fixed_rotation = true;
    specs[n].external_force = -Vector3::z() * p;
    let mut s = SystemBuilder::new(unit_box())
        .material(mat)
        .solver(solver)
        .particles(specs)
        .bonds((1..=n).map(|m| (m - 1, m)))
        .build()
        .unwrap();
    let tip = |s: &shsdem::dem::Simulation| x0.z - s.state().position[n].z;
    let mut last = 0.0;
    let mut converged = false;
    for _ in 0..400 {
        s.run(500).unwrap();
        let w = tip(&s);
        if (w - last).abs() < 1e-7 * expected {
            converged = true;
            break;
        }
        last = w;
    }
    let w = tip(&s);
    let err = (w - expected).abs() / expected;
    println!(
        "cantilever: tip {w:.6e} m vs discrete {expected:.6e} m, rel err {err:.2e}, steps {}",
        s.step_count()
    );
    assert!(converged);
    assert_eq!(s.touching_contacts(), 0);
    // Geometric nonlinearity at w = 0.01 R is O((w/L)^2) ~ 1e-6; 0.5 % (brief).
    assert!(err < 0.005);
}
