//! The uniaxial compression run: the top platen moves down at the wall
//! speed, the bottom one is fixed; every output interval the probes record a
//! row of the curve, failures are collected as events, and the stresses of
//! all intact bonds are kept at requested strains.
//!
//! Stress is the platen reaction over the cross-section: the force the
//! particles exert on the top wall plus the force on the spheres gripped by
//! the top platen (compression positive); the bottom platen's reaction is
//! recorded too (equal in a quasi-static test). Strain is the top wall's
//! displacement over the initial height H0, phi = N V_sphere / (A H), with
//! H = H0 - displacement.

use super::params::ExperimentParams;
use super::setup::{Member, Specimen};
use crate::dem::laws::FailureMode;
use crate::dem::laws::{BondLaw, LinearContact, ParallelBond};
use crate::dem::{FailureEvent, System};
use crate::error::Error;
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// One row of `curve.csv`.
#[derive(Debug, Clone, Serialize)]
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
#[derive(Debug, Clone, Serialize)]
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
}

/// One row of `bond_stress_<strain>.csv` (the paper's Fig. 7).
#[derive(Debug, Clone, Serialize)]
pub struct BondStressRow {
    /// Bond index.
    pub bond: usize,
    /// First particle (its index in the packing).
    pub i: usize,
    /// Second particle (its index in the packing).
    pub j: usize,
    /// sigma_t,max / sigma_t (Eq. 4 over the tensile strength; >= 1 fails).
    pub tension_ratio: f64,
    /// sigma_s,max / sigma_s (Eq. 5 over the shear strength).
    pub shear_ratio: f64,
    /// Normal force, N, compression positive.
    pub normal_force: f64,
}

/// The bond stresses at one requested strain.
#[derive(Debug, Clone, Serialize)]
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
    /// Stopped from outside (Ctrl-C).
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

/// Called after every row (progress display, checkpoints) and at every
/// dump step.
pub trait Observer<B: BondLaw = ParallelBond> {
    /// A new row (the last of `rows`); `sim` is the state it was measured on.
    fn row(&mut self, rows: &[CurveRow], sim: &System<LinearContact, B>, steps_total: u64);
    /// A dump step (every `dump_interval` steps when that is not 0);
    /// `packing_index` maps the spheres of `sim` to the packing's indices.
    fn frame(
        &mut self,
        _sim: &System<LinearContact, B>,
        _member: &[Member],
        _packing_index: &[usize],
    ) {
    }
}

/// An observer that does nothing.
pub struct Silent;

impl<B: BondLaw> Observer<B> for Silent {
    fn row(&mut self, _: &[CurveRow], _: &System<LinearContact, B>, _: u64) {}
}

/// Platen reactions (top, bottom), N, compression positive.
fn platen_forces<B: BondLaw>(sim: &System<LinearContact, B>, member: &[Member]) -> (f64, f64) {
    let wf = sim.wall_forces();
    let force = &sim.state().force;
    let (mut top, mut bottom) = (wf[1].z, -wf[0].z);
    for (f, m) in force.iter().zip(member) {
        match m {
            Member::Top => top += f.z,
            Member::Bottom => bottom -= f.z,
            Member::Free => {}
        }
    }
    (top, bottom)
}

fn measure<B: BondLaw>(spec: &Specimen<B>, v: f64, broken: (usize, usize)) -> CurveRow {
    let sim = &spec.sim;
    let info = &spec.info;
    let disp = v * sim.time();
    let (top, bottom) = platen_forces(sim, &spec.member);
    let e = sim.energies();
    let intact = sim.intact_bonds();
    CurveRow {
        step: sim.step_count(),
        time: sim.time(),
        strain: disp / info.height,
        stress: top / info.area,
        stress_bottom: bottom / info.area,
        phi: info.phi0 * info.height / (info.height - disp),
        z_c: 2.0 * intact as f64 / info.n as f64,
        bonds: intact,
        broken_tension: broken.0,
        broken_shear: broken.1,
        contacts: sim.touching_contacts(),
        kinetic_energy: e.kinetic_translational + e.kinetic_rotational,
        elastic_energy: e.bond_elastic + e.contact_elastic,
    }
}

