//! Linear contact: restitution and contact time of head-on impacts
//! (sphere-sphere and sphere-wall) and Coulomb friction on a wall.

use crate::common;
use common::*;
use nalgebra::Vector3;
use shsdem::dem::{MaterialParams, ParticleSpec, SolverParams, SystemBuilder, Wall};
use std::f64::consts::PI;

fn beta(e: f64) -> f64 {
    let l: f64 = e.ln();
    -l / (PI * PI + l * l).sqrt()
}

/// Returns (measured e, measured contact time, predicted contact time).
fn impact(e: f64, wall: bool) -> (f64, f64, f64) {
    let mat = MaterialParams {
        restitution: e,
        ..Default::default()
    };
    let m = 4.0 / 3.0 * PI * R.powi(3) * mat.density;
    let (kn, mc) = if wall {
        (PI * mat.contact_modulus * R, m)
    } else {
        (PI * mat.contact_modulus * R / 2.0, m / 2.0)
    };
    let w0 = (kn / mc).sqrt();
    let b = beta(e);
    let tc = PI / (w0 * (1.0 - b * b).sqrt());
    // 2000 steps per contact: the dashpot sees half-step velocities, an O(dt)
    // error on e of order w0 dt ~ 1.6e-3.
    let solver = SolverParams {
        dt: Some(tc / 2000.0),
        ..Default::default()
    };
    let v = 0.1;
    let c = Vector3::new(0.5, 0.5, 0.5);
    let mut bld = SystemBuilder::new(unit_box()).material(mat).solver(solver);
    if wall {
        let mut p = ParticleSpec::new(c + Vector3::z() * 1.01 * R, R);
        p.velocity = -Vector3::z() * v;
        bld = bld.particle(p).wall(Wall::bottom(c.z, 0.0));
    } else {
        let mut p1 = ParticleSpec::new(c - Vector3::x() * 1.01 * R, R);
        p1.velocity = Vector3::x() * v;
        let mut p2 = ParticleSpec::new(c + Vector3::x() * 1.01 * R, R);
        p2.velocity = -Vector3::x() * v;
        bld = bld.particle(p1).particle(p2);
    }
    let mut s = bld.build().unwrap();
    let rel_v = |s: &shsdem::dem::Simulation| {
        let st = s.state();
        if wall {
            st.velocity[0].z
        } else {
            st.velocity[1].x - st.velocity[0].x
        }
    };
    let v_in = rel_v(&s);
    let touching = |s: &shsdem::dem::Simulation| {
        let st = s.state();
        if wall {
            st.position[0].z - c.z < R
        } else {
            (st.position[1] - st.position[0]).norm() < 2.0 * R
        }
    };
    let mut steps_in_contact = 0u64;
    let mut was = false;
    for _ in 0..20_000 {
        s.step().unwrap();
        let t = touching(&s);
        if t {
            steps_in_contact += 1;
        }
        if was && !t {
            break;
        }
        was = t;
    }
    assert!(steps_in_contact > 0);
    let e_meas = -rel_v(&s) / v_in;
    (e_meas, steps_in_contact as f64 * s.dt(), tc)
}

#[test]
fn restitution_and_contact_time() {
    for wall in [false, true] {
        for e in [0.1, 0.5, 0.9] {
            let (em, tm, tc) = impact(e, wall);
            let (err_e, err_t) = ((em - e).abs() / e, (tm - tc).abs() / tc);
            println!(
                "wall={wall} e={e}: measured {em:.5} (rel {err_e:.2e}), contact time rel err {err_t:.2e}"
            );
            // Brief's tolerance 1 %; the O(w0 dt) dashpot lag is ~1e-3 here.
            assert!(err_e < 0.01, "restitution {em} vs {e}");
            // Contact time counted in whole steps (1/2000 of tc).
            assert!(err_t < 0.01, "contact time {tm} vs {tc}");
        }
    }
}

