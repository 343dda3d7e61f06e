//! The cross-code validation as one call ([`validate`]): one prepared
//! specimen, its scene exported and run by the peer first (a missing or
//! failing peer stops before the long native run), then compressed
//! natively; the curves compared, the tolerances checked, the differences
//! in physics stated, `metrics.json` and an overlay plot written. Also the
//! peer policy: which parameters a run beside a peer uses.

use super::Peer;
use super::compare::{Check, Curve, Metrics, checks, compare};
use super::export::{export, header};
use super::run::{PeerRun, find_executable};
use super::scene::PeerScene;
use crate::dem::CoulombNormal;
use crate::error::{Error, Result};
use crate::experiment::params::{BondLawKind, ExperimentParams};
use crate::experiment::pipeline::{Outcome, RunOptions, run_specimen};
use crate::experiment::{AnySpecimen, RunStatus};
use crate::io::{program_version, write_json};
use crate::report::plots::{Figure, Series, SeriesStyle, save};
use crate::shs::Packing;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Validation rows every 1e-4 of strain (the first-failure resolution).
pub const VALIDATION_ROW_STRAIN: f64 = 1e-4;

/// Strains at which the broken bonds of both codes are reported (those up
/// to the final strain).
pub const BROKEN_AT_STRAINS: [f64; 6] = [0.05, 0.1, 0.15, 0.2, 0.3, 0.5];

/// The experiment parameters of a run beside `peer`: `base` with the
/// peers' Coulomb bound (the total normal force, dashpot included) and the
/// bond law `law`, or the peer's matching law when `law` is `None`;
/// refused when the peer cannot run that law.
pub fn peer_params(
    mut base: ExperimentParams,
    peer: Peer,
    law: Option<BondLawKind>,
) -> Result<ExperimentParams> {
    super::export::one_speed(&base)?;
    base.contact.linear_mut().coulomb_normal = CoulombNormal::Total;
    base.bond = base.bond.with_law(law.unwrap_or(peer.matching_law()));
    if !peer.supports(base.bond.law()) {
        return Err(Error::Other(format!(
            "bond_law {} cannot run in {}: use --bond-law {} (valid for this peer)",
            base.bond.law().name(),
            peer.name(),
            peer.matching_law().name()
        )));
    }
    Ok(base)
}

/// [`peer_params`] for a validation: rows every `row_strain` (default
/// [`VALIDATION_ROW_STRAIN`]) and no bond-stress tables.
pub fn validation_params(
    base: ExperimentParams,
    peer: Peer,
    law: Option<BondLawKind>,
    row_strain: Option<f64>,
) -> Result<ExperimentParams> {
    let mut p = peer_params(base, peer, law)?;
    p.compression.output_strain_interval = row_strain.unwrap_or(VALIDATION_ROW_STRAIN);
    p.compression.bond_stress_strains.clear();
    Ok(p)
}

/// Refuse a request the peer cannot serve before anything is written:
/// MPI ranks (> 1 only with LAMMPS BPM) and the peer's binary.
pub fn preflight(peer: Peer, ranks: usize) -> Result<()> {
    if ranks == 0 || (ranks > 1 && peer != Peer::Lammps) {
        return Err(Error::Other(format!(
            "ranks = {ranks}: valid values are 1, or >= 2 with --peer lammps (MPI runs use LAMMPS BPM)"
        )));
    }
    let exe = find_executable(peer)?;
    if peer == Peer::Lammps {
        super::run::check_lammps_bpm(&exe)?;
    }
    Ok(())
}

/// The physics the native side and the peer do not share, stated.
pub fn differences(peer: Peer, law: BondLawKind) -> Vec<&'static str> {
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

/// Reports of the peer's side of a validation (the native side reports
/// through [`crate::experiment::Progress`]).
pub trait PeerProgress {
    /// The scene is exported; the peer starts.
    fn peer_started(&mut self, _peer: Peer, _scene: &PeerScene) {}
    /// The peer finished.
    fn peer_finished(&mut self, _peer: Peer, _run: &PeerRun) {}
}

/// One validation: a packing beside a peer.
pub struct Request<'a> {
    /// The packing.
    pub packing: &'a Packing,
    /// Where it came from (recorded in the outputs).
    pub source: &'a str,
    /// The parameters (see [`validation_params`]).
    pub params: &'a ExperimentParams,
    /// The peer code.
    pub peer: Peer,
    /// MPI ranks of the peer run (LAMMPS BPM only).
    pub ranks: usize,
    /// Output directory: `native/`, `<peer>/`, `metrics.json`, `overlay.png/svg`.
    pub out: &'a Path,
}

