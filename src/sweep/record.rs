//! `record.json` of a case: what the report needs from it, in one file.

use super::config::Case;
use crate::analysis::Readings;
use serde::{Deserialize, Serialize};

/// The case as run (its definition, as in the sweep file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseId {
    pub index: usize,
    pub group: String,
    pub variant: String,
    pub phi: f64,
    pub tau: f64,
    pub seed: u64,
    pub n: usize,
    pub passes: u64,
    pub seating: String,
    pub hash: String,
    pub dir: String,
}

impl From<&Case> for CaseId {
    fn from(c: &Case) -> Self {
        Self {
            index: c.index,
            group: c.group.clone(),
            variant: c.variant.clone(),
            phi: c.phi,
            tau: c.tau,
            seed: c.seed,
            n: c.n,
            passes: c.passes,
            seating: c.seating.clone(),
            hash: c.hash.clone(),
            dir: c.dir_name(),
        }
    }
}

impl CaseId {
    /// The readable label of the case, as [`Case::label`] gives it.
    pub fn label(&self) -> String {
        super::config::case_label(
            self.phi,
            self.tau,
            self.n,
            &self.seating,
            &self.variant,
            self.seed,
        )
    }
}

/// A peak as recorded (stress Pa, strain, volume fraction).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PeakRecord {
    pub stress: f64,
    pub strain: f64,
    pub phi: f64,
}

impl From<&crate::analysis::Peak> for PeakRecord {
    fn from(p: &crate::analysis::Peak) -> Self {
        Self {
            stress: p.stress,
            strain: p.strain,
            phi: p.phi,
        }
    }
}

/// Everything measured on a case, with every reading of the definitions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Measured {
    /// completed | interrupted | unstable.
    pub status: String,
    /// Why the run stopped early, if it did.
    pub reason: Option<String>,
    /// Spheres, radius (m), bonds created.
    pub radius: f64,
    pub bonds: usize,
    /// Initial height H0 (m) and cross-section (m^2).
    pub height: f64,
    pub area: f64,
    /// phi0 as the packing states it (N V / L^3).
    pub phi0_nominal: f64,
    /// phi0 from the platens: N V / (A H0) (equal to nominal for grip seating).
    pub phi0_wall: f64,
    /// z_c0 = 2 bonds / N (DEM bonds by the gap rule).
    pub z_c0: f64,
    /// The packing's SHS coordination number (exact contacts).
    pub z_c_shs: f64,
    /// The PY prediction at (phi, tau), if PY has one.
    pub z_py: Option<f64>,
    /// nu_c0 = z_c0 phi0_wall (the default abscissa).
    pub nu_c0: f64,
    /// nu_c0 = z_c0 phi0_nominal.
    pub nu_c0_nominal: f64,
    /// nu_c0 = z_c(SHS) phi0_nominal.
    pub nu_c0_shs: f64,
    /// Whether a bonded cluster spans the platens.
    pub spanning: bool,
    /// E_b (Pa) and sigma_t (Pa) of the case, for the normalized fits.
    pub bond_modulus: f64,
    pub tensile_strength: f64,
    /// E readings, Pa.
    pub e_tangent: Option<f64>,
    pub e_secant: Option<f64>,
    pub e_initial: Option<f64>,
    /// sigma_c readings.
    pub sigma_c_sustained: Option<PeakRecord>,
    pub sigma_c_first_drop: Option<PeakRecord>,
    pub first_failure: Option<PeakRecord>,
    pub lambda: Option<f64>,
    pub lambda_r2: Option<f64>,
    pub convexity: Option<f64>,
    pub elastic_regime: bool,
    pub collapse_before_densification: bool,
    pub notes: Vec<String>,
    /// The run's own verdicts (summary.json `analysis`): whether the
    /// kinetic energy stayed below the quasi-static bound, and its validity
    /// warnings (time step, quasi-static, E sign, spanning). None in
    /// records written before they were kept here: the report then reads
    /// them from the case's summary.json.
    #[serde(default)]
    pub quasi_static: Option<bool>,
    #[serde(default)]
    pub warnings: Option<Vec<String>>,
    /// Largest strain reached.
    pub strain_reached: f64,
    pub steps: u64,
    /// Time step, s.
    pub dt: f64,
    /// Wall time of the sampling (0 when the packing came from the cache)
    /// and of the compression, s.
    pub sampling_seconds: f64,
    pub compression_seconds: f64,
}