/// A sphere (rotation prescribed at zero, so it cannot roll) pressed on a
/// wall by a constant force Fn, then pushed sideways by Ft.
fn push(ft_over_mu_fn: f64) -> (f64, f64, f64, f64) {
    let mat = MaterialParams::default();
    let fnorm = 10.0; // N; overlap Fn/kn = 3.2e-5 m = 3e-3 R
    let kn = PI * mat.contact_modulus * R;
    let mut p = ParticleSpec::new(Vector3::new(0.5, 0.5, R - fnorm / kn), R);
    p.external_force = -Vector3::z() * fnorm;
    p.fixed_rotation = true;
    let mut s = SystemBuilder::new(unit_box())
        .material(mat.clone())
        .solver(SolverParams::default())
        .particle(p)
        .wall(Wall::bottom(0.0, 0.0))
        .build()
        .unwrap();
    s.run(2000).unwrap(); // settle the normal oscillation (dashpot, e = 0.1)
    let ft = ft_over_mu_fn * mat.friction * fnorm;
    s.state_mut().external_force[0].x = ft;
    let x0 = s.state().position[0].x;
    let (mut fric_max, mut dx_max) = (0.0f64, 0.0f64);
    let n = 4000;
    s.run(n / 2).unwrap();
    let v_mid = (s.state().velocity[0].x, s.time());
    for _ in 0..n / 2 {
        s.step().unwrap();
        fric_max = fric_max.max(s.wall_forces()[0].x.abs());
        dx_max = dx_max.max((s.state().position[0].x - x0).abs());
    }
    let accel = (s.state().velocity[0].x - v_mid.0) / (s.time() - v_mid.1);
    (fric_max, dx_max, accel, ft)
}

#[test]
fn coulomb_stick_and_slide() {
    let mat = MaterialParams::default();
    let m = 4.0 / 3.0 * PI * R.powi(3) * mat.density;
    let fnorm = 10.0;
    let kn = PI * mat.contact_modulus * R;
    let ks = kn / mat.contact_kappa();
    // Stick: Ft = 0.3 mu Fn. The undamped tangential spring oscillates between
    // 0 and 2 Ft < mu Fn, so it never slips: the friction force stays below
    // 2 Ft and the sphere never leaves 2 Ft / ks (+1 % for the normal wobble).
    let (fric, dx, _, ft) = push(0.3);
    println!(
        "stick: max friction {fric:.4} N (2 Ft = {:.4}), max dx {dx:.3e} (2 Ft/ks = {:.3e})",
        2.0 * ft,
        2.0 * ft / ks
    );
    assert!(fric <= 2.0 * ft * 1.01);
    assert!(dx <= 2.0 * ft / ks * 1.01);
    // Slide: Ft = 2 mu Fn: friction force = mu Fn, acceleration (Ft - mu Fn)/m.
    let (fric, _, accel, ft) = push(2.0);
    let mu_fn = mat.friction * fnorm;
    let a_th = (ft - mu_fn) / m;
    println!("slide: friction {fric:.5} N vs mu Fn {mu_fn:.5}; accel {accel:.5} vs {a_th:.5}");
    // The cap is mu kn overlap; the normal force is settled to < 0.1 %.
    assert!((fric - mu_fn).abs() < 0.005 * mu_fn);
    assert!((accel - a_th).abs() < 0.005 * a_th);
}

