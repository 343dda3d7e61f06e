//! Power laws across state points with their uncertainty: the paper's
//! Eqs. 6-7, E/E_b = a nu_c^mu and sigma_c/sigma_t = b nu_c^alpha, fitted
//! on realizations grouped by state point.
//!
//! Two 95 % intervals are given for the prefactor and the exponent:
//! - ordinary least squares of ln y on ln x with Student-t quantiles (each
//!   realization an independent point; too narrow when realizations of one
//!   state point share a deviation);
//! - a cluster bootstrap: whole state points are resampled with replacement,
//!   each with all its realizations, and the fit repeated; the interval is
//!   the percentile range of the refitted values. This is the interval to
//!   quote: it keeps the realization spread and the scatter between state
//!   points, and assumes only that state points are exchangeable. Not with
//!   fewer than [`MIN_CLUSTERS`] state points: there it undercovers (0.63-0.70
//!   at 3 points on synthetic data), and OLS is quoted with the reason.

use super::fit::linear_fit;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// One realization: its state point (the resampling unit), x and y.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScalingPoint {
    /// State point label (realizations of one point share it).
    pub group: String,
    /// Abscissa, e.g. nu_c0 (> 0).
    pub x: f64,
    /// Ordinate, e.g. E / E_b (> 0).
    pub y: f64,
}

/// A closed interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
}

impl Interval {
    /// lo <= v <= hi.
    pub fn contains(&self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }
}

/// How the intervals are made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScalingOptions {
    /// Confidence level of the intervals.
    pub level: f64,
    /// Bootstrap replicates.
    pub replicates: usize,
    /// Seed of the bootstrap's resampling.
    pub seed: u64,
    /// Fewest state points whose cluster bootstrap is quoted (below it,
    /// OLS; never below 3). See [`MIN_CLUSTERS`].
    pub min_clusters: usize,
}

/// The default fewest state points for a cluster bootstrap. Its 95 %
/// percentile interval's coverage of the true exponent on synthetic data
/// (the test `coverage_by_cluster_count`, 400 data sets per count) is
/// 0.63-0.70 at 3 points, where it can be 7x narrower than OLS, and
/// 0.86-0.94 from 4 to 13 points (0.89-0.93 at 5, 0.88-0.92 at 13),
/// measured in four noise regimes (shared or per-realization deviation
/// dominant, 1-3 realizations per point).
/// Coverage alone would allow 4; 5 keeps one point of margin (at 4 a
/// resample is one of only 35 multisets, 1 in 64 degenerate).
pub const MIN_CLUSTERS: usize = 5;

/// Why a bootstrap is not quoted below [`MIN_CLUSTERS`], as printed.
const FEW_CLUSTERS: &str = "a cluster bootstrap over so few points undercovers \
     (on synthetic data its 95 % interval held the true exponent in 0.63-0.70 of cases at 3 points, \
     where it can be 7x narrower than OLS; 0.86-0.94 from 4 to 13)";

impl Default for ScalingOptions {
    fn default() -> Self {
        Self {
            level: 0.95,
            replicates: 4000,
            seed: 1,
            min_clusters: MIN_CLUSTERS,
        }
    }
}

/// y = prefactor x^exponent fitted with intervals.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScalingFit {
    pub prefactor: f64,
    pub exponent: f64,
    /// R^2 of ln y on ln x.
    pub r2: f64,
    /// Realizations fitted.
    pub points: usize,
    /// State points among them.
    pub groups: usize,
    /// Standard error of the exponent (OLS).
    pub exponent_se: f64,
    /// Standard error of ln(prefactor) (OLS).
    pub ln_prefactor_se: f64,
    /// OLS intervals (t quantile with points - 2 degrees of freedom).
    pub exponent_ols: Interval,
    pub prefactor_ols: Interval,
    /// Cluster-bootstrap percentile intervals (None with fewer than
    /// `options.min_clusters` state points: see `bootstrap_withheld`).
    pub exponent_boot: Option<Interval>,
    pub prefactor_boot: Option<Interval>,
    /// Bootstrap replicates used.
    pub replicates: usize,
    /// Resamples redrawn because all their points shared one abscissa (no
    /// slope; not among `replicates`).
    pub degenerate: usize,
    /// Why there is no bootstrap interval (too few state points), as the
    /// report prints it.
    pub bootstrap_withheld: Option<String>,
    /// The options used.
    pub options: ScalingOptions,
}