fn snapshot<B: BondLaw>(
    sim: &System<LinearContact, B>,
    packing_index: &[usize],
    target: f64,
    strain: f64,
    params: &ExperimentParams,
) -> BondStressSnapshot {
    let m = &params.material;
    let rows = sim
        .bonds()
        .enumerate()
        .filter(|(_, b)| b.intact)
        .map(|(k, b)| {
            let r = sim.bond_report(k);
            BondStressRow {
                bond: k,
                i: packing_index[b.i as usize],
                j: packing_index[b.j as usize],
                tension_ratio: r.sigma_t_max / m.tensile_strength,
                shear_ratio: r.sigma_s_max / m.shear_strength,
                normal_force: r.normal_force,
            }
        })
        .collect();
    BondStressSnapshot {
        target_strain: target,
        strain,
        step: sim.step_count(),
        rows,
    }
}

fn event_row(e: &FailureEvent, packing_index: &[usize], v: f64, height: f64) -> EventRow {
    EventRow {
        step: e.step,
        time: e.time,
        strain: v * e.time / height,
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
    }
}

/// Compress the specimen to `strain_max` (or until `stop` is set or a
/// stability check fires; the measurements so far are returned either way).
pub fn compress<B: BondLaw>(
    spec: &mut Specimen<B>,
    params: &ExperimentParams,
    stop: &AtomicBool,
    observer: &mut dyn Observer<B>,
) -> CompressionRun {
    let c = &params.compression;
    let v = c.wall_speed;
    let h0 = spec.info.height;
    let dt = spec.sim.dt();
    let steps_total = (c.strain_max * h0 / (v * dt)).ceil() as u64;
    let steps_per_row = ((c.output_strain_interval * h0 / (v * dt)).round() as u64).max(1);
    let mut targets: Vec<f64> = c
        .bond_stress_strains
        .iter()
        .copied()
        .filter(|&s| s <= c.strain_max)
        .collect();
    targets.sort_by(f64::total_cmp);
    targets.dedup();
    let mut next_target = 0;
    let mut broken = (0usize, 0usize);
    let mut events = Vec::new();
    let mut snapshots = Vec::new();
    let mut rows = vec![measure(spec, v, broken)];
    let mut status = RunStatus::Completed;
    if c.dump_interval > 0 {
        observer.frame(&spec.sim, &spec.member, &spec.packing_index);
    }
    let mut wall_seconds = 0.0;
    while spec.sim.step_count() < steps_total {
        if stop.load(Ordering::Relaxed) {
            status = RunStatus::Interrupted {
                reason: "interrupted by the user (Ctrl-C)".into(),
            };
            break;
        }
        let now = spec.sim.step_count();
        let next_row = (now / steps_per_row + 1) * steps_per_row;
        let mut until = next_row.min(steps_total);
        if let Some(k) = now.checked_div(c.dump_interval) {
            until = until.min((k + 1) * c.dump_interval);
        }
        let todo = until - now;
        let t1 = Instant::now();
        let result = spec.sim.run(todo);
        wall_seconds += t1.elapsed().as_secs_f64();
        for e in spec.sim.drain_failure_events() {
            match e.mode {
                FailureMode::Tension => broken.0 += 1,
                FailureMode::Shear => broken.1 += 1,
            }
            events.push(event_row(&e, &spec.packing_index, v, h0));
        }
        if let Err(e) = result {
            let reason = match e {
                Error::Unstable { .. } => e.to_string(),
                other => format!("solver error: {other}"),
            };
            status = RunStatus::Unstable { reason };
            break;
        }
        let now = spec.sim.step_count();
        if c.dump_interval > 0 && now % c.dump_interval == 0 {
            observer.frame(&spec.sim, &spec.member, &spec.packing_index);
        }
        if now % steps_per_row != 0 && now != steps_total {
            continue;
        }
        let row = measure(spec, v, broken);
        while next_target < targets.len() && row.strain >= targets[next_target] - 1e-12 {
            snapshots.push(snapshot(
                &spec.sim,
                &spec.packing_index,
                targets[next_target],
                row.strain,
                params,
            ));
            next_target += 1;
        }
        rows.push(row);
        observer.row(&rows, &spec.sim, steps_total);
    }
    CompressionRun {
        rows,
        events,
        snapshots,
        status,
        steps: spec.sim.step_count(),
        dt,
        steps_per_row,
        wall_seconds,
    }
}
