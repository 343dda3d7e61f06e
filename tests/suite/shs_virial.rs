//! Many-body check at low density: the exact coordination number to second
//! order in the density, against a sampled N = 1500 system.
//!
//! `z = rho 4 pi d^2 w y(d)` with the cavity function `y(d) = 1 + rho y1 + O(rho^2)`,
//! `y1 = int f(r13) f(r23) d^3 r3` at `r12 = d`, `f = e - 1 = -theta(d - r) + w delta(r - d)`:
//!
//! * `theta theta`: the lens of two exclusion spheres at distance d, `5 pi d^3 / 12`;
//! * `theta delta` (twice, with a minus sign): the part of one contact sphere inside
//!   the other exclusion sphere, a 60-degree cap of area `pi d^2`;
//! * `delta delta`: the double-contact measure at `s = d`, `2 pi d^2 / s = 2 pi d`
//!   (with the circumference `2 pi rho` it would be `sqrt(3) pi d`).
//!
//! So `z = (2 phi / tau) (1 + rho (5 pi d^3/12 - 2 pi d^2 w + 2 pi d w^2))`, which PY
//! reproduces to this order (PY is exact to the third virial coefficient). At
//! `phi = 0.02`, `tau = 0.1` the first-order term is +1.67 % of z; the
//! circumference weight would make it -0.57 %. The unknown `O(rho^2)` remainder
//! is allowed 0.15 % (PY's own second-order term here is 0.03 %).

use shsdem::shs::{SamplerConfig, sample};
use std::f64::consts::PI;

#[test]
fn low_density_coordination_matches_the_exact_second_order() {
    let (phi, tau) = (0.02, 0.1);
    let w = 1.0 / (12.0 * tau); // in units of d
    let rho = 6.0 * phi / PI;
    let z0 = 2.0 * phi / tau;
    let z_exact = z0 * (1.0 + rho * (5.0 * PI / 12.0 - 2.0 * PI * w + 2.0 * PI * w * w));
    let z_wrong = z0 * (1.0 + rho * (5.0 * PI / 12.0 - 2.0 * PI * w + 3f64.sqrt() * PI * w * w));
    let passes = 6000;
    let skip = 200;
    let cfg = SamplerConfig {
        n: 1500,
        phi,
        tau,
        seed: 9,
        passes,
        ..Default::default()
    };
    let mut z = Vec::with_capacity(passes as usize);
    sample(&cfg, |d| z.push(d.z_c)).expect("valid");
    let z = &z[skip..];
    let blocks = 50;
    let b = z.len() / blocks;
    let means: Vec<f64> = (0..blocks)
        .map(|k| z[k * b..(k + 1) * b].iter().sum::<f64>() / b as f64)
        .collect();
    let m = means.iter().sum::<f64>() / blocks as f64;
    let se = (means.iter().map(|x| (x - m).powi(2)).sum::<f64>() / ((blocks - 1) * blocks) as f64)
        .sqrt();
    let allowance = 0.0015 * z_exact;
    let zscore = (m - z_exact) / (se * se + allowance * allowance).sqrt();
    eprintln!(
        "low density (phi = {phi}, tau = {tau}, N = 1500): z_c = {m:.5} +- {se:.5}; exact to O(rho^2): {z_exact:.5} \
         (z0 = {z0:.5}, circumference weight would give {z_wrong:.5}); z = {zscore:+.2}"
    );
    assert!(zscore.abs() < 4.5, "z_c = {m} +- {se} vs {z_exact}");
    assert!(se < 0.003 * m, "run too short: se = {se}");
    assert!(
        (m - z_wrong).abs() > 6.0 * (se * se + allowance * allowance).sqrt(),
        "the run cannot tell the circumference weight apart"
    );
}
