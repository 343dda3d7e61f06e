//! Least-squares fits: a straight line and a power law (a line in log-log).
//!
//! Used for the moduli and strengths against the packing fraction (the
//! paper's Eqs. 6-7: E/E_b = 1.92e-3 nu_c^4.91, sigma_c/sigma_t =
//! 4.1e-3 nu_c^3.04) and by the other analysis modules.

use serde::Serialize;

/// y = slope x + intercept, with the coefficient of determination.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinearFit {
    pub slope: f64,
    pub intercept: f64,
    /// R^2 = 1 - SS_res / SS_tot (1 when the y values are all equal).
    pub r2: f64,
    /// Number of points fitted.
    pub n: usize,
}

impl LinearFit {
    /// The fitted line at `x`.
    pub fn eval(&self, x: f64) -> f64 {
        self.slope * x + self.intercept
    }
}

/// Relative x spread below which [`linear_fit`] finds no slope: the
/// round-off of the centred sums is ~n eps = 1e-14 for n = 40, so 1e-10
/// leaves four orders of margin to n ~ 4e5 and refuses nothing a slope
/// could be read from (a relative spread of 1e-10 in ln x).
pub const X_SPREAD_TOL: f64 = 1e-10;

/// Ordinary least squares of `y` on `x`.
///
/// Sums are centred on the means (no cancellation of large x^2 terms).
/// `None` when fewer than 2 points, unequal lengths, a non-finite value, or
/// no spread in x (the slope is undefined): the x standard deviation at or
/// below [`X_SPREAD_TOL`] times max |x|. The test is relative because x
/// values that are all one number leave a round-off sxx of ~(n eps |x|)^2,
/// not 0 (ln nu_c0 ~ 0.5: sxx ~ 1e-33), whose slope sxy / sxx is noise.
pub fn linear_fit(x: &[f64], y: &[f64]) -> Option<LinearFit> {
    let n = x.len();
    if n < 2 || y.len() != n {
        return None;
    }
    if x.iter().chain(y).any(|v| !v.is_finite()) {
        return None;
    }
    let nf = n as f64;
    let mx = x.iter().sum::<f64>() / nf;
    let my = y.iter().sum::<f64>() / nf;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (&xi, &yi) in x.iter().zip(y) {
        let dx = xi - mx;
        let dy = yi - my;
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if sxx <= 0.0 || (sxx / nf).sqrt() <= X_SPREAD_TOL * scale {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ss_res: f64 = x
        .iter()
        .zip(y)
        .map(|(&xi, &yi)| {
            let r = yi - (slope * xi + intercept);
            r * r
        })
        .sum();
    let r2 = if syy == 0.0 { 1.0 } else { 1.0 - ss_res / syy };
    Some(LinearFit {
        slope,
        intercept,
        r2,
        n,
    })
}

/// y = prefactor x^exponent; `r2` is that of the log-log line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PowerLaw {
    pub prefactor: f64,
    pub exponent: f64,
    /// R^2 of ln y against ln x.
    pub r2: f64,
    /// Number of points fitted.
    pub n: usize,
}

impl PowerLaw {
    /// prefactor * x^exponent.
    pub fn eval(&self, x: f64) -> f64 {
        self.prefactor * x.powf(self.exponent)
    }
}

/// Least squares of ln y on ln x.
///
/// A point with x <= 0 or y <= 0 has no logarithm; rather than drop it
/// silently (which would bias the fit) the whole fit is refused: `None`.
/// Also `None` for the cases where [`linear_fit`] is `None`.
pub fn power_law_fit(x: &[f64], y: &[f64]) -> Option<PowerLaw> {
    if x.len() != y.len() || x.iter().chain(y).any(|&v| v.is_nan() || v <= 0.0) {
        return None;
    }
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let line = linear_fit(&lx, &ly)?;
    Some(PowerLaw {
        prefactor: line.intercept.exp(),
        exponent: line.slope,
        r2: line.r2,
        n: line.n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_line_recovered() {
        let x: Vec<f64> = (0..10).map(|i| i as f64 * 0.3).collect();
        let y: Vec<f64> = x.iter().map(|v| 2.5 * v - 1.25).collect();
        let f = linear_fit(&x, &y).unwrap();
        assert!((f.slope - 2.5).abs() < 1e-12);
        assert!((f.intercept + 1.25).abs() < 1e-12);
        assert!((f.r2 - 1.0).abs() < 1e-12);
        assert_eq!(f.n, 10);
    }

    #[test]
    fn large_offset_x_stays_accurate() {
        // Centred sums: x around 1e8 with unit spacing must still give slope 3 to 1e-9.
        let x: Vec<f64> = (0..20).map(|i| 1e8 + i as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| 3.0 * (v - 1e8) + 7.0).collect();
        let f = linear_fit(&x, &y).unwrap();
        assert!((f.slope - 3.0).abs() < 1e-9, "slope {}", f.slope);
    }

    #[test]
    fn r2_of_known_scatter() {
        // Four points, sums by hand: Sxx = 5, Sxy = 3, Syy = 5 (means 1.5, 1.5).
        let x = [0.0, 1.0, 2.0, 3.0];
        let y = [1.0, 0.0, 3.0, 2.0];
        let f = linear_fit(&x, &y).unwrap();
        // slope = Sxy/Sxx = 0.6, intercept = 1.5 - 0.6*1.5 = 0.6
        assert!((f.slope - 0.6).abs() < 1e-12);
        assert!((f.intercept - 0.6).abs() < 1e-12);
        // SS_res = Syy - Sxy^2/Sxx = 5 - 9/5 = 3.2 -> r2 = 1 - 3.2/5 = 0.36
        assert!((f.r2 - 0.36).abs() < 1e-12);
    }

    #[test]
    fn constant_y_has_r2_one() {
        let f = linear_fit(&[1.0, 2.0, 3.0], &[4.0, 4.0, 4.0]).unwrap();
        assert!(f.slope.abs() < 1e-15);
        assert_eq!(f.r2, 1.0);
    }

    #[test]
    fn degenerate_inputs_are_none() {
        assert!(linear_fit(&[], &[]).is_none());
        assert!(linear_fit(&[1.0], &[1.0]).is_none());
        assert!(linear_fit(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]).is_none());
        assert!(linear_fit(&[1.0, 2.0], &[1.0]).is_none());
        assert!(linear_fit(&[1.0, f64::NAN], &[1.0, 2.0]).is_none());
    }

    #[test]
    fn one_abscissa_with_round_off_is_none() {
        // Nine copies of ln(1.5): the mean is not exactly the value, so
        // sxx is a round-off 1.1e-31 > 0 and sxy / sxx was once a slope.
        let v = 1.5f64.ln();
        let x = [v; 9];
        let mx = x.iter().sum::<f64>() / 9.0;
        let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
        let y = [0.1, 0.2, 0.3, 0.1, 0.2, 0.3, 0.1, 0.2, 0.3];
        assert!(sxx > 0.0, "the case this test is for: sxx = {sxx:e}");
        assert!(linear_fit(&x, &y).is_none(), "sxx = {sxx:e}");
        // a relative spread of 1e-8 is a line (slope 1 recovered to 1e-6)
        let x: Vec<f64> = (0..9).map(|i| 2.0 * (1.0 + 1e-8 * i as f64)).collect();
        let y: Vec<f64> = x.iter().map(|a| a - 2.0).collect();
        let f = linear_fit(&x, &y).unwrap();
        assert!((f.slope - 1.0).abs() < 1e-6, "{}", f.slope);
    }

    #[test]
    fn paper_eq6_power_law_recovered() {
        // E/E_b = 1.92e-3 nu^4.91 sampled over the paper's nu_c range.
        let nu: Vec<f64> = (0..8).map(|i| 3.0 + i as f64 * 0.5).collect();
        let e: Vec<f64> = nu.iter().map(|v| 1.92e-3 * v.powf(4.91)).collect();
        let p = power_law_fit(&nu, &e).unwrap();
        assert!((p.exponent - 4.91).abs() < 1e-12);
        assert!((p.prefactor / 1.92e-3 - 1.0).abs() < 1e-11);
        assert!((p.r2 - 1.0).abs() < 1e-12);
        assert_eq!(p.n, 8);
        assert!((p.eval(4.0) / (1.92e-3 * 4f64.powf(4.91)) - 1.0).abs() < 1e-11);
    }

    #[test]
    fn power_law_refuses_non_positive() {
        assert!(power_law_fit(&[1.0, 2.0, 0.0], &[1.0, 2.0, 3.0]).is_none());
        assert!(power_law_fit(&[1.0, 2.0, 3.0], &[1.0, -2.0, 3.0]).is_none());
        assert!(power_law_fit(&[1.0], &[1.0]).is_none());
        assert!(power_law_fit(&[1.0, 2.0], &[1.0]).is_none());
    }
}
