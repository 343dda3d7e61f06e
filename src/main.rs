//! `shsdem`: the command line. Subcommands parse arguments and call the
//! library; no physics lives here.

mod cli;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "shsdem",
    version,
    about = "Sticky-hard-sphere packings and bonded DEM compression (Gaume et al. 2017)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Sample a sticky-hard-sphere packing (Baxter's ensemble, bond-state Monte Carlo).
    Pack(cli::pack::PackArgs),
    /// Percus-Yevick predictions and phase-diagram warnings at a state point.
    Py(cli::pack::PyArgs),
    /// Uniaxial compression of a packing (the paper's experiment): curve, E, sigma_c, lambda, plots.
    Compress(cli::compress::CompressArgs),
    /// A named test of the periodic cell (oedometric, isotropic, triaxial, unconfined, tension, shear) by mixed stress/strain control.
    Load(cli::load::LoadArgs),
    /// E and the first bond failure from static solves of the bonded network (no time stepping).
    Modulus(cli::modulus::ModulusArgs),
    /// The main job on a built-in default: sample a small SHS packing, compress it, print E, sigma_c, lambda.
    Demo(cli::compress::DemoArgs),
    /// Run a custom DEM scene from a JSON file.
    Scene(cli::scene::SceneArgs),
    /// Export the compression scene to LAMMPS or LIGGGHTS (data file, input script, parameters).
    Export(cli::export::ExportArgs),
    /// Run the native solver and a peer code on the same scene and compare the curves.
    Validate(cli::validate::ValidateArgs),
    /// Speed benchmarks, written as CSV.
    #[cfg(feature = "bench")]
    Bench(cli::bench::BenchArgs),
    /// Run a sweep file's cases (packing + compression each) in parallel, resumable; or emit a Slurm array.
    Sweep(cli::sweep::SweepArgs),
    /// The report of a sweep directory: scaling fits, checks and figures (report.md, figures/).
    Report(cli::report::ReportArgs),
    /// Built-in studies: `study accuracy` (speed against accuracy, one knob at a time, accuracy.csv and charts).
    Study(cli::study::StudyArgs),
}

fn main() {
    // a closed stdout (`shsdem sweep ... --dry-run | head`) ends the process
    // quietly, as it does any Unix tool, instead of a panic in println!
    // (Rust ignores SIGPIPE by default)
    #[cfg(unix)]
    // SAFETY: called first in main, before any thread exists; SIG_DFL is a
    // valid disposition for SIGPIPE
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Pack(a) => cli::pack::run(a),
        Command::Py(a) => cli::pack::run_py(a),
        Command::Compress(a) => cli::compress::run(a),
        Command::Modulus(a) => cli::modulus::run(a),
        Command::Load(a) => cli::load::run(a),
        Command::Demo(a) => cli::compress::run_demo(a),
        Command::Scene(a) => cli::scene::run(a),
        Command::Export(a) => cli::export::run(a),
        Command::Validate(a) => cli::validate::run(a),
        #[cfg(feature = "bench")]
        Command::Bench(a) => cli::bench::run(a),
        Command::Sweep(a) => cli::sweep::run(a),
        Command::Report(a) => cli::report::run(a),
        Command::Study(a) => cli::study::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
