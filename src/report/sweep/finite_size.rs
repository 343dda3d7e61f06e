//! Finite-size groups (Fig. 9): E(N)/E_fit(nu_c0) and
//! sigma_c(N)/sigma_fit(nu_c0) against N, mean ± sd over seeds, one series
//! per seating (and variant, when there are several).

use super::definitions::{E_DEFAULT, SIGMA_DEFAULT};
use super::doc::Doc;
use super::format::{Table, mean_sd};
use super::load::{CaseEntry, SweepData};
use super::stats::{bar, group_by, spread_of};
use crate::report::chart::{Axis, Chart, Layer, Mark, Panel};
use crate::sweep::config::ReportKind;

/// The finite-size section (nothing when the sweep has no such group).
pub fn section(doc: &mut Doc, data: &SweepData) {
    let cases: Vec<&CaseEntry> = data
        .cases
        .iter()
        .filter(|c| c.id.n > 0 && data.kind(&c.id.group) == ReportKind::FiniteSize)
        .collect();
    if cases.is_empty() {
        return;
    }
    doc.h2("Finite size (Fig. 9)");
    doc.para(
        "Each case over the paper's fit at its own nu_c0 (E tangent over 1.92e-3 E_b nu_c0^4.91, \
         sigma_c sustained over 4.1e-3 sigma_t nu_c0^3.04); mean ± sd (complete realizations) per N.",
    );
    let variants = group_by(cases.iter(), |c| c.id.variant.clone()).len();
    let series = group_by(cases.iter().copied(), |c| {
        if variants > 1 {
            format!("{}, {}", c.id.seating, c.id.variant)
        } else {
            c.id.seating.clone()
        }
    });
    let mut t = Table::new([
        "series",
        "N",
        "(phi, tau)",
        "complete / cases",
        "nu_c0",
        "E/E_fit",
        "sigma_c/sigma_fit",
    ]);
    let mut e_panel = Panel::new(
        "E(N) / E_fit(nu_c0)",
        Axis::log("spheres N"),
        Axis::linear("E / E_fit (-)"),
    );
    let mut s_panel = Panel::new(
        "sigma_c(N) / sigma_fit(nu_c0)",
        Axis::log("spheres N"),
        Axis::linear("sigma_c / sigma_fit (-)"),
    );
    let (mut n_lo, mut n_hi) = (f64::INFINITY, 0.0f64);
    for (k, (name, cs)) in series.iter().enumerate() {
        let mut by_n = group_by(cs.iter().copied(), |c| c.id.n);
        by_n.sort_by_key(|(n, _)| *n);
        let (mut e_rows, mut s_rows) = (Vec::new(), Vec::new());
        for (n, v) in &by_n {
            let done = v.iter().filter(|c| c.measured().is_some()).count();
            let points = group_by(v.iter(), |c| format!("({}, {})", c.id.phi, c.id.tau));
            let e = spread_of(v.iter().copied(), |c| {
                E_DEFAULT.over_paper_fit(c.measured()?)
            });
            let s = spread_of(v.iter().copied(), |c| {
                SIGMA_DEFAULT.over_paper_fit(c.measured()?)
            });
            t.row([
                name.clone(),
                n.to_string(),
                points
                    .iter()
                    .map(|p| p.0.clone())
                    .collect::<Vec<_>>()
                    .join(" "),
                format!("{done} / {}", v.len()),
                mean_sd(spread_of(v.iter().copied(), |c| Some(c.measured()?.nu_c0))),
                mean_sd(e),
                mean_sd(s),
            ]);
            let x = *n as f64;
            n_lo = n_lo.min(x);
            n_hi = n_hi.max(x);
            if let Some(e) = e {
                e_rows.push(bar(x, &e));
            }
            if let Some(s) = s {
                s_rows.push(bar(x, &s));
            }
        }
        e_panel = e_panel.with(Layer::mean_sd(format!("{name}: mean ± sd"), &e_rows).color(k));
        s_panel = s_panel.with(Layer::mean_sd(format!("{name}: mean ± sd"), &s_rows).color(k));
    }
    doc.table(&t);
    if n_hi > 0.0 {
        let one = vec![(n_lo, 1.0), (n_hi, 1.0)];
        e_panel = e_panel.with(Layer::new("paper's fit", one.clone(), Mark::Dashed).color(6));
        s_panel = s_panel.with(Layer::new("paper's fit", one, Mark::Dashed).color(6));
    }
    let cap = "Fig. 9: finite size, E and sigma_c over the paper's fits vs N";
    doc.figure(
        "fig09_finite_size",
        cap,
        &Chart::new(cap, vec![e_panel, s_panel]),
    );
}
