//! Bond-state Monte Carlo sampler of Baxter's SHS ensemble (STUB: API only,
//! the implementation lands with the sampler work).

use crate::error::{Error, Result};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// What to sample and how. Lengths in metres.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SamplerConfig {
    /// Number of spheres, 2..=65536.
    pub n: usize,
    /// Volume fraction `N pi d^3 / (6 L^3)`, in (0, 0.5].
    pub phi: f64,
    /// Baxter stickiness, > 0.
    pub tau: f64,
    /// Seed of every random choice.
    pub seed: u64,
    /// Bond-state passes (one pass = one trial move per particle).
    pub passes: u64,
    /// Side of the cubic periodic box (m).
    pub box_side: f64,
}

impl Default for SamplerConfig {
    fn default() -> Self {
        Self {
            n: 2048,
            phi: 0.3,
            tau: 0.13,
            seed: 1,
            passes: 2000,
            box_side: 1.0,
        }
    }
}

impl SamplerConfig {
    /// Sphere diameter from `n`, `phi` and the box side.
    pub fn diameter(&self) -> f64 {
        (6.0 * self.phi * self.box_side.powi(3) / (std::f64::consts::PI * self.n as f64)).cbrt()
    }

    /// Refuse what the sampler cannot do, naming the parameter and its range.
    pub fn validate(&self) -> Result<()> {
        if !(2..=65536).contains(&self.n) {
            return Err(Error::invalid("n", self.n, "[2, 65536]"));
        }
        if !(self.phi > 0.0 && self.phi <= 0.5) {
            return Err(Error::invalid("phi", self.phi, "(0, 0.5]"));
        }
        if !(self.tau > 0.0 && self.tau.is_finite()) {
            return Err(Error::invalid("tau", self.tau, "(0, inf)"));
        }
        if !(self.box_side > 0.0 && self.box_side.is_finite()) {
            return Err(Error::invalid("box_side", self.box_side, "(0, inf) m"));
        }
        Ok(())
    }
}

/// Diagnostics of one pass, written to the CSV beside the packing.
#[derive(Debug, Clone, Serialize)]
pub struct PassDiagnostics {
    pub pass: u64,
    /// Mean number of exact contacts per sphere after the pass.
    pub z_c: f64,
    /// Accepted / attempted bond-state moves in the pass.
    pub acceptance: f64,
}

/// A sampled configuration.
#[derive(Debug, Clone)]
pub struct Sample {
    /// Centres in `[0, L)^3` (m).
    pub positions: Vec<Vector3<f64>>,
    /// Diameter (m).
    pub diameter: f64,
    /// Exact contacts `i < j` with `| |r_ij| - d | < 1e-9 d`, sorted.
    pub contacts: Vec<[usize; 2]>,
    /// One row per pass.
    pub diagnostics: Vec<PassDiagnostics>,
    /// The settings the sampler actually used (serialised into the packing).
    pub settings: serde_json::Value,
}

/// Run the sampler. `on_pass` is called after every pass (progress output).
pub fn sample(cfg: &SamplerConfig, _on_pass: impl FnMut(&PassDiagnostics)) -> Result<Sample> {
    cfg.validate()?;
    Err(Error::Other(
        "the SHS sampler is not implemented yet".into(),
    ))
}
