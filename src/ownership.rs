//! Who owns a file that a running process is writing, and whether that
//! process is gone: what lets many processes — on one host or on many
//! sharing a file system, as the tasks of a Slurm array do — share a sweep
//! directory or an output's parent without removing each other's work.
//!
//! Two rules decide that something left by another process may go:
//!
//! * its owner is **provably gone**: the same host, and no process with
//!   its PID runs there;
//! * it is **older than [`STALE_AFTER`]**: a live [`Claim`] is touched every
//!   [`HEARTBEAT`], so only a claim whose owner died on another host (or
//!   stopped for half an hour) ages past it.
//!
//! A claim is a file created exclusively (`O_EXCL`): of two processes that
//! try at once, one gets it. A stale claim is broken by renaming it to a
//! name of the breaker's own and checking that what it moved is the stale
//! claim it read (not a fresh one of a third process), then taking it anew.
//! One race remains: if a third process takes the claim between the
//! breaker's rename and its check, the breaker puts it back with a hard
//! link, which fails if a fourth has meanwhile created one; then two
//! processes may run one case. It needs three processes at one stale
//! claim within microseconds, and both would write the same bytes (the
//! result depends only on the case); the one whose claim file is gone
//! finds so before its commit and discards its copy.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, SystemTime};

/// Age after which a claim (or a staging directory without a live claim)
/// of a process on another host counts as abandoned.
pub const STALE_AFTER: Duration = Duration::from_secs(30 * 60);
/// How often a live claim's file is touched.
pub const HEARTBEAT: Duration = Duration::from_secs(60);

/// A process: its host name and PID.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Owner {
    pub host: String,
    pub pid: u32,
}

impl Owner {
    /// This process.
    pub fn current() -> Self {
        Self {
            host: host_name().to_string(),
            pid: std::process::id(),
        }
    }

    /// `PID@HOST`, as it appears in file names.
    pub fn tag(&self) -> String {
        format!("{}@{}", self.pid, self.host)
    }

    /// The owner a [`Owner::tag`] names (`PID` alone: a process of this
    /// host, as names written before hosts were recorded read).
    pub fn from_tag(tag: &str) -> Option<Self> {
        let (pid, host) = match tag.split_once('@') {
            Some((p, h)) => (p, h.to_string()),
            None => (tag, host_name().to_string()),
        };
        Some(Self {
            host,
            pid: pid.parse().ok()?,
        })
    }

    /// Whether this is a process of this host.
    pub fn is_local(&self) -> bool {
        self.host == host_name()
    }

    /// Provably gone: a process of this host that no longer runs.
    pub fn is_gone(&self) -> bool {
        self.is_local() && !alive(self.pid)
    }
}

impl std::fmt::Display for Owner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "process {} on {}", self.pid, self.host)
    }
}

/// This host's name, made safe for file names (letters, digits, `-`, `.`,
/// `_`; anything else becomes `_`).
pub fn host_name() -> &'static str {
    static NAME: OnceLock<String> = OnceLock::new();
    NAME.get_or_init(|| {
        let mut buf = [0u8; 256];
        // SAFETY: the buffer is valid for its length; gethostname writes a
        // NUL-terminated name into it (truncated names are cut below).
        let rc = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
        let raw = if rc == 0 {
            let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
            String::from_utf8_lossy(&buf[..end]).into_owned()
        } else {
            String::new()
        };
        let safe: String = raw
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "-._".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        if safe.is_empty() {
            "localhost".into()
        } else {
            safe
        }
    })
}

/// Whether process `pid` of this host runs (a signal-0 probe: EPERM means
/// it runs under another user).
pub fn alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let Ok(p) = libc::pid_t::try_from(pid) else {
        return false;
    };
    if p <= 0 {
        return false;
    }
    // SAFETY: kill with signal 0 sends nothing; it only checks the PID.
    let rc = unsafe { libc::kill(p, 0) };
    rc == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// How long ago `path` was last modified (zero for a time in the future,
/// as a clock skewed between hosts may give; `None` if it cannot be read).
pub fn age(path: &Path) -> Option<Duration> {
    let m = std::fs::symlink_metadata(path).ok()?.modified().ok()?;
    Some(SystemTime::now().duration_since(m).unwrap_or_default())
}

