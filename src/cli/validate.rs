//! `shsdem validate`: the native solver and a peer code on the same exported
//! scene, their curves compared (metrics.json, an overlay plot), exit code
//! non-zero beyond the tolerances.

use super::compress::{RunOptions, run_specimen};
use super::export::{header, peer_params};
use anyhow::Context;
use clap::Args;
use serde::Serialize;
use shsdem::dem::laws::BondLaw;
use shsdem::experiment::params::BondLawKind;
use shsdem::experiment::{
    CompressionRun, ExperimentParams, Summary, WithBondLaw, dispatch, prepare_with,
};
use shsdem::peers::compare::{Check, Curve, Metrics, checks, compare};
use shsdem::peers::{self, Peer, PeerRun, PeerScene};
use shsdem::report::plots::{Figure, Series, SeriesStyle, save};
use shsdem::shs::Packing;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct ValidateArgs {
    /// Packing file written by `shsdem pack`.
    pub packing: PathBuf,
    /// Peer code: lammps (BPM wheel; native law bpm by default), lammps-debian or liggghts (central).
    #[arg(long, value_enum)]
    pub peer: Peer,
    /// Output directory: native/, <peer>/, metrics.json, overlay.png/svg.
    #[arg(long)]
    pub out: PathBuf,
    /// MPI ranks of the peer run (LAMMPS BPM only; the venv's mpirun).
    #[arg(long, default_value_t = 1)]
    pub ranks: usize,
    #[command(flatten)]
    pub run: RunOptions,
}

/// Default final strain: past sigma_c for the bonded model (N = 2048 at
/// (0.3, 0.13) peaks at 0.13), 0.1 for the central-spring mechanism.
fn default_strain(peer: Peer) -> f64 {
    match peer {
        Peer::Lammps => 0.2,
        Peer::LammpsDebian | Peer::Liggghts => 0.1,
    }
}

/// Validation rows every 1e-4 of strain (the first-failure resolution).
pub const VALIDATION_ROW_STRAIN: f64 = 1e-4;

#[derive(Serialize)]
struct Report<'a> {
    program: String,
    peer: &'static str,
    peer_command: String,
    ranks: usize,
    bond_law: &'static str,
    packing: String,
    n: usize,
    bonds: usize,
    dt: f64,
    steps: u64,
    metrics: &'a Metrics,
    checks: &'a [Check],
    pass: bool,
    differences: Vec<&'static str>,
    params: &'a ExperimentParams,
}

/// Both runs on one prepared specimen: its scene is exported and run by
/// the peer first (a failing peer stops before the long native run), then
/// the same specimen is compressed natively.
struct BothSides<'a> {
    packing: &'a Packing,
    source: &'a str,
    params: &'a ExperimentParams,
    peer: Peer,
    ranks: usize,
    out: &'a Path,
    quiet: bool,
}

impl WithBondLaw for BothSides<'_> {
    type Output = anyhow::Result<(PeerScene, PeerRun, Summary, CompressionRun)>;
    fn run<B: BondLaw + 'static>(self, bond: B) -> Self::Output {
        let spec = prepare_with(self.packing, self.params, bond)?;
        let scene = PeerScene::of(&spec, self.params);
        let peer_dir = self.out.join(self.peer.name());
        peers::export(
            &scene,
            self.peer,
            &peer_dir,
            &header(self.packing, self.source, self.params),
        )?;
        println!(
            "{}: N = {}, {} bonds, {} steps ...",
            self.peer.name(),
            scene.n(),
            scene.bonds.len(),
            scene.steps
        );
        let pr = peers::run_peer(self.peer, &peer_dir, &scene, self.ranks)?;
        println!("{}: {:.1} s", self.peer.name(), pr.wall_seconds);
        let (summary, run) = run_specimen(
            spec,
            self.packing,
            self.source,
            self.params,
            &self.out.join("native"),
            self.quiet,
        )?;
        Ok((scene, pr, summary, run))
    }
}

/// The physics the native side and the peer do not share, stated.
fn differences(peer: Peer, law: BondLawKind) -> Vec<&'static str> {
    let mut d = vec![
        "tangential history: native carries the shear force and rotates it with the contact plane and the mean spin; LAMMPS linear_history stores the displacement and rotates/rescales it",
        "orientation update: native exponential map per step; LAMMPS richardson iteration (O(dt^3) apart)",
    ];
    match (peer, law) {
        (Peer::Lammps, BondLawKind::Pfc) => d.push(
            "bond law: native PFC parallel bond (incremental, separate tension/shear criteria, Eqs. 4-5) vs bpm/rotational (total form, summed criterion B = Fr/Fcr + |Fs|/Fcs + |Tb|/Tcb + |Tt|/Tct >= 1): the same elastic stiffnesses, earlier failure under mixed load in LAMMPS",
        ),
        (Peer::LammpsDebian, _) => {
            d.push("damping: Debian LAMMPS 7Jan2022 has no coeff_restitution; damping mass_velocity with gamman = 2 beta sqrt(kn / m_eff) gives the same c_n")
        }
        (Peer::Liggghts, _) => d.push(
            "LIGGGHTS hooke/stiffness: the top wall is a moving mesh; gamman per effective mass gives the same c_n",
        ),
        _ => {}
    }
    d
}

