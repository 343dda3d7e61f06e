//! DEM benchmark: a paper-like scene (N spheres at phi = 0.3 in a unit box,
//! periodic in x and y, bonds from the 1.5 % gap rule, walls at bottom and
//! top, the top one compressing, Table I), timed at 1 and 2 threads.
//!
//! The packing is an SHS packing (sampled at the paper's reference point, or
//! given with `--packing`); [`bench_system`] takes positions and a radius so
//! any packing can be swapped in.

use crate::dem::{Simulation, SystemBuilder, Wall};
use crate::error::{Error, Result};
use crate::io::{program_version, write_csv};
use crate::space::PeriodicBox;
use nalgebra::Vector3;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Top wall velocity of the benchmark, m/s (faster than the paper's -0.01 so
/// the walls engage within the timed steps).
pub const BENCH_WALL_VELOCITY: f64 = -0.1;

/// Fraction of the bonds broken in the post-peak variant of the benchmark:
/// the broken fraction of the reference compression (N = 2048, phi = 0.3,
/// tau = 0.13) at strain 0.5.
pub const BENCH_BROKEN_FRACTION: f64 = 0.37;

/// The benchmark system with a random [`BENCH_BROKEN_FRACTION`] of its bonds
/// broken (seed 1): the state of a compression after the peak, where broken
/// bonds are spread through the bond list.
pub fn post_peak(base: &Simulation) -> Simulation {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let ids: Vec<usize> = (0..base.bonds().len())
        .filter(|_| rng.random::<f64>() < BENCH_BROKEN_FRACTION)
        .collect();
    let mut s = base.clone();
    s.bench_break_bonds(&ids);
    s
}

/// The benchmark system for given centres (m) and radius (m) in the unit
/// box: gap-rule bonds, bottom wall touching the lowest sphere, top wall the
/// highest, the top one moving at [`BENCH_WALL_VELOCITY`].
pub fn bench_system(positions: &[Vector3<f64>], radius: f64) -> Result<Simulation> {
    bench_system_in_box(positions, radius, [1.0; 3])
}

/// [`bench_system`] in a box of sides `lengths` (m), periodic in x and y:
/// the scene of the size-scaling benchmark, whose packings are tilings of
/// the unit-box one.
pub fn bench_system_in_box(
    positions: &[Vector3<f64>],
    radius: f64,
    lengths: [f64; 3],
) -> Result<Simulation> {
    let bx = PeriodicBox {
        lengths,
        periodic: [true, true, false],
        tilt: [0.0; 3],
    };
    let zmin = positions.iter().map(|p| p.z).fold(f64::INFINITY, f64::min) - radius;
    let zmax = positions
        .iter()
        .map(|p| p.z)
        .fold(f64::NEG_INFINITY, f64::max)
        + radius;
    SystemBuilder::new(bx)
        .spheres(positions, radius)
        .bonds_by_gap(crate::dem::DEFAULT_BOND_GAP_RATIO)
        .wall(Wall::bottom(zmin, 0.0))
        .wall(Wall::top(zmax, BENCH_WALL_VELOCITY))
        .build()
}

/// Order centres by cells of side `cell` (z, then y, then x) so that
/// neighbours have nearby indices: bonds and contacts then read particle
/// data mostly from the cache lines the same thread wrote in the drift pass.
/// (A packing in sampler order is random; the bench and the compression
/// specimen order it with [`crate::space::spatial_order`], the solver keeps
/// whatever order it is given.)
pub fn sort_spatially(pos: &mut [Vector3<f64>], cell: f64) {
    let sorted: Vec<Vector3<f64>> = crate::space::spatial_order(pos, cell)
        .into_iter()
        .map(|k| pos[k])
        .collect();
    pos.copy_from_slice(&sorted);
}

#[derive(Serialize)]
struct Row {
    metric: String,
    value: f64,
    unit: String,
    threads: usize,
    n: usize,
    bonds: usize,
    steps: u64,
    version: String,
}

/// One timed run of [`time_at`]: what the size scaling reads is
/// crate-visible, the rest serves `bench dem` here.
pub(crate) struct Timing {
    /// Best chunk, ns per particle-step.
    pub(crate) ns_particle_step: f64,
    /// Mean over the chunks, ns per particle-step.
    pub(crate) ns_particle_step_mean: f64,
    /// ns per bond of the bond pass alone (NaN when not timed).
    ns_bond: f64,
    positions: Vec<Vector3<f64>>,
    broken: usize,
    contacts: usize,
    checksum: u64,
}

/// FNV-1a over the bits of positions, velocities, angular velocities and
/// orientations: equal checksums mean bit-identical states (for comparing
/// builds of the solver).
fn state_checksum(s: &Simulation) -> u64 {
    let st = s.state();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: f64| {
        h ^= x.to_bits();
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    };
    for i in 0..st.len() {
        for a in 0..3 {
            eat(st.position[i][a]);
            eat(st.velocity[i][a]);
            eat(st.angular_velocity[i][a]);
        }
        for c in st.orientation[i].coords.iter() {
            eat(*c);
        }
    }
    h
}

pub(crate) fn time_at(
    threads: usize,
    base: &Simulation,
    warm: u64,
    steps: u64,
    bond_reps: usize,
) -> Result<Timing> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Other(e.to_string()))?;
    pool.install(|| {
        let mut s = base.clone();
        s.run(warm)?;
        // Best of 10 chunks: robust to other load on a shared machine.
        let chunks = 10;
        let per = (steps / chunks).max(1);
        let mut best = f64::INFINITY;
        let mut total = 0.0;
        for _ in 0..chunks {
            let t0 = Instant::now();
            s.run(per)?;
            let el = t0.elapsed().as_secs_f64();
            best = best.min(el);
            total += el;
        }
        let n = s.state().len() as f64;
        // the bond pass alone, on a copy (bond_reps = 0: not timed, no copy)
        let ns_bond = if bond_reps == 0 {
            f64::NAN
        } else {
            let mut b = s.clone();
            let reps_per = (bond_reps / chunks as usize).max(1);
            let mut best_b = f64::INFINITY;
            for _ in 0..chunks {
                let t1 = Instant::now();
                b.bench_bond_pass(reps_per);
                best_b = best_b.min(t1.elapsed().as_secs_f64());
            }
            best_b * 1e9 / (s.bonds().len().max(1) as f64 * reps_per as f64)
        };
        let mean_ns = total * 1e9 / (n * (per * chunks) as f64);
        Ok(Timing {
            ns_particle_step: best * 1e9 / (n * per as f64),
            ns_particle_step_mean: mean_ns,
            ns_bond,
            positions: s.state().position.clone(),
            broken: s.broken_bonds(),
            contacts: s.touching_contacts(),
            checksum: state_checksum(&s),
        })
    })
}

