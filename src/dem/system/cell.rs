//! The deforming periodic cell: a velocity gradient L moves the cell
//! matrix h = [a b c] as h <- (I + L dt) h and every particle with it,
//! x <- x + (u + L x) dt, where u is the peculiar velocity the particles
//! carry (a particle at rest in the cell's fractional coordinates has
//! u = 0); the pair kinematics add the affine part L d of each branch
//! vector (`kinematics::Flow`), so images across a face move with the cell
//! (what LAMMPS' `fix deform ... remap v` does with ghost velocities).
//! L is upper triangular: h stays in LAMMPS' form (a along x, b in the xy
//! plane), L_xy, L_xz, L_yz are the engineering shear rates.
//!
//! The boundary work is the power of the cell on the pairs, -L : P with
//! P = sum_pairs F d^T (F the force on body 2, d = x2 - x1), trapezoidal
//! over the step as the walls' work; P of the last evaluation is
//! persistent state. The peculiar velocities are not rescaled by L (the
//! -L u term of SLLOD is left out: second order in the strain rate for a
//! quasi-static loading), so the kinetic energy takes no boundary work.

use super::System;
use crate::dem::laws::{BondLaw, ContactLaw};
use crate::error::{Error, Result};
use crate::space::PeriodicBox;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The cell's motion: its velocity gradient and the pair virial of the last
/// evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct CellMotion {
    /// L, 1/s (upper triangular).
    pub(super) velocity_gradient: Matrix3<f64>,
    /// sum F d^T over bonds and contacts at the last evaluation, N m.
    pub(super) pair_virial: Matrix3<f64>,
}

/// A deforming cell's part of a checkpoint: the box now and at the last
/// neighbour build, the velocity gradient and the last pair virial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellState {
    /// The cell now.
    pub periodic_box: PeriodicBox,
    /// The cell at the last neighbour build (the reference positions lie in it).
    pub reference_box: PeriodicBox,
    /// L, 1/s.
    pub velocity_gradient: Matrix3<f64>,
    /// N m.
    pub pair_virial: Matrix3<f64>,
}

/// Bonds or contact slots per chunk of the virial sum (fixed, so the sum
/// is the same for any thread count).
const VIRIAL_CHUNK: usize = 512;

impl<C: ContactLaw, B: BondLaw> System<C, B> {
    /// Deform the cell with velocity gradient `l` (1/s) from the next step
    /// on: upper triangular (L_yx = L_zx = L_zy = 0), every axis periodic,
    /// no walls. A zero `l` holds the cell where it is (and keeps it a
    /// cell: the box is state from the first call on).
    pub fn set_velocity_gradient(&mut self, l: Matrix3<f64>) -> Result<()> {
        self.check_velocity_gradient(&l)?;
        let pair_virial = match self.cell {
            Some(c) => c.pair_virial,
            None => self.pair_virial(),
        };
        self.cell = Some(CellMotion {
            velocity_gradient: l,
            pair_virial,
        });
        Ok(())
    }

