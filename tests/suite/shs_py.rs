//! Sampled coordination numbers against Percus-Yevick (Eq. 2) at the paper's
//! kind of state points, N = 1024, with the default protocol (3000 passes),
//! averaged over the second half of the run.
//!
//! PY is an approximation: the sampled `z_c` exceeds it at strong stickiness,
//! most near the true critical point (tau_c = 0.1133, phi_c ~ 0.27). At
//! (0.3, 0.13) `z_c` approaches its plateau slowly: a 20000-pass run at
//! N = 1024 levels off at z_c ~ 3.68 (z_PY = 3.366, +9 %) after ~4000 passes,
//! so the value here (+6 % with this seed) is a few per cent short of it; the 10 %
//! tolerance is the lead's. The values are printed for the README.

use shsdem::shs::{SamplerConfig, py, sample};

const PASSES: u64 = 3000;

fn run(phi: f64, tau: f64, seed: u64) -> (f64, shsdem::shs::Sample) {
    let cfg = SamplerConfig {
        n: 1024,
        phi,
        tau,
        seed,
        passes: PASSES,
        ..Default::default()
    };
    let s = sample(&cfg, |_| {}).expect("valid config");
    let tail = &s.diagnostics[(PASSES / 2) as usize..];
    let z = tail.iter().map(|d| d.z_c).sum::<f64>() / tail.len() as f64;
    (z, s)
}

fn check(phi: f64, tau: f64, seed: u64) {
    let (z, _) = run(phi, tau, seed);
    let z_py = py::coordination_number(phi, tau)
        .expect("valid")
        .expect("PY has a solution here");
    let ratio = z / z_py;
    eprintln!(
        "SHS z_c (N = 1024, passes {}..{PASSES}) at phi = {phi}, tau = {tau}: z_c = {z:.4}, z_PY = {z_py:.4}, z_c / z_PY = {ratio:.4}",
        PASSES / 2
    );
    assert!((ratio - 1.0).abs() < 0.10, "z_c = {z} vs z_PY = {z_py}");
}

#[test]
fn z_vs_py_phi030_tau013() {
    check(0.3, 0.13, 101);
}

#[test]
fn z_vs_py_phi020_tau014() {
    check(0.2, 0.14, 102);
}

#[test]
fn z_vs_py_phi035_tau020() {
    check(0.35, 0.2, 103);
}

#[test]
fn z_vs_py_phi030_tau050() {
    check(0.3, 0.5, 104);
}

/// Inside the true two-phase region (Miller & Frenkel: tau_c = 0.1133): no
/// equilibrium single-phase state exists, the sampler gives an arrested,
/// protocol-dependent gel. Reported without a tolerance on z_c; the packing
/// must still be valid.
#[test]
fn two_phase_point_phi035_tau007_reports() {
    let (z, s) = run(0.35, 0.07, 105);
    let z_py = py::coordination_number(0.35, 0.07).expect("valid");
    eprintln!(
        "SHS z_c (N = 1024, passes {}..{PASSES}) at phi = 0.35, tau = 0.07 (two-phase region, no tolerance): z_c = {z:.4}, z_PY = {z_py:?}, ratio = {:?}",
        PASSES / 2,
        z_py.map(|p| z / p)
    );
    let state = py::check_state_point(0.35, 0.07).expect("valid");
    assert!(
        state
            .warnings
            .iter()
            .any(|w| w.contains("two-phase") || w.contains("critical")),
        "the state point must carry a warning: {:?}",
        state.warnings
    );
    let d = s.diameter;
    let n = s.positions.len();
    for i in 0..n {
        for j in (i + 1)..n {
            let v = (s.positions[j] - s.positions[i]).map(|x| x - (x).round());
            assert!(v.norm() >= d * (1.0 - 1e-9), "overlap {i} {j}");
        }
    }
    assert!(z > 2.0, "a sticky gel has z_c > 2: {z}");
}
