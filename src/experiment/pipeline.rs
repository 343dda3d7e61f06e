//! The compression experiment as one call: prepare -> load -> tables ->
//! analyse -> figures -> summary, everything `shsdem compress` does.
//!
//! [`run`] prints nothing, installs no signal handler and returns its
//! errors: progress goes to an optional [`Progress`], a stop request comes
//! in through an optional flag, and the outcome (summary, measurements,
//! files, warnings) is plain data. A sweep can therefore call it from
//! worker threads, one case per thread (each case with its own directory).

use super::checkpoint::{CHECKPOINT_FORMAT, CHECKPOINT_KIND, CompressionCheckpoint};
use super::compression::{
    CompressionRun, CurveRow, LoopState, Observer, Resume, RunStatus, Schedule, compress,
    compress_from,
};
use super::laws::{AnySpecimen, with_specimen};
use super::output::{self, DumpWriter};
use super::params::{BondLawKind, ExperimentParams};
use super::setup::{Member, SpecimenInfo};
use super::summary::{self, PackingInfo, Summary};
use crate::dem::System;
use crate::dem::laws::{BondLaw, ContactLaw};
use crate::error::{Error, Result};
use crate::io::{write_csv, write_json};
use crate::shs::Packing;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// Reports of a running experiment (a progress display). Every method has
/// an empty default.
pub trait Progress {
    /// The specimen is built; the run of `schedule.steps_total` steps
    /// with bond law `law` starts.
    fn started(&mut self, _info: &SpecimenInfo, _law: BondLawKind, _schedule: &Schedule) {}
    /// A row of the curve was measured.
    fn row(&mut self, _row: &CurveRow) {}
    /// The loading ended (the tables, figures and summary follow).
    fn finished(&mut self, _status: &RunStatus) {}
}

/// Default interval of the curve checkpoint (see [`RunOptions::checkpoint`]).
pub const CHECKPOINT_INTERVAL: Duration = Duration::from_secs(20);

/// How to run: where progress goes, what stops the run, how often the
/// curve so far is saved.
pub struct RunOptions<'a> {
    /// Progress reports; `None`: none.
    pub progress: Option<&'a mut (dyn Progress + Send)>,
    /// Checked between chunks of steps: once set, the run ends with status
    /// `interrupted` and its outputs so far. `None`: never stopped.
    pub stop: Option<&'a AtomicBool>,
    /// Rewrite `curve.csv` with the rows so far at the first row after this
    /// much time since the last write, so a killed process still leaves
    /// the curve; `None`: written only at the end.
    pub checkpoint: Option<Duration>,
    /// Write a full checkpoint (to continue the run bit for bit) every so
    /// much strain; `None`: none.
    pub checkpoint_file: Option<CheckpointPlan>,
    /// Continue the run this checkpoint saved (it must come from the same
    /// packing and parameters; [`run_specimen`] checks).
    pub resume: Option<CompressionCheckpoint>,
}

/// Where and how often [`RunOptions::checkpoint_file`] writes.
#[derive(Debug, Clone)]
pub struct CheckpointPlan {
    pub path: PathBuf,
    /// Strain between checkpoints, > 0.
    pub every_strain: f64,
    /// And at least this much wall time since the run started or last
    /// wrote one (a sweep's cases: a checkpoint costs about 1 s per 14 MB
    /// at N = 2048, so a short case writes none); `None`: every
    /// `every_strain`, whatever the time.
    pub min_wall_interval: Option<Duration>,
}

impl Default for RunOptions<'_> {
    fn default() -> Self {
        Self {
            progress: None,
            stop: None,
            checkpoint: Some(CHECKPOINT_INTERVAL),
            checkpoint_file: None,
            resume: None,
        }
    }
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// `summary.json` (its `status` says how the run ended).
    pub summary: Summary,
    /// Everything measured.
    pub run: CompressionRun,
    /// Every file written, `summary.json` last.
    pub files: Vec<PathBuf>,
    /// What went wrong without stopping the run (e.g. plots not written).
    pub warnings: Vec<String>,
}

impl Outcome {
    /// How the run ended.
    pub fn status(&self) -> &RunStatus {
        &self.summary.status
    }
}

