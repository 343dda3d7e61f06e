//! The elastic modulus E (Pa): "the average slope in the sigma_zz - eps_zz
//! plane for which z_c = z_c0 (no broken bonds)" (Gaume et al. 2017).

use super::{AnalysisError, check_rows_with_broken, fit::linear_fit};
use serde::{Deserialize, Serialize};

/// Which rows count as elastic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ModulusOptions {
    /// Broken bonds tolerated inside the elastic window (0 = the paper's definition).
    pub broken_allowance: usize,
    /// Lowest stress kept, as a fraction of the window's largest stress (drops the toe).
    pub low_fraction: f64,
    /// Highest stress kept, as a fraction of the window's largest stress
    /// (drops the approach to failure).
    pub high_fraction: f64,
    /// Fewest rows the fit accepts.
    pub min_points: usize,
}

impl Default for ModulusOptions {
    fn default() -> Self {
        Self {
            broken_allowance: 0,
            low_fraction: 0.1,
            high_fraction: 0.9,
            min_points: 5,
        }
    }
}

/// E with what it was measured on (enough to draw the line on the curve).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Modulus {
    /// Least-squares slope d sigma / d eps (Pa).
    pub modulus: f64,
    /// Stress at zero strain of the fitted line (Pa).
    pub intercept: f64,
    pub r2: f64,
    /// Rows fitted.
    pub n: usize,
    /// Strain range of the fitted rows.
    pub strain_min: f64,
    pub strain_max: f64,
    /// Rows in the elastic window (before the first break over the allowance).
    pub window_rows: usize,
    /// Largest stress in the window (Pa); the fractions refer to it.
    pub window_peak_stress: f64,
}