/// `metrics.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Program and version.
    pub program: String,
    /// Peer name.
    pub peer: &'static str,
    /// The command that ran the peer.
    pub peer_command: String,
    /// MPI ranks of the peer.
    pub ranks: usize,
    /// Native bond law.
    pub bond_law: &'static str,
    /// Packing source.
    pub packing: String,
    /// Spheres.
    pub n: usize,
    /// Bonds.
    pub bonds: usize,
    /// Time step, s.
    pub dt: f64,
    /// Steps of both runs.
    pub steps: u64,
    /// The agreement metrics.
    pub metrics: Metrics,
    /// The tolerances of this (peer, law) pair and whether they hold.
    pub checks: Vec<Check>,
    /// Every check passes.
    pub pass: bool,
    /// What the two sides do not share.
    pub differences: Vec<&'static str>,
    /// The parameters of both runs.
    pub params: ExperimentParams,
}

/// The comparison of a validation whose native run completed.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// `metrics.json` as written.
    pub report: Report,
    /// Its path.
    pub metrics_file: PathBuf,
    /// The overlay plot's files (PNG first); empty when it could not be
    /// written (then a warning says why).
    pub overlay: Vec<PathBuf>,
}

/// What a validation produced.
#[derive(Debug, Clone)]
pub struct Validation {
    /// The scene both codes ran.
    pub scene: PeerScene,
    /// The peer's run.
    pub peer_run: PeerRun,
    /// The native run (in `out/native`).
    pub native: Outcome,
    /// `None` when the native run stopped early (nothing is compared).
    pub comparison: Option<Comparison>,
    /// What went wrong without stopping the validation.
    pub warnings: Vec<String>,
}

/// Run the peer and the native solver on one specimen of `request.packing`
/// and compare (see the module docs). Errors: a refused request
/// ([`preflight`]), a bad packing, a failing peer, I/O.
pub fn validate(
    request: &Request<'_>,
    options: RunOptions<'_>,
    mut peer_progress: Option<&mut (dyn PeerProgress + Send)>,
) -> Result<Validation> {
    let Request {
        packing,
        source,
        params,
        peer,
        ranks,
        out,
    } = *request;
    preflight(peer, ranks)?;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let specimen = AnySpecimen::prepare(packing, params)?;
    let scene = PeerScene::of_any(&specimen, params);
    let peer_dir = out.join(peer.name());
    export(&scene, peer, &peer_dir, &header(packing, source, params))?;
    if let Some(p) = peer_progress.as_mut() {
        p.peer_started(peer, &scene);
    }
    // a signal stops the peer at once (it ran to its end, then a 0-step
    // native run was reported)
    let peer_run = super::run::run_peer_until(peer, &peer_dir, &scene, ranks, options.stop)?;
    if let Some(p) = peer_progress.as_mut() {
        p.peer_finished(peer, &peer_run);
    }
    if options
        .stop
        .is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed))
    {
        return Err(Error::Other(format!(
            "interrupted: stopped by a signal after the {} run, before the native one",
            peer.name()
        )));
    }
    let native = run_specimen(
        specimen,
        packing,
        source,
        params,
        &out.join("native"),
        options,
    )?;
    let mut warnings = Vec::new();
    let comparison = match native.status() {
        RunStatus::Completed => Some(compare_runs(
            request,
            &scene,
            &peer_run,
            &native,
            &mut warnings,
        )?),
        RunStatus::Interrupted { .. } | RunStatus::Unstable { .. } => None,
    };
    Ok(Validation {
        scene,
        peer_run,
        native,
        comparison,
        warnings,
    })
}

