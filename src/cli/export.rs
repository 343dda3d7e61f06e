//! `shsdem export`: the scene `compress` would run, written for a peer code;
//! or, with `--checkpoint`, the state of a native run's checkpoint, for the
//! peer to continue it.

use super::compress::{RunOptions, parameter_flags, params_from};
use anyhow::bail;
use clap::{Args, ValueEnum};
use shsdem::experiment::{CompressionCheckpoint, ExperimentParams};
use shsdem::peers::{self, Peer};
use shsdem::shs::Packing;
use std::path::PathBuf;

/// The peer codes on the command line ([`Peer`]).
#[derive(Clone, Copy, ValueEnum)]
pub enum PeerArg {
    /// LAMMPS with the BPM package (PyPI wheel in the project venv).
    Lammps,
    /// Debian's LAMMPS (no BPM package: central springs).
    LammpsDebian,
    /// Debian's LIGGGHTS (central springs).
    Liggghts,
}

impl From<PeerArg> for Peer {
    fn from(p: PeerArg) -> Self {
        match p {
            PeerArg::Lammps => Peer::Lammps,
            PeerArg::LammpsDebian => Peer::LammpsDebian,
            PeerArg::Liggghts => Peer::Liggghts,
        }
    }
}

#[derive(Args)]
pub struct ExportArgs {
    /// Packing file written by `shsdem pack` (not with --checkpoint).
    #[arg(required_unless_present = "checkpoint", conflicts_with = "checkpoint")]
    pub packing: Option<PathBuf>,
    /// A checkpoint of `compress --checkpoint-every`: export its state (positions, velocities, intact bonds, the wall where it stands, the remaining steps) so the peer continues the native run; what the peer's files cannot hold (the bpm bonds' reference state, contact shear histories) is stated in params.in and on the screen. Parameters come from the checkpoint.
    #[arg(long, value_name = "CHECKPOINT.json")]
    pub checkpoint: Option<PathBuf>,
    /// Peer code: lammps (BPM wheel), lammps-debian, liggghts.
    #[arg(long, value_enum)]
    pub to: PeerArg,
    /// Output directory (data.compress, params.in, in.compress, scene.json).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub run: RunOptions,
}

/// The shared run flags that change nothing in an exported scene (the peer
/// run is not this program's: no dump, threads, bond-stress tables or
/// progress bar), refused rather than ignored.
fn idle_flags(o: &RunOptions) -> Vec<&'static str> {
    [
        ("--dump-every", o.dump_every.is_some()),
        ("--threads", o.threads.is_some()),
        ("--bond-stress-at", o.bond_stress_at.is_some()),
        ("--quiet", o.quiet),
    ]
    .into_iter()
    .filter_map(|(name, given)| given.then_some(name))
    .collect()
}

pub fn run(a: ExportArgs) -> anyhow::Result<()> {
    let peer = Peer::from(a.to);
    let idle = idle_flags(&a.run);
    if !idle.is_empty() {
        bail!(
            "{} {} nothing for `export` (the scene is run by {}, not by shsdem): leave {} out",
            idle.join(", "),
            if idle.len() == 1 { "does" } else { "do" },
            peer.name(),
            if idle.len() == 1 { "it" } else { "them" }
        );
    }
    let (scene, files) = match &a.checkpoint {
        Some(file) => {
            let flags = parameter_flags(&a.run);
            if !flags.is_empty() {
                bail!(
                    "--checkpoint exports the run as its checkpoint set it up (packing and \
                     parameters); {} cannot change it",
                    flags.join(", ")
                );
            }
            let cp = CompressionCheckpoint::load(file)?;
            let source = file.display().to_string();
            let (scene, files) = peers::export_checkpoint(&cp, &source, peer, &a.out)?;
            println!(
                "checkpoint {source}: strain {:.4}, step {}, written by {}",
                cp.strain, cp.step, cp.program
            );
            (scene, files)
        }
        None => {
            let base = params_from(&a.run, ExperimentParams::default().compression.strain_max)?;
            let law = a.run.chosen_law(&base);
            let params = peers::peer_params(base, peer, law)?;
            let file = a
                .packing
                .as_ref()
                .expect("clap requires PACKING without --checkpoint");
            let packing = Packing::load(file)?;
            let source = file.display().to_string();
            peers::export_compression(&packing, &source, &params, peer, &a.out)?
        }
    };
    println!(
        "exported N = {}, {} bonds, dt = {:.4e} s, {} steps ({} per row) for {}:",
        scene.n(),
        scene.bonds.len(),
        scene.dt,
        scene.steps,
        scene.steps_per_row,
        peer.name()
    );
    for f in files {
        println!("  {}", f.display());
    }
    if let Some(c) = &scene.continuation {
        println!(
            "continues the native run at step {} (strain {:.4}); not carried:",
            c.step0, c.strain0
        );
        for l in &c.lost {
            println!("  - {l}");
        }
    }
    // the binary found on this machine, or how to install one (not a bare
    // `lmp` that may be another LAMMPS, or none)
    match peers::find_executable(peer) {
        Ok(bin) => println!(
            "run it: cd {} && {} -in in.compress",
            a.out.display(),
            bin.display()
        ),
        Err(_) => println!(
            "run it: no {} found on this machine: install it with ./validation/setup.sh \
             (in shsdem's source), then: cd {} && {} -in in.compress",
            peer.name(),
            a.out.display(),
            if peer == Peer::Liggghts {
                "liggghts"
            } else {
                "lmp"
            }
        ),
    }
    if let Some(note) = peers::export::law_substitution(peer, scene.bond_law) {
        eprintln!("warning: {note}");
    }
    Ok(())
}