/// Compress `packing` (read from `source`, recorded in the summary) with
/// `params` into `dir` (created): the specimen by [`AnySpecimen::prepare`],
/// then [`run_specimen`]. Bad parameters or a bad packing fail before
/// anything is written; an interrupted or unstable run is not an error: it
/// writes every file and says so in the outcome's status.
pub fn run(
    packing: &Packing,
    source: &str,
    params: &ExperimentParams,
    dir: &Path,
    options: RunOptions<'_>,
) -> Result<Outcome> {
    let specimen = AnySpecimen::prepare(packing, params)?;
    run_specimen(specimen, packing, source, params, dir, options)
}

/// [`run`] on a specimen already prepared from `packing` with `params`
/// (e.g. one whose scene was exported to a peer first).
pub fn run_specimen(
    mut specimen: AnySpecimen,
    packing: &Packing,
    source: &str,
    params: &ExperimentParams,
    dir: &Path,
    options: RunOptions<'_>,
) -> Result<Outcome> {
    let info = specimen.info().clone();
    check_step_count(&info, &specimen.schedule(&params.compression), params)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let RunOptions {
        mut progress,
        stop,
        checkpoint,
        checkpoint_file,
        resume,
    } = options;
    if let Some(cp) = &resume {
        // the thread count changes no bit; everything else must match
        let mut saved = cp.params.clone();
        saved.solver.threads = params.solver.threads;
        if saved != *params || cp.packing != *packing {
            return Err(Error::Other(
                "the checkpoint was written by a run of another packing or other parameters; \
                 resume takes both from the checkpoint"
                    .into(),
            ));
        }
    }
    if let Some(p) = progress.as_deref_mut() {
        p.started(
            &info,
            specimen.law(),
            &specimen.schedule(&params.compression),
        );
    }

    // load
    let dump = match params.compression.dump_interval {
        0 => None,
        _ => Some(DumpWriter::create(&dir.join("dump.lammpstrj"))?),
    };
    let next_checkpoint = checkpoint_file.as_ref().map(|plan| {
        let done = resume.as_ref().map_or(0.0, |cp| cp.strain);
        next_checkpoint_after(done, plan.every_strain)
    });
    let mut recorder = Recorder {
        progress,
        curve: dir.join("curve.csv"),
        checkpoint,
        last_checkpoint: Instant::now(),
        dump,
        full: checkpoint_file.map(|plan| FullCheckpoints {
            next: next_checkpoint.unwrap_or(plan.every_strain),
            last: Instant::now(),
            plan,
            packing: packing.clone(),
            source: source.to_string(),
            params: params.clone(),
            error: None,
        }),
    };
    let never = AtomicBool::new(false);
    let stop = stop.unwrap_or(&never);
    let run = with_specimen!(&mut specimen, s => match &resume {
        None => compress(s, params, stop, &mut recorder),
        Some(cp) => {
            let system = serde_json::from_value(cp.system.clone()).map_err(|e| {
                Error::Other(format!(
                    "checkpoint: the solver state is not one of bond law {:?}: {e}",
                    params.bond.law()
                ))
            })?;
            let resume = Resume {
                state: cp.loop_state.clone(),
                system,
            };
            compress_from(s, params, stop, &mut recorder, resume)?
        }
    });
    if let Some(p) = recorder.progress.as_deref_mut() {
        p.finished(&run.status);
    }

    // tables
    let mut files = output::write_tables(dir, &run)?;
    if let Some(d) = recorder.dump.take() {
        files.push(d.finish()?);
    }

    // analyse, figures
    let analysis = summary::analyse(&run, &info, params);
    let mut warnings = Vec::new();
    if let Some(e) = recorder.full.as_ref().and_then(|f| f.error.clone()) {
        warnings.push(format!("checkpoint not written: {e}"));
    }
    match output::write_figures(dir, &run, &analysis) {
        Ok(f) => files.extend(f),
        Err(e) => warnings.push(format!("plots not written: {e}")),
    }

    // summary
    let summary_path = dir.join("summary.json");
    files.push(summary_path.clone());
    let names = files
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    let summary = summary::summarize(
        &run,
        &info,
        analysis,
        PackingInfo::of(packing, source),
        params,
        names,
    );
    write_json(&summary_path, &summary)?;
    Ok(Outcome {
        summary,
        run,
        files,
        warnings,
    })
}

/// Rows within this strain of a checkpoint strain count as at it.
const CHECKPOINT_STRAIN_TOLERANCE: f64 = 1e-12;

