//! Figs. 5, 6 and 10: stress-strain, z_c-strain and consolidation (1/phi vs
//! sigma_zz) families, one curve per state point (its first complete seed),
//! from the cases' curve.csv.
//!
//! Families as in the paper: at fixed phi0 over tau (Figs. 5, 10a; one
//! figure per phi0 with two or more state points, or one figure of all
//! state points when there is none) and at tau in [0.10, 0.11] over phi0
//! (Figs. 6, 10b).

use crate::report::chart::{Axis, Chart, Layer, Legend, Mark, Panel};
use crate::report::sweep::doc::Doc;
use crate::report::sweep::load::CaseEntry;
use crate::report::sweep::scaling::FitSet;
use crate::report::sweep::stats::group_by;
use serde::Deserialize;
use std::path::Path;

/// The columns of curve.csv the figures use.
#[derive(Debug, Clone, Deserialize)]
pub struct CurvePoint {
    pub strain: f64,
    pub stress: f64,
    pub phi: f64,
    pub z_c: f64,
}

/// Read `dir/curve.csv` (None when absent or unreadable).
pub fn read_curve(dir: &Path) -> Option<Vec<CurvePoint>> {
    let mut r = csv::Reader::from_path(dir.join("curve.csv")).ok()?;
    let rows: std::result::Result<Vec<CurvePoint>, _> = r.deserialize().collect();
    rows.ok().filter(|v| !v.is_empty())
}

/// One curve per state point: the first complete case (manifest order,
/// lowest seed first) that has a curve.
struct Member<'a> {
    case: &'a CaseEntry,
    curve: Vec<CurvePoint>,
}

fn members<'a>(set: &FitSet<'a>) -> Vec<Member<'a>> {
    let complete: Vec<&CaseEntry> = set
        .cases
        .iter()
        .copied()
        .filter(|c| c.measured().is_some())
        .collect();
    group_by(complete, |c| (c.id.phi.to_bits(), c.id.tau.to_bits()))
        .into_iter()
        .filter_map(|(_, mut cs)| {
            cs.sort_by_key(|c| c.id.seed);
            cs.into_iter()
                .find_map(|case| read_curve(&case.dir).map(|curve| Member { case, curve }))
        })
        .collect()
}

/// A labelled family of curves.
type Family<'m, 'a> = (String, Vec<&'m Member<'a>>);

/// The families of Figs. 5/10a (fixed phi0) and 6/10b (tau in [0.10, 0.11]).
fn families<'m, 'a>(ms: &'m [Member<'a>]) -> (Vec<Family<'m, 'a>>, Option<Vec<&'m Member<'a>>>) {
    let by_phi = group_by(ms.iter(), |m| m.case.id.phi.to_bits());
    let mut fixed: Vec<(String, Vec<&Member>)> = by_phi
        .into_iter()
        .filter(|(_, v)| v.len() >= 2)
        .map(|(_, mut v)| {
            v.sort_by(|a, b| a.case.id.tau.total_cmp(&b.case.id.tau));
            (format!("phi0 = {}", v[0].case.id.phi), v)
        })
        .collect();
    if fixed.is_empty() && !ms.is_empty() {
        fixed.push(("all state points".into(), ms.iter().collect()));
    }
    let mut low: Vec<&Member> = ms
        .iter()
        .filter(|m| (0.10 - 1e-9..=0.11 + 1e-9).contains(&m.case.id.tau))
        .collect();
    low.sort_by(|a, b| a.case.id.phi.total_cmp(&b.case.id.phi));
    (fixed, (low.len() >= 2).then_some(low))
}

fn name(m: &Member) -> String {
    format!("phi0 = {}, tau = {}", m.case.id.phi, m.case.id.tau)
}

