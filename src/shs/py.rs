//! Percus-Yevick closed forms for Baxter's sticky hard spheres.
//!
//! All in terms of the volume fraction `phi` and the stickiness `tau`
//! (Baxter 1968; Chiew & Glandt 1983; the paper's Eqs. 2-3):
//!
//! * coordination number `z = 2 phi lambda`, where `lambda` is the smallest
//!   root of `(phi/12) lambda^2 - (tau + phi/(1-phi)) lambda + (1 + phi/2)/(1-phi)^2 = 0`;
//! * percolation line (mean cluster size diverges, `z = 2`):
//!   `tau_perc = (19 phi^2 - 2 phi + 1) / (12 (1-phi)^2)`;
//! * spinodal `tau_sp = (1 + 4 phi - 14 phi^2) / (12 (1-phi)(1 + 2 phi))`, whose
//!   maximum is the PY critical point `tau = (2 - sqrt 2)/6`, `phi = (3 sqrt 2 - 4)/2`;
//! * no real `lambda` below `tau_disc = (sqrt(phi (2 + phi)/6) - phi)/(1 - phi)`.
//!
//! PY is known to misplace the phase boundaries: Miller & Frenkel (PRL 90,
//! 135702, 2003) find the true critical point at `tau_c = 0.1133`, `phi_c ~ 0.266`.
//! [`check_state_point`] warns about both.
//!
//! Every function takes `phi` in `(0, 0.7405)`: at and above the close
//! packing of equal spheres no state exists (the closed forms would still
//! give numbers, e.g. z = 350 at phi = 0.99). Above `phi = 0.5`, which the
//! sampler cannot reach, [`check_state_point`] warns that PY is unreliable.

use super::monte_carlo::MAX_PHI;
use crate::error::Result;
use crate::validate::{Range, check, check_noted};
use serde::Serialize;

/// Critical stickiness of the true SHS fluid (Miller & Frenkel 2003, +-0.0005).
pub const TAU_CRITICAL_TRUE: f64 = 0.1133;
/// Critical volume fraction of the true SHS fluid (Miller & Frenkel 2003, approximate).
pub const PHI_CRITICAL_TRUE: f64 = 0.266;

/// PY critical point `(phi, tau)`.
pub fn critical_point() -> (f64, f64) {
    let s2 = std::f64::consts::SQRT_2;
    ((3.0 * s2 - 4.0) / 2.0, (2.0 - s2) / 6.0)
}

/// Densest packing of equal spheres, `pi / (3 sqrt 2)` (Kepler; Hales): no
/// state of monodisperse spheres lies at or above it.
pub const PHI_CLOSE_PACKED: f64 = 0.740_480_489_693_061;

fn check_phi(phi: f64) -> Result<()> {
    check_noted(
        "phi",
        phi,
        Range::open(0.0, PHI_CLOSE_PACKED),
        "(equal spheres cannot be packed denser than pi / (3 sqrt 2) = 0.7405)",
    )
}

fn check_tau(tau: f64) -> Result<()> {
    check("tau", tau, Range::POSITIVE)
}

/// Baxter's `lambda(phi, tau)`: the smallest root of the PY quadratic (Eq. 3).
/// `None` where the quadratic has no real root (`tau < tau_disc(phi)`).
pub fn lambda(phi: f64, tau: f64) -> Result<Option<f64>> {
    check_phi(phi)?;
    check_tau(tau)?;
    let a = phi / 12.0;
    let b = tau + phi / (1.0 - phi);
    let c = (1.0 + phi / 2.0) / (1.0 - phi).powi(2);
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return Ok(None);
    }
    // Cancellation-free form of the smaller root (b > 0, c > 0).
    Ok(Some(2.0 * c / (b + disc.sqrt())))
}

/// PY coordination number `z_c = 2 phi lambda` (Eq. 2); `None` where PY has no solution.
pub fn coordination_number(phi: f64, tau: f64) -> Result<Option<f64>> {
    Ok(lambda(phi, tau)?.map(|l| 2.0 * phi * l))
}

/// PY percolation line: the stickiness below which an infinite cluster exists.
pub fn tau_percolation(phi: f64) -> Result<f64> {
    check_phi(phi)?;
    Ok((19.0 * phi * phi - 2.0 * phi + 1.0) / (12.0 * (1.0 - phi).powi(2)))
}

