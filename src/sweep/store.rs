//! The sweep's directory: what is done, what is not, and writing a case so
//! that a kill never leaves a half case under its final name.
//!
//! ```text
//! DIR/sweep.json              manifest: the config, its cases (index, dir, hash)
//! DIR/packings/KEY.json       packings, shared by the cases that need them
//! DIR/cases/DIRNAME/          one case: case.json, record.json, curve.csv, ...
//! DIR/cases/.staging-*        a case being written (removed at the next start)
//! ```
//!
//! A case is complete when `cases/DIRNAME/record.json` exists and holds
//! its hash. A case is written into a staging directory and renamed into
//! place as a whole after its record; a failed case is recorded the same
//! way with its error (and tried again at the next start).

use super::config::Case;
use super::record::{CaseId, CaseRecord};
use crate::error::{Error, Result};
use crate::shs::Packing;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The sweep directory.
#[derive(Debug, Clone)]
pub struct Store {
    root: PathBuf,
}

/// Where a case stands on disk.
#[derive(Debug, Clone, PartialEq)]
pub enum CaseState {
    /// Not run (or run with other inputs: a different hash).
    Todo,
    /// Complete; the record.
    Done(Box<CaseRecord>),
    /// Recorded as failed (retried by a new run).
    Failed(String),
}

impl Store {
    /// Open (create) the directory and remove staging left by a killed run.
    pub fn open(root: &Path) -> Result<Self> {
        for d in [
            root.to_path_buf(),
            root.join("cases"),
            root.join("packings"),
        ] {
            std::fs::create_dir_all(&d).map_err(|e| Error::io(&d, e))?;
        }
        let s = Store {
            root: root.to_path_buf(),
        };
        s.clean_staging()?;
        Ok(s)
    }

    /// The root directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The final directory of a case.
    pub fn case_dir(&self, c: &Case) -> PathBuf {
        self.root.join("cases").join(c.dir_name())
    }

    /// The packing file of a case.
    pub fn packing_path(&self, c: &Case) -> PathBuf {
        self.root
            .join("packings")
            .join(format!("{}.json", c.packing_key()))
    }

