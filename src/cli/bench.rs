//! `shsdem bench`: speed benchmarks written as CSV.

use clap::{Args, ValueEnum};
use std::path::PathBuf;

#[derive(Clone, Copy, ValueEnum)]
pub enum Target {
    /// SHS sampler: trial moves per second and time to equilibrate.
    Shs,
    /// DEM: ns per particle-step and per bond evaluation, 1 and 2 threads.
    Dem,
    /// DEM: ns per particle-step from N = 2048 to 65536 (tilings of one packing), 1 and 2 threads.
    Scaling,
    /// Beside LAMMPS BPM on the same scene: per step (1 and 2 threads / MPI ranks) and time to E and sigma_c with each code's cheapest settings.
    Peers,
}

#[derive(Args)]
pub struct BenchArgs {
    /// What to benchmark.
    pub target: Target,
    /// CSV file for the results.
    #[arg(long, default_value = "bench.csv")]
    pub out: PathBuf,
    /// A shorter run (smoke test, numbers not for quoting).
    #[arg(long)]
    pub quick: bool,
    /// DEM, scaling and peers: benchmark on this SHS packing (unit box for dem) instead of sampling one.
    #[arg(long)]
    pub packing: Option<PathBuf>,
}

pub fn run(a: BenchArgs) -> anyhow::Result<()> {
    // before the benchmark, not after it (a directory was refused as "X/:
    // Not a directory" once the minutes of timing were done)
    shsdem::io::check_output_file("out", &a.out, "bench.csv")?;
    match a.target {
        Target::Shs => shsdem::bench::shs::run(&a.out, a.quick)?,
        Target::Dem => shsdem::bench::dem::run(&a.out, a.quick, a.packing.as_deref())?,
        Target::Scaling => shsdem::bench::scaling::run(&a.out, a.quick, a.packing.as_deref())?,
        Target::Peers => shsdem::bench::peers::run(&a.out, a.quick, a.packing.as_deref())?,
    }
    Ok(())
}
