//! Probes: small measurements of a loaded specimen, each one concept, that
//! the compression loop composes into its curve rows and that any other
//! loading can reuse (the platen reactions, the axial gauge, the bonded
//! coordination, the mechanical energy, the bond stresses, the failure
//! count, the virial stress).

use super::setup::{Member, SpecimenInfo};
use crate::dem::laws::{BondLaw, ContactLaw, FailureMode};
use crate::dem::{FailureEvent, System};
use crate::experiment::params::BondParams;
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

/// The reactions of the two platens along z, N, compression positive: the
/// force of the particles on each wall plus the forces on the spheres the
/// platen grips (walls 0 = bottom, 1 = top).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatenReactions {
    /// Top (moving) platen, N.
    pub top: f64,
    /// Bottom (fixed) platen, N.
    pub bottom: f64,
}

impl PlatenReactions {
    /// Read them off `sim`; `member` says which platen grips each sphere.
    pub fn measure<C: ContactLaw, B: BondLaw>(sim: &System<C, B>, member: &[Member]) -> Self {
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
        Self { top, bottom }
    }
}

/// Index of the top (moving) platen's wall in a specimen (0 = bottom).
pub const TOP_WALL: usize = 1;

/// The specimen's axial gauge: the top platen's travel (from the wall's
/// position, whatever moved it), the axial strain (travel over the initial
/// height H0) and the volume fraction at the current height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxialGauge {
    /// Initial height H0, m.
    height: f64,
    /// Volume fraction at H0.
    phi0: f64,
    /// Top wall position where the loading starts, m.
    top_wall_z0: f64,
}

impl AxialGauge {
    /// The gauge of a specimen whose loading starts now (`sim` in its
    /// initial state).
    pub fn new<C: ContactLaw, B: BondLaw>(info: &SpecimenInfo, sim: &System<C, B>) -> Self {
        Self {
            height: info.height,
            phi0: info.phi0,
            top_wall_z0: sim.walls()[TOP_WALL].point.z,
        }
    }

    /// Travel of the top platen of `sim` since the start, m, compression
    /// positive.
    pub fn displacement<C: ContactLaw, B: BondLaw>(&self, sim: &System<C, B>) -> f64 {
        self.top_wall_z0 - sim.walls()[TOP_WALL].point.z
    }

    /// Axial strain eps_zz at a travel of `displacement` (m).
    pub fn strain(&self, displacement: f64) -> f64 {
        displacement / self.height
    }

    /// Volume fraction N V_sphere / (A H) at H = H0 - `displacement`.
    pub fn phi(&self, displacement: f64) -> f64 {
        self.phi0 * self.height / (self.height - displacement)
    }
}

/// The travel (m) at `step` of a run of steps whose travel was measured at
/// its ends, `start` and `end` (step, travel): linear in the step, as a
/// wall moving at a constant speed travels the same increment each step,
/// and exactly `end.1` at `end.0` (failure events inside a run of steps
/// get their strain from it).
pub fn travel_at(step: u64, start: (u64, f64), end: (u64, f64)) -> f64 {
    if end.0 <= start.0 || step >= end.0 {
        return end.1;
    }
    let before_end = (end.0 - step) as f64 / (end.0 - start.0) as f64;
    end.1 - (end.1 - start.1) * before_end
}

/// The virial (Love-Weber) stress of the spheres over a volume, Pa,
/// compression positive: sigma = (sum over bonds and touching contacts of
/// f_j (x) d_ij + sum over spheres of m v (x) v) / V, with f_j the pair's
/// force on its second sphere and d_ij = x_j - x_i its minimum-image branch
/// vector; the symmetric part (the bonds' couples only make it asymmetric).
/// In static equilibrium inside rigid walls it equals the walls' traction
/// over the volume they enclose; in a periodic cell it is the cell's
/// stress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VirialStress {
    /// The stress tensor, Pa.
    pub tensor: Matrix3<f64>,
    /// Its kinetic part alone, Pa.
    pub kinetic: Matrix3<f64>,
}

