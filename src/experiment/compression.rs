//! The uniaxial compression run: the top platen moves down at the wall
//! speed (or at a speed that varies with the strain: a ramped start,
//! [`super::params::CompressionParams::start_ramp_strain`], or a faster
//! consolidation after the failure, [`super::params::Consolidation`]), the
//! bottom one is fixed; every output interval the probes
//! ([`super::probes`]) record a row of the curve, failures are collected as
//! events, and the stresses of all intact bonds are kept at requested
//! strains.
//!
//! Stress is the platen reaction over the cross-section: the force the
//! particles exert on the top wall plus the force on the spheres gripped by
//! the top platen (compression positive); the bottom platen's reaction is
//! recorded too (equal in a quasi-static test). Strain is the top wall's
//! travel (from its position) over the initial height H0, phi = N V_sphere
//! / (A H), with H = H0 - travel.

use super::params::{AnalysisParams, CompressionParams, ExperimentParams, Until, start_ramp_speed};
use super::probes::{
    AxialGauge, BondStressRow, Coordination, FailureCount, MechanicalEnergy, PlatenReactions,
    bond_stresses, travel_at,
};
use super::setup::{Member, Specimen};
use crate::analysis::compressive_strength_at_failure;
use crate::dem::laws::FailureMode;
use crate::dem::laws::{BondLaw, ContactLaw, LinearContact, ParallelBond};
use crate::dem::{FailureEvent, System, SystemState};
use crate::error::Error;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// The step and row schedule of a compression, computed once from the
/// protocol, the initial height and the time step: the native loop and the
/// peers' exported scenes run the same steps and write rows at the same
/// steps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Schedule {
    /// Time step, s.
    pub dt: f64,
    /// Steps to `strain_max` (rounded up).
    pub steps_total: u64,
    /// Steps between rows (`output_strain_interval`, rounded, at least 1).
    pub steps_per_row: u64,
    /// The final strain (the protocol's `strain_max`).
    pub strain_max: f64,
}

impl Schedule {
    /// The schedule of `protocol` on a specimen of initial height `height`
    /// (m) stepped with `dt` (s).
    pub fn new(protocol: &CompressionParams, height: f64, dt: f64) -> Self {
        let v = protocol.wall_speed;
        Self {
            dt,
            steps_total: (protocol.strain_max * height / (v * dt)).ceil() as u64,
            steps_per_row: ((protocol.output_strain_interval * height / (v * dt)).round() as u64)
                .max(1),
            strain_max: protocol.strain_max,
        }
    }

    /// The fraction of the run done at `row`, by strain (a two-speed run,
    /// [`super::params::Consolidation`], takes fewer steps than
    /// `steps_total`), in [0, 1].
    pub fn progress(&self, row: &CurveRow) -> f64 {
        (row.strain / self.strain_max).clamp(0.0, 1.0)
    }

    /// The schedule of `protocol` on a prepared specimen.
    pub fn of<B: BondLaw, C: ContactLaw>(
        spec: &Specimen<B, C>,
        protocol: &CompressionParams,
    ) -> Self {
        Self::new(protocol, spec.info.height, spec.sim.dt())
    }
}

/// One row of `curve.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurveRow {
    /// Steps done.
    pub step: u64,
    /// Time, s.
    pub time: f64,
    /// Axial strain eps_zz (compression positive).
    pub strain: f64,
    /// sigma_zz at the top (moving) platen, Pa, compression positive.
    pub stress: f64,
    /// sigma_zz at the bottom (fixed) platen, Pa.
    pub stress_bottom: f64,
    /// Volume fraction N V_sphere / (A H).
    pub phi: f64,
    /// Cohesive coordination number 2 (intact bonds) / N.
    pub z_c: f64,
    /// Intact bonds.
    pub bonds: usize,
    /// Bonds broken in tension so far.
    pub broken_tension: usize,
    /// Bonds broken in shear so far.
    pub broken_shear: usize,
    /// Touching sphere-sphere contacts.
    pub contacts: usize,
    /// Kinetic energy (translation + rotation), J.
    pub kinetic_energy: f64,
    /// Elastic energy in bonds and contacts, J.
    pub elastic_energy: f64,
}