fn fmt(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.4e}"))
}

pub fn run(a: ValidateArgs) -> anyhow::Result<()> {
    if a.ranks == 0 || (a.ranks > 1 && a.peer != Peer::Lammps) {
        anyhow::bail!(
            "ranks = {}: valid values are 1, or >= 2 with --peer lammps (MPI runs use LAMMPS BPM)",
            a.ranks
        );
    }
    // a missing peer fails before anything is written
    peers::find_executable(a.peer)?;
    let mut params = peer_params(&a.run, a.peer, default_strain(a.peer))?;
    if a.run.output_interval.is_none() {
        params.compression.output_strain_interval = VALIDATION_ROW_STRAIN;
    }
    params.compression.bond_stress_strains.clear();
    let packing = Packing::load(&a.packing)?;
    let source = a.packing.display().to_string();
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let law = params.bond.law;
    println!(
        "validate: native ({}) vs {} on {} to strain {}",
        law.name(),
        a.peer.name(),
        source,
        params.compression.strain_max
    );

    let (scene, pr, summary, run) = dispatch(
        &params,
        BothSides {
            packing: &packing,
            source: &source,
            params: &params,
            peer: a.peer,
            ranks: a.ranks,
            out: &a.out,
            quiet: a.run.quiet,
        },
    )?;
    let native = Curve::of_rows(&run.rows);
    let peer = pr.curve;
    let sopts = params.analysis.strength_options();
    let broken_strains: Vec<f64> = [0.05, 0.1, 0.15, 0.2, 0.3, 0.5]
        .into_iter()
        .filter(|&e| e <= params.compression.strain_max + 1e-12)
        .collect();
    let m = compare(
        &native,
        &peer,
        &sopts,
        &broken_strains,
        (summary.wall_seconds, pr.wall_seconds),
    );
    let bpm_matched = a.peer == Peer::Lammps && law == BondLawKind::Bpm;
    let cs = checks(&m, bpm_matched, law == BondLawKind::Central);
    let pass = cs.iter().all(|c| c.pass);

    let fig = Figure::new(
        format!("native {} vs {}", law.name(), a.peer.name()),
        "axial strain eps_zz",
        "stress sigma_zz (Pa)",
    )
    .with(Series::new(
        format!("native ({})", law.name()),
        native
            .strain
            .iter()
            .copied()
            .zip(native.stress.iter().copied())
            .collect(),
        SeriesStyle::Line,
    ))
    .with(Series::new(
        a.peer.name(),
        peer.strain
            .iter()
            .copied()
            .zip(peer.stress.iter().copied())
            .collect(),
        SeriesStyle::Line,
    ))
    .note(format!(
        "E rel diff {}  NRMSE {}  sigma_c rel diff {}",
        fmt(m.e_rel_diff),
        fmt(m.nrmse),
        fmt(m.sigma_c_rel_diff)
    ));
    let plots = save(&fig, &a.out.join("overlay"));
    let report = Report {
        program: shsdem::io::program_version(),
        peer: a.peer.name(),
        peer_command: pr.command.clone(),
        ranks: a.ranks,
        bond_law: law.name(),
        packing: source,
        n: scene.n(),
        bonds: scene.bonds.len(),
        dt: scene.dt,
        steps: scene.steps,
        metrics: &m,
        checks: &cs,
        pass,
        differences: differences(a.peer, law),
        params: &params,
    };
    shsdem::io::write_json(&a.out.join("metrics.json"), &report)?;

    println!(
        "metric                      native        {:<13} rel diff",
        a.peer.name()
    );
    println!(
        "E (Pa)                      {:<13} {:<13} {}",
        fmt(m.e_native),
        fmt(m.e_peer),
        fmt(m.e_rel_diff)
    );
    println!(
        "first failure strain        {:<13} {:<13} {}",
        fmt(m.first_failure_native),
        fmt(m.first_failure_peer),
        fmt(m.first_failure_rel_diff)
    );
    println!(
        "sigma_c (Pa)                {:<13} {:<13} {}",
        fmt(m.sigma_c_native),
        fmt(m.sigma_c_peer),
        fmt(m.sigma_c_rel_diff)
    );
    println!(
        "NRMSE to strain {:.4}       {}",
        m.nrmse_strain_max,
        fmt(m.nrmse)
    );
    for b in &m.broken_at {
        println!(
            "broken bonds at {:.3}       {:<13} {}",
            b.strain, b.native, b.peer
        );
    }
    println!(
        "wall time (s)               {:<13.2} {:.2}",
        m.wall_seconds_native, m.wall_seconds_peer
    );
    for c in &cs {
        println!(
            "check {:<24} {} < {}: {}",
            c.metric,
            fmt(c.value),
            c.limit,
            if c.pass { "pass" } else { "FAIL" }
        );
    }
    match plots {
        Ok(p) => println!(
            "wrote {} and {}",
            a.out.join("metrics.json").display(),
            p[0].display()
        ),
        Err(e) => eprintln!("warning: overlay plot not written: {e}"),
    }
    if !pass {
        anyhow::bail!(
            "agreement beyond the tolerances (see {})",
            a.out.join("metrics.json").display()
        );
    }
    Ok(())
}
