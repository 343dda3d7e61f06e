//! The compression checkpoint (`compress --checkpoint-every STRAIN`,
//! `compress --resume FILE`): one JSON file with everything a run needs to
//! continue bit for bit — the packing and parameters it was prepared from,
//! the loop's measurements so far ([`LoopState`]: rows, events, bond-stress
//! snapshots) and the solver's persistent state ([`crate::dem::SystemState`]:
//! positions, velocities, orientations, angular velocities, forces of the
//! last evaluation; every bond in evaluation order with its law state —
//! reference geometry and carried forces and moments — and broken flag;
//! the neighbour list with the contact shear histories; walls; the clock
//! and the energy account). Floats are written exactly (shortest
//! round-trip decimal, read back with `float_roundtrip`).
//!
//! The file is written atomically (temporary name, then rename) and
//! replaced at each checkpoint; a kill leaves the previous one whole.

use super::compression::LoopState;
use super::params::ExperimentParams;
use crate::error::{Error, Result};
use crate::shs::Packing;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What the file says it is.
pub const CHECKPOINT_KIND: &str = "shsdem compression checkpoint";
/// Format version; a file of another version is refused.
pub const CHECKPOINT_FORMAT: u32 = 1;

/// `<out>.checkpoint.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompressionCheckpoint {
    pub kind: String,
    pub format: u32,
    /// Program and version that wrote it.
    pub program: String,
    /// Where the packing was read from (as the summary records it).
    pub packing_source: String,
    pub packing: Packing,
    pub params: ExperimentParams,
    /// Strain and step of the last row (for people; the state is below).
    pub strain: f64,
    pub step: u64,
    pub loop_state: LoopState,
    /// The solver state, of the bond law `params.bond.law` names.
    pub system: serde_json::Value,
}

impl CompressionCheckpoint {
    /// Read and check a checkpoint file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let kind = v.get("kind").and_then(|k| k.as_str()).unwrap_or("");
        if kind != CHECKPOINT_KIND {
            return Err(Error::Format {
                path: path.to_path_buf(),
                reason: format!(
                    "not a compression checkpoint (kind {kind:?}, expected {CHECKPOINT_KIND:?})"
                ),
            });
        }
        let format = v.get("format").and_then(|f| f.as_u64()).unwrap_or(0);
        if format != u64::from(CHECKPOINT_FORMAT) {
            return Err(Error::Format {
                path: path.to_path_buf(),
                reason: format!(
                    "checkpoint format {format}; this program reads format {CHECKPOINT_FORMAT}"
                ),
            });
        }
        let cp: Self = serde_path_to_error::deserialize(v).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            reason: format!("at {}: {}", e.path(), e.inner()),
        })?;
        cp.params.validate()?;
        Ok(cp)
    }

    /// Write atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::io::write_json(path, self)
    }
}