/// The elastic modulus of one compression curve.
///
/// Rule: the elastic window is the rows before the first row whose broken
/// count exceeds `opts.broken_allowance`; within it, the rows with stress in
/// `[low_fraction, high_fraction]` times the window's largest stress are
/// kept (the toe, where the walls pick up load, and the approach to failure
/// are not elastic slope); E is the least-squares slope over them.
///
/// Errors: malformed input; fewer than `opts.min_points` rows in the window
/// or kept; a window whose largest stress is not positive (no load carried).
pub fn elastic_modulus(
    strain: &[f64],
    stress: &[f64],
    broken: &[usize],
    opts: &ModulusOptions,
) -> Result<Modulus, AnalysisError> {
    const WHAT: &str = "elastic modulus";
    let n = check_rows_with_broken(WHAT, &[("strain", strain), ("stress", stress)], broken)?;
    let (lo, hi) = (opts.low_fraction, opts.high_fraction);
    if !(0.0..=1.0).contains(&lo) || !(0.0..=1.0).contains(&hi) || lo >= hi {
        return Err(AnalysisError::Input(format!(
            "{WHAT}: need 0 <= low_fraction < high_fraction <= 1, got {lo}, {hi}"
        )));
    }
    let needed = opts.min_points.max(2);
    const ADVICE: &str =
        "write output rows more often (smaller output interval) so the elastic part is resolved";

    let window = broken
        .iter()
        .position(|&b| b > opts.broken_allowance)
        .unwrap_or(n);
    if window < needed {
        return Err(AnalysisError::TooFewPoints {
            what: "elastic window (rows before the first broken bond)",
            found: window,
            needed,
            advice: ADVICE,
        });
    }
    let peak = stress[..window]
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    if peak <= 0.0 {
        return Err(AnalysisError::NoLoad {
            what: WHAT,
            max_stress: peak,
        });
    }
    let (x, y): (Vec<f64>, Vec<f64>) = strain[..window]
        .iter()
        .zip(&stress[..window])
        .filter(|&(_, &s)| s >= lo * peak && s <= hi * peak)
        .map(|(&e, &s)| (e, s))
        .unzip();
    if x.len() < needed {
        return Err(AnalysisError::TooFewPoints {
            what: "elastic window rows within the stress fractions",
            found: x.len(),
            needed,
            advice: ADVICE,
        });
    }
    let line = linear_fit(&x, &y).ok_or_else(|| {
        AnalysisError::Degenerate(format!(
            "{WHAT}: the {} kept rows share one strain; no slope",
            x.len()
        ))
    })?;
    Ok(Modulus {
        modulus: line.slope,
        intercept: line.intercept,
        r2: line.r2,
        n: line.n,
        strain_min: x.iter().copied().fold(f64::INFINITY, f64::min),
        strain_max: x.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        window_rows: window,
        window_peak_stress: peak,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const E: f64 = 2.0e6;

    fn strains(n: usize, max: f64) -> Vec<f64> {
        (0..n).map(|i| max * i as f64 / (n - 1) as f64).collect()
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a / b - 1.0).abs()
    }

    #[test]
    fn exact_line_recovered() {
        let eps = strains(101, 0.05);
        let sig: Vec<f64> = eps.iter().map(|e| E * e).collect();
        let m = elastic_modulus(&eps, &sig, &[0; 101], &ModulusOptions::default()).unwrap();
        assert!(rel(m.modulus, E) < 1e-12, "E = {}", m.modulus);
        assert!(m.intercept.abs() < 1e-12 * E * 0.05);
        assert!((m.r2 - 1.0).abs() < 1e-12);
        assert_eq!(m.window_rows, 101);
        // Rows 10..=90 lie in [0.1, 0.9] of the peak.
        assert_eq!(m.n, 81);
        assert!((m.strain_min - 0.005).abs() < 1e-15 && (m.strain_max - 0.045).abs() < 1e-15);
    }

    #[test]
    fn convex_toe_is_dropped() {
        // Smoothed ramp: 0 below eps0 - d, E (eps - eps0 + d)^2 / (4 d) across
        // the toe, E (eps - eps0) above eps0 + d (value and slope continuous).
        let (eps0, d) = (0.02, 0.02);
        let eps = strains(201, 0.1);
        let sig: Vec<f64> = eps
            .iter()
            .map(|&e| {
                if e <= eps0 - d {
                    0.0
                } else if e < eps0 + d {
                    E * (e - eps0 + d).powi(2) / (4.0 * d)
                } else {
                    E * (e - eps0)
                }
            })
            .collect();
        let m = elastic_modulus(&eps, &sig, &[0; 201], &ModulusOptions::default()).unwrap();
        assert!(rel(m.modulus, E) < 0.02, "E = {}", m.modulus);
        // Without the low cut the toe biases the slope by more than that.
        let all = ModulusOptions {
            low_fraction: 0.0,
            ..Default::default()
        };
        let m0 = elastic_modulus(&eps, &sig, &[0; 201], &all).unwrap();
        assert!(rel(m0.modulus, E) > rel(m.modulus, E));
    }

    #[test]
    fn noisy_line_within_3_percent() {
        let n = 201;
        let eps = strains(n, 0.05);
        let peak = E * 0.05;
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let sig: Vec<f64> = eps
            .iter()
            .map(|e| E * e + 0.02 * peak * rng.random_range(-1.0..1.0))
            .collect();
        let m = elastic_modulus(&eps, &sig, &vec![0; n], &ModulusOptions::default()).unwrap();
        assert!(rel(m.modulus, E) < 0.03, "E = {}", m.modulus);
        assert!(m.r2 > 0.95 && m.r2 < 1.0, "r2 = {}", m.r2);
    }

    #[test]
    fn window_ends_at_first_broken_bond() {
        // Slope E up to row 60, E/4 after it; the first bond breaks at row 61.
        let n = 121;
        let eps = strains(n, 0.06);
        let e_kink = eps[60];
        let sig: Vec<f64> = eps
            .iter()
            .map(|&e| {
                if e <= e_kink {
                    E * e
                } else {
                    E * e_kink + 0.25 * E * (e - e_kink)
                }
            })
            .collect();
        let broken: Vec<usize> = (0..n).map(|i| i.saturating_sub(60)).collect();
        let m = elastic_modulus(&eps, &sig, &broken, &ModulusOptions::default()).unwrap();
        assert_eq!(m.window_rows, 61);
        assert!(rel(m.modulus, E) < 1e-12, "E = {}", m.modulus);
        // Allowing every break mixes in the softer branch.
        let lax = ModulusOptions {
            broken_allowance: usize::MAX,
            ..Default::default()
        };
        let mixed = elastic_modulus(&eps, &sig, &broken, &lax).unwrap();
        assert!(mixed.modulus < 0.9 * E, "E = {}", mixed.modulus);
    }

    #[test]
    fn too_few_rows_is_an_error() {
        let eps = strains(4, 0.01);
        let sig: Vec<f64> = eps.iter().map(|e| E * e).collect();
        let err = elastic_modulus(&eps, &sig, &[0; 4], &ModulusOptions::default()).unwrap_err();
        assert!(matches!(
            err,
            AnalysisError::TooFewPoints {
                found: 4,
                needed: 5,
                ..
            }
        ));
        assert!(err.to_string().contains("output interval"));
        // Long curve, but a bond breaks at row 3.
        let eps = strains(50, 0.05);
        let sig: Vec<f64> = eps.iter().map(|e| E * e).collect();
        let broken: Vec<usize> = (0..50).map(|i| usize::from(i >= 3)).collect();
        let err = elastic_modulus(&eps, &sig, &broken, &ModulusOptions::default()).unwrap_err();
        assert!(matches!(err, AnalysisError::TooFewPoints { found: 3, .. }));
    }

    #[test]
    fn zero_load_is_an_error() {
        let eps = strains(20, 0.05);
        let err =
            elastic_modulus(&eps, &[0.0; 20], &[0; 20], &ModulusOptions::default()).unwrap_err();
        assert_eq!(
            err,
            AnalysisError::NoLoad {
                what: "elastic modulus",
                max_stress: 0.0
            }
        );
    }

    #[test]
    fn malformed_input_is_an_error_not_a_panic() {
        let o = ModulusOptions::default();
        assert!(matches!(
            elastic_modulus(&[], &[], &[], &o),
            Err(AnalysisError::Input(_))
        ));
        assert!(matches!(
            elastic_modulus(&[0.0, 1.0], &[0.0], &[0, 0], &o),
            Err(AnalysisError::Input(_))
        ));
        assert!(matches!(
            elastic_modulus(&[0.0, 1.0], &[0.0, 1.0], &[0], &o),
            Err(AnalysisError::Input(_))
        ));
        let bad = ModulusOptions {
            low_fraction: 0.9,
            high_fraction: 0.1,
            ..Default::default()
        };
        let eps = strains(20, 0.05);
        assert!(matches!(
            elastic_modulus(&eps, &eps, &[0; 20], &bad),
            Err(AnalysisError::Input(_))
        ));
    }

    #[test]
    fn options_round_trip_through_serde() {
        let o = ModulusOptions {
            broken_allowance: 2,
            ..Default::default()
        };
        let s = serde_json::to_string(&o).unwrap();
        let back: ModulusOptions = serde_json::from_str(&s).unwrap();
        assert_eq!(back, o);
        let partial: ModulusOptions = serde_json::from_str(r#"{"min_points": 7}"#).unwrap();
        assert_eq!(partial.min_points, 7);
        assert_eq!(partial.low_fraction, 0.1);
    }
}
