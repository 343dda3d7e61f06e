//! Two bonded spheres, one bond mode at a time, against the closed forms of
//! physics.md: loads vs kn_b A delta, ks_b A delta, kn_b I theta, ks_b J phi;
//! failure exactly at the Table I thresholds; free-vibration frequencies.

use crate::common;
use common::*;
use nalgebra::Vector3;
use shsdem::dem::laws::FailureMode;
use shsdem::dem::{MaterialParams, Simulation, SolverParams};

/// Both spheres prescribed (fixed translation and rotation) at given velocities.
fn driven_pair(
    v1: Vector3<f64>,
    v2: Vector3<f64>,
    w1: Vector3<f64>,
    w2: Vector3<f64>,
) -> Simulation {
    let mut s = bonded_pair(0.0, MaterialParams::default(), SolverParams::default())
        .build()
        .unwrap();
    let st = s.state_mut();
    for k in 0..2 {
        st.fixed_translation[k] = true;
        st.fixed_rotation[k] = true;
    }
    st.velocity[0] = v1;
    st.velocity[1] = v2;
    st.angular_velocity[0] = w1;
    st.angular_velocity[1] = w2;
    s
}

/// Run until the bond fails (or `max` steps); returns the value of `measure`
/// at the failure step and the increment of `measure` per step.
fn run_to_failure(
    s: &mut Simulation,
    max: u64,
    measure: impl Fn(&Simulation) -> f64,
) -> (f64, FailureMode, f64, f64) {
    for _ in 0..max {
        s.step().unwrap();
        if let Some(e) = s.failure_events().first() {
            return (measure(s), e.mode, e.sigma_t_max, e.sigma_s_max);
        }
    }
    panic!("bond did not fail in {max} steps");
}

#[test]
fn axial_stretch_force_and_tensile_failure() {
    let mat = MaterialParams::default();
    let b = bond_const(&mat);
    let v = 0.01;
    let mut s = driven_pair(
        Vector3::zeros(),
        Vector3::x() * v,
        Vector3::zeros(),
        Vector3::zeros(),
    );
    let stretch = |s: &Simulation| (s.state().position[1] - s.state().position[0]).norm() - 2.0 * R;
    // Load at a stretch of ~0.05 R.
    let n_steps = (0.05 * R / (v * s.dt())).round() as u64;
    s.run(n_steps).unwrap();
    let d = stretch(&s);
    let rep = s.bond_report(0);
    let expected = b.kn * b.a * d;
    // Exact-distance normal law: only round-off separates -N from kn_b A delta.
    assert!(
        ((-rep.normal_force) - expected).abs() < 1e-9 * expected,
        "{} vs {expected}",
        -rep.normal_force
    );
    assert!(rep.shear_force.norm() < 1e-9 * expected);
    // Failure at sigma_t / kn_b = 0.2 R (Table I), within one step of stretch.
    let dd = v * s.dt();
    let (d_fail, mode, st, _) = run_to_failure(&mut s, 100_000, stretch);
    let d_th = mat.tensile_strength / b.kn;
    assert!((d_th - 0.2 * R).abs() < 1e-12);
    assert_eq!(mode, FailureMode::Tension);
    assert!(
        d_fail >= d_th * (1.0 - 1e-9) && d_fail < d_th + dd * 1.0001,
        "fail at {d_fail}, threshold {d_th}, step {dd}"
    );
    assert!(st >= mat.tensile_strength && st < mat.tensile_strength * (1.0 + 1.0001 * dd / d_th));
    // After failure: no bond force (the spheres are apart: no contact either).
    s.step().unwrap();
    assert_eq!(s.bond_force(0).force.norm(), 0.0);
    assert_eq!(s.broken_bonds(), 1);
}

#[test]
fn shear_force_and_shear_failure() {
    let mat = MaterialParams::default();
    let b = bond_const(&mat);
    let v = 0.01;
    let mut s = driven_pair(
        Vector3::zeros(),
        Vector3::y() * v,
        Vector3::zeros(),
        Vector3::zeros(),
    );
    let n_steps = (0.01 * R / (v * s.dt())).round() as u64;
    s.run(n_steps).unwrap();
    let delta = s.state().position[1].y - s.state().position[0].y;
    let rep = s.bond_report(0);
    let expected = b.ks * b.a * delta;
    // The normal turns by delta/2R = 0.5 %; the incremental shear accumulates
    // the tangential displacement to O((delta/2R)^2) = 2.5e-5: tolerance 1e-4.
    let err = (rep.shear_force.norm() - expected).abs() / expected;
    println!(
        "shear: |Fs| = {:.6e}, ks_b A delta = {expected:.6e}, rel err {err:.2e}",
        rep.shear_force.norm()
    );
    assert!(err < 1e-4);
    // Shear failure when |Fs|/A >= sigma_s (delta ~ 0.52 R); tension stays below.
    let (_, mode, st, ss) = run_to_failure(&mut s, 1_000_000, |_| 0.0);
    assert_eq!(mode, FailureMode::Shear);
    let per_step = b.ks * v * s.dt(); // stress increment per step
    assert!(
        ss >= mat.shear_strength && ss < mat.shear_strength + 1.01 * per_step,
        "{ss}"
    );
    assert!(st < mat.tensile_strength);
}

