//! Loadings of the periodic cell by mixed stress/strain control, and the
//! named tests built from it.
//!
//! Each of the six components (xx, yy, zz, yz, xz, xy) is strain-rate
//! controlled or stress controlled ([`Control`]). Every
//! [`CellProtocol::control_steps`] steps the controller reads the cell
//! stress and sets the cell's velocity gradient: a strain-rate component
//! its rate, a stress component a rate from its error by a proportional-
//! integral law, capped at [`CellProtocol::rate_cap`] (as LAMMPS
//! `fix deform/pressure` with `max/rate`, YADE `PeriTriaxController`).
//! The gain comes from the network itself: M_c, the affine stiffness of the
//! component (bonds and touching contacts, each k_n n_c^4 |d|^2 / V and its
//! shear part; an upper bound of the true tangent), scaled by the measured
//! softening (the secant of a reference component over its affine
//! stiffness), and a time constant of `control_time_factor` times the time
//! a wave at that softened stiffness takes across the cell.
//!
//! Conventions: normal strains and stresses are compression positive
//! (eps_xx = 1 - l_x / l_x0, as `compress`); shear strains are engineering
//! gamma (gamma_xz = tilt_xz / l_z) and shear stresses tau with the sign
//! that resists a positive gamma (tau_xz = sigma_xz, tension-positive
//! physics sign), so a shear curve rises. Strain rates are of these
//! engineering strains.

use super::driver::{DriverRun, DriverSettings, Interval, Labels, Loading, Observer, Row, drive};
use super::params::{AnalysisParams, BondParams, Until};
use super::probes::{Coordination, FailureCount, MechanicalEnergy};
use super::setup::Member;
use crate::dem::System;
use crate::dem::laws::{BondLaw, ContactLaw, PairKind};
use crate::error::{Error, Result};
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// The components in their order: xx, yy, zz, yz, xz, xy.
pub const COMPONENTS: [&str; 6] = ["xx", "yy", "zz", "yz", "xz", "xy"];

/// Row and column of each component in the velocity gradient (upper
/// triangle).
const INDEX: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)];

/// How one component is driven.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Control {
    /// Engineering strain rate, 1/s (compression positive for a normal
    /// component).
    StrainRate(f64),
    /// Stress target, Pa (compression positive for a normal component).
    Stress(f64),
}

/// The named tests, each a preset of the controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "test")]
pub enum CellTest {
    /// Uniaxial strain along z (the paper's loading, in the cell): every
    /// other strain held at zero.
    Oedometric,
    /// Equal compressive strain rates on the three axes.
    Isotropic,
    /// Isotropic consolidation to `confining`, then axial strain rate along
    /// z with the lateral stresses held at `confining`.
    Triaxial {
        /// Pa, compression positive.
        confining: f64,
    },
    /// Axial compression along z, lateral stresses held at zero.
    Unconfined,
    /// Axial extension along z, lateral stresses held at zero (`confined`:
    /// lateral strains held at zero).
    Tension {
        /// Lateral strains held instead of lateral stresses.
        confined: bool,
    },
    /// Simple shear gamma_xz at a held sigma_zz = `normal_stress` (after a
    /// consolidation to it); without one, at constant volume (every normal
    /// strain held at zero).
    Shear {
        /// Pa, compression positive.
        normal_stress: Option<f64>,
    },
}