/// What a claim file holds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
struct ClaimText {
    host: String,
    pid: u32,
    /// Unique to the taking (a PID can be reused).
    token: String,
}

/// Who holds a claim another process wanted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Holder {
    /// `None`: the claim's file is being written or unreadable.
    pub owner: Option<Owner>,
}

impl std::fmt::Display for Holder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.owner {
            Some(o) => write!(f, "{o}"),
            None => write!(f, "another process"),
        }
    }
}

/// An exclusive claim on a piece of work: a file that exists while its
/// owner works, touched every [`HEARTBEAT`], removed when the claim is
/// dropped (a killed process leaves it: the next taker breaks it once it
/// is stale).
#[derive(Debug)]
pub struct Claim {
    path: PathBuf,
    text: ClaimText,
}

/// The claims this process holds, touched by the heartbeat thread.
fn held() -> &'static Mutex<Vec<PathBuf>> {
    static HELD: OnceLock<Mutex<Vec<PathBuf>>> = OnceLock::new();
    HELD.get_or_init(|| {
        std::thread::spawn(|| {
            loop {
                std::thread::sleep(HEARTBEAT);
                let paths = held().lock().map(|v| v.clone()).unwrap_or_default();
                for p in paths {
                    if let Ok(f) = std::fs::OpenOptions::new().append(true).open(&p) {
                        let _ = f.set_modified(SystemTime::now());
                    }
                }
            }
        });
        Mutex::new(Vec::new())
    })
}

impl ClaimText {
    fn owner(&self) -> Owner {
        Owner {
            host: self.host.clone(),
            pid: self.pid,
        }
    }
}

/// The owner a claim file names, whether or not it still runs (`None`:
/// no claim, or one being written).
pub fn claim_owner(path: &Path) -> Option<Owner> {
    read_claim(path).ok().flatten().map(|t| t.owner())
}

fn read_claim(path: &Path) -> std::io::Result<Option<ClaimText>> {
    let text = std::fs::read_to_string(path)?;
    Ok(serde_json::from_str(&text).ok())
}

/// Whether a claim whose file holds `text` (None: unreadable) and was last
/// touched `age` ago is abandoned.
fn abandoned(text: &Option<ClaimText>, age: Option<Duration>) -> bool {
    let gone = text.as_ref().is_some_and(|t| t.owner().is_gone());
    gone || age.is_some_and(|a| a > STALE_AFTER)
}

