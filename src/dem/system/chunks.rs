//! The fixed chunks of particles that every parallel pass and every
//! reduction of a step runs over, and the constants shared by the passes.
//! Partial sums are kept per chunk and folded in chunk order, so results do
//! not depend on the number of threads.

use nalgebra::Vector3;

/// Particles per chunk of the parallel passes and of their deterministic
/// reductions: small, so the threads stay evenly loaded and none idles long
/// enough within a pass to go to sleep (waking one costs a large part of a
/// step; measurements in docs/dem-solver.md).
pub(super) const CHUNK: usize = 64;

/// Minimum slice length per rayon task of the bond-only benchmark pass.
pub(super) const MIN_LEN: usize = 128;

/// No listed contact pair (see `System::bond_pair`).
pub(super) const NO_PAIR: u32 = u32::MAX;

/// Most walls a system may have (fixed-size per-step buffers).
pub const MAX_WALLS: usize = 8;

/// Per-chunk partial sums of a step (fixed chunks of [`CHUNK`] items, summed
/// in chunk order afterwards: deterministic for any thread count).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Partial {
    pub(super) work: f64,
    pub(super) dissipated: f64,
    pub(super) max_overlap: f64,
    pub(super) max_disp2: f64,
    pub(super) non_finite: bool,
    pub(super) wall_force: [Vector3<f64>; MAX_WALLS],
}

/// Fold partials in their (chunk) order.
pub(super) fn fold_partials(buf: &[Partial]) -> Partial {
    let mut t = Partial::default();
    for p in buf {
        t.work += p.work;
        t.dissipated += p.dissipated;
        t.max_overlap = t.max_overlap.max(p.max_overlap);
        t.max_disp2 = t.max_disp2.max(p.max_disp2);
        t.non_finite |= p.non_finite;
        for (a, b) in t.wall_force.iter_mut().zip(&p.wall_force) {
            *a += b;
        }
    }
    t
}
