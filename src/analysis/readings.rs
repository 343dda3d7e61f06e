//! Every reading of the paper's definitions, from one curve.
//!
//! The paper defines E as "the average slope in the sigma_zz - eps_zz plane
//! for which z_c = z_c0" and sigma_c as "the stress peak after the elastic
//! phase" that comes with "a sudden drop"; neither is tied to one
//! procedure, so a comparison with its fits must not be tied to one either.
//! [`readings`] computes:
//!
//! - E: the 10-90 % least-squares tangent over the intact window (the
//!   default, [`super::elastic_modulus`]), the secant from the first row to
//!   the last intact row ([`super::secant_modulus`]), and the initial slope
//!   over 5-25 % of the last intact stress ([`super::initial_modulus`];
//!   not "to 2 %", which at 0.01 m/s lies inside the start-up transient);
//! - sigma_c: the peak before the first drop of 5 % with failures that
//!   lasts (the default), and the peak before the first such drop at all;
//! - the first failure (strain and stress of the last intact row);
//! - lambda (Eq. 8) after the default sigma_c;
//! - verdicts: whether the intact window is an elastic regime (linear, not
//!   convex) and whether the collapse came before densification; a number
//!   whose verdict is false should not be quoted as the paper's quantity.

use super::{
    ConsolidationOptions, ModulusOptions, StrengthOptions, compressive_strength_at_failure,
    elastic_modulus, fit::linear_fit, initial_modulus, plasticity_index, secant_modulus,
};
use serde::{Deserialize, Serialize};

/// Options of [`readings`] (the defaults are the documented definitions).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReadingOptions {
    /// The sustained-drop rule of the default sigma_c.
    pub strength: StrengthOptions,
    /// The 10-90 % tangent.
    pub modulus: ModulusOptions,
    /// Initial slope: rows between these fractions of the last intact stress.
    pub initial_low: f64,
    pub initial_high: f64,
    /// Initial slope: fewest rows.
    pub initial_min_points: usize,
    /// lambda fit.
    pub consolidation: ConsolidationOptions,
    /// An intact window is convex (no elastic regime) when the slope of its
    /// upper half exceeds that of its lower half by this factor.
    pub convexity_limit: f64,
    /// A collapse counts as "before densification" when the volume
    /// fraction at sigma_c is below this multiple of phi0.
    pub densification_ratio: f64,
}

impl Default for ReadingOptions {
    fn default() -> Self {
        Self {
            strength: StrengthOptions {
                sustain_strain: 0.01,
                ..Default::default()
            },
            modulus: ModulusOptions::default(),
            initial_low: 0.05,
            initial_high: 0.25,
            initial_min_points: 3,
            consolidation: ConsolidationOptions::default(),
            convexity_limit: 1.5,
            densification_ratio: 1.25,
        }
    }
}

/// A stress peak: value and strain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Peak {
    /// Pa.
    pub stress: f64,
    pub strain: f64,
    /// Volume fraction at the peak.
    pub phi: f64,
    /// Row.
    pub index: usize,
}

/// The readings of one curve; `None` where a quantity is undefined, with
/// the reason in `notes`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Readings {
    /// 10-90 % tangent over the intact window, Pa (the default E).
    pub e_tangent: Option<f64>,
    /// Secant over the intact window, Pa.
    pub e_secant: Option<f64>,
    /// Initial slope, Pa.
    pub e_initial: Option<f64>,
    /// Peak before the first lasting 5 % drop with failures (the default sigma_c).
    pub sigma_c_sustained: Option<Peak>,
    /// Peak before the first 5 % drop with failures.
    pub sigma_c_first_drop: Option<Peak>,
    /// The last row before the first broken bond.
    pub first_failure: Option<Peak>,
    /// Eq. 8 past the default sigma_c.
    pub lambda: Option<f64>,
    pub lambda_r2: Option<f64>,
    /// Slope of the upper half of the intact window over that of the lower
    /// half (1 for a straight line, large for a convex start).
    pub convexity: Option<f64>,
    /// The intact window is an elastic regime: a tangent exists and the
    /// convexity is below the limit.
    pub elastic_regime: bool,
    /// A lasting drop was found, with phi at the peak below
    /// `densification_ratio` phi0.
    pub collapse_before_densification: bool,
    /// Why something is missing or doubtful.
    pub notes: Vec<String>,
}

