//! A closed stdout ends `shsdem` quietly (SIGPIPE), not with a panic: found
//! with `shsdem sweep FILE --out DIR --dry-run | head`, which printed
//! "failed printing to stdout: Broken pipe" and a backtrace (exit 101).
//!
//! The listing is made longer than a pipe's buffer (64 KiB on Linux): a
//! shorter one (paper.toml's 5 kB) fitted in it whenever the child wrote
//! everything before the reader went away, and the child then exited 0
//! (seen once in five runs on a loaded machine).

use std::process::{Command, Stdio};

#[test]
fn closed_stdout_is_no_panic() {
    let dir = tempfile::tempdir().unwrap();
    // 4000 cases, ~80 bytes a line: ~300 kB of listing
    let seeds: Vec<String> = (1..=4000).map(|s| s.to_string()).collect();
    let config = dir.path().join("many.toml");
    std::fs::write(
        &config,
        format!(
            "[sweep]\nname = \"many\"\n[defaults]\nn = 256\npasses = 300\nseeds = [{}]\n\
             [[group]]\nname = \"points\"\npoints = [[0.3, 0.13]]\n",
            seeds.join(", ")
        ),
    )
    .unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_shsdem"))
        .arg("sweep")
        .arg(&config)
        .arg("--out")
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
