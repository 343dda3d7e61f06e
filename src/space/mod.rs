//! Geometry shared by the sampler and the solver: a box with per-axis
//! periodicity (orthorhombic, or triclinic for a sheared periodic cell),
//! minimum-image vectors, and cell lists.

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

/// A box in metres; each axis is periodic or open. Orthorhombic, `[0, L_x)
/// x [0, L_y) x [0, L_z)`, unless tilted: then it is the triclinic cell of
/// edge vectors a = (L_x, 0, 0), b = (xy, L_y, 0), c = (xz, yz, L_z)
/// (LAMMPS' convention, the shape of a periodic cell under shear), periodic
/// in all three directions, and a point is inside when its fractional
/// coordinates ([`PeriodicBox::fractional`]) lie in [0, 1). An untilted box
/// runs exactly the orthorhombic arithmetic.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PeriodicBox {
    /// Side lengths in metres (of a triclinic cell: L_x, L_y, L_z above).
    pub lengths: [f64; 3],
    /// Which axes wrap around.
    pub periodic: [bool; 3],
    /// Tilt factors [xy, xz, yz], m; all zero (and left out of the saved
    /// form, which stays as before) for an orthorhombic box.
    #[serde(default, skip_serializing_if = "untilted")]
    pub tilt: [f64; 3],
}

fn untilted(tilt: &[f64; 3]) -> bool {
    *tilt == [0.0; 3]
}

impl PeriodicBox {
    /// A cube of side `l` (m), periodic in all three directions (the SHS box).
    pub fn cube(l: f64) -> Self {
        Self {
            lengths: [l; 3],
            periodic: [true; 3],
            tilt: [0.0; 3],
        }
    }

    /// An orthorhombic box of sides `lengths` (m).
    pub fn orthorhombic(lengths: [f64; 3], periodic: [bool; 3]) -> Self {
        Self {
            lengths,
            periodic,
            tilt: [0.0; 3],
        }
    }

    /// A triclinic cell, periodic in all three directions: sides `lengths`
    /// and tilt factors `tilt` = [xy, xz, yz] (m). Refused when a side is
    /// not positive or a tilt exceeds half the side it leans along (|xy|,
    /// |xz| <= L_x / 2, |yz| <= L_y / 2: past that the same lattice has a
    /// less skewed cell, and minimum images by fractional rounding would
    /// need more than one shift).
    pub fn triclinic(lengths: [f64; 3], tilt: [f64; 3]) -> Result<Self, String> {
        if !lengths.iter().all(|l| l.is_finite() && *l > 0.0) {
            return Err(format!("cell sides {lengths:?} m: each must be positive"));
        }
        let limits = [
            ("xy", tilt[0], lengths[0]),
            ("xz", tilt[1], lengths[0]),
            ("yz", tilt[2], lengths[1]),
        ];
        for (name, t, side) in limits {
            if !(t.is_finite() && t.abs() <= 0.5 * side) {
                return Err(format!(
                    "cell tilt {name} = {t:e} m: must lie in [-{h:e}, {h:e}] (half the side it leans along)",
                    h = 0.5 * side
                ));
            }
        }
        Ok(Self {
            lengths,
            periodic: [true; 3],
            tilt,
        })
    }

    /// Whether the box is triclinic (some tilt factor is not zero).
    #[inline]
    pub fn is_tilted(&self) -> bool {
        !untilted(&self.tilt)
    }

    /// Box volume in m^3 (the tilt changes no volume: L_x L_y L_z).
    pub fn volume(&self) -> f64 {
        self.lengths.iter().product()
    }

    /// Fractional coordinates s of a point or vector x = s_x a + s_y b +
    /// s_z c (for an orthorhombic box x_k / L_k).
    #[inline]
    pub fn fractional(&self, x: &Vector3<f64>) -> Vector3<f64> {
        let [lx, ly, lz] = self.lengths;
        let [xy, xz, yz] = self.tilt;
        let sz = x.z / lz;
        let sy = (x.y - yz * sz) / ly;
        let sx = (x.x - xy * sy - xz * sz) / lx;
        Vector3::new(sx, sy, sz)
    }

