//! Size scaling of the DEM step: ns per particle-step from N = 2048 to
//! 65536 on tilings of one SHS packing.
//!
//! Why tilings: the SHS packing is periodic in all three directions, so
//! `kx x ky x kz` copies of it side by side are seamless and have, sphere for
//! sphere, the same neighbourhoods, bonds and contacts as the original. What
//! changes with N is then only what the cost of a step should not depend on
//! (memory traffic, cache misses, neighbour-list and thread overheads), which
//! is what the benchmark is meant to expose; a freshly sampled packing at
//! each N would add the realization's spread and hours of sampling at 65536.

use super::dem::{bench_packing, bench_system_in_box, time_at};
use crate::error::Result;
use crate::io::{program_version, write_csv};
use nalgebra::Vector3;
use serde::Serialize;
use std::path::Path;

/// Tilings of the benchmark: `[kx, ky, kz]` copies of the unit-box packing.
/// With the 2048-sphere packing: N = 2048, 4096, 8192, 16384, 32768, 65536.
pub const TILINGS: [[usize; 3]; 6] = [
    [1, 1, 1],
    [2, 1, 1],
    [2, 2, 1],
    [2, 2, 2],
    [4, 2, 2],
    [4, 4, 2],
];

/// Steps timed at every size, after [`WARM_STEPS`]: the same steps of the
/// same motion (the top wall at the bench velocity), so every N is timed
/// over the same physical window, with the same contacts engaged and the
/// same neighbour-list rebuilds (a fixed budget of particle-steps would time
/// the small systems over a longer, later window).
pub const STEPS: u64 = 500;

/// Steps run before timing.
pub const WARM_STEPS: u64 = 100;

/// `tiles` copies of `pos` (centres in the unit box), shifted by whole box
/// sides: centres in the box `[kx, ky, kz]` (m), spatially sorted.
pub fn tile(pos: &[Vector3<f64>], radius: f64, tiles: [usize; 3]) -> Vec<Vector3<f64>> {
    let mut out = Vec::with_capacity(pos.len() * tiles.iter().product::<usize>());
    for i in 0..tiles[0] {
        for j in 0..tiles[1] {
            for k in 0..tiles[2] {
                let shift = Vector3::new(i as f64, j as f64, k as f64);
                out.extend(pos.iter().map(|p| p + shift));
            }
        }
    }
    super::dem::sort_spatially(&mut out, 4.0 * radius);
    out
}

#[derive(Serialize)]
struct Row {
    n: usize,
    tiles: String,
    threads: usize,
    bonds: usize,
    steps: u64,
    /// Best of 10 chunks over all rounds, ns per particle-step.
    ns_particle_step: f64,
    /// Mean over the chunks of all rounds, ns per particle-step.
    ns_particle_step_mean: f64,
    /// `ns_particle_step` over the smallest size's at the same thread count.
    growth: f64,
    /// `ns_particle_step_mean` over the smallest size's.
    growth_mean: f64,
    version: String,
}

/// Rounds of the benchmark: every size and thread count is timed once per
/// round, the sizes interleaved, so that load from the host's other tenants
/// (which moved one size's timing by 1.5x between two runs) falls on all
/// sizes alike; a size's figure is its best chunk over all rounds.
pub const ROUNDS: usize = 3;

/// Run the size-scaling benchmark on the packing of `bench dem` (sampled,
/// or `packing`), print a table and write `out` as CSV. `quick`: the quick
/// packing (N = 512) at two tilings, one round and few steps (a smoke test).
pub fn run(out: &Path, quick: bool, packing: Option<&Path>) -> Result<()> {
    let (pos, r, what) = bench_packing(packing, quick)?;
    let tilings: &[[usize; 3]] = if quick {
        &[[1, 1, 1], [2, 2, 2]]
    } else {
        &TILINGS
    };
    let (warm, steps, rounds) = if quick {
        (10, 50, 1)
    } else {
        (WARM_STEPS, STEPS, ROUNDS)
    };
    println!(
        "DEM size scaling: tilings of one packing ({what}), R = {r:.4} m; {steps} steps after {warm}, best of 10 chunks over {rounds} round(s)"
    );
    let systems = tilings
        .iter()
        .map(|&tiles| {
            let tiled = tile(&pos, r, tiles);
            bench_system_in_box(&tiled, r, tiles.map(|k| k as f64)).map(|s| (tiles, s))
        })
        .collect::<Result<Vec<_>>>()?;
    // best[size][threads - 1], mean_sum[size][threads - 1]
    let mut best = vec![[f64::INFINITY; 2]; systems.len()];
    let mut mean_sum = vec![[0.0; 2]; systems.len()];
    for round in 0..rounds {
        for (k, (tiles, base)) in systems.iter().enumerate() {
            for threads in [1, 2] {
                let t = time_at(threads, base, warm, steps, 0)?;
                best[k][threads - 1] = best[k][threads - 1].min(t.ns_particle_step);
                mean_sum[k][threads - 1] += t.ns_particle_step_mean;
                eprintln!(
                    "round {}/{rounds}: N = {} ({}x{}x{}), {threads} thread(s): {:.1} ns/particle-step",
                    round + 1,
                    base.state().len(),
                    tiles[0],
                    tiles[1],
                    tiles[2],
                    t.ns_particle_step
                );
            }
        }
    }
    println!("      N  tiles   bonds  threads  ns/particle-step (best, mean)  growth (best, mean)");
    let version = program_version();
    let mut rows: Vec<Row> = Vec::new();
    for (k, (tiles, base)) in systems.iter().enumerate() {
        for threads in [1, 2] {
            let mean = mean_sum[k][threads - 1] / rounds as f64;
            let mean_first = mean_sum[0][threads - 1] / rounds as f64;
            let row = Row {
                n: base.state().len(),
                tiles: format!("{}x{}x{}", tiles[0], tiles[1], tiles[2]),
                threads,
                bonds: base.bonds().len(),
                steps,
                ns_particle_step: best[k][threads - 1],
                ns_particle_step_mean: mean,
                growth: best[k][threads - 1] / best[0][threads - 1],
                growth_mean: mean / mean_first,
                version: version.clone(),
            };
            println!(
                "{:7}  {:5}  {:6}  {:7}  {:14.1} {:8.1}  {:12.2}x {:5.2}x",
                row.n,
                row.tiles,
                row.bonds,
                row.threads,
                row.ns_particle_step,
                row.ns_particle_step_mean,
                row.growth,
                row.growth_mean
            );
            rows.push(row);
        }
    }
    write_csv(out, &rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_are_whole_box_shifts_of_the_original() {
        let pos = vec![Vector3::new(0.1, 0.2, 0.3), Vector3::new(0.7, 0.8, 0.9)];
        let t = tile(&pos, 0.05, [2, 1, 3]);
        assert_eq!(t.len(), 12);
        for p in &t {
            let frac = p.map(|x| x - x.floor());
            assert!(pos.iter().any(|q| (q - frac).norm() < 1e-12), "{p:?}");
            assert!(p.x < 2.0 && p.y < 1.0 && p.z < 3.0);
        }
        // Every copy present once.
        let mut shifts: Vec<[i64; 3]> = t
            .iter()
            .map(|p| p.map(|x| x.floor() as i64).into())
            .collect();
        shifts.sort();
        shifts.dedup();
        assert_eq!(shifts.len(), 6);
    }
}
