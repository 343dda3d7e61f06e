//! `shsdem study accuracy`: the speed/accuracy study of issue 12 as one
//! command — a built-in sweep file (one knob at a time around the paper's
//! protocol), run resumably like any sweep, then its report with
//! `accuracy.csv`, the error-against-cost charts and the stability map.

use super::report::ReportArgs;
use super::sweep::SweepArgs;
use clap::{Args, Subcommand};
use std::path::PathBuf;

/// The built-in study (validation/sweeps/accuracy.toml).
pub const ACCURACY_TOML: &str = include_str!("../../validation/sweeps/accuracy.toml");
/// Its CI-sized variant (validation/sweeps/accuracy_quick.toml).
pub const ACCURACY_QUICK_TOML: &str = include_str!("../../validation/sweeps/accuracy_quick.toml");

#[derive(Args)]
pub struct StudyArgs {
    #[command(subcommand)]
    pub study: Study,
}

#[derive(Subcommand)]
pub enum Study {
    /// Speed against accuracy: E and sigma_c errors against wall time, one knob at a time (wall speed, dt factor, density, damping, skin, N), with the stability map.
    Accuracy(AccuracyArgs),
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
    }
}

fn run_accuracy(a: AccuracyArgs) -> anyhow::Result<()> {
    let config = match &a.config {
        Some(p) => p.clone(),
        None => {
            let (name, text) = if a.quick {
                ("accuracy_quick.toml", ACCURACY_QUICK_TOML)
            } else {
                ("accuracy.toml", ACCURACY_TOML)
            };
            let p = a.out.join(name);
            shsdem::io::write_atomic(&p, text.as_bytes())?;
            p
        }
    };
    let swept = super::sweep::run(SweepArgs {
        config,
        out: a.out.clone(),
        jobs: a.jobs,
        case: None,
        emit: None,
        dry_run: false,
        quiet: a.quiet,
        reuse: a.reuse.clone(),
    });
    // failed cases are findings of the study (a setting that could not
    // run); the report says which. An interrupted sweep has no report.
    if let Err(e) = &swept {
        if e.to_string().starts_with("sweep interrupted") {
            return swept;
        }
        eprintln!("warning: {e:#}");
    }
    super::report::run(ReportArgs {
        dir: a.out.clone(),
        out: a.report.clone(),
        replicates: 4000,
        against: Vec::new(),
    })
}