impl VirialStress {
    /// Measure on `sim` over `volume` (m^3).
    pub fn measure<C: ContactLaw, B: BondLaw>(sim: &System<C, B>, volume: f64) -> Self {
        let st = sim.state();
        let bx = sim.periodic_box();
        let mut pairs = Matrix3::zeros();
        let mut add = |i: usize, j: usize, f: &Vector3<f64>| {
            let d = bx.delta(&st.position[i], &st.position[j]);
            pairs += f * d.transpose();
        };
        for (k, b) in sim.bonds().enumerate() {
            if b.intact {
                add(b.i as usize, b.j as usize, &sim.bond_force(k).force);
            }
        }
        for ((i, j), f) in sim.contact_forces() {
            add(i, j, &f.force);
        }
        let mut kinetic = Matrix3::zeros();
        for (v, m) in st.velocity.iter().zip(&st.mass) {
            kinetic += *m * v * v.transpose();
        }
        let sym = |m: Matrix3<f64>| 0.5 * (m + m.transpose()) / volume;
        Self {
            tensor: sym(pairs + kinetic),
            kinetic: sym(kinetic),
        }
    }
}

/// The bonded network's coordination and the touching contacts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coordination {
    /// Intact bonds.
    pub bonds: usize,
    /// Cohesive coordination number 2 (intact bonds) / N.
    pub z_c: f64,
    /// Touching sphere-sphere contacts.
    pub contacts: usize,
}

impl Coordination {
    /// Count on `sim`.
    pub fn measure<C: ContactLaw, B: BondLaw>(sim: &System<C, B>) -> Self {
        let bonds = sim.intact_bonds();
        Self {
            bonds,
            z_c: 2.0 * bonds as f64 / sim.state().len() as f64,
            contacts: sim.touching_contacts(),
        }
    }
}

/// Kinetic and elastic energy, J.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MechanicalEnergy {
    /// Translation + rotation, J.
    pub kinetic: f64,
    /// Stored in bonds and contacts, J.
    pub elastic: f64,
}

impl MechanicalEnergy {
    /// Read off `sim`.
    pub fn measure<C: ContactLaw, B: BondLaw>(sim: &System<C, B>) -> Self {
        let e = sim.energies();
        Self {
            kinetic: e.kinetic_translational + e.kinetic_rotational,
            elastic: e.bond_elastic + e.contact_elastic,
        }
    }
}

/// The stresses of one intact bond (a row of `bond_stress_<strain>.csv`,
/// the paper's Fig. 7).
#[derive(Debug, Clone, Default, Serialize, serde::Deserialize)]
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

/// The stresses of every intact bond of `sim`, over the strengths of
/// `bond` (a central spring's over Table I's, as its beam has them);
/// `packing_index` names the spheres by their packing index.
pub fn bond_stresses<C: ContactLaw, B: BondLaw>(
    sim: &System<C, B>,
    packing_index: &[usize],
    bond: &BondParams,
) -> Vec<BondStressRow> {
    let beam = bond.beam();
    sim.bonds()
        .enumerate()
        .filter(|(_, b)| b.intact)
        .map(|(k, b)| {
            let r = sim.bond_report(k);
            BondStressRow {
                bond: k,
                i: packing_index[b.i as usize],
                j: packing_index[b.j as usize],
                tension_ratio: r.sigma_t_max / beam.tensile_strength,
                shear_ratio: r.sigma_s_max / beam.shear_strength,
                normal_force: r.normal_force,
            }
        })
        .collect()
}

/// Bonds broken so far, by mode.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct FailureCount {
    /// Broken in tension.
    pub tension: usize,
    /// Broken in shear.
    pub shear: usize,
}

impl FailureCount {
    /// Count one failure.
    pub fn record(&mut self, e: &FailureEvent) {
        match e.mode {
            FailureMode::Tension => self.tension += 1,
            FailureMode::Shear => self.shear += 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn travel_inside_a_run_of_steps_is_linear_and_exact_at_its_end() {
        let (start, end) = ((100, 0.25), (200, 0.75));
        assert_eq!(travel_at(200, start, end), 0.75);
        assert_eq!(travel_at(150, start, end), 0.5);
        assert!((travel_at(101, start, end) - 0.255).abs() < 1e-15);
        // a run of no steps: its end
        assert_eq!(travel_at(100, (100, 0.25), (100, 0.25)), 0.25);
    }
}
