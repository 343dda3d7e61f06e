//! What is known of this tool's E against the paper's fit (Eq. 6), so a
//! run that prints both does not leave a 3-5x difference unexplained.
//!
//! Every number is a committed measurement with Table I's parameters and
//! grip seating, kept here in one place; the analysis is in
//! `validation/prefactor_gap.md`. A run with other parameters gets the same
//! note, which then says what the default would give.

use serde::{Deserialize, Serialize};

/// Where the gap is analysed.
pub const SOURCE: &str = "validation/prefactor_gap.md";

/// E over the paper's fit at its own nu_c0, (0.3, 0.13), per N: mean over
/// realizations. N = 256-8192 from
/// `validation/reproduction/finite_size/report.md` (Fig. 9 table, grip;
/// 5, 5, 5, 3, 3, 3 realizations); N = 16384 from
/// `validation/paper_reproduction.md` (3 realizations, 2.57 ± 0.19).
pub const E_OVER_FIT_BY_N: [(usize, f64); 7] = [
    (256, 6.33),
    (512, 5.84),
    (1024, 4.03),
    (2048, 3.27),
    (4096, 2.88),
    (8192, 2.95),
    (16384, 2.57),
];

/// The large-N ratio's realization sd (N = 16384, 3 realizations).
pub const LARGE_N_SD: f64 = 0.19;

/// The law's prefactor over the paper's, N = 2048, 13 state points x 3
/// seeds (paper.toml): a = 6.41e-3 [5.79e-3, 7.34e-3] over 1.92e-3, 95 %
/// cluster bootstrap (`validation/paper_reproduction.md`).
pub const LAW_PREFACTOR_RATIO: (f64, [f64; 2]) =
    (6.41e-3 / 1.92e-3, [5.79e-3 / 1.92e-3, 7.34e-3 / 1.92e-3]);

/// The known gap as `summary.json` records it (`known_gap`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KnownGap {
    /// E / paper fit at the largest N measured (`large_n`), Table I.
    pub e_over_fit_large_n: f64,
    /// Its realization sd.
    pub e_over_fit_large_n_sd: f64,
    pub large_n: usize,
    /// The 13-point law's prefactor over the paper's (N = 2048) and its
    /// 95 % interval.
    pub law_prefactor_ratio: f64,
    pub law_prefactor_ratio_interval: [f64; 2],
    /// The measured N nearest this run's (in log N) and E / fit there.
    pub nearest_n: usize,
    pub e_over_fit_nearest_n: f64,
    pub source: String,
}

impl Default for KnownGap {
    /// The gap for the paper's N = 2048.
    fn default() -> Self {
        Self::for_n(2048)
    }
}

impl KnownGap {
    /// The gap, with the measured ratio at the N nearest `n`.
    pub fn for_n(n: usize) -> Self {
        let ln = (n.max(1) as f64).ln();
        let &(nearest_n, at_n) = E_OVER_FIT_BY_N
            .iter()
            .min_by(|a, b| {
                ((a.0 as f64).ln() - ln)
                    .abs()
                    .total_cmp(&((b.0 as f64).ln() - ln).abs())
            })
            .expect("a non-empty table");
        let &(large_n, large) = E_OVER_FIT_BY_N.last().expect("a non-empty table");
        KnownGap {
            e_over_fit_large_n: large,
            e_over_fit_large_n_sd: LARGE_N_SD,
            large_n,
            law_prefactor_ratio: LAW_PREFACTOR_RATIO.0,
            law_prefactor_ratio_interval: LAW_PREFACTOR_RATIO.1,
            nearest_n,
            e_over_fit_nearest_n: at_n,
            source: SOURCE.into(),
        }
    }

    /// The one line a run prints beside the paper's fit.
    pub fn line(&self) -> String {
        let [lo, hi] = self.law_prefactor_ratio_interval;
        format!(
            "known gap: with Table I's parameters this tool's E is {:.1}x the paper's fit (Eq. 6) for large N \
             ({:.2} ± {:.2} at N = {}, (0.3, 0.13)) and its law's prefactor {:.1}x [{:.1}, {:.1}] (N = 2048, 13 state points); \
             at N = {} expect ~{:.1}x ({:.1}x the large-N ratio: finite size); see {}",
            self.e_over_fit_large_n,
            self.e_over_fit_large_n,
            self.e_over_fit_large_n_sd,
            self.large_n,
            self.law_prefactor_ratio,
            lo,
            hi,
            self.nearest_n,
            self.e_over_fit_nearest_n,
            self.e_over_fit_nearest_n / self.e_over_fit_large_n,
            self.source
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_measured_n_and_the_line() {
        let g = KnownGap::for_n(1024);
        assert_eq!((g.nearest_n, g.e_over_fit_nearest_n), (1024, 4.03));
        assert_eq!(KnownGap::for_n(1500).nearest_n, 2048);
        assert_eq!(KnownGap::for_n(100_000).nearest_n, 16384);
        assert_eq!(KnownGap::for_n(10).nearest_n, 256);
        let l = g.line();
        assert!(l.contains("2.6x") && l.contains("3.3x [3.0, 3.8]"), "{l}");
        assert!(l.contains("at N = 1024 expect ~4.0x (1.6x"), "{l}");
        assert!(l.contains(SOURCE), "{l}");
    }
}
