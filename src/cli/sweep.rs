//! `shsdem sweep`: run a sweep file's cases (resumable), one of them, or
//! write a Slurm job array for them.

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use shsdem::sweep::{self, Case, CaseState, Progress, Store, SweepConfig};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

#[derive(Clone, Copy, ValueEnum)]
pub enum Emit {
    /// A Slurm job-array script (DIR/sweep.slurm), one task per case.
    Slurm,
}

#[derive(Args)]
pub struct SweepArgs {
    /// Sweep file (TOML: [sweep], [defaults], [[group]]; see docs/sweeps.md).
    pub config: PathBuf,
    /// Output directory (created; cases already complete in it are kept and skipped).
    #[arg(long)]
    pub out: PathBuf,
    /// Cases at once (0 = one per core); each runs on one solver thread unless its parameters say otherwise.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Run only case K (its index in the expanded list; what a Slurm array task does).
    #[arg(long, value_name = "K")]
    pub case: Option<usize>,
    /// Write a job script instead of running.
    #[arg(long, value_enum)]
    pub emit: Option<Emit>,
    /// List the cases and whether each is done, without running anything.
    #[arg(long)]
    pub dry_run: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Another sweep's output directory whose complete cases with the same
    /// hash (same inputs) are copied instead of rerun (repeatable).
    #[arg(long, value_name = "DIR")]
    pub reuse: Vec<PathBuf>,
}

/// The progress bar: cost-weighted fraction of the sweep, cases done/failed.
struct Bar {
    bar: Option<ProgressBar>,
    total_cost: f64,
    done_cost: Mutex<f64>,
    running: Mutex<HashMap<usize, f64>>,
    cost: HashMap<usize, f64>,
    done: AtomicUsize,
    failed: AtomicUsize,
    total: usize,
    quiet: bool,
}

impl Bar {
    fn update(&self) {
        let Some(b) = &self.bar else { return };
        let running = self.running.lock().expect("bar");
        let partial: f64 = running
            .iter()
            .map(|(k, f)| f * self.cost.get(k).copied().unwrap_or(0.0))
            .sum();
        let done = *self.done_cost.lock().expect("bar") + partial;
        b.set_position((1e6 * done / self.total_cost.max(1e-300)) as u64);
        b.set_message(format!(
            "cases {}/{} done, {} failed, {} running",
            self.done.load(Ordering::Relaxed),
            self.total,
            self.failed.load(Ordering::Relaxed),
            running.len()
        ));
    }
    fn say(&self, msg: &str) {
        match &self.bar {
            Some(b) => b.println(msg),
            None if !self.quiet => println!("{msg}"),
            None => {}
        }
    }
}

impl Progress for Bar {
    fn started(&self, c: &Case) {
        self.running.lock().expect("bar").insert(c.index, 0.0);
        self.update();
    }
    fn advanced(&self, c: &Case, fraction: f64) {
        if let Some(f) = self.running.lock().expect("bar").get_mut(&c.index) {
            *f = fraction;
        }
        self.update();
    }
    fn finished(&self, c: &Case, ok: bool, message: &str) {
        self.running.lock().expect("bar").remove(&c.index);
        *self.done_cost.lock().expect("bar") += self.cost.get(&c.index).copied().unwrap_or(0.0);
        if ok {
            self.done.fetch_add(1, Ordering::Relaxed);
        } else {
            self.failed.fetch_add(1, Ordering::Relaxed);
            self.say(&format!(
                "case {} ({}) failed: {message}",
                c.index,
                c.label()
            ));
        }
        self.update();
    }
}

