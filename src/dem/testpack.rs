//! Test utility (feature `test-support`): a loose bonded "random aggregate"
//! packing, standing in for an SHS packing in the solver's tests (it is
//! **not** an equilibrium sticky-hard-sphere state).
//!
//! Spheres of one radius are added one at a time; each new sphere is first
//! tried touching a randomly chosen existing sphere (centre distance 2R times
//! 1 + U(0, 0.5 %), so the pair falls under the 1.5 % bond rule), in a random
//! direction, rejected when it overlaps another sphere or leaves the allowed
//! z range; after 50 rejections it is placed at a random free position
//! instead. This gives connected branched clusters with a bonded coordination
//! number of about 2 to 3 at phi = 0.3.

use crate::space::{CellList, PeriodicBox};
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Radius of `n` equal spheres filling a fraction `phi` of volume `v` (m^3).
pub fn radius_for(n: usize, phi: f64, v: f64) -> f64 {
    (3.0 * phi * v / (4.0 * std::f64::consts::PI * n as f64)).cbrt()
}

fn random_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random::<f64>() * 2.0 - 1.0,
            rng.random::<f64>() * 2.0 - 1.0,
            rng.random::<f64>() * 2.0 - 1.0,
        );
        let n2 = v.norm_squared();
        if n2 > 1e-6 && n2 <= 1.0 {
            return v / n2.sqrt();
        }
    }
}

/// `n` non-overlapping centres of radius `radius` (m) in `bx`, with
/// z in [`z_lo` + R, `z_hi` - R]; deterministic for a given `seed`.
/// Returns fewer than `n` centres only if no free position is found in
/// 10 000 random tries (the fraction is then too high for this method).
pub fn random_aggregate(
    n: usize,
    radius: f64,
    bx: &PeriodicBox,
    z_lo: f64,
    z_hi: f64,
    seed: u64,
) -> Vec<Vector3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = 2.0 * radius;
    let (zmin, zmax) = (z_lo + radius, z_hi - radius);
    let mut cells = CellList::new(
        bx,
        d,
        [0.0, 0.0, z_lo],
        [bx.lengths[0], bx.lengths[1], z_hi],
    );
    let mut pos: Vec<Vector3<f64>> = Vec::with_capacity(n);
    let free = |p: &Vector3<f64>, pos: &[Vector3<f64>], cells: &CellList| {
        let mut ok = true;
        cells.for_each_near(p, |j| {
            if bx.delta(p, &pos[j]).norm_squared() < d * d * (1.0 - 1e-12) {
                ok = false;
            }
        });
        ok
    };
    let random_point = |rng: &mut ChaCha8Rng| {
        Vector3::new(
            rng.random::<f64>() * bx.lengths[0],
            rng.random::<f64>() * bx.lengths[1],
            zmin + rng.random::<f64>() * (zmax - zmin),
        )
    };
    while pos.len() < n {
        let mut placed = None;
        if !pos.is_empty() {
            for _ in 0..50 {
                let k = rng.random_range(0..pos.len());
                let gap = 1.0 + 0.005 * rng.random::<f64>();
                let p = bx.wrap(pos[k] + random_unit(&mut rng) * d * gap);
                if p.z >= zmin && p.z <= zmax && free(&p, &pos, &cells) {
                    placed = Some(p);
                    break;
                }
            }
        }
        if placed.is_none() {
            for _ in 0..10_000 {
                let p = random_point(&mut rng);
                if free(&p, &pos, &cells) {
                    placed = Some(p);
                    break;
                }
            }
        }
        match placed {
            Some(p) => {
                pos.push(p);
                cells.rebuild(&pos);
            }
            None => break,
        }
    }
    pos
}
