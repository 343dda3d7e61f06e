//! Sensitivity groups (Figs. 11-12): E and sigma_c against the parameter a
//! group varies, one panel pair per group, mean ± sd over seeds; and the
//! r_b/r check of Fig. 13: the scaling exponents of the scaling fit sets
//! that differ in `bond.radius_ratio`.
//!
//! The abscissa of a group is `[group.report] x`, a dotted parameter path
//! read from each case's full parameters (defaults included); without it
//! the variants are numbered in file order.

use super::definitions::{E_DEFAULT, Quantity, SIGMA_DEFAULT};
use super::doc::{Doc, slug};
use super::format::{Table, mean_sd, sig3};
use super::load::{CaseEntry, SweepData};
use super::scaling::{FitSet, SetResult};
use super::stats::{bar, group_by, spread_of, state_point};
use crate::report::chart::{Axis, Chart, Layer, Legend, Mark, Panel};
use crate::sweep::config::ReportKind;

/// The sensitivity section (nothing when the sweep has no such group).
pub fn section(doc: &mut Doc, data: &SweepData) {
    let groups: Vec<_> = data
        .groups
        .iter()
        .filter(|g| g.report.kind == ReportKind::Sensitivity)
        .collect();
    if groups.is_empty() {
        return;
    }
    doc.h2("Sensitivity to the contact-law parameters (Figs. 11-12)");
    doc.para("Default readings (E tangent, sigma_c sustained); mean ± sd (complete realizations) per variant.");
    for g in groups {
        let cases: Vec<&CaseEntry> = data.cases_of(&g.name).filter(|c| c.id.n > 0).collect();
        doc.h3(&format!("Group {}", g.name));
        if cases.is_empty() {
            doc.skip(
                &format!("Sensitivity panel {}", g.name),
                "no case of the group is known",
            );
            continue;
        }
        let variants = group_by(cases.iter().copied(), |c| c.id.variant.clone());
        let path = g.report.x.as_deref();
        let xs: Vec<Option<f64>> = variants
            .iter()
            .map(|(_, v)| path.and_then(|p| v.iter().find_map(|c| c.param(p))))
            .collect();
        let by_param = path.is_some() && xs.iter().all(Option::is_some);
        let x_label = if by_param {
            g.report
                .x_label
                .clone()
                .or_else(|| path.map(String::from))
                .unwrap_or_default()
        } else {
            if let Some(p) = path {
                doc.para(&format!(
                    "`{p}` is not a numeric parameter of every variant: variants numbered in file order."
                ));
            }
            "variant (file order)".to_string()
        };
        let mut t = Table::new([
            "variant",
            x_label.as_str(),
            "complete / cases",
            "nu_c0",
            "E (Pa)",
            "sigma_c (Pa)",
        ]);
        let (mut e_rows, mut s_rows) = (Vec::new(), Vec::new());
        for (k, ((label, v), x)) in variants.iter().zip(&xs).enumerate() {
            let x = if by_param {
                x.unwrap_or(f64::NAN)
            } else {
                (k + 1) as f64
            };
            let done = v.iter().filter(|c| c.measured().is_some()).count();
            let e = spread_of(v.iter().copied(), |c| (E_DEFAULT.value)(c.measured()?));
            let s = spread_of(v.iter().copied(), |c| (SIGMA_DEFAULT.value)(c.measured()?));
            t.row([
                label.clone(),
                sig3(x),
                format!("{done} / {}", v.len()),
                mean_sd(spread_of(v.iter().copied(), |c| Some(c.measured()?.nu_c0))),
                mean_sd(e),
                mean_sd(s),
            ]);
            if let Some(e) = e {
                e_rows.push(bar(x, &e));
            }
            if let Some(s) = s {
                s_rows.push(bar(x, &s));
            }
        }
        doc.table(&t);
        let order = |r: &mut Vec<(f64, f64, f64)>| r.sort_by(|a, b| a.0.total_cmp(&b.0));
        order(&mut e_rows);
        order(&mut s_rows);
        // from zero: a proportionality (E ~ E_b, sigma_c ~ sigma_t) shows as such
        let from_zero = |label: &str, rows: &[(f64, f64, f64)]| {
            let top = rows.iter().map(|r| r.1 + r.2).fold(0.0f64, f64::max);
            let a = Axis::linear(label);
            if top > 0.0 {
                a.range(0.0, 1.1 * top)
            } else {
                a
            }
        };
        let e = Panel::new(
            format!("E vs {x_label}"),
            Axis::linear(x_label.clone()),
            from_zero("E (Pa)", &e_rows),
        )
        .legend(Legend::LowerRight)
        .with(Layer::mean_sd("mean ± sd over seeds", &e_rows).color(0));
        let s = Panel::new(
            format!("sigma_c vs {x_label}"),
            Axis::linear(x_label.clone()),
            from_zero("sigma_c (Pa)", &s_rows),
        )
        .legend(Legend::LowerRight)
        .with(Layer::mean_sd("mean ± sd over seeds", &s_rows).color(1));
        let cap = format!("Figs. 11-12: E and sigma_c vs {x_label} (group {})", g.name);
        doc.figure(
            &format!("fig11_12_{}", slug(&g.name)),
            &cap,
            &Chart::new(cap.clone(), vec![e, s]),
        );
    }
}