/// One row of `events.csv`: a bond failure.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct EventRow {
    /// Step.
    pub step: u64,
    /// Time, s.
    pub time: f64,
    /// Axial strain at the failure.
    pub strain: f64,
    /// Bond index.
    pub bond: usize,
    /// First particle (its index in the packing).
    pub i: usize,
    /// Second particle (its index in the packing).
    pub j: usize,
    /// "tension" or "shear".
    pub mode: String,
    /// Contact point, m.
    pub x: f64,
    pub y: f64,
    pub z: f64,
    /// Eq. 4 at failure, Pa.
    pub sigma_t_max: f64,
    /// Eq. 5 at failure, Pa.
    pub sigma_s_max: f64,
    /// The law's largest load over strength at failure (>= 1; bpm: B).
    pub utilisation: f64,
    /// The criterion reached, in the law's words (pfc `tensile_stress_eq4`
    /// or `shear_stress_eq5`; bpm `summed_normal`, `summed_shear`,
    /// `summed_bending` or `summed_twist`, the dominant term of B).
    pub criterion: String,
    /// Elastic energy released, J.
    pub energy: f64,
}

/// The bond stresses at one requested strain.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BondStressSnapshot {
    /// Requested strain.
    pub target_strain: f64,
    /// Strain of the row where it was taken (within one output interval).
    pub strain: f64,
    /// Step.
    pub step: u64,
    /// Every intact bond.
    pub rows: Vec<BondStressRow>,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "lowercase")]
pub enum RunStatus {
    /// Reached `strain_max`.
    Completed,
    /// Stopped from outside (Ctrl-C, SIGTERM).
    Interrupted { reason: String },
    /// A stability check fired.
    Unstable { reason: String },
}

/// Everything a run measured.
#[derive(Debug, Clone)]
pub struct CompressionRun {
    /// The curve.
    pub rows: Vec<CurveRow>,
    /// Every failure.
    pub events: Vec<EventRow>,
    /// Bond stresses at the requested strains reached.
    pub snapshots: Vec<BondStressSnapshot>,
    /// How it ended.
    pub status: RunStatus,
    /// Steps done.
    pub steps: u64,
    /// Time step, s.
    pub dt: f64,
    /// Steps between rows.
    pub steps_per_row: u64,
    /// Wall-clock time of the stepping, s.
    pub wall_seconds: f64,
    /// Strain where the platen started to speed up for the consolidation
    /// (`compression.consolidation`); `None` for a one-speed run.
    pub consolidation_from: Option<f64>,
}

impl CompressionRun {
    /// Wall-clock ns per particle and step.
    pub fn ns_per_particle_step(&self, n: usize) -> f64 {
        if self.steps == 0 {
            return f64::NAN;
        }
        self.wall_seconds * 1e9 / (self.steps as f64 * n as f64)
    }
}

/// Called after every row and at every dump step of [`compress`]: the
/// loop's hook for what needs the solver state (dump frames, checkpoints).
pub trait Observer<B: BondLaw = ParallelBond, C: ContactLaw = LinearContact> {
    /// A new row (the last of `rows`); `sim` is the state it was measured on.
    fn row(&mut self, rows: &[CurveRow], sim: &System<C, B>);
    /// After a row (not the last of the run): whether to call
    /// [`Observer::checkpoint`] now.
    fn checkpoint_due(&mut self, _row: &CurveRow) -> bool {
        false
    }
    /// The loop's state and the system after a row, to continue the run
    /// later ([`compress_from`]).
    fn checkpoint(&mut self, _state: &LoopState, _sim: &System<C, B>) {}
    /// A dump step (every `dump_interval` steps when that is not 0);
    /// `packing_index` maps the spheres of `sim` to the packing's indices.
    fn frame(&mut self, _sim: &System<C, B>, _member: &[Member], _packing_index: &[usize]) {}
}

/// An observer that does nothing.
pub struct Silent;

impl<B: BondLaw, C: ContactLaw> Observer<B, C> for Silent {
    fn row(&mut self, _: &[CurveRow], _: &System<C, B>) {}
}

