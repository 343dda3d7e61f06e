//! `shsdem report DIR`: a sweep directory into `report.md`, `report.json`
//! and `figures/*.png|svg` — the paper's scaling laws (Eqs. 6-8), finite
//! size, protocol and sensitivity checks, and Figs. 1, 3, 5-13.
//!
//! Every number in the report is computed from the sweep's records and
//! curves ([`load`]); the paper's values appear only as the comparison
//! ([`definitions`]). Groups play the role their `[group.report] kind`
//! gives them (scaling when unset). A figure whose data is absent is not
//! drawn, and the report says why.
//!
//! ```text
//! load (sweep.json, record.json, case params) -> sections:
//!   scaling (fits, lambda, Fig. 8; curves Figs. 5, 6, 10) -> r_b check (Fig. 13)
//!   finite_size (Fig. 9) -> protocol -> sensitivity (Figs. 11-12)
//!   -> accuracy (issue 12: accuracy.csv, Pareto and stability charts)
//! doc (Markdown + figures) -> report.md, report.json
//! ```

pub mod accuracy;
pub mod against;
pub mod definitions;
pub mod doc;
pub mod figures;
pub mod finite_size;
pub mod format;
pub mod load;
pub mod protocol;
pub mod scaling;
pub mod sensitivity;
pub mod statics;
pub mod stats;

pub use load::{CaseEntry, CaseStatus, SweepData, load};
pub use scaling::{FitRecord, SetResult};

use crate::analysis::scaling::ScalingOptions;
use crate::error::Result;
use definitions::{E_DEFAULT, Quantity, SIGMA_DEFAULT};
use doc::Doc;
use format::{Table, sig3};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// How the report is made and what it says about its making.
#[derive(Debug, Clone)]
pub struct ReportOptions {
    /// The Markdown file (figures go to `figures/` beside it); default
    /// `DIR/report.md`.
    pub out: Option<PathBuf>,
    /// The command line, as the report quotes it.
    pub command: String,
    /// The program's git commit ("unknown" when not known).
    pub commit: String,
    /// Bootstrap of the scaling fits.
    pub scaling: ScalingOptions,
    /// Other sweep directories to compare case by case (`--against`), one
    /// section each.
    pub against: Vec<PathBuf>,
}

impl Default for ReportOptions {
    fn default() -> Self {
        Self {
            out: None,
            command: "shsdem report".into(),
            commit: "unknown".into(),
            scaling: ScalingOptions::default(),
            against: Vec::new(),
        }
    }
}

/// What was written, and a summary for the terminal.
#[derive(Debug, Clone, Serialize)]
pub struct ReportOutcome {
    pub markdown: PathBuf,
    pub json: PathBuf,
    pub figures: Vec<PathBuf>,
    /// Figures of an earlier report here that this one did not draw,
    /// removed (see `stale_figures`).
    pub removed_figures: Vec<PathBuf>,
    /// "what: why" of every figure not drawn.
    pub skipped: Vec<String>,
    pub complete: usize,
    pub failed: usize,
    pub missing: usize,
    pub scaling: Vec<SetResult>,
    /// `accuracy.csv`, when the sweep has accuracy groups.
    pub accuracy_csv: Option<PathBuf>,
    /// Short lines for the terminal (counts, default fits).
    #[serde(skip)]
    pub summary: Vec<String>,
}

/// `report.json`: the report's numbers for programs.
#[derive(Serialize)]
struct JsonReport<'a> {
    program: String,
    commit: &'a str,
    command: &'a str,
    sweep: &'a str,
    sweep_file: &'a str,
    outcome: &'a ReportOutcome,
}

