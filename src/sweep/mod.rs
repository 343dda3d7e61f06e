//! Parameter sweeps: many packings and compressions from one TOML file,
//! run in parallel, resumable, one directory per case, and the report that
//! turns them into the paper's scaling laws.
//!
//! config (a sweep file, [`config`]) -> cases (hashed) -> [`runner`] (packing
//! cache, compression, [`record`]) -> [`store`] (the directory) ->
//! `shsdem report`.
//!
//! Scale-out: every case can run alone (`shsdem sweep FILE --out DIR --case
//! K`), which is what the Slurm job array of [`slurm_script`] does; the
//! store needs nothing but a shared file system.

pub mod config;
pub mod record;
pub mod runner;
pub mod store;

pub use config::{Case, SweepConfig};
pub use record::{CaseRecord, Measured};
pub use runner::{Progress, Quiet, SweepOutcome, cost, run, run_among};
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

/// A Slurm job-array script whose task K runs case K of the sweep alone:
/// `exe sweep CONFIG --out DIR --case $SLURM_ARRAY_TASK_ID`. Paths are
/// made absolute so the script runs from any directory.
pub fn slurm_script(exe: &Path, config: &Path, out: &Path, name: &str, cases: usize) -> String {
    let abs = |p: &Path| {
        std::path::absolute(p)
            .unwrap_or_else(|_| p.to_path_buf())
            .display()
            .to_string()
    };
    let job = if name.is_empty() {
        "shsdem-sweep"
    } else {
        name
    };
    let q = |s: String| format!("'{}'", s.replace('\'', r"'\''"));
    format!(
        "#!/bin/bash\n\
         # Slurm job array: one task per case of the sweep ({cases} cases).\n\
         # Submit with: sbatch {script}\n\
         # A finished case is never recomputed; rerun the array (or the\n\
         # failed indices) after a crash. Then: shsdem report {outdir}\n\
         #SBATCH --job-name={job}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --output={outdir}/slurm/%A_%a.out\n\
         set -euo pipefail\n\
         mkdir -p {outdir_q}/slurm\n\
         exec {exe} sweep {config} --out {outdir_q} --case \"$SLURM_ARRAY_TASK_ID\" --quiet\n",
        script = abs(&out.join("sweep.slurm")),
        outdir = abs(out),
        outdir_q = q(abs(out)),
        last = cases.saturating_sub(1),
        exe = q(abs(exe)),
        config = q(abs(config)),
    )
}
