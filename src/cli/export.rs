//! `shsdem export`: the scene `compress` would run, written for a peer code.

use super::compress::{RunOptions, params_from};
use clap::Args;
use shsdem::dem::CoulombNormal;
use shsdem::dem::laws::BondLaw;
use shsdem::experiment::{ExperimentParams, WithBondLaw, dispatch, prepare_with};
use shsdem::peers::{self, Peer, PeerScene};
use shsdem::shs::Packing;
use std::path::PathBuf;

#[derive(Args)]
pub struct ExportArgs {
    /// Packing file written by `shsdem pack`.
    pub packing: PathBuf,
    /// Peer code: lammps (BPM wheel), lammps-debian, liggghts.
    #[arg(long, value_enum)]
    pub to: Peer,
    /// Output directory (data.compress, params.in, in.compress, scene.json).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub run: RunOptions,
}

/// Builds the specimen with the chosen law and takes its scene.
pub struct SceneOf<'a> {
    pub packing: &'a Packing,
    pub params: &'a ExperimentParams,
}

impl WithBondLaw for SceneOf<'_> {
    type Output = anyhow::Result<PeerScene>;
    fn run<B: BondLaw + 'static>(self, bond: B) -> Self::Output {
        let spec = prepare_with(self.packing, self.params, bond)?;
        Ok(PeerScene::of(&spec, self.params))
    }
}

/// The experiment parameters for `peer`: the options, with the peer's
/// matching bond law unless `--bond-law` names one it can run, and the
/// peers' Coulomb bound (total normal force) on the native side.
pub fn peer_params(
    o: &RunOptions,
    peer: Peer,
    default_strain: f64,
) -> anyhow::Result<ExperimentParams> {
    let mut p = params_from(o, default_strain)?;
    // the peers bound friction by the total normal force (dashpot included)
    p.material.coulomb_normal = CoulombNormal::Total;
    if o.bond_law.is_none() && o.params.is_none() {
        p.bond.law = peer.matching_law();
    }
    if !peer.supports(p.bond.law) {
        anyhow::bail!(
            "bond_law {} cannot run in {}: use --bond-law {} (valid for this peer)",
            p.bond.law.name(),
            peer.name(),
            peer.matching_law().name()
        );
    }
    Ok(p)
}

/// A header line naming the program, version, packing and law.
pub fn header(packing: &Packing, source: &str, p: &ExperimentParams) -> String {
    format!(
        "{} export of {source} (N = {}, phi = {}, tau = {}, seed {}), bond law {}",
        shsdem::io::program_version(),
        packing.n,
        packing.phi,
        packing.tau,
        packing.seed,
        p.bond.law.name()
    )
}

pub fn run(a: ExportArgs) -> anyhow::Result<()> {
    let params = peer_params(
        &a.run,
        a.to,
        ExperimentParams::default().compression.strain_max,
    )?;
    let packing = Packing::load(&a.packing)?;
    let scene = dispatch(
        &params,
        SceneOf {
            packing: &packing,
            params: &params,
        },
    )?;
    let h = header(&packing, &a.packing.display().to_string(), &params);
    let files = peers::export(&scene, a.to, &a.out, &h)?;
    println!(
        "exported N = {}, {} bonds, dt = {:.4e} s, {} steps ({} per row) for {}:",
        scene.n(),
        scene.bonds.len(),
        scene.dt,
        scene.steps,
        scene.steps_per_row,
        a.to.name()
    );
    for f in files {
        println!("  {}", f.display());
    }
    println!(
        "run it: cd {} && {} -in in.compress",
        a.out.display(),
        peers::find_executable(a.to)
            .map(|p| p.display().to_string())
            .unwrap_or_else(|_| "lmp".into())
    );
    Ok(())
}
