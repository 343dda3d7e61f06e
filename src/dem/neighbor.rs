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
    reference: Vec<Vector3<f64>>,
    pairs: Vec<(u32, u32)>,
    builds: u64,
}

impl NeighborList {
    /// A list for particles up to radius `r_max` (m) with Verlet skin `skin`
    /// (m); `z_lo`/`z_hi` bound the open axes of the grid (points outside are
    /// clamped into the edge cells, still correct).
    pub fn new(bx: &PeriodicBox, r_max: f64, skin: f64, lo: [f64; 3], hi: [f64; 3]) -> Self {
        Self {
            skin,
            cells: CellList::new(bx, 2.0 * r_max + skin, lo, hi),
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

    /// Rebuild from positions and radii (reuses allocations once warm).
    pub fn rebuild(&mut self, bx: &PeriodicBox, pos: &[Vector3<f64>], radius: &[f64]) {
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
