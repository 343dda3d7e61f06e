//! The analysis of a compression curve and `summary.json`: E, sigma_c,
//! lambda with the rules that produced them, the specimen's descriptors,
//! the paper's fitted predictions at the same nu_c0, the run's cost, the
//! parameters, the packing's provenance and the program version.

use super::compression::{CompressionRun, CurveColumns, RunStatus};
use super::params::{ExperimentParams, Until};
use super::setup::SpecimenInfo;
use crate::analysis::{
    Consolidation, ConsolidationOptions, Modulus, ModulusOptions, Strength,
    compressive_strength_at_failure, elastic_modulus, plasticity_index,
};
use crate::io::program_version;
use crate::shs::Packing;
use serde::Serialize;

/// Paper's fit of the modulus (Eq. 6, N = 2048): E / E_b = a nu_c^b.
pub const PAPER_E_FIT: (f64, f64) = (1.92e-3, 4.91);
/// Paper's fit of the strength (Eq. 7): sigma_c / sigma_t = a nu_c^b.
pub const PAPER_SIGMA_C_FIT: (f64, f64) = (4.1e-3, 3.04);

/// E, sigma_c and lambda of one curve; each `None` with the reason why.
#[derive(Debug, Clone, Serialize)]
pub struct CurveAnalysis {
    /// Elastic modulus (mean slope while no bond has broken).
    pub modulus: Option<Modulus>,
    /// Compressive strength (peak before the first stress drop that comes
    /// with bond failures).
    pub strength: Option<Strength>,
    /// Plasticity index (Eq. 8 fit past sigma_c).
    pub consolidation: Option<Consolidation>,
    /// Mean kinetic over elastic energy on the rows of the intact window
    /// that carry at least a tenth of its last stress (None without such
    /// rows): the quasi-static check of E and sigma_c.
    pub kinetic_to_elastic: Option<f64>,
    /// `kinetic_to_elastic` at most [`QUASI_STATIC_BOUND`] and E positive.
    pub quasi_static: Option<bool>,
    /// lambda positive with the Eq. 8 fit's R^2 at least
    /// [`LAMBDA_R2_BOUND`] (None without a fit).
    pub lambda_fit_ok: Option<bool>,
    /// Why a quantity is missing or doubtful.
    pub notes: Vec<String>,
    /// The notes that say a number of this run is not the material's (time
    /// step above its limit, not quasi-static, a non-positive E, no spanning
    /// cluster: [`is_validity_warning`]); the others say why a reading is
    /// missing or how it was taken.
    pub warnings: Vec<String>,
}

/// How the notes that are validity warnings begin (each is written by
/// [`analyse`] with exactly this start).
const VALIDITY_NOTES: [&str; 4] = [
    "time step: dt factor",
    "no bonded cluster spans the platens",
    "E: not a modulus",
    "not quasi-static:",
];

/// Whether an analysis note says a number of the run is not the
/// material's (also used on notes stored before `warnings` existed).
pub fn is_validity_warning(note: &str) -> bool {
    VALIDITY_NOTES.iter().any(|p| note.starts_with(p))
}

fn validity_warnings(notes: &[String]) -> Vec<String> {
    notes
        .iter()
        .filter(|n| is_validity_warning(n))
        .cloned()
        .collect()
}

/// Bound on the kinetic over elastic energy in the intact window. Measured
/// on N = 256 at (0.3, 0.13), to strain 0.1: 1.4e-3 at the paper's 0.01
/// m/s, 1.3e-2 at 0.03 m/s (E within 0.2 % of 0.01's), 1.7 at 0.1 m/s (E
/// 8.6 % low), 2.6 at 0.3 m/s (E 55 % low); at 1 m/s E comes out negative.
pub const QUASI_STATIC_BOUND: f64 = 0.1;

/// Least R^2 of the Eq. 8 fit for lambda to count as a plasticity index.
/// Measured over the 22 fits of the paper sweep (validation/sweeps/paper.toml,
/// 0.01 m/s, to strain 0.5): R^2 from 0.85 to 0.996; the nonsense lambda of
/// a 1 m/s run (-0.80) had R^2 0.10.
pub const LAMBDA_R2_BOUND: f64 = 0.8;

