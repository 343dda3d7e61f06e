//! `shsdem bench peers`: the native solver beside LAMMPS BPM on one
//! exported scene, in one invocation, so that every ratio compares runs of
//! the same machine and moment.
//!
//! 1. **Per step, identical settings**: the paper's protocol (0.01 m/s, dt
//!    factor 0.6) to the bench strain, native `pfc` and `bpm` laws at 1 and
//!    2 threads against LAMMPS BPM at 1 and 2 MPI ranks (`shsdem validate`'s
//!    pipeline: the same scene, the peers' Coulomb rule); wall seconds and
//!    ns per particle-step of each, and their ratio.
//! 2. **Time to an answer**: each code with the cheapest settings the
//!    accuracy study found to keep E and sigma_c within 1 %
//!    (`--accuracy fast`: 0.02 m/s, dt factor 0.9). The native run stops
//!    once sigma_c is established; LAMMPS has no such rule and is run to
//!    the strain where the native run stopped (the most generous stop it
//!    could be given). E and sigma_c of each are compared with the same
//!    code's paper-protocol run of part 1 (1 thread). For the native side
//!    also the static tangent modulus (`shsdem modulus`; pfc only), timed
//!    with the specimen's preparation.
//!
//! Peer wall times are of the whole process (start, reading the data file,
//! the run); native ones of the stepping loop, as `summary.json` gives them.

use crate::error::{Error, Result};
use crate::experiment::params::{Accuracy, BondLawKind, Until};
use crate::experiment::{self, AnySpecimen, ExperimentParams, RunOptions};
use crate::io::{program_version, write_csv};
use crate::peers::compare::Curve;
use crate::peers::validate::{Request, validate, validation_params};
use crate::peers::{Peer, export_compression, run_peer};
use crate::shs::{Packing, SamplerConfig};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// What to run.
#[derive(Debug, Clone)]
pub struct PeerBenchOptions {
    /// Final strain of the paper-protocol runs (past sigma_c: 0.2 at
    /// (0.3, 0.13), N = 2048).
    pub strain_max: f64,
    /// Native threads = LAMMPS ranks of part 1.
    pub threads: Vec<usize>,
    /// Native bond laws (each beside LAMMPS BPM).
    pub laws: Vec<BondLawKind>,
}

/// One row of the CSV: a native run and a LAMMPS run of one scene.
#[derive(Debug, Clone, Serialize)]
pub struct PeerBenchRow {
    pub program: String,
    /// "per step" | "time to answer" | "static tangent".
    pub part: &'static str,
    /// Native bond law (LAMMPS runs bpm/rotational with its coefficients).
    pub law: &'static str,
    /// paper | fast.
    pub protocol: &'static str,
    /// Native threads = LAMMPS MPI ranks.
    pub threads: usize,
    pub n: usize,
    pub bonds: usize,
    /// Strain each run ended at.
    pub strain_native: f64,
    pub strain_peer: f64,
    pub steps_native: u64,
    pub steps_peer: u64,
    /// Wall seconds (native: stepping loop; peer: process).
    pub seconds_native: f64,
    pub seconds_peer: f64,
    pub ns_per_particle_step_native: f64,
    pub ns_per_particle_step_peer: f64,
    /// seconds_peer / seconds_native (> 1: native faster).
    pub peer_over_native: f64,
    /// E (Pa) and sigma_c (Pa) of each run, by the native rules.
    pub e_native: Option<f64>,
    pub e_peer: Option<f64>,
    pub sigma_c_native: Option<f64>,
    pub sigma_c_peer: Option<f64>,
    /// Relative errors against the same code's paper-protocol run (time to
    /// answer rows; empty for the paper rows themselves).
    pub e_error_native: Option<f64>,
    pub e_error_peer: Option<f64>,
    pub sigma_c_error_native: Option<f64>,
    pub sigma_c_error_peer: Option<f64>,
}

fn ns(seconds: f64, n: usize, steps: u64) -> f64 {
    seconds * 1e9 / (n as f64 * steps.max(1) as f64)
}

fn rel(v: Option<f64>, reference: Option<f64>) -> Option<f64> {
    match (v, reference) {
        (Some(v), Some(r)) if r != 0.0 => Some(v / r - 1.0),
        _ => None,
    }
}

/// One code's run in a row: where it ended, its cost and its readings.
struct Side {
    /// Strain reached.
    strain: f64,
    /// Steps run (0: no time stepping, the static tangent).
    steps: u64,
    /// Wall seconds.
    seconds: f64,
    /// E and sigma_c, Pa, by the native rules.
    e: Option<f64>,
    sigma_c: Option<f64>,
}

impl Side {
    /// ns per particle-step (NaN without steps).
    fn ns(&self, n: usize) -> f64 {
        if self.steps == 0 {
            f64::NAN
        } else {
            ns(self.seconds, n, self.steps)
        }
    }
}

/// What a row is: part, native law, protocol, threads, N and bonds.
struct RowKind {
    part: &'static str,
    law: &'static str,
    protocol: &'static str,
    threads: usize,
    n: usize,
    bonds: usize,
}

