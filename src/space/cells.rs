//! Cell lists: space cut into cells no smaller than a cutoff, so that every
//! pair closer than the cutoff sits in the same or adjacent cells.
//!
//! Two uses share this type: the SHS sampler moves one particle at a time
//! ([`CellList::move_particle`], O(1)), the DEM rebuilds the whole list every
//! few steps ([`CellList::rebuild`], no allocation once warm).

use super::PeriodicBox;
use nalgebra::Vector3;

/// Cell list over a [`PeriodicBox`]. Along open axes the grid spans
/// `[lo, hi]` given at construction and points outside are clamped into the
/// edge cells, which keeps neighbour search correct (clamping is monotone).
/// A triclinic box is cut along its fractional coordinates, each axis into
/// slabs no thinner than the cutoff between their faces, so that points
/// closer than the cutoff again lie in the same or adjacent cells (their
/// fractional coordinates differ by at most cutoff / face distance).
#[derive(Debug, Clone)]
pub struct CellList {
    /// The triclinic box whose fractional coordinates are binned; `None`
    /// for an orthorhombic one (binned by position).
    tilted: Option<PeriodicBox>,
    n: [usize; 3],
    cell_len: [f64; 3],
    lo: [f64; 3],
    periodic: [bool; 3],
    members: Vec<Vec<u32>>,
    cell_of: Vec<u32>,
    slot_of: Vec<u32>,
    /// Cell offsets per axis, deduplicated when an axis has fewer than 3 cells.
    offsets: [Vec<isize>; 3],
}

impl CellList {
    /// Grid for `bx` with cells of side at least `cutoff` (m). `lo`/`hi` bound
    /// the open axes (ignored on periodic ones, which span `[0, L)`).
    pub fn new(bx: &PeriodicBox, cutoff: f64, lo: [f64; 3], hi: [f64; 3]) -> Self {
        assert!(cutoff > 0.0, "cell cutoff must be positive");
        let tilted = bx.is_tilted();
        assert!(
            !tilted || bx.periodic == [true; 3],
            "a triclinic box is periodic on every axis"
        );
        // a periodic axis spans the distance between its faces (the side of
        // an orthorhombic box)
        let widths = bx.face_distances();
        let mut n = [1usize; 3];
        let mut cell_len = [0.0; 3];
        let mut lo_used = [0.0; 3];
        let mut offsets: [Vec<isize>; 3] = Default::default();
        for a in 0..3 {
            let (l0, span) = if bx.periodic[a] {
                (0.0, widths[a])
            } else {
                (lo[a], (hi[a] - lo[a]).max(cutoff))
            };
            // Cap the count so a tiny cutoff cannot allocate absurd grids.
            n[a] = ((span / cutoff).floor() as usize).clamp(1, 1 << 10);
            // a triclinic grid bins fractional coordinates: cells 1/n wide
            cell_len[a] = if tilted {
                1.0 / n[a] as f64
            } else {
                span / n[a] as f64
            };
            lo_used[a] = l0;
            let mut off: Vec<isize> = vec![-1, 0, 1];
            if bx.periodic[a] && n[a] < 3 {
                off = (0..n[a] as isize).collect();
            }
            offsets[a] = off;
        }
        let total = n[0] * n[1] * n[2];
        Self {
            tilted: tilted.then_some(*bx),
            n,
            cell_len,
            lo: lo_used,
            periodic: bx.periodic,
            members: vec![Vec::new(); total],
            cell_of: Vec::new(),
            slot_of: Vec::new(),
            offsets,
        }
    }

    #[inline]
    fn coord(&self, p: &Vector3<f64>) -> [isize; 3] {
        if let Some(bx) = &self.tilted {
            let s = bx.fractional(p);
            return [0, 1, 2].map(|a| {
                ((s[a] / self.cell_len[a]).floor() as isize).rem_euclid(self.n[a] as isize)
            });
        }
        let mut c = [0isize; 3];
        for a in 0..3 {
            let mut i = ((p[a] - self.lo[a]) / self.cell_len[a]).floor() as isize;
            let n = self.n[a] as isize;
            if self.periodic[a] {
                i = i.rem_euclid(n);
            } else {
                i = i.clamp(0, n - 1);
            }
            c[a] = i;
        }
        c
    }

    #[inline]
    fn index(&self, c: [isize; 3]) -> usize {
        (c[0] as usize) + self.n[0] * ((c[1] as usize) + self.n[1] * (c[2] as usize))
    }

    /// Cell index of a point.
    #[inline]
    pub fn cell_index(&self, p: &Vector3<f64>) -> usize {
        self.index(self.coord(p))
    }

    /// Put every particle into its cell, reusing the allocations.
    pub fn rebuild(&mut self, positions: &[Vector3<f64>]) {
        for m in &mut self.members {
            m.clear();
        }
        self.cell_of.clear();
        self.slot_of.clear();
        for (i, p) in positions.iter().enumerate() {
            let c = self.cell_index(p);
            self.cell_of.push(c as u32);
            self.slot_of.push(self.members[c].len() as u32);
            self.members[c].push(i as u32);
        }
    }

