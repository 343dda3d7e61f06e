//! Accuracy groups (issue 12): what each setting of a knob costs and how
//! far its answers are from the group's most converged setting.
//!
//! A group of kind `accuracy` varies one knob (wall speed, time-step
//! factor, density, damping, N, skin, ...). Its *setting* is the variant
//! label (`N<n>` when the group varies N instead). Every case is compared
//! with the case of the reference setting (`[group.report] reference`,
//! default the first) at the same state point, seed and seating: signed
//! relative errors of every reading, the compression's wall time and
//! steps, and the run's fate as the guards reported it:
//!
//! - `ok`: completed, every error within [`WRONG_BOUND`];
//! - `warned`: completed with a larger error, and the run warned that its
//!   numbers are not the material's (its validity warnings: time step
//!   above the limit, not quasi-static, E not positive, no spanning
//!   cluster; `experiment::summary::is_validity_warning`);
//! - `silent`: completed with a larger error and no such warning — a
//!   failure of the guards to report (the case the issue names: a wrong
//!   answer with exit 0). Notes that say how a reading was taken (no
//!   lambda in a run stopped at failure, no sustained drop) do not count;
//! - `stopped`: the run stopped itself (unstable, with the check that
//!   fired) or failed with an error;
//! - `other packing`: a setting of N farther than the bound from the
//!   reference N: a different packing, whose difference (realization and
//!   size) no guard of a run can see; `finite_size.toml` measures it.
//!
//! Writes `accuracy.csv` beside the report, a table per group, the
//! cheapest setting within 1 % per reading, and two figures: error against
//! wall time per knob with the Pareto front across knobs, and the
//! stability map.

use super::doc::Doc;
use super::format::{Table, sig3};
use super::load::{CaseEntry, CaseStatus, SweepData};
use super::stats::group_by;
use crate::analysis::scaling::spread;
use crate::error::{Error, Result};
use crate::report::chart::{Axis, Chart, Layer, Legend, Mark, Panel};
use crate::sweep::Measured;
use crate::sweep::config::ReportKind;
use std::path::Path;

/// A completed run whose E or first-failure error exceeds this is wrong
/// (5 %: above the realization-free protocol noise of the loading study,
/// validation/speed_accuracy.md, where converged settings agree to 0.6 %).
pub const WRONG_BOUND: f64 = 0.05;

/// The error a setting must stay within to count as "as good as the
/// reference" in the cheapest-setting table (the issue's 1 %).
pub const GOOD_BOUND: f64 = 0.01;

/// Errors below this are drawn at it on the log axes (the reference
/// itself, settings identical to it bit for bit).
const ERROR_FLOOR: f64 = 1e-5;

/// A reading compared between settings.
pub struct Reading {
    /// Column stem in accuracy.csv.
    pub key: &'static str,
    /// Text in tables and figures.
    pub label: &'static str,
    pub value: fn(&Measured) -> Option<f64>,
    /// Whether it decides `ok` / wrong (the readings the fast preset
    /// promises; the initial slope and sustained sigma_c are reported only).
    pub decides: bool,
}

/// The readings, in column order.
pub const READINGS: [Reading; 6] = [
    Reading {
        key: "e_tangent",
        label: "E tangent",
        value: |m| m.e_tangent,
        decides: true,
    },
    Reading {
        key: "e_secant",
        label: "E secant",
        value: |m| m.e_secant,
        decides: false,
    },
    Reading {
        key: "e_initial",
        label: "E initial",
        value: |m| m.e_initial,
        decides: false,
    },
    Reading {
        key: "first_failure",
        label: "first-failure stress",
        value: |m| m.first_failure.map(|p| p.stress),
        decides: true,
    },
    Reading {
        key: "sigma_c_sustained",
        label: "sigma_c sustained",
        value: |m| m.sigma_c_sustained.map(|p| p.stress),
        decides: false,
    },
    Reading {
        key: "lambda",
        label: "lambda",
        value: |m| m.lambda,
        decides: false,
    },
];