/// One row of the curve from the probes.
fn measure<B: BondLaw, C: ContactLaw>(
    spec: &Specimen<B, C>,
    gauge: &AxialGauge,
    broken: FailureCount,
) -> CurveRow {
    let sim = &spec.sim;
    let area = spec.info.area;
    let disp = gauge.displacement(sim);
    let platens = PlatenReactions::measure(sim, &spec.member);
    let network = Coordination::measure(sim);
    let energy = MechanicalEnergy::measure(sim);
    CurveRow {
        step: sim.step_count(),
        time: sim.time(),
        strain: gauge.strain(disp),
        stress: platens.top / area,
        stress_bottom: platens.bottom / area,
        phi: gauge.phi(disp),
        z_c: network.z_c,
        bonds: network.bonds,
        broken_tension: broken.tension,
        broken_shear: broken.shear,
        contacts: network.contacts,
        kinetic_energy: energy.kinetic,
        elastic_energy: energy.elastic,
    }
}

fn event_row(e: &FailureEvent, packing_index: &[usize], strain: f64, criterion: &str) -> EventRow {
    EventRow {
        step: e.step,
        time: e.time,
        strain,
        bond: e.bond,
        i: packing_index[e.i],
        j: packing_index[e.j],
        mode: match e.mode {
            FailureMode::Tension => "tension".into(),
            FailureMode::Shear => "shear".into(),
        },
        x: e.contact_point.x,
        y: e.contact_point.y,
        z: e.contact_point.z,
        sigma_t_max: e.sigma_t_max,
        sigma_s_max: e.sigma_s_max,
        utilisation: e.utilisation,
        criterion: criterion.to_string(),
        energy: e.energy,
    }
}

impl CurveRow {
    /// Bonds broken so far, in either mode.
    pub fn broken(&self) -> usize {
        self.broken_tension + self.broken_shear
    }
}

/// The columns of a curve the analysis reads.
pub struct CurveColumns {
    pub strain: Vec<f64>,
    /// Pa.
    pub stress: Vec<f64>,
    /// Volume fraction.
    pub phi: Vec<f64>,
    /// Bonds broken so far.
    pub broken: Vec<usize>,
}

impl CurveColumns {
    /// The columns of `rows`.
    pub fn of(rows: &[CurveRow]) -> Self {
        Self {
            strain: rows.iter().map(|r| r.strain).collect(),
            stress: rows.iter().map(|r| r.stress).collect(),
            phi: rows.iter().map(|r| r.phi).collect(),
            broken: rows.iter().map(CurveRow::broken).collect(),
        }
    }
}

/// Whether the default sigma_c reading of `rows` is final: a sustained
/// drop with failures was found and the curve reaches past its sustain
/// window, so no later row can change it (the rule returns the first such
/// drop, and the load floor is fixed once a bond has broken).
pub fn failure_established(rows: &[CurveRow], analysis: &AnalysisParams) -> bool {
    let CurveColumns {
        strain,
        stress,
        broken,
        ..
    } = CurveColumns::of(rows);
    let last = strain.last().copied().unwrap_or(0.0);
    match compressive_strength_at_failure(&strain, &stress, &broken, &analysis.strength_options()) {
        Ok(s) => s
            .drop_index
            .is_some_and(|i| s.drop_found && last >= strain[i] + analysis.drop_sustain_strain),
        Err(_) => false,
    }
}

/// Steps between two looks at the stop flag inside a row interval (a
/// fraction of a second at any size the CLI runs).
pub const STOP_CHECK_STEPS: u64 = 256;

fn interrupted() -> RunStatus {
    RunStatus::Interrupted {
        reason: "interrupted by a signal (Ctrl-C or SIGTERM)".into(),
    }
}

/// What the loop has measured so far: with the system's state, all a
/// resumed run needs to continue bit for bit.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LoopState {
    pub rows: Vec<CurveRow>,
    pub events: Vec<EventRow>,
    pub snapshots: Vec<BondStressSnapshot>,
    pub broken: FailureCount,
    /// Index of the next requested bond-stress strain.
    pub next_target: usize,
    /// Wall-clock time of the stepping so far, s.
    pub wall_seconds: f64,
    /// Strain of the row where the platen started to speed up for the
    /// consolidation ([`super::params::Consolidation`]); `None` before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub consolidation_from: Option<f64>,
}

