//! `shsdem pack` and `shsdem py`.

use anyhow::Context;
use clap::Args;
use shsdem::shs::{self, Packing, PassDiagnostics, SamplerConfig, py};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args)]
pub struct PackArgs {
    /// Number of spheres.
    #[arg(long, allow_negative_numbers = true, default_value_t = SamplerConfig::default().n)]
    pub n: usize,
    /// Volume fraction, in [1e-6, 0.5] and at most n pi / 384.
    #[arg(long, allow_negative_numbers = true, default_value_t = SamplerConfig::default().phi)]
    pub phi: f64,
    /// Baxter stickiness tau, > 0 (small = sticky).
    #[arg(long, allow_negative_numbers = true, default_value_t = SamplerConfig::default().tau)]
    pub tau: f64,
    /// Seed of every random choice; the same seed gives the same file.
    #[arg(long, allow_negative_numbers = true, default_value_t = SamplerConfig::default().seed)]
    pub seed: u64,
    /// Bond-state passes (one trial move per sphere each), at most 10^7.
    #[arg(long, allow_negative_numbers = true, default_value_t = SamplerConfig::default().passes)]
    pub passes: u64,
    /// Side of the cubic periodic box (m), in [1e-9, 1e9].
    #[arg(long, allow_negative_numbers = true, default_value_t = SamplerConfig::default().box_side)]
    pub box_side: f64,
    /// Sweeps of local (contact-preserving) moves after each pass; 0 = off.
    #[arg(long, allow_negative_numbers = true, default_value_t = SamplerConfig::default().local_sweeps)]
    pub local_sweeps: u32,
    /// Local-move step in units of the diameter, in (0, 1].
    #[arg(long, allow_negative_numbers = true, default_value_t = SamplerConfig::default().local_step)]
    pub local_step: f64,
    /// Hard-sphere Metropolis shuffle sweeps of the lattice start.
    #[arg(long, allow_negative_numbers = true, default_value_t = SamplerConfig::default().init_sweeps)]
    pub init_sweeps: u32,
    /// Packing file to write (JSON). The per-pass diagnostics go beside it as `<stem>.passes.csv`.
    #[arg(long, default_value = "packing.json")]
    pub out: PathBuf,
    /// Print one JSON line instead of the human summary.
    #[arg(long)]
    pub json: bool,
}

/// Refuse an output path that cannot become a file before any work
/// starts ([`shsdem::io::check_output_file`]); `flag` names the option.
fn check_output_file(flag: &str, path: &Path) -> anyhow::Result<()> {
    Ok(shsdem::io::check_output_file(flag, path, "packing.json")?)
}

/// `packing.json` -> `packing.passes.csv`.
pub fn diagnostics_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "packing".into());
    out.with_file_name(format!("{stem}.passes.csv"))
}

pub fn run(a: PackArgs) -> anyhow::Result<()> {
    let cfg = SamplerConfig {
        n: a.n,
        phi: a.phi,
        tau: a.tau,
        seed: a.seed,
        passes: a.passes,
        box_side: a.box_side,
        local_sweeps: a.local_sweeps,
        local_step: a.local_step,
        init_sweeps: a.init_sweeps,
    };
    cfg.validate()?;
    let diag = diagnostics_path(&a.out);
    check_output_file("out", &a.out)?;
    check_output_file("out (its diagnostics file)", &diag)?;
    let state = py::check_state_point(cfg.phi, cfg.tau)?;
    if !a.json {
        for w in &state.warnings {
            eprintln!("warning: {w}");
        }
    }
    let bar = if a.json {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(cfg.passes);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] pass {pos}/{len} {msg}",
            )
            .expect("static template")
            .progress_chars("=> "),
        );
        b
    };
    let t0 = Instant::now();
    let sample = shs::sample(&cfg, |d| {
        bar.set_position(d.pass);
        bar.set_message(format!("z_c {:.3} acc {:.3}", d.z_c, d.acceptance));
    })?;
    bar.finish_and_clear();
    let seconds = t0.elapsed().as_secs_f64();
    if !a.json {
        for w in &sample.warnings {
            eprintln!("warning: {w}");
        }
    }
    let packing = Packing::from_sample(&cfg, &sample)?;
    packing.save(&a.out).context("writing the packing")?;
    PassDiagnostics::write_csv(&diag, &sample.diagnostics)
        .context("writing the per-pass diagnostics")?;

    if a.json {
        let line = serde_json::json!({
            "n": packing.n, "phi": packing.phi, "tau": packing.tau, "seed": packing.seed,
            "passes": cfg.passes, "z_c": packing.z_c, "z_py": packing.z_py,
            "diameter": 2.0 * packing.radius, "contacts": packing.contacts.len(),
            "seconds": seconds, "out": a.out, "diagnostics": diag,
            "warnings": packing.generator.warnings, "version": shsdem::io::program_version(),
        });
        println!("{line}");
    } else {
        println!("SHS packing ({})", shsdem::io::program_version());
        println!(
            "  n = {}  phi = {}  tau = {}  seed = {}  passes = {}",
            packing.n,
            shsdem::validate::number(packing.phi),
            shsdem::validate::number(packing.tau),
            packing.seed,
            cfg.passes
        );
        println!(
            "  box = {} m  diameter d = {:.6} m  contacts = {}",
            cfg.box_side,
            2.0 * packing.radius,
            packing.contacts.len()
        );
        match packing.z_py {
            Some(z_py) => println!(
                "  z_c = {:.4}   z_PY = {:.4}   (z_c / z_PY - 1 = {:+.2} %)",
                packing.z_c,
                z_py,
                100.0 * (packing.z_c / z_py - 1.0)
            ),
            None => println!("  z_c = {:.4}   z_PY = none (no PY solution)", packing.z_c),
        }
        println!(
            "  {:.2} s; wrote {} and {}",
            seconds,
            a.out.display(),
            diag.display()
        );
    }
    Ok(())
}

#[derive(Args)]
pub struct PyArgs {
    /// Volume fraction, in (0, 0.7405) (close packing); above 0.5 a warning.
    #[arg(long, allow_negative_numbers = true)]
    pub phi: f64,
    /// Baxter stickiness tau, > 0.
    #[arg(long, allow_negative_numbers = true)]
    pub tau: f64,
}

pub fn run_py(a: PyArgs) -> anyhow::Result<()> {
    let s = py::check_state_point(a.phi, a.tau)?;
    println!("{}", serde_json::to_string_pretty(&s)?);
    Ok(())
}