impl ScalingFit {
    /// prefactor x^exponent.
    pub fn eval(&self, x: f64) -> f64 {
        self.prefactor * x.powf(self.exponent)
    }
}

/// Why a scaling fit is not possible.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScalingError {
    #[error("scaling fit: {0} points, at least 3 needed")]
    TooFew(usize),
    #[error(
        "scaling fit: point {index} (group {group}) has x = {x}, y = {y}; both must be finite and > 0"
    )]
    NotPositive {
        index: usize,
        group: String,
        x: f64,
        y: f64,
    },
    #[error("scaling fit: all points share one abscissa; no exponent")]
    Degenerate,
    #[error("scaling fit: level {0} outside (0, 1) or no replicates")]
    Options(f64),
}

/// OLS of ln y on ln x: (slope, intercept, r2, se_slope, se_intercept).
fn log_ols(lx: &[f64], ly: &[f64]) -> Option<(f64, f64, f64, f64, f64)> {
    let line = linear_fit(lx, ly)?;
    let n = lx.len() as f64;
    let mx = lx.iter().sum::<f64>() / n;
    let sxx: f64 = lx.iter().map(|v| (v - mx) * (v - mx)).sum();
    let ss_res: f64 = lx
        .iter()
        .zip(ly)
        .map(|(x, y)| {
            let r = y - line.eval(*x);
            r * r
        })
        .sum();
    let s2 = if lx.len() > 2 {
        ss_res / (n - 2.0)
    } else {
        f64::NAN
    };
    let se_slope = (s2 / sxx).sqrt();
    let se_int = (s2 * (1.0 / n + mx * mx / sxx)).sqrt();
    Some((line.slope, line.intercept, line.r2, se_slope, se_int))
}

/// Linear-interpolated quantile `q` of sorted `v`.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    let h = q * (v.len() - 1) as f64;
    let k = h.floor() as usize;
    let f = h - k as f64;
    if k + 1 < v.len() {
        v[k] + f * (v[k + 1] - v[k])
    } else {
        v[k]
    }
}