impl CellTest {
    /// The test's name on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            CellTest::Oedometric => "oedometric",
            CellTest::Isotropic => "isotropic",
            CellTest::Triaxial { .. } => "triaxial",
            CellTest::Unconfined => "unconfined",
            CellTest::Tension { .. } => "tension",
            CellTest::Shear { .. } => "shear",
        }
    }

    /// The component the test's strain and stress go by, and the sign that
    /// makes them positive along the loading (extension: -1).
    pub fn gauge(&self) -> (usize, f64) {
        match self {
            CellTest::Tension { .. } => (2, -1.0),
            CellTest::Shear { .. } => (4, 1.0),
            _ => (2, 1.0),
        }
    }

    /// The controls of the main phase at loading rate `rate` (1/s, > 0).
    pub fn controls(&self, rate: f64) -> [Control; 6] {
        use Control::{StrainRate as R, Stress as S};
        let held = R(0.0);
        match *self {
            CellTest::Oedometric => [held, held, R(rate), held, held, held],
            CellTest::Isotropic => [R(rate), R(rate), R(rate), held, held, held],
            CellTest::Triaxial { confining } => {
                [S(confining), S(confining), R(rate), held, held, held]
            }
            CellTest::Unconfined => [S(0.0), S(0.0), R(rate), held, held, held],
            CellTest::Tension { confined: false } => [S(0.0), S(0.0), R(-rate), held, held, held],
            CellTest::Tension { confined: true } => [held, held, R(-rate), held, held, held],
            CellTest::Shear {
                normal_stress: Some(s),
            } => [held, held, S(s), held, R(rate), held],
            CellTest::Shear {
                normal_stress: None,
            } => [held, held, held, held, R(rate), held],
        }
    }

    /// The controls of the consolidation before the main phase, if the
    /// test has one (a stress to reach from the stress-free cell).
    pub fn consolidation(&self) -> Option<[Control; 6]> {
        use Control::{StrainRate as R, Stress as S};
        let held = R(0.0);
        match *self {
            CellTest::Triaxial { confining } if confining != 0.0 => {
                Some([S(confining), S(confining), S(confining), held, held, held])
            }
            CellTest::Shear {
                normal_stress: Some(s),
            } if s != 0.0 => Some([held, held, S(s), held, held, held]),
            _ => None,
        }
    }
}

/// The protocol of a cell loading.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellProtocol {
    /// The test.
    pub test: CellTest,
    /// Engineering strain rate of the driven component, 1/s.
    pub strain_rate: f64,
    /// The driven component's strain to go in the main phase (after a
    /// consolidation: from its end; the rows' strains always count from
    /// the initial shape).
    pub strain_max: f64,
    /// Strain between rows.
    pub output_strain_interval: f64,
    /// Steps between control updates.
    pub control_steps: u64,
    /// The controller's time constant over the wave crossing time.
    pub control_time_factor: f64,
    /// The largest strain rate a stress-controlled component may take,
    /// 1/s.
    pub rate_cap: f64,
    /// A stress component holds its target while |error| <= this fraction
    /// of the scale: its target during a consolidation (at least 1 Pa); in
    /// the main phase the largest of the targets and of the test's stress.
    pub tolerance: f64,
    /// Stop at `strain_max` or once the failure is established.
    pub until: Until,
}

impl CellProtocol {
    /// The protocol of `test` at `strain_rate` to `strain_max`, rows every
    /// 1e-4 of strain, the other settings at their defaults (control every
    /// 10 steps, time constant 4 crossings, cap 10 times the rate, 1 %).
    pub fn new(test: CellTest, strain_rate: f64, strain_max: f64) -> Self {
        Self {
            test,
            strain_rate,
            strain_max,
            output_strain_interval: 1e-4,
            control_steps: 10,
            control_time_factor: 1.0,
            rate_cap: 10.0 * strain_rate,
            tolerance: 0.01,
            until: Until::StrainMax,
        }
    }

    /// Check every field, naming it.
    pub fn validate(&self) -> Result<()> {
        let positive = |name: &'static str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(Error::invalid(name, v, "(0, inf)"))
            }
        };
        positive("strain_rate", self.strain_rate)?;
        positive("strain_max", self.strain_max)?;
        positive("output_strain_interval", self.output_strain_interval)?;
        positive("control_time_factor", self.control_time_factor)?;
        positive("rate_cap", self.rate_cap)?;
        positive("tolerance", self.tolerance)?;
        if self.control_steps == 0 {
            return Err(Error::invalid("control_steps", 0, "[1, inf)"));
        }
        let stresses = match self.test {
            CellTest::Triaxial { confining } => vec![("confining", confining)],
            CellTest::Shear {
                normal_stress: Some(s),
            } => vec![("normal_stress", s)],
            _ => vec![],
        };
        for (name, v) in stresses {
            if !v.is_finite() {
                return Err(Error::invalid(name, v, "finite values (Pa)"));
            }
        }
        Ok(())
    }
}

/// One row of a cell's `curve.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellRow {
    /// Steps done.
    pub step: u64,
    /// Time, s.
    pub time: f64,
    /// The test's strain (its driven component from the initial shape,
    /// positive along the loading).
    pub strain: f64,
    /// The test's stress (its driven component, positive along the
    /// loading), Pa.
    pub stress: f64,
    /// The cell's strain from its initial shape (see the module docs).
    pub strain_xx: f64,
    pub strain_yy: f64,
    pub strain_zz: f64,
    pub strain_yz: f64,
    pub strain_xz: f64,
    pub strain_xy: f64,
    /// The cell's stress, Pa.
    pub stress_xx: f64,
    pub stress_yy: f64,
    pub stress_zz: f64,
    pub stress_yz: f64,
    pub stress_xz: f64,
    pub stress_xy: f64,
    /// Volume fraction N V_sphere / V.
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
    /// The largest |error| of a stress-controlled component at the last
    /// control update, Pa (0 without one).
    pub control_error: f64,
    /// Whether a stress-controlled component ran at the rate cap since the
    /// last row.
    pub at_cap: bool,
    /// Whether the row is in the consolidation before the main phase.
    pub consolidating: bool,
}