/// The benchmark packing: the SHS packing in `packing` if given, else one
/// sampled now at the paper's reference point (N = 2048, phi = 0.3,
/// tau = 0.13, seed 1, default passes; N = 512 and 300 passes when `quick`).
/// Returns centres (spatially sorted), radius and a description.
pub(crate) fn bench_packing(
    packing: Option<&Path>,
    quick: bool,
) -> Result<(Vec<Vector3<f64>>, f64, String)> {
    let p = match packing {
        Some(path) => crate::shs::Packing::load(path)?,
        None => {
            let cfg = crate::shs::SamplerConfig {
                n: if quick { 512 } else { 2048 },
                phi: 0.3,
                tau: 0.13,
                seed: 1,
                passes: if quick {
                    300
                } else {
                    crate::shs::SamplerConfig::default().passes
                },
                ..Default::default()
            };
            eprintln!(
                "sampling the benchmark packing (N = {}, phi = 0.3, tau = 0.13, seed 1, {} passes)...",
                cfg.n, cfg.passes
            );
            let sample = crate::shs::sample(&cfg, |_| {})?;
            crate::shs::Packing::from_sample(&cfg, &sample)?
        }
    };
    if p.box_lengths != [1.0; 3] {
        return Err(Error::Other(format!(
            "the DEM benchmark needs a packing in the unit box, got box {:?}",
            p.box_lengths
        )));
    }
    let r = p.radius;
    let mut pos = p.centres();
    sort_spatially(&mut pos, 4.0 * r);
    let what = format!(
        "SHS packing phi = {}, tau = {}, seed {}, SHS z_c = {:.3}",
        p.phi, p.tau, p.seed, p.z_c
    );
    Ok((pos, r, what))
}