/// Fit y = a x^mu on `points` with the intervals described in the module
/// docs. Deterministic for a given `opts.seed`.
pub fn scaling_fit(
    points: &[ScalingPoint],
    opts: &ScalingOptions,
) -> Result<ScalingFit, ScalingError> {
    if !(opts.level > 0.0 && opts.level < 1.0) || opts.replicates == 0 {
        return Err(ScalingError::Options(opts.level));
    }
    if points.len() < 3 {
        return Err(ScalingError::TooFew(points.len()));
    }
    for (index, p) in points.iter().enumerate() {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !ok(p.x) || !ok(p.y) {
            return Err(ScalingError::NotPositive {
                index,
                group: p.group.clone(),
                x: p.x,
                y: p.y,
            });
        }
    }
    let lx: Vec<f64> = points.iter().map(|p| p.x.ln()).collect();
    let ly: Vec<f64> = points.iter().map(|p| p.y.ln()).collect();
    let (slope, intercept, r2, se_s, se_i) = log_ols(&lx, &ly).ok_or(ScalingError::Degenerate)?;
    let dof = (points.len() - 2) as f64;
    let t = StudentsT::new(0.0, 1.0, dof)
        .map(|d| d.inverse_cdf(0.5 + 0.5 * opts.level))
        .unwrap_or(f64::NAN);
    let exponent_ols = Interval {
        lo: slope - t * se_s,
        hi: slope + t * se_s,
    };
    let prefactor_ols = Interval {
        lo: (intercept - t * se_i).exp(),
        hi: (intercept + t * se_i).exp(),
    };
    // groups in first-seen order, each with its point indices
    let mut names: Vec<&str> = Vec::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    for (k, p) in points.iter().enumerate() {
        match names.iter().position(|g| *g == p.group) {
            Some(g) => members[g].push(k),
            None => {
                names.push(&p.group);
                members.push(vec![k]);
            }
        }
    }
    let ng = members.len();
    let (mut boot, mut bootstrap_withheld) = (None, None);
    if ng < opts.min_clusters.max(3) {
        bootstrap_withheld = Some(format!(
            "{ng} state points, fewer than {}: OLS quoted; {FEW_CLUSTERS}",
            opts.min_clusters.max(3)
        ));
    } else {
        boot = cluster_bootstrap(&lx, &ly, &members, opts);
    }
    Ok(ScalingFit {
        prefactor: intercept.exp(),
        exponent: slope,
        r2,
        points: points.len(),
        groups: ng,
        exponent_se: se_s,
        ln_prefactor_se: se_i,
        exponent_ols,
        prefactor_ols,
        exponent_boot: boot.map(|b| b.exponent),
        prefactor_boot: boot.map(|b| b.prefactor),
        replicates: boot.map_or(0, |b| b.replicates),
        degenerate: boot.map_or(0, |b| b.degenerate),
        bootstrap_withheld,
        options: opts.clone(),
    })
}

/// A cluster bootstrap's percentile intervals and its counts.
#[derive(Debug, Clone, Copy)]
struct Bootstrap {
    exponent: Interval,
    prefactor: Interval,
    replicates: usize,
    degenerate: usize,
}

/// Resample whole clusters (`members`: point indices per state point) with
/// replacement and refit ln y on ln x. A resample whose points share one
/// abscissa (all clusters drawn the same state point, 1 in ng^(ng-1)) has
/// no slope: it is redrawn and counted in `degenerate`, not kept as a
/// round-off slope. None when no resample had a slope.
fn cluster_bootstrap(
    lx: &[f64],
    ly: &[f64],
    members: &[Vec<usize>],
    opts: &ScalingOptions,
) -> Option<Bootstrap> {
    let ng = members.len();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
    let (mut slopes, mut pref) = (Vec::new(), Vec::new());
    let (mut bx, mut by) = (Vec::new(), Vec::new());
    let (mut tries, mut degenerate) = (0usize, 0usize);
    while slopes.len() < opts.replicates && tries < 20 * opts.replicates {
        tries += 1;
        bx.clear();
        by.clear();
        for _ in 0..ng {
            for &k in &members[rng.random_range(0..ng)] {
                bx.push(lx[k]);
                by.push(ly[k]);
            }
        }
        match linear_fit(&bx, &by) {
            Some(l) => {
                slopes.push(l.slope);
                pref.push(l.intercept.exp());
            }
            None => degenerate += 1,
        }
    }
    if slopes.is_empty() {
        return None;
    }
    slopes.sort_by(f64::total_cmp);
    pref.sort_by(f64::total_cmp);
    let a = 0.5 * (1.0 - opts.level);
    Some(Bootstrap {
        exponent: Interval {
            lo: quantile(&slopes, a),
            hi: quantile(&slopes, 1.0 - a),
        },
        prefactor: Interval {
            lo: quantile(&pref, a),
            hi: quantile(&pref, 1.0 - a),
        },
        replicates: slopes.len(),
        degenerate,
    })
}

/// Mean, sample standard deviation and count of finite values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub mean: f64,
    /// Sample standard deviation (n - 1); NaN for a single value.
    pub sd: f64,
    pub n: usize,
    pub min: f64,
    pub max: f64,
}