pub fn run(a: SweepArgs) -> anyhow::Result<()> {
    let (cfg, text) = SweepConfig::load(&a.config)?;
    let all = cfg.cases()?;
    let cases: Vec<Case> = match a.case {
        Some(k) if k >= all.len() => bail!(
            "--case {k}: the sweep has {} cases (valid: 0 to {})",
            all.len(),
            all.len() - 1
        ),
        Some(k) => vec![all[k].clone()],
        None => all.clone(),
    };
    if a.dry_run {
        let store = a.out.exists().then(|| Store::open(&a.out)).transpose()?;
        for c in &cases {
            let state = match store.as_ref().map(|s| s.state(c)) {
                Some(CaseState::Done(_)) => "done",
                Some(CaseState::Failed(_)) => "failed",
                _ => "todo",
            };
            println!("{:>5}  {:<6}  {}  {}", c.index, state, c.group, c.label());
        }
        println!("{} cases", cases.len());
        return Ok(());
    }
    let store = Store::open(&a.out)?;
    sweep::write_manifest(&store, &a.config, &text, &cfg, &all)?;
    if let Some(Emit::Slurm) = a.emit {
        let exe = std::env::current_exe().context("locating the shsdem binary")?;
        let script = sweep::slurm_script(&exe, &a.config, &a.out, &cfg.sweep.name, all.len());
        let dst = a.out.join("sweep.slurm");
        std::fs::create_dir_all(a.out.join("slurm"))?;
        shsdem::io::write_atomic(&dst, script.as_bytes())?;
        println!(
            "wrote {} ({} array tasks); submit with: sbatch {}",
            dst.display(),
            all.len(),
            dst.display()
        );
        return Ok(());
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let s = stop.clone();
        let _ = ctrlc::set_handler(move || s.store(true, Ordering::Relaxed));
    }
    for other in &a.reuse {
        let n = store
            .import_from(other, &cases)
            .with_context(|| format!("--reuse {}", other.display()))?;
        if !a.quiet {
            println!(
                "{n} complete cases with the same inputs copied from {}",
                other.display()
            );
        }
    }
    let cost: HashMap<usize, f64> = cases.iter().map(|c| (c.index, sweep::cost(c))).collect();
    let pending: Vec<&Case> = cases
        .iter()
        .filter(|c| !matches!(store.state(c), CaseState::Done(_)))
        .collect();
    let total_cost: f64 = pending.iter().map(|c| cost[&c.index]).sum();
    let quiet = a.quiet;
    let bar = (!quiet && !pending.is_empty()).then(|| {
        let b = ProgressBar::new(1_000_000);
        b.set_style(
            ProgressStyle::with_template(
                "[{elapsed_precise}] {bar:30} {percent:>3}% ETA {eta_precise} {msg}",
            )
            .expect("valid template"),
        );
        b
    });
    let progress = Bar {
        bar,
        total_cost,
        done_cost: Mutex::new(0.0),
        running: Mutex::new(HashMap::new()),
        cost,
        done: AtomicUsize::new(0),
        failed: AtomicUsize::new(0),
        total: pending.len(),
        quiet,
    };
    let jobs = match (a.case, a.jobs) {
        (Some(_), _) => 1,
        (None, 0) => std::thread::available_parallelism().map_or(1, |n| n.get()),
        (None, j) => j,
    };
    if !quiet {
        println!(
            "sweep '{}': {} cases, {} complete already, {} to run, {} at a time; outputs in {}",
            cfg.sweep.name,
            cases.len(),
            cases.len() - pending.len(),
            pending.len(),
            jobs.min(pending.len().max(1)),
            a.out.display()
        );
    }
    let t0 = std::time::Instant::now();
    let out = sweep::run_among(&store, &all, &cases, jobs, &stop, &progress)?;
    if let Some(b) = &progress.bar {
        b.finish_and_clear();
    }
    if !quiet {
        println!(
            "{} run now, {} failed, {} skipped (complete before), {} not started; {:.1} s",
            out.completed,
            out.failed,
            out.skipped,
            out.not_started,
            t0.elapsed().as_secs_f64()
        );
    }
    if stop.load(Ordering::Relaxed) {
        bail!(
            "sweep interrupted: {} cases not finished; run the same command again to continue",
            out.not_started
        );
    }
    if out.failed > 0 {
        bail!(
            "{} of {} cases failed (their errors are in their record.json; they are retried by the next run)",
            out.failed,
            cases.len()
        );
    }
    Ok(())
}