impl CellRow {
    /// The strain components in [`COMPONENTS`] order.
    pub fn strains(&self) -> [f64; 6] {
        [
            self.strain_xx,
            self.strain_yy,
            self.strain_zz,
            self.strain_yz,
            self.strain_xz,
            self.strain_xy,
        ]
    }
    /// The stress components in [`COMPONENTS`] order, Pa.
    pub fn stresses(&self) -> [f64; 6] {
        [
            self.stress_xx,
            self.stress_yy,
            self.stress_zz,
            self.stress_yz,
            self.stress_xz,
            self.stress_xy,
        ]
    }
}

impl Row for CellRow {
    fn strain(&self) -> f64 {
        self.strain
    }
    fn stress(&self) -> f64 {
        self.stress
    }
    fn broken(&self) -> usize {
        self.broken_tension + self.broken_shear
    }
}

/// What the controller remembers between updates (saved in checkpoints).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ControlState {
    /// The affine stiffness of each component at the start, Pa.
    pub stiffness: Option<[f64; 6]>,
    /// The controller's time constant, s.
    pub time_constant: f64,
    /// The time a wave at the stiffest affine stiffness crosses the cell, s.
    pub crossing: f64,
    /// How much softer than affine the network is along the reference
    /// component (its secant since the phase began over its affine
    /// stiffness, in [1e-4, 1]): the gains scale by it.
    pub softening: f64,
    /// Stress and strain of the reference component when the phase began.
    pub reference_from: (f64, f64),
    /// The integral of each stress error, Pa s.
    pub integral: [f64; 6],
    /// The main phase started at this step, at this test strain (None:
    /// still consolidating).
    pub main_from: Option<(u64, f64)>,
    /// Updates of the consolidation so far.
    pub settled: u64,
    /// Running mean of each stress component's signed error over its
    /// target during the consolidation (exponential, over a time
    /// constant's worth of updates): the kinetic noise averages out of it.
    #[serde(default)]
    pub mean_error: [f64; 6],
    /// The last update's largest |stress error|, Pa.
    pub error: f64,
    /// A stress component hit the cap since the last row.
    pub at_cap: bool,
}

/// The cell's strain from its initial shape `h0` (module conventions).
pub fn cell_strain(h0: &Matrix3<f64>, h: &Matrix3<f64>) -> [f64; 6] {
    [
        1.0 - h[(0, 0)] / h0[(0, 0)],
        1.0 - h[(1, 1)] / h0[(1, 1)],
        1.0 - h[(2, 2)] / h0[(2, 2)],
        h[(1, 2)] / h[(2, 2)],
        h[(0, 2)] / h[(2, 2)],
        h[(0, 1)] / h[(1, 1)],
    ]
}

/// The cell's stress in the module's conventions from the compression-
/// positive tensor `s` (normal components as they are, shear ones negated).
pub fn cell_stress_components(s: &Matrix3<f64>) -> [f64; 6] {
    [
        s[(0, 0)],
        s[(1, 1)],
        s[(2, 2)],
        -s[(1, 2)],
        -s[(0, 2)],
        -s[(0, 1)],
    ]
}

