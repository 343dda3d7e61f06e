//! The static tangent against the explicit runs (issue 12, `shsdem study
//! statics`): per packing of a `statics` group, E from one static solve
//! (the initial tangent, [`crate::statics`]) beside two explicit readings
//! of the same specimen:
//!
//! - the **small-strain slope**: the least-squares slope of stress on
//!   strain of a slow run (variant [`SMALL_VARIANT`]) over a strain window
//!   near zero, what a small-strain solve represents;
//! - the **explicit E** of the paper's reading (10-90 % tangent of the
//!   pre-failure window) and its initial slope, from the full run (the
//!   group's `report.reference` variant, default [`EXPLICIT_VARIANT`]),
//!   with its wall time.
//!
//! Unlike the rest of the report this runs computations (the static solves,
//! ~1-2 s each at N = 2048): the study command calls it after the sweep,
//! one solve at a time, so the wall times compare on an idle machine.

use super::doc::Doc;
use super::figures::curves::read_curve;
use super::format::{Table, sig3};
use super::load::{CaseEntry, SweepData};
use crate::analysis::fit::linear_fit;
use crate::analysis::scaling::quantile;
use crate::error::{Error, Result};
use crate::experiment::{BondLawKind, prepare};
use crate::report::chart::{Axis, Chart, Layer, Mark, Panel};
use crate::shs::Packing;
use crate::statics::{FailurePathOptions, StaticsOptions, specimen_failure_path, specimen_modulus};
use crate::sweep::config::{ReportKind, packing_key};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Label of the slow small-strain variant in a statics group.
pub const SMALL_VARIANT: &str = "small-strain";
/// Default label of the full explicit variant.
pub const EXPLICIT_VARIANT: &str = "explicit";
/// R^2 of the small-strain fit from which its slope counts as read.
pub const READABLE_R2: f64 = 0.99;

/// How the small-strain slope is read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticsStudyOptions {
    /// Strain window of the slope fit (after a start ramp, before the
    /// curve's softening), lower and upper bound.
    pub window: (f64, f64),
    /// Also follow the static load path (contacts closing, small strain)
    /// to its first failure and fit it by the explicit rule (the
    /// window-matched E; ~10x the tangent's cost).
    pub path: bool,
    /// Also follow the static failure path to sigma_c
    /// ([`crate::statics::failure_path`]).
    pub peak: bool,
}

impl Default for StaticsStudyOptions {
    fn default() -> Self {
        Self {
            window: (0.001, 0.004),
            path: false,
            peak: false,
        }
    }
}

/// One packing: the static tangent and the explicit readings.
#[derive(Debug, Clone, Serialize)]
pub struct StaticsRow {
    pub group: String,
    pub phi: f64,
    pub tau: f64,
    pub n: usize,
    pub seed: u64,
    pub seating: String,
    /// nu_c0 of the explicit run's record.
    pub nu_c0: Option<f64>,
    /// Static initial tangent, Pa.
    pub e_static: f64,
    /// Wall time of the static answer: specimen preparation and the
    /// tangent solve, s.
    pub static_seconds: f64,
    /// Window-matched E of the static load path, Pa, and the path's wall
    /// time after the tangent, s (with `path`).
    pub e_path: Option<f64>,
    pub path_seconds: Option<f64>,
    /// Why the path has no E (no failure on it, or no convergence).
    pub path_note: Option<String>,
    /// Unknowns and LU/Cholesky factorisations of the tangent.
    pub dofs: usize,
    pub factorizations: usize,
    /// Strain and stress (Pa) of the first bond failure in the linear
    /// regime (static).
    pub static_failure_strain: Option<f64>,
    pub static_failure_stress: Option<f64>,
    /// Explicit small-strain slope, Pa, and its fit's R^2.
    pub e_small: Option<f64>,
    pub e_small_r2: Option<f64>,
    /// The small-strain run's compression wall time, s.
    pub small_seconds: Option<f64>,
    /// Explicit E (10-90 % tangent), Pa.
    pub e_tangent: Option<f64>,
    /// Explicit initial slope (5-25 % of the first-failure stress), Pa.
    pub e_initial: Option<f64>,
    /// Explicit first-failure strain and stress (Pa).
    pub explicit_failure_strain: Option<f64>,
    pub explicit_failure_stress: Option<f64>,
    /// The full run's compression wall time, s, and steps.
    pub explicit_seconds: Option<f64>,
    pub explicit_steps: Option<u64>,
    /// Explicit sigma_c (sustained drop), Pa, and its strain.
    pub explicit_sigma_c: Option<f64>,
    pub explicit_strain_c: Option<f64>,
    /// Static failure path (with `peak`): sigma_c by the same rule, Pa, its
    /// strain, the bonds broken before it, the first failure's stress (Pa),
    /// the bonds broken at the path's end, its wall time (s) and why it
    /// ended.
    pub peak_sigma_c: Option<f64>,
    pub peak_strain_c: Option<f64>,
    pub peak_broken_before: Option<usize>,
    pub peak_first_failure_stress: Option<f64>,
    pub peak_broken: Option<usize>,
    pub peak_seconds: Option<f64>,
    pub peak_end: Option<String>,
}