/// Where a resumed run starts: the loop's state and the system's, as a
/// checkpoint saved them.
pub struct Resume<B: BondLaw, C: ContactLaw = LinearContact> {
    pub state: LoopState,
    pub system: SystemState<C::State, B::State>,
}

/// Compress the specimen to `strain_max` (or until `stop` is set or a
/// stability check fires; the measurements so far are returned either way).
pub fn compress<B: BondLaw, C: ContactLaw>(
    spec: &mut Specimen<B, C>,
    params: &ExperimentParams,
    stop: &AtomicBool,
    observer: &mut dyn Observer<B, C>,
) -> CompressionRun {
    let gauge = AxialGauge::new(&spec.info, &spec.sim);
    run_loop(spec, &gauge, params, stop, observer, None)
}

/// [`compress`], continuing from `resume`: the specimen must be the one
/// prepared from the same packing and parameters as the run that saved it
/// (its initial state fixes the gauge); its system is put in the saved
/// state (refused when it does not fit) and the loop goes on from the
/// saved row.
pub fn compress_from<B: BondLaw, C: ContactLaw>(
    spec: &mut Specimen<B, C>,
    params: &ExperimentParams,
    stop: &AtomicBool,
    observer: &mut dyn Observer<B, C>,
    resume: Resume<B, C>,
) -> crate::error::Result<CompressionRun> {
    // the gauge of the initial state, before the saved one replaces it
    let gauge = AxialGauge::new(&spec.info, &spec.sim);
    spec.sim.restore_state(resume.system)?;
    Ok(run_loop(
        spec,
        &gauge,
        params,
        stop,
        observer,
        Some(resume.state),
    ))
}