    /// Refuse a velocity gradient this system cannot follow, naming why.
    fn check_velocity_gradient(&self, l: &Matrix3<f64>) -> Result<()> {
        if self.bx.periodic != [true; 3] || !self.walls.is_empty() {
            return Err(Error::Other(format!(
                "a deforming cell needs a box periodic on every axis and no walls \
                 (box periodic {:?}, {} walls)",
                self.bx.periodic,
                self.walls.len()
            )));
        }
        if let Some(v) = l.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid("velocity_gradient", v, "finite values"));
        }
        for (name, v) in [
            ("L_yx", l[(1, 0)]),
            ("L_zx", l[(2, 0)]),
            ("L_zy", l[(2, 1)]),
        ] {
            if v != 0.0 {
                return Err(Error::invalid(
                    name,
                    v,
                    "{0} (the cell's velocity gradient is upper triangular; \
                     shear with L_xy, L_xz, L_yz)",
                ));
            }
        }
        Ok(())
    }

    /// The cell's velocity gradient, 1/s (zero when the box is fixed).
    pub fn velocity_gradient(&self) -> Matrix3<f64> {
        self.cell
            .map(|c| c.velocity_gradient)
            .unwrap_or_else(Matrix3::zeros)
    }

    /// Whether the box is a deforming cell ([`System::set_velocity_gradient`]
    /// was called).
    pub fn is_cell(&self) -> bool {
        self.cell.is_some()
    }

    /// sum F d^T over intact bonds and contact pairs at the last evaluation
    /// (F the force on body 2, d = x2 - x1 by the minimum image), N m:
    /// compression positive, P / V is the configurational stress.
    pub fn pair_virial(&self) -> Matrix3<f64> {
        self.sum_pair_virial(&mut Vec::new())
    }

    /// [`System::pair_virial`] with the per-chunk sums in `buf` (reused, so
    /// a step allocates nothing), added in chunk order.
    fn sum_pair_virial(&self, buf: &mut Vec<Matrix3<f64>>) -> Matrix3<f64> {
        let st = &self.state;
        let bx = &self.bx;
        let outer = |i: u32, j: u32, f: &Vector3<f64>| {
            let d = bx.delta_wrapped(&st.position[i as usize], &st.position[j as usize]);
            f * d.transpose()
        };
        self.bonds
            .par_chunks(VIRIAL_CHUNK)
            .zip(self.scratch.bond_out.par_chunks(VIRIAL_CHUNK))
            .map(|(b, o)| {
                let mut m = Matrix3::zeros();
                for (b, o) in b.iter().zip(o) {
                    if b.intact {
                        m += outer(b.i, b.j, &o.force);
                    }
                }
                m
            })
            .collect_into_vec(buf);
        let bonds: Matrix3<f64> = buf.iter().sum();
        self.neighbors
            .pairs()
            .par_chunks(VIRIAL_CHUNK)
            .zip(self.scratch.contact_out.par_chunks(VIRIAL_CHUNK))
            .zip(self.contact_live.par_chunks(VIRIAL_CHUNK))
            .map(|((p, o), l)| {
                let mut m = Matrix3::zeros();
                for ((&(i, j), o), &live) in p.iter().zip(o).zip(l) {
                    if live {
                        m += outer(i, j, &o.force.force);
                    }
                }
                m
            })
            .collect_into_vec(buf);
        bonds + buf.iter().sum::<Matrix3<f64>>()
    }

    /// The stress of the periodic cell, Pa, compression positive: the pair
    /// virial and the kinetic part sum m u u^T of the peculiar velocities,
    /// symmetrised, over the cell volume (the box volume without a cell).
    pub fn cell_stress(&self) -> Matrix3<f64> {
        let st = &self.state;
        let mut k = Matrix3::zeros();
        for (v, m) in st.velocity.iter().zip(&st.mass) {
            k += *m * v * v.transpose();
        }
        let p = match self.cell {
            Some(c) => c.pair_virial,
            None => self.pair_virial(),
        };
        let s = p + k;
        0.5 * (s + s.transpose()) / self.bx.volume()
    }

    /// Move the cell by one step of its velocity gradient (before the drift).
    pub(super) fn advance_cell(&mut self) -> Result<()> {
        let Some(cell) = self.cell else {
            return Ok(());
        };
        let h = (Matrix3::identity() + cell.velocity_gradient * self.dt) * self.bx.matrix();
        let lengths = [h[(0, 0)], h[(1, 1)], h[(2, 2)]];
        let tilt = [h[(0, 1)], h[(0, 2)], h[(1, 2)]];
        let unstable = |check: String, advice: &str| Error::Unstable {
            step: self.step + 1,
            check,
            advice: advice.into(),
        };
        let bx = PeriodicBox::triclinic(lengths, tilt).map_err(|e| {
            unstable(
                format!("the deforming cell left the shapes it can take: {e}"),
                "cell flips are not implemented: keep each engineering shear strain below 0.5 \
                 and every side positive",
            )
        })?;
        let cutoff = self.neighbors.cutoff();
        if bx.min_periodic_side() <= 2.0 * cutoff {
            return Err(unstable(
                format!(
                    "the cell's smallest face distance {:.4e} m fell to twice the neighbour \
                     cutoff {cutoff:.4e} m",
                    bx.min_periodic_side()
                ),
                "use a larger packing or a smaller strain",
            ));
        }
        self.bx = bx;
        Ok(())
    }

    /// The boundary work of this step (trapezoidal in the pair virial before
    /// and after it), booked after the forces; J.
    pub(super) fn book_cell_work(&mut self) -> f64 {
        let Some(cell) = self.cell else {
            return 0.0;
        };
        let mut buf = std::mem::take(&mut self.scratch.virial_buf);
        let p_new = self.sum_pair_virial(&mut buf);
        self.scratch.virial_buf = buf;
        let l = cell.velocity_gradient;
        let work = -0.5 * self.dt * (l.component_mul(&(cell.pair_virial + p_new))).sum();
        self.cell = Some(CellMotion {
            velocity_gradient: l,
            pair_virial: p_new,
        });
        work
    }

    /// The cell's part of a checkpoint (None for a fixed box).
    pub(super) fn cell_state(&self) -> Option<CellState> {
        self.cell.map(|c| CellState {
            periodic_box: self.bx,
            reference_box: *self.neighbors.reference_box(),
            velocity_gradient: c.velocity_gradient,
            pair_virial: c.pair_virial,
        })
    }

    /// Restore the cell's part of a checkpoint.
    pub(super) fn restore_cell(&mut self, s: Option<CellState>) -> Result<()> {
        let Some(s) = s else {
            self.cell = None;
            return Ok(());
        };
        self.check_velocity_gradient(&s.velocity_gradient)?;
        self.bx = s.periodic_box;
        self.neighbors.restore_box(&s.reference_box);
        self.cell = Some(CellMotion {
            velocity_gradient: s.velocity_gradient,
            pair_virial: s.pair_virial,
        });
        Ok(())
    }
}
