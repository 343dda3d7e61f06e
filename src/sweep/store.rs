//! The sweep's directory: what is done, what is not, and writing a case so
//! that a kill never leaves a half case under its final name — with many
//! processes at once, on one host or on many sharing the file system (the
//! tasks of a Slurm array, two `sweep` commands, a `--dry-run` beside a run).
//!
//! ```text
//! DIR/sweep.json                   manifest: the config, its cases (index, dir, hash)
//! DIR/packings/KEY.json            packings, shared by the cases that need them
//! DIR/packings/KEY.sum             the packing file's content hash, as this store wrote it
//! DIR/cases/DIRNAME/               one case: case.json, record.json, curve.csv, ...
//! DIR/cases/.claim-DIRNAME         the process running that case (exclusive)
//! DIR/cases/.staging-DIRNAME~TAG   a case being written by process TAG (PID@HOST)
//! DIR/cases/.resume-DIRNAME.json   the checkpoint of a case interrupted mid-run
//! ```
//!
//! A case is complete when `cases/DIRNAME/record.json` holds its hash (and,
//! for a measured case, its `curve.csv` is there). A process runs a case
//! only while it holds the case's claim ([`crate::ownership::Claim`]), so
//! two processes never run the same case; it writes the case into a staging
//! directory of its own and renames it into place as a whole after its
//! record. A failed case is recorded the same way with its error (and
//! tried again at the next start). What killed processes left — staging,
//! claims, temporary packing files — is removed only once its owner is
//! provably gone (same host, PID not running) or it is older than
//! [`crate::ownership::STALE_AFTER`].

use super::config::{Case, fnv1a};
use super::record::{CaseId, CaseRecord};
use crate::error::{Error, Result};
use crate::ownership::{self, Claim, Holder, Owner, STALE_AFTER};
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
    /// Not run (or run with other inputs: a different hash; or its curve
    /// is gone).
    Todo,
    /// Complete; the record.
    Done(Box<CaseRecord>),
    /// Recorded as failed (retried by a new run).
    Failed(String),
}

const STAGING: &str = ".staging-";
const OLD: &str = ".old-";
const CLAIM: &str = ".claim-";

/// The owner of a staging or old directory named `PREFIX DIRNAME~TAG`
/// (names written before hosts were recorded, `PREFIX DIRNAME-PID`, are a
/// process of this host), and the case directory name.
fn owned_name<'a>(name: &'a str, prefix: &str) -> Option<(&'a str, Owner)> {
    let rest = name.strip_prefix(prefix)?;
    match rest.rsplit_once('~') {
        Some((dir, tag)) => Some((dir, Owner::from_tag(tag)?)),
        None => {
            let (dir, pid) = rest.rsplit_once('-')?;
            Some((dir, Owner::from_tag(pid)?))
        }
    }
}

