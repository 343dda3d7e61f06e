//! A closed stdout ends `shsdem` quietly (SIGPIPE), not with a panic: found
//! with `shsdem sweep FILE --out DIR --dry-run | head`, which printed
//! "failed printing to stdout: Broken pipe" and a backtrace (exit 101).

use std::process::{Command, Stdio};

#[test]
fn closed_stdout_is_no_panic() {
    let dir = tempfile::tempdir().unwrap();
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/validation/sweeps/paper.toml");
    let mut child = Command::new(env!("CARGO_BIN_EXE_shsdem"))
        .args(["sweep", config, "--out"])
        .arg(dir.path().join("sweep"))
        .arg("--dry-run")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // the reader goes away before the child has parsed its arguments
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_ne!(o.status.code(), Some(101), "{err}");
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(
            o.status.signal(),
            Some(libc::SIGPIPE),
            "{:?} {err}",
            o.status
        );
    }
}
