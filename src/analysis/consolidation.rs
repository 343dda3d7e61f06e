//! The plasticity index lambda of the paper's Eq. 8, the consolidation law
//! past failure: 1/phi = 1/phi_c - lambda ln(sigma_zz / sigma_c) for
//! sigma_zz > sigma_c (lambda ~ 0.5 in the paper).

use super::{AnalysisError, check_rows, fit::linear_fit};
use serde::{Deserialize, Serialize};

/// Which post-failure rows enter the fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ConsolidationOptions {
    /// Rows with a larger strain are left out (late, wall-dominated compaction).
    pub strain_max: f64,
    /// Fewest rows the fit accepts.
    pub min_points: usize,
}

impl Default for ConsolidationOptions {
    fn default() -> Self {
        Self {
            strain_max: 0.5,
            min_points: 5,
        }
    }
}

/// Eq. 8 fitted, with the points it was fitted on (for the plot).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Consolidation {
    /// Plasticity index, minus the slope of 1/phi against ln(sigma/sigma_c).
    pub lambda: f64,
    /// Fitted 1/phi_c (the intercept).
    pub inv_phi_c: f64,
    /// 1 / inv_phi_c.
    pub phi_c_fit: f64,
    pub r2: f64,
    /// Rows fitted.
    pub n: usize,
    /// ln(stress / sigma_c) of the rows fitted.
    pub x: Vec<f64>,
    /// 1 / phi of the rows fitted.
    pub y: Vec<f64>,
}

