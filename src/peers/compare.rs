//! Agreement metrics between the native curve and a peer's curve of the
//! same scene (rows matched by step), and the tolerances a validation run
//! is held to.

use crate::analysis::modulus::{ModulusOptions, elastic_modulus};
use crate::analysis::strength::{StrengthOptions, compressive_strength_at_failure};
use crate::experiment::CurveRow;
use serde::Serialize;

/// One code's curve: strain, stress (Pa) and intact bonds per row, by step.
#[derive(Debug, Clone, Default)]
pub struct Curve {
    /// Step of each row.
    pub step: Vec<u64>,
    /// Axial strain.
    pub strain: Vec<f64>,
    /// Stress, Pa.
    pub stress: Vec<f64>,
    /// Intact bonds.
    pub bonds: Vec<usize>,
}

impl Curve {
    fn broken(&self) -> Vec<usize> {
        let b0 = self.bonds.first().copied().unwrap_or(0);
        self.bonds.iter().map(|&b| b0.saturating_sub(b)).collect()
    }
    /// Strain of the first row with a broken bond.
    pub fn first_failure_strain(&self) -> Option<f64> {
        let b = self.broken();
        b.iter().position(|&x| x > 0).map(|k| self.strain[k])
    }
    /// E by the native analysis rule (LSQ before the first broken bond).
    pub fn modulus(&self) -> Option<f64> {
        elastic_modulus(
            &self.strain,
            &self.stress,
            &self.broken(),
            &ModulusOptions::default(),
        )
        .ok()
        .map(|m| m.modulus)
    }
    /// sigma_c by the native analysis rule.
    pub fn strength(&self, opts: &StrengthOptions) -> Option<f64> {
        compressive_strength_at_failure(&self.strain, &self.stress, &self.broken(), opts)
            .ok()
            .map(|s| s.sigma_c)
    }

    /// The native run's curve.
    pub fn of_rows(rows: &[CurveRow]) -> Self {
        Self {
            step: rows.iter().map(|r| r.step).collect(),
            strain: rows.iter().map(|r| r.strain).collect(),
            stress: rows.iter().map(|r| r.stress).collect(),
            bonds: rows.iter().map(|r| r.bonds).collect(),
        }
    }
}

/// Broken bonds of both codes at one strain.
#[derive(Debug, Clone, Serialize)]
pub struct BrokenAt {
    /// Strain (the nearest common row at or below it).
    pub strain: f64,
    /// Native.
    pub native: usize,
    /// Peer.
    pub peer: usize,
}

/// The metrics of `validate`.
#[derive(Debug, Clone, Serialize)]
pub struct Metrics {
    /// Rows present in both curves (step 0 excluded).
    pub rows_compared: usize,
    /// Native E, Pa.
    pub e_native: Option<f64>,
    /// Peer E, Pa.
    pub e_peer: Option<f64>,
    /// |E_peer - E_native| / |E_native|.
    pub e_rel_diff: Option<f64>,
    /// Strain up to which the NRMSE runs (the earlier first failure, or the
    /// end of the curves when no bond broke).
    pub nrmse_strain_max: f64,
    /// RMS of sigma_peer - sigma_native over the rows up to `nrmse_strain_max`,
    /// over the range (max - min) of the native stress there.
    pub nrmse: Option<f64>,
    /// First-failure strains (row resolution `row_strain`).
    pub first_failure_native: Option<f64>,
    /// See `first_failure_native`.
    pub first_failure_peer: Option<f64>,
    /// |difference| / native.
    pub first_failure_rel_diff: Option<f64>,
    /// Strain between rows (the resolution of the first-failure strains).
    pub row_strain: f64,
    /// sigma_c, Pa (the native rule: sustained drop with bond failures).
    pub sigma_c_native: Option<f64>,
    /// See `sigma_c_native`.
    pub sigma_c_peer: Option<f64>,
    /// |difference| / native.
    pub sigma_c_rel_diff: Option<f64>,
    /// Broken-bond counts at given strains.
    pub broken_at: Vec<BrokenAt>,
    /// Wall-clock time of the native run, s.
    pub wall_seconds_native: f64,
    /// Wall-clock time of the peer run, s.
    pub wall_seconds_peer: f64,
}

fn rel(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(n), Some(p)) if n != 0.0 => Some((p - n).abs() / n.abs()),
        _ => None,
    }
}