/// Metrics, checks, overlay plot and `metrics.json` of two finished runs.
fn compare_runs(
    request: &Request<'_>,
    scene: &PeerScene,
    peer_run: &PeerRun,
    native: &Outcome,
    warnings: &mut Vec<String>,
) -> Result<Comparison> {
    let Request {
        source,
        params,
        peer,
        ranks,
        out,
        ..
    } = *request;
    let law = params.bond.law();
    let native_curve = Curve::of_rows(&native.run.rows);
    let peer_curve = &peer_run.curve;
    let broken_strains: Vec<f64> = BROKEN_AT_STRAINS
        .into_iter()
        .filter(|&e| e <= params.compression.strain_max + 1e-12)
        .collect();
    let metrics = compare(
        &native_curve,
        peer_curve,
        &params.analysis.strength_options(),
        &broken_strains,
        (native.summary.wall_seconds, peer_run.wall_seconds),
    );
    let bpm_matched = peer == Peer::Lammps && law == BondLawKind::Bpm;
    let checks = checks(&metrics, bpm_matched, law == BondLawKind::Central);
    let pass = checks.iter().all(|c| c.pass);
    let overlay = match save(
        &overlay_figure(&native_curve, peer_curve, peer, law, &metrics),
        &out.join("overlay"),
    ) {
        Ok(files) => files.to_vec(),
        Err(e) => {
            warnings.push(format!("overlay plot not written: {e}"));
            Vec::new()
        }
    };
    let report = Report {
        program: program_version(),
        peer: peer.name(),
        peer_command: peer_run.command.clone(),
        ranks,
        bond_law: law.name(),
        packing: source.to_string(),
        n: scene.n(),
        bonds: scene.bonds.len(),
        dt: scene.dt,
        steps: scene.steps,
        metrics,
        checks,
        pass,
        differences: differences(peer, law),
        params: params.clone(),
    };
    let metrics_file = out.join("metrics.json");
    write_json(&metrics_file, &report)?;
    Ok(Comparison {
        report,
        metrics_file,
        overlay,
    })
}

fn fmt(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.4e}"))
}

/// Both stress-strain curves in one figure, the headline metrics noted.
fn overlay_figure(
    native: &Curve,
    peer_curve: &Curve,
    peer: Peer,
    law: BondLawKind,
    m: &Metrics,
) -> Figure {
    let points = |c: &Curve| -> Vec<(f64, f64)> {
        c.strain
            .iter()
            .copied()
            .zip(c.stress.iter().copied())
            .collect()
    };
    Figure::new(
        format!("native {} vs {}", law.name(), peer.name()),
        "axial strain eps_zz",
        "stress sigma_zz (Pa)",
    )
    .with(Series::new(
        format!("native ({})", law.name()),
        points(native),
        SeriesStyle::Line,
    ))
    .with(Series::new(
        peer.name(),
        points(peer_curve),
        SeriesStyle::Line,
    ))
    .note(format!(
        "E rel diff {}  NRMSE {}  sigma_c rel diff {}",
        fmt(m.e_rel_diff),
        fmt(m.nrmse),
        fmt(m.sigma_c_rel_diff)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peer_policy_sets_the_peers_rules_and_refuses_what_a_peer_cannot_run() {
        let base = ExperimentParams::default();
        assert_eq!(base.contact.linear().coulomb_normal, CoulombNormal::Elastic);
        for peer in [Peer::Lammps, Peer::LammpsDebian, Peer::Liggghts] {
            let p = peer_params(base.clone(), peer, None).unwrap();
            assert_eq!(p.contact.linear().coulomb_normal, CoulombNormal::Total);
            assert_eq!(p.bond.law(), peer.matching_law());
        }
        let p = peer_params(base.clone(), Peer::Lammps, Some(BondLawKind::Pfc)).unwrap();
        assert_eq!(p.bond.law(), BondLawKind::Pfc);
        let e = peer_params(base.clone(), Peer::Liggghts, Some(BondLawKind::Bpm))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("bond_law bpm") && e.contains("--bond-law central"),
            "{e}"
        );
        let v = validation_params(base.clone(), Peer::Lammps, None, None).unwrap();
        assert_eq!(v.compression.output_strain_interval, VALIDATION_ROW_STRAIN);
        assert!(v.compression.bond_stress_strains.is_empty());
        let v = validation_params(base, Peer::Lammps, None, Some(5e-4)).unwrap();
        assert_eq!(v.compression.output_strain_interval, 5e-4);
    }

    #[test]
    fn preflight_refuses_ranks_a_peer_cannot_use() {
        for (peer, ranks) in [
            (Peer::Lammps, 0),
            (Peer::Liggghts, 2),
            (Peer::LammpsDebian, 4),
        ] {
            let e = preflight(peer, ranks).unwrap_err().to_string();
            assert!(e.contains(&format!("ranks = {ranks}")), "{e}");
        }
    }

    #[test]
    fn differences_name_the_bond_law_only_where_it_differs() {
        let text = |peer, law| differences(peer, law).join(" ");
        assert!(text(Peer::Lammps, BondLawKind::Pfc).contains("summed criterion"));
        assert!(!text(Peer::Lammps, BondLawKind::Bpm).contains("summed criterion"));
        assert!(text(Peer::LammpsDebian, BondLawKind::Central).contains("coeff_restitution"));
        assert!(text(Peer::Liggghts, BondLawKind::Central).contains("moving mesh"));
    }
}
