//! Shared helpers of the tests (DEM set-ups, running the binary).
#![allow(dead_code)]

use nalgebra::Vector3;
use shsdem::dem::{MaterialParams, ParticleSpec, SolverParams, SystemBuilder};
use shsdem::space::PeriodicBox;
use std::f64::consts::PI;
use std::process::{Command, Output};

/// Run the `shsdem` binary with `args` and its output captured.
pub fn shsdem(args: &[&str]) -> Output {
    shsdem_with_env(args, &[])
}

/// [`shsdem`] with extra environment variables.
pub fn shsdem_with_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_shsdem"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run shsdem")
}

/// Sphere radius of the two-sphere tests, m.
pub const R: f64 = 0.01;

/// Lateral-periodic unit box (the paper's).
pub fn unit_box() -> PeriodicBox {
    PeriodicBox {
        lengths: [1.0; 3],
        periodic: [true, true, false],
    }
}

/// Bond geometry at Table I for two spheres of radius R.
pub struct BondConst {
    pub rb: f64,
    pub a: f64,
    pub i: f64,
    pub j: f64,
    pub kn: f64,
    pub ks: f64,
    pub m: f64,
    pub ip: f64,
}

pub fn bond_const(mat: &MaterialParams) -> BondConst {
    let rb = mat.bond_radius_ratio * R;
    let kn = mat.bond_modulus / (2.0 * R);
    let m = 4.0 / 3.0 * PI * R.powi(3) * mat.density;
    BondConst {
        rb,
        a: PI * rb * rb,
        i: PI * rb.powi(4) / 4.0,
        j: PI * rb.powi(4) / 2.0,
        kn,
        ks: kn / mat.bond_kappa(),
        m,
        ip: 0.4 * m * R * R,
    }
}

/// Two spheres on the x axis at the box centre, centre distance 2R (1 + gap_rel),
/// bonded.
pub fn bonded_pair(gap_rel: f64, mat: MaterialParams, solver: SolverParams) -> SystemBuilder {
    let c = Vector3::new(0.5, 0.5, 0.5);
    let h = R * (1.0 + gap_rel);
    SystemBuilder::new(unit_box())
        .material(mat)
        .solver(solver)
        .particle(ParticleSpec::new(c - Vector3::x() * h, R))
        .particle(ParticleSpec::new(c + Vector3::x() * h, R))
        .bond(0, 1)
}

/// Times of sign changes of a sampled signal (linear interpolation).
pub fn zero_crossings(t: &[f64], y: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    for k in 1..y.len() {
        if (y[k - 1] < 0.0 && y[k] >= 0.0) || (y[k - 1] > 0.0 && y[k] <= 0.0) {
            let f = y[k - 1] / (y[k - 1] - y[k]);
            out.push(t[k - 1] + f * (t[k] - t[k - 1]));
        }
    }
    out
}

/// Angular frequency from zero crossings (two per period), rad/s.
pub fn omega_from_crossings(c: &[f64]) -> f64 {
    assert!(c.len() >= 5, "too few zero crossings: {}", c.len());
    let half_periods = (c.len() - 1) as f64;
    let period = 2.0 * (c[c.len() - 1] - c[0]) / half_periods;
    2.0 * PI / period
}