/// Stress-strain and z_c-strain panels (with z_PY dotted) of a family.
fn stress_strain(title: &str, fam: &[&Member]) -> Chart {
    let mut s = Panel::new(
        "sigma_zz vs eps_zz",
        Axis::linear("axial strain eps_zz (-)"),
        Axis::linear("stress sigma_zz (Pa)"),
    )
    .legend(Legend::UpperLeft);
    let mut z = Panel::new(
        "z_c vs eps_zz (dotted: z_PY of the initial state)",
        Axis::linear("axial strain eps_zz (-)"),
        Axis::linear("cohesive coordination z_c (-)"),
    );
    for (k, m) in fam.iter().enumerate() {
        s = s.with(
            Layer::new(
                name(m),
                m.curve.iter().map(|p| (p.strain, p.stress)).collect(),
                Mark::Line,
            )
            .color(k),
        );
        z = z.with(
            Layer::new(
                name(m),
                m.curve.iter().map(|p| (p.strain, p.z_c)).collect(),
                Mark::Line,
            )
            .color(k),
        );
        if let Some(zpy) = m.case.measured().and_then(|x| x.z_py) {
            let e1 = m.curve.last().map_or(0.0, |p| p.strain);
            z = z.with(Layer::new("", vec![(0.0, zpy), (e1, zpy)], Mark::Dotted).color(k));
        }
    }
    Chart::new(title, vec![s, z])
}

/// 1/phi vs sigma_zz (log axis) of a family.
fn consolidation(title: &str, fam: &[&Member]) -> Chart {
    let mut p = Panel::new(
        "",
        Axis::log("stress sigma_zz (Pa)"),
        Axis::linear("1/phi (-)"),
    );
    for (k, m) in fam.iter().enumerate() {
        p = p.with(
            Layer::new(
                name(m),
                m.curve
                    .iter()
                    .filter(|q| q.stress > 0.0 && q.phi > 0.0)
                    .map(|q| (q.stress, 1.0 / q.phi))
                    .collect(),
                Mark::Line,
            )
            .color(k),
        );
    }
    let mut c = Chart::new(title, vec![p]);
    c.panel_size = (820, 560);
    c
}

/// Figs. 5, 6 and 10 of one set.
pub fn figures(doc: &mut Doc, set: &FitSet) {
    let ms = members(set);
    let slug = set.slug();
    let label = set.label();
    if ms.is_empty() {
        for f in ["Fig. 5", "Fig. 6", "Fig. 10"] {
            doc.skip(
                &format!("{f} ({label})"),
                "no complete case with a curve.csv",
            );
        }
        return;
    }
    let (fixed, low) = families(&ms);
    for (fam_name, fam) in &fixed {
        let cap = format!("Fig. 5: stress and z_c vs strain, {fam_name} ({label})");
        doc.figure(
            &format!("fig05_{slug}_{}", super::super::doc::slug(fam_name)),
            &cap,
            &stress_strain(&cap, fam),
        );
    }
    match &low {
        Some(fam) => {
            let cap = format!("Fig. 6: stress and z_c vs strain, tau in [0.10, 0.11] ({label})");
            doc.figure(&format!("fig06_{slug}"), &cap, &stress_strain(&cap, fam));
        }
        None => doc.skip(
            &format!("Fig. 6 ({label})"),
            "fewer than two state points with tau in [0.10, 0.11]",
        ),
    }
    for (fam_name, fam) in &fixed {
        let cap = format!("Fig. 10a: consolidation 1/phi vs sigma_zz, {fam_name} ({label})");
        doc.figure(
            &format!("fig10a_{slug}_{}", super::super::doc::slug(fam_name)),
            &cap,
            &consolidation(&cap, fam),
        );
    }
    match &low {
        Some(fam) => {
            let cap = format!("Fig. 10b: consolidation, tau in [0.10, 0.11] ({label})");
            doc.figure(&format!("fig10b_{slug}"), &cap, &consolidation(&cap, fam));
        }
        None => doc.skip(
            &format!("Fig. 10b ({label})"),
            "fewer than two state points with tau in [0.10, 0.11]",
        ),
    }
}
