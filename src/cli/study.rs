//! `shsdem study accuracy`: the speed/accuracy study of issue 12 as one
//! command — a built-in sweep file (one knob at a time around the paper's
//! protocol), run resumably like any sweep, then its report with
//! `accuracy.csv`, the error-against-cost charts and the stability map.

use super::report::ReportArgs;
use super::sweep::SweepArgs;
use anyhow::Context;
use clap::{Args, Subcommand};
use std::path::PathBuf;

/// The built-in study (validation/sweeps/accuracy.toml).
pub const ACCURACY_TOML: &str = include_str!("../../validation/sweeps/accuracy.toml");
/// Its CI-sized variant (validation/sweeps/accuracy_quick.toml).
pub const ACCURACY_QUICK_TOML: &str = include_str!("../../validation/sweeps/accuracy_quick.toml");
/// The static-against-explicit study (validation/sweeps/statics.toml).
pub const STATICS_TOML: &str = include_str!("../../validation/sweeps/statics.toml");
/// Its CI-sized variant (validation/sweeps/statics_quick.toml).
pub const STATICS_QUICK_TOML: &str = include_str!("../../validation/sweeps/statics_quick.toml");

#[derive(Args)]
pub struct StudyArgs {
    #[command(subcommand)]
    pub study: Study,
}

#[derive(Subcommand)]
pub enum Study {
    /// Speed against accuracy: E and sigma_c errors against wall time, one knob at a time (wall speed, dt factor, density, damping, skin, N), with the stability map.
    Accuracy(AccuracyArgs),
    /// The static tangent E (`shsdem modulus --tangent-only`) against the explicit runs of the same packings: a slow small-strain run and the paper's protocol, with the wall times.
    Statics(StaticsArgs),
}

#[derive(Args)]
pub struct StaticsArgs {
    /// Output directory (a sweep directory: resumable, cases already complete are kept).
    #[arg(long)]
    pub out: PathBuf,
    /// Sweep file with statics groups (default: the built-in study, written to DIR/statics.toml).
    #[arg(long, conflicts_with = "quick")]
    pub config: Option<PathBuf>,
    /// The CI-sized study (N = 256, one packing; numbers not for quoting).
    #[arg(long)]
    pub quick: bool,
    /// Cases at once (0 = one per core). The static solves run one at a time after the sweep.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Another sweep's output directory whose complete cases with the same inputs are copied instead of rerun (repeatable).
    #[arg(long, value_name = "DIR")]
    pub reuse: Vec<PathBuf>,
    /// Strain window of the explicit small-strain slope, lower and upper bound.
    #[arg(long, num_args = 2, value_names = ["LO", "HI"], default_values_t = [0.001, 0.004])]
    pub window: Vec<f64>,
    /// Also follow each packing's static load path (contacts closing, small strain) and fit it like the explicit E (~10x the tangent's cost).
    #[arg(long)]
    pub path: bool,
    /// Also follow each packing's static failure path to sigma_c (bonds removed one by one at their strength, small strain; minutes per packing at N = 2048) and compare it with the explicit sigma_c (a diagnostic: measured far from it, docs/statics.md).
    #[arg(long)]
    pub peak: bool,
    /// Markdown report to write (default DIR/statics.md; statics.csv and figures/ beside it).
    #[arg(long, value_name = "FILE.md")]
    pub report: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Args)]
pub struct AccuracyArgs {
    /// Output directory (a sweep directory: resumable, cases already complete are kept).
    #[arg(long)]
    pub out: PathBuf,
    /// Sweep file with accuracy groups (default: the built-in study, written to DIR/accuracy.toml).
    #[arg(long, conflicts_with = "quick")]
    pub config: Option<PathBuf>,
    /// The CI-sized study (N = 256 and 512, three knobs, ~1 minute; numbers not for quoting).
    #[arg(long)]
    pub quick: bool,
    /// Cases at once (0 = one per core).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Another sweep's output directory whose complete cases with the same inputs are copied instead of rerun (repeatable), e.g. runs/loading.
    #[arg(long, value_name = "DIR")]
    pub reuse: Vec<PathBuf>,
    /// Markdown report to write (default DIR/report.md; accuracy.csv and figures/ beside it).
    #[arg(long, value_name = "FILE.md")]
    pub report: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: StudyArgs) -> anyhow::Result<()> {
    match a.study {
        Study::Accuracy(a) => run_accuracy(a),
        Study::Statics(a) => run_statics(a),
    }
}

