//! Exact small systems: the sampled frequencies of the bond states against
//! partition functions computed by hand. These pin the weights of the
//! bond-state move (including the `2 pi d^2 / s` double-contact measure and
//! the `1/|det|` triple-contact measure).
//!
//! Derivations (sphere 1 fixed by translation invariance, `e = theta + w delta`,
//! `V = 4 pi d^3 / 3`, box side `L >= 4d` so no sphere meets its own image):
//!
//! * N = 2: `Z = (L^3 - V) + w 4 pi d^2`.
//! * N = 3: `Z = Z0 + 3 Z1 + 3 Z2 + Z3` with
//!   - `Z3 = w^3 4 pi d^2 2 pi d` (triangle: sphere 2 on sphere 1, sphere 3 on
//!     the contact circle whose measure is `2 pi d^2 / s` at `s = d`);
//!   - `Z2 = w^2 (4 pi d^2)^2 3/4` (chain: both ends on the centre's sphere,
//!     more than `d` apart, i.e. outside a 60-degree cap of area fraction 1/4);
//!   - `Z1 = w 4 pi d^2 (L^3 - 9 pi d^3 / 4)` (the union of two touching
//!     exclusion spheres is `2V - V_lens(d) = 9 pi d^3 / 4`);
//!   - `Z0 = (L^3 - V)(L^3 - 2V) + int_d^{2d} V_lens(s) 4 pi s^2 ds`,
//!     `V_lens(s) = pi (4d + s)(2d - s)^2 / 12`; the integral is `17 pi^2 d^6 / 18`
//!     (checked here against a numerical quadrature).
//! * N = 4 (triple-bond weight): the tetrahedron (6 contacts) and the
//!   tetrahedron less one edge (5 contacts) have
//!   `Z6 = w^6 4 pi d^2 2 pi d 2 sqrt 2` (two apex points, each `1/|det| = sqrt 2`) and
//!   `Z5 = 6 w^5 4 pi d^2 2 pi d 2 pi d (1 - psi0/pi)`, `psi0 = 2 asin(1/sqrt 3)`
//!   (both free spheres on the same contact circle of radius `sqrt(3) d / 2`,
//!   at least `d` apart). Only the ratio `P6/P5 = Z6/Z5` is exact (the full N = 4
//!   partition function is not computed); the tetrahedron is reachable only
//!   through the triple-bond move, so the ratio tests `V_3`.
//!
//! * N = 5 (the skip rule for spheres with more than three contacts): the
//!   triangular bipyramid (9 contacts; its three equatorial spheres have 4
//!   contacts each, so they never move) against the tetrahedron with a fifth
//!   sphere on the contact circle of one of its edges (8 contacts, one sphere
//!   with 2 contacts). `Z_bip = 10 w^9 4 pi d^2 2 pi d 2 sqrt 2 sqrt 2` (choose the
//!   two apices; the second apex has only the free triple point left, `1/|det| = sqrt 2`);
//!   `Z_a = 30 w^8 4 pi d^2 2 pi d 2 sqrt 2 2 pi d (1 - 3 psi0 / (2 pi))` (5 choices of the
//!   pendant sphere times 6 edges; the two other vertices lie on the edge's
//!   contact circle 70.53 degrees = psi0 apart, and the pendant must stay at
//!   least d from both, which excludes an arc of `3 psi0`). Letting the
//!   four-contact spheres move with the same proposal would deplete the
//!   bipyramid.
//!
//! Errors are from block averages (blocks much longer than the correlation
//! time); each test also checks that its run is precise enough to matter.

use shsdem::shs::{SamplerConfig, sample};
use std::f64::consts::PI;

/// `n` spheres in a periodic box of side `l_over_d` diameters, the protocol
/// shared by the exact tests (`local` sweeps of local moves per pass).
fn small_box(
    n: usize,
    l_over_d: f64,
    tau: f64,
    passes: u64,
    seed: u64,
    local: u32,
) -> SamplerConfig {
    SamplerConfig {
        n,
        phi: n as f64 * PI / (6.0 * l_over_d.powi(3)),
        tau,
        seed,
        passes,
        box_side: 1.0,
        local_sweeps: local,
        local_step: 0.3,
        init_sweeps: 10,
    }
}