/// The affine stiffness of each component (Pa): for every intact bond and
/// touching contact with stiffnesses k_n, k_s and branch d = |d| n, over V,
/// a normal component c gets |d|^2 (k_n n_c^4 + k_s n_c^2 (1 - n_c^2)), a
/// shear component ab gets |d|^2 (k_n n_a^2 n_b^2 + k_s (n_a^2 + n_b^2 -
/// 4 n_a^2 n_b^2) / 4) (the strain applied to the pair without relaxation).
pub fn affine_stiffness<B: BondLaw, C: ContactLaw>(sim: &System<C, B>) -> [f64; 6] {
    let st = sim.state();
    let bx = sim.periodic_box();
    let mut m = [0.0; 6];
    let mut add = |i: usize, j: usize, kn: f64, ks: f64| {
        let d = bx.delta(&st.position[i], &st.position[j]);
        let l2 = d.norm_squared();
        if l2 == 0.0 {
            return;
        }
        let n = d / l2.sqrt();
        for (c, &(a, b)) in INDEX.iter().enumerate() {
            let (na, nb) = (n[a] * n[a], n[b] * n[b]);
            m[c] += l2
                * if a == b {
                    kn * na * na + ks * na * (1.0 - na)
                } else {
                    kn * na * nb + ks * (na + nb - 4.0 * na * nb) / 4.0
                };
        }
    };
    let contact = |i: usize, j: usize| {
        sim.contact_law()
            .stiffness(PairKind::SphereSphere, st.radius[i], st.radius[j])
    };
    let mut bonded = std::collections::HashSet::new();
    for b in sim.bonds().filter(|b| b.intact) {
        let (i, j) = (b.i as usize, b.j as usize);
        let sb = sim.bond_law().stiffness(&b.state);
        let sc = contact(i, j);
        // the contact of a bonded pair closes in parallel with the bond
        add(i, j, sb.normal + sc.normal, sb.shear + sc.shear);
        bonded.insert((i, j));
    }
    for ((i, j), _) in sim.contact_forces() {
        if !bonded.contains(&(i, j)) {
            let sc = contact(i, j);
            add(i, j, sc.normal, sc.shear);
        }
    }
    let v = bx.volume();
    m.map(|x| x / v)
}

/// A cell loading on the shared driver: the controls, the schedule and the
/// initial shape.
pub struct CellLoading {
    protocol: CellProtocol,
    /// The initial cell matrix.
    h0: Matrix3<f64>,
    /// Steps between rows.
    steps_per_row: u64,
    /// The spheres' volume, m^3.
    solid_volume: f64,
    /// The cell's mass, kg.
    mass: f64,
}

impl CellLoading {
    /// The loading of `protocol` on `sim` (in its initial state).
    pub fn new<B: BondLaw, C: ContactLaw>(protocol: CellProtocol, sim: &System<C, B>) -> Self {
        let dt = sim.dt();
        let st = sim.state();
        Self {
            steps_per_row: ((protocol.output_strain_interval / (protocol.strain_rate * dt)).round()
                as u64)
                .max(1),
            h0: sim.periodic_box().matrix(),
            solid_volume: st
                .radius
                .iter()
                .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
                .sum(),
            mass: st.mass.iter().sum(),
            protocol,
        }
    }

    /// The protocol.
    pub fn protocol(&self) -> &CellProtocol {
        &self.protocol
    }

    /// Steps between rows.
    pub fn steps_per_row(&self) -> u64 {
        self.steps_per_row
    }

    /// The controls in force in `state`'s phase.
    fn controls(&self, state: &ControlState) -> [Control; 6] {
        match (state.main_from, self.protocol.test.consolidation()) {
            (None, Some(c)) => c,
            _ => self.protocol.test.controls(self.protocol.strain_rate),
        }
    }

    /// Start the controller: the stiffnesses and the time constant.
    fn start<B: BondLaw, C: ContactLaw>(&self, sim: &System<C, B>, state: &mut ControlState) {
        let m = affine_stiffness(sim);
        let stiffest = m.iter().cloned().fold(0.0, f64::max);
        let density = self.mass / sim.periodic_box().volume();
        let side = self.h0.diagonal().max();
        let crossing = if stiffest > 0.0 {
            side / (stiffest / density).sqrt()
        } else {
            sim.dt()
        };
        state.crossing = crossing;
        state.softening = 1.0;
        state.time_constant = self.protocol.control_time_factor * crossing;
        state.reference_from = (0.0, 0.0);
        // a component without stiffness (no bond along it) takes the
        // stiffest one's, so its rate stays bounded
        state.stiffness = Some(m.map(|x| if x > 0.0 { x } else { stiffest.max(1.0) }));
        if self.protocol.test.consolidation().is_none() {
            state.main_from = Some((sim.step_count(), self.test_strain(sim)));
        }
    }

    /// The component whose secant measures the network's softening: the
    /// driven one in the main phase, the first stress-controlled one in a
    /// consolidation.
    fn reference(&self, state: &ControlState) -> usize {
        let controls = self.controls(state);
        match state.main_from {
            None => (0..6)
                .find(|&c| matches!(controls[c], Control::Stress(_)))
                .unwrap_or(2),
            Some(_) => self.protocol.test.gauge().0,
        }
    }

