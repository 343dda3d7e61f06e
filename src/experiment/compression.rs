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

pub use super::driver::{
    BondStressSnapshot, EventRow, LoopState, Observer, RunStatus, STOP_CHECK_STEPS, Silent,
    failure_established,
};
use super::driver::{DriverSettings, Interval, Labels, Loading, Row, drive};
use super::params::{AnalysisParams, CompressionParams, ExperimentParams, start_ramp_speed};
use super::probes::{AxialGauge, Coordination, FailureCount, MechanicalEnergy, PlatenReactions};
use super::setup::{Member, Specimen};
use crate::dem::laws::{BondLaw, ContactLaw, LinearContact};
use crate::dem::{System, SystemState};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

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

impl CurveRow {
    /// Bonds broken so far, in either mode.
    pub fn broken(&self) -> usize {
        self.broken_tension + self.broken_shear
    }
}

impl Row for CurveRow {
    fn strain(&self) -> f64 {
        self.strain
    }
    fn stress(&self) -> f64 {
        self.stress
    }
    fn broken(&self) -> usize {
        CurveRow::broken(self)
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

/// Where a resumed run starts: the loop's state and the system's, as a
/// checkpoint saved them.
pub struct Resume<B: BondLaw, C: ContactLaw = LinearContact> {
    pub state: LoopState,
    pub system: SystemState<C::State, B::State>,
}

/// The platen loading's own state between rows.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlatenState {
    /// Strain of the row where the platen started to speed up for the
    /// consolidation ([`super::params::Consolidation`]); `None` before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub consolidation_from: Option<f64>,
}

/// The paper's loading as a [`Loading`]: the top platen moves down at the
/// protocol's speed (ramped, or faster after the failure for the
/// consolidation), the bottom one is fixed; rows by [`measure`].
pub struct PlatenCompression<'a> {
    protocol: &'a CompressionParams,
    analysis: &'a AnalysisParams,
    member: &'a [Member],
    gauge: AxialGauge,
    schedule: Schedule,
    /// Initial height H0, m.
    height: f64,
    /// Cross-section, m^2.
    area: f64,
}

impl<B: BondLaw, C: ContactLaw> Loading<B, C> for PlatenCompression<'_> {
    type Row = CurveRow;
    type State = PlatenState;

    fn next_interval(&self, sim: &mut System<C, B>, state: &PlatenState) -> Option<Interval> {
        let c = self.protocol;
        let Schedule {
            dt,
            steps_total,
            steps_per_row,
            ..
        } = self.schedule;
        let now = sim.step_count();
        let disp = self.gauge.displacement(sim);
        let strain = self.gauge.strain(disp);
        // a speed that varies with the strain (after the consolidation
        // switch, or in a run with a ramped start): rows by strain
        let variable = match (state.consolidation_from, &c.consolidation) {
            (Some(from), Some(k)) => Some(k.speed_at(c.wall_speed, from, strain)),
            _ => c
                .start_ramp_strain
                .map(|r| start_ramp_speed(c.wall_speed, r, c.output_strain_interval, strain)),
        };
        match variable {
            Some(v) => {
                // the speed of this interval from the strain reached, rows
                // every output interval at that speed
                let left = c.strain_max * self.height - disp;
                if left <= 1e-12 * self.height {
                    return None;
                }
                set_platen_speed(sim, self.member, v);
                let per_row =
                    ((c.output_strain_interval * self.height / (v * dt)).round() as u64).max(1);
                let steps_left = ((left / (v * dt)).ceil() as u64).max(1);
                Some(Interval {
                    row_end: now + per_row.min(steps_left),
                    last: now + steps_left,
                })
            }
            None => {
                if now >= steps_total {
                    return None;
                }
                let next_row = (now / steps_per_row + 1) * steps_per_row;
                Some(Interval {
                    row_end: next_row.min(steps_total),
                    last: steps_total,
                })
            }
        }
    }

    fn gauge(&self, sim: &System<C, B>) -> f64 {
        self.gauge.displacement(sim)
    }

    fn strain_at(&self, gauge: f64) -> f64 {
        self.gauge.strain(gauge)
    }

    fn measure(&self, sim: &System<C, B>, broken: FailureCount, _: &PlatenState) -> CurveRow {
        measure(sim, self.member, self.area, &self.gauge, broken)
    }

    fn after_row(&self, rows: &[CurveRow], state: &mut PlatenState) {
        if self.protocol.consolidation.is_some()
            && state.consolidation_from.is_none()
            && failure_established(rows, self.analysis)
        {
            state.consolidation_from = rows.last().map(|r| r.strain);
        }
    }
}