    /// Update particle `i` after it moved to `p` (O(1)).
    pub fn move_particle(&mut self, i: usize, p: &Vector3<f64>) {
        let new_c = self.cell_index(p);
        let old_c = self.cell_of[i] as usize;
        if new_c == old_c {
            return;
        }
        let slot = self.slot_of[i] as usize;
        let cell = &mut self.members[old_c];
        cell.swap_remove(slot);
        if slot < cell.len() {
            let moved = cell[slot] as usize;
            self.slot_of[moved] = slot as u32;
        }
        self.slot_of[i] = self.members[new_c].len() as u32;
        self.members[new_c].push(i as u32);
        self.cell_of[i] = new_c as u32;
    }

    /// Call `f(j)` for every particle in the cells around `p` (a superset of
    /// those within the cutoff). Each particle is visited once.
    #[inline]
    pub fn for_each_near(&self, p: &Vector3<f64>, mut f: impl FnMut(usize)) {
        let c = self.coord(p);
        for &dz in &self.offsets[2] {
            let Some(z) = self.shift(c[2], dz, 2) else {
                continue;
            };
            for &dy in &self.offsets[1] {
                let Some(y) = self.shift(c[1], dy, 1) else {
                    continue;
                };
                for &dx in &self.offsets[0] {
                    let Some(x) = self.shift(c[0], dx, 0) else {
                        continue;
                    };
                    for &j in &self.members[self.index([x, y, z])] {
                        f(j as usize);
                    }
                }
            }
        }
    }

    #[inline]
    fn shift(&self, c: isize, d: isize, a: usize) -> Option<isize> {
        let n = self.n[a] as isize;
        if self.periodic[a] {
            if n < 3 {
                // offsets already enumerate every cell of this axis once
                Some(d)
            } else {
                Some((c + d).rem_euclid(n))
            }
        } else {
            let v = c + d;
            (0..n).contains(&v).then_some(v)
        }
    }

    /// Members of one cell (for cell-pair loops).
    pub fn members(&self, cell: usize) -> &[u32] {
        &self.members[cell]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute(bx: &PeriodicBox, pos: &[Vector3<f64>], p: &Vector3<f64>, rc: f64) -> Vec<usize> {
        (0..pos.len())
            .filter(|&j| bx.delta(p, &pos[j]).norm() < rc)
            .collect()
    }

    /// `cl` filled with `pos`, then every sphere moved by `shift` (wrapped
    /// and updated one by one): before and after, the spheres around each
    /// of the first `probes` are visited once each and include exactly
    /// those within `rc` (brute force).
    fn check_near(
        bx: &PeriodicBox,
        cl: &mut CellList,
        pos: &mut [Vector3<f64>],
        rc: f64,
        shift: Vector3<f64>,
        probes: usize,
    ) {
        cl.rebuild(pos);
        for step in 0..2 {
            if step == 1 {
                for (i, p) in pos.iter_mut().enumerate() {
                    *p = bx.wrap(*p + shift);
                    cl.move_particle(i, p);
                }
            }
            for p in pos.iter().take(probes) {
                let mut got = Vec::new();
                cl.for_each_near(p, |j| got.push(j));
                let n_all = got.len();
                got.sort();
                got.dedup();
                assert_eq!(got.len(), n_all, "a particle was visited twice");
                let near: Vec<usize> = got
                    .into_iter()
                    .filter(|&j| bx.delta(p, &pos[j]).norm() < rc)
                    .collect();
                assert_eq!(near, brute(bx, pos, p, rc), "box {bx:?}");
            }
        }
    }

    #[test]
    fn finds_every_neighbour_periodic_and_open() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for (periodic, l) in [
            ([true; 3], 1.0),
            ([true, true, false], 1.0),
            ([true; 3], 0.25),
        ] {
            let bx = PeriodicBox {
                lengths: [l; 3],
                periodic,
                tilt: [0.0; 3],
            };
            let rc = 0.1;
            let mut pos: Vec<Vector3<f64>> = (0..300)
                .map(|_| {
                    Vector3::new(
                        rng.random::<f64>() * l,
                        rng.random::<f64>() * l,
                        rng.random::<f64>() * l,
                    )
                })
                .collect();
            let mut cl = CellList::new(&bx, rc, [0.0; 3], [l; 3]);
            check_near(
                &bx,
                &mut cl,
                &mut pos,
                rc,
                Vector3::new(0.03, -0.05, 0.02),
                50,
            );
        }
    }

    /// A sheared cell (tilts up to the limit) binned by fractional
    /// coordinates: every pair within the cutoff is found, none twice,
    /// before and after the spheres move; also with fewer than three cells
    /// along an axis.
    #[test]
    fn finds_every_neighbour_in_a_triclinic_cell() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for (lengths, tilt, rc) in [
            ([1.0, 1.1, 0.9], [0.5, -0.3, 0.55], 0.1),
            ([1.0, 1.0, 1.0], [-0.2, 0.45, -0.1], 0.3),
            ([0.5, 1.0, 1.0], [0.1, 0.2, 0.3], 0.12),
        ] {
            let bx = PeriodicBox::triclinic(lengths, tilt).unwrap();
            assert!(rc < 0.5 * bx.min_periodic_side());
            let mut pos: Vec<Vector3<f64>> = (0..400)
                .map(|_| {
                    let s = Vector3::new(rng.random(), rng.random(), rng.random());
                    bx.cartesian(&s)
                })
                .collect();
            let mut cl = CellList::new(&bx, rc, [0.0; 3], [0.0; 3]);
            check_near(
                &bx,
                &mut cl,
                &mut pos,
                rc,
                Vector3::new(0.07, -0.05, 0.11),
                80,
            );
        }
    }
}
