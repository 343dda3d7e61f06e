//! Output helpers: every file is written to a temporary name beside its
//! target and renamed into place, so a crash or a refused input never leaves
//! a truncated file or destroys an earlier one.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

fn temp_name(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|s| s.to_os_string())
        .unwrap_or_default();
    name.push(format!(".tmp{}", std::process::id()));
    path.with_file_name(name)
}

/// The file a write to `path` lands in: a symbolic link is followed (to
/// its target, which may not exist yet), so the link is kept and its target
/// replaced; anything that exists there and is not a regular file (a FIFO,
/// a socket, a device, a directory) is refused with its path, since the
/// temporary-file-and-rename would replace it by a regular file (as root,
/// `--out /dev/stdout` turned `/dev/stdout` into a file).
pub fn write_target(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    // a chain of links, bounded like the kernel's (40) so a loop ends
    for _ in 0..40 {
        let meta = match std::fs::symlink_metadata(&p) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(p),
            Err(e) => return Err(Error::io(&p, e)),
        };
        let t = meta.file_type();
        if t.is_symlink() {
            let link = std::fs::read_link(&p).map_err(|e| Error::io(&p, e))?;
            p = match p.parent() {
                Some(dir) if link.is_relative() => dir.join(link),
                _ => link,
            };
            continue;
        }
        if t.is_file() {
            return Ok(p);
        }
        use std::os::unix::fs::FileTypeExt;
        let kind = if t.is_dir() {
            "a directory"
        } else if t.is_fifo() {
            "a FIFO (named pipe)"
        } else if t.is_socket() {
            "a socket"
        } else if t.is_char_device() || t.is_block_device() {
            "a device"
        } else {
            "not a regular file"
        };
        let via = if p != path {
            format!(" (the target of the link {})", path.display())
        } else {
            String::new()
        };
        return Err(Error::Format {
            path: p.clone(),
            reason: format!(
                "is {kind}{via}: refusing to replace it by a regular file (outputs are \
                 written to a temporary file and renamed into place); name a regular file \
                 or a new name"
            ),
        });
    }
    Err(Error::Format {
        path: path.to_path_buf(),
        reason: "too many levels of symbolic links".into(),
    })
}

/// Refuse an output path that cannot become a file (a directory, a name
/// under a file, a FIFO, socket or device: [`write_target`]) before any work
/// starts; `flag` names the option (`out` for `--out`), `example` is a file
/// name the message suggests in a directory given instead.
pub fn check_output_file(flag: &str, path: &Path, example: &str) -> Result<()> {
    let text = path.as_os_str().to_string_lossy();
    if text.ends_with('/') || path.is_dir() || path.file_name().is_none() {
        return Err(Error::Other(format!(
            "`--{flag}` = {}: is a directory, not a file name (give a file, e.g. {})",
            path.display(),
            Path::new(text.trim_end_matches('/'))
                .join(example)
                .display()
        )));
    }
    // the nearest existing folder above it must be a folder
    let existing = path
        .ancestors()
        .skip(1)
        .find(|d| !d.as_os_str().is_empty() && d.exists());
    if let Some(dir) = existing.filter(|d| !d.is_dir()) {
        return Err(Error::Other(format!(
            "`--{flag}` = {}: {} is not a directory",
            path.display(),
            dir.display()
        )));
    }
    // a link is written through; a FIFO, socket or device is refused
    write_target(path).map_err(|e| Error::Other(format!("`--{flag}`: {e}")))?;
    Ok(())
}

/// Write `bytes` to `path` atomically (temporary file, then rename). A
/// symbolic link is written through (its target replaced, the link kept); a
/// FIFO, socket, device or directory at `path` is refused ([`write_target`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let path = &write_target(path)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let tmp = temp_name(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

/// Serialize `value` as pretty JSON and write it atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|e| Error::Format {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    bytes.push(b'\n');
    write_atomic(path, &bytes)
}

/// Write rows as CSV (header first) atomically.
pub fn write_csv<R: serde::Serialize>(path: &Path, rows: &[R]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
    }
    let bytes = w.into_inner().map_err(|e| Error::Other(e.to_string()))?;
    write_atomic(path, &bytes)
}

/// Program name, version and the git commit it was built from, recorded in
/// every output (e.g. "shsdem 0.1.0 (a1b2c3d4e5f6)"; "+dirty" when built
/// with uncommitted changes).
pub fn program_version() -> String {
    format!(
        "{} {} ({})",
        env!("CARGO_PKG_NAME"),
        env!("CARGO_PKG_VERSION"),
        env!("SHSDEM_GIT_COMMIT")
    )
}

/// The git commit the program was built from ("unknown" outside a checkout).
pub fn git_commit() -> &'static str {
    env!("SHSDEM_GIT_COMMIT")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A device is refused with its path and nothing is written (only the
    /// target is resolved here: the old code, as root, replaced it).
    #[test]
    fn a_device_or_a_directory_is_not_a_write_target() {
        let e = write_target(Path::new("/dev/null"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/dev/null") && e.contains("is a device"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let e = write_atomic(dir.path(), b"x").unwrap_err().to_string();
        assert!(e.contains("is a directory"), "{e}");
        // a dangling link resolves to its (new) target
        let link = dir.path().join("l");
        std::os::unix::fs::symlink("new.txt", &link).unwrap();
        assert_eq!(write_target(&link).unwrap(), dir.path().join("new.txt"));
        write_atomic(&link, b"data").unwrap();
        assert_eq!(std::fs::read(dir.path().join("new.txt")).unwrap(), b"data");
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
    }
}