/// One case of an accuracy group, compared with its reference.
#[derive(Debug, Clone)]
pub struct AccuracyRow {
    pub group: String,
    pub knob: String,
    pub setting: String,
    /// The knob's value (None when the group names no numeric knob).
    pub value: Option<f64>,
    pub reference: String,
    pub phi: f64,
    pub tau: f64,
    pub seed: u64,
    pub n: usize,
    pub seating: String,
    /// completed | unstable | interrupted | failed.
    pub status: String,
    pub reason: String,
    /// ok | warned | silent | stopped | other packing | no reference.
    pub guard: String,
    pub steps: Option<u64>,
    pub compression_seconds: Option<f64>,
    /// Per [`READINGS`]: the value and its signed relative error.
    pub values: Vec<Option<f64>>,
    pub errors: Vec<Option<f64>>,
}

/// The setting of a case within its group.
fn setting(c: &CaseEntry, varies_n: bool) -> String {
    match (varies_n, c.id.variant.as_str()) {
        (false, v) => v.to_string(),
        (true, "base") => format!("N{}", c.id.n),
        (true, v) => format!("{v}-N{}", c.id.n),
    }
}

/// The knob value of a case.
fn knob_value(c: &CaseEntry, knob: Option<&str>) -> Option<f64> {
    match knob? {
        "n" => Some(c.id.n as f64),
        p => c.param(p),
    }
}

/// Rows of every accuracy group, in manifest order (missing cases left
/// out: they were not run).
pub fn rows(data: &SweepData) -> Vec<AccuracyRow> {
    let mut out = Vec::new();
    for g in data
        .groups
        .iter()
        .filter(|g| g.report.kind == ReportKind::Accuracy)
    {
        let cases: Vec<&CaseEntry> = data.cases_of(&g.name).collect();
        let first_n = cases.first().map(|c| c.id.n);
        let varies_n = cases.iter().any(|c| Some(c.id.n) != first_n);
        let reference = g
            .report
            .reference
            .clone()
            .or_else(|| cases.first().map(|c| setting(c, varies_n)))
            .unwrap_or_default();
        let knob = g.report.x.as_deref();
        for c in &cases {
            let (status, reason, m) = match &c.status {
                CaseStatus::Missing(_) => continue,
                CaseStatus::Failed(e) => ("failed".to_string(), e.clone(), None),
                CaseStatus::Complete(m) => (
                    m.status.clone(),
                    m.reason.clone().unwrap_or_default(),
                    Some(m),
                ),
            };
            let reference_case = cases.iter().find(|r| {
                setting(r, varies_n) == reference
                    && r.id.phi == c.id.phi
                    && r.id.tau == c.id.tau
                    && r.id.seed == c.id.seed
                    && r.id.seating == c.id.seating
            });
            let reference_m = reference_case.and_then(|r| r.measured());
            let values: Vec<Option<f64>> = READINGS
                .iter()
                .map(|q| m.and_then(|m| (q.value)(m)))
                .collect();
            let errors: Vec<Option<f64>> = READINGS
                .iter()
                .zip(&values)
                .map(|(q, v)| {
                    let r = (q.value)(reference_m?)?;
                    (r != 0.0 && r.is_finite()).then_some((*v)? / r - 1.0)
                })
                .collect();
            let guard = match m {
                None => "stopped",
                Some(m) if m.status == "unstable" => "stopped",
                Some(m) if m.status != "completed" => "interrupted",
                Some(_) if reference_m.is_none() => "no reference",
                Some(m) => {
                    let wrong = READINGS
                        .iter()
                        .zip(&errors)
                        .any(|(q, e)| q.decides && e.is_some_and(|e| e.abs() > WRONG_BOUND));
                    // a deciding reading the reference has and this run lost
                    let lost = reference_m.is_some_and(|r| {
                        READINGS
                            .iter()
                            .zip(&values)
                            .any(|(q, v)| q.decides && v.is_none() && (q.value)(r).is_some())
                    });
                    let wrong = wrong || lost;
                    // another N is another packing: its difference is the
                    // realization and the size, not an error a guard of the
                    // run could see
                    if varies_n && wrong {
                        "other packing"
                    } else {
                        let warned = m.quasi_static == Some(false)
                            || m.warnings.as_ref().is_some_and(|w| !w.is_empty());
                        match (wrong, warned) {
                            (false, _) => "ok",
                            (true, true) => "warned",
                            (true, false) => "silent",
                        }
                    }
                }
            };
            out.push(AccuracyRow {
                group: g.name.clone(),
                knob: knob.unwrap_or("").to_string(),
                setting: setting(c, varies_n),
                value: knob_value(c, knob),
                reference: reference.clone(),
                phi: c.id.phi,
                tau: c.id.tau,
                seed: c.id.seed,
                n: c.id.n,
                seating: c.id.seating.clone(),
                status,
                reason,
                guard: guard.to_string(),
                steps: m.map(|m| m.steps),
                compression_seconds: m.map(|m| m.compression_seconds),
                values,
                errors,
            });
        }
    }
    out
}

