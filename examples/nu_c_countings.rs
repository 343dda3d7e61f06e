//! Countings of nu_c0 at the paper's 13 state points (validation/sweeps/
//! paper.toml; N = 2048, 3000 passes, Table I, grip), each as
//! k = nu(counting) / nu_c0: does one counting give the k ~ 1.25 that maps
//! both our laws onto the paper's? (validation/prefactor_gap.md, section 6)
//!
//!   cargo run --release --example nu_c_countings -- [SEEDS...]   (default: 1)

use shsdem::experiment::counting::countings;
use shsdem::experiment::{ExperimentParams, prepare};
use shsdem::shs::{Packing, SamplerConfig, sample};

const POINTS: [(f64, f64); 13] = [
    (0.2, 0.14),
    (0.3, 0.13),
    (0.35, 0.07),
    (0.35, 0.52),
    (0.3, 0.14),
    (0.35, 0.14),
    (0.2, 0.11),
    (0.25, 0.11),
    (0.3, 0.11),
    (0.35, 0.10),
    (0.2, 0.16),
    (0.3, 0.2),
    (0.4, 0.13),
];

/// Per state point (same order): mean nu_c0, E/E_fit and sigma_c/sigma_fit
/// (sustained) over 3 realizations, grip, from the committed
/// validation/reproduction/paper/report.md (state-point table, first set).
const MEASURED: [(f64, f64, f64); 13] = [
    (0.502, 3.11, 0.856),
    (1.08, 3.27, 1.73),
    (1.58, 2.78, 2.44),
    (0.736, 6.31, 12.9),
    (1.03, 3.34, 1.76),
    (1.34, 2.77, 2.41),
    (0.648, 3.32, 1.01),
    (0.926, 4.87, 1.67),
    (1.19, 3.46, 1.91),
    (1.50, 2.46, 1.86),
    (0.444, 5.35, 1.09),
    (0.840, 3.27, 3.66),
    (1.65, 2.45, 2.80),
];

/// Refit the state points' E/E_b and sigma_c/sigma_t against k nu_c0:
/// (E prefactor, exponent, sigma prefactor, exponent).
fn refit(k: &[f64]) -> (f64, f64, f64, f64) {
    let nu: Vec<f64> = MEASURED.iter().zip(k).map(|(m, k)| k * m.0).collect();
    let e: Vec<f64> = MEASURED
        .iter()
        .map(|m| m.1 * 1.92e-3 * m.0.powf(4.91))
        .collect();
    let s: Vec<f64> = MEASURED
        .iter()
        .map(|m| m.2 * 4.1e-3 * m.0.powf(3.04))
        .collect();
    let fe = shsdem::analysis::fit::power_law_fit(&nu, &e).expect("E fit");
    let fs = shsdem::analysis::fit::power_law_fit(&nu, &s).expect("sigma fit");
    (fe.prefactor, fe.exponent, fs.prefactor, fs.exponent)
}

fn main() -> anyhow::Result<()> {
    let seeds: Vec<u64> = std::env::args()
        .skip(1)
        .map(|s| s.parse())
        .collect::<Result<_, _>>()?;
    let seeds = if seeds.is_empty() { vec![1] } else { seeds };
    let params = ExperimentParams::default();
    let names = [
        "spanning z",
        "spanning z phi",
        "2-core z",
        "3-core z",
        "free z",
        "walls phi",
        "SHS z",
    ];
    let mut all: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    println!(
        "phi,tau,seed,nu_c0,z_c0,phi0,k_spanning_z,k_spanning_z_phi,k_2core,k_3core,k_free_z,k_walls_phi,k_shs_z,frac_spanning,frac_2core,frac_3core"
    );
    for &seed in &seeds {
        for (phi, tau) in POINTS {
            let cfg = SamplerConfig {
                phi,
                tau,
                seed,
                ..Default::default()
            };
            let s = sample(&cfg, |_| {})?;
            let packing = Packing::from_sample(&cfg, &s)?;
            let c = countings(&prepare(&packing, &params)?);
            let ks = [
                c.k_spanning_z,
                c.k_spanning_z_phi,
                c.k_2core,
                c.k_3core,
                c.k_free_z,
                c.k_walls_phi,
                c.k_shs_z,
            ];
            for (v, k) in all.iter_mut().zip(ks) {
                v.push(k);
            }
            println!(
                "{phi},{tau},{seed},{:.4},{:.4},{:.4},{}, {:.3},{:.3},{:.3}",
                c.nu_c0,
                c.z_c0,
                c.phi0,
                ks.map(|k| format!("{k:.4}")).join(","),
                c.frac_spanning,
                c.frac_2core,
                c.frac_3core
            );
        }
    }
    println!(
        "\ncounting: k mean ± sd [min, max] over {} packings (target ~1.25-1.28); \
         the 13 state points' mean E and sigma_c (paper report, grip) refitted against k nu_c0 \
         (paper: E 1.92e-3 nu^4.91, sigma_c 4.1e-3 nu^3.04)",
        all[0].len()
    );
    let (a, mu, b, al) = refit(&[1.0; 13]);
    println!(
        "{:>15}: k = 1  E {a:.3e} nu^{mu:.2}  sigma_c {b:.3e} nu^{al:.2}",
        "nu_c0 (ours)"
    );
    for (name, v) in names.iter().zip(&all) {
        let s = shsdem::analysis::spread(v).expect("values");
        // k per state point, averaged over the seeds
        let k: Vec<f64> = (0..13)
            .map(|p| (0..seeds.len()).map(|q| v[q * 13 + p]).sum::<f64>() / seeds.len() as f64)
            .collect();
        let (a, mu, b, al) = refit(&k);
        println!(
            "{name:>15}: k = {:.3} ± {:.3} [{:.3}, {:.3}]  E {a:.3e} nu^{mu:.2}  sigma_c {b:.3e} nu^{al:.2}",
            s.mean, s.sd, s.min, s.max
        );
    }
    Ok(())
}
