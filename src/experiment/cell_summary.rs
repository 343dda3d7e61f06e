//! The readings of a cell loading ([`super::cell_loading`]) as
//! `summary.json` gives them: the test's modulus, Poisson's ratio where the
//! lateral strain is free, the bulk modulus of an isotropic test, the
//! failure point by named rules, and the validity verdicts (the control
//! held its targets; the loading was quasi-static).

use super::cell_loading::{CellProtocol, CellRow, CellRun, CellTest};
use super::params::AnalysisParams;
use super::summary::QUASI_STATIC_BOUND;
use crate::analysis::fit::linear_fit;
use crate::analysis::{compressive_strength_at_failure, elastic_modulus, modulus::ModulusOptions};
use serde::Serialize;

/// A failure point: strain and stress of the test (positive along the
/// loading).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FailurePoint {
    pub strain: f64,
    /// Pa.
    pub stress: f64,
}

/// What a cell run measured, by named rules.
#[derive(Debug, Clone, Serialize)]
pub struct CellReadings {
    /// What `modulus` is for this test: `constrained_modulus` (oedometric),
    /// `youngs_modulus` (unconfined, triaxial, tension), `axial_modulus`
    /// (isotropic: sigma_zz over eps_zz), `shear_modulus` (shear).
    pub modulus_name: &'static str,
    /// The test's stress over its strain, least squares over the intact
    /// rows of the main phase between 10 % and 90 % of their largest stress
    /// (the rule of `compress`'s E), Pa.
    pub modulus: Option<f64>,
    /// -d eps_lateral / d eps_axial over the same rows, where the lateral
    /// strain is free (unconfined, triaxial, tension without `confined`).
    pub poisson_ratio: Option<f64>,
    /// d p / d eps_vol over the same rows (isotropic), Pa.
    pub bulk_modulus: Option<f64>,
    /// The first broken bond (the elastic limit): its event's strain, the
    /// stress interpolated between rows.
    pub first_broken_bond: Option<FailurePoint>,
    /// The peak before a sustained drop (`compress`'s sigma_c rule, the
    /// default failure point); None when the curve has no such drop.
    pub peak_before_drop: Option<FailurePoint>,
    /// The largest stress of the curve.
    pub largest_stress: Option<FailurePoint>,
    /// The largest |error| of a stress-controlled component over the rows
    /// of the main phase, over the scale: the largest of the targets and of
    /// |the test's stress| (0 without a stress component).
    pub control_error: f64,
    /// Rows of the main phase with a stress component at its rate cap.
    pub rows_at_cap: usize,
    /// The control held every target within `tolerance` and never ran at
    /// the cap in the main phase.
    pub control_held: bool,
    /// Mean kinetic over elastic energy on the intact rows of the main
    /// phase (the quasi-static measure of `compress`).
    pub kinetic_to_elastic: Option<f64>,
    /// `kinetic_to_elastic` at most `QUASI_STATIC_BOUND`.
    pub quasi_static: Option<bool>,
    /// Why a reading is missing or a verdict failed.
    pub notes: Vec<String>,
}

fn modulus_name(test: &CellTest) -> &'static str {
    match test {
        CellTest::Oedometric => "constrained_modulus",
        CellTest::Isotropic => "axial_modulus",
        CellTest::Shear { .. } => "shear_modulus",
        _ => "youngs_modulus",
    }
}

/// Whether the lateral strains are free (stress controlled) in `test`.
fn lateral_free(test: &CellTest) -> bool {
    matches!(
        test,
        CellTest::Unconfined | CellTest::Triaxial { .. } | CellTest::Tension { confined: false }
    )
}

