//! Parameter sweeps: many packings and compressions from one TOML file,
//! run in parallel, resumable, one directory per case, and the report that
//! turns them into the paper's scaling laws.
//!
//! config (a sweep file, [`config`]) -> cases (hashed) -> [`runner`] (packing
//! cache, compression, [`record`]) -> [`store`] (the directory) ->
//! `shsdem report`.
//!
//! Scale-out: every case can run alone (`shsdem sweep FILE --out DIR --case
//! K`), which is what the Slurm job array of [`slurm`] does; the store needs
//! nothing but a shared file system, and any number of processes may share
//! it (see [`store`]).

pub mod config;
pub mod record;
pub mod runner;
pub mod slurm;
pub mod store;

pub use config::{Case, SweepConfig};
pub use record::{CaseRecord, Measured};
pub use runner::{
    Busy, CHECKPOINT_WALL, Progress, Quiet, RESUME_EVERY_STRAIN, RunSettings, SweepOutcome, cost,
    run, run_among,
};
pub use store::{CaseState, Store};

use crate::error::Result;
use serde::Serialize;
use std::path::Path;

/// `sweep.json`: the sweep as planned, so the report knows which case
/// directories belong to it (a changed file leaves old directories behind;
/// they are not read).
#[derive(Debug, Clone, Serialize)]
pub struct Manifest {
    pub program: String,
    /// The sweep file as given and its text.
    pub config_path: String,
    pub config_text: String,
    pub name: String,
    pub description: String,
    pub cases: Vec<ManifestCase>,
}

/// One case in the manifest.
#[derive(Debug, Clone, Serialize)]
pub struct ManifestCase {
    pub index: usize,
    pub dir: String,
    pub hash: String,
    pub label: String,
    pub group: String,
}

/// Write `DIR/sweep.json` for the cases of `cfg`.
pub fn write_manifest(
    store: &Store,
    config_path: &Path,
    config_text: &str,
    cfg: &SweepConfig,
    cases: &[Case],
) -> Result<()> {
    let m = Manifest {
        program: crate::io::program_version(),
        config_path: config_path.display().to_string(),
        config_text: config_text.to_string(),
        name: cfg.sweep.name.clone(),
        description: cfg.sweep.description.clone(),
        cases: cases
            .iter()
            .map(|c| ManifestCase {
                index: c.index,
                dir: c.dir_name(),
                hash: c.hash.clone(),
                label: c.label(),
                group: c.group.clone(),
            })
            .collect(),
    };
    crate::io::write_json(&store.root().join("sweep.json"), &m)
}
