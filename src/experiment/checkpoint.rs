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
//!
//! `checksum` (format 2) is the FNV-1a 64 of the file's content without
//! it ([`content_checksum`]). Resume takes the packing and parameters from
//! the checkpoint, and the solver state carries values derived from them
//! (bond stiffnesses, the time step), so an edited parameter would be
//! recorded in summary.json without being used: an edited or damaged file
//! is refused instead. A format-1 file (no checksum) is refused too, since
//! it cannot be told from an edited one; a checkpoint is a file to continue
//! one interrupted run, and the run that wrote it can be repeated. The
//! embedded packing is checked by every rule of the packing format.

use super::compression::LoopState;
use super::params::ExperimentParams;
use crate::error::{Error, Result};
use crate::shs::Packing;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What the file says it is.
pub const CHECKPOINT_KIND: &str = "shsdem compression checkpoint";
/// Format version; a file of another version is refused (2: `checksum`).
pub const CHECKPOINT_FORMAT: u32 = 2;

/// `<out>.checkpoint.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompressionCheckpoint {
    pub kind: String,
    pub format: u32,
    /// [`content_checksum`] of the file; filled in by [`Self::save`].
    #[serde(default)]
    pub checksum: String,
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
            let why = if format == 1 {
                " (format 1 carries no checksum, so an edited file cannot be told from the \
                 one the run wrote); run the compression again to continue it"
            } else {
                ""
            };
            return Err(Error::Format {
                path: path.to_path_buf(),
                reason: format!(
                    "checkpoint format {format}; this program reads format {CHECKPOINT_FORMAT}{why}"
                ),
            });
        }
        let stated = v.get("checksum").and_then(|c| c.as_str()).unwrap_or("");
        let actual = content_checksum(&v);
        if stated != actual {
            return Err(Error::Format {
                path: path.to_path_buf(),
                reason: format!(
                    "the checkpoint was edited or damaged: its `checksum` is {stated:?}, its \
                     content's is {actual:?}. Resume takes the packing and the parameters from \
                     the checkpoint, and its solver state was computed from them, so a changed \
                     value cannot be applied; start a new run with the new parameters instead"
                ),
            });
        }
        let cp: Self = serde_path_to_error::deserialize(v).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            reason: format!("at {}: {}", e.path(), e.inner()),
        })?;
        cp.packing
            .validate()
            .map_err(|defect| Error::InvalidPacking {
                origin: format!("{} (its `packing`)", path.display()),
                defect: Box::new(defect),
            })?;
        cp.params.validate()?;
        Ok(cp)
    }

    /// Write atomically, with the [`content_checksum`].
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut v = serde_json::to_value(self).map_err(|e| Error::Other(e.to_string()))?;
        let sum = content_checksum(&v);
        v["checksum"] = serde_json::Value::String(sum);
        crate::io::write_json(path, &v)
    }
}

/// The checksum of a checkpoint's content: FNV-1a 64 (as hex, prefixed
/// `fnv1a64:`) of the compact JSON of `v` without its `checksum` key.
/// Floats are written in their shortest round-trip form and read back
/// exactly, so the value read from the file gives the value written.
pub fn content_checksum(v: &serde_json::Value) -> String {
    let text = match v {
        serde_json::Value::Object(map) => {
            let mut rest = map.clone();
            rest.remove("checksum");
            serde_json::Value::Object(rest).to_string()
        }
        other => other.to_string(),
    };
    format!(
        "fnv1a64:{:016x}",
        crate::sweep::config::fnv1a(text.as_bytes())
    )
}