/// Time-step factor above which a run is warned about: the explicit limit
/// is about 1.1 once compression makes new contacts (docs/compression.md),
/// and f = 1.6 was seen to complete without a stop with lambda off by 2x.
pub const DT_FACTOR_LIMIT: f64 = 1.0;

/// Whether an Eq. 8 fit is a plasticity index, and the note when not.
pub fn lambda_verdict(c: &Consolidation) -> (bool, Option<String>) {
    if c.lambda > 0.0 && c.r2 >= LAMBDA_R2_BOUND {
        return (true, None);
    }
    (
        false,
        Some(format!(
            "lambda: not a plasticity index: the Eq. 8 fit gives lambda = {:.3} with R^2 = {:.3} \
             (needs lambda > 0 and R^2 >= {LAMBDA_R2_BOUND}; R^2 0.85-0.996 at the paper's \
             protocol): the consolidation curve is not the paper's line (a fast or unstable run)",
            c.lambda, c.r2
        )),
    )
}

/// The quasi-static measure of [`CurveAnalysis::kinetic_to_elastic`].
fn kinetic_to_elastic(run: &CompressionRun, broken: &[usize]) -> Option<f64> {
    let first = *broken.first()?;
    let last = broken.iter().rposition(|&b| b == first)?;
    let floor = 0.1 * run.rows[last].stress;
    let ratios: Vec<f64> = run.rows[..=last]
        .iter()
        .filter(|r| floor > 0.0 && r.stress >= floor && r.elastic_energy > 0.0)
        .map(|r| r.kinetic_energy / r.elastic_energy)
        .collect();
    (!ratios.is_empty()).then(|| ratios.iter().sum::<f64>() / ratios.len() as f64)
}

/// Analyse a run's curve (see [`crate::analysis`] for the rules).
pub fn analyse(run: &CompressionRun, info: &SpecimenInfo, p: &ExperimentParams) -> CurveAnalysis {
    let mut notes = Vec::new();
    let mut out = CurveAnalysis {
        modulus: None,
        strength: None,
        consolidation: None,
        kinetic_to_elastic: None,
        quasi_static: None,
        lambda_fit_ok: None,
        notes: Vec::new(),
        warnings: Vec::new(),
    };
    if p.solver.dt.is_none() && p.solver.dt_factor > DT_FACTOR_LIMIT {
        notes.push(format!(
            "time step: dt factor {} is above {DT_FACTOR_LIMIT} (the explicit limit is about 1.1 \
             once compression makes new contacts): a run can complete with wrong numbers; use \
             0.6 (the paper's protocol) to 0.9 (--accuracy fast)",
            p.solver.dt_factor
        ));
    }
    if !info.spanning {
        notes.push(format!(
            "no bonded cluster spans the platens (largest cluster {:.1} % of the spheres): \
             the stress is carried by contacts of loose clusters only, so E, sigma_c and \
             lambda of a cohesive solid are undefined; choose tau below the percolation line \
             (shsdem py)",
            100.0 * info.largest_cluster_fraction
        ));
        out.warnings = validity_warnings(&notes);
        out.notes = notes;
        return out;
    }
    let CurveColumns {
        strain,
        stress,
        phi,
        broken,
    } = CurveColumns::of(&run.rows);
    match elastic_modulus(&strain, &stress, &broken, &ModulusOptions::default()) {
        Ok(m) => out.modulus = Some(m),
        Err(e) => notes.push(format!("E: {e}")),
    }
    out.kinetic_to_elastic = kinetic_to_elastic(run, &broken);
    let e_positive = out.modulus.as_ref().map(|m| m.modulus > 0.0);
    if e_positive == Some(false) {
        notes.push(format!(
            "E: not a modulus: the fitted slope is {:.4e} Pa (<= 0); the platen load is not \
             in equilibrium with the strain (lower the wall speed)",
            out.modulus.as_ref().map_or(0.0, |m| m.modulus)
        ));
    }
    if let Some(r) = out.kinetic_to_elastic {
        let ok = r <= QUASI_STATIC_BOUND && e_positive != Some(false);
        out.quasi_static = Some(ok);
        if r > QUASI_STATIC_BOUND {
            notes.push(format!(
                "not quasi-static: the kinetic energy is {r:.3e} of the elastic energy over the \
                 intact window (bound {QUASI_STATIC_BOUND}; ~1e-3 at the paper's 0.01 m/s): E and \
                 sigma_c are not the material's; lower the wall speed (now {} m/s)",
                p.compression.wall_speed
            ));
        }
    }
    let sopts = p.analysis.strength_options();
    match compressive_strength_at_failure(&strain, &stress, &broken, &sopts) {
        Ok(s) => {
            if !s.drop_found {
                notes.push(format!(
                    "sigma_c: no stress drop of {} % with bond failures, lasting {} of strain, \
                     before the end of the curve; the largest stress is reported (run to a \
                     larger strain)",
                    100.0 * p.analysis.drop_fraction,
                    p.analysis.drop_sustain_strain
                ));
            } else if p.compression.until == Until::Failure
                && run
                    .rows
                    .last()
                    .is_some_and(|r| r.strain < p.analysis.lambda_strain_max)
            {
                notes.push(format!(
                    "lambda: not measured: the run stopped once sigma_c was established \
                     (compression.until = \"failure\", --until failure) at strain {:.4}; \
                     Eq. 8 needs the consolidation curve to {} (--until strain-max)",
                    run.rows.last().map_or(0.0, |r| r.strain),
                    p.analysis.lambda_strain_max
                ));
            } else {
                let copts = ConsolidationOptions {
                    strain_max: p.analysis.lambda_strain_max,
                    ..Default::default()
                };
                match plasticity_index(&strain, &stress, &phi, s.sigma_c, s.index, &copts) {
                    Ok(c) => {
                        let (ok, note) = lambda_verdict(&c);
                        out.lambda_fit_ok = Some(ok);
                        notes.extend(note);
                        out.consolidation = Some(c);
                    }
                    Err(e) => notes.push(format!("lambda: {e}")),
                }
            }
            out.strength = Some(s);
        }
        Err(e) => notes.push(format!("sigma_c: {e}")),
    }
    out.warnings = validity_warnings(&notes);
    out.notes = notes;
    out
}