/// `accuracy.csv`: one row per case (written atomically).
pub fn write_csv(path: &Path, rows: &[AccuracyRow]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = [
        "group",
        "knob",
        "setting",
        "value",
        "reference",
        "phi",
        "tau",
        "seed",
        "n",
        "seating",
        "status",
        "guard",
        "steps",
        "compression_seconds",
    ]
    .map(String::from)
    .to_vec();
    for q in &READINGS {
        header.push(q.key.to_string());
        header.push(format!("{}_error", q.key));
    }
    header.push("reason".into());
    let fail = |e: csv::Error| Error::Other(format!("{}: {e}", path.display()));
    w.write_record(&header).map_err(fail)?;
    let num = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:e}"));
    for r in rows {
        let mut rec = vec![
            r.group.clone(),
            r.knob.clone(),
            r.setting.clone(),
            num(r.value),
            r.reference.clone(),
            r.phi.to_string(),
            r.tau.to_string(),
            r.seed.to_string(),
            r.n.to_string(),
            r.seating.clone(),
            r.status.clone(),
            r.guard.clone(),
            r.steps.map_or(String::new(), |s| s.to_string()),
            num(r.compression_seconds),
        ];
        for (v, e) in r.values.iter().zip(&r.errors) {
            rec.push(num(*v));
            rec.push(num(*e));
        }
        rec.push(r.reason.replace('\n', " "));
        w.write_record(&rec).map_err(fail)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::Other(format!("{}: {e}", path.display())))?;
    crate::io::write_atomic(path, &bytes)
}

/// A setting of a group, its cases summarised.
struct SettingSummary<'a> {
    group: &'a str,
    setting: &'a str,
    value: Option<f64>,
    reference_value: Option<f64>,
    is_reference: bool,
    cases: usize,
    stopped: usize,
    guards: Vec<&'a str>,
    seconds: Option<f64>,
    steps: Option<f64>,
    /// Mean |error| per reading over the cases that have it.
    mean_abs_error: Vec<Option<f64>>,
}

/// The mean of the finite values (the sweeps' one spread rule).
fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    spread(&v.collect::<Vec<_>>()).map(|s| s.mean)
}

fn summaries(rows: &[AccuracyRow]) -> Vec<SettingSummary<'_>> {
    let mut out = Vec::new();
    for (group, g) in group_by(rows.iter(), |r| r.group.as_str()) {
        let reference_value = g
            .iter()
            .find(|r| r.setting == r.reference)
            .and_then(|r| r.value);
        for (setting, s) in group_by(g.iter().copied(), |r| r.setting.as_str()) {
            let mut guards: Vec<&str> = s.iter().map(|r| r.guard.as_str()).collect();
            guards.sort_unstable();
            guards.dedup();
            out.push(SettingSummary {
                group,
                setting,
                value: s.iter().find_map(|r| r.value),
                reference_value,
                is_reference: s.iter().any(|r| r.setting == r.reference),
                cases: s.len(),
                stopped: s.iter().filter(|r| r.guard == "stopped").count(),
                guards,
                seconds: mean(s.iter().filter_map(|r| r.compression_seconds)),
                steps: mean(s.iter().filter_map(|r| r.steps.map(|x| x as f64))),
                // a stopped run's readings are of a broken trajectory
                mean_abs_error: (0..READINGS.len())
                    .map(|k| {
                        mean(
                            s.iter()
                                .filter(|r| r.guard != "stopped")
                                .filter_map(|r| r.errors[k].map(f64::abs)),
                        )
                    })
                    .collect(),
            });
        }
    }
    out
}

fn pct(e: Option<f64>) -> String {
    e.map_or("-".into(), |e| format!("{:.2} %", 100.0 * e))
}