    fn clean_staging(&self) -> Result<()> {
        let cases = self.root.join("cases");
        let rd = std::fs::read_dir(&cases).map_err(|e| Error::io(&cases, e))?;
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with(".staging-") {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
        let packs = self.root.join("packings");
        if let Ok(rd) = std::fs::read_dir(&packs) {
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().contains(".tmp") {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        Ok(())
    }

    /// Where case `c` stands.
    pub fn state(&self, c: &Case) -> CaseState {
        let p = self.case_dir(c).join("record.json");
        let Ok(text) = std::fs::read_to_string(&p) else {
            return CaseState::Todo;
        };
        match serde_json::from_str::<CaseRecord>(&text) {
            Ok(r) if r.case.hash == c.hash => match &r.error {
                Some(e) => CaseState::Failed(e.clone()),
                None => CaseState::Done(Box::new(r)),
            },
            _ => CaseState::Todo,
        }
    }

    /// A fresh staging directory for case `c` (unique per process and case).
    pub fn staging(&self, c: &Case) -> Result<PathBuf> {
        let d = self.root.join("cases").join(format!(
            ".staging-{}-{}",
            c.dir_name(),
            std::process::id()
        ));
        if d.exists() {
            std::fs::remove_dir_all(&d).map_err(|e| Error::io(&d, e))?;
        }
        std::fs::create_dir_all(&d).map_err(|e| Error::io(&d, e))?;
        Ok(d)
    }

    /// Write the record into `staging` and move it into place as the case's
    /// directory (replacing an incomplete or failed one).
    pub fn commit(&self, c: &Case, staging: &Path, record: &CaseRecord) -> Result<()> {
        crate::io::write_json(&staging.join("record.json"), record)?;
        let dst = self.case_dir(c);
        if dst.exists() {
            // an earlier failed or stale attempt: out of the way first
            let old = self.root.join("cases").join(format!(
                ".staging-old-{}-{}",
                c.dir_name(),
                std::process::id()
            ));
            std::fs::rename(&dst, &old).map_err(|e| Error::io(&dst, e))?;
            let _ = std::fs::remove_dir_all(&old);
        }
        std::fs::rename(staging, &dst).map_err(|e| Error::io(&dst, e))
    }

    /// Complete `dup` (a case with the same hash as the complete `done`) by
    /// copying `done`'s files under `dup`'s name, with `dup`'s own record:
    /// identical cases of different groups run once.
    pub fn copy_case(&self, done: &Case, dup: &Case, record: &CaseRecord) -> Result<()> {
        self.copy_dir_as(&self.case_dir(done), dup, record)
    }

    /// Complete `dup` from the files of a complete case directory `src`
    /// (of this sweep or another), with `dup`'s case.json and `record`.
    fn copy_dir_as(&self, src: &Path, dup: &Case, record: &CaseRecord) -> Result<()> {
        let staging = self.staging(dup)?;
        let rd = std::fs::read_dir(src).map_err(|e| Error::io(src, e))?;
        for e in rd.flatten() {
            let name = e.file_name();
            if name == "record.json" || name == "case.json" || !e.path().is_file() {
                continue;
            }
            let dst = staging.join(&name);
            std::fs::copy(e.path(), &dst).map_err(|err| Error::io(&dst, err))?;
        }
        crate::io::write_json(&staging.join("case.json"), dup)?;
        self.commit(dup, &staging, record)
    }

    /// Complete the `cases` not done here whose twin is complete in the
    /// sweep directory `other` (another sweep's `--out`): the same hash, or
    /// the same state point, seed, N, passes and *resolved* parameters
    /// (a variant that spells out a default, `bond_radius_ratio = 0.5`, is
    /// the case that leaves it out; the hash, of the parameter table as
    /// written, tells them apart). The twin's files are copied under this
    /// sweep's case name with a record naming this sweep's case, and its
    /// packing too when this store lacks it. Returns how many cases were
    /// imported.
    pub fn import_from(&self, other: &Path, cases: &[Case]) -> Result<usize> {
        let dir = other.join("cases");
        let rd = std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))?;
        let mut by_hash: HashMap<String, (PathBuf, CaseRecord)> = HashMap::new();
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with('.') {
                continue;
            }
            let Ok(text) = std::fs::read_to_string(e.path().join("record.json")) else {
                continue;
            };
            let Ok(r) = serde_json::from_str::<CaseRecord>(&text) else {
                continue;
            };
            if r.error.is_none() && r.measured.is_some() {
                by_hash.entry(r.case.hash.clone()).or_insert((e.path(), r));
            }
        }
        // the other sweep's cases, as its manifest's file defines them
        let theirs = Store {
            root: other.to_path_buf(),
        };
        let mut by_key: HashMap<String, (PathBuf, CaseRecord)> = HashMap::new();
        for c in manifest_cases(other) {
            if let (Some(k), CaseState::Done(r)) = (resolved_key(&c), theirs.state(&c)) {
                by_key.entry(k).or_insert((theirs.case_dir(&c), *r));
            }
        }
        let mut imported = 0;
        for c in cases {
            if matches!(self.state(c), CaseState::Done(_)) {
                continue;
            }
            let twin = by_hash
                .get(&c.hash)
                .or_else(|| resolved_key(c).and_then(|k| by_key.get(&k)));
            let Some((src, r)) = twin else {
                continue;
            };
            let mut r = r.clone();
            r.case = CaseId::from(c);
            self.copy_dir_as(src, c, &r)?;
            let pk = other
                .join("packings")
                .join(format!("{}.json", c.packing_key()));
            let dst = self.packing_path(c);
            if pk.is_file() && !dst.exists() {
                std::fs::copy(&pk, &dst).map_err(|e| Error::io(&dst, e))?;
            }
            imported += 1;
        }
        Ok(imported)
    }

    /// The packing of `c` if the store has it and it matches the case.
    pub fn cached_packing(&self, c: &Case) -> Option<Packing> {
        let p = self.packing_path(c);
        if !p.exists() {
            return None;
        }
        let pk = Packing::load(&p).ok()?;
        let same = pk.n == c.n
            && pk.phi == c.phi
            && pk.tau == c.tau
            && pk.seed == c.seed
            && pk.generator.passes == c.passes;
        same.then_some(pk)
    }

    /// Save a packing for `c` (atomically; two processes writing the same
    /// packing write the same bytes).
    pub fn save_packing(&self, c: &Case, p: &Packing) -> Result<()> {
        p.save(&self.packing_path(c))
    }
}

/// What decides a case's result, resolved: state point, seed, N, passes
/// and the full validated parameters (defaults filled in; the thread count,
/// which changes no bit, left out).
pub(crate) fn resolved_key(c: &Case) -> Option<String> {
    let mut p = c.experiment_params().ok()?;
    p.solver.threads = 0;
    Some(format!(
        "{}|{}|{}|{}|{}|{}",
        c.phi,
        c.tau,
        c.seed,
        c.n,
        c.passes,
        serde_json::to_string(&p).ok()?
    ))
}

/// The cases of the sweep in `dir`, from the file text its sweep.json
/// keeps (none when it cannot be read or no longer parses).
fn manifest_cases(dir: &Path) -> Vec<Case> {
    let Ok(text) = std::fs::read_to_string(dir.join("sweep.json")) else {
        return Vec::new();
    };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Vec::new();
    };
    v.get("config_text")
        .and_then(|t| t.as_str())
        .and_then(|t| super::config::SweepConfig::from_toml_str(t).ok())
        .and_then(|cfg| cfg.cases().ok())
        .unwrap_or_default()
}