impl Measured {
    /// Fill the readings part.
    pub fn set_readings(&mut self, r: &Readings) {
        self.e_tangent = r.e_tangent;
        self.e_secant = r.e_secant;
        self.e_initial = r.e_initial;
        self.sigma_c_sustained = r.sigma_c_sustained.as_ref().map(Into::into);
        self.sigma_c_first_drop = r.sigma_c_first_drop.as_ref().map(Into::into);
        self.first_failure = r.first_failure.as_ref().map(Into::into);
        self.lambda = r.lambda;
        self.lambda_r2 = r.lambda_r2;
        self.convexity = r.convexity;
        self.elastic_regime = r.elastic_regime;
        self.collapse_before_densification = r.collapse_before_densification;
        self.notes = r.notes.clone();
    }
}

/// The version of record.json's layout, written as its `format` (first
/// key): 1 is the layout of this file. A file without `format` was written
/// before it was recorded, has the same layout and is read as 1; a file of
/// another format is refused by name.
pub const RECORD_FORMAT: u32 = 1;

/// `record.json` as written: [`CaseRecord`] with its `format` first.
#[derive(Serialize, Deserialize)]
struct RecordFile {
    #[serde(default = "record_format_before_it_was_recorded")]
    format: u32,
    program: String,
    case: CaseId,
    measured: Option<Measured>,
    error: Option<String>,
}

fn record_format_before_it_was_recorded() -> u32 {
    1
}

impl From<CaseRecord> for RecordFile {
    fn from(r: CaseRecord) -> Self {
        RecordFile {
            format: RECORD_FORMAT,
            program: r.program,
            case: r.case,
            measured: r.measured,
            error: r.error,
        }
    }
}

impl TryFrom<RecordFile> for CaseRecord {
    type Error = String;
    fn try_from(f: RecordFile) -> Result<Self, String> {
        if f.format != RECORD_FORMAT {
            return Err(format!(
                "record.json `format` {} is not supported (this program reads format {RECORD_FORMAT})",
                f.format
            ));
        }
        Ok(CaseRecord {
            program: f.program,
            case: f.case,
            measured: f.measured,
            error: f.error,
        })
    }
}

/// `record.json` (written with `format` = [`RECORD_FORMAT`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(into = "RecordFile", try_from = "RecordFile")]
pub struct CaseRecord {
    /// Program and version that made it.
    pub program: String,
    pub case: CaseId,
    /// The measurements (None when the case failed).
    pub measured: Option<Measured>,
    /// Why the case failed (it is tried again by the next run).
    pub error: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn failed() -> CaseRecord {
        CaseRecord {
            program: "shsdem test".into(),
            case: CaseId {
                index: 3,
                group: "g".into(),
                variant: "v".into(),
                phi: 0.3,
                tau: 0.13,
                seed: 1,
                n: 256,
                passes: 200,
                seating: "touch".into(),
                hash: "abc".into(),
                dir: "d".into(),
            },
            measured: None,
            error: Some("unstable".into()),
        }
    }

    /// record.json carries its format first; a file written before it was
    /// recorded still loads (as format 1); another format is refused.
    #[test]
    fn record_json_carries_its_format() {
        let r = failed();
        let text = serde_json::to_string(&r).unwrap();
        assert!(text.starts_with("{\"format\":1,\"program\""), "{text}");
        assert_eq!(serde_json::from_str::<CaseRecord>(&text).unwrap(), r);
        let mut old: serde_json::Value = serde_json::from_str(&text).unwrap();
        old.as_object_mut().unwrap().remove("format");
        assert_eq!(
            serde_json::from_value::<CaseRecord>(old.clone()).unwrap(),
            r
        );
        old["format"] = serde_json::json!(2);
        let e = serde_json::from_value::<CaseRecord>(old)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`format` 2") && e.contains("reads format 1"),
            "{e}"
        );
    }
}
