//! Measures of the contact manifolds and exact placement on them.
//!
//! For a test sphere at `x` and partners at `x_a` (all of diameter `d`), the
//! contact constraints are `f_a(x) = |x - x_a| - d = 0`, with gradients the unit
//! vectors `n_a = (x - x_a) / d`. The measure the Boltzmann factor
//! `prod_a w delta(f_a)` puts on the solution set is (co-area formula)
//!
//! * one partner: the sphere area `4 pi d^2`;
//! * two partners at distance `s < 2d`: the circle of radius
//!   `rho = sqrt(d^2 - s^2/4)` weighted by `1 / |n_1 x n_2|`; the angle between
//!   `n_1` and `n_2` has `sin = s rho / d^2`, constant along the circle, so the
//!   measure is `2 pi rho d^2 / (s rho) = 2 pi d^2 / s` ([`pair_measure`]);
//! * three partners whose spheres meet in two points: `sum 1/|det(n_1,n_2,n_3)|`
//!   over both points; with `a = x_2 - x_1`, `b = x_3 - x_1` and the points at
//!   height `h = sqrt(d^2 - R^2)` above the circumcentre (`R` the
//!   circumradius), `|det| = h |a x b| / d^3`, so the measure is
//!   `2 d^3 / (h |a x b|)` ([`triplet_measure`]).

use nalgebra::Vector3;
use std::f64::consts::PI;

/// Measure `2 pi d^2 / s` of the double-contact circle of two partners at distance `s`.
#[inline]
pub(crate) fn pair_measure(d: f64, s: f64) -> f64 {
    2.0 * PI * d * d / s
}

/// Triple-contact measure (vector form, used to check [`triplet_measure_sides`]) for partners at `x_1`, `x_1 + a`, `x_1 + b`:
/// `Some(2 d^3 / (h |a x b|))` when the three `d`-spheres meet in two points.
#[cfg(test)]
pub(crate) fn triplet_measure(a: &Vector3<f64>, b: &Vector3<f64>, d: f64) -> Option<f64> {
    let cr = a.cross(b);
    let c2 = cr.norm_squared();
    if c2 <= 0.0 {
        return None;
    }
    let ab = a - b;
    let r2 = a.norm_squared() * b.norm_squared() * ab.norm_squared() / (4.0 * c2);
    let d2 = d * d;
    if r2 >= d2 {
        return None;
    }
    let h = (d2 - r2).sqrt();
    if h <= 0.0 {
        return None;
    }
    Some(2.0 * d2 * d / (h * c2.sqrt()))
}

/// [`triplet_measure`] from the three squared side lengths, `4 d^3 / (sqrt(16 A^2) h)`
/// with `16 A^2 = 4 p q - (p + q - r)^2` and `R^2 = p q r / (16 A^2)`. The sides
/// are sorted first, so the result is bit-identical whichever member computes it.
#[inline]
pub(crate) fn triplet_measure_sides(p: f64, q: f64, r: f64, d: f64) -> Option<f64> {
    let (mut p, mut q, mut r) = (p, q, r);
    if p > q {
        std::mem::swap(&mut p, &mut q);
    }
    if q > r {
        std::mem::swap(&mut q, &mut r);
    }
    if p > q {
        std::mem::swap(&mut p, &mut q);
    }
    let t = p + q - r;
    let a16 = 4.0 * p * q - t * t;
    if a16 <= 0.0 {
        return None;
    }
    let r2 = p * q * r / a16;
    let d2 = d * d;
    if r2 >= d2 {
        return None;
    }
    let h = (d2 - r2).sqrt();
    if h <= 0.0 {
        return None;
    }
    Some(4.0 * d2 * d / (a16.sqrt() * h))
}

/// The two triple-contact points relative to `x_1` (see [`triplet_measure`]);
/// `upper` picks the side of `a x b`. `None` if the spheres do not meet.
#[inline]
pub(crate) fn triplet_point(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    d: f64,
    upper: bool,
) -> Option<Vector3<f64>> {
    let cr = a.cross(b);
    let c2 = cr.norm_squared();
    if c2 <= 0.0 {
        return None;
    }
    let aa = a.norm_squared();
    let bb = b.norm_squared();
    // circumcentre relative to x_1
    let c = (b * aa - a * bb).cross(&cr) / (2.0 * c2);
    let r2 = c.norm_squared();
    let d2 = d * d;
    if r2 >= d2 {
        return None;
    }
    let h = (d2 - r2).sqrt();
    let nrm = cr / c2.sqrt();
    Some(if upper { c + nrm * h } else { c - nrm * h })
}

/// Two unit vectors completing the unit vector `e` to an orthonormal basis.
#[inline]
pub(crate) fn perpendicular_basis(e: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let t = if e.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = e.cross(&t).normalize();
    let e2 = e.cross(&e1);
    (e1, e2)
}

/// Point at angle `psi` on the double-contact circle of partners at `x_1`
/// and `x_1 + a` (`|a| < 2d`), relative to `x_1`.
#[inline]
pub(crate) fn circle_point(a: &Vector3<f64>, d: f64, psi: f64) -> Vector3<f64> {
    let s = a.norm();
    let e = a / s;
    let rho = (d * d - 0.25 * s * s).max(0.0).sqrt();
    let (e1, e2) = perpendicular_basis(&e);
    a * 0.5 + (e1 * psi.cos() + e2 * psi.sin()) * rho
}

/// Uniform unit vector from two uniforms in `[0, 1)`.
#[inline]
pub(crate) fn unit_vector(u: f64, v: f64) -> Vector3<f64> {
    let z = 2.0 * u - 1.0;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let ph = 2.0 * PI * v;
    Vector3::new(r * ph.cos(), r * ph.sin(), z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_are_on_all_spheres() {
        let d = 0.7;
        let a = Vector3::new(0.9, 0.1, -0.2);
        let b = Vector3::new(0.3, 0.85, 0.15);
        let m = triplet_measure(&a, &b, d).expect("the spheres meet");
        for up in [true, false] {
            let p = triplet_point(&a, &b, d, up).expect("the spheres meet");
            assert!((p.norm() - d).abs() < 1e-14);
            assert!(((p - a).norm() - d).abs() < 1e-14);
            assert!(((p - b).norm() - d).abs() < 1e-14);
            // measure = 2 / |det(n1, n2, n3)|
            let n1 = p / d;
            let n2 = (p - a) / d;
            let n3 = (p - b) / d;
            let det = n1.dot(&n2.cross(&n3)).abs();
            assert!((m - 2.0 / det).abs() < 1e-10 * m);
        }
        for k in 0..8 {
            let p = circle_point(&a, d, k as f64);
            assert!((p.norm() - d).abs() < 1e-14);
            assert!(((p - a).norm() - d).abs() < 1e-14);
        }
        assert!(triplet_measure(&(a * 1.5), &(b * 1.5), d).is_none());
        let ms = triplet_measure_sides(
            a.norm_squared(),
            (a - b).norm_squared(),
            b.norm_squared(),
            d,
        )
        .expect("the spheres meet");
        assert!((ms - m).abs() < 1e-12 * m);
    }
}