impl StaticsRow {
    /// e_static / e_small - 1.
    pub fn error_small(&self) -> Option<f64> {
        self.e_small.map(|e| self.e_static / e - 1.0)
    }
    /// e_static / e_tangent - 1.
    pub fn error_tangent(&self) -> Option<f64> {
        self.e_tangent.map(|e| self.e_static / e - 1.0)
    }
    /// e_path / e_tangent - 1.
    pub fn path_error(&self) -> Option<f64> {
        Some(self.e_path? / self.e_tangent? - 1.0)
    }
    /// e_small / e_tangent - 1: the explicit curve's own departure from
    /// linearity over the window of its E.
    pub fn small_over_tangent(&self) -> Option<f64> {
        Some(self.e_small? / self.e_tangent? - 1.0)
    }
    /// The small-strain slope is read off a straight stretch
    /// (R^2 >= [`READABLE_R2`]); below, the slow run's stress is within its
    /// dynamic noise (loose states, E ~ 1e2-1e3 Pa).
    pub fn small_readable(&self) -> bool {
        self.e_small_r2.is_some_and(|r2| r2 >= READABLE_R2)
    }
    /// Static over explicit first-failure strain, minus 1.
    pub fn failure_strain_error(&self) -> Option<f64> {
        Some(self.static_failure_strain? / self.explicit_failure_strain? - 1.0)
    }
    /// Static over explicit sigma_c, minus 1.
    pub fn sigma_c_error(&self) -> Option<f64> {
        Some(self.peak_sigma_c? / self.explicit_sigma_c? - 1.0)
    }
    /// Static over explicit strain at sigma_c, minus 1.
    pub fn strain_c_error(&self) -> Option<f64> {
        Some(self.peak_strain_c? / self.explicit_strain_c? - 1.0)
    }
    /// Explicit full-run time over the failure path's.
    pub fn peak_speedup(&self) -> Option<f64> {
        Some(self.explicit_seconds? / self.peak_seconds?)
    }
    /// Explicit full-run time over the static time.
    pub fn speedup(&self) -> Option<f64> {
        self.explicit_seconds.map(|t| t / self.static_seconds)
    }
}

/// Whether the sweep has statics groups.
pub fn has_statics(data: &SweepData) -> bool {
    data.groups
        .iter()
        .any(|g| g.report.kind == ReportKind::Statics)
}

fn same_specimen(a: &CaseEntry, b: &CaseEntry) -> bool {
    a.id.group == b.id.group
        && a.id.phi == b.id.phi
        && a.id.tau == b.id.tau
        && a.id.n == b.id.n
        && a.id.seed == b.id.seed
        && a.id.passes == b.id.passes
        && a.id.seating == b.id.seating
}