    /// Update the softening from the reference component's secant and the
    /// time constant from it (a softer network: slower waves, smaller gains).
    fn soften<B: BondLaw, C: ContactLaw>(
        &self,
        sim: &System<C, B>,
        state: &mut ControlState,
        stress: &[f64; 6],
    ) {
        let r = self.reference(state);
        let strain = cell_strain(&self.h0, &sim.periodic_box().matrix())[r];
        let (s0, e0) = state.reference_from;
        let de = strain - e0;
        let stiffness = state.stiffness.expect("controller started")[r];
        if de.abs() > 1e-6 {
            let secant = (stress[r] - s0) / de;
            state.softening = (secant / stiffness).clamp(1e-4, 1.0);
        }
        state.time_constant =
            self.protocol.control_time_factor * state.crossing / state.softening.sqrt();
    }

    /// The test's strain on `sim`.
    fn test_strain<B: BondLaw, C: ContactLaw>(&self, sim: &System<C, B>) -> f64 {
        let (g, sign) = self.protocol.test.gauge();
        sign * cell_strain(&self.h0, &sim.periodic_box().matrix())[g]
    }

    /// Set the velocity gradient for `controls` from the stress `stress`
    /// (updating the integrals by `dt_control`, s); returns the largest
    /// |error| (Pa) and whether a component hit the cap.
    fn update<B: BondLaw, C: ContactLaw>(
        &self,
        sim: &mut System<C, B>,
        state: &mut ControlState,
        stress: &[f64; 6],
        dt_control: f64,
    ) -> (f64, bool) {
        let controls = self.controls(state);
        let stiffness = state.stiffness.expect("controller started");
        let tau = state.time_constant;
        let h = sim.periodic_box().matrix();
        let mut l = Matrix3::zeros();
        let mut worst = 0.0f64;
        let mut capped = false;
        for c in 0..6 {
            let rate = match controls[c] {
                Control::StrainRate(r) => r,
                Control::Stress(target) => {
                    let e = target - stress[c];
                    worst = worst.max(e.abs());
                    state.integral[c] += e * dt_control;
                    let m = stiffness[c] * state.softening;
                    let raw = (e + state.integral[c] / (2.0 * tau)) / (m * tau);
                    let cap = self.protocol.rate_cap;
                    if raw.abs() >= cap {
                        capped = true;
                        // no wind-up while at the cap
                        state.integral[c] -= e * dt_control;
                    }
                    raw.clamp(-cap, cap)
                }
            };
            let (a, b) = INDEX[c];
            l[(a, b)] = if a == b {
                // compression positive engineering rate: l_dot = -rate l0
                -rate * self.h0[(a, a)] / h[(a, a)]
            } else {
                rate
            };
        }
        sim.set_velocity_gradient(l)
            .expect("a cell specimen takes any upper triangular gradient");
        (worst, capped)
    }
}

impl<B: BondLaw, C: ContactLaw> Loading<B, C> for CellLoading {
    type Row = CellRow;
    type State = ControlState;

    fn next_interval(&self, sim: &mut System<C, B>, state: &ControlState) -> Option<Interval> {
        let now = sim.step_count();
        if state.stiffness.is_none() {
            // first interval: the controller starts at the first update,
            // the cell at rest until then
            let k = self.protocol.control_steps;
            let _ = sim.set_velocity_gradient(Matrix3::zeros());
            return Some(Interval {
                row_end: self.steps_per_row.max(k),
                last: u64::MAX,
            });
        }
        let next_row = (now / self.steps_per_row + 1) * self.steps_per_row;
        match state.main_from {
            None => Some(Interval {
                row_end: next_row,
                last: u64::MAX,
            }),
            Some((from, start)) => {
                // a consolidation's strain is not the test's: the strain
                // to go counts from the main phase (from the initial shape
                // when there is none: start = 0)
                let left = if self.protocol.test.consolidation().is_some() {
                    self.protocol.strain_max
                } else {
                    (self.protocol.strain_max - start).max(0.0)
                };
                let dt = sim.dt();
                let end = from + ((left / (self.protocol.strain_rate * dt)).ceil() as u64).max(1);
                if now >= end {
                    return None;
                }
                Some(Interval {
                    row_end: next_row.min(end),
                    last: end,
                })
            }
        }
    }

    fn gauge(&self, sim: &System<C, B>) -> f64 {
        self.test_strain(sim)
    }

    fn strain_at(&self, gauge: f64) -> f64 {
        gauge
    }

