//! The compressive strength sigma_c (Pa): "the stress peak that ends the
//! elastic regime", found as the first significant drop of the stress.

use super::{AnalysisError, check_rows, check_rows_with_broken};
use serde::{Deserialize, Serialize};

/// What counts as a significant drop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StrengthOptions {
    /// A drop is a stress below (1 - drop_fraction) times the running maximum.
    pub drop_fraction: f64,
    /// The running maximum must be at least this fraction of the curve's
    /// largest stress for a drop to count (toe noise at tiny loads does not).
    pub min_peak_fraction: f64,
    /// A drop counts only if the stress stays at or below the running
    /// maximum for this much strain after the drop row (a transient that
    /// recovers sooner, e.g. the elastic release of a single bond, is not a
    /// collapse). 0 = any drop counts.
    pub sustain_strain: f64,
}

impl Default for StrengthOptions {
    fn default() -> Self {
        Self {
            drop_fraction: 0.05,
            min_peak_fraction: 0.05,
            sustain_strain: 0.0,
        }
    }
}

/// The peak ending the elastic regime, or the global maximum if none did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Strength {
    /// Peak stress (Pa).
    pub sigma_c: f64,
    /// Strain at the peak.
    pub strain_c: f64,
    /// Row of the peak.
    pub index: usize,
    /// False: no significant drop anywhere; the fields above are then the
    /// global maximum (first row attaining it) and the caller decides (a run
    /// stopped before failure, or a curve that only hardens).
    pub drop_found: bool,
    /// Row where the stress first fell below the threshold (None if no drop).
    pub drop_index: Option<usize>,
    /// Relative depth of the drop, (sigma_c - lowest stress after the peak
    /// before the stress exceeds sigma_c again or the curve ends) / sigma_c;
    /// 0 when no drop was found.
    pub drop_depth: f64,
}

/// The compressive strength of one compression curve.
///
/// Rule: scan the rows in order keeping the running maximum (value, row).
/// The first row whose stress is below `(1 - drop_fraction)` times the
/// running maximum, while that maximum is at least `min_peak_fraction` of the
/// largest stress of the whole curve, ends the elastic regime: sigma_c is the
/// running maximum, at its strain and row. Without such a row the global
/// maximum is returned with `drop_found: false`.
///
/// Caveat: the load floor refers to the whole curve given. A run taken deep
/// into consolidation or jamming, whose final stress exceeds sigma_c by more
/// than `1 / min_peak_fraction` (20x by default), puts the real peak under
/// the floor: pass the curve only up to a moderate strain, or lower
/// `min_peak_fraction`.
///
/// Errors: malformed input or options; a curve whose largest stress is not
/// positive (no load carried).
pub fn compressive_strength(
    strain: &[f64],
    stress: &[f64],
    opts: &StrengthOptions,
) -> Result<Strength, AnalysisError> {
    const WHAT: &str = "compressive strength";
    check_rows(WHAT, &[("strain", strain), ("stress", stress)])?;
    scan(strain, stress, None, opts)
}

/// The compressive strength with the drop tied to bond failure: as
/// [`compressive_strength`], but a drop counts only when bonds broke between
/// the running maximum's row and the drop row (`broken[i]` = bonds broken up
/// to row i), so a stress drop from contact slip or rearrangement in the
/// elastic regime is not taken for failure. The load floor
/// (`min_peak_fraction`) refers to the largest stress up to the first row
/// with a broken bond, so it does not depend on how far the run went on into
/// consolidation.
pub fn compressive_strength_at_failure(
    strain: &[f64],
    stress: &[f64],
    broken: &[usize],
    opts: &StrengthOptions,
) -> Result<Strength, AnalysisError> {
    const WHAT: &str = "compressive strength";
    check_rows_with_broken(WHAT, &[("strain", strain), ("stress", stress)], broken)?;
    scan(strain, stress, Some(broken), opts)
}