/// Compare two curves of the same scene (rows matched by step).
pub fn compare(
    native: &Curve,
    peer: &Curve,
    strengths: &StrengthOptions,
    broken_strains: &[f64],
    wall_seconds: (f64, f64),
) -> Metrics {
    let idx: std::collections::HashMap<u64, usize> =
        peer.step.iter().enumerate().map(|(k, &s)| (s, k)).collect();
    let pairs: Vec<(usize, usize)> = native
        .step
        .iter()
        .enumerate()
        .filter(|&(_, s)| *s > 0)
        .filter_map(|(k, s)| idx.get(s).map(|&j| (k, j)))
        .collect();
    let ff_n = native.first_failure_strain();
    let ff_p = peer.first_failure_strain();
    let end = native.strain.last().copied().unwrap_or(0.0);
    let nrmse_strain_max = match (ff_n, ff_p) {
        (Some(a), Some(b)) => a.min(b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => end,
    };
    let window: Vec<(usize, usize)> = pairs
        .iter()
        .copied()
        .filter(|&(k, _)| native.strain[k] <= nrmse_strain_max + 1e-12)
        .collect();
    let nrmse = if window.len() >= 2 {
        let sq: f64 = window
            .iter()
            .map(|&(k, j)| (peer.stress[j] - native.stress[k]).powi(2))
            .sum();
        let rms = (sq / window.len() as f64).sqrt();
        let (lo, hi) = window
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, &(k, _)| {
                (a.0.min(native.stress[k]), a.1.max(native.stress[k]))
            });
        (hi > lo).then(|| rms / (hi - lo))
    } else {
        None
    };
    let e_n = native.modulus();
    let e_p = peer.modulus();
    let s_n = native.strength(strengths);
    let s_p = peer.strength(strengths);
    let bn = native.broken();
    let bp = peer.broken();
    let broken_at = broken_strains
        .iter()
        .filter_map(|&e| {
            pairs
                .iter()
                .rev()
                .find(|&&(k, _)| native.strain[k] <= e + 1e-12)
                .map(|&(k, j)| BrokenAt {
                    strain: native.strain[k],
                    native: bn[k],
                    peer: bp[j],
                })
        })
        .collect();
    let row_strain = if native.strain.len() > 1 {
        native.strain[1] - native.strain[0]
    } else {
        0.0
    };
    Metrics {
        rows_compared: pairs.len(),
        e_native: e_n,
        e_peer: e_p,
        e_rel_diff: rel(e_n, e_p),
        nrmse_strain_max,
        nrmse,
        first_failure_native: ff_n,
        first_failure_peer: ff_p,
        first_failure_rel_diff: rel(ff_n, ff_p),
        row_strain,
        sigma_c_native: s_n,
        sigma_c_peer: s_p,
        sigma_c_rel_diff: rel(s_n, s_p),
        broken_at,
        wall_seconds_native: wall_seconds.0,
        wall_seconds_peer: wall_seconds.1,
    }
}

/// One tolerance check.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// Metric name.
    pub metric: &'static str,
    /// Its value (None: could not be computed, which fails the check).
    pub value: Option<f64>,
    /// The bound it must stay below.
    pub limit: f64,
    /// value < limit.
    pub pass: bool,
}

/// The tolerances of a (peer, native law) pair: LAMMPS BPM vs native bpm:
/// E 1 %, NRMSE 2 %, first failure 5 %, sigma_c 5 %; central springs vs
/// LIGGGHTS or Debian LAMMPS: NRMSE 5 %; native pfc vs LAMMPS BPM: none
/// (reported only; the failure criteria differ).
pub fn checks(m: &Metrics, bpm_matched: bool, central: bool) -> Vec<Check> {
    let mut out = Vec::new();
    let mut add = |metric, value: Option<f64>, limit| {
        out.push(Check {
            metric,
            value,
            limit,
            pass: value.is_some_and(|v| v < limit),
        })
    };
    if bpm_matched {
        add("e_rel_diff", m.e_rel_diff, 0.01);
        add("nrmse", m.nrmse, 0.02);
        if m.first_failure_native.is_some() || m.first_failure_peer.is_some() {
            add("first_failure_rel_diff", m.first_failure_rel_diff, 0.05);
        }
        if m.sigma_c_native.is_some() || m.sigma_c_peer.is_some() {
            add("sigma_c_rel_diff", m.sigma_c_rel_diff, 0.05);
        }
    } else if central {
        add("nrmse", m.nrmse, 0.05);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(scale: f64, break_row: usize) -> Curve {
        let n = 40;
        Curve {
            step: (0..n as u64).map(|k| k * 10).collect(),
            strain: (0..n).map(|k| k as f64 * 1e-3).collect(),
            stress: (0..n)
                .map(|k| {
                    let e = k as f64 * 1e-3;
                    if k < break_row {
                        scale * 1e5 * e
                    } else {
                        scale * 1e5 * 0.5 * e
                    }
                })
                .collect(),
            bonds: (0..n)
                .map(|k| if k < break_row { 100 } else { 90 })
                .collect(),
        }
    }

    #[test]
    fn identical_curves_agree_and_a_scaled_one_shows_its_scale() {
        let a = curve(1.0, 30);
        let m = compare(
            &a,
            &a,
            &StrengthOptions::default(),
            &[0.02, 0.035],
            (1.0, 2.0),
        );
        assert_eq!(m.rows_compared, 39);
        assert_eq!(m.e_rel_diff, Some(0.0));
        assert_eq!(m.nrmse, Some(0.0));
        assert_eq!(m.first_failure_native, Some(0.030));
        assert!(checks(&m, true, false).iter().all(|c| c.pass));
        let b = curve(1.03, 30);
        let m = compare(&a, &b, &StrengthOptions::default(), &[0.035], (1.0, 2.0));
        // E 3 % off fails the 1 % bound. The NRMSE window runs to the first
        // failure row (k = 30, inclusive): the differences are 0.03 * 100 k
        // Pa for k = 1..29 and 0.03 * 100 * 15 at k = 30 (half the slope
        // after the break), over the native range 100 * (29 - 1) Pa
        let sq = (1..30).map(|k| (k * k) as f64).sum::<f64>() + 15.0 * 15.0;
        let want = 0.03 * (sq / 30.0).sqrt() / 28.0;
        assert!(
            (m.nrmse.unwrap() - want).abs() < 1e-9,
            "{:?} vs {want}",
            m.nrmse
        );
        let c = checks(&m, true, false);
        assert!(!c.iter().find(|c| c.metric == "e_rel_diff").unwrap().pass);
        assert_eq!(m.broken_at[0].native, 10);
        // a later break on the peer side
        let d = curve(1.0, 33);
        let m = compare(&a, &d, &StrengthOptions::default(), &[], (1.0, 2.0));
        assert!((m.first_failure_rel_diff.unwrap() - 0.1).abs() < 1e-9);
    }
}