/// One row of the curve from the probes.
fn measure<B: BondLaw, C: ContactLaw>(
    sim: &System<C, B>,
    member: &[Member],
    area: f64,
    gauge: &AxialGauge,
    broken: FailureCount,
) -> CurveRow {
    let disp = gauge.displacement(sim);
    let platens = PlatenReactions::measure(sim, member);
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

/// Compress the specimen to `strain_max` (or until `stop` is set or a
/// stability check fires; the measurements so far are returned either way).
pub fn compress<B: BondLaw, C: ContactLaw>(
    spec: &mut Specimen<B, C>,
    params: &ExperimentParams,
    stop: &AtomicBool,
    observer: &mut dyn Observer<B, C>,
) -> CompressionRun {
    let gauge = AxialGauge::new(&spec.info, &spec.sim);
    run_platens(spec, gauge, params, stop, observer, None)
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
    Ok(run_platens(
        spec,
        gauge,
        params,
        stop,
        observer,
        Some(resume.state),
    ))
}

/// The platen loading of `spec` through the shared driver.
fn run_platens<B: BondLaw, C: ContactLaw>(
    spec: &mut Specimen<B, C>,
    gauge: AxialGauge,
    params: &ExperimentParams,
    stop: &AtomicBool,
    observer: &mut dyn Observer<B, C>,
    resume: Option<LoopState>,
) -> CompressionRun {
    let c = &params.compression;
    let schedule = Schedule::of(spec, c);
    let Specimen {
        sim,
        member,
        packing_index,
        info,
    } = spec;
    let loading = PlatenCompression {
        protocol: c,
        analysis: &params.analysis,
        member,
        gauge,
        schedule,
        height: info.height,
        area: info.area,
    };
    let settings = DriverSettings {
        dump_interval: c.dump_interval,
        snapshot_strains: &c.bond_stress_strains,
        strain_max: c.strain_max,
        until: c.until,
        analysis: &params.analysis,
        bond: &params.bond,
    };
    let labels = Labels {
        member,
        packing_index,
    };
    let run = drive(sim, &loading, labels, &settings, stop, observer, resume);
    CompressionRun {
        rows: run.rows,
        events: run.events,
        snapshots: run.snapshots,
        status: run.status,
        steps: run.steps,
        dt: schedule.dt,
        steps_per_row: schedule.steps_per_row,
        wall_seconds: run.wall_seconds,
        consolidation_from: run.loading.consolidation_from,
    }
}

/// Move the top wall and the spheres the top platen grips down at `speed`
/// (m/s) from the next step on (the same speed as the specimen was built
/// with, [`super::setup`], when unchanged).
fn set_platen_speed<B: BondLaw, C: ContactLaw>(
    sim: &mut System<C, B>,
    member: &[Member],
    speed: f64,
) {
    let top = &mut sim.walls_mut()[super::probes::TOP_WALL];
    if top.velocity.z == -speed {
        return;
    }
    top.velocity.z = -speed;
    // touch seating grips nothing: leave the particle state untouched
    if !member.contains(&Member::Top) {
        return;
    }
    let v = nalgebra::Vector3::new(0.0, 0.0, -speed);
    let state = sim.state_mut();
    for (vel, m) in state.velocity.iter_mut().zip(member) {
        if *m == Member::Top {
            *vel = v;
        }
    }
}