impl Claim {
    /// Take the claim at `path`, or say who holds it. A claim whose owner is
    /// provably gone, or that has not been touched for [`STALE_AFTER`], is
    /// broken and taken.
    pub fn take(path: &Path) -> Result<std::result::Result<Claim, Holder>> {
        let me = Owner::current();
        let text = ClaimText {
            host: me.host.clone(),
            pid: me.pid,
            token: format!(
                "{}-{}",
                me.tag(),
                SystemTime::now()
                    .duration_since(SystemTime::UNIX_EPOCH)
                    .unwrap_or_default()
                    .as_nanos()
            ),
        };
        for _ in 0..4 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(path)
            {
                Ok(mut f) => {
                    use std::io::Write;
                    let bytes = serde_json::to_vec(&text).expect("claim text serialises");
                    f.write_all(&bytes)
                        .and_then(|_| f.sync_all())
                        .map_err(|e| Error::io(path, e))?;
                    held().lock().expect("claims").push(path.to_path_buf());
                    return Ok(Ok(Claim {
                        path: path.to_path_buf(),
                        text,
                    }));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(Error::io(path, e)),
            }
            let theirs = match read_claim(path) {
                Ok(t) => t,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(Error::io(path, e)),
            };
            let holder = Holder {
                owner: theirs.as_ref().map(ClaimText::owner),
            };
            if !abandoned(&theirs, age(path)) {
                return Ok(Err(holder));
            }
            // break it: move it to a name of ours, check that it is the
            // abandoned claim we read, and try to take it anew
            let mut name = path.file_name().unwrap_or_default().to_os_string();
            name.push(format!(".broken-{}", text.token));
            let moved = path.with_file_name(name);
            match std::fs::rename(path, &moved) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(Error::io(path, e)),
            }
            let was = read_claim(&moved).ok().flatten();
            if was != theirs && was.is_some() {
                // a fresh claim taken meanwhile: put it back (a link fails
                // rather than replace a claim newer still)
                let _ = std::fs::hard_link(&moved, path);
                let _ = std::fs::remove_file(&moved);
                return Ok(Err(Holder {
                    owner: was.as_ref().map(ClaimText::owner),
                }));
            }
            let _ = std::fs::remove_file(&moved);
        }
        Ok(Err(Holder { owner: None }))
    }

    /// Who holds the claim at `path`, if a live owner does (reads only:
    /// an abandoned claim is left for the next taker to break).
    pub fn holder(path: &Path) -> Option<Holder> {
        let text = read_claim(path).ok()?;
        if abandoned(&text, age(path)) {
            return None;
        }
        Some(Holder {
            owner: text.as_ref().map(ClaimText::owner),
        })
    }

    /// Whether the claim's file is still this claim (not broken by another
    /// process that took this one for abandoned).
    pub fn still_held(&self) -> bool {
        read_claim(&self.path).ok().flatten().as_ref() == Some(&self.text)
    }

    /// The claim's file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for Claim {
    fn drop(&mut self) {
        if let Ok(mut v) = held().lock() {
            v.retain(|p| p != &self.path);
        }
        if self.still_held() {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dead_pid() -> u32 {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        pid
    }

    fn write_claim(path: &Path, host: &str, pid: u32) {
        let t = ClaimText {
            host: host.into(),
            pid,
            token: "t".into(),
        };
        std::fs::write(path, serde_json::to_vec(&t).unwrap()).unwrap();
    }

    fn backdate(path: &Path, by: Duration) {
        let f = std::fs::OpenOptions::new().append(true).open(path).unwrap();
        f.set_modified(SystemTime::now() - by).unwrap();
    }

    #[test]
    fn a_claim_is_exclusive_and_released_on_drop() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(".claim-x");
        let c = Claim::take(&p).unwrap().unwrap();
        assert!(c.still_held());
        // a second taker (here: this process again) is told who holds it
        let h = Claim::take(&p).unwrap().unwrap_err();
        assert_eq!(h.owner, Some(Owner::current()));
        drop(c);
        assert!(!p.exists());
        assert!(Claim::take(&p).unwrap().is_ok());
    }

    #[test]
    fn claims_of_gone_or_silent_owners_are_broken_live_ones_kept() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(".claim-y");
        // this host, a PID that no longer runs: provably gone
        write_claim(&p, host_name(), dead_pid());
        let c = Claim::take(&p)
            .unwrap()
            .expect("a dead owner's claim is broken");
        assert!(c.still_held());
        drop(c);
        // another host, touched a minute ago: kept
        write_claim(&p, "some-other-node", 4242);
        backdate(&p, Duration::from_secs(60));
        let h = Claim::take(&p).unwrap().unwrap_err();
        assert_eq!(h.owner.unwrap().host, "some-other-node");
        // the same, silent for longer than STALE_AFTER: broken
        backdate(&p, STALE_AFTER + Duration::from_secs(1));
        let c = Claim::take(&p).unwrap().expect("a silent claim is broken");
        assert!(c.still_held());
        // only the broken claim's file went: nothing else is left behind
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().flatten().collect();
        assert_eq!(names.len(), 1);
    }

    #[test]
    fn a_broken_claim_tells_its_old_owner() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(".claim-z");
        let c = Claim::take(&p).unwrap().unwrap();
        // another process found it abandoned and took it
        write_claim(&p, "another-node", 7);
        assert!(!c.still_held());
        drop(c);
        assert!(p.exists(), "dropping a lost claim leaves the new owner's");
    }

    #[test]
    fn owners_by_tag() {
        let o = Owner::from_tag("123@node-7.cluster").unwrap();
        assert_eq!((o.pid, o.host.as_str()), (123, "node-7.cluster"));
        assert!(!o.is_local() || o.host == host_name());
        assert_eq!(Owner::from_tag(&o.tag()), Some(o));
        assert_eq!(Owner::from_tag("42").unwrap().host, host_name());
        assert!(Owner::from_tag("x@y").is_none());
        assert!(alive(std::process::id()));
        assert!(!alive(dead_pid()));
        assert!(Owner::current().is_local() && !Owner::current().is_gone());
    }
}
