//! Case by case against another sweep (`shsdem report DIR --against
//! OTHER`): the same cases (group, variant, state point, N, seating, seed)
//! run under another protocol or build, and how far every reading moved.
//!
//! A sweep's laws can agree with another's within their intervals while
//! single cases differ by much more (a bond near its threshold breaks in
//! one run and not in the other); this section says how much, per group
//! and reading: the median, the 90th percentile (nearest rank) and the
//! largest |relative difference|, with the case of the largest.

use super::accuracy::READINGS;
use super::doc::Doc;
use super::format::{Table, sig3};
use super::load::{CaseEntry, SweepData};
use crate::analysis::scaling::quantile;
use std::collections::HashMap;

/// What identifies "the same case" in two sweeps (not the hash: the
/// protocols differ on purpose).
fn key(c: &CaseEntry) -> String {
    let i = &c.id;
    format!(
        "{}|{}|{}|{}|{}|{}|{}",
        i.group, i.variant, i.phi, i.tau, i.n, i.seating, i.seed
    )
}

/// The |relative differences| of one reading in one group.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    pub group: String,
    pub reading: &'static str,
    /// Pairs where both cases have the reading.
    pub pairs: usize,
    pub median: f64,
    pub p90: f64,
    pub max: f64,
    /// The label of the case with the largest difference.
    pub worst: String,
}

/// Nearest-rank percentile `q` (0..1] of sorted values.
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let k = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
}

/// The median of sorted values (the interpolated quantile the scaling
/// fits use).
fn median(sorted: &[f64]) -> f64 {
    quantile(sorted, 0.5)
}

/// Every group's readings of `data` against the matching complete cases
/// of `other`; also the number of complete cases of `data` without a
/// complete twin in `other`.
pub fn compare(data: &SweepData, other: &SweepData) -> (Vec<Difference>, usize) {
    let theirs: HashMap<String, &CaseEntry> = other
        .cases
        .iter()
        .filter(|c| c.measured().is_some())
        .map(|c| (key(c), c))
        .collect();
    let mut unmatched = 0;
    let mut out = Vec::new();
    for g in &data.groups {
        let pairs: Vec<(&CaseEntry, &CaseEntry)> = data
            .cases_of(&g.name)
            .filter(|c| c.measured().is_some())
            .filter_map(|c| match theirs.get(&key(c)) {
                Some(o) => Some((c, *o)),
                None => {
                    unmatched += 1;
                    None
                }
            })
            .collect();
        for r in &READINGS {
            let mut d: Vec<(f64, String)> = pairs
                .iter()
                .filter_map(|(a, b)| {
                    let x = (r.value)(a.measured()?)?;
                    let y = (r.value)(b.measured()?)?;
                    (y != 0.0 && x.is_finite() && y.is_finite())
                        .then(|| ((x / y - 1.0).abs(), a.id.label()))
                })
                .collect();
            if d.is_empty() {
                continue;
            }
            d.sort_by(|a, b| a.0.total_cmp(&b.0));
            let v: Vec<f64> = d.iter().map(|x| x.0).collect();
            out.push(Difference {
                group: g.name.clone(),
                reading: r.label,
                pairs: v.len(),
                median: median(&v),
                p90: percentile(&v, 0.9),
                max: v[v.len() - 1],
                worst: d[d.len() - 1].1.clone(),
            });
        }
    }
    (out, unmatched)
}

/// The report section.
pub fn section(doc: &mut Doc, data: &SweepData, other: &SweepData) {
    let (rows, unmatched) = compare(data, other);
    doc.h2(&format!("Case by case against {}", other.root.display()));
    doc.para(&format!(
        "Every complete case against the complete case of the other sweep \
         with the same group, variant, state point, N, seating and seed \
         (sweep `{}`, file `{}`): |relative difference| of each reading, \
         median, 90th percentile (nearest rank) and largest, with the case \
         of the largest. {} complete cases here have no complete twin there (cases of groups the other sweep does not have, or not complete there).",
        other.manifest.name, other.manifest.config_path, unmatched
    ));
    if rows.is_empty() {
        doc.para("No case matched.");
        return;
    }
    let pct = |x: f64| format!("{} %", sig3(100.0 * x));
    let mut t = Table::new([
        "group",
        "reading",
        "pairs",
        "median",
        "90th percentile",
        "largest",
        "case of the largest",
    ]);
    for r in &rows {
        t.row([
            r.group.clone(),
            r.reading.to_string(),
            r.pairs.to_string(),
            pct(r.median),
            pct(r.p90),
            pct(r.max),
            r.worst.clone(),
        ]);
    }
    doc.table(&t);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentile_and_median() {
        let v: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.9), 9.0);
        assert_eq!(percentile(&v, 1.0), 10.0);
        assert_eq!(percentile(&v[..1], 0.9), 1.0);
        assert_eq!(median(&v), 5.5);
        assert_eq!(median(&v[..3]), 2.0);
    }
}