    /// The vector of fractional coordinates `s`: s_x a + s_y b + s_z c.
    #[inline]
    pub fn cartesian(&self, s: &Vector3<f64>) -> Vector3<f64> {
        let [lx, ly, lz] = self.lengths;
        let [xy, xz, yz] = self.tilt;
        Vector3::new(
            lx * s.x + xy * s.y + xz * s.z,
            ly * s.y + yz * s.z,
            lz * s.z,
        )
    }

    /// The cell matrix h = [a b c] (upper triangular; diagonal for an
    /// orthorhombic box), m: x = h s.
    pub fn matrix(&self) -> nalgebra::Matrix3<f64> {
        let [lx, ly, lz] = self.lengths;
        let [xy, xz, yz] = self.tilt;
        nalgebra::Matrix3::new(lx, xy, xz, 0.0, ly, yz, 0.0, 0.0, lz)
    }

    /// The distances between opposite faces, m (the sides of an
    /// orthorhombic box): cutoffs below half the smallest have one
    /// minimum image.
    pub fn face_distances(&self) -> [f64; 3] {
        if !self.is_tilted() {
            return self.lengths;
        }
        let a = self.cartesian(&Vector3::x());
        let b = self.cartesian(&Vector3::y());
        let c = self.cartesian(&Vector3::z());
        let v = self.volume();
        [
            v / b.cross(&c).norm(),
            v / c.cross(&a).norm(),
            v / a.cross(&b).norm(),
        ]
    }

    /// Minimum image of a triclinic cell's vector: its fractional
    /// coordinates rounded to the nearest lattice vector. Exact whenever
    /// the nearest image is shorter than half the smallest face distance
    /// (each of its fractional coordinates is then below 1/2).
    #[inline]
    fn min_image_tilted(&self, d: Vector3<f64>) -> Vector3<f64> {
        let s = self.fractional(&d);
        let n = Vector3::new(s.x.round(), s.y.round(), s.z.round());
        if n == Vector3::zeros() {
            return d;
        }
        d - self.cartesian(&n)
    }

