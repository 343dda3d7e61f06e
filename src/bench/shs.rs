//! Sampler benchmark: trial moves per second (bond-state and local moves
//! timed separately) and the time to equilibrate `z_c` at N = 2048,
//! phi = 0.3, tau = 0.13 (the paper's reference point), one core.
//!
//! "Time to equilibrate": the first pass after which the running `z_c` (the
//! trailing mean over [`RUNNING_WINDOW`] passes) stays within 2 % of the
//! long-run mean (the mean over the second half of the run), with the
//! default sampler settings; reported in passes and seconds. Because `z_c`
//! keeps creeping up slowly at this point (a few per cent over thousands of
//! passes), the first entry into the band and the drift between the second
//! and the last quarter of the run are reported too.

use crate::error::Result;
use crate::shs::monte_carlo::{SamplerConfig, initial_state, run_pass};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Passes in the trailing mean that defines the running `z_c`.
pub const RUNNING_WINDOW: usize = 50;

#[derive(Debug, Clone, Serialize)]
struct Row {
    metric: String,
    value: f64,
    unit: String,
    n: usize,
    phi: f64,
    tau: f64,
    seed: u64,
    version: String,
}

/// Trailing mean of `z` over [`RUNNING_WINDOW`] passes (fewer at the start).
pub fn running_mean(z: &[f64]) -> Vec<f64> {
    let mut run = Vec::with_capacity(z.len());
    let mut acc = 0.0;
    for (i, &v) in z.iter().enumerate() {
        acc += v;
        if i >= RUNNING_WINDOW {
            acc -= z[i - RUNNING_WINDOW];
        }
        run.push(acc / (i + 1).min(RUNNING_WINDOW) as f64);
    }
    run
}

/// First index after which the running `z` stays within `tol` of `target`.
pub fn equilibration_pass(z: &[f64], target: f64, tol: f64) -> Option<usize> {
    if z.len() < RUNNING_WINDOW {
        return None;
    }
    let run = running_mean(z);
    let mut first = None;
    for (i, r) in run.iter().enumerate().rev() {
        if (r / target - 1.0).abs() > tol {
            break;
        }
        first = Some(i);
    }
    first
}

/// Run the sampler benchmark, print a table and write `out` as CSV.
pub fn run(out: &Path, quick: bool) -> Result<()> {
    let (n, rate_passes, long_passes) = if quick {
        (512, 10, 300)
    } else {
        (2048, 100, 4000)
    };
    let base = SamplerConfig {
        n,
        phi: 0.3,
        tau: 0.13,
        seed: 1,
        ..Default::default()
    };
    let mut rows = Vec::new();
    let version = crate::io::program_version();
    let mut push = |metric: &str, value: f64, unit: &str| {
        rows.push(Row {
            metric: metric.into(),
            value,
            unit: unit.into(),
            n,
            phi: base.phi,
            tau: base.tau,
            seed: base.seed,
            version: version.clone(),
        });
    };

    // 1. rates: bond-state and local moves timed separately, after a warm-up
    let rate_cfg = SamplerConfig {
        local_sweeps: 1,
        ..base.clone()
    };
    let mut st = initial_state(&rate_cfg)?;
    for p in 0..rate_passes {
        run_pass(&mut st, &rate_cfg, p);
    }
    let c0 = st.counters;
    let (mut t_bond, mut t_local) = (0.0, 0.0);
    for _ in 0..rate_passes {
        st.rebuild_trees();
        let t = Instant::now();
        for k in 0..n {
            st.bond_move(k);
        }
        t_bond += t.elapsed().as_secs_f64();
        let t = Instant::now();
        for k in 0..n {
            st.local_move(k);
        }
        t_local += t.elapsed().as_secs_f64();
    }
    let c1 = st.counters;
    let bond = (c1.bond_attempts - c0.bond_attempts) as f64;
    let bond_acc = (c1.bond_accepted - c0.bond_accepted) as f64;
    let local = (c1.local_attempts - c0.local_attempts) as f64;
    let local_acc = (c1.local_accepted - c0.local_accepted) as f64;
    push("bond_moves_per_s", bond / t_bond, "1/s");
    push("bond_acceptance", bond_acc / bond, "1");
    push("local_moves_per_s", local / t_local, "1/s");
    push("local_acceptance", local_acc / local.max(1.0), "1");

    // 2. equilibration with the default settings
    let cfg = SamplerConfig {
        passes: long_passes,
        ..base.clone()
    };
    let t0 = Instant::now();
    let mut st = initial_state(&cfg)?;
    let t_init = t0.elapsed().as_secs_f64();
    let mut z = Vec::with_capacity(long_passes as usize);
    let mut times = Vec::with_capacity(long_passes as usize);
    for p in 0..long_passes {
        z.push(run_pass(&mut st, &cfg, p).z_c);
        times.push(t0.elapsed().as_secs_f64());
    }
    let total = t0.elapsed().as_secs_f64();
    let half = &z[z.len() / 2..];
    let mean = half.iter().sum::<f64>() / half.len() as f64;
    let sd = (half.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / half.len() as f64).sqrt();
    let eq = equilibration_pass(&z, mean, 0.02);
    let entry = running_mean(&z)
        .iter()
        .position(|r| (r / mean - 1.0).abs() <= 0.02);
    let q = z.len() / 4;
    let mean_of = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    let drift = mean_of(&z[3 * q..]) / mean_of(&z[q..2 * q]) - 1.0;
    push("init_seconds", t_init, "s");
    push(
        "seconds_per_pass",
        (total - t_init) / long_passes as f64,
        "s",
    );
    push("long_run_passes", long_passes as f64, "passes");
    push("long_run_mean_z_c", mean, "1");
    push("long_run_sd_z_c", sd, "1");
    push(
        "equilibration_passes",
        eq.map_or(f64::NAN, |p| (p + 1) as f64),
        "passes",
    );
    push(
        "equilibration_seconds",
        eq.map_or(f64::NAN, |p| times[p]),
        "s",
    );
    push(
        "first_entry_passes",
        entry.map_or(f64::NAN, |p| (p + 1) as f64),
        "passes",
    );
    push(
        "first_entry_seconds",
        entry.map_or(f64::NAN, |p| times[p]),
        "s",
    );
    push("drift_last_vs_second_quarter", drift, "1");
    if let Ok(Some(z_py)) = crate::shs::py::coordination_number(base.phi, base.tau) {
        push("z_py", z_py, "1");
    }

    println!(
        "SHS sampler benchmark ({version}), N = {n}, phi = {}, tau = {}, one core{}",
        base.phi,
        base.tau,
        if quick {
            " (quick: not for quoting)"
        } else {
            ""
        }
    );
    println!("  {:<24} {:>14}  unit", "metric", "value");
    for r in &rows {
        println!("  {:<24} {:>14.6}  {}", r.metric, r.value, r.unit);
    }
    crate::io::write_csv(out, &rows)?;
    println!("  wrote {}", out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equilibration_pass_finds_the_last_entry_into_the_band() {
        let mut z = vec![1.0; 100];
        z.extend(vec![2.0; 200]);
        let p = equilibration_pass(&z, 2.0, 0.02).expect("in band at the end");
        // the trailing 50-pass mean enters [1.96, 2.04] once 49 of 50 passes are 2.0
        assert_eq!(p, 100 + 48);
        assert_eq!(equilibration_pass(&[1.0; 60], 2.0, 0.02), None);
    }
}
