//! Geometry shared by the sampler and the solver: an orthorhombic box with
//! per-axis periodicity, minimum-image vectors, and cell lists.

mod cells;
pub use cells::CellList;

/// An order of `positions` by cubic cells of side `cell` (m): by z cell, then
/// y, then x, stable within a cell. Spheres close in space get close
/// indices, so a solver that works through contiguous index ranges reads
/// their data from the same cache lines and the same thread's range.
pub fn spatial_order(positions: &[Vector3<f64>], cell: f64) -> Vec<usize> {
    let key = |p: &Vector3<f64>| {
        (
            (p.z / cell).floor() as i64,
            (p.y / cell).floor() as i64,
            (p.x / cell).floor() as i64,
        )
    };
    let mut order: Vec<usize> = (0..positions.len()).collect();
    order.sort_by_key(|&k| key(&positions[k]));
    order
}

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Orthorhombic box `[0, L_x) x [0, L_y) x [0, L_z)` in metres; each axis is periodic or open.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PeriodicBox {
    /// Side lengths in metres.
    pub lengths: [f64; 3],
    /// Which axes wrap around.
    pub periodic: [bool; 3],
}

impl PeriodicBox {
    /// A cube of side `l` (m), periodic in all three directions (the SHS box).
    pub fn cube(l: f64) -> Self {
        Self {
            lengths: [l; 3],
            periodic: [true; 3],
        }
    }

    /// Box volume in m^3.
    pub fn volume(&self) -> f64 {
        self.lengths.iter().product()
    }

    /// Minimum-image form of a separation vector: along periodic axes the
    /// component is brought into `[-L/2, L/2]`.
    #[inline]
    pub fn min_image(&self, mut d: Vector3<f64>) -> Vector3<f64> {
        for a in 0..3 {
            if self.periodic[a] {
                let l = self.lengths[a];
                d[a] -= l * (d[a] / l).round();
            }
        }
        d
    }

    /// Minimum image of `b - a` for two points already wrapped into the box
    /// (so each periodic component of `b - a` lies in (-L, L)): one compare
    /// and shift per axis instead of a rounding, for hot loops.
    #[inline]
    pub fn delta_wrapped(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
        let mut d = b - a;
        for ax in 0..3 {
            if self.periodic[ax] {
                let l = self.lengths[ax];
                if d[ax] > 0.5 * l {
                    d[ax] -= l;
                } else if d[ax] < -0.5 * l {
                    d[ax] += l;
                }
            }
        }
        d
    }

    /// Separation `b - a` under the minimum image convention.
    #[inline]
    pub fn delta(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
        self.min_image(b - a)
    }

    /// Position wrapped into the primary cell along periodic axes.
    #[inline]
    pub fn wrap(&self, mut p: Vector3<f64>) -> Vector3<f64> {
        for a in 0..3 {
            if self.periodic[a] {
                let l = self.lengths[a];
                p[a] -= l * (p[a] / l).floor();
                // floor can leave p == l after rounding; keep the half-open interval.
                if p[a] >= l {
                    p[a] -= l;
                }
            }
        }
        p
    }

    /// [`PeriodicBox::wrap`] for a point at most one box length outside the
    /// primary cell (a particle after one time step): compare and shift
    /// instead of `floor`, for hot loops. Falls back to `wrap` further out.
    #[inline]
    pub fn wrap_near(&self, mut p: Vector3<f64>) -> Vector3<f64> {
        for a in 0..3 {
            if self.periodic[a] {
                let l = self.lengths[a];
                if p[a] >= l {
                    p[a] -= l;
                } else if p[a] < 0.0 {
                    p[a] += l;
                }
                if !(p[a] >= 0.0 && p[a] < l) {
                    return self.wrap(p);
                }
            }
        }
        p
    }

    /// The smallest side along a periodic axis (infinite when none is periodic):
    /// minimum image is unambiguous for separations below half of it.
    pub fn min_periodic_side(&self) -> f64 {
        (0..3)
            .filter(|&a| self.periodic[a])
            .map(|a| self.lengths[a])
            .fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_image_and_wrap() {
        let b = PeriodicBox {
            lengths: [1.0, 2.0, 3.0],
            periodic: [true, true, false],
        };
        let d = b.min_image(Vector3::new(0.9, -1.6, 2.9));
        assert!((d - Vector3::new(-0.1, 0.4, 2.9)).norm() < 1e-12);
        let p = b.wrap(Vector3::new(-0.25, 4.5, -1.0));
        let (u, w) = (
            b.wrap(Vector3::new(0.95, 1.9, 0.1)),
            b.wrap(Vector3::new(0.02, 0.1, 2.0)),
        );
        assert!((b.delta_wrapped(&u, &w) - b.delta(&u, &w)).norm() < 1e-12);
        for q in [
            Vector3::new(1.05, -0.1, 0.3),
            Vector3::new(-0.25, 4.5, -1.0),
            Vector3::new(-1e-17, 2.0, 0.0),
        ] {
            assert_eq!(b.wrap_near(q), b.wrap(q));
        }
        assert!((p - Vector3::new(0.75, 0.5, -1.0)).norm() < 1e-12);
    }
}
