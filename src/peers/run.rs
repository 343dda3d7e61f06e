//! Finding a peer's binary, running an exported scene in its directory and
//! reading the curve it wrote (`curve.txt`: step, force on the top grips,
//! force on the top wall, intact bonds).

use super::Peer;
use super::compare::Curve;
use super::export::{CURVE, SCRIPT};
use super::scene::PeerScene;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// The variable naming the peer venv (an empty value counts as unset).
pub const VENV_VAR: &str = "SHSDEM_PEERS_VENV";

/// The Debian package's LAMMPS (7Jan2022, without BPM).
const DEBIAN_LMP: &str = "/usr/bin/lmp";

/// The venv of `$SHSDEM_PEERS_VENV` when it is set and not empty.
fn venv_from_env() -> Option<PathBuf> {
    std::env::var_os(VENV_VAR)
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
}

/// Where a peer's binary is looked for, in order. LAMMPS BPM: the venv of
/// `$SHSDEM_PEERS_VENV` alone when that is set (a venv named by hand that
/// lacks LAMMPS is an error, not a reason to run another LAMMPS); else
/// `target/peers/venv` under the working directory (where
/// `validation/setup.sh` creates it), the same under the source tree this
/// binary was built from, then `lmp` on `PATH` (other than Debian's). The Debian peers: their
/// package's path.
pub fn search_path(peer: Peer) -> Vec<PathBuf> {
    const VENV: &str = "target/peers/venv";
    match peer {
        Peer::Lammps => {
            if let Some(v) = venv_from_env() {
                return vec![v.join("bin/lmp")];
            }
            let mut c = Vec::new();
            if let Ok(cwd) = std::env::current_dir() {
                c.push(cwd.join(VENV).join("bin/lmp"));
            }
            c.push(
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join(VENV)
                    .join("bin/lmp"),
            );
            if let Some(path) = std::env::var_os("PATH") {
                // not Debian's LAMMPS (no BPM: that is `--peer lammps-debian`)
                c.extend(
                    std::env::split_paths(&path)
                        .map(|d| d.join("lmp"))
                        .filter(|p| p != Path::new(DEBIAN_LMP)),
                );
            }
            c
        }
        Peer::LammpsDebian => vec![PathBuf::from(DEBIAN_LMP)],
        Peer::Liggghts => vec![PathBuf::from("/usr/bin/liggghts")],
    }
}

/// The binary of a peer (the first of [`search_path`] that is a file), or
/// an error that lists where it looked and says how to install it.
pub fn find_executable(peer: Peer) -> Result<PathBuf> {
    let places = search_path(peer);
    if let Some(p) = places.iter().find(|p| p.is_file()) {
        return Ok(p.clone());
    }
    let looked: Vec<String> = places.iter().map(|p| p.display().to_string()).collect();
    let how = match (peer, venv_from_env()) {
        (Peer::Lammps, Some(v)) => format!(
            "{VENV_VAR} = {} has no bin/lmp: point it at the venv ./validation/setup.sh creates, or unset it",
            v.display()
        ),
        _ => "run ./validation/setup.sh (it installs the Debian packages liggghts and lammps \
              and the venv with the lammps and mpich wheels)"
            .into(),
    };
    Err(Error::Other(format!(
        "peer {} not found; looked at {}; {how}",
        peer.name(),
        looked.join(", ")
    )))
}

/// Check that LAMMPS at `exe` has `atom_style bpm/sphere` (the BPM
/// package the `lammps` peer's scripts use), from its `-h` listing; the
/// error names the binary and the version it reports. An older LAMMPS
/// (Debian's 7Jan2022 on `PATH`) failed only inside the run, at
/// `atom_style bpm/sphere`.
pub fn check_lammps_bpm(exe: &Path) -> Result<()> {
    let out = Command::new(exe)
        .arg("-h")
        .stdin(std::process::Stdio::null())
        .output()
        .map_err(|e| Error::Other(format!("could not start {} -h: {e}", exe.display())))?;
    let text = String::from_utf8_lossy(&out.stdout);
    if text.split_whitespace().any(|w| w == "bpm/sphere") {
        return Ok(());
    }
    let version = text
        .lines()
        .find_map(|l| l.split_once("Massively Parallel Simulator - "))
        .map(|(_, v)| v.trim().to_string())
        .unwrap_or_else(|| "of an unknown version".into());
    Err(Error::Other(format!(
        "{} is LAMMPS {version}, which has no atom_style bpm/sphere (the BPM package; the \
         lammps peer's scripts need LAMMPS 22Jul2025 or newer): run ./validation/setup.sh \
         (it installs that LAMMPS in target/peers/venv) or point {VENV_VAR} at a venv with it; \
         Debian's LAMMPS is --peer lammps-debian",
        exe.display()
    )))
}

/// A finished peer run.
#[derive(Debug, Clone)]
pub struct PeerRun {
    /// The curve: strain v t / H0, top platen stress (grips + wall) / A
    /// (Pa, compression positive), intact bonds.
    pub curve: Curve,
    /// Wall-clock time of the peer process, s.
    pub wall_seconds: f64,
    /// The command that ran.
    pub command: String,
}

