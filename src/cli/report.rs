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

/// The most bootstrap replicates `--replicates` takes: the Monte-Carlo
/// error of an interval end falls as 1/sqrt(B), so 1e6 gives it to about
/// 0.1 % of the interval's width, past any digit the report prints; each
/// replicate refits every scaling (and more ran for hours, its memory
/// growing).
const MAX_REPLICATES: usize = 1_000_000;

pub fn run(a: ReportArgs) -> anyhow::Result<()> {
    if !(1..=MAX_REPLICATES).contains(&a.replicates) {
        anyhow::bail!(
            "`--replicates` = {}: must be in [1, {MAX_REPLICATES}] bootstrap replicates (default 4000)",
            a.replicates
        );
    }
    let opts = ReportOptions {
        out: a.out.clone(),
        command: command_line(),
        // the commit shsdem was built from, not the HEAD of whatever
        // repository the command runs in
        commit: shsdem::io::git_commit().to_string(),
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
