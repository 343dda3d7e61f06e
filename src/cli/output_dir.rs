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

use anyhow::{Context, bail};
use std::path::{Path, PathBuf};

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

    /// Replace `--out` with the staging directory.
    pub fn commit(mut self) -> anyhow::Result<()> {
        let (parent, name) = split(&self.out)?;
        let old = parent.join(format!(".{name}.old-{}", std::process::id()));
        let had_old = self.out.exists();
        if had_old {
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
        if had_old {
            std::fs::remove_dir_all(&old)
                .with_context(|| format!("removing the earlier run in {}", old.display()))?;
        }
        Ok(())
    }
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

/// Whether process `pid` runs (on Linux; elsewhere every other process
/// counts as running, so nothing of another process is removed).
fn alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return false;
    }
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

/// Undo what killed runs into `out` left in `parent`: an old run moved
/// aside with no new one in its place goes back; staging and old
/// directories of processes that no longer run are removed.
fn recover(parent: &Path, name: &str, out: &Path) -> anyhow::Result<()> {
    let staging_prefix = format!(".{name}.staging-");
    let old_prefix = format!(".{name}.old-");
    let entries =
        std::fs::read_dir(parent).with_context(|| format!("reading {}", parent.display()))?;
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
        } else {
            std::fs::remove_dir_all(&path)
                .with_context(|| format!("removing {}", path.display()))?;
        }
    }
    Ok(())
}