/// Provenance of the packing.
#[derive(Debug, Clone, Serialize)]
pub struct PackingInfo {
    /// File it was read from (or "built-in" for the demo).
    pub source: String,
    pub n: usize,
    pub phi: f64,
    pub tau: f64,
    pub seed: u64,
    pub z_c: f64,
    pub z_py: Option<f64>,
    /// Sampler program and passes.
    pub generator: String,
    pub passes: u64,
    pub warnings: Vec<String>,
}

impl PackingInfo {
    /// From a packing and where it came from.
    pub fn of(p: &Packing, source: &str) -> Self {
        Self {
            source: source.into(),
            n: p.n,
            phi: p.phi,
            tau: p.tau,
            seed: p.seed,
            z_c: p.z_c,
            z_py: p.z_py,
            generator: p.generator.program.clone(),
            passes: p.generator.passes,
            warnings: p.generator.warnings.clone(),
        }
    }
}

/// The paper's fitted E and sigma_c at this specimen's nu_c0 (Eqs. 6-7).
#[derive(Debug, Clone, Serialize)]
pub struct PaperPrediction {
    pub nu_c0: f64,
    /// 1.92e-3 E_b nu_c^4.91, Pa.
    #[serde(rename = "E")]
    pub e: f64,
    /// 4.1e-3 sigma_t nu_c^3.04, Pa.
    pub sigma_c: f64,
    /// The paper's lambda (~0.5, independent of the initial state).
    pub lambda: f64,
}

