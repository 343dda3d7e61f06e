//! The packing file: a sampled SHS configuration and how it was made.
//!
//! JSON with `format: "shs-packing"`, `version: 1`; lengths in metres.
//! Written through [`crate::io::write_json`], so the same seed gives the same bytes.

use super::monte_carlo::{Sample, SamplerConfig};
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
pub struct Generator {
    /// Program and version that wrote the file.
    pub program: String,
    /// Bond-state passes run.
    pub passes: u64,
    /// The sampler's own settings, verbatim.
    pub settings: serde_json::Value,
    /// Warnings about the state point (PY lines, true two-phase region).
    pub warnings: Vec<String>,
}

/// A monodisperse sphere packing in a periodic box.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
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
    /// Wrap a sample with its metadata.
    pub fn from_sample(cfg: &SamplerConfig, sample: &Sample) -> Result<Self> {
        let state = py::check_state_point(cfg.phi, cfg.tau)?;
        Ok(Self {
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
                warnings: state.warnings,
            },
        })
    }

    /// Centres as vectors.
    pub fn centres(&self) -> Vec<Vector3<f64>> {
        self.positions
            .iter()
            .map(|p| Vector3::new(p[0], p[1], p[2]))
            .collect()
    }

    /// Write atomically as JSON.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::io::write_json(path, self)
    }

    /// Read and check a packing file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let fmt = |reason: String| Error::Format {
            path: path.to_path_buf(),
            reason,
        };
        let value: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| fmt(format!("not JSON: {e}")))?;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            other => {
                return Err(fmt(format!(
                    "not a packing file: `format` is {other:?}, expected \"{FORMAT}\""
                )));
            }
        }
        let p: Packing =
            serde_json::from_value(value).map_err(|e| fmt(format!("malformed packing: {e}")))?;
        if p.version != VERSION {
            return Err(fmt(format!(
                "packing version {} is not supported (this program reads {VERSION})",
                p.version
            )));
        }
        if p.positions.len() != p.n {
            return Err(fmt(format!(
                "`n` = {} but {} positions",
                p.n,
                p.positions.len()
            )));
        }
        if let Some(c) = p.contacts.iter().find(|c| c[0] >= p.n || c[1] >= p.n) {
            return Err(fmt(format!(
                "contact {c:?} names a sphere beyond n = {}",
                p.n
            )));
        }
        let positive = |x: f64| x > 0.0;
        if !positive(p.radius) || !p.box_lengths.iter().all(|&l| positive(l)) {
            return Err(fmt("radius and box sides must be positive".into()));
        }
        Ok(p)
    }
}