/// Read the sweep in `dir` and write its report.
pub fn write_report(dir: &Path, opts: &ReportOptions) -> Result<ReportOutcome> {
    let data = load(dir)?;
    let others = opts
        .against
        .iter()
        .map(|p| load(p))
        .collect::<Result<Vec<_>>>()?;
    let md_path = opts.out.clone().unwrap_or_else(|| dir.join("report.md"));
    let base = md_path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    let figures_dir = base.join("figures");
    let json_path = md_path.with_extension("json");
    let earlier = earlier_figures(&json_path);
    let mut doc = Doc::new(&figures_dir);
    header(&mut doc, &data, opts);

    doc.h2("Initial states");
    figures::phase_diagram::py_diagram(&mut doc, &data);
    figures::phase_diagram::coordination(&mut doc, &data);
    figures::bond_stress::figure(&mut doc, &data);

    let sets = scaling::fit_sets(&data);
    let mut results = Vec::new();
    for set in &sets {
        results.push(scaling::section(&mut doc, set, &opts.scaling));
        doc.h3(&format!("Curves ({})", set.label()));
        figures::curves::figures(&mut doc, set);
    }
    sensitivity::bond_radius_check(&mut doc, &sets, &results);
    finite_size::section(&mut doc, &data);
    protocol::section(&mut doc, &data);
    sensitivity::section(&mut doc, &data);
    let accuracy_csv = accuracy::section(&mut doc, &data, &md_path.with_file_name("accuracy.csv"))?;
    for other in &others {
        against::section(&mut doc, &data, other);
    }
    if !doc.skipped.is_empty() {
        doc.h2("Figures not drawn");
        let list: String = doc.skipped.iter().map(|s| format!("- {s}\n")).collect();
        doc.para(&list);
    }
    let stale = stale_figures(&earlier, &figures_dir, &doc.figures);
    if !stale.is_empty() {
        let names: Vec<String> = stale
            .iter()
            .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect();
        doc.para(&format!(
            "Removed {} figure files the earlier report here drew and this one did not: {}.",
            stale.len(),
            names.join(", ")
        ));
    }

    let (complete, failed, missing) = data.counts();
    let mut outcome = ReportOutcome {
        markdown: md_path.clone(),
        json: json_path.clone(),
        figures: doc.figures.clone(),
        removed_figures: stale.clone(),
        skipped: doc.skipped.clone(),
        complete,
        failed,
        missing,
        summary: Vec::new(),
        scaling: results,
        accuracy_csv,
    };
    outcome.summary = summary_lines(&data, &outcome);
    crate::io::write_atomic(&md_path, doc.md.as_bytes())?;
    crate::io::write_json(
        &json_path,
        &JsonReport {
            program: crate::io::program_version(),
            commit: &opts.commit,
            command: &opts.command,
            sweep: &data.manifest.name,
            sweep_file: &data.manifest.config_path,
            outcome: &outcome,
        },
    )?;
    for p in &stale {
        std::fs::remove_file(p).map_err(|e| crate::error::Error::io(p, e))?;
    }
    Ok(outcome)
}

/// The figure file names an earlier report at `json_path` says it wrote
/// (`outcome.figures` of its report.json); none when there is no such
/// report or it is not one of ours.
fn earlier_figures(json_path: &Path) -> Vec<String> {
    let Ok(text) = std::fs::read_to_string(json_path) else {
        return Vec::new();
    };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Vec::new();
    };
    if !v["program"]
        .as_str()
        .is_some_and(|p| p.starts_with("shsdem"))
    {
        return Vec::new();
    }
    v["outcome"]["figures"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| Path::new(p.as_str()?).file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .collect()
}

/// The earlier report's figures (by name, in `figures_dir`) that this one
/// did not draw and that are still there: an old figure must not stand
/// beside a report that says it was not drawn. Only names the earlier
/// report.json lists; a file of the user's in the same folder is kept.
fn stale_figures(earlier: &[String], figures_dir: &Path, drawn: &[PathBuf]) -> Vec<PathBuf> {
    let drawn: Vec<&std::ffi::OsStr> = drawn.iter().filter_map(|p| p.file_name()).collect();
    earlier
        .iter()
        .filter(|n| !drawn.contains(&std::ffi::OsStr::new(n.as_str())))
        .map(|n| figures_dir.join(n))
        .filter(|p| p.is_file())
        .collect()
}