/// Fig. 13: the scaling laws per r_b/r, when the scaling fit sets differ
/// in it.
pub fn bond_radius_check(doc: &mut Doc, sets: &[FitSet], results: &[SetResult]) {
    let mut with_rb: Vec<(f64, &FitSet, &SetResult)> = sets
        .iter()
        .zip(results)
        .filter_map(|(s, r)| r.bond_radius_ratio.map(|rb| (rb, s, r)))
        .collect();
    let distinct = group_by(with_rb.iter(), |x| x.0.to_bits()).len();
    if distinct < 2 {
        return;
    }
    with_rb.sort_by(|a, b| a.0.total_cmp(&b.0));
    doc.h2("Scaling exponents against the bond radius r_b/r (Fig. 13)");
    let mut t = Table::new([
        "r_b/r",
        "fit set",
        "state points",
        "a (E/E_b)",
        &super::scaling::boot_or_ols("mu"),
        "R^2 (E)",
        "b (sigma_c/sigma_t)",
        &super::scaling::boot_or_ols("alpha"),
        "R^2 (sigma_c)",
    ]);
    for (rb, _, r) in &with_rb {
        let cell = |q: Quantity, name: &str| -> [String; 3] {
            match r.find(q, name, false).and_then(|f| f.fit.as_ref()) {
                Some(f) => [
                    sig3(f.prefactor),
                    super::scaling::with_interval(f.exponent, f.exponent_boot, f.exponent_ols),
                    sig3(f.r2),
                ],
                None => ["-".into(), "no fit".into(), "-".into()],
            }
        };
        let e = cell(Quantity::Modulus, E_DEFAULT.name);
        let s = cell(Quantity::Strength, SIGMA_DEFAULT.name);
        t.row(
            [sig3(*rb), r.set.clone(), r.state_points.to_string()]
                .into_iter()
                .chain(e)
                .chain(s),
        );
    }
    doc.table(&t);
    let mut panels = Vec::new();
    for (q, reading) in [
        (Quantity::Modulus, &E_DEFAULT),
        (Quantity::Strength, &SIGMA_DEFAULT),
    ] {
        let mut p = Panel::new(
            format!(
                "{} vs nu_c0 per r_b/r (state-point mean ± sd)",
                q.normalized()
            ),
            Axis::log("nu_c0 = z_c0 phi0 (-)"),
            Axis::log(format!("{} (-)", q.normalized())),
        )
        .legend(Legend::UpperLeft);
        for (k, (rb, set, res)) in with_rb.iter().enumerate() {
            let done = set.complete();
            let mut rows = Vec::new();
            for (_, v) in group_by(done.iter(), |(c, _)| state_point(c)) {
                let nu = spread_of(v.iter().map(|(c, _)| *c), |c| Some(c.measured()?.nu_c0));
                let y = spread_of(v.iter().map(|(c, _)| *c), |c| {
                    reading.normalized(c.measured()?)
                });
                if let (Some(nu), Some(y)) = (nu, y) {
                    rows.push(bar(nu.mean, &y));
                }
            }
            rows.sort_by(|a, b| a.0.total_cmp(&b.0));
            p = p.with(Layer::mean_sd(format!("r_b/r = {}", sig3(*rb)), &rows).color(k));
            if let (Some(f), Some(lo), Some(hi)) = (
                res.find(q, reading.name, false)
                    .and_then(|f| f.fit.as_ref()),
                rows.first(),
                rows.last(),
            ) {
                let line = (0..=20)
                    .map(|i| {
                        let x = lo.0 * (hi.0 / lo.0).powf(i as f64 / 20.0);
                        (x, f.eval(x))
                    })
                    .collect();
                p = p.with(
                    Layer::new(
                        format!("fit, exponent {}", sig3(f.exponent)),
                        line,
                        Mark::Line,
                    )
                    .color(k),
                );
            }
        }
        panels.push(p);
    }
    let cap = "Fig. 13: scaling laws per bond radius r_b/r";
    doc.figure("fig13_bond_radius", cap, &Chart::new(cap, panels));
}
