//! Fig. 7: PDFs of the bond stresses over their strengths (tension ratio,
//! and shear ratio in a second panel) at every strain a case recorded
//! (`bond_stress_<strain>.csv`, written when the case's parameters set
//! `compression.bond_stress_strains`).
//!
//! The case shown is the first complete one at the paper's state point
//! (0.3, 0.11), else the first complete case with bond-stress files.

use crate::report::chart::{Axis, Chart, Layer, Mark, Panel};
use crate::report::sweep::doc::Doc;
use crate::report::sweep::load::{CaseEntry, SweepData};
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Deserialize)]
struct BondRow {
    tension_ratio: f64,
    shear_ratio: f64,
}

/// The bond-stress files of a case, (strain, path), by strain.
pub fn bond_stress_files(dir: &Path) -> Vec<(f64, PathBuf)> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut v: Vec<(f64, PathBuf)> = rd
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let strain = name
                .strip_prefix("bond_stress_")?
                .strip_suffix(".csv")?
                .parse::<f64>()
                .ok()?;
            Some((strain, e.path()))
        })
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

/// A histogram as a step line normalized to unit area (a PDF), `bins`
/// equal bins over the values' range.
pub fn pdf_steps(values: &[f64], bins: usize) -> Vec<(f64, f64)> {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() || bins == 0 {
        return Vec::new();
    }
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let width = if hi > lo {
        (hi - lo) / bins as f64
    } else {
        1.0
    };
    let mut counts = vec![0usize; bins];
    for x in &v {
        let k = (((x - lo) / width) as usize).min(bins - 1);
        counts[k] += 1;
    }
    let norm = 1.0 / (v.len() as f64 * width);
    let mut out = vec![(lo, 0.0)];
    for (k, c) in counts.iter().enumerate() {
        let (a, b) = (lo + k as f64 * width, lo + (k + 1) as f64 * width);
        let d = *c as f64 * norm;
        out.push((a, d));
        out.push((b, d));
    }
    out.push((lo + bins as f64 * width, 0.0));
    out
}

fn read_rows(path: &Path) -> Option<Vec<BondRow>> {
    let mut r = csv::Reader::from_path(path).ok()?;
    r.deserialize()
        .collect::<std::result::Result<Vec<_>, _>>()
        .ok()
}

/// Fig. 7 of the sweep.
pub fn figure(doc: &mut Doc, data: &SweepData) {
    let what = "Fig. 7: bond-stress PDFs";
    let with_files: Vec<(&CaseEntry, Vec<(f64, PathBuf)>)> = data
        .cases
        .iter()
        .filter(|c| c.measured().is_some())
        .map(|c| (c, bond_stress_files(&c.dir)))
        .filter(|(_, f)| !f.is_empty())
        .collect();
    let pick = with_files
        .iter()
        .find(|(c, _)| c.id.phi == 0.3 && c.id.tau == 0.11)
        .or_else(|| with_files.first());
    let Some((case, files)) = pick else {
        doc.skip(
            what,
            "no complete case has bond_stress_<strain>.csv files (set compression.bond_stress_strains)",
        );
        return;
    };
    let mut t = Panel::new(
        "tension: sigma_t,max / sigma_t",
        Axis::linear("sigma_t,max / sigma_t (-, tension positive)"),
        Axis::linear("PDF (-)"),
    );
    let mut s = Panel::new(
        "shear: sigma_s,max / sigma_s",
        Axis::linear("sigma_s,max / sigma_s (-)"),
        Axis::linear("PDF (-)"),
    );
    let mut counts = Vec::new();
    for (k, (strain, path)) in files.iter().enumerate() {
        let Some(rows) = read_rows(path) else {
            continue;
        };
        if rows.is_empty() {
            counts.push(format!("eps = {strain}: no intact bond"));
            continue;
        }
        let bins = (rows.len() as f64).sqrt().clamp(10.0, 60.0) as usize;
        let tr: Vec<f64> = rows.iter().map(|r| r.tension_ratio).collect();
        let sr: Vec<f64> = rows.iter().map(|r| r.shear_ratio).collect();
        let label = format!("eps_zz = {strain} ({} bonds)", rows.len());
        t = t.with(Layer::new(label.clone(), pdf_steps(&tr, bins), Mark::Line).color(k));
        s = s.with(Layer::new(label, pdf_steps(&sr, bins), Mark::Line).color(k));
    }
    let cap = format!(
        "{what}, case {} (phi0 = {}, tau = {}, N = {}, seed {})",
        case.id.index, case.id.phi, case.id.tau, case.id.n, case.id.seed
    );
    if !counts.is_empty() {
        doc.para(&counts.join("; "));
    }
    doc.figure(
        "fig07_bond_stress_pdf",
        &cap,
        &Chart::new(cap.clone(), vec![t, s]),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pdf_has_unit_area() {
        let v: Vec<f64> = (0..1000).map(|k| (k as f64 * 0.37).sin()).collect();
        let p = pdf_steps(&v, 20);
        let mut a = 0.0;
        for w in p.windows(2) {
            if w[0].1 == w[1].1 {
                a += (w[1].0 - w[0].0) * w[0].1;
            }
        }
        assert!((a - 1.0).abs() < 1e-12, "{a}");
    }
}