/// The least-squares slope of `dir/curve.csv` over `window`.
fn small_strain_slope(dir: &Path, window: (f64, f64)) -> Option<(f64, f64)> {
    let curve = read_curve(dir)?;
    let (x, y): (Vec<f64>, Vec<f64>) = curve
        .iter()
        .filter(|p| p.strain >= window.0 && p.strain <= window.1)
        .map(|p| (p.strain, p.stress))
        .unzip();
    if x.len() < 5 {
        return None;
    }
    linear_fit(&x, &y).map(|f| (f.slope, f.r2))
}

/// Run the static tangent of every explicit case of the statics groups
/// and join it with the cases' readings. `progress` gets a line per
/// packing, `done` the rows so far after each (a long study's partial
/// table survives an interruption).
pub fn rows(
    data: &SweepData,
    opts: &StaticsStudyOptions,
    mut progress: impl FnMut(&str),
    mut done: impl FnMut(&[StaticsRow]) -> Result<()>,
) -> Result<StaticsRows> {
    let mut out = Vec::new();
    let mut unsolved = Vec::new();
    for g in data
        .groups
        .iter()
        .filter(|g| g.report.kind == ReportKind::Statics)
    {
        let reference = g.report.reference.as_deref().unwrap_or(EXPLICIT_VARIANT);
        let cases: Vec<&CaseEntry> = data.cases_of(&g.name).collect();
        for c in cases.iter().filter(|c| c.id.variant == reference) {
            let small = cases
                .iter()
                .find(|s| s.id.variant == SMALL_VARIANT && same_specimen(c, s));
            let params = c.params.clone().ok_or_else(|| {
                Error::Other(format!(
                    "statics: case {} has no parameters (case.json)",
                    c.id.label()
                ))
            })?;
            if params.bond.law() != BondLawKind::Pfc {
                return Err(Error::Other(format!(
                    "statics group `{}`: the static solve takes bond.law = \"pfc\" only, not `{}`",
                    g.name,
                    params.bond.law().name()
                )));
            }
            let key = packing_key(c.id.n, c.id.phi, c.id.tau, c.id.seed, c.id.passes);
            let ppath = data.root.join("packings").join(format!("{key}.json"));
            let packing = Packing::load(&ppath)?;
            let t0 = Instant::now();
            let spec = prepare(&packing, &params)?;
            let prepare_seconds = t0.elapsed().as_secs_f64();
            let tangent_only = StaticsOptions {
                path: false,
                ..Default::default()
            };
            // the path's rows at the explicit run's spacing
            let with_path = StaticsOptions {
                row_strain_interval: params.compression.output_strain_interval,
                ..Default::default()
            };
            // with the path one solve gives both (its tangent is the
            // tangent-only solve's); a path that does not converge is a
            // finding of the row, not the end of the study, and the
            // tangent is then solved alone
            let (solved, path_seconds, path_note) = if opts.path {
                let t1 = Instant::now();
                match specimen_modulus(&spec, &with_path) {
                    Ok(full) => {
                        let secs = full.seconds - full.seconds_tangent;
                        let note = full.window_note.clone();
                        (Ok(full), Some(secs), note)
                    }
                    Err(e) => (
                        specimen_modulus(&spec, &tangent_only),
                        Some(t1.elapsed().as_secs_f64()),
                        Some(e.to_string()),
                    ),
                }
            } else {
                (specimen_modulus(&spec, &tangent_only), None, None)
            };
            let m = match solved {
                Ok(m) => m,
                Err(e) => {
                    // a packing without a static answer (no load path, a
                    // mechanism) is a finding of the study, not its end
                    let why = format!("({}, {}) seed {}: {e}", c.id.phi, c.id.tau, c.id.seed);
                    progress(&format!("no static tangent: {why}"));
                    unsolved.push(why);
                    continue;
                }
            };
            let static_seconds = prepare_seconds + m.seconds_tangent;
            let peak = opts.peak.then(|| {
                let popts = FailurePathOptions {
                    statics: with_path.clone(),
                    ..Default::default()
                };
                let t1 = Instant::now();
                let r = specimen_failure_path(&spec, &popts, |_| {});
                (r, t1.elapsed().as_secs_f64())
            });
            let (peak_path, peak_seconds, peak_error) = match peak {
                Some((Ok(f), secs)) => (Some(f), Some(secs), None),
                Some((Err(e), secs)) => (None, Some(secs), Some(e.to_string())),
                None => (None, None, None),
            };
            let measured = c.measured();
            let small_fit = small
                .filter(|s| s.measured().is_some())
                .and_then(|s| small_strain_slope(&s.dir, opts.window));
            let row = StaticsRow {
                group: g.name.clone(),
                phi: c.id.phi,
                tau: c.id.tau,
                n: c.id.n,
                seed: c.id.seed,
                seating: c.id.seating.clone(),
                nu_c0: measured.map(|m| m.nu_c0),
                e_static: m.tangent_modulus,
                static_seconds,
                e_path: m.window_modulus.map(|w| w.modulus),
                path_seconds,
                path_note,
                dofs: m.dofs,
                factorizations: m.factorizations,
                static_failure_strain: m.tangent_failure.map(|f| f.strain),
                static_failure_stress: m.tangent_failure.map(|f| f.stress),
                e_small: small_fit.map(|f| f.0),
                e_small_r2: small_fit.map(|f| f.1),
                small_seconds: small
                    .and_then(|s| s.measured())
                    .map(|m| m.compression_seconds),
                e_tangent: measured.and_then(|m| m.e_tangent),
                e_initial: measured.and_then(|m| m.e_initial),
                explicit_failure_strain: measured
                    .and_then(|m| m.first_failure.as_ref())
                    .map(|f| f.strain),
                explicit_failure_stress: measured
                    .and_then(|m| m.first_failure.as_ref())
                    .map(|f| f.stress),
                explicit_seconds: measured.map(|m| m.compression_seconds),
                explicit_steps: measured.map(|m| m.steps),
                explicit_sigma_c: measured
                    .and_then(|m| m.sigma_c_sustained.as_ref())
                    .map(|p| p.stress),
                explicit_strain_c: measured
                    .and_then(|m| m.sigma_c_sustained.as_ref())
                    .map(|p| p.strain),
                peak_sigma_c: peak_path.as_ref().and_then(|f| f.sigma_c).map(|p| p.stress),
                peak_strain_c: peak_path.as_ref().and_then(|f| f.sigma_c).map(|p| p.strain),
                peak_broken_before: peak_path.as_ref().and_then(|f| f.sigma_c).map(|p| p.broken),
                peak_first_failure_stress: peak_path
                    .as_ref()
                    .and_then(|f| f.events.first())
                    .map(|e| e.stress),
                peak_broken: peak_path.as_ref().map(|f| f.broken),
                peak_seconds,
                peak_end: peak_path.as_ref().map(|f| f.end.clone()).or(peak_error),
            };
            progress(&format!(
                "({}, {}) seed {}: static E {:.4e} Pa in {:.2} s; explicit small-strain {} Pa, E {} Pa",
                row.phi,
                row.tau,
                row.seed,
                row.e_static,
                row.static_seconds,
                row.e_small.map_or("-".into(), sig3),
                row.e_tangent.map_or("-".into(), sig3),
            ));
            if opts.peak {
                progress(&format!(
                    "({}, {}) seed {}: static sigma_c {} Pa ({} bonds broken, {:.1} s; {}), explicit {} Pa",
                    row.phi,
                    row.tau,
                    row.seed,
                    row.peak_sigma_c.map_or("-".into(), sig3),
                    row.peak_broken.map_or("-".into(), |b| b.to_string()),
                    row.peak_seconds.unwrap_or(f64::NAN),
                    row.peak_end.as_deref().unwrap_or("-"),
                    row.explicit_sigma_c.map_or("-".into(), sig3),
                ));
            }
            out.push(row);
            done(&out)?;
        }
    }
    Ok(StaticsRows {
        rows: out,
        unsolved,
    })
}

