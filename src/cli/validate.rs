//! `shsdem validate`: parse the options, call [`shsdem::peers::validate`],
//! print the native summary and the metrics; exit code non-zero beyond the
//! tolerances.

use super::compress::{RunOptions, Terminal, params_from, report};
use super::export::PeerArg;
use anyhow::Context;
use clap::Args;
use shsdem::experiment;
use shsdem::peers::{self, Peer, PeerProgress, PeerRun, PeerScene, validate};
use shsdem::shs::Packing;
use std::path::PathBuf;

#[derive(Args)]
pub struct ValidateArgs {
    /// Packing file written by `shsdem pack`.
    pub packing: PathBuf,
    /// Peer code: lammps (BPM wheel; native law bpm by default), lammps-debian or liggghts (central).
    #[arg(long, value_enum)]
    pub peer: PeerArg,
    /// Output directory: native/, <peer>/, metrics.json, overlay.png/svg.
    #[arg(long)]
    pub out: PathBuf,
    /// MPI ranks of the peer run (LAMMPS BPM only; the venv's mpirun).
    #[arg(long, default_value_t = 1)]
    pub ranks: usize,
    #[command(flatten)]
    pub run: RunOptions,
}

/// Prints the peer's start and wall time.
struct PeerLines;

impl PeerProgress for PeerLines {
    fn peer_started(&mut self, peer: Peer, scene: &PeerScene) {
        println!(
            "{}: N = {}, {} bonds, {} steps ...",
            peer.name(),
            scene.n(),
            scene.bonds.len(),
            scene.steps
        );
    }
    fn peer_finished(&mut self, peer: Peer, run: &PeerRun) {
        println!("{}: {:.1} s", peer.name(), run.wall_seconds);
    }
}

fn fmt(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.4e}"))
}

pub fn run(a: ValidateArgs) -> anyhow::Result<()> {
    let peer = Peer::from(a.peer);
    // a refused request or a missing peer fails before anything is written
    validate::preflight(peer, a.ranks)?;
    let base = params_from(&a.run, peer.default_strain())?;
    let law = a.run.chosen_law(&base);
    let params = validate::validation_params(base, peer, law, a.run.output_interval)?;
    let packing = Packing::load(&a.packing)?;
    let source = a.packing.display().to_string();
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    println!(
        "validate: native ({}) vs {} on {} to strain {}",
        params.bond.law().name(),
        peer.name(),
        source,
        params.compression.strain_max
    );
    let mut terminal = Terminal::new(a.run.quiet);
    let stop = terminal.stop();
    let request = validate::Request {
        packing: &packing,
        source: &source,
        params: &params,
        peer,
        ranks: a.ranks,
        out: &a.out,
    };
    let v = peers::validate(
        &request,
        experiment::RunOptions {
            progress: Some(&mut terminal),
            stop: Some(&stop),
            ..Default::default()
        },
        Some(&mut PeerLines),
    )?;
    report(&v.native, &a.out.join("native"))?;
    let Some(c) = v.comparison.as_ref() else {
        let why = match v.native.status() {
            experiment::RunStatus::Interrupted { .. } => {
                "interrupted: the native run was stopped by a signal"
            }
            _ => "the native run stopped early",
        };
        anyhow::bail!(
            "{why} (its outputs are in {}): nothing compared",
            a.out.join("native").display()
        );
    };
    let m = &c.report.metrics;
    println!(
        "metric                      native        {:<13} rel diff",
        peer.name()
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
    for ch in &c.report.checks {
        println!(
            "check {:<24} {} < {}: {}",
            ch.metric,
            fmt(ch.value),
            ch.limit,
            if ch.pass { "pass" } else { "FAIL" }
        );
    }
    match c.overlay.first() {
        Some(p) => println!("wrote {} and {}", c.metrics_file.display(), p.display()),
        None => {
            for w in &v.warnings {
                eprintln!("warning: {w}");
            }
        }
    }
    if !c.report.pass {
        anyhow::bail!(
            "agreement beyond the tolerances (see {})",
            c.metrics_file.display()
        );
    }
    Ok(())
}
