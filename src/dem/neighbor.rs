//! Contact neighbour list: cell lists with a Verlet skin, minimum image along
//! the periodic axes, open along the others. Rebuilt only when some particle
//! moved more than half the skin since the last build, which guarantees no
//! pair closer than R_i + R_j is missed (both could have moved skin/2 towards
//! each other).

use crate::space::{CellList, PeriodicBox};
use nalgebra::Vector3;

/// Pairs i < j with centre distance < R_i + R_j + skin at the last build,
/// sorted by (i, j).
#[derive(Debug, Clone)]
pub struct NeighborList {
    skin: f64,
    cells: CellList,
    /// The box the cells were laid out for, with the grid's inputs: a
    /// rebuild in another box (a deforming cell) lays them out again.
    grid: (PeriodicBox, f64, [f64; 3], [f64; 3]),
    reference: Vec<Vector3<f64>>,
    pairs: Vec<(u32, u32)>,
    builds: u64,
}

impl NeighborList {
    /// A list for particles up to radius `r_max` (m) with Verlet skin `skin`
    /// (m); `z_lo`/`z_hi` bound the open axes of the grid (points outside are
    /// clamped into the edge cells, still correct).
    pub fn new(bx: &PeriodicBox, r_max: f64, skin: f64, lo: [f64; 3], hi: [f64; 3]) -> Self {
        let cutoff = 2.0 * r_max + skin;
        Self {
            skin,
            cells: CellList::new(bx, cutoff, lo, hi),
            grid: (*bx, cutoff, lo, hi),
            reference: Vec::new(),
            pairs: Vec::new(),
            builds: 0,
        }
    }

    /// Number of builds so far.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// The pairs of the last build.
    pub fn pairs(&self) -> &[(u32, u32)] {
        &self.pairs
    }

    /// Positions at the last build.
    pub fn reference(&self) -> &[Vector3<f64>] {
        &self.reference
    }

    /// Put back a list saved from a list of the same particles and skin
    /// (a checkpoint): its pairs, reference positions and build count.
    pub fn restore(&mut self, reference: Vec<Vector3<f64>>, pairs: Vec<(u32, u32)>, builds: u64) {
        self.reference = reference;
        self.pairs = pairs;
        self.builds = builds;
    }

    /// True when the largest squared displacement since the last build,
    /// `max_disp2`, exceeds (skin/2)^2.
    pub fn exceeded_max(&self, max_disp2: f64) -> bool {
        max_disp2 > 0.25 * self.skin * self.skin
    }

    /// [`NeighborList::exceeded_max`] in a cell that deformed since the
    /// last build to `bx`, with `max_disp2` the largest squared
    /// displacement from the reference positions carried affinely with the
    /// cell (x - A x_ref, A = h h_ref^-1). A pair listed out at distance
    /// r >= cut = R_i + R_j + skin is now at least (1 - |A - I|) cut - 2 delta
    /// apart (|.| the Frobenius norm, above the spectral one), so the list
    /// holds while 2 delta + |A - I| cut_max < skin.
    pub fn exceeded_in(&self, bx: &PeriodicBox, max_disp2: f64) -> bool {
        if *bx == self.grid.0 {
            return self.exceeded_max(max_disp2);
        }
        let h_ref = self.grid.0.matrix();
        let Some(inv) = h_ref.try_inverse() else {
            return true;
        };
        let stretch = (bx.matrix() * inv - nalgebra::Matrix3::identity()).norm();
        let room = self.skin - stretch * self.grid.1;
        room <= 0.0 || 4.0 * max_disp2 > room * room
    }

    /// The largest pair distance listed, 2 r_max + skin (m).
    pub fn cutoff(&self) -> f64 {
        self.grid.1
    }

    /// The box of the last build (a deforming cell's reference shape).
    pub fn reference_box(&self) -> &PeriodicBox {
        &self.grid.0
    }

    /// Put back the box of the last build saved with a checkpoint of a
    /// deforming cell (the cells laid out for it).
    pub fn restore_box(&mut self, bx: &PeriodicBox) {
        if *bx != self.grid.0 {
            let (_, cutoff, lo, hi) = self.grid;
            self.cells = CellList::new(bx, cutoff, lo, hi);
            self.grid.0 = *bx;
        }
    }

