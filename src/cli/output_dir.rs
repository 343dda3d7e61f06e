//! The output directory of `compress` and `demo`: a run writes into a
//! fresh staging directory beside `--out` and replaces `--out` as a whole
//! when it ends (completed, interrupted or unstable), so a killed process
//! never leaves a mixture of two runs under `--out`.
//!
//! Names, for `--out DIR` in `PARENT`:
//!
//! ```text
//! PARENT/DIR                    the last run that ended
//! PARENT/.DIR.staging-PID       the run of process PID being written
//! PARENT/.DIR.old-PID           DIR moved aside while PID commits
//! ```
//!
//! The commit is two renames (DIR -> .DIR.old-PID, staging -> DIR) and a
//! removal of the old one; a process killed between the renames leaves no
//! DIR but `.DIR.old-PID`, which the next start moves back. Staging and old
//! directories of processes that no longer run are removed at the next
//! start.
//!
//! Only what the program wrote is replaced. Every run lists its files in
//! `DIR/.shsdem-files` ([`OWN_FILES`]); before the renames, whatever else
//! the user put into DIR (notes, a subfolder, the input packing) is moved
//! into the staging directory, listed in its `.shsdem-kept`, so that it
//! comes through the swap; a process killed meanwhile has it moved back at
//! the next start. An output that is, or holds, the working directory,
//! the home directory or `/` is refused.

use anyhow::{Context, bail};
use std::path::{Path, PathBuf};

/// The list of a run's own files (one name a line) inside its directory.
pub const OWN_FILES: &str = ".shsdem-files";
/// The list of the user's entries carried through a commit, in staging.
const KEPT: &str = ".shsdem-kept";

/// A run's staging directory and the `--out` it will replace.
pub struct Staged {
    out: PathBuf,
    staging: PathBuf,
    committed: bool,
}

impl Staged {
    /// Check `out` (a directory or nothing, not a link, a FIFO or a file,
    /// its parent writable), tidy what killed runs left beside it, and
    /// create a fresh staging directory.
    pub fn begin(out: &Path) -> anyhow::Result<Self> {
        let (parent, name) = split(out)?;
        check_target(out)?;
        refuse_enclosing(out)?;
        std::fs::create_dir_all(&parent)
            .with_context(|| format!("creating {}", parent.display()))?;
        recover(&parent, &name, out)?;
        let staging = parent.join(format!(".{name}.staging-{}", std::process::id()));
        if staging.exists() {
            std::fs::remove_dir_all(&staging)
                .with_context(|| format!("removing {}", staging.display()))?;
        }
        std::fs::create_dir(&staging).with_context(|| {
            format!(
                "cannot write the output beside {} (creating {})",
                out.display(),
                staging.display()
            )
        })?;
        Ok(Self {
            out: out.to_path_buf(),
            staging,
            committed: false,
        })
    }

    /// Where the run writes.
    pub fn dir(&self) -> &Path {
        &self.staging
    }

    /// Replace `--out` with the staging directory, carrying over what the
    /// user added to the earlier run's directory.
    pub fn commit(mut self) -> anyhow::Result<()> {
        let (parent, name) = split(&self.out)?;
        let old = parent.join(format!(".{name}.old-{}", std::process::id()));
        let had_old = self.out.exists();
        let own: Vec<String> = entries(&self.staging)?
            .into_iter()
            .filter(|n| n != KEPT)
            .collect();
        write_list(&self.staging.join(OWN_FILES), &own)?;
        if had_old {
            self.carry_user_entries(&own)?;
            std::fs::rename(&self.out, &old).with_context(|| {
                format!("moving {} aside to {}", self.out.display(), old.display())
            })?;
        }
        std::fs::rename(&self.staging, &self.out).with_context(|| {
            format!(
                "moving {} to {}",
                self.staging.display(),
                self.out.display()
            )
        })?;
        self.committed = true;
        let _ = std::fs::remove_file(self.out.join(KEPT));
        if had_old {
            std::fs::remove_dir_all(&old)
                .with_context(|| format!("removing the earlier run in {}", old.display()))?;
        }
        Ok(())
    }

