//! Cheap per-step checks that stop a run going wrong, with advice.
//!
//! - **non-finite state**: any NaN/inf in positions, velocities or angular
//!   velocities. Nothing can be recovered after it.
//! - **overlap**: a contact overlap above `max_overlap_ratio` (default 0.5)
//!   of the smaller radius. Why 0.5: in the quasi-rigid regime of the paper
//!   overlaps are a few per mille of R (E_u is chosen for that); at 0.5 R the
//!   contact force kn R/2 already means a stress of order E_u/4 on the grain,
//!   the contact point geometry (middle of the overlap) stops meaning anything,
//!   and one more step of that size lets spheres pass through each other. An
//!   explicit scheme that overshoots reaches this long before NaN.
//! - **energy budget**: the mechanical energy (kinetic + elastic) may not
//!   exceed `energy_growth_factor` (default 2) times the initial energy plus
//!   every positive increment of work put in by walls, external loads and
//!   prescribed motion, plus a floor 1e-6 sum m c^2 (c = sqrt(E_u/rho), the
//!   energy of all particles at a thousandth of the wave speed) so that round-off
//!   in a system at rest never counts. A stable scheme only loses energy
//!   against this budget (dashpots, friction, failures) or oscillates by
//!   O((w dt)^2); an unstable one grows geometrically and crosses it within
//!   a few steps.

use crate::error::Error;
use nalgebra::Vector3;

const ADVICE_DT: &str = "reduce the time-step factor `dt_factor` (or the explicit `dt`)";

/// First particle with a non-finite position, velocity or angular velocity.
pub fn check_finite(
    step: u64,
    pos: &[Vector3<f64>],
    vel: &[Vector3<f64>],
    omega: &[Vector3<f64>],
) -> Result<(), Error> {
    let bad = |v: &Vector3<f64>| !(v.x.is_finite() && v.y.is_finite() && v.z.is_finite());
    for i in 0..pos.len() {
        if bad(&pos[i]) || bad(&vel[i]) || bad(&omega[i]) {
            return Err(Error::Unstable {
                step,
                check: format!("non-finite state (NaN or inf) of particle {i}"),
                advice: format!("{ADVICE_DT}; check the input for zero radii or masses"),
            });
        }
    }
    Ok(())
}

/// Overlap over the smaller radius above the limit.
pub fn check_overlap(step: u64, max_ratio: f64, limit: f64) -> Result<(), Error> {
    if max_ratio > limit {
        return Err(Error::Unstable {
            step,
            check: format!(
                "overlap check: a contact overlap reached {max_ratio:.3} of the smaller radius (limit `max_overlap_ratio` = {limit})"
            ),
            advice: format!(
                "{ADVICE_DT}, or reduce the loading rate (wall velocity, external forces); \
                 if the run was quasi-static up to here, the contact is too soft for the \
                 load it carries: raise the contact modulus (E_u, `contact.modulus`; \
                 `contact_modulus` in a scene file: an overlap of F / kn at a contact force \
                 F, kn = pi E_u R / 2 between spheres)"
            ),
        });
    }
    Ok(())
}

/// Mechanical energy above the budget.
pub fn check_energy(
    step: u64,
    mechanical: f64,
    budget: f64,
    factor: f64,
    floor: f64,
) -> Result<(), Error> {
    let within = mechanical <= factor * budget + floor; // false for NaN too
    if !within {
        return Err(Error::Unstable {
            step,
            check: format!(
                "energy check: kinetic + elastic energy {mechanical:.4e} J exceeds {factor} x (initial energy + work put in) = {:.4e} J without the work to explain it",
                factor * budget + floor
            ),
            advice: format!("{ADVICE_DT}; the explicit integrator is past its stability limit"),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_check_fires_above_the_limit_and_names_both_causes() {
        assert!(check_overlap(7, 0.5, 0.5).is_ok());
        let e = check_overlap(7, 1.001, 1.0).unwrap_err().to_string();
        // an overshooting step and a contact too soft for its load
        assert!(e.contains("step 7") && e.contains("1.001"), "{e}");
        assert!(
            e.contains("dt_factor") && e.contains("contact_modulus"),
            "{e}"
        );
    }
}
