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

/// A modulus from two or a few rows, with the rows it used.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SlopeModulus {
    /// Slope d sigma / d eps (Pa).
    pub modulus: f64,
    /// Rows used.
    pub n: usize,
    /// Strain range of the rows used.
    pub strain_min: f64,
    pub strain_max: f64,
    /// Stress at the end of the range (Pa).
    pub stress_end: f64,
}

/// Rows before the first row whose broken count exceeds the first row's
/// (the paper's z_c = z_c0 window).
fn intact_window(broken: &[usize]) -> usize {
    let b0 = broken.first().copied().unwrap_or(0);
    broken.iter().position(|&b| b > b0).unwrap_or(broken.len())
}

/// The secant modulus over the whole intact window: (sigma_k - sigma_0) /
/// (eps_k - eps_0), k the last row before the first broken bond. This is
/// the paper's "average slope for which z_c = z_c0" read literally; a toe
/// (walls picking up load one sphere at a time) lowers it, unlike the
/// 10-90 % tangent of [`elastic_modulus`].
///
/// Errors: malformed input; a window of fewer than 2 rows; no load.
pub fn secant_modulus(
    strain: &[f64],
    stress: &[f64],
    broken: &[usize],
) -> Result<SlopeModulus, AnalysisError> {
    const WHAT: &str = "secant modulus";
    check_rows_with_broken(WHAT, &[("strain", strain), ("stress", stress)], broken)?;
    let w = intact_window(broken);
    if w < 2 {
        return Err(AnalysisError::TooFewPoints {
            what: "secant modulus: rows before the first broken bond",
            found: w,
            needed: 2,
            advice: "write output rows more often (smaller output interval)",
        });
    }
    let k = w - 1;
    if stress[k] <= 0.0 {
        return Err(AnalysisError::NoLoad {
            what: WHAT,
            max_stress: stress[k],
        });
    }
    let de = strain[k] - strain[0];
    if de <= 0.0 {
        return Err(AnalysisError::Degenerate(format!(
            "{WHAT}: the window's rows share one strain"
        )));
    }
    Ok(SlopeModulus {
        modulus: (stress[k] - stress[0]) / de,
        n: w,
        strain_min: strain[0],
        strain_max: strain[k],
        stress_end: stress[k],
    })
}