impl PeerBenchRow {
    /// The row of a native and a peer run; errors against `reference` (the
    /// same codes' paper-protocol row) where given.
    fn new(k: RowKind, native: Side, peer: Side, reference: Option<&PeerBenchRow>) -> Self {
        let err = |v: Option<f64>, pick: fn(&PeerBenchRow) -> Option<f64>| {
            reference.and_then(|r| rel(v, pick(r)))
        };
        PeerBenchRow {
            program: program_version(),
            part: k.part,
            law: k.law,
            protocol: k.protocol,
            threads: k.threads,
            n: k.n,
            bonds: k.bonds,
            strain_native: native.strain,
            strain_peer: peer.strain,
            steps_native: native.steps,
            steps_peer: peer.steps,
            seconds_native: native.seconds,
            seconds_peer: peer.seconds,
            ns_per_particle_step_native: native.ns(k.n),
            ns_per_particle_step_peer: peer.ns(k.n),
            peer_over_native: peer.seconds / native.seconds,
            e_native: native.e,
            e_peer: peer.e,
            sigma_c_native: native.sigma_c,
            sigma_c_peer: peer.sigma_c,
            e_error_native: err(native.e, |r| r.e_native),
            e_error_peer: err(peer.e, |r| r.e_peer),
            sigma_c_error_native: err(native.sigma_c, |r| r.sigma_c_native),
            sigma_c_error_peer: err(peer.sigma_c, |r| r.sigma_c_peer),
        }
    }
}

/// The benchmark's packing: `packing`, or N = 2048 (256 quick) at
/// (0.3, 0.13), seed 1, sampled here.
pub fn bench_packing(packing: Option<&Path>, quick: bool) -> Result<(Packing, String)> {
    if let Some(p) = packing {
        return Ok((Packing::load(p)?, p.display().to_string()));
    }
    let cfg = SamplerConfig {
        n: if quick { 256 } else { 2048 },
        phi: 0.3,
        tau: 0.13,
        seed: if quick { 3 } else { 1 },
        passes: if quick { 1000 } else { 3000 },
        ..Default::default()
    };
    eprintln!(
        "sampling the benchmark packing (N = {}, phi = 0.3, tau = 0.13, seed {}, {} passes)...",
        cfg.n, cfg.seed, cfg.passes
    );
    let sample = crate::shs::sample(&cfg, |_| {})?;
    let source = format!(
        "sampled (N = {}, (0.3, 0.13), seed {}, {} passes)",
        cfg.n, cfg.seed, cfg.passes
    );
    Ok((Packing::from_sample(&cfg, &sample)?, source))
}