/// The readings of `run` under `protocol`.
pub fn cell_readings(
    run: &CellRun,
    protocol: &CellProtocol,
    analysis: &AnalysisParams,
) -> CellReadings {
    let test = &protocol.test;
    let mut notes = Vec::new();
    let main: Vec<&CellRow> = run.rows.iter().filter(|r| !r.consolidating).collect();
    let col = |f: fn(&CellRow) -> f64| main.iter().map(|r| f(r)).collect::<Vec<f64>>();
    let strain = col(|r| r.strain);
    let stress = col(|r| r.stress);
    let broken: Vec<usize> = main
        .iter()
        .map(|r| r.broken_tension + r.broken_shear)
        .collect();
    // the main phase from its own start: the stress it added
    let (s0, e0) = (
        stress.first().copied().unwrap_or(0.0),
        strain.first().copied().unwrap_or(0.0),
    );
    let added: Vec<f64> = stress.iter().map(|s| s - s0).collect();
    let since: Vec<f64> = strain.iter().map(|e| e - e0).collect();
    let opts = ModulusOptions::default();
    let fit = match elastic_modulus(&since, &added, &broken, &opts) {
        Ok(m) => Some(m),
        Err(e) => {
            notes.push(format!("no modulus: {e}"));
            None
        }
    };
    // the rows the modulus was fitted on, for the lateral readings
    let window: Vec<usize> = fit
        .as_ref()
        .map(|m| {
            (0..main.len())
                .filter(|&k| since[k] >= m.strain_min && since[k] <= m.strain_max)
                .collect()
        })
        .unwrap_or_default();
    let slope = |x: &dyn Fn(&CellRow) -> f64, y: &dyn Fn(&CellRow) -> f64| {
        let xs: Vec<f64> = window.iter().map(|&k| x(main[k])).collect();
        let ys: Vec<f64> = window.iter().map(|&k| y(main[k])).collect();
        linear_fit(&xs, &ys).map(|f| f.slope)
    };
    let poisson_ratio = if lateral_free(test) {
        slope(&|r| r.strain_zz, &|r| 0.5 * (r.strain_xx + r.strain_yy)).map(|s| -s)
    } else {
        None
    };
    let bulk_modulus = if *test == CellTest::Isotropic {
        slope(&|r| r.strain_xx + r.strain_yy + r.strain_zz, &|r| {
            (r.stress_xx + r.stress_yy + r.stress_zz) / 3.0
        })
    } else {
        None
    };
    let first_broken_bond = run
        .events
        .iter()
        .map(|e| e.strain)
        .fold(None, |a: Option<f64>, s| Some(a.map_or(s, |a| a.min(s))))
        .map(|at| FailurePoint {
            strain: at,
            stress: interpolate(&strain, &stress, at),
        });
    let peak_before_drop = match compressive_strength_at_failure(
        &strain,
        &stress,
        &broken,
        &analysis.strength_options(),
    ) {
        Ok(s) if s.drop_found => Some(FailurePoint {
            strain: s.strain_c,
            stress: s.sigma_c,
        }),
        Ok(_) => {
            notes.push("no sustained drop: the curve did not fail by the peak rule".into());
            None
        }
        Err(e) => {
            notes.push(format!("no peak: {e}"));
            None
        }
    };
    let largest_stress = (0..main.len())
        .max_by(|&a, &b| stress[a].total_cmp(&stress[b]))
        .map(|k| FailurePoint {
            strain: strain[k],
            stress: stress[k],
        });
    let targets = test
        .controls(protocol.strain_rate)
        .iter()
        .map(|c| match c {
            super::cell_loading::Control::Stress(t) => t.abs(),
            _ => 0.0,
        })
        .fold(0.0, f64::max);
    let scale = stress
        .iter()
        .map(|s| s.abs())
        .fold(targets, f64::max)
        .max(1.0);
    let control_error = main.iter().map(|r| r.control_error).fold(0.0, f64::max) / scale;
    let rows_at_cap = main.iter().filter(|r| r.at_cap).count();
    let control_held = control_error <= protocol.tolerance && rows_at_cap == 0;
    if !control_held {
        notes.push(format!(
            "control not held: largest stress error {control_error:.3e} of its scale \
             (tolerance {:.1e}), {rows_at_cap} rows at the rate cap {:.3e} 1/s: lower the \
             strain rate or raise rate_cap",
            protocol.tolerance, protocol.rate_cap
        ));
    }
    let intact: Vec<f64> = main
        .iter()
        .zip(&broken)
        .filter(|(r, b)| **b == 0 && r.elastic_energy > 0.0)
        .map(|(r, _)| r.kinetic_energy / r.elastic_energy)
        .collect();
    let kinetic_to_elastic =
        (!intact.is_empty()).then(|| intact.iter().sum::<f64>() / intact.len() as f64);
    let quasi_static = kinetic_to_elastic.map(|k| k <= QUASI_STATIC_BOUND);
    if quasi_static == Some(false) {
        notes.push(format!(
            "not quasi-static: kinetic energy {:.3e} of the elastic energy (bound {QUASI_STATIC_BOUND}): lower the strain rate",
            kinetic_to_elastic.unwrap_or(f64::NAN)
        ));
    }
    CellReadings {
        modulus_name: modulus_name(test),
        modulus: fit.map(|m| m.modulus),
        poisson_ratio,
        bulk_modulus,
        first_broken_bond,
        peak_before_drop,
        largest_stress,
        control_error,
        rows_at_cap,
        control_held,
        kinetic_to_elastic,
        quasi_static,
        notes,
    }
}

/// y at x on the polyline (x increasing; clamped at the ends).
fn interpolate(x: &[f64], y: &[f64], at: f64) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    let k = x.partition_point(|&v| v < at);
    if k == 0 {
        return y[0];
    }
    if k >= x.len() {
        return y[x.len() - 1];
    }
    let t = (at - x[k - 1]) / (x[k] - x[k - 1]);
    y[k - 1] + t * (y[k] - y[k - 1])
}
