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
pub mod strength;

pub use consolidation::{Consolidation, ConsolidationOptions, plasticity_index};
pub use fit::{LinearFit, PowerLaw, linear_fit, power_law_fit};
pub use modulus::{Modulus, ModulusOptions, elastic_modulus};
pub use strength::{Strength, StrengthOptions, compressive_strength};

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