/// What [`rows`] found.
#[derive(Debug, Clone)]
pub struct StaticsRows {
    /// One per packing with a static tangent.
    pub rows: Vec<StaticsRow>,
    /// "(phi0, tau) seed s: why" of each packing without one.
    pub unsolved: Vec<String>,
}

/// `statics.csv`: one row per packing.
pub fn write_csv(path: &Path, rows: &[StaticsRow]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)
            .map_err(|e| Error::Other(format!("statics.csv: {e}")))?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::Other(format!("statics.csv: {e}")))?;
    crate::io::write_atomic(path, &bytes)
}

fn pct(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{:+.1} %", 100.0 * x))
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(quantile(&v, 0.5))
}

/// Median and largest |x| of a column.
fn median_max(rows: &[StaticsRow], f: impl Fn(&StaticsRow) -> Option<f64>) -> String {
    let v: Vec<f64> = rows.iter().filter_map(|r| f(r).map(f64::abs)).collect();
    let max = v.iter().copied().fold(f64::NAN, f64::max);
    match median(v) {
        Some(m) => format!("{:.1} % ({:.1} %)", 100.0 * m, 100.0 * max),
        None => "-".into(),
    }
}

/// (nu_c0, 1 + f) of the rows that `keep` and where both are defined: a
/// ratio against nu_c0.
fn ratio_points(
    rows: &[StaticsRow],
    f: fn(&StaticsRow) -> Option<f64>,
    keep: impl Fn(&StaticsRow) -> bool,
) -> Vec<(f64, f64)> {
    rows.iter()
        .filter(|r| keep(r))
        .filter_map(|r| Some((r.nu_c0?, 1.0 + f(r)?)))
        .collect()
}

