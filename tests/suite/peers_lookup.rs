//! Where the LAMMPS BPM binary is looked for: `$SHSDEM_PEERS_VENV` (an
//! empty value counts as unset), `target/peers/venv` under the working
//! directory, the source tree's, then `PATH`; an error lists the places.
//! Run through `export --to lammps`, which prints the binary it found
//! ("run it: cd DIR && LMP -in in.compress"), and `validate`, which
//! refuses before any work when there is none.

use crate::common;
use common::shsdem;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn packing(dir: &Path) -> PathBuf {
    let p = dir.join("p.json");
    let o = shsdem(&[
        "pack",
        "--n",
        "64",
        "--phi",
        "0.3",
        "--tau",
        "0.13",
        "--seed",
        "2",
        "--passes",
        "20",
        "--out",
        p.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    p
}

/// A file where a binary is looked for (its contents do not matter: the
/// lookup asks for a file, export does not run it).
fn fake_binary(path: &Path) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, "#!/bin/sh\nexit 3\n").unwrap();
}

/// The source tree's venv, which would be found before `PATH`.
fn built_tree_venv() -> bool {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target/peers/venv/bin/lmp")
        .is_file()
}

/// `shsdem ARGS` in `cwd` with `env` set (and `unset` removed).
fn run_in(cwd: &Path, args: &[&str], env: &[(&str, &str)], unset: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_shsdem"));
    c.args(args).current_dir(cwd);
    for (k, v) in env {
        c.env(k, v);
    }
    for k in unset {
        c.env_remove(k);
    }
    c.output().unwrap()
}

fn export_in(cwd: &Path, p: &Path, env: &[(&str, &str)], unset: &[&str]) -> String {
    let out = cwd.join("exported");
    let o = run_in(
        cwd,
        &[
            "export",
            p.to_str().unwrap(),
            "--to",
            "lammps",
            "--out",
            out.to_str().unwrap(),
            "--strain-max",
            "0.01",
        ],
        env,
        unset,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn an_empty_variable_is_unset_and_the_working_directory_venv_is_found() {
    let dir = tempfile::tempdir().unwrap();
    let p = packing(dir.path());
    let lmp = dir.path().join("target/peers/venv/bin/lmp");
    fake_binary(&lmp);
    let stdout = export_in(dir.path(), &p, &[("SHSDEM_PEERS_VENV", "")], &[]);
    let expected = format!("{} -in in.compress", lmp.display());
    assert!(stdout.contains(&expected), "{stdout}");
}

#[test]
fn the_variable_comes_first() {
    let dir = tempfile::tempdir().unwrap();
    let p = packing(dir.path());
    fake_binary(&dir.path().join("target/peers/venv/bin/lmp"));
    let named = dir.path().join("elsewhere/venv");
    fake_binary(&named.join("bin/lmp"));
    let stdout = export_in(
        dir.path(),
        &p,
        &[("SHSDEM_PEERS_VENV", named.to_str().unwrap())],
        &[],
    );
    let expected = format!("{} -in in.compress", named.join("bin/lmp").display());
    assert!(stdout.contains(&expected), "{stdout}");
}

#[test]
fn path_is_searched_last_and_an_error_lists_where_it_looked() {
    if built_tree_venv() {
        eprintln!("note: the source tree has a peer venv (found before PATH): skipped");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let p = packing(dir.path());
    let bin = dir.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    // nothing anywhere: validate refuses and lists the places
    let out = dir.path().join("v");
    let o = run_in(
        dir.path(),
        &[
            "validate",
            "--peer",
            "lammps",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ],
        &[("PATH", bin.to_str().unwrap())],
        &["SHSDEM_PEERS_VENV"],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    for place in [
        dir.path().join("target/peers/venv/bin/lmp"),
        Path::new(env!("CARGO_MANIFEST_DIR")).join("target/peers/venv/bin/lmp"),
        bin.join("lmp"),
    ] {
        assert!(
            err.contains(&place.display().to_string()),
            "{place:?} not in {err}"
        );
    }
    assert!(!out.exists());
    // an lmp on PATH is found
    fake_binary(&bin.join("lmp"));
    let stdout = export_in(
        dir.path(),
        &p,
        &[("PATH", bin.to_str().unwrap())],
        &["SHSDEM_PEERS_VENV"],
    );
    let expected = format!("{} -in in.compress", bin.join("lmp").display());
    assert!(stdout.contains(&expected), "{stdout}");
}