/// The plasticity index of one compression curve.
///
/// Rule: least squares of y = 1/phi on x = ln(stress / sigma_c) over the
/// rows after `sigma_c_index` with stress > sigma_c and strain <=
/// `opts.strain_max`; lambda = -slope, 1/phi_c = intercept.
///
/// Errors: malformed input (also phi <= 0, sigma_c <= 0, index past the
/// end); fewer than `opts.min_points` qualifying rows.
pub fn plasticity_index(
    strain: &[f64],
    stress: &[f64],
    phi: &[f64],
    sigma_c: f64,
    sigma_c_index: usize,
    opts: &ConsolidationOptions,
) -> Result<Consolidation, AnalysisError> {
    const WHAT: &str = "plasticity index";
    let n = check_rows(
        WHAT,
        &[("strain", strain), ("stress", stress), ("phi", phi)],
    )?;
    if !(sigma_c.is_finite() && sigma_c > 0.0) {
        return Err(AnalysisError::Input(format!(
            "{WHAT}: sigma_c = {sigma_c} Pa must be positive"
        )));
    }
    if sigma_c_index >= n {
        return Err(AnalysisError::Input(format!(
            "{WHAT}: sigma_c row {sigma_c_index} is past the curve's {n} rows"
        )));
    }
    if opts.strain_max.is_nan() {
        return Err(AnalysisError::Input(format!("{WHAT}: strain_max is NaN")));
    }
    let needed = opts.min_points.max(2);
    let mut x = Vec::new();
    let mut y = Vec::new();
    for i in sigma_c_index + 1..n {
        if stress[i] > sigma_c && strain[i] <= opts.strain_max {
            if phi[i] <= 0.0 {
                return Err(AnalysisError::Input(format!(
                    "{WHAT}: phi = {} at row {i} is not positive",
                    phi[i]
                )));
            }
            x.push((stress[i] / sigma_c).ln());
            y.push(1.0 / phi[i]);
        }
    }
    if x.len() < needed {
        return Err(AnalysisError::TooFewPoints {
            what: "consolidation rows (after the peak, stress > sigma_c, strain <= strain_max)",
            found: x.len(),
            needed,
            advice: "the curve is too short past failure: raise strain_max or run to a larger strain",
        });
    }
    let line = linear_fit(&x, &y).ok_or_else(|| {
        AnalysisError::Degenerate(format!(
            "{WHAT}: the {} rows share one stress; no slope",
            x.len()
        ))
    })?;
    Ok(Consolidation {
        lambda: -line.slope,
        inv_phi_c: line.intercept,
        phi_c_fit: 1.0 / line.intercept,
        r2: line.r2,
        n: line.n,
        x,
        y,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const LAMBDA: f64 = 0.5;
    const PHI_C: f64 = 0.35;
    const SIGMA_C: f64 = 5.0e4;

    /// 0..=n_elastic rising to sigma_c at strain 0.02, then Eq. 8 with the
    /// stress growing exponentially in strain up to strain `end`.
    fn curve(n_elastic: usize, n_post: usize, end: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (mut e, mut s, mut p) = (vec![], vec![], vec![]);
        for i in 0..=n_elastic {
            let t = i as f64 / n_elastic as f64;
            e.push(0.02 * t);
            s.push(SIGMA_C * t);
            p.push(PHI_C);
        }
        for k in 1..=n_post {
            let eps = 0.02 + (end - 0.02) * k as f64 / n_post as f64;
            let x = 6.0 * (eps - 0.02);
            e.push(eps);
            s.push(SIGMA_C * x.exp());
            p.push(1.0 / (1.0 / PHI_C - LAMBDA * x));
        }
        (e, s, p)
    }

    #[test]
    fn exact_eq8_recovered() {
        let (e, s, p) = curve(20, 40, 0.5);
        let c = plasticity_index(&e, &s, &p, SIGMA_C, 20, &Default::default()).unwrap();
        assert!((c.lambda - LAMBDA).abs() < 1e-10, "lambda {}", c.lambda);
        assert!((c.phi_c_fit - PHI_C).abs() < 1e-10, "phi_c {}", c.phi_c_fit);
        assert!((c.inv_phi_c - 1.0 / PHI_C).abs() < 1e-10);
        assert!((c.r2 - 1.0).abs() < 1e-12);
        assert_eq!(c.n, 40);
        assert_eq!((c.x.len(), c.y.len()), (40, 40));
    }

    #[test]
    fn noisy_eq8_within_2_percent() {
        let (e, s, mut p) = curve(20, 100, 0.5);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for v in p.iter_mut().skip(21) {
            *v *= 1.0 + 0.02 * rng.random_range(-1.0..1.0);
        }
        let c = plasticity_index(&e, &s, &p, SIGMA_C, 20, &Default::default()).unwrap();
        assert!(
            (c.lambda / LAMBDA - 1.0).abs() < 0.02,
            "lambda {}",
            c.lambda
        );
        assert!(
            (c.phi_c_fit / PHI_C - 1.0).abs() < 0.02,
            "phi_c {}",
            c.phi_c_fit
        );
        assert_eq!(c.n, 100);
    }

    #[test]
    fn rows_past_strain_max_or_below_sigma_c_excluded() {
        // Post-peak curve to strain 0.8: 0.5 of the 0.78 strain span is kept.
        let (mut e, mut s, mut p) = curve(20, 78, 0.8);
        // Rows 21..=25: a softening dip below sigma_c, with phi off Eq. 8.
        for i in 21..=25 {
            s[i] = 0.9 * SIGMA_C;
            p[i] = 0.2;
        }
        // Rows past strain 0.5 off Eq. 8 too, so including any would show.
        for i in 0..e.len() {
            if e[i] > 0.5 + 1e-12 {
                p[i] = 0.9;
            }
        }
        e.iter_mut().for_each(|v| *v = (*v * 1e12).round() / 1e12);
        let c = plasticity_index(&e, &s, &p, SIGMA_C, 20, &Default::default()).unwrap();
        // Post rows k = 1..=78 at strain 0.02 + 0.01 k; k <= 48 is within 0.5; k <= 5 is the dip.
        assert_eq!(c.n, 43);
        assert!((c.lambda - LAMBDA).abs() < 1e-10, "lambda {}", c.lambda);
        assert!((c.phi_c_fit - PHI_C).abs() < 1e-10);
        // Rows before the sigma_c row never count, even above sigma_c.
        s[5] = 2.0 * SIGMA_C;
        let c = plasticity_index(&e, &s, &p, SIGMA_C, 20, &Default::default()).unwrap();
        assert_eq!(c.n, 43);
    }

    #[test]
    fn short_curve_is_an_error() {
        let (e, s, p) = curve(20, 10, 0.06);
        // Ten post-peak rows pass the default minimum of 5.
        let ok = plasticity_index(&e, &s, &p, SIGMA_C, 20, &Default::default()).unwrap();
        assert_eq!(ok.n, 10);
        let tight = ConsolidationOptions {
            strain_max: 0.035,
            ..Default::default()
        };
        // Strains 0.024, 0.028, 0.032 qualify: 3 < 5.
        let err = plasticity_index(&e, &s, &p, SIGMA_C, 20, &tight).unwrap_err();
        assert!(matches!(
            err,
            AnalysisError::TooFewPoints {
                found: 3,
                needed: 5,
                ..
            }
        ));
        assert!(err.to_string().contains("strain_max"));
    }

    #[test]
    fn bad_input_is_an_error() {
        let o = ConsolidationOptions::default();
        assert!(matches!(
            plasticity_index(&[], &[], &[], SIGMA_C, 0, &o),
            Err(AnalysisError::Input(_))
        ));
        assert!(matches!(
            plasticity_index(&[0.0, 1.0], &[1.0, 2.0], &[0.3], SIGMA_C, 0, &o),
            Err(AnalysisError::Input(_))
        ));
        let (e, s, p) = curve(20, 10, 0.3);
        assert!(matches!(
            plasticity_index(&e, &s, &p, 0.0, 20, &o),
            Err(AnalysisError::Input(_))
        ));
        assert!(matches!(
            plasticity_index(&e, &s, &p, SIGMA_C, 99, &o),
            Err(AnalysisError::Input(_))
        ));
    }
}