/// The dashed line at ratio 1 over the nu_c0 range of `sets` (none if
/// they are empty).
fn unity_line(sets: &[&[(f64, f64)]]) -> Option<Layer> {
    let (lo, hi) = sets
        .iter()
        .flat_map(|s| s.iter())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.0), hi.max(p.0))
        });
    lo.is_finite()
        .then(|| Layer::new("", vec![(lo, 1.0), (hi, 1.0)], Mark::Dashed).color(6))
}

/// The report section: the table per packing, the medians, the chart.
pub fn section(doc: &mut Doc, found: &StaticsRows, opts: &StaticsStudyOptions) {
    let rows = &found.rows[..];
    doc.h2("The static tangent against the explicit runs");
    doc.para(&format!(
        "Per packing: E from one static solve about the initial state (`shsdem modulus \
         --tangent-only`), the explicit small-strain slope (least squares over strain \
         {}-{} of the slow `{SMALL_VARIANT}` run), and the explicit E of the paper's reading \
         (10-90 % tangent of the pre-failure window) of the full run. Errors are the static \
         E over the explicit reading, minus 1. Times: the static answer (preparation and \
         solve) against the full run's compression.",
        opts.window.0, opts.window.1
    ));
    let mut t = Table::new([
        "(phi0, tau)",
        "seed",
        "nu_c0",
        "static E (Pa)",
        "small-strain slope (Pa)",
        "R^2",
        "static / small-strain",
        "explicit E (Pa)",
        "static / explicit E",
        "small-strain / explicit E",
        "static path / explicit E",
        "first failure strain static / explicit",
        "static s",
        "small-strain s",
        "explicit s",
        "explicit / static time",
    ]);
    for r in rows {
        t.row([
            format!("({}, {})", r.phi, r.tau),
            r.seed.to_string(),
            r.nu_c0.map_or("-".into(), |v| format!("{v:.3}")),
            sig3(r.e_static),
            r.e_small.map_or("-".into(), sig3),
            r.e_small_r2.map_or("-".into(), |v| format!("{v:.4}")),
            pct(r.error_small()),
            r.e_tangent.map_or("-".into(), sig3),
            pct(r.error_tangent()),
            pct(r.small_over_tangent()),
            pct(r.path_error()),
            pct(r.failure_strain_error()),
            format!("{:.2}", r.static_seconds),
            r.small_seconds.map_or("-".into(), |s| format!("{s:.1}")),
            r.explicit_seconds.map_or("-".into(), |s| format!("{s:.1}")),
            r.speedup().map_or("-".into(), |s| format!("{s:.0}x")),
        ]);
    }
    doc.table(&t);
    let speed: Vec<f64> = rows.iter().filter_map(StaticsRow::speedup).collect();
    let readable: Vec<StaticsRow> = rows
        .iter()
        .filter(|r| r.small_readable())
        .cloned()
        .collect();
    let within = readable
        .iter()
        .filter(|r| r.error_small().is_some_and(|e| e.abs() <= 0.02))
        .count();
    doc.para(&format!(
        "The small-strain slope is read (R^2 >= {READABLE_R2}) at {} of {} packings; there the \
         static tangent is within 2 % of it at {within}, |error| median (largest) {}. Static \
         against the explicit E (10-90 % tangent), all packings: {}; the explicit curve's own \
         small-strain slope against its E, where read: {}. First-failure strain, static linear \
         regime against the explicit run: {}. Window-matched E of the static load path \
         against the explicit E, where followed: {}. Explicit (full run) over static wall time: median \
         {} (range {}).",
        readable.len(),
        rows.len(),
        median_max(&readable, StaticsRow::error_small),
        median_max(rows, StaticsRow::error_tangent),
        median_max(&readable, StaticsRow::small_over_tangent),
        median_max(rows, StaticsRow::failure_strain_error),
        median_max(rows, StaticsRow::path_error),
        median(speed.clone()).map_or("-".into(), |s| format!("{s:.0}x")),
        if speed.is_empty() {
            "-".to_string()
        } else {
            format!(
                "{:.0}x-{:.0}x",
                speed.iter().copied().fold(f64::INFINITY, f64::min),
                speed.iter().copied().fold(0.0, f64::max)
            )
        },
    ));
    let notes: Vec<String> = rows
        .iter()
        .filter_map(|r| {
            let n = r.path_note.as_ref()?;
            Some(format!("({}, {}) seed {}: {n}", r.phi, r.tau, r.seed))
        })
        .collect();
    if !found.unsolved.is_empty() {
        doc.para(&format!(
            "No static tangent: {}.",
            found.unsolved.join("; ")
        ));
    }
    if !notes.is_empty() {
        doc.para(&format!(
            "Static load path without an E: {}.",
            notes.join("; ")
        ));
    }
    let small = ratio_points(rows, StaticsRow::error_small, StaticsRow::small_readable);
    let unread = ratio_points(rows, StaticsRow::error_small, |r| !r.small_readable());
    let tangent = ratio_points(rows, StaticsRow::error_tangent, |_| true);
    let unity = unity_line(&[&small, &tangent]);
    let mut panel = Panel::new(
        "static tangent over the explicit reading",
        Axis::linear("nu_c0"),
        Axis::log("E static / E explicit"),
    )
    .with(Layer::new("over the small-strain slope", small, Mark::Markers).color(0))
    .with(
        Layer::new(
            format!("the same, slope not read (R^2 < {READABLE_R2})"),
            unread,
            Mark::Hollow,
        )
        .color(0),
    )
    .with(Layer::new("over the explicit E (10-90 %)", tangent, Mark::Markers).color(1));
    if let Some(l) = unity {
        panel = panel.with(l);
    }
    let cap = "Static tangent E over the explicit readings";
    doc.figure("statics_ratio", cap, &Chart::new(cap, vec![panel]));
    if opts.peak {
        peak_section(doc, rows);
    }
}

