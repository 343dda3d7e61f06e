//! The energy account (work of walls, external loads and prescribed motion,
//! dissipation, energy released by failures), the mechanical energy for the
//! energy check, and the momenta.

use super::chunks::{CHUNK, MAX_WALLS};
use super::{Slot, System};
use crate::dem::laws::{BondLaw, ContactLaw};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Energy account, J.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Energies {
    /// sum m v^2 / 2.
    pub kinetic_translational: f64,
    /// sum I w^2 / 2.
    pub kinetic_rotational: f64,
    /// Elastic energy of intact bonds.
    pub bond_elastic: f64,
    /// Elastic energy of contacts (sphere-sphere and sphere-wall).
    pub contact_elastic: f64,
    /// Work done on the particles by the walls since the start.
    pub work_walls: f64,
    /// Work done by external forces/torques and by prescribed motion since the start.
    pub work_external: f64,
    /// Work done on the particles by a deforming cell since the start
    /// (left out of the saved form while zero).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub work_cell: f64,
    /// Energy dissipated by dashpots, friction slip, contact opening (shear
    /// spring energy) and local damping, as booked by the laws (see
    /// [`crate::dem::laws::linear_contact`]); the account closes to the
    /// O(dt^2) energy error of Verlet (`tests/suite/dem_invariants.rs`).
    pub dissipated: f64,
    /// Elastic energy lost when bonds failed.
    pub released_by_failures: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl Energies {
    /// Kinetic + elastic.
    pub fn mechanical(&self) -> f64 {
        self.kinetic_translational
            + self.kinetic_rotational
            + self.bond_elastic
            + self.contact_elastic
    }
}

impl<C: ContactLaw, B: BondLaw> System<C, B> {
    /// Book the work of the walls (trapezoidal in the wall loads before,
    /// `wall_f_old`, and after the step), of external loads and prescribed
    /// motion, of a deforming cell, and the dissipation of this step.
    pub(super) fn book_energy(&mut self, wall_f_old: &[Vector3<f64>; MAX_WALLS]) {
        let dt = self.dt;
        let tp = self.scratch.forces_totals;
        let wall_f_new = self.wall_loads_on_particles();
        let mut w_walls = 0.0;
        for (k, w) in self.walls.iter().enumerate() {
            // (a wall normal to z: the x and y terms are zeros, the sum the
            // z-only product)
            w_walls += ((wall_f_old[k] + wall_f_new[k]) * 0.5).dot(&w.velocity) * dt;
        }
        let w_ext = tp.work;
        let w_cell = self.book_cell_work();
        let diss = self.scratch.forces_totals.dissipated;
        self.energy.work_walls += w_walls;
        self.energy.work_external += w_ext;
        self.energy.dissipated += diss;
        self.energy_budget += w_walls.max(0.0) + w_ext.max(0.0);
        if self.cell.is_some() {
            self.energy.work_cell += w_cell;
            self.energy_budget += w_cell.max(0.0);
        }
    }

    /// The forces of the walls on the particles at the last evaluation, N.
    pub(super) fn wall_loads_on_particles(&self) -> [Vector3<f64>; MAX_WALLS] {
        let mut out = [Vector3::zeros(); MAX_WALLS];
        for (k, f) in self.wall_forces.iter().enumerate() {
            out[k] = -*f;
        }
        out
    }

    /// Kinetic + elastic energy (as [`Energies::mechanical`]) by fixed-chunk
    /// parallel sums (deterministic for any thread count), for the energy check.
    pub(super) fn mechanical_energy(&mut self) -> f64 {
        let buf = &mut self.scratch.energy_buf;
        let bl = &self.bond_law;
        let mut total = 0.0;
        let st = &self.state;
        st.velocity
            .par_chunks(CHUNK)
            .zip(st.angular_velocity.par_chunks(CHUNK))
            .zip(st.mass.par_chunks(CHUNK))
            .zip(st.inertia.par_chunks(CHUNK))
            .map(|(((v, w), m), i)| {
                let mut e = 0.0;
                for k in 0..v.len() {
                    e += 0.5 * m[k] * v[k].norm_squared() + 0.5 * i[k] * w[k].norm_squared();
                }
                e
            })
            .collect_into_vec(buf);
        total += buf.iter().sum::<f64>();
        self.bonds
            .par_chunks(CHUNK)
            .map(|c| {
                c.iter()
                    .filter(|b| b.intact)
                    .map(|b| bl.energy(&b.state))
                    .sum::<f64>()
            })
            .collect_into_vec(buf);
        total += buf.iter().sum::<f64>();
        // slots that are not live hold no energy
        let slots = |out: &[Slot], live: &[bool], buf: &mut Vec<f64>| {
            out.par_chunks(CHUNK)
                .zip(live.par_chunks(CHUNK))
                .map(|(o, l)| {
                    o.iter()
                        .zip(l)
                        .filter(|(_, l)| **l)
                        .map(|(s, _)| s.energy)
                        .sum::<f64>()
                })
                .collect_into_vec(buf);
            buf.iter().sum::<f64>()
        };
        total += slots(&self.scratch.contact_out, &self.contact_live, buf);
        total += slots(&self.scratch.wall_out, &self.wall_live, buf);
        total
    }

    /// Energies now.
    pub fn energies(&self) -> Energies {
        let mut e = self.energy;
        e.kinetic_translational = self.state.kinetic_translational();
        e.kinetic_rotational = self.state.kinetic_rotational();
        e.bond_elastic = self
            .bonds
            .iter()
            .filter(|b| b.intact)
            .map(|b| self.bond_law.report(&b.state).energy)
            .sum();
        e.contact_elastic = self
            .scratch
            .contact_out
            .iter()
            .chain(&self.scratch.wall_out)
            .map(|s| s.energy)
            .sum();
        e
    }

    /// Total linear momentum, kg m/s.
    pub fn linear_momentum(&self) -> Vector3<f64> {
        let st = &self.state;
        st.velocity.iter().zip(&st.mass).map(|(v, m)| v * *m).sum()
    }

    /// Angular momentum about the centre of mass including spins, kg m^2/s.
    /// Positions are unwrapped relative to particle 0 by the minimum image
    /// (valid for a cluster smaller than half the box).
    pub fn angular_momentum(&self) -> Vector3<f64> {
        let st = &self.state;
        let x0 = st.position[0];
        let rel: Vec<Vector3<f64>> = st.position.iter().map(|p| self.bx.delta(&x0, p)).collect();
        let mt: f64 = st.mass.iter().sum();
        let com: Vector3<f64> = rel
            .iter()
            .zip(&st.mass)
            .map(|(r, m)| r * *m)
            .sum::<Vector3<f64>>()
            / mt;
        let mut l = Vector3::zeros();
        for (i, r) in rel.iter().enumerate() {
            l += (r - com).cross(&(st.velocity[i] * st.mass[i]))
                + st.angular_velocity[i] * st.inertia[i];
        }
        l
    }
}