/// All readings of a curve (rows: strain, stress in Pa, volume fraction,
/// bonds broken so far); `phi0` the initial volume fraction.
pub fn readings(
    strain: &[f64],
    stress: &[f64],
    phi: &[f64],
    broken: &[usize],
    phi0: f64,
    opts: &ReadingOptions,
) -> Readings {
    let mut notes: Vec<String> = Vec::new();
    fn note(notes: &mut Vec<String>, what: &str, e: &dyn std::fmt::Display) {
        notes.push(format!("{what}: {e}"));
    }
    let peak = |i: usize| Peak {
        stress: stress[i],
        strain: strain[i],
        phi: phi.get(i).copied().unwrap_or(f64::NAN),
        index: i,
    };
    let e_tangent = elastic_modulus(strain, stress, broken, &opts.modulus)
        .map(|m| m.modulus)
        .map_err(|e| note(&mut notes, "E (tangent)", &e))
        .ok();
    let e_secant = secant_modulus(strain, stress, broken)
        .map(|m| m.modulus)
        .map_err(|e| note(&mut notes, "E (secant)", &e))
        .ok();
    let e_initial = initial_modulus(
        strain,
        stress,
        broken,
        opts.initial_low,
        opts.initial_high,
        opts.initial_min_points,
    )
    .map(|m| m.modulus)
    .map_err(|e| note(&mut notes, "E (initial)", &e))
    .ok();
    let b0 = broken.first().copied().unwrap_or(0);
    let window = broken.iter().position(|&b| b > b0).unwrap_or(broken.len());
    let first_failure = (window > 0 && window < broken.len()).then(|| peak(window - 1));
    if first_failure.is_none() && !broken.is_empty() && window == broken.len() {
        notes.push("first failure: no bond broke within the curve".into());
    }
    let sustained = compressive_strength_at_failure(strain, stress, broken, &opts.strength);
    let first_drop = compressive_strength_at_failure(
        strain,
        stress,
        broken,
        &StrengthOptions {
            sustain_strain: 0.0,
            ..opts.strength.clone()
        },
    );
    let (mut sigma_c_sustained, mut sigma_c_first_drop) = (None, None);
    let (mut lambda, mut lambda_r2) = (None, None);
    let mut collapse_before_densification = false;
    match &sustained {
        Ok(s) if s.drop_found => {
            sigma_c_sustained = Some(peak(s.index));
            collapse_before_densification = phi
                .get(s.index)
                .is_some_and(|&p| p < opts.densification_ratio * phi0);
            if !collapse_before_densification {
                notes.push(format!(
                    "sigma_c (sustained): the peak is at phi = {:.4}, above {} phi0: \
                     a peak during densification, not the collapse of the loose structure",
                    phi.get(s.index).copied().unwrap_or(f64::NAN),
                    opts.densification_ratio
                ));
            }
            match plasticity_index(strain, stress, phi, s.sigma_c, s.index, &opts.consolidation) {
                Ok(c) => {
                    lambda = Some(c.lambda);
                    lambda_r2 = Some(c.r2);
                }
                Err(e) => note(&mut notes, "lambda", &e),
            }
        }
        Ok(_) => notes.push(
            "sigma_c (sustained): no lasting drop with failures before the end of the curve".into(),
        ),
        Err(e) => note(&mut notes, "sigma_c (sustained)", e),
    }
    match &first_drop {
        Ok(s) if s.drop_found => sigma_c_first_drop = Some(peak(s.index)),
        Ok(_) => notes.push("sigma_c (first drop): no drop with failures".into()),
        Err(e) => note(&mut notes, "sigma_c (first drop)", e),
    }
    // convexity of the intact window: slopes of its lower and upper halves
    // (by stress, between 10 % and 100 % of the window's peak)
    let convexity = (window >= 8)
        .then(|| {
            let top = stress[..window]
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
            let rows: Vec<usize> = (0..window)
                .filter(|&i| stress[i] >= 0.1 * top && stress[i] <= top)
                .collect();
            if rows.len() < 8 {
                return None;
            }
            let (lo, hi) = rows.split_at(rows.len() / 2);
            let slope = |r: &[usize]| {
                let x: Vec<f64> = r.iter().map(|&i| strain[i]).collect();
                let y: Vec<f64> = r.iter().map(|&i| stress[i]).collect();
                linear_fit(&x, &y).map(|l| l.slope)
            };
            match (slope(lo), slope(hi)) {
                (Some(a), Some(b)) if a > 0.0 => Some(b / a),
                _ => None,
            }
        })
        .flatten();
    let elastic_regime = e_tangent.is_some() && convexity.is_some_and(|c| c < opts.convexity_limit);
    if let Some(c) = convexity.filter(|&c| c >= opts.convexity_limit) {
        notes.push(format!(
            "no elastic regime: the intact part of the curve is convex (upper-half slope {c:.2}x \
             the lower half's); E is not a modulus of a linear regime here"
        ));
    }
    Readings {
        e_tangent,
        e_secant,
        e_initial,
        sigma_c_sustained,
        sigma_c_first_drop,
        first_failure,
        lambda,
        lambda_r2,
        convexity,
        elastic_regime,
        collapse_before_densification,
        notes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Linear to a 7 % single-bond dip at row 60 that recovers, then a
    /// lasting collapse at row 120, then hardening.
    fn curve() -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<usize>) {
        let n = 400;
        let strain: Vec<f64> = (0..n).map(|k| k as f64 * 5e-4).collect();
        let mut stress: Vec<f64> = strain.iter().map(|e| 1e5 * e).collect();
        let mut broken = vec![0usize; n];
        stress[61] = 0.93 * stress[60];
        stress[62] = 0.99 * stress[60];
        broken[61..].fill(1);
        for k in 121..n {
            stress[k] = 0.6 * stress[120] + 2e4 * (strain[k] - strain[120]);
            broken[k] = 5 + k;
        }
        let phi: Vec<f64> = strain.iter().map(|e| 0.3 / (1.0 - e)).collect();
        (strain, stress, phi, broken)
    }

    #[test]
    fn every_reading_of_a_known_curve() {
        let (e, s, p, b) = curve();
        let r = readings(&e, &s, &p, &b, 0.3, &ReadingOptions::default());
        let rel = |a: f64, b: f64| (a / b - 1.0).abs();
        assert!(rel(r.e_tangent.unwrap(), 1e5) < 1e-9);
        assert!(rel(r.e_secant.unwrap(), 1e5) < 1e-9);
        assert!(rel(r.e_initial.unwrap(), 1e5) < 1e-9);
        assert_eq!(r.first_failure.unwrap().index, 60);
        assert_eq!(r.sigma_c_first_drop.unwrap().index, 60, "the dip");
        assert_eq!(r.sigma_c_sustained.unwrap().index, 120, "the collapse");
        assert!(r.elastic_regime && r.collapse_before_densification);
        assert!((r.convexity.unwrap() - 1.0).abs() < 1e-9);
        assert!(r.lambda.is_some());
    }

    #[test]
    fn a_convex_start_has_no_elastic_regime() {
        let n = 400;
        let strain: Vec<f64> = (0..n).map(|k| k as f64 * 5e-4).collect();
        let stress: Vec<f64> = strain.iter().map(|e| 1e6 * e * e).collect();
        let phi: Vec<f64> = strain.iter().map(|e| 0.3 / (1.0 - e)).collect();
        let r = readings(
            &strain,
            &stress,
            &phi,
            &vec![0; n],
            0.3,
            &ReadingOptions::default(),
        );
        assert!(r.convexity.unwrap() > 1.5, "{:?}", r.convexity);
        assert!(!r.elastic_regime);
        assert!(r.notes.iter().any(|n| n.contains("no elastic regime")));
        assert!(r.sigma_c_sustained.is_none() && r.first_failure.is_none());
    }

    #[test]
    fn a_peak_during_densification_is_flagged() {
        let (e, s, _, b) = curve();
        // phi already 1.3 phi0 at the collapse row
        let p: Vec<f64> = e.iter().map(|x| 0.3 * (1.0 + 6.0 * x)).collect();
        let r = readings(&e, &s, &p, &b, 0.3, &ReadingOptions::default());
        assert!(r.sigma_c_sustained.is_some() && !r.collapse_before_densification);
        assert!(r.notes.iter().any(|n| n.contains("densification")));
    }
}