/// A head-on impact on the plane wall through c = (0.5, 0.5, 0.5) with
/// outward normal `n` (any direction in the open axes of the box), as
/// `impact(e, true)` on a bottom wall. Returns (measured e, contact time,
/// its prediction, tangential velocity after the rebound / impact speed,
/// spin after the rebound, rad/s).
fn impact_on_plane(e: f64, n: Vector3<f64>) -> (f64, f64, f64, f64, f64) {
    let mat = MaterialParams {
        restitution: e,
        ..Default::default()
    };
    let m = 4.0 / 3.0 * PI * R.powi(3) * mat.density;
    let (kn, mc) = (PI * mat.contact_modulus * R, m);
    let w0 = (kn / mc).sqrt();
    let b = beta(e);
    let tc = PI / (w0 * (1.0 - b * b).sqrt());
    let solver = SolverParams {
        dt: Some(tc / 2000.0),
        ..Default::default()
    };
    let bx = shsdem::space::PeriodicBox {
        lengths: [1.0; 3],
        periodic: [n.x == 0.0, n.y == 0.0, n.z == 0.0],
        tilt: [0.0; 3],
    };
    let c = Vector3::new(0.5, 0.5, 0.5);
    let wall = Wall::new(c, n, Vector3::zeros());
    let n = wall.normal;
    let v = 0.1;
    // on the particle side (against the normal), moving towards the wall
    let mut p = ParticleSpec::new(c - n * (1.01 * R), R);
    p.velocity = n * v;
    let mut s = SystemBuilder::new(bx)
        .material(mat)
        .solver(solver)
        .particle(p)
        .wall(wall)
        .build()
        .unwrap();
    let v_in = s.state().velocity[0].dot(&n);
    let touching = |s: &shsdem::dem::Simulation| wall.distance(&s.state().position[0]) < R;
    let mut steps_in_contact = 0u64;
    let mut was = false;
    let mut push = 0.0f64;
    for _ in 0..20_000 {
        s.step().unwrap();
        let t = touching(&s);
        if t {
            steps_in_contact += 1;
            // the force on the wall is along its normal (outwards at the
            // peak; the full dashpot may pull at the end)
            let f = s.wall_forces()[0];
            assert!(f.cross(&n).norm() <= 1e-9 * f.norm(), "{f}");
            push = push.max(f.dot(&n));
        }
        if was && !t {
            break;
        }
        was = t;
    }
    assert!(steps_in_contact > 0);
    assert!(push > 0.0, "the particle never pushed the wall outwards");
    let v_out = s.state().velocity[0];
    let tangential = (v_out - n * v_out.dot(&n)).norm() / v;
    let spin = s.state().angular_velocity[0].norm();
    (
        -v_out.dot(&n) / v_in,
        steps_in_contact as f64 * s.dt(),
        tc,
        tangential,
        spin,
    )
}

/// Walls are planes of any orientation: along x and tilted in x-z, the
/// restitution and contact time are those of the z-wall (same tolerances
/// as `restitution_and_contact_time`, and equal to the z-wall's measured
/// values to round-off and one step), and the rebound stays along the
/// normal.
#[test]
fn restitution_on_walls_not_normal_to_z() {
    for e in [0.1, 0.5, 0.9] {
        let (ez, tz, _) = impact(e, true);
        for n in [Vector3::x(), Vector3::new(0.6, 0.0, -0.8)] {
            let (em, tm, tc, tangential, spin) = impact_on_plane(e, n);
            let (err_e, err_t) = ((em - e).abs() / e, (tm - tc).abs() / tc);
            println!(
                "normal {n:?} e={e}: measured {em:.5} (z-wall {ez:.5}, rel {err_e:.2e}), contact time rel err {err_t:.2e}, tangential {tangential:.1e}, spin {spin:.1e}"
            );
            assert!(err_e < 0.01, "restitution {em} vs {e}");
            assert!(err_t < 0.01, "contact time {tm} vs {tc}");
            assert!((em - ez).abs() < 1e-9, "restitution {em} vs z-wall {ez}");
            assert!(
                (tm - tz).abs() <= 1.01 * tc / 2000.0,
                "contact time {tm} vs z-wall {tz}"
            );
            assert!(
                tangential < 1e-9,
                "tangential velocity {tangential} of the impact speed"
            );
            assert!(spin < 1e-9 * 0.1 / R, "spin {spin} rad/s");
        }
    }
}