/// PY spinodal: below it the homogeneous PY fluid is unstable.
pub fn tau_spinodal(phi: f64) -> Result<f64> {
    check_phi(phi)?;
    Ok((1.0 + 4.0 * phi - 14.0 * phi * phi) / (12.0 * (1.0 - phi) * (1.0 + 2.0 * phi)))
}

/// Stickiness below which Eq. 3 has no real root.
pub fn tau_no_solution(phi: f64) -> Result<f64> {
    check_phi(phi)?;
    Ok(((phi * (2.0 + phi) / 6.0).sqrt() - phi) / (1.0 - phi))
}

/// What PY says of a state point, with the warnings a user should see.
#[derive(Debug, Clone, Serialize)]
pub struct StatePoint {
    pub phi: f64,
    pub tau: f64,
    pub z_py: Option<f64>,
    pub tau_percolation: f64,
    pub tau_spinodal: f64,
    /// Human-readable warnings; empty when the point is an ordinary percolated fluid state.
    pub warnings: Vec<String>,
}

/// Classify a state point against the PY lines and the true critical point.
pub fn check_state_point(phi: f64, tau: f64) -> Result<StatePoint> {
    let z_py = coordination_number(phi, tau)?;
    let tau_perc = tau_percolation(phi)?;
    let tau_sp = tau_spinodal(phi)?;
    let mut warnings = Vec::new();
    // as a person writes them (1e300 printed 301 digits)
    let (t, p) = (crate::validate::number(tau), crate::validate::number(phi));
    if phi > MAX_PHI {
        warnings.push(format!(
            "phi = {p} is above {MAX_PHI}, the densest fluid the sampler reaches (it refuses \
             such points), and towards close packing ({PHI_CLOSE_PACKED:.4}) PY is not reliable: \
             it knows neither freezing (hard spheres freeze at phi = 0.494) nor jamming"
        ));
    }
    if z_py.is_none() {
        warnings.push(format!(
            "PY has no solution at tau = {t} < {:.4} (phi = {p}): no z_PY",
            tau_no_solution(phi)?
        ));
    }
    if tau > tau_perc {
        warnings.push(format!(
            "tau = {t} is above the PY percolation line tau_perc({p}) = {tau_perc:.4}: no spanning bonded network is expected"
        ));
    }
    if tau < tau_sp {
        warnings.push(format!(
            "tau = {t} is below the PY spinodal tau_sp({p}) = {tau_sp:.4}: the PY fluid is unstable to phase separation"
        ));
    }
    if tau < TAU_CRITICAL_TRUE {
        warnings.push(format!(
            "tau = {t} is below the true SHS critical stickiness {TAU_CRITICAL_TRUE} (Miller & Frenkel 2003): \
             the point may lie in the two-phase region, where the sampler gives an arrested, protocol-dependent gel"
        ));
    }
    Ok(StatePoint {
        phi,
        tau,
        z_py,
        tau_percolation: tau_perc,
        tau_spinodal: tau_sp,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    /// A huge tau is written as a person writes it (1e300 printed 301
    /// digits in every warning).
    #[test]
    fn warnings_write_numbers_short() {
        let sp = check_state_point(0.3, 1e300).unwrap();
        assert!(!sp.warnings.is_empty());
        for w in &sp.warnings {
            assert!(w.len() < 200, "{w}");
        }
        assert!(
            sp.warnings
                .iter()
                .any(|w| w.contains("tau = 1e300 is above"))
        );
        // an ordinary value is unchanged
        let sp = check_state_point(0.3, 0.5).unwrap();
        assert!(sp.warnings.iter().any(|w| w.contains("tau = 0.5 is above")));
    }
    use super::*;

    #[test]
    fn stable_root_matches_textbook_formula() {
        for &(phi, tau) in &[(0.1f64, 0.2f64), (0.3, 0.13), (0.45, 1.0)] {
            let a = phi / 12.0;
            let b = tau + phi / (1.0 - phi);
            let c = (1.0 + phi / 2.0) / (1.0 - phi).powi(2);
            let naive = (b - (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
            let l = lambda(phi, tau).unwrap().unwrap();
            assert!((l - naive).abs() < 1e-9 * naive);
            assert!((a * l * l - b * l + c).abs() < 1e-9);
        }
    }
}
