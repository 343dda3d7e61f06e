//! `shsdem export`: the scene `compress` would run, written for a peer code.

use super::compress::{RunOptions, params_from};
use clap::{Args, ValueEnum};
use shsdem::experiment::ExperimentParams;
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
    /// Packing file written by `shsdem pack`.
    pub packing: PathBuf,
    /// Peer code: lammps (BPM wheel), lammps-debian, liggghts.
    #[arg(long, value_enum)]
    pub to: PeerArg,
    /// Output directory (data.compress, params.in, in.compress, scene.json).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub run: RunOptions,
}

pub fn run(a: ExportArgs) -> anyhow::Result<()> {
    let peer = Peer::from(a.to);
    let base = params_from(&a.run, ExperimentParams::default().compression.strain_max)?;
    let law = a.run.chosen_law(&base);
    let params = peers::peer_params(base, peer, law)?;
    let packing = Packing::load(&a.packing)?;
    let source = a.packing.display().to_string();
    let (scene, files) = peers::export_compression(&packing, &source, &params, peer, &a.out)?;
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
    println!(
        "run it: cd {} && {} -in in.compress",
        a.out.display(),
        peers::find_executable(peer)
            .map(|p| p.display().to_string())
            .unwrap_or_else(|_| "lmp".into())
    );
    Ok(())
}