/// The initial slope: least squares over the intact rows whose stress lies
/// between `low` and `high` times the last intact stress (the stress at
/// the first broken bond), at least `min_points` rows. It is the tangent of
/// the lower part of the elastic curve: with grip seating (no toe) the
/// tangent at the origin that a static solve computes, with a convex toe a
/// low value. The lower bound keeps out the start-up transient of a platen
/// set moving at full speed at step 0 (its stress wave settles within
/// ~0.002 of strain at 0.01 m/s, a few hundred Pa at N = 2048: more than
/// 2 % of the first-break stress, so "to 2 % of it" would fit the wave).
///
/// Errors: malformed input; not 0 <= low < high <= 1; fewer than
/// `min_points` qualifying rows; no load.
pub fn initial_modulus(
    strain: &[f64],
    stress: &[f64],
    broken: &[usize],
    low: f64,
    high: f64,
    min_points: usize,
) -> Result<SlopeModulus, AnalysisError> {
    const WHAT: &str = "initial modulus";
    check_rows_with_broken(WHAT, &[("strain", strain), ("stress", stress)], broken)?;
    if !((0.0..1.0).contains(&low) && high > low && high <= 1.0) {
        return Err(AnalysisError::Input(format!(
            "{WHAT}: need 0 <= low < high <= 1, got {low}, {high}"
        )));
    }
    let needed = min_points.max(2);
    let w = intact_window(broken);
    let end_stress = if w > 0 { stress[w - 1] } else { 0.0 };
    if w > 0 && end_stress <= 0.0 {
        return Err(AnalysisError::NoLoad {
            what: WHAT,
            max_stress: end_stress,
        });
    }
    let rows: Vec<usize> = (0..w)
        .filter(|&i| stress[i] >= low * end_stress && stress[i] <= high * end_stress)
        .collect();
    if rows.len() < needed {
        return Err(AnalysisError::TooFewPoints {
            what: "initial modulus: intact rows within the stress fractions",
            found: rows.len(),
            needed,
            advice: "write output rows more often (smaller output interval)",
        });
    }
    let x: Vec<f64> = rows.iter().map(|&i| strain[i]).collect();
    let y: Vec<f64> = rows.iter().map(|&i| stress[i]).collect();
    let line = linear_fit(&x, &y).ok_or_else(|| {
        AnalysisError::Degenerate(format!("{WHAT}: the kept rows share one strain"))
    })?;
    Ok(SlopeModulus {
        modulus: line.slope,
        n: rows.len(),
        strain_min: x[0],
        strain_max: x[x.len() - 1],
        stress_end: y[y.len() - 1],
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
    #[test]
    fn secant_and_initial_slope_of_a_toe_curve() {
        // toe: sigma = E eps^2 / (2 e0) below e0, then E (eps - e0/2): the
        // secant to eps1 is E (eps1 - e0/2) / eps1, the initial slope ~0
        let (e0, eps1) = (0.01, 0.05);
        let eps = strains(101, eps1);
        let sig: Vec<f64> = eps
            .iter()
            .map(|&e| {
                if e < e0 {
                    E * e * e / (2.0 * e0)
                } else {
                    E * (e - 0.5 * e0)
                }
            })
            .collect();
        let mut broken = vec![0usize; 101];
        broken[100] = 1; // the last row has a broken bond: window = rows 0..=99
        let s = secant_modulus(&eps, &sig, &broken).unwrap();
        let want = E * (eps[99] - 0.5 * e0) / eps[99];
        assert!(rel(s.modulus, want) < 1e-12, "{} vs {want}", s.modulus);
        assert_eq!(s.n, 100);
        let i = initial_modulus(&eps, &sig, &broken, 0.0, 0.02, 3).unwrap();
        assert!(
            i.modulus < 0.3 * E,
            "initial slope in the toe: {}",
            i.modulus
        );
        // a straight line: all three agree
        let lin: Vec<f64> = eps.iter().map(|e| E * e).collect();
        let s = secant_modulus(&eps, &lin, &broken).unwrap();
        let i = initial_modulus(&eps, &lin, &broken, 0.05, 0.25, 3).unwrap();
        assert!(rel(s.modulus, E) < 1e-12 && rel(i.modulus, E) < 1e-12);
        // rows with 0.05 <= k / 99 <= 0.25: k = 5..=24
        assert_eq!(i.n, 20);
        // a start-up spike below the lower bound is left out
        let mut spiky = lin.clone();
        spiky[1] = 0.04 * lin[99];
        let j = initial_modulus(&eps, &spiky, &broken, 0.05, 0.25, 3).unwrap();
        assert_eq!(j.modulus, i.modulus);
    }

    #[test]
    fn secant_and_initial_errors() {
        let eps = strains(10, 0.01);
        let sig: Vec<f64> = eps.iter().map(|e| E * e).collect();
        let mut broken = vec![1usize; 10];
        broken[0] = 0; // breaks at row 1
        assert!(matches!(
            secant_modulus(&eps, &sig, &broken),
            Err(AnalysisError::TooFewPoints { found: 1, .. })
        ));
        assert!(matches!(
            initial_modulus(&eps, &sig, &[0; 10], 0.3, 0.2, 3),
            Err(AnalysisError::Input(_))
        ));
        assert!(matches!(
            initial_modulus(&eps, &sig, &[0; 10], 0.0, 0.2, 3),
            Err(AnalysisError::TooFewPoints { found: 2, .. })
        ));
        assert!(matches!(
            secant_modulus(&eps, &[0.0; 10], &[0; 10]),
            Err(AnalysisError::NoLoad { .. })
        ));
    }
}