    /// Move the entries of the earlier run's directory that it did not
    /// write into staging (listed in its `.shsdem-kept` first), so that
    /// the swap keeps them. A user's entry under the name of one of this
    /// run's files stays beside it as `NAME.earlier`.
    fn carry_user_entries(&self, own_now: &[String]) -> anyhow::Result<()> {
        let theirs = program_files(&self.out)?;
        let user: Vec<String> = entries(&self.out)?
            .into_iter()
            .filter(|n| !theirs.contains(n) && n != OWN_FILES && n != KEPT)
            .collect();
        if user.is_empty() {
            return Ok(());
        }
        let target = |n: &String| {
            if own_now.contains(n) {
                format!("{n}.earlier")
            } else {
                n.clone()
            }
        };
        let pairs: Vec<String> = user.iter().map(|n| format!("{n}\t{}", target(n))).collect();
        write_list(&self.staging.join(KEPT), &pairs)?;
        for n in &user {
            let (from, to) = (self.out.join(n), self.staging.join(target(n)));
            std::fs::rename(&from, &to)
                .with_context(|| format!("keeping {} through the replacement", from.display()))?;
        }
        Ok(())
    }
}

/// The entries the run in `dir` wrote: its `.shsdem-files`, or for a run of
/// an earlier version its summary's `files` and `summary.json` (and the
/// demo's `packing.json`).
fn program_files(dir: &Path) -> anyhow::Result<Vec<String>> {
    if let Ok(text) = std::fs::read_to_string(dir.join(OWN_FILES)) {
        return Ok(text.lines().map(String::from).collect());
    }
    let summary = dir.join("summary.json");
    let text = std::fs::read_to_string(&summary)
        .with_context(|| format!("reading {}", summary.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
    let mut names: Vec<String> = v["files"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|f| f.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    names.push("summary.json".into());
    if v["packing"]["source"].as_str() == Some("built-in (demo)") {
        names.push("packing.json".into());
    }
    Ok(names)
}

/// The names in `dir`.
fn entries(dir: &Path) -> anyhow::Result<Vec<String>> {
    let rd = std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))?;
    Ok(rd
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect())
}

fn write_list(path: &Path, lines: &[String]) -> anyhow::Result<()> {
    let mut text = lines.join("\n");
    text.push('\n');
    shsdem::io::write_atomic(path, text.as_bytes())?;
    Ok(())
}

/// Refuse an `--out` that is, or contains, the working directory, the home
/// directory or `/`: replacing it would take the user's place away.
fn refuse_enclosing(out: &Path) -> anyhow::Result<()> {
    let Ok(target) = out.canonicalize() else {
        return Ok(()); // not there yet: it contains nothing
    };
    let mut guarded: Vec<(PathBuf, &str)> = Vec::new();
    if let Ok(cwd) = std::env::current_dir().and_then(|d| d.canonicalize()) {
        guarded.push((cwd, "the working directory"));
    }
    if let Some(home) = std::env::var_os("HOME").and_then(|h| PathBuf::from(h).canonicalize().ok())
    {
        guarded.push((home, "the home directory"));
    }
    for (dir, what) in guarded {
        if dir.starts_with(&target) {
            let how = if dir == target { "is" } else { "contains" };
            bail!(
                "--out {} {how} {what} ({}): a run replaces its output directory; \
                 give a directory of its own, e.g. --out {}",
                out.display(),
                dir.display(),
                dir.join("run").display()
            );
        }
    }
    if target.parent().is_none() {
        bail!("--out {}: `/` cannot be an output directory", out.display());
    }
    Ok(())
}

impl Drop for Staged {
    /// A run that failed before it ended leaves `--out` as it was.
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

/// `out`'s parent directory (`.` for a bare name) and its file name.
fn split(out: &Path) -> anyhow::Result<(PathBuf, String)> {
    let name = match out.file_name() {
        Some(n) => n.to_string_lossy().into_owned(),
        None => bail!(
            "--out {}: name a directory (not `.`, `..` or a root)",
            out.display()
        ),
    };
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Ok((parent, name))
}

/// Refuse an `--out` that cannot be replaced as a directory (a symbolic
/// link, a FIFO or another non-directory, a read-only directory) or that
/// should not be (a non-empty directory without a `summary.json`).
fn check_target(out: &Path) -> anyhow::Result<()> {
    let meta = match std::fs::symlink_metadata(out) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e).with_context(|| format!("--out {}", out.display())),
    };
    let t = meta.file_type();
    if t.is_symlink() {
        bail!(
            "--out {} is a symbolic link: a run replaces its output directory as a whole; give the directory itself",
            out.display()
        );
    }
    if !t.is_dir() {
        bail!(
            "--out {} exists and is not a directory (a FIFO, a file or a device): choose a new or existing directory",
            out.display()
        );
    }
    if meta.permissions().readonly() {
        bail!("--out {} is a read-only directory", out.display());
    }
    // replaced as a whole: only an earlier run's output (or nothing)
    let empty = std::fs::read_dir(out)
        .with_context(|| format!("--out {}", out.display()))?
        .next()
        .is_none();
    if !empty && !out.join("summary.json").is_file() {
        bail!(
            "--out {} holds files but no summary.json: it is not the output of an earlier run, \
             and a run replaces its output directory as a whole; choose a new or empty directory",
            out.display()
        );
    }
    Ok(())
}

