//! Records the git commit of the source in the binary (`SHSDEM_GIT_COMMIT`),
//! so every output names the code that made it. Outside a git checkout (a
//! source tarball) it is "unknown".

use std::process::Command;

fn main() {
    let git = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = git(&["rev-parse", "--short=12", "HEAD"]).unwrap_or_else(|| "unknown".into());
    // uncommitted changes to tracked files make the commit an approximation
    let dirty =
        git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    let value = if dirty && commit != "unknown" {
        format!("{commit}+dirty")
    } else {
        commit
    };
    println!("cargo:rustc-env=SHSDEM_GIT_COMMIT={value}");
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        // HEAD and the branch ref, not the index: git refreshes the index on
        // every `git status`, and watching it relinked every test binary each
        // time. The sources compiled into the binary are watched too, so a
        // rebuild after an uncommitted edit is marked +dirty (it recompiles
        // the crate anyway); an edit elsewhere (docs, tests) changes no bit
        // of the binary and leaves the mark as it was
        println!("cargo:rerun-if-changed={dir}/HEAD");
        if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]) {
            println!("cargo:rerun-if-changed={dir}/{r}");
        }
    }
    for compiled in ["src", "Cargo.toml", "lammps_inputs", "validation/sweeps"] {
        println!("cargo:rerun-if-changed={compiled}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