/// Run the DEM benchmark on an SHS packing (see `bench_packing`), print a
/// table and write `out` as CSV.
pub fn run(out: &Path, quick: bool, packing: Option<&Path>) -> Result<()> {
    let (pos, r, what) = bench_packing(packing, quick)?;
    let base = bench_system(&pos, r)?;
    let nb = base.bonds().len();
    let (warm, steps, reps) = if quick {
        (20, 100, 50)
    } else {
        (200, 2000, 500)
    };
    println!(
        "DEM benchmark: N = {} spheres (R = {r:.4} m, {what}), {nb} bonds (z_c = {:.2}), dt = {:.3e} s, {steps} steps",
        pos.len(),
        2.0 * nb as f64 / pos.len() as f64,
        base.dt()
    );
    let t1 = time_at(1, &base, warm, steps, reps)?;
    let t2 = time_at(2, &base, warm, steps, reps)?;
    let post = post_peak(&base);
    let p1 = time_at(1, &post, warm, steps, reps)?;
    let p2 = time_at(2, &post, warm, steps, reps)?;
    let identical = t1.positions == t2.positions && p1.positions == p2.positions;
    let speedup = t1.ns_particle_step / t2.ns_particle_step;
    println!("threads  ns/particle-step (best chunk, mean)  ns/bond-evaluation (best)");
    println!(
        "      1  {:16.1} {:8.1}  {:18.1}",
        t1.ns_particle_step, t1.ns_particle_step_mean, t1.ns_bond
    );
    println!(
        "      2  {:16.1} {:8.1}  {:18.1}",
        t2.ns_particle_step, t2.ns_particle_step_mean, t2.ns_bond
    );
    println!(
        "speed-up 2 threads: {speedup:.2}x; states identical across thread counts: {identical}; touching contacts {}, broken bonds {}",
        t1.contacts, t1.broken
    );
    println!("state checksum (1 thread): {:016x}", t1.checksum);
    println!(
        "after the peak ({} of {nb} bonds broken at random, seed 1): 1 thread {:.1} ns/particle-step, {:.1} ns per intact bond; 2 threads {:.1} ({:.2}x); checksum {:016x}",
        p1.broken,
        p1.ns_particle_step,
        p1.ns_bond * nb as f64 / (nb - p1.broken).max(1) as f64,
        p2.ns_particle_step,
        p1.ns_particle_step / p2.ns_particle_step,
        p1.checksum
    );
    let v = program_version();
    let row = |metric: &str, value: f64, unit: &str, threads: usize| Row {
        metric: metric.into(),
        value,
        unit: unit.into(),
        threads,
        n: pos.len(),
        bonds: nb,
        steps,
        version: v.clone(),
    };
    let rows = vec![
        row("particle_step", t1.ns_particle_step, "ns", 1),
        row("particle_step", t2.ns_particle_step, "ns", 2),
        row("particle_step_mean", t1.ns_particle_step_mean, "ns", 1),
        row("particle_step_mean", t2.ns_particle_step_mean, "ns", 2),
        row("bond_evaluation", t1.ns_bond, "ns", 1),
        row("bond_evaluation", t2.ns_bond, "ns", 2),
        row("speedup", speedup, "x", 2),
        row("particle_step_post_peak", p1.ns_particle_step, "ns", 1),
        row("particle_step_post_peak", p2.ns_particle_step, "ns", 2),
        row(
            "identical_across_threads",
            identical as u8 as f64,
            "bool",
            2,
        ),
    ];
    write_csv(out, &rows)?;
    if !identical {
        return Err(Error::Other(
            "DEM benchmark: states differ between 1 and 2 threads".into(),
        ));
    }
    Ok(())
}
