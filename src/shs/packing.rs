//! The packing file: a sampled SHS configuration and how it was made.
//!
//! JSON with `format: "shs-packing"`, `version: 1`; lengths in metres.
//! Written through [`crate::io::write_json`], so the same seed gives the same bytes.
//! Read with [`Packing::load`], which refuses unknown keys and checks every
//! rule of [`super::packing_rules`] before anything else runs.

use super::monte_carlo::{Sample, SamplerConfig};
pub use super::packing_rules::PackingDefect;
use super::py;
use crate::error::{Error, Result};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Format tag of a packing file.
pub const FORMAT: &str = "shs-packing";
/// Current format version.
pub const VERSION: u32 = 1;

/// How the packing was generated (the protocol matters in the two-phase region).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Generator {
    /// Program and version that wrote the file.
    pub program: String,
    /// Bond-state passes run.
    pub passes: u64,
    /// The sampler's own settings, verbatim.
    pub settings: serde_json::Value,
    /// Warnings about the state point (PY lines, true two-phase region) and
    /// the run (no move accepted, `z_c` not equilibrated).
    pub warnings: Vec<String>,
}

/// A monodisperse sphere packing in a periodic box.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Packing {
    pub format: String,
    pub version: u32,
    pub n: usize,
    pub phi: f64,
    pub tau: f64,
    pub seed: u64,
    /// Box sides `[Lx, Ly, Lz]` (m); periodic in all three directions.
    #[serde(rename = "box")]
    pub box_lengths: [f64; 3],
    /// Sphere radius (m).
    pub radius: f64,
    /// Centres (m).
    pub positions: Vec<[f64; 3]>,
    /// Exact contacts (SHS bonds), `i < j`.
    pub contacts: Vec<[usize; 2]>,
    /// Mean contacts per sphere, `2 * contacts / n`.
    pub z_c: f64,
    /// PY prediction at `(phi, tau)`; null where PY has no solution.
    pub z_py: Option<f64>,
    pub generator: Generator,
}

impl Packing {
    /// Wrap a sample with its metadata; refuses a sample that breaks a rule
    /// of the format (which would be a sampler bug, or a box side at which
    /// the arithmetic failed) rather than write it.
    pub fn from_sample(cfg: &SamplerConfig, sample: &Sample) -> Result<Self> {
        let state = py::check_state_point(cfg.phi, cfg.tau)?;
        let mut warnings = state.warnings;
        warnings.extend(sample.warnings.iter().cloned());
        let p = Self {
            format: FORMAT.into(),
            version: VERSION,
            n: cfg.n,
            phi: cfg.phi,
            tau: cfg.tau,
            seed: cfg.seed,
            box_lengths: [cfg.box_side; 3],
            radius: sample.diameter / 2.0,
            positions: sample.positions.iter().map(|p| [p.x, p.y, p.z]).collect(),
            contacts: sample.contacts.clone(),
            z_c: 2.0 * sample.contacts.len() as f64 / cfg.n as f64,
            z_py: state.z_py,
            generator: Generator {
                program: crate::io::program_version(),
                passes: cfg.passes,
                settings: sample.settings.clone(),
                warnings,
            },
        };
        p.validate().map_err(|defect| Error::InvalidPacking {
            origin: "the sampled packing".into(),
            defect: Box::new(defect),
        })?;
        Ok(p)
    }

    /// Centres as vectors.
    pub fn centres(&self) -> Vec<Vector3<f64>> {
        self.positions
            .iter()
            .map(|p| Vector3::new(p[0], p[1], p[2]))
            .collect()
    }

    /// Check every rule of the format (see [`super::packing_rules`]); the
    /// defect names the key, sphere, pair or contact and the rule.
    pub fn validate(&self) -> std::result::Result<(), PackingDefect> {
        super::packing_rules::check(self)
    }

    /// Write atomically as JSON.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::io::write_json(path, self)
    }

    /// Read a packing file and check it in full ([`Packing::from_json`]).
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_json(&text, path)
    }

    /// Parse packing JSON and check every rule; `path` names the file in
    /// errors. Malformed content is reported with its place in the file
    /// (`positions[3][1]`, `generator.passes`) and the line and column.
    pub fn from_json(text: &str, path: &Path) -> Result<Self> {
        let fmt = |reason: String| Error::Format {
            path: path.to_path_buf(),
            reason,
        };
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| fmt(format!("not JSON: {e}")))?;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            Some(other) => {
                return Err(fmt(format!(
                    "not a packing file: `format` is {other:?}, expected \"{FORMAT}\""
                )));
            }
            None => {
                return Err(fmt(format!(
                    "not a packing file: no string `format` (expected \"{FORMAT}\")"
                )));
            }
        }
        match value.get("version") {
            Some(v) if v.as_u64() == Some(u64::from(VERSION)) => {}
            Some(v @ serde_json::Value::Number(_)) => {
                return Err(fmt(format!(
                    "packing `version` {v} is not supported (this program reads version {VERSION})"
                )));
            }
            // `"1"`: said as "version "1" is not supported (this program reads 1)"
            Some(v) => {
                return Err(fmt(format!(
                    "packing `version` must be a number (this program reads `\"version\": \
                     {VERSION}`), not {}",
                    describe_json(v)
                )));
            }
            None => {
                return Err(fmt(format!(
                    "packing has no `version` (this program reads `\"version\": {VERSION}`)"
                )));
            }
        }
        // from the text, not the value: duplicate keys are refused, and
        // errors carry line and column
        let de = &mut serde_json::Deserializer::from_str(text);
        let p: Packing = serde_path_to_error::deserialize(de).map_err(|e| {
            let at = e.path().to_string();
            let place = if at == "." {
                "the top level".into()
            } else {
                format!("`{at}`")
            };
            fmt(format!("malformed packing at {place}: {}", e.inner()))
        })?;
        p.validate().map_err(|defect| Error::InvalidPacking {
            origin: path.display().to_string(),
            defect: Box::new(defect),
        })?;
        Ok(p)
    }
}

/// A JSON value named for a message: `the string "1"`, `null`, ...
fn describe_json(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(t) => format!("the string {t:?}"),
        serde_json::Value::Null => "null".into(),
        serde_json::Value::Bool(b) => format!("the boolean {b}"),
        serde_json::Value::Array(_) => "an array".into(),
        serde_json::Value::Object(_) => "an object".into(),
        serde_json::Value::Number(n) => format!("the number {n}"),
    }
}