fn run_loop<B: BondLaw, C: ContactLaw>(
    spec: &mut Specimen<B, C>,
    gauge: &AxialGauge,
    params: &ExperimentParams,
    stop: &AtomicBool,
    observer: &mut dyn Observer<B, C>,
    resume: Option<LoopState>,
) -> CompressionRun {
    let c = &params.compression;
    let Schedule {
        dt,
        steps_total,
        steps_per_row,
        ..
    } = Schedule::of(spec, c);
    let mut targets: Vec<f64> = c
        .bond_stress_strains
        .iter()
        .copied()
        .filter(|&s| s <= c.strain_max)
        .collect();
    targets.sort_by(f64::total_cmp);
    targets.dedup();
    let resumed = resume.is_some();
    let mut ls = match resume {
        Some(state) => state,
        None => LoopState {
            rows: vec![measure(spec, gauge, FailureCount::default())],
            events: Vec::new(),
            snapshots: Vec::new(),
            broken: FailureCount::default(),
            next_target: 0,
            wall_seconds: 0.0,
            consolidation_from: None,
        },
    };
    let mut status = RunStatus::Completed;
    if c.dump_interval > 0 && !resumed {
        observer.frame(&spec.sim, &spec.member, &spec.packing_index);
    }
    loop {
        let now = spec.sim.step_count();
        let disp = gauge.displacement(&spec.sim);
        let strain = gauge.strain(disp);
        // a speed that varies with the strain (after the consolidation
        // switch, or in a run with a ramped start): rows by strain
        let variable = match (ls.consolidation_from, &c.consolidation) {
            (Some(from), Some(k)) => Some(k.speed_at(c.wall_speed, from, strain)),
            _ => c
                .start_ramp_strain
                .map(|r| start_ramp_speed(c.wall_speed, r, c.output_strain_interval, strain)),
        };
        // this row interval ends at `row_end`, the run at `last`
        let (row_end, last) = match variable {
            Some(v) => {
                // the speed of this interval from the strain reached, rows
                // every output interval at that speed
                let left = c.strain_max * spec.info.height - disp;
                if left <= 1e-12 * spec.info.height {
                    break;
                }
                set_platen_speed(spec, v);
                let per_row = ((c.output_strain_interval * spec.info.height / (v * dt)).round()
                    as u64)
                    .max(1);
                let steps_left = ((left / (v * dt)).ceil() as u64).max(1);
                (now + per_row.min(steps_left), now + steps_left)
            }
            None => {
                if now >= steps_total {
                    break;
                }
                let next_row = (now / steps_per_row + 1) * steps_per_row;
                (next_row.min(steps_total), steps_total)
            }
        };
        if stop.load(Ordering::Relaxed) {
            status = interrupted();
            break;
        }
        let start = (now, disp);
        let mut until = row_end;
        if let Some(k) = now.checked_div(c.dump_interval) {
            until = until.min((k + 1) * c.dump_interval);
        }
        // in pieces, so a stop request ends the run within
        // STOP_CHECK_STEPS steps even with rows far apart
        let t1 = Instant::now();
        let mut result = Ok(());
        let mut stopped = false;
        while result.is_ok() && spec.sim.step_count() < until {
            if stop.load(Ordering::Relaxed) {
                stopped = true;
                break;
            }
            let piece = (until - spec.sim.step_count()).min(STOP_CHECK_STEPS);
            result = spec.sim.run(piece);
        }
        ls.wall_seconds += t1.elapsed().as_secs_f64();
        let end = (spec.sim.step_count(), gauge.displacement(&spec.sim));
        for e in spec.sim.drain_failure_events() {
            ls.broken.record(&e);
            let strain = gauge.strain(travel_at(e.step, start, end));
            let criterion = spec.sim.bond_law().criterion_name(e.criterion);
            ls.events
                .push(event_row(&e, &spec.packing_index, strain, criterion));
        }
        if let Err(e) = result {
            let reason = match e {
                Error::Unstable { .. } => e.to_string(),
                other => format!("solver error: {other}"),
            };
            status = RunStatus::Unstable { reason };
            break;
        }
        if stopped {
            // the state moved past the last row: one more row, off the
            // schedule, so the curve ends where the events end
            if spec.sim.step_count() > now {
                ls.rows.push(measure(spec, gauge, ls.broken));
                observer.row(&ls.rows, &spec.sim);
            }
            status = interrupted();
            break;
        }
        let now = spec.sim.step_count();
        if c.dump_interval > 0 && now % c.dump_interval == 0 {
            observer.frame(&spec.sim, &spec.member, &spec.packing_index);
        }
        if now != row_end {
            continue;
        }
        let row = measure(spec, gauge, ls.broken);
        while ls.next_target < targets.len() && row.strain >= targets[ls.next_target] - 1e-12 {
            ls.snapshots.push(BondStressSnapshot {
                target_strain: targets[ls.next_target],
                strain: row.strain,
                step: spec.sim.step_count(),
                rows: bond_stresses(&spec.sim, &spec.packing_index, &params.bond),
            });
            ls.next_target += 1;
        }
        ls.rows.push(row);
        observer.row(&ls.rows, &spec.sim);
        if c.until == Until::Failure && failure_established(&ls.rows, &params.analysis) {
            break;
        }
        if c.consolidation.is_some()
            && ls.consolidation_from.is_none()
            && failure_established(&ls.rows, &params.analysis)
        {
            ls.consolidation_from = ls.rows.last().map(|r| r.strain);
        }
        let row = ls.rows.last().expect("a row was just pushed");
        if now < last && observer.checkpoint_due(row) {
            observer.checkpoint(&ls, &spec.sim);
        }
    }
    let LoopState {
        rows,
        events,
        snapshots,
        wall_seconds,
        consolidation_from,
        ..
    } = ls;
    CompressionRun {
        rows,
        events,
        snapshots,
        status,
        steps: spec.sim.step_count(),
        dt,
        steps_per_row,
        wall_seconds,
        consolidation_from,
    }
}

/// Move the top wall and the spheres the top platen grips down at `speed`
/// (m/s) from the next step on (the same speed as the specimen was built
/// with, [`super::setup`], when unchanged).
fn set_platen_speed<B: BondLaw, C: ContactLaw>(spec: &mut Specimen<B, C>, speed: f64) {
    let top = &mut spec.sim.walls_mut()[super::probes::TOP_WALL];
    if top.velocity.z == -speed {
        return;
    }
    top.velocity.z = -speed;
    // touch seating grips nothing: leave the particle state untouched
    if !spec.member.contains(&Member::Top) {
        return;
    }
    let v = nalgebra::Vector3::new(0.0, 0.0, -speed);
    let state = spec.sim.state_mut();
    for (vel, m) in state.velocity.iter_mut().zip(&spec.member) {
        if *m == Member::Top {
            *vel = v;
        }
    }
}