/// Per-pass contact counts of a run.
fn contact_series(
    n: usize,
    l_over_d: f64,
    tau: f64,
    passes: u64,
    seed: u64,
    local: u32,
) -> Vec<usize> {
    let cfg = small_box(n, l_over_d, tau, passes, seed, local);
    let mut out = Vec::with_capacity(passes as usize);
    sample(&cfg, |d| {
        out.push((d.z_c * n as f64 / 2.0).round() as usize)
    })
    .expect("valid config");
    out
}

/// Frequency of `state` and its block-average standard error.
fn freq(series: &[usize], state: usize, blocks: usize) -> (f64, f64) {
    let b = series.len() / blocks;
    let means: Vec<f64> = (0..blocks)
        .map(|k| {
            series[k * b..(k + 1) * b]
                .iter()
                .filter(|&&s| s == state)
                .count() as f64
                / b as f64
        })
        .collect();
    let m = means.iter().sum::<f64>() / blocks as f64;
    let var = means.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (blocks - 1) as f64;
    (m, (var / blocks as f64).sqrt())
}

fn check(label: &str, series: &[usize], exact: &[f64]) {
    for (s, &p) in exact.iter().enumerate() {
        let (m, se) = freq(series, s, 200);
        let z = (m - p) / se;
        eprintln!("{label}: state {s} bonds: sampled {m:.5} +- {se:.5}, exact {p:.5}, z = {z:+.2}");
        assert!(
            z.abs() < 4.5,
            "{label}: state {s}: {m} +- {se} vs exact {p} (z = {z:.2})"
        );
        assert!(
            se < 0.05 * p.max(0.02),
            "{label}: state {s}: run too short (se {se})"
        );
    }
}

fn n2_exact(l: f64, w: f64) -> f64 {
    let v = 4.0 * PI / 3.0;
    let z1 = w * 4.0 * PI;
    z1 / (l.powi(3) - v + z1)
}

/// (P0, P1, P2, P3) of N = 3 (d = 1); `circle` is the double-contact measure at s = d.
fn n3_exact(l: f64, w: f64, circle: f64) -> [f64; 4] {
    let v = 4.0 * PI / 3.0;
    let l3 = l.powi(3);
    let lens_int = 17.0 * PI * PI / 18.0;
    let z0 = (l3 - v) * (l3 - 2.0 * v) + lens_int;
    let z1 = w * 4.0 * PI * (l3 - 9.0 * PI / 4.0);
    let z2 = w * w * (4.0 * PI).powi(2) * 0.75;
    let z3 = w.powi(3) * 4.0 * PI * circle;
    let z = z0 + 3.0 * z1 + 3.0 * z2 + z3;
    [z0 / z, 3.0 * z1 / z, 3.0 * z2 / z, z3 / z]
}