/// The static failure path against the explicit sigma_c.
fn peak_section(doc: &mut Doc, rows: &[StaticsRow]) {
    doc.h2("The static failure path against the explicit sigma_c");
    doc.para(
        "Per packing: sigma_c of the static failure path (`shsdem modulus --peak`: load steps \
         at fixed geometry, each bond removed when it reaches its strength, the avalanche \
         re-solved at fixed platen; the explicit sustained-drop rule on its equilibria) \
         beside the explicit run's sigma_c (the same rule). Errors are static over explicit, \
         minus 1. Times: the failure path against the full run's compression.",
    );
    let mut t = Table::new([
        "(phi0, tau)",
        "seed",
        "nu_c0",
        "explicit sigma_c (Pa)",
        "static sigma_c (Pa)",
        "static / explicit",
        "strain_c explicit",
        "strain_c static / explicit",
        "static first failure (Pa)",
        "bonds broken (static, before the peak / at the end)",
        "static s",
        "explicit s",
        "path ended",
    ]);
    for r in rows {
        t.row([
            format!("({}, {})", r.phi, r.tau),
            r.seed.to_string(),
            r.nu_c0.map_or("-".into(), |v| format!("{v:.3}")),
            r.explicit_sigma_c.map_or("-".into(), sig3),
            r.peak_sigma_c.map_or("-".into(), sig3),
            pct(r.sigma_c_error()),
            r.explicit_strain_c
                .map_or("-".into(), |v| format!("{v:.4}")),
            pct(r.strain_c_error()),
            r.peak_first_failure_stress.map_or("-".into(), sig3),
            format!(
                "{} / {}",
                r.peak_broken_before.map_or("-".into(), |b| b.to_string()),
                r.peak_broken.map_or("-".into(), |b| b.to_string())
            ),
            r.peak_seconds.map_or("-".into(), |s| format!("{s:.1}")),
            r.explicit_seconds.map_or("-".into(), |s| format!("{s:.1}")),
            r.peak_end.clone().unwrap_or("-".into()),
        ]);
    }
    doc.table(&t);
    let read = rows.iter().filter(|r| r.sigma_c_error().is_some()).count();
    let within = rows
        .iter()
        .filter(|r| r.sigma_c_error().is_some_and(|e| e.abs() <= 0.1))
        .count();
    let speed: Vec<f64> = rows.iter().filter_map(StaticsRow::peak_speedup).collect();
    doc.para(&format!(
        "sigma_c from both at {read} of {} packings; within 10 % at {within}; |static / explicit \
         - 1| median (largest) {}; strain at sigma_c {}. Explicit over failure-path wall time: \
         median {}.",
        rows.len(),
        median_max(rows, StaticsRow::sigma_c_error),
        median_max(rows, StaticsRow::strain_c_error),
        median(speed).map_or("-".into(), |s| format!("{s:.2}x")),
    ));
    let sig = ratio_points(rows, StaticsRow::sigma_c_error, |_| true);
    let strain = ratio_points(rows, StaticsRow::strain_c_error, |_| true);
    let unity = unity_line(&[&sig, &strain]);
    let mut panel = Panel::new(
        "static failure path over the explicit run",
        Axis::linear("nu_c0"),
        Axis::log("static / explicit"),
    )
    .with(Layer::new("sigma_c", sig, Mark::Markers).color(0))
    .with(Layer::new("strain at sigma_c", strain, Mark::Hollow).color(1));
    if let Some(l) = unity {
        panel = panel.with(l);
    }
    let cap = "Static failure path's sigma_c over the explicit one";
    doc.figure("statics_peak", cap, &Chart::new(cap, vec![panel]));
}