fn scan(
    strain: &[f64],
    stress: &[f64],
    broken: Option<&[usize]>,
    opts: &StrengthOptions,
) -> Result<Strength, AnalysisError> {
    const WHAT: &str = "compressive strength";
    let n = stress.len();
    let (df, mp) = (opts.drop_fraction, opts.min_peak_fraction);
    let valid = df > 0.0
        && df < 1.0
        && (0.0..=1.0).contains(&mp)
        && opts.sustain_strain >= 0.0
        && opts.sustain_strain.is_finite();
    if !valid {
        return Err(AnalysisError::Input(format!(
            "{WHAT}: need 0 < drop_fraction < 1, 0 <= min_peak_fraction <= 1 and sustain_strain >= 0, got {df}, {mp}, {}",
            opts.sustain_strain
        )));
    }
    let (mut gmax, mut gidx) = (stress[0], 0);
    for (i, &s) in stress.iter().enumerate() {
        if s > gmax {
            (gmax, gidx) = (s, i);
        }
    }
    if gmax <= 0.0 {
        return Err(AnalysisError::NoLoad {
            what: WHAT,
            max_stress: gmax,
        });
    }
    // load floor: the whole curve, or the rows up to the first break
    let floor_rows = match broken {
        Some(b) => b.iter().position(|&x| x > b[0]).map_or(n, |k| k + 1),
        None => n,
    };
    let fmax = stress[..floor_rows]
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let (mut rmax, mut ridx) = (stress[0], 0);
    for i in 0..n {
        let s = stress[i];
        if s > rmax {
            (rmax, ridx) = (s, i);
        } else if s < (1.0 - df) * rmax
            && rmax >= mp * fmax
            && broken.is_none_or(|b| b[i] > b[ridx])
            && stress[i..]
                .iter()
                .zip(&strain[i..])
                .take_while(|&(_, &e)| e <= strain[i] + opts.sustain_strain)
                .all(|(&v, _)| v <= rmax)
        {
            let lowest = stress[i..]
                .iter()
                .take_while(|&&v| v <= rmax)
                .copied()
                .fold(f64::INFINITY, f64::min);
            return Ok(Strength {
                sigma_c: rmax,
                strain_c: strain[ridx],
                index: ridx,
                drop_found: true,
                drop_index: Some(i),
                drop_depth: (rmax - lowest) / rmax,
            });
        }
    }
    Ok(Strength {
        sigma_c: gmax,
        strain_c: strain[gidx],
        index: gidx,
        drop_found: false,
        drop_index: None,
        drop_depth: 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transient_drop_that_recovers_is_not_a_collapse() {
        // rows every 0.001: a 7 % single-bond dip at row 50 recovering above
        // its peak by row 54, then a collapse at row 100 that stays down
        let strain: Vec<f64> = (0..=150).map(|k| k as f64 * 1e-3).collect();
        let mut stress: Vec<f64> = strain.iter().map(|e| 1e5 * e).collect();
        let mut broken = vec![0usize; strain.len()];
        stress[51] = 0.93 * stress[50];
        stress[52] = 0.97 * stress[50];
        broken[51..].fill(1);
        for k in 101..=150 {
            stress[k] = 0.5 * stress[100] + 10.0 * (k - 100) as f64;
            broken[k] = 20;
        }
        let mut opts = StrengthOptions::default();
        let s = compressive_strength_at_failure(&strain, &stress, &broken, &opts).unwrap();
        assert_eq!(s.index, 50, "without a sustain window the dip counts");
        opts.sustain_strain = 0.01;
        let s = compressive_strength_at_failure(&strain, &stress, &broken, &opts).unwrap();
        assert_eq!((s.index, s.drop_index), (100, Some(101)));
        assert!((s.sigma_c - 1e4).abs() < 1e-6, "{}", s.sigma_c);
    }

    #[test]
    fn failure_rule_skips_slip_drops_and_long_tails() {
        // a 10 % slip drop after row 30 with no bond failure, the real peak
        // at row 40 (bonds break at row 41), then hardening by `slope` per row
        let curve = |slope: f64| {
            let (mut strain, mut stress) = polyline(&[(0.0, 0.0), (0.1, 100.0), (0.3, 300.0)], 20);
            stress[31] = 180.0;
            let mut broken = vec![0usize; stress.len()];
            strain.push(0.31);
            stress.push(200.0);
            broken.push(4);
            for k in 1..=20 {
                strain.push(0.31 + 0.02 * k as f64);
                stress.push(200.0 + slope * k as f64);
                broken.push(4 + k);
            }
            (strain, stress, broken)
        };
        let opts = StrengthOptions::default();
        // final stress 3800 = 12.7 sigma_c: the plain rule takes the slip
        let (e, s, b) = curve(180.0);
        assert_eq!(compressive_strength(&e, &s, &opts).unwrap().index, 30);
        let f = compressive_strength_at_failure(&e, &s, &b, &opts).unwrap();
        assert!(f.drop_found);
        assert_eq!((f.index, f.drop_index), (40, Some(41)));
        assert!((f.sigma_c - 300.0).abs() < 1e-9, "{}", f.sigma_c);
        // final stress 15000 = 50 sigma_c: the plain rule's floor (750 Pa)
        // hides the peak; the failure rule's floor comes from the pre-break rows
        let (e, s, b) = curve(740.0);
        let plain = compressive_strength(&e, &s, &opts).unwrap();
        assert_ne!(plain.index, 40);
        let f = compressive_strength_at_failure(&e, &s, &b, &opts).unwrap();
        assert_eq!((f.index, f.drop_found), (40, true));
    }
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Piecewise-linear curve through (strain, stress) knots, `per` rows per segment.
    fn polyline(knots: &[(f64, f64)], per: usize) -> (Vec<f64>, Vec<f64>) {
        let (mut e, mut s) = (vec![knots[0].0], vec![knots[0].1]);
        for w in knots.windows(2) {
            let ((e0, s0), (e1, s1)) = (w[0], w[1]);
            for k in 1..=per {
                let t = k as f64 / per as f64;
                e.push(e0 + t * (e1 - e0));
                s.push(s0 + t * (s1 - s0));
            }
        }
        (e, s)
    }

    #[test]
    fn triangle_peak_then_20_percent_drop() {
        let (e, s) = polyline(
            &[(0.0, 0.0), (0.02, 1.0e5), (0.025, 0.8e5), (0.06, 0.9e5)],
            15,
        );
        let r = compressive_strength(&e, &s, &StrengthOptions::default()).unwrap();
        assert!(r.drop_found);
        assert_eq!(r.index, 15);
        assert_eq!(r.sigma_c, 1.0e5);
        assert!((r.strain_c - 0.02).abs() < 1e-15);
        // 15 rows over a 20 % fall (4/3 % per row): row 15 + 4 is the first below 0.95e5.
        assert_eq!(r.drop_index, Some(19));
        assert!((r.drop_depth - 0.2).abs() < 1e-12, "depth {}", r.drop_depth);
    }

    #[test]
    fn one_percent_noise_does_not_trigger_five_percent() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (e, clean) = polyline(&[(0.0, 0.0), (0.03, 2.0e5), (0.04, 1.5e5)], 150);
        let s: Vec<f64> = clean
            .iter()
            .map(|v| v * (1.0 + 0.01 * rng.random_range(-1.0..1.0)))
            .collect();
        let r = compressive_strength(&e, &s, &StrengthOptions::default()).unwrap();
        assert!(r.drop_found);
        // The peak found is the real one: within the noise of 2e5 and near strain 0.03.
        assert!(
            (r.sigma_c / 2.0e5 - 1.0).abs() < 0.01,
            "sigma_c {}",
            r.sigma_c
        );
        assert!((r.strain_c - 0.03).abs() < 0.002, "strain_c {}", r.strain_c);
    }

    #[test]
    fn small_wiggle_at_tiny_load_is_ignored() {
        // 10 %-deep dip at 1 % of the max load, then the real peak of 1e5.
        let (e, s) = polyline(
            &[
                (0.0, 0.0),
                (0.001, 1.0e3),
                (0.002, 0.9e3),
                (0.02, 1.0e5),
                (0.03, 0.7e5),
            ],
            10,
        );
        let r = compressive_strength(&e, &s, &StrengthOptions::default()).unwrap();
        assert!(r.drop_found);
        assert_eq!(r.sigma_c, 1.0e5);
        assert_eq!(r.index, 30);
        assert!((r.drop_depth - 0.3).abs() < 1e-12);
        // Without the load floor the wiggle would count.
        let no_floor = StrengthOptions {
            min_peak_fraction: 0.0,
            ..Default::default()
        };
        let w = compressive_strength(&e, &s, &no_floor).unwrap();
        assert_eq!(w.sigma_c, 1.0e3);
    }

    #[test]
    fn monotone_curve_has_no_drop() {
        let (e, s) = polyline(&[(0.0, 0.0), (0.05, 1.0e5), (0.2, 3.0e5)], 30);
        let r = compressive_strength(&e, &s, &StrengthOptions::default()).unwrap();
        assert!(!r.drop_found);
        assert_eq!(r.drop_index, None);
        assert_eq!(r.drop_depth, 0.0);
        assert_eq!(r.index, s.len() - 1);
        assert_eq!(r.sigma_c, 3.0e5);
    }

    #[test]
    fn threshold_selects_which_drop() {
        // 3 % drop after a peak of 1e5, then a 10 % drop after a peak of 1.5e5.
        let (e, s) = polyline(
            &[
                (0.0, 0.0),
                (0.01, 1.0e5),
                (0.012, 0.97e5),
                (0.02, 1.5e5),
                (0.025, 1.35e5),
            ],
            10,
        );
        let fine = StrengthOptions {
            drop_fraction: 0.02,
            ..Default::default()
        };
        let a = compressive_strength(&e, &s, &fine).unwrap();
        assert_eq!((a.sigma_c, a.index), (1.0e5, 10));
        assert!((a.drop_depth - 0.03).abs() < 1e-12);
        let b = compressive_strength(&e, &s, &StrengthOptions::default()).unwrap();
        assert_eq!((b.sigma_c, b.index), (1.5e5, 30));
        assert!((b.drop_depth - 0.1).abs() < 1e-12);
    }

    #[test]
    fn bad_input_is_an_error() {
        let o = StrengthOptions::default();
        assert!(matches!(
            compressive_strength(&[], &[], &o),
            Err(AnalysisError::Input(_))
        ));
        assert!(matches!(
            compressive_strength(&[0.0, 1.0], &[1.0], &o),
            Err(AnalysisError::Input(_))
        ));
        assert!(matches!(
            compressive_strength(&[0.0, 1.0], &[0.0, -1.0], &o),
            Err(AnalysisError::NoLoad { .. })
        ));
        let bad = StrengthOptions {
            drop_fraction: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            compressive_strength(&[0.0, 1.0], &[0.0, 1.0], &bad),
            Err(AnalysisError::Input(_))
        ));
    }
}
