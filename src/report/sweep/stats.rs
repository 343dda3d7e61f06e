//! Small statistics and groupings the sections share: state points,
//! grouping in first-seen order, mean +- sd, correlation.

use super::load::CaseEntry;
use crate::analysis::scaling::{Spread, spread};

/// The state point of a case, as a label ("(0.3, 0.13)").
pub fn state_point(c: &CaseEntry) -> String {
    format!("({}, {})", c.id.phi, c.id.tau)
}

/// Items grouped by key, groups in first-seen order.
pub fn group_by<K: PartialEq + Clone, T: Clone>(
    items: impl IntoIterator<Item = T>,
    key: impl Fn(&T) -> K,
) -> Vec<(K, Vec<T>)> {
    let mut out: Vec<(K, Vec<T>)> = Vec::new();
    for it in items {
        let k = key(&it);
        match out.iter_mut().find(|(g, _)| *g == k) {
            Some((_, v)) => v.push(it),
            None => out.push((k, vec![it])),
        }
    }
    out
}

/// [`spread`] of the values a function gives for the cases (missing ones
/// skipped).
pub fn spread_of<'a>(
    cases: impl IntoIterator<Item = &'a CaseEntry>,
    f: impl Fn(&CaseEntry) -> Option<f64>,
) -> Option<Spread> {
    let v: Vec<f64> = cases.into_iter().filter_map(&f).collect();
    spread(&v)
}

/// (x, mean, sd) for error-bar layers; sd 0 for a single value.
pub fn bar(x: f64, s: &Spread) -> (f64, f64, f64) {
    (x, s.mean, if s.sd.is_finite() { s.sd } else { 0.0 })
}

/// Pearson correlation of paired finite values (None below 3 pairs or
/// without variance).
pub fn pearson(pairs: &[(f64, f64)]) -> Option<f64> {
    let p: Vec<(f64, f64)> = pairs
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    if p.len() < 3 {
        return None;
    }
    let n = p.len() as f64;
    let (mx, my) = (
        p.iter().map(|q| q.0).sum::<f64>() / n,
        p.iter().map(|q| q.1).sum::<f64>() / n,
    );
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in &p {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn correlation_of_a_line_and_of_noise() {
        let line: Vec<(f64, f64)> = (0..5).map(|k| (k as f64, 2.0 - 0.5 * k as f64)).collect();
        assert!((pearson(&line).unwrap() + 1.0).abs() < 1e-12);
        assert!(pearson(&line[..2]).is_none());
        assert!(pearson(&[(1.0, 1.0), (2.0, 1.0), (3.0, 1.0)]).is_none());
    }

    #[test]
    fn groups_keep_first_seen_order() {
        let g = group_by([3, 1, 3, 2, 1], |v| *v);
        let keys: Vec<i32> = g.iter().map(|(k, _)| *k).collect();
        assert_eq!(keys, vec![3, 1, 2]);
        assert_eq!(g[0].1, vec![3, 3]);
    }
}