/// Run the benchmark on `packing` with work directories under `work`;
/// returns the rows (also printed as they come).
pub fn run_peer_bench(
    packing: &Packing,
    source: &str,
    opts: &PeerBenchOptions,
    work: &Path,
) -> Result<Vec<PeerBenchRow>> {
    let mut rows = Vec::new();
    let strengths = ExperimentParams::default().analysis.strength_options();
    for &law in &opts.laws {
        let mut base = ExperimentParams::default();
        base.bond = base.bond.with_law(law);
        base.compression.strain_max = opts.strain_max;
        Accuracy::Paper.apply(&mut base);
        // 1. per step, the paper's protocol, every thread count
        // the readings of the first (1 thread) paper-protocol pair
        let mut reference: Option<PeerBenchRow> = None;
        for &t in &opts.threads {
            let mut p = validation_params(base.clone(), Peer::Lammps, Some(law), None)?;
            p.solver.threads = t;
            let out = work.join(format!("per-step-{}-t{t}", law.name()));
            let v = validate(
                &Request {
                    packing,
                    source,
                    params: &p,
                    peer: Peer::Lammps,
                    ranks: t,
                    out: &out,
                },
                RunOptions::default(),
                None,
            )?;
            let native = Curve::of_rows(&v.native.run.rows);
            let peer = &v.peer_run.curve;
            let (n, steps) = (v.scene.n(), v.native.summary.steps);
            // what LAMMPS ran (`run ${steps}`; its rows are every steps_per_row)
            let peer_steps = v.scene.steps;
            let row = PeerBenchRow::new(
                RowKind {
                    part: "per step",
                    law: law.name(),
                    protocol: "paper",
                    threads: t,
                    n,
                    bonds: v.scene.bonds.len(),
                },
                Side {
                    strain: v.native.summary.strain_reached,
                    steps,
                    seconds: v.native.summary.wall_seconds,
                    e: native.modulus(),
                    sigma_c: native.strength(&strengths),
                },
                Side {
                    strain: *peer.strain.last().unwrap_or(&0.0),
                    steps: peer_steps,
                    seconds: v.peer_run.wall_seconds,
                    e: peer.modulus(),
                    sigma_c: peer.strength(&strengths),
                },
                None,
            );
            if reference.is_none() {
                reference = Some(row.clone());
            }
            print_row(&row);
            rows.push(row);
        }
        let reference = reference.ok_or_else(|| Error::Other("no thread count to run".into()))?;

        // 2. time to an answer: the fast protocol, the native run stopped
        // at failure, LAMMPS run to where it stopped
        let mut fast = validation_params(base.clone(), Peer::Lammps, Some(law), None)?;
        Accuracy::Fast.apply(&mut fast);
        fast.solver.threads = 1;
        let out = work.join(format!("fast-{}", law.name()));
        let native = experiment::run(
            packing,
            source,
            &fast,
            &out.join("native"),
            RunOptions::default(),
        )?;
        let stop = native.summary.strain_reached;
        let mut to_stop = fast.clone();
        to_stop.compression.until = Until::StrainMax;
        to_stop.compression.strain_max = stop;
        let peer_dir = out.join(Peer::Lammps.name());
        let (scene, _) = export_compression(packing, source, &to_stop, Peer::Lammps, &peer_dir)?;
        let peer_run = run_peer(Peer::Lammps, &peer_dir, &scene, 1)?;
        let nc = Curve::of_rows(&native.run.rows);
        let peer = &peer_run.curve;
        let n = scene.n();
        let peer_steps = scene.steps;
        let peer_side = || Side {
            strain: *peer.strain.last().unwrap_or(&0.0),
            steps: peer_steps,
            seconds: peer_run.wall_seconds,
            e: peer.modulus(),
            sigma_c: peer.strength(&strengths),
        };
        let kind = |part, protocol| RowKind {
            part,
            law: law.name(),
            protocol,
            threads: 1,
            n,
            bonds: scene.bonds.len(),
        };
        let row = PeerBenchRow::new(
            kind("time to answer", "fast"),
            Side {
                strain: stop,
                steps: native.summary.steps,
                seconds: native.summary.wall_seconds,
                e: nc.modulus(),
                sigma_c: nc.strength(&strengths),
            },
            peer_side(),
            Some(&reference),
        );
        print_row(&row);
        rows.push(row);

        // the static tangent (pfc only): E without time stepping
        if law == BondLawKind::Pfc {
            let t0 = Instant::now();
            let spec = AnySpecimen::prepare(packing, &fast)?;
            let AnySpecimen::Pfc(spec) = spec else {
                return Err(Error::Other("the static modulus needs the pfc law".into()));
            };
            let sopts = crate::statics::StaticsOptions {
                // only the tangent is wanted: the load path is cut to one step
                max_strain: 1e-9,
                ..Default::default()
            };
            let m = crate::statics::specimen_modulus(&spec, &sopts)
                .map_err(|e| Error::Other(format!("static modulus: {e}")))?;
            let seconds = t0.elapsed().as_secs_f64() - (m.seconds - m.seconds_tangent);
            // beside LAMMPS's fast run (its time and readings)
            let row = PeerBenchRow::new(
                kind("static tangent", "static"),
                Side {
                    strain: 0.0,
                    steps: 0,
                    seconds,
                    e: Some(m.tangent_modulus),
                    sigma_c: None,
                },
                peer_side(),
                Some(&reference),
            );
            print_row(&row);
            rows.push(row);
        }
    }
    Ok(rows)
}

fn print_row(r: &PeerBenchRow) {
    let pct = |e: Option<f64>| e.map_or("-".into(), |e| format!("{:+.2} %", 100.0 * e));
    println!(
        "{:<15} {:<4} {:<6} {} thr: native {:8.2} s, LAMMPS {:8.2} s, ratio {:5.2}x; E err {} / {}, sigma_c err {} / {}",
        r.part,
        r.law,
        r.protocol,
        r.threads,
        r.seconds_native,
        r.seconds_peer,
        r.peer_over_native,
        pct(r.e_error_native),
        pct(r.e_error_peer),
        pct(r.sigma_c_error_native),
        pct(r.sigma_c_error_peer)
    );
}

/// `shsdem bench peers`: sample or load the packing, run, write `out`
/// (CSV) with the runs' directories under `out` with `.runs` appended.
pub fn run(out: &Path, quick: bool, packing: Option<&Path>) -> Result<()> {
    crate::peers::validate::preflight(Peer::Lammps, 1)?;
    let (p, source) = bench_packing(packing, quick)?;
    let opts = if quick {
        PeerBenchOptions {
            strain_max: 0.1,
            threads: vec![1],
            laws: vec![BondLawKind::Pfc],
        }
    } else {
        PeerBenchOptions {
            strain_max: 0.2,
            threads: vec![1, 2],
            laws: vec![BondLawKind::Pfc, BondLawKind::Bpm],
        }
    };
    let mut work = out.as_os_str().to_owned();
    work.push(".runs");
    let work = std::path::PathBuf::from(work);
    println!(
        "peer benchmark: N = {}, {source}, to strain {} (paper protocol), threads {:?}; runs in {}",
        p.n,
        opts.strain_max,
        opts.threads,
        work.display()
    );
    let rows = run_peer_bench(&p, &source, &opts, &work)?;
    write_csv(out, &rows)?;
    println!("wrote {}", out.display());
    Ok(())
}