/// Run a study's sweep: the given sweep file, or the built-in one
/// (`builtin`: file name and text) written to `out`. Failed cases are
/// findings of the study (warned, the report says which); an interrupted
/// sweep ends the study with its error.
fn run_study_sweep(
    out: &std::path::Path,
    config: Option<&PathBuf>,
    builtin: (&str, &str),
    jobs: usize,
    quiet: bool,
    reuse: &[PathBuf],
) -> anyhow::Result<()> {
    let config = match config {
        Some(p) => p.clone(),
        None => {
            let p = out.join(builtin.0);
            // a name that is not a folder, said with its path (it was
            // "File exists (os error 17)" alone)
            if out.exists() && !out.is_dir() {
                anyhow::bail!(
                    "`--out` = {}: is not a directory (the study's output folder)",
                    out.display()
                );
            }
            std::fs::create_dir_all(out)
                .map_err(|e| shsdem::error::Error::io(out, e))
                .context("`--out`")?;
            shsdem::io::write_atomic(&p, builtin.1.as_bytes())?;
            p
        }
    };
    let swept = super::sweep::run(SweepArgs {
        config,
        out: out.to_path_buf(),
        jobs,
        case: None,
        emit: None,
        sbatch: Vec::new(),
        then_report: false,
        checkpoint_minutes: shsdem::sweep::CHECKPOINT_WALL.as_secs_f64() / 60.0,
        dry_run: false,
        quiet,
        reuse: reuse.to_vec(),
    });
    if let Err(e) = &swept {
        if e.to_string().starts_with("sweep interrupted") {
            return swept;
        }
        eprintln!("warning: {e:#}");
    }
    Ok(())
}

fn run_accuracy(a: AccuracyArgs) -> anyhow::Result<()> {
    let builtin = if a.quick {
        ("accuracy_quick.toml", ACCURACY_QUICK_TOML)
    } else {
        ("accuracy.toml", ACCURACY_TOML)
    };
    run_study_sweep(
        &a.out,
        a.config.as_ref(),
        builtin,
        a.jobs,
        a.quiet,
        &a.reuse,
    )?;
    super::report::run(ReportArgs {
        dir: a.out.clone(),
        out: a.report.clone(),
        replicates: 4000,
        against: Vec::new(),
    })
}

fn run_statics(a: StaticsArgs) -> anyhow::Result<()> {
    use shsdem::report::sweep::doc::Doc;
    use shsdem::report::sweep::statics::{
        StaticsStudyOptions, has_statics, rows, section, write_csv,
    };
    let (lo, hi) = (a.window[0], a.window[1]);
    if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && hi > lo && hi < 1.0) {
        anyhow::bail!("--window {lo} {hi}: need 0 <= LO < HI < 1 (strains)");
    }
    let builtin = if a.quick {
        ("statics_quick.toml", STATICS_QUICK_TOML)
    } else {
        ("statics.toml", STATICS_TOML)
    };
    run_study_sweep(
        &a.out,
        a.config.as_ref(),
        builtin,
        a.jobs,
        a.quiet,
        &a.reuse,
    )?;
    let data = shsdem::report::sweep::load(&a.out)?;
    if !has_statics(&data) {
        anyhow::bail!(
            "the sweep in {} has no group with report.kind = \"statics\"",
            a.out.display()
        );
    }
    let opts = StaticsStudyOptions {
        window: (lo, hi),
        path: a.path,
        peak: a.peak,
    };
    let quiet = a.quiet;
    let md = a.report.clone().unwrap_or_else(|| a.out.join("statics.md"));
    let csv = md.with_file_name("statics.csv");
    let found = rows(
        &data,
        &opts,
        |l| {
            if !quiet {
                eprintln!("statics: {l}");
            }
        },
        |so_far| write_csv(&csv, so_far),
    )?;
    let base = md
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."))
        .to_path_buf();
    write_csv(&csv, &found.rows)?;
    let mut doc = Doc::new(&base.join("figures"));
    doc.h1(&format!(
        "Static tangent against explicit: {}",
        data.manifest.name
    ));
    doc.para(&format!(
        "Command: `{}`; program {}; sweep {}; every row in [statics.csv](statics.csv).",
        super::report::command_line(),
        shsdem::io::program_version(),
        a.out.display()
    ));
    section(&mut doc, &found, &opts);
    shsdem::io::write_atomic(&md, doc.md.as_bytes())?;
    println!(
        "wrote {} and {} ({} packings, {} figures)",
        md.display(),
        csv.display(),
        found.rows.len(),
        doc.figures.len() / 2
    );
    Ok(())
}