/// The version of summary.json's layout ([`Summary::format`]): 1 is the
/// layout of this file; a file without `format` was written before it was
/// recorded and has the same layout.
pub const SUMMARY_FORMAT: u32 = 1;

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// [`SUMMARY_FORMAT`].
    pub format: u32,
    pub program: String,
    /// completed | interrupted | unstable, with the reason.
    #[serde(flatten)]
    pub status: RunStatus,
    /// Elastic modulus, Pa (null when undefined; see `analysis.notes`).
    #[serde(rename = "E")]
    pub e: Option<f64>,
    /// Compressive strength, Pa.
    pub sigma_c: Option<f64>,
    /// Strain at sigma_c.
    pub strain_c: Option<f64>,
    /// Volume fraction at sigma_c.
    pub phi_c: Option<f64>,
    /// Plasticity index (Eq. 8).
    pub lambda: Option<f64>,
    pub lambda_r2: Option<f64>,
    /// Strain-axis intercept of the E line (> 0: a convex toe of that size).
    pub toe_strain: Option<f64>,
    pub z_c0: f64,
    pub phi0: f64,
    pub nu_c0: f64,
    /// Largest strain reached.
    pub strain_reached: f64,
    pub steps: u64,
    /// Time step, s.
    pub dt: f64,
    pub wall_seconds: f64,
    pub ns_per_particle_step: f64,
    /// Strain where the platen sped up for the consolidation
    /// (`compression.consolidation`); absent for a one-speed run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub consolidation_from_strain: Option<f64>,
    pub bonds_broken_tension: usize,
    pub bonds_broken_shear: usize,
    pub paper_prediction: PaperPrediction,
    /// What is known of E against the paper's fit (older files: absent).
    #[serde(default)]
    pub known_gap: super::known_gap::KnownGap,
    pub specimen: SpecimenInfo,
    pub analysis: CurveAnalysis,
    pub packing: PackingInfo,
    pub params: ExperimentParams,
    /// Files written beside this one.
    pub files: Vec<String>,
}

/// Assemble the summary.
pub fn summarize(
    run: &CompressionRun,
    info: &SpecimenInfo,
    analysis: CurveAnalysis,
    packing: PackingInfo,
    params: &ExperimentParams,
    files: Vec<String>,
) -> Summary {
    let beam = params.bond.beam();
    let last = run.rows.last();
    let e = analysis.modulus.as_ref().map(|m| m.modulus);
    let strength = analysis.strength.as_ref();
    let phi_c = strength.map(|s| run.rows[s.index].phi);
    Summary {
        format: SUMMARY_FORMAT,
        program: program_version(),
        status: run.status.clone(),
        e,
        sigma_c: strength.map(|s| s.sigma_c),
        strain_c: strength.map(|s| s.strain_c),
        phi_c,
        lambda: analysis.consolidation.as_ref().map(|c| c.lambda),
        lambda_r2: analysis.consolidation.as_ref().map(|c| c.r2),
        toe_strain: analysis.modulus.as_ref().map(|m| -m.intercept / m.modulus),
        z_c0: info.z_c0,
        phi0: info.phi0,
        nu_c0: info.nu_c0,
        strain_reached: last.map(|r| r.strain).unwrap_or(0.0),
        steps: run.steps,
        dt: run.dt,
        wall_seconds: run.wall_seconds,
        ns_per_particle_step: run.ns_per_particle_step(info.n),
        consolidation_from_strain: run.consolidation_from,
        bonds_broken_tension: last.map(|r| r.broken_tension).unwrap_or(0),
        bonds_broken_shear: last.map(|r| r.broken_shear).unwrap_or(0),
        paper_prediction: PaperPrediction {
            nu_c0: info.nu_c0,
            e: PAPER_E_FIT.0 * beam.modulus * info.nu_c0.powf(PAPER_E_FIT.1),
            sigma_c: PAPER_SIGMA_C_FIT.0
                * beam.tensile_strength
                * info.nu_c0.powf(PAPER_SIGMA_C_FIT.1),
            lambda: 0.5,
        },
        known_gap: super::known_gap::KnownGap::for_n(info.n),
        specimen: info.clone(),
        analysis,
        packing,
        params: params.clone(),
        files,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fit(lambda: f64, r2: f64) -> Consolidation {
        Consolidation {
            lambda,
            inv_phi_c: 2.0,
            phi_c_fit: 0.5,
            r2,
            n: 10,
            x: Vec::new(),
            y: Vec::new(),
        }
    }

    #[test]
    fn lambda_verdict_keeps_paper_protocol_fits_and_flags_nonsense() {
        // the worst fit of the paper sweep, and the nonsense of a 1 m/s run
        assert_eq!(lambda_verdict(&fit(0.977, 0.848)), (true, None));
        let (ok, note) = lambda_verdict(&fit(-0.80, 0.10));
        assert!(!ok);
        assert!(note.unwrap().contains("R^2 = 0.100"));
        // a good line with the wrong sign is not a plasticity index either
        assert!(!lambda_verdict(&fit(-0.3, 0.99)).0);
        assert!(!lambda_verdict(&fit(0.5, LAMBDA_R2_BOUND - 1e-9)).0);
    }
}