/// The accuracy section and `accuracy.csv` beside the report (nothing
/// when the sweep has no accuracy group). Returns the CSV path written.
pub fn section(
    doc: &mut Doc,
    data: &SweepData,
    csv_path: &Path,
) -> Result<Option<std::path::PathBuf>> {
    let rows = rows(data);
    if !data
        .groups
        .iter()
        .any(|g| g.report.kind == ReportKind::Accuracy)
    {
        return Ok(None);
    }
    write_csv(csv_path, &rows)?;
    doc.h2("Accuracy against cost (issue 12)");
    doc.para(&format!(
        "Each setting against its group's reference setting at the same state point, seed and seating: \
         mean |relative error| over the cases that have the reading, mean compression wall time and steps. \
         Guard verdicts: ok (E tangent and first failure within {} of the reference), warned (a larger error, \
         and the run warned that its numbers are not the material's: time step, quasi-static, E sign, \
         spanning), silent (a larger error and no such warning: the guards missed it), other packing (a setting of N: \
         a different packing, whose difference no run can see; see the finite-size sweep), \
         stopped (the run stopped itself as unstable, or failed). Every case: `{}`.",
        pct(Some(WRONG_BOUND)),
        csv_path.file_name().map_or("accuracy.csv".into(), |n| n.to_string_lossy().into_owned())
    ));
    let sums = summaries(&rows);
    for (group, s) in group_by(sums.iter(), |s| s.group) {
        doc.h3(&format!("Knob: {group}"));
        let mut head = vec![
            "setting".to_string(),
            "value".into(),
            "cases (stopped)".into(),
            "guards".into(),
            "wall s".into(),
            "steps".into(),
        ];
        head.extend(READINGS.iter().map(|q| format!("|err| {}", q.label)));
        let mut t = Table::new(head);
        for x in &s {
            let mut row = vec![
                if x.is_reference {
                    format!("**{}** (reference)", x.setting)
                } else {
                    x.setting.to_string()
                },
                x.value.map_or("-".into(), sig3),
                format!("{} ({})", x.cases, x.stopped),
                x.guards.join(", "),
                x.seconds.map_or("-".into(), sig3),
                x.steps.map_or("-".into(), |v| format!("{v:.0}")),
            ];
            row.extend(x.mean_abs_error.iter().map(|e| pct(*e)));
            t.row(row);
        }
        doc.table(&t);
    }
    // the cheapest setting as good as each reference, per reading
    let mut t = Table::new([
        "reading",
        "cheapest setting within 1 % (every case of it ok)",
        "wall s",
        "reference wall s",
    ]);
    for (k, q) in READINGS.iter().enumerate() {
        // a setting that gets this reading right by luck while another
        // deciding reading is wrong (a fast platen's first failure) is not
        // one to pick: every case of it must be ok
        let cheapest = sums
            .iter()
            .filter(|s| s.guards == ["ok"] && s.mean_abs_error[k].is_some_and(|e| e <= GOOD_BOUND))
            .filter_map(|s| Some((s, s.seconds?)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((s, secs)) = cheapest {
            let reference_secs = sums
                .iter()
                .find(|r| r.group == s.group && r.is_reference)
                .and_then(|r| r.seconds);
            t.row([
                q.label.to_string(),
                format!("{} = {}", s.group, s.setting),
                sig3(secs),
                reference_secs.map_or("-".into(), sig3),
            ]);
        }
    }
    if !t.is_empty() {
        doc.h3("Cheapest settings");
        doc.table(&t);
    }
    pareto_figure(doc, &sums);
    stability_figure(doc, &sums);
    Ok(Some(csv_path.to_path_buf()))
}

/// The points of `pts` (cost, error) not dominated by another (lower or
/// equal in both, lower in one), sorted by cost.
pub fn pareto_front(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut front: Vec<(f64, f64)> = Vec::new();
    for p in v {
        if front.last().is_none_or(|l| p.1 < l.1) {
            front.push(p);
        }
    }
    front
}

fn pareto_figure(doc: &mut Doc, sums: &[SettingSummary<'_>]) {
    let mut panels = Vec::new();
    for (k, q) in READINGS.iter().enumerate() {
        let pts_of = |s: &SettingSummary<'_>| -> Option<(f64, f64)> {
            Some((s.seconds?, s.mean_abs_error[k]?.max(ERROR_FLOOR)))
        };
        let all: Vec<(f64, f64)> = sums
            .iter()
            .filter(|s| s.stopped < s.cases)
            .filter_map(pts_of)
            .collect();
        if all.is_empty() {
            continue;
        }
        let mut p = Panel::new(
            format!("{}: error vs cost", q.label),
            Axis::log("compression wall time per run (s)"),
            Axis::log(format!("mean |relative error| of {} (-)", q.label)),
        )
        .legend(Legend::UpperRight);
        for (c, (group, s)) in group_by(sums.iter(), |s| s.group).into_iter().enumerate() {
            let mut pts: Vec<(f64, (f64, f64))> = s
                .iter()
                .filter(|s| s.stopped < s.cases)
                .filter_map(|s| Some((s.value.unwrap_or(f64::NAN), pts_of(s)?)))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let line: Vec<(f64, f64)> = pts.iter().map(|p| p.1).collect();
            p = p
                .with(Layer::new("", line.clone(), Mark::Line).color(c))
                .with(Layer::new(group, line, Mark::Markers).color(c));
        }
        p = p.with(Layer::new("Pareto front", pareto_front(&all), Mark::Dashed).color(6));
        panels.push(p);
    }
    if panels.is_empty() {
        doc.skip(
            "Accuracy against cost",
            "no setting has an error and a wall time",
        );
        return;
    }
    let cap = format!(
        "Error against wall time, one curve per knob, the Pareto front across knobs (errors below {ERROR_FLOOR:e} drawn at it)"
    );
    doc.figure("accuracy_pareto", &cap, &Chart::new(cap.clone(), panels));
}

/// Legend, mark, palette index and points of one verdict's layer.
type StabilityLayer = (&'static str, Mark, usize, Vec<(f64, f64)>);

fn stability_figure(doc: &mut Doc, sums: &[SettingSummary<'_>]) {
    let groups = group_by(sums.iter(), |s| s.group);
    let mut layers: Vec<StabilityLayer> = vec![
        ("ok", Mark::Markers, 2, Vec::new()),
        ("warned (wrong, warned)", Mark::Hollow, 3, Vec::new()),
        ("silent (wrong, no warning)", Mark::Markers, 1, Vec::new()),
        ("stopped (unstable or failed)", Mark::Hollow, 6, Vec::new()),
        (
            "other packing (a setting of N)",
            Mark::Hollow,
            4,
            Vec::new(),
        ),
    ];
    let mut legend = Vec::new();
    for (row, (group, s)) in groups.iter().enumerate() {
        legend.push(format!("{} = {group}", row + 1));
        for (k, x) in s.iter().enumerate() {
            let xv = match (x.value, x.reference_value) {
                (Some(v), Some(r)) if v > 0.0 && r > 0.0 => v / r,
                _ => 2f64.powi(k as i32),
            };
            let y = (row + 1) as f64;
            let slot = if x.stopped > 0 {
                3
            } else if x.guards.contains(&"silent") {
                2
            } else if x.guards.contains(&"warned") {
                1
            } else if x.guards.contains(&"other packing") {
                4
            } else {
                0
            };
            layers[slot].3.push((xv, y));
        }
    }
    let mut p = Panel::new(
        "stability map",
        Axis::log("setting / reference setting (-)"),
        Axis::linear("knob (see caption)").range(0.5, groups.len() as f64 + 0.5),
    )
    .legend(Legend::UpperLeft);
    for (label, mark, color, pts) in layers {
        if !pts.is_empty() {
            p = p.with(Layer::new(label, pts, mark).color(color));
        }
    }
    let cap = format!(
        "Stability map: each setting's fate, one row per knob ({})",
        legend.join("; ")
    );
    doc.figure(
        "accuracy_stability",
        &cap,
        &Chart::new("Stability map", vec![p]),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_front_keeps_only_undominated_points() {
        let pts = [
            (1.0, 0.5),
            (2.0, 0.1),
            (3.0, 0.2),
            (4.0, 0.01),
            (0.5, 0.9),
            (2.0, 0.05),
        ];
        let f = pareto_front(&pts);
        assert_eq!(f, vec![(0.5, 0.9), (1.0, 0.5), (2.0, 0.05), (4.0, 0.01)]);
    }
}