    /// Rebuild from positions and radii (reuses allocations once warm; the
    /// cells are laid out again when `bx` is not the box of the last build).
    pub fn rebuild(&mut self, bx: &PeriodicBox, pos: &[Vector3<f64>], radius: &[f64]) {
        if *bx != self.grid.0 {
            let (_, cutoff, lo, hi) = self.grid;
            self.cells = CellList::new(bx, cutoff, lo, hi);
            self.grid.0 = *bx;
        }
        self.cells.rebuild(pos);
        self.pairs.clear();
        for i in 0..pos.len() {
            let start = self.pairs.len();
            let pi = pos[i];
            let ri = radius[i];
            let skin = self.skin;
            let pairs = &mut self.pairs;
            self.cells.for_each_near(&pi, |j| {
                if j > i {
                    let cut = ri + radius[j] + skin;
                    if bx.delta_wrapped(&pi, &pos[j]).norm_squared() < cut * cut {
                        pairs.push((i as u32, j as u32));
                    }
                }
            });
            self.pairs[start..].sort_unstable();
        }
        self.reference.clear();
        self.reference.extend_from_slice(pos);
        self.builds += 1;
    }
}

/// For each particle, the interactions in which it is body 2 while body 1
/// lies in an earlier chunk of particles (CSR, increasing interaction index
/// per particle). The pair pass of a chunk accumulates every interaction
/// with body 1 in the chunk into both bodies when both are in it; these are
/// the rest, added afterwards from their slots. The order is fixed by the
/// chunks, not by the threads: results independent of the thread count.
#[derive(Debug, Clone, Default)]
pub struct Csr {
    /// Start of each particle's entries; length n + 1.
    pub offsets: Vec<u32>,
    /// Interaction indices.
    pub entries: Vec<u32>,
    cursor: Vec<u32>,
}

impl Csr {
    /// Build from pairs (i, j), i < j, for chunks of `chunk` particles
    /// (reusing allocations).
    pub fn build(
        &mut self,
        n: usize,
        chunk: usize,
        pairs: impl Iterator<Item = (u32, u32)> + Clone,
    ) {
        let crosses = |(i, j): (u32, u32)| {
            debug_assert!(i < j, "pairs with i < j");
            (i as usize) < j as usize / chunk * chunk
        };
        self.offsets.clear();
        self.offsets.resize(n + 1, 0);
        for (i, j) in pairs.clone() {
            if crosses((i, j)) {
                self.offsets[j as usize + 1] += 1;
            }
        }
        for k in 0..n {
            self.offsets[k + 1] += self.offsets[k];
        }
        let total = self.offsets[n] as usize;
        self.entries.clear();
        self.entries.resize(total, 0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.offsets[..n]);
        for (k, (i, j)) in pairs.enumerate() {
            if crosses((i, j)) {
                let cj = &mut self.cursor[j as usize];
                self.entries[*cj as usize] = k as u32;
                *cj += 1;
            }
        }
    }

    /// Entries of particle `i`.
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.entries[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A list built in one box and rebuilt in a sheared one (the
    /// positions mapped with the cell) finds exactly the pairs within
    /// R_i + R_j + skin of the new box.
    #[test]
    fn a_rebuild_in_a_deformed_box_lays_the_cells_out_again() {
        let flat = PeriodicBox::cube(1.0);
        let sheared = PeriodicBox::triclinic([1.0, 0.95, 1.05], [0.3, -0.2, 0.25]).unwrap();
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut next = move || rng.random::<f64>();
        let frac: Vec<Vector3<f64>> = (0..400)
            .map(|_| Vector3::new(next(), next(), next()))
            .collect();
        let radius = vec![0.03; frac.len()];
        let skin = 0.01;
        let mut list = NeighborList::new(&flat, 0.03, skin, [0.0; 3], [1.0; 3]);
        let brute = |bx: &PeriodicBox, pos: &[Vector3<f64>]| {
            let mut pairs = Vec::new();
            for i in 0..pos.len() {
                for j in i + 1..pos.len() {
                    if bx.delta(&pos[i], &pos[j]).norm() < 0.06 + skin {
                        pairs.push((i as u32, j as u32));
                    }
                }
            }
            pairs
        };
        for bx in [flat, sheared, flat] {
            let pos: Vec<_> = frac.iter().map(|s| bx.cartesian(s)).collect();
            list.rebuild(&bx, &pos, &radius);
            let mut got = list.pairs().to_vec();
            got.sort_unstable();
            let want = brute(&bx, &pos);
            assert!(want.len() > 50, "{} pairs", want.len());
            assert_eq!(got, want, "box {bx:?}");
        }
    }
}