    fn measure(&self, sim: &System<C, B>, broken: FailureCount, state: &ControlState) -> CellRow {
        let strain = cell_strain(&self.h0, &sim.periodic_box().matrix());
        let stress = cell_stress_components(&sim.cell_stress());
        let network = Coordination::measure(sim);
        let energy = MechanicalEnergy::measure(sim);
        let (g, sign) = self.protocol.test.gauge();
        CellRow {
            step: sim.step_count(),
            time: sim.time(),
            strain: sign * strain[g],
            stress: sign * stress[g],
            strain_xx: strain[0],
            strain_yy: strain[1],
            strain_zz: strain[2],
            strain_yz: strain[3],
            strain_xz: strain[4],
            strain_xy: strain[5],
            stress_xx: stress[0],
            stress_yy: stress[1],
            stress_zz: stress[2],
            stress_yz: stress[3],
            stress_xz: stress[4],
            stress_xy: stress[5],
            phi: self.solid_volume / sim.periodic_box().volume(),
            z_c: network.z_c,
            bonds: network.bonds,
            broken_tension: broken.tension,
            broken_shear: broken.shear,
            contacts: network.contacts,
            kinetic_energy: energy.kinetic,
            elastic_energy: energy.elastic,
            control_error: state.error,
            at_cap: state.at_cap,
            consolidating: state.main_from.is_none()
                && self.protocol.test.consolidation().is_some(),
        }
    }

    fn after_row(&self, _: &[CellRow], state: &mut ControlState) {
        state.at_cap = false;
    }

    fn control_steps(&self) -> Option<u64> {
        Some(self.protocol.control_steps)
    }

    fn control(&self, sim: &mut System<C, B>, state: &mut ControlState) {
        if state.stiffness.is_none() {
            self.start(sim, state);
        }
        let stress = cell_stress_components(&sim.cell_stress());
        self.soften(sim, state, &stress);
        let dt_control = self.protocol.control_steps as f64 * sim.dt();
        let controls = self.controls(state);
        let (error, capped) = self.update(sim, state, &stress, dt_control);
        state.error = error;
        state.at_cap |= capped;
        if state.main_from.is_none() {
            // settled: a time constant's worth of updates done, the mean
            // error within tolerance and no component at the cap
            let needed = ((state.time_constant / dt_control).ceil() as u64).max(10);
            let mut worst = 0.0f64;
            for c in 0..6 {
                if let Control::Stress(t) = controls[c] {
                    let e = (t - stress[c]) / t.abs().max(1.0);
                    state.mean_error[c] += (e - state.mean_error[c]) / needed as f64;
                    worst = worst.max(state.mean_error[c].abs());
                }
            }
            state.settled += 1;
            if state.settled >= 2 * needed && worst <= self.protocol.tolerance && !capped {
                state.main_from = Some((sim.step_count(), self.test_strain(sim)));
                let g = self.protocol.test.gauge().0;
                let strain = cell_strain(&self.h0, &sim.periodic_box().matrix());
                state.reference_from = (stress[g], strain[g]);
                // a component that stays stress controlled keeps its integral
                let main = self.protocol.test.controls(self.protocol.strain_rate);
                for (i, c) in state.integral.iter_mut().zip(main) {
                    if !matches!(c, Control::Stress(_)) {
                        *i = 0.0;
                    }
                }
            }
        }
    }
}

/// Everything a cell run measured (the controller's state at the end in
/// `loading`).
pub type CellRun = DriverRun<CellRow, ControlState>;

/// Run `protocol` on the cell `sim` (labels: `packing_index`).
pub fn load_cell<B: BondLaw, C: ContactLaw>(
    sim: &mut System<C, B>,
    packing_index: &[usize],
    protocol: CellProtocol,
    analysis: &AnalysisParams,
    bond: &BondParams,
    stop: &AtomicBool,
    observer: &mut dyn Observer<B, C, CellRow, ControlState>,
) -> Result<CellRun> {
    protocol.validate()?;
    let member = vec![Member::Free; sim.state().len()];
    let loading = CellLoading::new(protocol, sim);
    let settings = DriverSettings {
        dump_interval: 0,
        snapshot_strains: &[],
        strain_max: loading.protocol.strain_max,
        until: loading.protocol.until,
        analysis,
        bond,
    };
    let labels = Labels {
        member: &member,
        packing_index,
    };
    Ok(drive(
        sim, &loading, labels, &settings, stop, observer, None,
    ))
}
