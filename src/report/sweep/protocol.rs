//! Protocol groups: E, sigma_c, z_c0 and nu_c0 against the sampler's
//! passes, mean ± sd over seeds (does the result depend on how long the
//! SHS sampler ran?).

use super::definitions::{E_DEFAULT, SIGMA_DEFAULT};
use super::doc::Doc;
use super::format::{Table, mean_sd};
use super::load::{CaseEntry, SweepData};
use super::stats::{bar, group_by, spread_of};
use crate::report::chart::{Axis, Chart, Layer, Panel};
use crate::sweep::config::ReportKind;

type Value = fn(&CaseEntry) -> Option<f64>;

/// The protocol section (nothing when the sweep has no such group).
pub fn section(doc: &mut Doc, data: &SweepData) {
    let cases: Vec<&CaseEntry> = data
        .cases
        .iter()
        .filter(|c| c.id.n > 0 && data.kind(&c.id.group) == ReportKind::Protocol)
        .collect();
    if cases.is_empty() {
        return;
    }
    doc.h2("Sampler protocol: readings against passes");
    doc.para("Default readings (E tangent, sigma_c sustained); mean ± sd (complete realizations) per number of passes.");
    let series = group_by(cases.iter().copied(), |c| {
        format!(
            "({}, {}), N = {}, {}, {}",
            c.id.phi, c.id.tau, c.id.n, c.id.seating, c.id.variant
        )
    });
    let quantities: [(&str, &str, Value); 4] = [
        ("E (Pa)", "E", |c| (E_DEFAULT.value)(c.measured()?)),
        ("sigma_c (Pa)", "sigma_c", |c| {
            (SIGMA_DEFAULT.value)(c.measured()?)
        }),
        ("z_c0 (-)", "z_c0", |c| Some(c.measured()?.z_c0)),
        ("nu_c0 (-)", "nu_c0", |c| Some(c.measured()?.nu_c0)),
    ];
    let mut t = Table::new([
        "series",
        "passes",
        "complete / cases",
        "E (Pa)",
        "sigma_c (Pa)",
        "z_c0",
        "nu_c0",
    ]);
    let mut panels: Vec<Panel> = quantities
        .iter()
        .map(|(label, name, _)| {
            Panel::new(
                format!("{name} vs sampler passes"),
                Axis::log("sampler passes"),
                Axis::linear(*label),
            )
        })
        .collect();
    for (k, (name, cs)) in series.iter().enumerate() {
        let mut by_p = group_by(cs.iter().copied(), |c| c.id.passes);
        by_p.sort_by_key(|(p, _)| *p);
        let mut rows: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new(); quantities.len()];
        for (passes, v) in &by_p {
            let spreads: Vec<_> = quantities
                .iter()
                .map(|(_, _, f)| spread_of(v.iter().copied(), f))
                .collect();
            let done = v.iter().filter(|c| c.measured().is_some()).count();
            t.row(
                [
                    name.clone(),
                    passes.to_string(),
                    format!("{done} / {}", v.len()),
                ]
                .into_iter()
                .chain(spreads.iter().map(|s| mean_sd(*s))),
            );
            for (q, s) in spreads.iter().enumerate() {
                if let Some(s) = s {
                    rows[q].push(bar(*passes as f64, s));
                }
            }
        }
        for (p, r) in panels.iter_mut().zip(&rows) {
            p.layers
                .push(Layer::mean_sd(format!("{name}: mean ± sd"), r).color(k));
        }
    }
    doc.table(&t);
    let cap = "Protocol: E, sigma_c, z_c0 and nu_c0 vs sampler passes";
    let mut c = Chart::new(cap, panels);
    c.columns = 2;
    doc.figure("fig_protocol_passes", cap, &c);
}
