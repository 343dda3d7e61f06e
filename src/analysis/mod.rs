//! Analysis of a uniaxial compression curve (strain, stress, broken bonds,
//! packing fraction per output row) into the paper's measured quantities.
//!
//! One module per concept, each a pure function of slices plus an options
//! struct, so it is testable on synthetic curves with known answers:
//!
//! - [`fit`]: least-squares line and power law (the latter for the paper's
//!   Eqs. 6-7, E and sigma_c against the coordination-weighted density).
//! - [`modulus`]: the elastic modulus E, the mean slope of sigma_zz(eps_zz)
//!   while no bond has broken (z_c = z_c0).
//! - [`strength`]: the compressive strength sigma_c, the stress peak that ends
//!   the elastic regime (first significant drop of the stress).
//! - [`consolidation`]: the plasticity index lambda of Eq. 8,
//!   1/phi = 1/phi_c - lambda ln(sigma_zz / sigma_c) for sigma_zz > sigma_c.
//!
//! Rules shared by all modules:
//!
//! - Stresses in Pa with compression positive; strains dimensionless and
//!   increasing down the rows; all per-row slices of one call have equal length.
//! - Bad input (empty or unequal slices, non-finite values, options out of
//!   range) is an [`AnalysisError`], never a panic.
//! - Options structs are `Default` (the paper's definitions) and serde
//!   round-trippable; results are `Serialize` so they go into a summary.json
//!   as they are, including what was used (row counts, strain ranges, points).

pub mod consolidation;
pub mod fit;
pub mod modulus;
pub mod readings;
pub mod scaling;
pub mod strength;

pub use consolidation::{Consolidation, ConsolidationOptions, plasticity_index};
pub use fit::{LinearFit, PowerLaw, linear_fit, power_law_fit};
pub use modulus::{
    Modulus, ModulusOptions, SlopeModulus, elastic_modulus, initial_modulus, secant_modulus,
};
pub use readings::{Peak, ReadingOptions, Readings, readings};
pub use scaling::{Interval, ScalingFit, ScalingOptions, ScalingPoint, scaling_fit, spread};
pub use strength::{
    Strength, StrengthOptions, compressive_strength, compressive_strength_at_failure,
};

use thiserror::Error;

/// Why a curve could not be analysed; messages say what to change.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AnalysisError {
    /// Slices empty, of unequal length, non-finite, or options out of range.
    #[error("invalid input: {0}")]
    Input(String),
    /// Fewer qualifying rows than the fit needs.
    #[error("{what}: {found} qualifying rows, at least {needed} needed; {advice}")]
    TooFewPoints {
        what: &'static str,
        found: usize,
        needed: usize,
        advice: &'static str,
    },
    /// The sample carried no load (largest stress <= 0), e.g. a packing
    /// without a spanning cluster.
    #[error(
        "{what}: largest stress {max_stress} Pa is not positive; the sample carried no load (no spanning cluster?)"
    )]
    NoLoad { what: &'static str, max_stress: f64 },
    /// The qualifying rows do not determine a line (all at one abscissa).
    #[error("{0}")]
    Degenerate(String),
}

/// Every slice has length `n` and only finite values.
pub(crate) fn check_rows(what: &str, cols: &[(&str, &[f64])]) -> Result<usize, AnalysisError> {
    let n = cols.first().map_or(0, |c| c.1.len());
    if n == 0 {
        return Err(AnalysisError::Input(format!("{what}: empty curve")));
    }
    for (name, c) in cols {
        if c.len() != n {
            return Err(AnalysisError::Input(format!(
                "{what}: column `{name}` has {} rows, expected {n}",
                c.len()
            )));
        }
        if let Some(i) = c.iter().position(|v| !v.is_finite()) {
            return Err(AnalysisError::Input(format!(
                "{what}: column `{name}` row {i} is not finite ({})",
                c[i]
            )));
        }
    }
    Ok(n)
}

/// [`check_rows`] plus the per-row broken-bond counts.
pub(crate) fn check_rows_with_broken(
    what: &str,
    cols: &[(&str, &[f64])],
    broken: &[usize],
) -> Result<usize, AnalysisError> {
    let n = check_rows(what, cols)?;
    if broken.len() != n {
        return Err(AnalysisError::Input(format!(
            "{what}: column `broken` has {} rows, expected {n}",
            broken.len()
        )));
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_documented_ones_and_round_trip() {
        let s = StrengthOptions::default();
        assert_eq!((s.drop_fraction, s.min_peak_fraction), (0.05, 0.05));
        let back: StrengthOptions =
            serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
        let c = ConsolidationOptions::default();
        assert_eq!((c.strain_max, c.min_points), (0.5, 5));
        let back: ConsolidationOptions = serde_json::from_str(r#"{"strain_max": 0.3}"#).unwrap();
        assert_eq!((back.strain_max, back.min_points), (0.3, 5));
    }

    #[test]
    fn one_curve_through_all_three_into_json() {
        // Linear to 1e5 Pa at strain 0.02 (no breaks), 20 % drop with breaks,
        // then Eq. 8 hardening (lambda 0.5, phi_c 0.35) to strain 0.4.
        let (mut e, mut s, mut b, mut p) = (vec![], vec![], vec![], vec![]);
        for i in 0..=20 {
            e.push(0.001 * i as f64);
            s.push(5.0e6 * 0.001 * i as f64);
            b.push(0);
            p.push(0.35);
        }
        for k in 1..=5 {
            e.push(0.02 + 0.002 * k as f64);
            s.push(1.0e5 * (1.0 - 0.04 * k as f64));
            b.push(10 * k);
            p.push(0.35);
        }
        for k in 1..=30 {
            let x = 0.1 * k as f64;
            e.push(0.03 + 0.01 * k as f64);
            s.push(1.0e5 * x.exp());
            b.push(100);
            p.push(1.0 / (1.0 / 0.35 - 0.5 * x));
        }
        let m = elastic_modulus(&e, &s, &b, &Default::default()).unwrap();
        assert!((m.modulus / 5.0e6 - 1.0).abs() < 1e-12);
        // The end stress is e^3 = 20x sigma_c: above 1/min_peak_fraction, so
        // the default load floor (5 % of the curve's maximum) hides the real
        // peak; see `strength`. A lower floor finds it.
        let st = compressive_strength(&e, &s, &Default::default()).unwrap();
        assert!(!st.drop_found);
        let low_floor = StrengthOptions {
            min_peak_fraction: 0.01,
            ..Default::default()
        };
        let st = compressive_strength(&e, &s, &low_floor).unwrap();
        assert_eq!((st.sigma_c, st.index, st.drop_found), (1.0e5, 20, true));
        let c = plasticity_index(&e, &s, &p, st.sigma_c, st.index, &Default::default()).unwrap();
        assert_eq!(c.n, 30);
        assert!((c.lambda - 0.5).abs() < 1e-10);
        let json = serde_json::json!({ "modulus": m, "strength": st, "consolidation": c });
        assert_eq!(json["strength"]["index"], 20);
    }
}