    /// Minimum-image form of a separation vector: along periodic axes the
    /// component is brought into `[-L/2, L/2]` (a triclinic cell: the
    /// fractional coordinates into [-1/2, 1/2]).
    #[inline]
    pub fn min_image(&self, mut d: Vector3<f64>) -> Vector3<f64> {
        if self.is_tilted() {
            return self.min_image_tilted(d);
        }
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
        if self.is_tilted() {
            return self.min_image_tilted(d);
        }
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

    /// A triclinic cell's point shifted by the lattice vector that brings
    /// its fractional coordinates into [0, 1); unchanged (bit for bit) when
    /// they already are.
    fn wrap_tilted(&self, mut p: Vector3<f64>) -> Vector3<f64> {
        // twice at most: a shift can leave a coordinate at 1 by rounding
        for _ in 0..2 {
            let s = self.fractional(&p);
            let n = Vector3::new(s.x.floor(), s.y.floor(), s.z.floor());
            if n == Vector3::zeros() {
                break;
            }
            p -= self.cartesian(&n);
        }
        p
    }

    /// Position wrapped into the primary cell along periodic axes.
    #[inline]
    pub fn wrap(&self, mut p: Vector3<f64>) -> Vector3<f64> {
        if self.is_tilted() {
            return self.wrap_tilted(p);
        }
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
        if self.is_tilted() {
            return self.wrap_tilted(p);
        }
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

    /// The smallest side along a periodic axis, or of a triclinic cell the
    /// smallest face distance (infinite when no axis is periodic): minimum
    /// image is unambiguous for separations below half of it.
    pub fn min_periodic_side(&self) -> f64 {
        let sides = self.face_distances();
        (0..3)
            .filter(|&a| self.periodic[a])
            .map(|a| sides[a])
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
            tilt: [0.0; 3],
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

    fn sheared() -> PeriodicBox {
        PeriodicBox::triclinic([1.0, 1.2, 0.9], [0.3, -0.4, 0.45]).unwrap()
    }

    /// Seeded points spread over a few cells, coordinates in [-2, 2).
    fn points(n: usize) -> Vec<Vector3<f64>> {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut next = move || 4.0 * rng.random::<f64>() - 2.0;
        (0..n)
            .map(|_| Vector3::new(next(), next(), next()))
            .collect()
    }

    #[test]
    fn triclinic_fractional_coordinates_invert() {
        let b = sheared();
        for p in points(200) {
            let back = b.cartesian(&b.fractional(&p));
            assert!((back - p).norm() < 1e-14, "{p} -> {back}");
        }
        // the edge vectors have fractional coordinates of unit vectors
        let c = Vector3::new(-0.4, 0.45, 0.9);
        assert!((b.fractional(&c) - Vector3::z()).norm() < 1e-15);
    }

    #[test]
    fn triclinic_wrap_moves_by_a_lattice_vector_into_the_cell() {
        let b = sheared();
        for p in points(500) {
            let w = b.wrap(p);
            let s = b.fractional(&w);
            for k in 0..3 {
                assert!((0.0..1.0).contains(&s[k]), "{p} wrapped to s = {s}");
            }
            let n = b.fractional(&(p - w));
            for k in 0..3 {
                assert!((n[k] - n[k].round()).abs() < 1e-12, "{p}: shift {n}");
            }
            // a point inside stays bit for bit
            assert_eq!(b.wrap(w), w);
            assert_eq!(b.wrap_near(w), w);
        }
    }

    /// The fractional rounding gives the nearest image whenever that is
    /// shorter than half the smallest face distance: checked against every
    /// image within two cells.
    #[test]
    fn triclinic_min_image_is_the_nearest_image() {
        let b = sheared();
        let half = 0.5 * b.min_periodic_side();
        let mut checked = 0;
        for d in points(2000) {
            let mut best = d;
            for i in -3..=3 {
                for j in -3..=3 {
                    for k in -3..=3 {
                        let n = Vector3::new(i as f64, j as f64, k as f64);
                        let e = d - b.cartesian(&n);
                        if e.norm() < best.norm() {
                            best = e;
                        }
                    }
                }
            }
            let got = b.min_image(d);
            // always an image of d
            let n = b.fractional(&(d - got));
            assert!((n - n.map(f64::round)).norm() < 1e-12);
            if best.norm() < half {
                assert!((got - best).norm() < 1e-12, "{d}: {got} vs nearest {best}");
                checked += 1;
            }
            let (u, w) = (b.wrap(d), b.wrap(0.5 * d));
            assert!((b.delta_wrapped(&u, &w) - b.min_image(w - u)).norm() < 1e-12);
        }
        assert!(checked > 100, "only {checked} short images checked");
    }

    #[test]
    fn triclinic_face_distances_and_refusals() {
        let b = sheared();
        // |a x b| = Lx Ly, so the z face distance is Lz
        assert!((b.face_distances()[2] - 0.9).abs() < 1e-15);
        assert!(b.face_distances()[0] < 1.0 && b.face_distances()[1] < 1.2);
        assert_eq!(b.volume(), 1.0 * 1.2 * 0.9);
        let flat = PeriodicBox::cube(2.0);
        assert_eq!(flat.face_distances(), [2.0; 3]);
        let e = PeriodicBox::triclinic([1.0; 3], [0.6, 0.0, 0.0]).unwrap_err();
        assert!(e.contains("xy") && e.contains("[-5e-1, 5e-1]"), "{e}");
        assert!(PeriodicBox::triclinic([1.0, 0.0, 1.0], [0.0; 3]).is_err());
    }

    #[test]
    fn an_orthorhombic_box_saves_as_before_and_a_tilted_one_reads_back() {
        let flat = PeriodicBox::orthorhombic([1.0, 2.0, 3.0], [true, true, false]);
        let text = serde_json::to_string(&flat).unwrap();
        assert_eq!(
            text,
            r#"{"lengths":[1.0,2.0,3.0],"periodic":[true,true,false]}"#
        );
        assert_eq!(serde_json::from_str::<PeriodicBox>(&text).unwrap(), flat);
        let b = sheared();
        let back: PeriodicBox = serde_json::from_str(&serde_json::to_string(&b).unwrap()).unwrap();
        assert_eq!(back, b);
    }
}