#[test]
fn lens_integral_and_union_volume() {
    // int_1^2 V_lens(s) 4 pi s^2 ds by composite Simpson vs 17 pi^2 / 18
    let f = |s: f64| PI * (4.0 + s) * (2.0 - s).powi(2) / 12.0 * 4.0 * PI * s * s;
    let m = 2000;
    let h = 1.0 / m as f64;
    let mut acc = f(1.0) + f(2.0);
    for i in 1..m {
        acc += f(1.0 + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    let num = acc * h / 3.0;
    assert!((num - 17.0 * PI * PI / 18.0).abs() < 1e-10, "{num}");
    // two touching unit-diameter exclusion spheres: 2V - V_lens(1) = 9 pi / 4
    let v_lens = PI * 5.0 * 1.0 / 12.0;
    assert!((2.0 * 4.0 * PI / 3.0 - v_lens - 9.0 * PI / 4.0).abs() < 1e-12);
}

#[test]
fn two_spheres_bond_probability() {
    let (l, tau) = (5.0, 0.01);
    let w = 1.0 / (12.0 * tau);
    let p = n2_exact(l, w);
    for local in [0, 1] {
        let s = contact_series(2, l, tau, 400_000, 11 + local as u64, local);
        check(&format!("N=2 local={local}"), &s, &[1.0 - p, p]);
    }
}

#[test]
fn three_spheres_bond_states() {
    let (l, tau) = (5.0, 1.0 / 36.0);
    let w = 1.0 / (12.0 * tau);
    let exact = n3_exact(l, w, 2.0 * PI);
    // the "circumference" weight 2 pi rho (rho = sqrt(3)/2) of some book descriptions
    let wrong = n3_exact(l, w, 2.0 * PI * 3f64.sqrt() / 2.0);
    for local in [0, 1] {
        let s = contact_series(3, l, tau, 600_000, 21 + local as u64, local);
        check(&format!("N=3 local={local}"), &s, &exact);
        let (m, se) = freq(&s, 3, 200);
        let z_wrong = (m - wrong[3]) / se;
        eprintln!("N=3 local={local}: triangle vs the circumference weight: z = {z_wrong:+.1}");
        assert!(
            z_wrong.abs() > 6.0,
            "the run cannot tell the circumference weight apart"
        );
    }
}

#[test]
fn four_spheres_tetrahedron_ratio() {
    let (l, tau) = (4.5, 0.01);
    let w = 1.0 / (12.0 * tau);
    let psi0 = 2.0 * (1.0 / 3f64.sqrt()).asin();
    let ratio = w * 2.0 * 2f64.sqrt() / (6.0 * 2.0 * PI * (1.0 - psi0 / PI));
    for local in [0, 1] {
        let s = contact_series(4, l, tau, 600_000, 31 + local as u64, local);
        // ratio estimator per block, error from the spread of block ratios
        let (r, se) = block_ratio(&s, 6, 5);
        let (n6, n5) = (count(&s, 6), count(&s, 5));
        let z = (r - ratio) / se;
        eprintln!(
            "N=4 local={local}: P6/P5 sampled {r:.4} +- {se:.4} (P5 = {:.4}, P6 = {:.4}), exact {ratio:.4}, z = {z:+.2}",
            n5 / s.len() as f64,
            n6 / s.len() as f64
        );
        assert!(z.abs() < 4.5, "P6/P5 = {r} +- {se} vs {ratio}");
        assert!(se < 0.05 * ratio, "run too short: se {se}");
    }
}

/// Per-pass classification for N = 5: 2 = bipyramid, 1 = tetrahedron + pendant, 0 = other.
fn n5_series(l_over_d: f64, tau: f64, passes: u64, seed: u64, local: u32) -> Vec<usize> {
    let n = 5;
    let cfg = small_box(n, l_over_d, tau, passes, seed, local);
    let mut out = Vec::with_capacity(passes as usize);
    sample(&cfg, |d| {
        let contacts = (d.z_c * n as f64 / 2.0).round() as usize;
        let two = (d.frac_2 * n as f64).round() as usize;
        let four = (d.frac_4plus * n as f64).round() as usize;
        out.push(match (contacts, two, four) {
            (9, _, 3) => 2,
            (8, 1, 2) => 1,
            _ => 0,
        })
    })
    .expect("valid config");
    out
}

#[test]
fn five_spheres_bipyramid_ratio() {
    let (l, tau) = (4.2, 0.01);
    let w = 1.0 / (12.0 * tau);
    let psi0 = 2.0 * (1.0 / 3f64.sqrt()).asin();
    let ratio = 10.0 * w * 2f64.sqrt() / (30.0 * 2.0 * PI * (1.0 - 3.0 * psi0 / (2.0 * PI)));
    for local in [0, 1] {
        let s = n5_series(l, tau, 500_000, 41 + local as u64, local);
        let (r, se) = block_ratio(&s, 2, 1);
        let (nb, na) = (count(&s, 2), count(&s, 1));
        let z = (r - ratio) / se;
        eprintln!(
            "N=5 local={local}: P(bipyramid)/P(tetrahedron+pendant) sampled {r:.4} +- {se:.4} (P = {:.4}, {:.4}), exact {ratio:.4}, z = {z:+.2}",
            nb / s.len() as f64,
            na / s.len() as f64
        );
        assert!(z.abs() < 4.5, "ratio {r} +- {se} vs {ratio}");
        assert!(se < 0.05 * ratio, "run too short: se {se}");
    }
}

/// How often `class` occurs in a per-pass series.
fn count(s: &[usize], class: usize) -> f64 {
    s.iter().filter(|&&x| x == class).count() as f64
}

/// Ratio of the frequencies of classes `num` and `den` over the whole series,
/// with its standard error from the spread of the ratio over 200 blocks
/// (blocks much longer than the correlation time).
fn block_ratio(s: &[usize], num: usize, den: usize) -> (f64, f64) {
    let blocks = 200;
    let b = s.len() / blocks;
    let rs: Vec<f64> = (0..blocks)
        .map(|k| {
            let c = &s[k * b..(k + 1) * b];
            count(c, num) / count(c, den).max(1.0)
        })
        .collect();
    let r = count(s, num) / count(s, den);
    let mean = rs.iter().sum::<f64>() / blocks as f64;
    let se =
        (rs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (blocks - 1) as f64 / blocks as f64)
            .sqrt();
    (r, se)
}