/// [`Spread`] of the finite values of `v` (None when there are none).
pub fn spread(v: &[f64]) -> Option<Spread> {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.is_empty() {
        return None;
    }
    let n = f.len() as f64;
    let mean = f.iter().sum::<f64>() / n;
    let sd = if f.len() > 1 {
        (f.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        f64::NAN
    };
    Some(Spread {
        mean,
        sd,
        n: f.len(),
        min: f.iter().copied().fold(f64::INFINITY, f64::min),
        max: f.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Synthetic realizations: `groups` state points with x log-spaced in
    /// [0.5, 1.6], each with a shared deviation (sd `between`) and `seeds`
    /// realizations (sd `within`) of ln y around ln(a x^mu).
    fn synthetic(
        a: f64,
        mu: f64,
        groups: usize,
        seeds: usize,
        between: f64,
        within: f64,
        seed: u64,
    ) -> Vec<ScalingPoint> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        // standard normal by Box-Muller
        let mut normal = move || {
            let u: f64 = 1.0 - rng.random::<f64>();
            let v: f64 = rng.random::<f64>();
            (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
        };
        let mut v = Vec::new();
        for g in 0..groups {
            let x = 0.5 * (1.6f64 / 0.5).powf(g as f64 / (groups - 1) as f64);
            let shared = between * normal();
            for _ in 0..seeds {
                let ly = a.ln() + mu * x.ln() + shared + within * normal();
                v.push(ScalingPoint {
                    group: format!("g{g}"),
                    x,
                    y: ly.exp(),
                });
            }
        }
        v
    }

    #[test]
    fn exact_power_law_recovered() {
        let p = synthetic(1.92e-3, 4.91, 8, 3, 0.0, 0.0, 1);
        let f = scaling_fit(&p, &ScalingOptions::default()).unwrap();
        assert!((f.exponent - 4.91).abs() < 1e-10, "{}", f.exponent);
        assert!((f.prefactor / 1.92e-3 - 1.0).abs() < 1e-10);
        assert!((f.r2 - 1.0).abs() < 1e-12);
        assert_eq!((f.points, f.groups), (24, 8));
        let b = f.exponent_boot.unwrap();
        assert!(b.hi - b.lo < 1e-9, "no noise, no width: {b:?}");
    }

    #[test]
    fn noisy_power_law_recovered_within_its_interval() {
        let p = synthetic(4.1e-3, 3.04, 10, 3, 0.08, 0.1, 7);
        let f = scaling_fit(&p, &ScalingOptions::default()).unwrap();
        let b = f.exponent_boot.unwrap();
        assert!(b.contains(3.04), "{b:?} vs 3.04 (fit {})", f.exponent);
        assert!(f.exponent_ols.contains(f.exponent) && b.contains(f.exponent));
        assert!((f.exponent - 3.04).abs() < 0.5, "{}", f.exponent);
        assert!(f.prefactor_boot.unwrap().contains(f.prefactor));
    }

    /// Coverage over many synthetic data sets with a shared per-point
    /// deviation: the cluster bootstrap keeps it (close to nominal), OLS,
    /// which treats the 3 realizations of a point as independent, does not.
    /// Measured over 400 data sets of 10 points x 3 seeds: bootstrap 0.90,
    /// OLS 0.74 (a percentile bootstrap with 10 clusters runs a little
    /// below nominal). Bounds: bootstrap >= 0.86 (the measured rate minus
    /// ~3 binomial standard errors of 0.015; the data are seeded, so the
    /// test is deterministic) and OLS clearly lower.
    #[test]
    fn cluster_bootstrap_coverage_near_nominal() {
        let trials = 400;
        let opts = ScalingOptions {
            replicates: 400,
            ..Default::default()
        };
        let (mut boot, mut ols) = (0, 0);
        for t in 0..trials {
            let p = synthetic(2e-3, 4.9, 10, 3, 0.15, 0.05, 1000 + t);
            let f = scaling_fit(&p, &opts).unwrap();
            boot += usize::from(f.exponent_boot.unwrap().contains(4.9));
            ols += usize::from(f.exponent_ols.contains(4.9));
        }
        let (cb, co) = (boot as f64 / trials as f64, ols as f64 / trials as f64);
        println!("coverage: bootstrap {cb:.3}, OLS {co:.3}");
        assert!((0.86..=0.99).contains(&cb), "bootstrap coverage {cb}");
        assert!(co < cb - 0.05, "OLS coverage {co} vs bootstrap {cb}");
    }

    /// (bootstrap, OLS) coverage of mu = 4.9 over `trials` seeded data sets
    /// of `groups` state points x 3 realizations (bootstrap always drawn).
    fn coverage(
        groups: usize,
        seeds: usize,
        trials: u64,
        between: f64,
        within: f64,
    ) -> (f64, f64, f64) {
        let opts = ScalingOptions {
            replicates: 400,
            min_clusters: 3,
            ..Default::default()
        };
        let (mut boot, mut ols, mut ratio) = (0, 0, 0.0);
        for t in 0..trials {
            let p = synthetic(2e-3, 4.9, groups, seeds, between, within, 5000 + t);
            let f = scaling_fit(&p, &opts).unwrap();
            let b = f.exponent_boot.unwrap();
            boot += usize::from(b.contains(4.9));
            ols += usize::from(f.exponent_ols.contains(4.9));
            ratio += (b.hi - b.lo) / (f.exponent_ols.hi - f.exponent_ols.lo);
        }
        let n = trials as f64;
        (boot as f64 / n, ols as f64 / n, ratio / n)
    }

    /// The minimum of [`MIN_CLUSTERS`]: coverage at 3, 5 and 13 state
    /// points, 400 seeded data sets each (so deterministic), in two
    /// regimes: 3 realizations per point with a shared deviation (sd 0.15)
    /// larger than the realizations' (0.05), and 1 realization per point.
    /// Measured (bootstrap / OLS coverage, mean bootstrap width over OLS
    /// width):
    /// - 3 realizations: 3 points 0.695 / 0.562 (1.44x); 5 points 0.905 /
    ///   0.705 (2.23x); 13 points 0.907 / 0.762 (1.63x);
    /// - 1 realization: 3 points 0.645 / 0.925 (0.14x: the bootstrap 7x
    ///   narrower than OLS, as issue 30 saw in real fits); 5 points 0.915 /
    ///   0.955 (0.81x); 13 points 0.880 / 0.948 (0.86x).
    ///
    /// At 3 points the bootstrap fails in both regimes; from 4 to 13 it
    /// holds 0.86-0.94 (4: 0.935 / 0.930, 7: 0.907 / 0.895, same regimes; the
    /// other two, per-realization sd 0.15 dominant: 3 points 0.63-0.70,
    /// 4-13 points 0.86-0.94). The
    /// bounds are the measured values -/+ ~3 binomial standard errors
    /// (sd 0.015 at p = 0.9, 0.023 at p = 0.7, n = 400).
    #[test]
    fn coverage_by_cluster_count() {
        let bands = [
            // (points, seeds, between, within, boot range, OLS range)
            (3, 3, 0.15, 0.05, (0.62, 0.77), (0.49, 0.64)),
            (5, 3, 0.15, 0.05, (0.86, 0.95), (0.63, 0.78)),
            (13, 3, 0.15, 0.05, (0.86, 0.95), (0.69, 0.83)),
            (3, 1, 0.15, 0.05, (0.57, 0.72), (0.89, 0.96)),
            (5, 1, 0.15, 0.05, (0.87, 0.96), (0.92, 0.99)),
            (13, 1, 0.15, 0.05, (0.83, 0.93), (0.91, 0.99)),
        ];
        for (g, seeds, b, w, bb, ob) in bands {
            let (cb, co, r) = coverage(g, seeds, 400, b, w);
            println!("{g} points x {seeds}: bootstrap {cb:.3}, OLS {co:.3}, width {r:.2}x OLS");
            assert!((bb.0..=bb.1).contains(&cb), "{g} x {seeds}: bootstrap {cb}");
            assert!((ob.0..=ob.1).contains(&co), "{g} x {seeds}: OLS {co}");
            if g == 3 && seeds == 1 {
                assert!(r < 0.3, "3 points, 1 seed: bootstrap width {r} x OLS");
            }
        }
    }

    #[test]
    fn too_few_state_points_quote_ols_and_say_why() {
        let p = synthetic(2e-3, 4.9, MIN_CLUSTERS - 1, 3, 0.1, 0.1, 3);
        let f = scaling_fit(&p, &ScalingOptions::default()).unwrap();
        assert!(f.exponent_boot.is_none() && f.prefactor_boot.is_none());
        let why = f.bootstrap_withheld.unwrap();
        assert!(
            why.contains(&format!("{} state points", MIN_CLUSTERS - 1)),
            "{why}"
        );
        let p = synthetic(2e-3, 4.9, MIN_CLUSTERS, 3, 0.1, 0.1, 3);
        let f = scaling_fit(&p, &ScalingOptions::default()).unwrap();
        assert!(f.exponent_boot.is_some() && f.bootstrap_withheld.is_none());
    }

    /// Three exact state points, bootstrap forced: a resample of one state
    /// point 3 times (1 in 9) has x all one value; once kept with a
    /// round-off sxx it put slopes of 0 or ~30 into the interval (the
    /// committed [0, 15.4]). Now each is redrawn and counted: expected
    /// 4000 / 8 = 500 (binomial sd ~21), and every kept slope is exact.
    #[test]
    fn degenerate_resamples_are_counted_not_kept() {
        let p = synthetic(2e-3, 4.9, 3, 3, 0.0, 0.0, 3);
        let opts = ScalingOptions {
            min_clusters: 3,
            ..Default::default()
        };
        let f = scaling_fit(&p, &opts).unwrap();
        let b = f.exponent_boot.unwrap();
        assert!(b.lo > 4.9 - 1e-9 && b.hi < 4.9 + 1e-9, "{b:?}");
        assert_eq!(f.replicates, 4000);
        assert!((415..=585).contains(&f.degenerate), "{}", f.degenerate);
    }

    #[test]
    fn deterministic_for_a_seed() {
        let p = synthetic(2e-3, 4.9, 6, 3, 0.1, 0.1, 3);
        let a = scaling_fit(&p, &ScalingOptions::default()).unwrap();
        let b = scaling_fit(&p, &ScalingOptions::default()).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn errors_name_the_problem() {
        let mut p = synthetic(2e-3, 4.9, 4, 1, 0.0, 0.0, 3);
        assert!(matches!(
            scaling_fit(&p[..2], &ScalingOptions::default()),
            Err(ScalingError::TooFew(2))
        ));
        p[1].y = -1.0;
        let e = scaling_fit(&p, &ScalingOptions::default()).unwrap_err();
        assert!(e.to_string().contains("point 1"), "{e}");
        let same: Vec<ScalingPoint> = (0..4)
            .map(|k| ScalingPoint {
                group: format!("{k}"),
                x: 1.0,
                y: 1.0 + k as f64,
            })
            .collect();
        assert_eq!(
            scaling_fit(&same, &ScalingOptions::default()),
            Err(ScalingError::Degenerate)
        );
    }

    #[test]
    fn two_groups_give_no_bootstrap() {
        let p = synthetic(2e-3, 4.9, 2, 3, 0.1, 0.1, 3);
        let f = scaling_fit(&p, &ScalingOptions::default()).unwrap();
        assert!(f.exponent_boot.is_none());
    }

    #[test]
    fn spread_of_values() {
        let s = spread(&[1.0, 2.0, 3.0, f64::NAN]).unwrap();
        assert_eq!((s.mean, s.n, s.min, s.max), (2.0, 3, 1.0, 3.0));
        assert!((s.sd - 1.0).abs() < 1e-15);
        assert!(spread(&[f64::NAN]).is_none());
    }
}
