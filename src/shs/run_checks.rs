//! What the per-pass diagnostics of a finished run say about it: a sampler
//! that never moved, and a `z_c` still drifting when the run ended.
//!
//! The checks read [`PassDiagnostics`] only, so they never change the
//! sampled configuration; their warnings go into the packing's
//! `generator.warnings` and onto the terminal.
//!
//! # The equilibration rule
//!
//! The last `8 b` passes (`b = floor(P / 16)`, `P` the passes run) are cut
//! into the third and the last quarter of `4 b` passes each, and each
//! quarter into four blocks of `b` passes. With `m3`, `m4` the quarter means
//! of `z_c` and `SE = sqrt(SE3^2 + SE4^2)` from the spread of the block means
//! (`SE_q = sd(block means) / 2`), the run is flagged when
//!
//! ```text
//! |m4 - m3| > 2 % of max(m3, m4)   and   |m4 - m3| > 3 SE
//! ```
//!
//! Both conditions: the relative one alone fires on the noise of a small
//! `z_c` (a few contacts in a small system), the statistical one alone on a
//! creep too slow to matter. Runs of fewer than 16 passes cannot be judged and
//! say so.

use super::monte_carlo::PassDiagnostics;

/// Relative change of the quarter means of `z_c` above which a run may be
/// unequilibrated.
pub const DRIFT_RELATIVE: f64 = 0.02;
/// Standard errors of the difference of the quarter means above which the
/// change is not noise.
pub const DRIFT_STANDARD_ERRORS: f64 = 3.0;
/// Fewest passes for the equilibration check (four blocks of one pass per quarter).
pub const MIN_PASSES_FOR_CHECK: usize = 16;

/// Mean and standard error of a quarter from its four block means.
fn quarter(rows: &[PassDiagnostics], b: usize) -> (f64, f64) {
    let blocks: Vec<f64> = rows
        .chunks(b)
        .map(|c| c.iter().map(|r| r.z_c).sum::<f64>() / c.len() as f64)
        .collect();
    let k = blocks.len() as f64;
    let mean = blocks.iter().sum::<f64>() / k;
    let var = blocks.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (k - 1.0);
    (mean, (var / k).sqrt())
}

/// The drift of `z_c` between the third and the last quarter of the run:
/// `(m3, m4, standard error of m4 - m3)`; `None` below [`MIN_PASSES_FOR_CHECK`].
pub fn z_c_drift(rows: &[PassDiagnostics]) -> Option<(f64, f64, f64)> {
    let p = rows.len();
    if p < MIN_PASSES_FOR_CHECK {
        return None;
    }
    let b = p / 16;
    let third = &rows[p - 8 * b..p - 4 * b];
    let last = &rows[p - 4 * b..];
    let (m3, se3) = quarter(third, b);
    let (m4, se4) = quarter(last, b);
    Some((m3, m4, se3.hypot(se4)))
}

/// Warnings about a run from its diagnostics (empty when nothing is wrong).
pub fn warnings(rows: &[PassDiagnostics], n: usize) -> Vec<String> {
    let mut out = Vec::new();
    let p = rows.len();
    if p == 0 {
        out.push(
            "no bond-state passes were run (passes = 0): the packing is the lattice start \
             after the hard-sphere shuffle, not a sample of the SHS ensemble"
                .to_string(),
        );
        return out;
    }
    if rows.iter().all(|r| r.acceptance == 0.0) {
        out.push(format!(
            "no bond-state move was accepted in {p} passes ({} trial moves): the packing is \
             the lattice start after the hard-sphere shuffle, not a sample of the SHS ensemble; \
             the sampler cannot move at this state point (lower phi)",
            p as u64 * n as u64
        ));
        return out;
    }
    match z_c_drift(rows) {
        None => out.push(format!(
            "only {p} passes: too few to check that z_c has equilibrated (the check compares \
             the last two quarters of at least {MIN_PASSES_FOR_CHECK} passes)"
        )),
        Some((m3, m4, se)) => {
            let diff = m4 - m3;
            if diff.abs() > DRIFT_RELATIVE * m3.max(m4) && diff.abs() > DRIFT_STANDARD_ERRORS * se {
                out.push(format!(
                    "z_c has not equilibrated: its mean over the last quarter of the {p} passes \
                     ({m4:.4}) differs from the third quarter's ({m3:.4}) by {:+.1} % \
                     ({:.1} standard errors; the rule is > {} % and > {DRIFT_STANDARD_ERRORS} \
                     standard errors); run more passes",
                    100.0 * diff / m3.max(m4),
                    diff.abs() / se,
                    100.0 * DRIFT_RELATIVE,
                ));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(z: impl Fn(usize) -> f64, p: usize, acceptance: f64) -> Vec<PassDiagnostics> {
        (0..p)
            .map(|k| PassDiagnostics {
                pass: k as u64 + 1,
                z_c: z(k),
                acceptance,
                local_acceptance: 0.0,
                local_attempts: 0,
                skipped: 0,
                frac_0: 0.0,
                frac_1: 0.0,
                frac_2: 0.0,
                frac_3: 0.0,
                frac_4plus: 0.0,
            })
            .collect()
    }

    /// Deterministic noise in [-1, 1].
    fn noise(k: usize) -> f64 {
        ((k as f64 * 12.9898).sin() * 43758.5453).fract() * 2.0 - 1.0
    }

    #[test]
    fn a_rising_z_c_is_flagged_a_flat_noisy_one_is_not() {
        let rising = rows(|k| 1.0 + 0.01 * k as f64 + 0.01 * noise(k), 200, 0.1);
        let w = warnings(&rising, 100);
        assert!(w.len() == 1 && w[0].contains("not equilibrated"), "{w:?}");
        // +-5 % noise around 3: the quarter means agree within the noise
        let flat = rows(|k| 3.0 + 0.15 * noise(k), 200, 0.1);
        assert!(warnings(&flat, 100).is_empty());
        // a small z_c with large relative noise is not flagged either
        let sparse = rows(|k| 0.05 * (1.0 + noise(k)), 400, 0.5);
        assert!(
            warnings(&sparse, 100).is_empty(),
            "{:?}",
            z_c_drift(&sparse)
        );
        // a significant but slow creep (< 2 %) is not flagged
        let creep = rows(|k| 3.0 + 1e-4 * k as f64, 400, 0.1);
        assert!(warnings(&creep, 100).is_empty());
    }

    #[test]
    fn frozen_and_empty_and_short_runs() {
        let frozen = rows(|_| 0.0, 50, 0.0);
        let w = warnings(&frozen, 512);
        assert!(w.len() == 1 && w[0].contains("25600 trial moves"), "{w:?}");
        assert!(warnings(&[], 512)[0].contains("passes = 0"));
        let short = rows(|k| k as f64, 15, 0.1);
        assert!(warnings(&short, 10)[0].contains("too few"));
        assert!(z_c_drift(&rows(|k| k as f64, 16, 0.1)).is_some());
    }
}
