//! `shsdem report DIR`: the sweep's report (report.md, report.json,
//! figures/).

use anyhow::Context;
use clap::Args;
use shsdem::analysis::ScalingOptions;
use shsdem::report::sweep::{ReportOptions, write_report};
use std::path::PathBuf;

#[derive(Args)]
pub struct ReportArgs {
    /// Sweep directory (the --out of `shsdem sweep`).
    pub dir: PathBuf,
    /// Markdown file to write (default DIR/report.md); figures go to figures/ beside it, numbers to the same name with .json.
    #[arg(long, value_name = "FILE.md")]
    pub out: Option<PathBuf>,
    /// Bootstrap replicates of the scaling fits' intervals.
    #[arg(long, default_value_t = 4000)]
    pub replicates: usize,
    /// Another sweep directory whose cases (same group, variant, state
    /// point, N, seating, seed) every reading is compared with, case by
    /// case (repeatable: one section each).
    #[arg(long, value_name = "OTHER")]
    pub against: Vec<PathBuf>,
}

/// This process's command line as a report quotes it (the program as
/// `shsdem`, whatever path it was started by).
pub fn command_line() -> String {
    std::env::args()
        .enumerate()
        .map(|(k, s)| if k == 0 { "shsdem".into() } else { s })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The commit of the working directory's git checkout, or "unknown".
fn git_commit() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

pub fn run(a: ReportArgs) -> anyhow::Result<()> {
    if a.replicates == 0 {
        anyhow::bail!("--replicates 0: at least 1 bootstrap replicate");
    }
    let opts = ReportOptions {
        out: a.out.clone(),
        command: command_line(),
        commit: git_commit(),
        scaling: ScalingOptions {
            replicates: a.replicates,
            ..Default::default()
        },
        against: a.against.clone(),
    };
    let o = write_report(&a.dir, &opts)
        .with_context(|| format!("report of the sweep in {}", a.dir.display()))?;
    for l in &o.summary {
        println!("{l}");
    }
    let pngs = o
        .figures
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .count();
    println!(
        "wrote {} and {}; {pngs} figures (PNG + SVG) in {}; {} not drawn (reasons in the report)",
        o.markdown.display(),
        o.json.display(),
        o.markdown
            .parent()
            .map_or(PathBuf::from("figures"), |p| p.join("figures"))
            .display(),
        o.skipped.len()
    );
    Ok(())
}