/// Title, provenance, counts, the groups, failed and missing cases.
fn header(doc: &mut Doc, data: &SweepData, opts: &ReportOptions) {
    let m = &data.manifest;
    doc.h1(&format!(
        "Sweep report: {}",
        if m.name.is_empty() {
            "(unnamed)"
        } else {
            &m.name
        }
    ));
    if !m.description.is_empty() {
        doc.para(&m.description);
    }
    let (complete, failed, missing) = data.counts();
    let mut t = Table::new(["", ""]);
    t.row(["command".to_string(), format!("`{}`", opts.command)]);
    t.row(["report by".to_string(), crate::io::program_version()]);
    t.row(["git commit".to_string(), opts.commit.clone()]);
    t.row(["sweep file".to_string(), format!("`{}`", m.config_path)]);
    t.row(["sweep last run by".to_string(), m.program.clone()]);
    // the programs that made the cases' records (a resumed sweep's cases
    // can come from several builds; the row above is only the last)
    let mut programs: Vec<(String, usize)> = Vec::new();
    for p in data.cases.iter().filter_map(|c| c.program.as_deref()) {
        match programs.iter_mut().find(|(q, _)| q == p) {
            Some((_, k)) => *k += 1,
            None => programs.push((p.to_string(), 1)),
        }
    }
    let programs: Vec<String> = programs.iter().map(|(p, k)| format!("{p} ({k})")).collect();
    t.row([
        "cases run by".to_string(),
        if programs.is_empty() {
            "-".to_string()
        } else {
            programs.join("; ")
        },
    ]);
    t.row([
        "cases".to_string(),
        format!(
            "{} listed: {complete} complete, {failed} failed, {missing} missing",
            data.cases.len()
        ),
    ]);
    doc.table(&t);
    doc.para(&format!(
        "Note: {}.",
        crate::experiment::known_gap::KnownGap::default().line()
    ));
    if let Some(p) = &data.config_problem {
        doc.para(&format!(
            "Note: {p}; group roles read from the raw TOML, case parameters from case.json."
        ));
    }
    let unstable: Vec<String> = data
        .cases
        .iter()
        .filter(|c| c.measured().is_some_and(|m| m.status != "completed"))
        .map(|c| {
            format!(
                "{} ({})",
                c.id.index,
                c.measured().map_or("", |m| &m.status)
            )
        })
        .collect();
    if !unstable.is_empty() {
        doc.para(&format!(
            "Complete cases whose compression did not complete (their readings are kept): {}.",
            unstable.join(", ")
        ));
    }
    let mut g = Table::new([
        "group",
        "report kind",
        "cases",
        "complete",
        "failed",
        "missing",
    ]);
    for gi in &data.groups {
        let cs: Vec<&CaseEntry> = data.cases_of(&gi.name).collect();
        let count = |f: fn(&CaseStatus) -> bool| cs.iter().filter(|c| f(&c.status)).count();
        g.row([
            gi.name.clone(),
            format!("{:?}", gi.report.kind).to_lowercase(),
            cs.len().to_string(),
            count(|s| matches!(s, CaseStatus::Complete(_))).to_string(),
            count(|s| matches!(s, CaseStatus::Failed(_))).to_string(),
            count(|s| matches!(s, CaseStatus::Missing(_))).to_string(),
        ]);
    }
    doc.table(&g);
    let mut f = Table::new(["case", "label", "status", "reason"]);
    for c in &data.cases {
        let (status, why) = match &c.status {
            CaseStatus::Complete(_) => continue,
            CaseStatus::Failed(e) => ("failed", e),
            CaseStatus::Missing(e) => ("missing", e),
        };
        let mut why = why.replace('\n', " ");
        if why.len() > 200 {
            let cut = (0..=200)
                .rev()
                .find(|k| why.is_char_boundary(*k))
                .unwrap_or(0);
            why.truncate(cut);
            why.push_str(" ...");
        }
        f.row([
            c.id.index.to_string(),
            data.manifest
                .cases
                .iter()
                .find(|m| m.index == c.id.index)
                .map_or(String::new(), |m| m.label.clone()),
            status.to_string(),
            why,
        ]);
    }
    if !f.is_empty() {
        doc.h3("Cases not complete");
        doc.table(&f);
    }
}

/// The terminal summary: counts and each scaling set's default fits.
fn summary_lines(data: &SweepData, o: &ReportOutcome) -> Vec<String> {
    let mut v = vec![format!(
        "sweep '{}': {} cases: {} complete, {} failed, {} missing",
        data.manifest.name,
        data.cases.len(),
        o.complete,
        o.failed,
        o.missing
    )];
    for r in &o.scaling {
        v.push(format!("scaling set {}:", r.set));
        for (q, name) in [
            (Quantity::Modulus, E_DEFAULT.name),
            (Quantity::Strength, SIGMA_DEFAULT.name),
        ] {
            let (ps, es) = q.symbols();
            let (pa, pe, pr2) = q.paper();
            let line = match r.find(q, name, false) {
                Some(FitRecord { fit: Some(f), .. }) => format!(
                    "{ps} = {}, {es} = {}, R^2 = {} ({} cases, {} state points{})",
                    scaling::with_interval(f.prefactor, f.prefactor_boot, f.prefactor_ols),
                    scaling::with_interval(f.exponent, f.exponent_boot, f.exponent_ols),
                    sig3(f.r2),
                    f.points,
                    f.groups,
                    if f.bootstrap_withheld.is_some() {
                        ": too few for the bootstrap"
                    } else {
                        ""
                    }
                ),
                Some(FitRecord { error: Some(e), .. }) => format!("no fit: {e}"),
                _ => "no fit".into(),
            };
            v.push(format!(
                "  {} ({name}) vs nu_c0: {line}; paper {ps} = {}, {es} = {}, R^2 = {}",
                q.normalized(),
                sig3(pa),
                sig3(pe),
                sig3(pr2)
            ));
        }
    }
    if !o.scaling.is_empty() {
        v.push(crate::experiment::known_gap::KnownGap::default().line());
    }
    v
}