#[test]
fn antisymmetric_bending_moment_and_failure() {
    let mat = MaterialParams::default();
    let b = bond_const(&mat);
    let w = 1.0; // rad/s each sphere
    let ay = Vector3::y();
    let mut s = driven_pair(Vector3::zeros(), Vector3::zeros(), -ay * w, ay * w);
    let theta = |s: &Simulation| 2.0 * w * s.time();
    let n_steps = (0.05 / (2.0 * w * s.dt())).round() as u64;
    s.run(n_steps).unwrap();
    let rep = s.bond_report(0);
    let expected = b.kn * b.i * theta(&s);
    assert!((rep.bending_moment.norm() - expected).abs() < 1e-9 * expected);
    // Antisymmetric rotation: contact-point shear exactly zero.
    assert!(rep.shear_force.norm() < 1e-12 * b.ks * b.a * R);
    assert!(rep.twist_moment.abs() < 1e-12 * expected);
    let dth = 2.0 * w * s.dt();
    let (th_fail, mode, _, _) = run_to_failure(&mut s, 1_000_000, theta);
    let th = mat.tensile_strength / (b.kn * b.rb);
    assert!((th - 4.0 * mat.tensile_strength / mat.bond_modulus).abs() < 1e-12);
    assert_eq!(mode, FailureMode::Tension);
    assert!(
        th_fail >= th * (1.0 - 1e-9) && th_fail < th + 1.0001 * dth,
        "{th_fail} vs {th}"
    );
}

#[test]
fn twisting_moment_and_failure() {
    let mat = MaterialParams::default();
    let b = bond_const(&mat);
    let w = 2.0;
    let ax = Vector3::x();
    let mut s = driven_pair(Vector3::zeros(), Vector3::zeros(), -ax * w, ax * w);
    let phi = |s: &Simulation| 2.0 * w * s.time();
    s.run((0.1 / (2.0 * w * s.dt())).round() as u64).unwrap();
    let rep = s.bond_report(0);
    let expected = b.ks * b.j * phi(&s);
    assert!(((-rep.twist_moment) - expected).abs() < 1e-9 * expected);
    assert!(rep.bending_moment.norm() < 1e-12 * expected);
    let dphi = 2.0 * w * s.dt();
    let (ph_fail, mode, _, _) = run_to_failure(&mut s, 1_000_000, phi);
    let th = mat.shear_strength / (b.ks * b.rb);
    assert_eq!(mode, FailureMode::Shear);
    assert!(
        ph_fail >= th * (1.0 - 1e-9) && ph_fail < th + 1.0001 * dphi,
        "{ph_fail} vs {th}"
    );
}

/// Free pair with a 1 % gap (so the contact in parallel never engages),
/// excited in one mode; frequency from zero crossings of the load.
fn free_vibration(
    v: [Vector3<f64>; 2],
    w: [Vector3<f64>; 2],
    load: impl Fn(&Simulation) -> f64,
    periods: f64,
    omega: f64,
) -> f64 {
    let mut s = bonded_pair(0.01, MaterialParams::default(), SolverParams::default())
        .build()
        .unwrap();
    {
        let st = s.state_mut();
        st.velocity[0] = v[0];
        st.velocity[1] = v[1];
        st.angular_velocity[0] = w[0];
        st.angular_velocity[1] = w[1];
    }
    let n = (periods * 2.0 * std::f64::consts::PI / omega / s.dt()) as usize;
    let (mut t, mut y) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for _ in 0..n {
        s.step().unwrap();
        t.push(s.time());
        y.push(load(&s));
    }
    assert_eq!(s.touching_contacts(), 0);
    omega_from_crossings(&zero_crossings(&t, &y))
}

#[test]
fn free_vibration_frequencies() {
    let mat = MaterialParams::default();
    let b = bond_const(&mat);
    let z = Vector3::zeros();
    // Axial: relative amplitude 2v/w = 1e-3 R, far below the 0.02 R gap.
    let wa = (2.0 * b.kn * b.a / b.m).sqrt();
    let v = 0.5e-3 * R * wa / 2.0 * 2.0;
    let got = free_vibration(
        [-Vector3::x() * v / 2.0, Vector3::x() * v / 2.0],
        [z, z],
        |s| s.bond_report(0).normal_force,
        6.0,
        wa,
    );
    let err_a = (got / wa - 1.0).abs();
    let wt = (2.0 * b.ks * b.j / b.ip).sqrt();
    let got_t = free_vibration(
        [z, z],
        [-Vector3::x() * 0.01, Vector3::x() * 0.01],
        |s| s.bond_report(0).twist_moment,
        6.0,
        wt,
    );
    let err_t = (got_t / wt - 1.0).abs();
    let wb = (2.0 * b.kn * b.i / b.ip).sqrt();
    let got_b = free_vibration(
        [z, z],
        [-Vector3::y() * 0.01, Vector3::y() * 0.01],
        |s| s.bond_report(0).bending_moment.y,
        6.0,
        wb,
    );
    let err_b = (got_b / wb - 1.0).abs();
    println!("vibration rel errors: axial {err_a:.2e}, twist {err_t:.2e}, bending {err_b:.2e}");
    // Verlet shifts frequencies by (w dt)^2/24 (< 1e-3 here); crossings are
    // interpolated to O(dt^2): 1 % is the brief's tolerance.
    assert!(err_a < 0.01 && err_t < 0.01 && err_b < 0.01);
}