/// Whether process `pid` runs; this process's own PID does not count (a
/// name with it was left by an earlier process that had the same PID).
fn alive(pid: u32) -> bool {
    pid != std::process::id() && shsdem::ownership::alive(pid)
}

/// Undo what killed runs into `out` left in `parent`: an old run moved
/// aside with no new one in its place goes back; staging and old
/// directories of processes that no longer run are removed.
fn recover(parent: &Path, name: &str, out: &Path) -> anyhow::Result<()> {
    let staging_prefix = format!(".{name}.staging-");
    let old_prefix = format!(".{name}.old-");
    let entries =
        std::fs::read_dir(parent).with_context(|| format!("reading {}", parent.display()))?;
    let mut stale_staging = Vec::new();
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        let (is_old, pid) = if let Some(p) = file.strip_prefix(&old_prefix) {
            (true, p)
        } else if let Some(p) = file.strip_prefix(&staging_prefix) {
            (false, p)
        } else {
            continue;
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        if alive(pid) {
            continue;
        }
        let path = entry.path();
        if is_old && !out.exists() {
            std::fs::rename(&path, out)
                .with_context(|| format!("restoring {} to {}", path.display(), out.display()))?;
        } else if is_old {
            std::fs::remove_dir_all(&path)
                .with_context(|| format!("removing {}", path.display()))?;
        } else {
            stale_staging.push(path);
        }
    }
    // after the earlier run is back: what a killed commit was carrying
    for path in stale_staging {
        return_kept(&path, out)?;
        std::fs::remove_dir_all(&path).with_context(|| format!("removing {}", path.display()))?;
    }
    Ok(())
}

/// Move the user's entries that a killed commit had carried into its
/// staging directory back into `out`.
fn return_kept(staging: &Path, out: &Path) -> anyhow::Result<()> {
    let Ok(text) = std::fs::read_to_string(staging.join(KEPT)) else {
        return Ok(());
    };
    if !out.is_dir() {
        return Ok(());
    }
    for line in text.lines() {
        let Some((name, carried)) = line.split_once('\t') else {
            continue;
        };
        let (from, to) = (staging.join(carried), out.join(name));
        if from.exists() && !to.exists() {
            std::fs::rename(&from, &to)
                .with_context(|| format!("returning {} to {}", from.display(), to.display()))?;
        }
    }
    Ok(())
}