/// The first multiple of `every` past `strain` (a row at a multiple, to
/// [`CHECKPOINT_STRAIN_TOLERANCE`], is past it): where the next checkpoint
/// is due, whether a run starts, resumes or has just written one.
fn next_checkpoint_after(strain: f64, every: f64) -> f64 {
    (((strain + CHECKPOINT_STRAIN_TOLERANCE) / every).floor() + 1.0) * every
}

/// The most steps a run may take: 1e9 steps are days even for a few
/// hundred spheres; more means a wall speed, a box or a time step off by
/// orders of magnitude (a run that would never end).
pub const MAX_STEPS: f64 = 1e9;

/// Refuse a schedule of more than [`MAX_STEPS`] steps, with the estimate.
fn check_step_count(
    info: &SpecimenInfo,
    schedule: &Schedule,
    params: &ExperimentParams,
) -> Result<()> {
    let c = &params.compression;
    let steps = c.strain_max * info.height / (c.wall_speed * schedule.dt);
    if steps <= MAX_STEPS {
        return Ok(());
    }
    Err(Error::Other(format!(
        "refusing a run of {steps:.3e} steps (strain_max {} x H0 {:.4e} m / (wall_speed {:.3e} m/s x dt {:.3e} s)): \
         the limit is {MAX_STEPS:.0e} steps; raise the wall speed or check the packing's box and the time step",
        c.strain_max, info.height, c.wall_speed, schedule.dt
    )))
}

/// The loop's observer in a pipeline run: forwards rows to the progress
/// report, checkpoints the curve, writes dump frames and full checkpoints.
struct Recorder<'a> {
    progress: Option<&'a mut (dyn Progress + Send)>,
    curve: PathBuf,
    checkpoint: Option<Duration>,
    last_checkpoint: Instant,
    dump: Option<DumpWriter>,
    full: Option<FullCheckpoints>,
}

/// The full checkpoints of a run: what each file holds besides the state.
struct FullCheckpoints {
    plan: CheckpointPlan,
    /// Strain of the next one.
    next: f64,
    /// When the run started or last wrote one.
    last: Instant,
    packing: Packing,
    source: String,
    params: ExperimentParams,
    /// The first write error (the run goes on; the outcome warns).
    error: Option<String>,
}

impl<B: BondLaw, C: ContactLaw> Observer<B, C> for Recorder<'_> {
    fn row(&mut self, rows: &[CurveRow], _sim: &System<C, B>) {
        if let (Some(p), Some(r)) = (self.progress.as_deref_mut(), rows.last()) {
            p.row(r);
        }
        if self
            .checkpoint
            .is_some_and(|every| self.last_checkpoint.elapsed() > every)
        {
            // best effort: the final write reports errors
            let _ = write_csv(&self.curve, rows);
            self.last_checkpoint = Instant::now();
        }
    }

    fn checkpoint_due(&mut self, row: &CurveRow) -> bool {
        self.full.as_ref().is_some_and(|f| {
            row.strain >= f.next - CHECKPOINT_STRAIN_TOLERANCE
                && f.plan
                    .min_wall_interval
                    .is_none_or(|min| f.last.elapsed() >= min)
        })
    }

    fn checkpoint(&mut self, state: &LoopState, sim: &System<C, B>) {
        let Some(f) = &mut self.full else { return };
        let last = state.rows.last();
        let strain = last.map_or(0.0, |r| r.strain);
        f.next = next_checkpoint_after(strain, f.plan.every_strain);
        f.last = Instant::now();
        let written = serde_json::to_value(sim.save_state())
            .map_err(|e| Error::Other(e.to_string()))
            .and_then(|system| {
                CompressionCheckpoint {
                    kind: CHECKPOINT_KIND.into(),
                    format: CHECKPOINT_FORMAT,
                    checksum: String::new(),
                    program: crate::io::program_version(),
                    packing_source: f.source.clone(),
                    packing: f.packing.clone(),
                    params: f.params.clone(),
                    strain,
                    step: sim.step_count(),
                    loop_state: state.clone(),
                    system,
                }
                .save(&f.plan.path)
            });
        if let (Err(e), None) = (written, &f.error) {
            f.error = Some(e.to_string());
        }
    }

    fn frame(&mut self, sim: &System<C, B>, member: &[Member], packing_index: &[usize]) {
        if let Some(d) = &mut self.dump {
            d.frame(sim, member, packing_index);
        }
    }
}