impl Store {
    /// Open (create) the directory and remove what processes that are gone
    /// left behind (never what a running process is writing).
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
        s.clean_abandoned()?;
        Ok(s)
    }

    /// Open an existing directory to read only (`--dry-run`, the report):
    /// nothing is created or removed.
    pub fn open_read(root: &Path) -> Result<Self> {
        let cases = root.join("cases");
        if !cases.is_dir() {
            return Err(Error::Other(format!(
                "{} is not a sweep directory (no cases/ in it)",
                root.display()
            )));
        }
        Ok(Store {
            root: root.to_path_buf(),
        })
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

    /// The claim file of a case.
    fn claim_path(&self, c: &Case) -> PathBuf {
        self.root
            .join("cases")
            .join(format!("{CLAIM}{}", c.dir_name()))
    }

    /// Where a case interrupted mid-run keeps its checkpoint until it ends.
    pub fn resume_path(&self, c: &Case) -> PathBuf {
        self.root
            .join("cases")
            .join(format!(".resume-{}.json", c.dir_name()))
    }

    /// Claim case `c` for this process, or say who runs it.
    pub fn claim(&self, c: &Case) -> Result<std::result::Result<Claim, Holder>> {
        Claim::take(&self.claim_path(c))
    }

    /// Who runs case `c` now, if another live process claims it (reads
    /// only).
    pub fn running_elsewhere(&self, c: &Case) -> Option<Holder> {
        Claim::holder(&self.claim_path(c)).filter(|h| h.owner != Some(Owner::current()))
    }

    /// Remove staging and old directories of processes that are gone, or
    /// of processes on other hosts that hold no claim on their case and
    /// have not written for [`STALE_AFTER`]; temporary files (of packings
    /// and checkpoints) older than that (they are written in seconds).
    fn clean_abandoned(&self) -> Result<()> {
        let cases = self.root.join("cases");
        let rd = std::fs::read_dir(&cases).map_err(|e| Error::io(&cases, e))?;
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let Some((dir, owner)) = owned_name(&name, STAGING).or_else(|| owned_name(&name, OLD))
            else {
                // a checkpoint's temporary file, written in seconds
                let old = ownership::age(&e.path()).is_some_and(|a| a > STALE_AFTER);
                if name.starts_with('.') && name.contains(".tmp") && old {
                    let _ = std::fs::remove_file(e.path());
                }
                continue;
            };
            let abandoned = owner.is_gone()
                || (!owner.is_local()
                    && !self.claimed_by(dir, &owner)
                    && ownership::age(&e.path()).is_some_and(|a| a > STALE_AFTER));
            if abandoned {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
        let packs = self.root.join("packings");
        if let Ok(rd) = std::fs::read_dir(&packs) {
            for e in rd.flatten() {
                let old = ownership::age(&e.path()).is_some_and(|a| a > STALE_AFTER);
                if e.file_name().to_string_lossy().contains(".tmp") && old {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        Ok(())
    }

    /// Whether the claim of case directory `dir` names `owner`.
    fn claimed_by(&self, dir: &str, owner: &Owner) -> bool {
        let p = self.root.join("cases").join(format!("{CLAIM}{dir}"));
        ownership::claim_owner(&p).as_ref() == Some(owner)
    }

    /// A directory of case `c` under the name earlier versions gave it
    /// (`cINDEX-LABEL-HASH`, with the index it had then), whose record is
    /// of `c`'s group.
    fn legacy_dir(&self, c: &Case) -> Option<PathBuf> {
        let suffix = c.legacy_dir_suffix();
        let rd = std::fs::read_dir(self.root.join("cases")).ok()?;
        rd.flatten().map(|e| e.path()).find(|p| {
            let name = p.file_name().unwrap_or_default().to_string_lossy();
            let indexed = name.len() > 5
                && name.starts_with('c')
                && name[1..5].bytes().all(|b| b.is_ascii_digit());
            indexed
                && name[5..] == *suffix
                && std::fs::read_to_string(p.join("record.json"))
                    .ok()
                    .and_then(|t| serde_json::from_str::<CaseRecord>(&t).ok())
                    .is_some_and(|r| r.case.hash == c.hash && r.case.group == c.group)
        })
    }

    /// Take over what earlier runs left under other names or positions:
    /// the directories of `cases` that earlier versions named by index move
    /// to their names now ([`Case::dir_name`]), and every finished case's
    /// record is brought to the case's index now (a group added before it
    /// moves it): a finished case is kept, not rerun. Returns how many
    /// directories moved.
    pub fn adopt(&self, cases: &[Case]) -> Result<usize> {
        let mut moved = 0;
        for c in cases {
            let dst = self.case_dir(c);
            if !dst.exists()
                && let Some(src) = self.legacy_dir(c)
            {
                match std::fs::rename(&src, &dst) {
                    Ok(()) => moved += 1,
                    // another process moved it first
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    Err(e) => return Err(Error::io(&src, e)),
                }
            }
            let rec = dst.join("record.json");
            let Ok(text) = std::fs::read_to_string(&rec) else {
                continue;
            };
            if let Ok(mut r) = serde_json::from_str::<CaseRecord>(&text) {
                let id = CaseId::from(c);
                if r.case.hash == c.hash && r.case != id {
                    r.case = id;
                    crate::io::write_json(&rec, &r)?;
                }
            }
        }
        Ok(moved)
    }

    /// Where case `c` stands (a directory under its earlier, indexed name
    /// counts: see [`Store::adopt`]).
    pub fn state(&self, c: &Case) -> CaseState {
        let mut dir = self.case_dir(c);
        if !dir.exists()
            && let Some(legacy) = self.legacy_dir(c)
        {
            dir = legacy;
        }
        let Ok(text) = std::fs::read_to_string(dir.join("record.json")) else {
            return CaseState::Todo;
        };
        match serde_json::from_str::<CaseRecord>(&text) {
            Ok(r) if r.case.hash == c.hash => match &r.error {
                Some(e) => CaseState::Failed(e.clone()),
                // a measured case whose curve is gone is not complete
                None if r.measured.is_some() && !dir.join("curve.csv").is_file() => CaseState::Todo,
                None => CaseState::Done(Box::new(r)),
            },
            _ => CaseState::Todo,
        }
    }

    /// A fresh staging directory for case `c`, named for this process.
    pub fn staging(&self, c: &Case) -> Result<PathBuf> {
        let d = self.root.join("cases").join(format!(
            "{STAGING}{}~{}",
            c.dir_name(),
            Owner::current().tag()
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
                "{OLD}{}~{}",
                c.dir_name(),
                Owner::current().tag()
            ));
            std::fs::rename(&dst, &old).map_err(|e| Error::io(&dst, e))?;
            let _ = std::fs::remove_dir_all(&old);
        }
        std::fs::rename(staging, &dst).map_err(|e| Error::io(&dst, e))
    }

    /// Complete `dup` (a case with the same hash as the complete `done`) by
    /// copying `done`'s files under `dup`'s name, with `dup`'s own record:
    /// identical cases of different groups run once. Returns false (and
    /// copies nothing) when another process holds `dup`'s claim.
    pub fn copy_case(&self, done: &Case, dup: &Case, record: &CaseRecord) -> Result<bool> {
        self.copy_dir_as(&self.case_dir(done), dup, record)
    }

    /// Complete `dup` from the files of a complete case directory `src`
    /// (of this sweep or another), with `dup`'s case.json and `record`,
    /// under `dup`'s claim (false: another process holds it).
    fn copy_dir_as(&self, src: &Path, dup: &Case, record: &CaseRecord) -> Result<bool> {
        let Ok(claim) = self.claim(dup)? else {
            return Ok(false);
        };
        if matches!(self.state(dup), CaseState::Done(_)) {
            return Ok(true);
        }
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
        self.commit(dup, &staging, record)?;
        drop(claim);
        Ok(true)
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
            if !self.copy_dir_as(src, c, &r)? {
                continue;
            }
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

    /// The packing of `c` if the store has it and it matches the case: its
    /// state point, N, seed and passes, and — where this store wrote it —
    /// the content hash it wrote beside it. A file that another replaced is
    /// an error naming it (it is not overwritten: it may be someone's).
    pub fn cached_packing(&self, c: &Case) -> Result<Option<Packing>> {
        let p = self.packing_path(c);
        let Ok(bytes) = std::fs::read(&p) else {
            return Ok(None);
        };
        if let Ok(sum) = std::fs::read_to_string(sum_path(&p)) {
            let now = content_sum(&bytes);
            if sum.trim() != now {
                return Err(Error::Other(format!(
                    "{}: the packing file was replaced (content hash {now}, this sweep wrote {}); \
                     remove it and {} to sample it again",
                    p.display(),
                    sum.trim(),
                    sum_path(&p).display()
                )));
            }
        }
        let Ok(pk) = Packing::from_json(&String::from_utf8_lossy(&bytes), &p) else {
            return Ok(None);
        };
        let same = pk.n == c.n
            && pk.phi == c.phi
            && pk.tau == c.tau
            && pk.seed == c.seed
            && pk.generator.passes == c.passes;
        Ok(same.then_some(pk))
    }

    /// Save a packing for `c` (atomically; two processes writing the same
    /// packing write the same bytes) and its content hash beside it.
    pub fn save_packing(&self, c: &Case, p: &Packing) -> Result<()> {
        let path = self.packing_path(c);
        p.save(&path)?;
        let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
        crate::io::write_atomic(&sum_path(&path), content_sum(&bytes).as_bytes())
    }
}

/// `KEY.sum` beside `KEY.json`.
fn sum_path(packing: &Path) -> PathBuf {
    packing.with_extension("sum")
}

/// The content hash of a file (FNV-1a, hex): tells a replaced file apart,
/// not a tampered one.
fn content_sum(bytes: &[u8]) -> String {
    format!("fnv1a64:{:016x}", fnv1a(bytes))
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
