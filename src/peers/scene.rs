//! The exported scene: everything a peer code needs to run the same
//! compression the native `compress` runs (box, spheres and their platen
//! groups, bonds with rest lengths, walls, time step, wall speed, number of
//! steps, output interval) and the parameter mapping of the laws.
//!
//! Taken from a prepared [`Specimen`], so the bond set, the grips and the
//! time step are the native run's own, not recomputed.

use super::continuation::Continuation;
use crate::dem::laws::{BondLaw, BpmCoeffs, LinearContact, PairKind};
use crate::experiment::laws::with_specimen;
use crate::experiment::params::{BondLawKind, BondParams, ExperimentParams};
use crate::experiment::setup::{Member, Specimen};
use crate::experiment::{AnySpecimen, Schedule};
use serde::Serialize;

/// LAMMPS atom types of the three groups (1 free, 2 bottom grip, 3 top grip).
pub fn atom_type(m: Member) -> u8 {
    match m {
        Member::Free => 1,
        Member::Bottom => 2,
        Member::Top => 3,
    }
}

/// Linear contact mapped to the peers' Hookean contact.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ContactMap {
    /// Sphere-sphere normal stiffness kn = pi E_u R / 2, N/m.
    pub kn: f64,
    /// Sphere-sphere shear stiffness kt = kn / kappa, N/m.
    pub kt: f64,
    /// Sphere-wall normal stiffness pi E_u R, N/m.
    pub kn_wall: f64,
    /// Sphere-wall shear stiffness, N/m.
    pub kt_wall: f64,
    /// Restitution coefficient e (LAMMPS `damping coeff_restitution`).
    pub restitution: f64,
    /// Coulomb coefficient.
    pub friction: f64,
    /// LIGGGHTS gamman = c_n / m_eff = 2 beta sqrt(kn / m_eff), sphere-sphere
    /// (m_eff = m / 2), 1/s.
    pub gamman: f64,
    /// The same against a wall (m_eff = m), 1/s.
    pub gamman_wall: f64,
}

/// One bond of the scene.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SceneBond {
    /// First sphere (0-based, i < j).
    pub i: usize,
    /// Second sphere.
    pub j: usize,
    /// Centre distance at creation (minimum image), m.
    pub rest_length: f64,
}

/// The scene a peer runs.
#[derive(Debug, Clone, Serialize)]
pub struct PeerScene {
    /// Sphere radius, m.
    pub radius: f64,
    /// Sphere density, kg/m^3.
    pub density: f64,
    /// Periodic box sides in x and y, m (from 0).
    pub lx: f64,
    /// See `lx`.
    pub ly: f64,
    /// Box bounds in z (fixed boundary), m: a radius beyond each wall.
    pub zlo: f64,
    /// See `zlo`.
    pub zhi: f64,
    /// Centres of the data file, m (a continued scene: the checkpoint's,
    /// except for LAMMPS BPM, which reads them at creation).
    pub positions: Vec<[f64; 3]>,
    /// Atom type per sphere ([`atom_type`]).
    pub types: Vec<u8>,
    /// Bonds (i < j).
    pub bonds: Vec<SceneBond>,
    /// Bottom wall plane (particles above), m.
    pub wall_bottom: f64,
    /// Top wall plane at step 0 (particles below), m.
    pub wall_top: f64,
    /// Top platen speed (it moves down), m/s.
    pub wall_speed: f64,
    /// Time step, s.
    pub dt: f64,
    /// Steps of the run.
    pub steps: u64,
    /// Steps between output rows.
    pub steps_per_row: u64,
    /// Initial height H0 (strain gauge length), m.
    pub height: f64,
    /// Cross-section A = Lx Ly, m^2.
    pub area: f64,
    /// Contact mapping.
    pub contact: ContactMap,
    /// Bond law the scene is for.
    pub bond_law: BondLawKind,
    /// bpm: LAMMPS's `smooth`.
    pub smooth: bool,
    /// bpm/rotational coefficients of the parallel bond (peers.md mapping,
    /// dampings 0; also kept for other laws, for reference).
    pub bpm: BpmCoeffs,
    /// A native run continued from its checkpoint ([`super::continuation`]):
    /// velocities, the step and strain offset and what the peer loses;
    /// `None` for a run from step 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub continuation: Option<Continuation>,
}

impl PeerScene {
    /// The scene of a prepared specimen (step 0, grip or touch seating).
    pub fn of<B: BondLaw>(spec: &Specimen<B>, params: &ExperimentParams) -> Self {
        let sim = &spec.sim;
        let st = sim.state();
        let r = spec.info.radius;
        let lengths = sim.periodic_box().lengths;
        let c = params.contact.linear();
        let law = LinearContact::from_params(c);
        let kn = law.kn(PairKind::SphereSphere, r, r);
        let kn_wall = law.kn(PairKind::SphereWall, r, r);
        let mass = st.mass[0];
        let beta = c.damping_ratio();
        let bonds = sim
            .bonds()
            .map(|b| {
                let (i, j) = (b.i as usize, b.j as usize);
                let d = sim
                    .periodic_box()
                    .min_image(st.position[j] - st.position[i])
                    .norm();
                SceneBond {
                    i,
                    j,
                    rest_length: d,
                }
            })
            .collect();
        let (wall_bottom, wall_top) = (sim.walls()[0].point.z, sim.walls()[1].point.z);
        let schedule = Schedule::of(spec, &params.compression);
        let bpm = BpmCoeffs::from_params(&params.bond.beam(), r, r);
        Self {
            radius: r,
            density: params.material.density,
            lx: lengths[0],
            ly: lengths[1],
            zlo: wall_bottom - r,
            zhi: wall_top + r,
            positions: st.position.iter().map(|p| [p.x, p.y, p.z]).collect(),
            types: spec.member.iter().map(|&m| atom_type(m)).collect(),
            bonds,
            wall_bottom,
            wall_top,
            wall_speed: params.compression.wall_speed,
            dt: schedule.dt,
            steps: schedule.steps_total,
            steps_per_row: schedule.steps_per_row,
            height: spec.info.height,
            area: spec.info.area,
            contact: ContactMap {
                kn,
                kt: kn / c.kappa(),
                kn_wall,
                kt_wall: kn_wall / c.kappa(),
                restitution: c.restitution,
                friction: c.friction,
                gamman: 2.0 * beta * (kn / (0.5 * mass)).sqrt(),
                gamman_wall: 2.0 * beta * (kn_wall / mass).sqrt(),
            },
            bond_law: params.bond.law(),
            smooth: matches!(params.bond, BondParams::Bpm(b) if b.smooth),
            bpm,
            continuation: None,
        }
    }

    /// The scene of a prepared specimen of any bond law.
    pub fn of_any(spec: &AnySpecimen, params: &ExperimentParams) -> Self {
        with_specimen!(spec, s => Self::of(s, params))
    }

    /// Central spring constant k = kn_b A = Kr, N/m (LAMMPS/LIGGGHTS
    /// harmonic K = k / 2).
    pub fn central_k(&self) -> f64 {
        self.bpm.kr
    }

    /// Spheres.
    pub fn n(&self) -> usize {
        self.positions.len()
    }

    /// Longest bond a peer must see across processors before it breaks
    /// (rest length + the 10 % stretch of Table I, with margin), m: the
    /// communication cutoff must exceed it.
    pub fn comm_cutoff(&self) -> f64 {
        let longest = self.bonds.iter().map(|b| b.rest_length).fold(0.0, f64::max);
        (2.0 * longest).max(4.0 * self.radius)
    }
}