/// Read `curve.txt` of a run of `scene` (when it has no row at step 0, one
/// with zero stress and all bonds intact is prepended: the scene starts
/// unloaded; not for a continued run, whose strains start at its checkpoint's).
pub fn read_curve(path: &Path, scene: &PeerScene) -> Result<Curve> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut c = Curve::default();
    // a continued run's step 0 is at the checkpoint's strain
    let strain0 = scene.continuation.as_ref().map_or(0.0, |c| c.strain0);
    let strain_of = |step: u64| strain0 + scene.wall_speed * step as f64 * scene.dt / scene.height;
    for (k, l) in text.lines().enumerate() {
        let l = l.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let w: Vec<&str> = l.split_whitespace().collect();
        let bad = || Error::Format {
            path: path.to_path_buf(),
            reason: format!(
                "line {}: expected `step f_grips f_wall bonds`, got {l:?}",
                k + 1
            ),
        };
        if w.len() < 4 {
            return Err(bad());
        }
        let step: u64 = w[0].parse().map_err(|_| bad())?;
        let fg: f64 = w[1].parse().map_err(|_| bad())?;
        let fw: f64 = w[2].parse().map_err(|_| bad())?;
        let nb: f64 = w[3].parse().map_err(|_| bad())?;
        if c.step.is_empty() && step > 0 && scene.continuation.is_none() {
            // the peer printed no row at step 0: the scene starts unloaded
            c.step.push(0);
            c.strain.push(0.0);
            c.stress.push(0.0);
            c.bonds.push(scene.bonds.len());
        }
        c.step.push(step);
        c.strain.push(strain_of(step));
        c.stress.push((fg + fw) / scene.area);
        c.bonds.push(nb.round() as usize);
    }
    Ok(c)
}

/// Run the exported scene in `dir` with `peer` (`ranks` > 1: the venv's
/// `mpirun -np ranks`, LAMMPS BPM only); the peer's screen output goes to
/// `dir/log.txt`.
pub fn run_peer(peer: Peer, dir: &Path, scene: &PeerScene, ranks: usize) -> Result<PeerRun> {
    run_peer_until(peer, dir, scene, ranks, None)
}

/// What [`run_peer_until`] returns when `stop` was raised: the peer was
/// stopped (SIGTERM to its process group, SIGKILL 2 s later).
pub const PEER_INTERRUPTED: &str = "interrupted: the peer run was stopped by a signal";

/// [`run_peer`] that stops the peer when `stop` is raised (SIGINT or
/// SIGTERM to this process): the peer runs in a process group of its own
/// (with MPI ranks under mpirun), which is sent SIGTERM at once and SIGKILL
/// after 2 s; the error is then [`PEER_INTERRUPTED`].
pub fn run_peer_until(
    peer: Peer,
    dir: &Path,
    scene: &PeerScene,
    ranks: usize,
    stop: Option<&std::sync::atomic::AtomicBool>,
) -> Result<PeerRun> {
    let exe = find_executable(peer)?;
    let log = dir.join("log.txt");
    let mut cmd = if ranks > 1 {
        if peer != Peer::Lammps {
            return Err(Error::invalid(
                "ranks",
                ranks,
                "1 for this peer (MPI runs use LAMMPS BPM)",
            ));
        }
        // the venv's mpirun beside its lmp (mpich and lammps wheels)
        let beside = exe.with_file_name("mpirun");
        let mpirun = if beside.is_file() {
            beside
        } else {
            PathBuf::from("mpirun")
        };
        let mut c = Command::new(mpirun);
        c.arg("-np").arg(ranks.to_string()).arg(&exe);
        c
    } else {
        Command::new(&exe)
    };
    cmd.args(["-in", SCRIPT, "-log", "log.lammps"])
        .current_dir(dir);
    let command = format!("{cmd:?}");
    let out_file = std::fs::File::create(&log).map_err(|e| Error::io(&log, e))?;
    let err_file = out_file.try_clone().map_err(|e| Error::io(&log, e))?;
    let _ = std::fs::remove_file(dir.join(CURVE));
    let t0 = Instant::now();
    use std::os::unix::process::CommandExt;
    let mut child = cmd
        .stdout(out_file)
        .stderr(err_file)
        .stdin(std::process::Stdio::null())
        // its own group: a signal to this process is forwarded, not lost
        // (the peer ran on for seconds after SIGTERM) or doubled
        .process_group(0)
        .spawn()
        .map_err(|e| Error::Other(format!("could not start {}: {e}", exe.display())))?;
    let stopped = || stop.is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed));
    let status = loop {
        if let Some(st) = child.try_wait().map_err(|e| Error::io(&exe, e))? {
            break st;
        }
        if stopped() {
            let group = -(child.id() as i32);
            // SAFETY: kill(2) with a process-group id; no memory is touched
            unsafe { libc::kill(group, libc::SIGTERM) };
            let t = Instant::now();
            while child.try_wait().ok().flatten().is_none() {
                if t.elapsed() > std::time::Duration::from_secs(2) {
                    // SAFETY: as above
                    unsafe { libc::kill(group, libc::SIGKILL) };
                    let _ = child.wait();
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            return Err(Error::Other(format!(
                "{PEER_INTERRUPTED} ({} after {:.1} s; its log: {})",
                peer.name(),
                t0.elapsed().as_secs_f64(),
                log.display()
            )));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let wall_seconds = t0.elapsed().as_secs_f64();
    if !status.success() {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        let tail: Vec<&str> = text.lines().rev().take(15).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        return Err(Error::Other(format!(
            "{} failed ({status}); last lines of {}:\n{}",
            peer.name(),
            log.display(),
            tail.join("\n")
        )));
    }
    let curve = read_curve(&dir.join(CURVE), scene)?;
    Ok(PeerRun {
        curve,
        wall_seconds,
        command,
    })
}
