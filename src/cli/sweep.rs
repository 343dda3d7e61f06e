//! `shsdem sweep`: run a sweep file's cases (resumable), one of them, or
//! write a Slurm job array for them.

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use shsdem::ownership::Holder;
use shsdem::sweep::{self, Busy, Case, CaseState, Progress, Store, SweepConfig};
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
    /// Write a job script instead of running (its tasks are the cases not yet complete).
    #[arg(long, value_enum)]
    pub emit: Option<Emit>,
    /// With --emit slurm: a site option written as `#SBATCH --KEY=VALUE` (repeatable: time, mem, account, partition, qos, constraint, ...).
    #[arg(long, value_name = "KEY=VALUE", requires = "emit")]
    pub sbatch: Vec<String>,
    /// With --emit slurm: also a job that runs `shsdem report DIR` when the array has ended (submit both with DIR/submit.sh).
    #[arg(long, requires = "emit")]
    pub then_report: bool,
    /// List the cases and whether each is done, without running anything.
    #[arg(long)]
    pub dry_run: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Least wall time (minutes) between a running case's checkpoints, and before its first: what an interruption may cost (0: every 0.05 strain).
    #[arg(long, value_name = "MINUTES", default_value_t = 2.0)]
    pub checkpoint_minutes: f64,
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
            // above the bar; printed also where the bar is hidden (no terminal)
            Some(b) => b.suspend(|| println!("{msg}")),
            None if !self.quiet => println!("{msg}"),
            None => {}
        }
    }
    /// A line that must reach the log whatever the terminal and `--quiet`
    /// (a failed case): on stderr, above the bar when there is one.
    fn warn(&self, msg: &str) {
        match &self.bar {
            Some(b) => b.suspend(|| eprintln!("{msg}")),
            None => eprintln!("{msg}"),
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
            self.warn(&format!(
                "case {} ({}) failed: {message}",
                c.index,
                c.label()
            ));
        }
        self.update();
    }
    fn busy(&self, c: &Case, holder: &Holder, waiting: bool) {
        let what = if waiting {
            "waiting for it to end"
        } else {
            // not this process's to run: off the bar's count
            self.running.lock().expect("bar").remove(&c.index);
            *self.done_cost.lock().expect("bar") += self.cost.get(&c.index).copied().unwrap_or(0.0);
            self.update();
            "left to it"
        };
        self.say(&format!(
            "case {} ({}) is being run by {holder}: {what}",
            c.index,
            c.label()
        ));
    }
    fn resumed(&self, c: &Case, strain: Result<f64, String>) {
        match strain {
            Ok(e) => self.say(&format!(
                "case {} ({}) continues from its checkpoint at strain {e:.4}",
                c.index,
                c.label()
            )),
            Err(why) => self.warn(&format!(
                "case {} ({}): its checkpoint is not used ({why}); the case starts again",
                c.index,
                c.label()
            )),
        }
    }
}

pub fn run(a: SweepArgs) -> anyhow::Result<()> {
    if !(a.checkpoint_minutes.is_finite() && (0.0..=1e6).contains(&a.checkpoint_minutes)) {
        bail!(
            "--checkpoint-minutes {}: must be in [0, 1e6] minutes (0: a checkpoint every 0.05 strain)",
            a.checkpoint_minutes
        );
    }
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
        // reads only: a dry run beside running processes changes nothing
        let store = a
            .out
            .exists()
            .then(|| Store::open_read(&a.out))
            .transpose()?;
        for c in &cases {
            let state = match store.as_ref().map(|s| (s.state(c), s.running_elsewhere(c))) {
                Some((CaseState::Done(_), _)) => "done",
                Some((_, Some(_))) => "running",
                Some((CaseState::Failed(_), _)) => "failed",
                _ => "todo",
            };
            println!("{:>5}  {:<6}  {}  {}", c.index, state, c.group, c.label());
        }
        println!("{} cases", cases.len());
        return Ok(());
    }
    let store = Store::open(&a.out)?;
    let adopted = store.adopt(&all)?;
    if adopted > 0 && !a.quiet {
        println!(
            "{adopted} case directories named by an earlier version (by index) renamed to group-label-hash"
        );
    }
    sweep::write_manifest(&store, &a.config, &text, &cfg, &all)?;
    if let Some(Emit::Slurm) = a.emit {
        let site = a
            .sbatch
            .iter()
            .map(|o| sweep::slurm::site_option(o))
            .collect::<Result<Vec<_>, _>>()?;
        let todo: Vec<usize> = all
            .iter()
            .filter(|c| !matches!(store.state(c), CaseState::Done(_)))
            .map(|c| c.index)
            .collect();
        if todo.is_empty() {
            println!(
                "all {} cases are complete in {}: nothing to submit (shsdem report {})",
                all.len(),
                a.out.display(),
                sweep::slurm::shell_quote(&a.out)
            );
            return Ok(());
        }
        let plan = sweep::slurm::SlurmPlan {
            exe: std::env::current_exe().context("locating the shsdem binary")?,
            out: a.out.clone(),
            name: cfg.sweep.name.clone(),
            cases: todo,
            site,
            then_report: a.then_report,
        };
        let files = plan.write(&text)?;
        println!(
            "wrote {} ({} array tasks of {} cases; the tasks read the frozen copy {}); submit with: {}",
            files.array.display(),
            plan.cases.len(),
            all.len(),
            files.frozen.display(),
            files.submit_hint()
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
    // a Slurm task owns its case: it waits for another process running it
    // rather than end before the case is complete
    let busy = if a.case.is_some() {
        Busy::Wait
    } else {
        Busy::Skip
    };
    let settings = sweep::RunSettings {
        busy,
        checkpoint_wall: std::time::Duration::from_secs_f64(a.checkpoint_minutes * 60.0),
    };
    let out = sweep::run_among(&store, &all, &cases, jobs, settings, &stop, &progress)?;
    if let Some(b) = &progress.bar {
        b.finish_and_clear();
    }
    if !quiet {
        println!(
            "{} run now, {} failed, {} skipped (complete before), {} not started, {} running in other processes; {:.1} s",
            out.completed,
            out.failed,
            out.skipped,
            out.not_started,
            out.elsewhere,
            t0.elapsed().as_secs_f64()
        );
    }
    if out.elsewhere > 0 {
        progress.warn(&format!(
            "{} cases are being run by other processes sharing {}; they are theirs to finish \
             (`shsdem sweep ... --dry-run` shows them as running)",
            out.elsewhere,
            a.out.display()
        ));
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
