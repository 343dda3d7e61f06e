//! Running the cases: in parallel across cases (one solver thread each by
//! default, which beats one case on all threads), packings sampled once and
//! shared, complete cases skipped, failures recorded without stopping the
//! others, and each case run only under its claim, so that processes
//! sharing the directory (a Slurm array, two commands) never run one case
//! twice or remove each other's work. A running case checkpoints itself
//! every [`RESUME_EVERY_STRAIN`]: an interrupted case (Ctrl-C, a Slurm
//! preemption's SIGTERM) continues from there, bit for bit.

use super::config::Case;
use super::record::{CaseId, CaseRecord, Measured};
use super::store::{CaseState, Store, resolved_key};
use crate::analysis::{ReadingOptions, readings};
use crate::error::{Error, Result};
use crate::experiment::{self, CompressionRun, CurveColumns, RunStatus};
use crate::ownership::Holder;
use crate::shs::{self, Packing, SamplerConfig};
use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

/// Relative cost of a case, for the progress estimate: steps scale as
/// strain_max / dt with dt ~ R ~ N^(-1/3) at fixed phi, work per step as N.
pub fn cost(c: &Case) -> f64 {
    let strain = c
        .experiment_params()
        .map(|p| p.compression.strain_max)
        .unwrap_or(0.5);
    (c.n as f64).powf(4.0 / 3.0) * strain
}

/// What the caller sees while a sweep runs (called from worker threads).
pub trait Progress: Sync {
    /// Case `c` started.
    fn started(&self, _c: &Case) {}
    /// Case `c` ended (`ok` false: failed, recorded with its error).
    fn finished(&self, _c: &Case, _ok: bool, _message: &str) {}
    /// Case `c` is `fraction` (0..1) through its compression.
    fn advanced(&self, _c: &Case, _fraction: f64) {}
    /// Case `c` is claimed by another process (`waiting`: this one waits).
    fn busy(&self, _c: &Case, _holder: &Holder, _waiting: bool) {}
    /// Case `c` resumes from the checkpoint of an interrupted run (at
    /// `strain`), or its checkpoint could not be used (`Err`: why).
    fn resumed(&self, _c: &Case, _strain: std::result::Result<f64, String>) {}
}

/// No progress output.
pub struct Quiet;
impl Progress for Quiet {}

/// Outcome counts of a sweep run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SweepOutcome {
    /// Complete before this run (skipped).
    pub skipped: usize,
    /// Run now and complete.
    pub completed: usize,
    /// Run now and failed (recorded).
    pub failed: usize,
    /// Not started because `stop` was set.
    pub not_started: usize,
    /// Claimed by another process still running (left to it).
    pub elsewhere: usize,
}

/// Axial strain between the checkpoints of a running case.
pub const RESUME_EVERY_STRAIN: f64 = 0.05;

/// How a sweep runs its cases besides how many at once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSettings {
    /// What a worker does with a case another process claims.
    pub busy: Busy,
    /// The least wall time between a running case's checkpoints (and
    /// before its first): what an interruption may cost. A checkpoint at
    /// N = 2048 is ~14 MB and written in about a second; every 0.05 strain
    /// it cost 8-16 % of a 17 s two-speed case, so by default a case
    /// shorter than this writes none (measured: 16.4/17.1 s without, 17.8/19.9
    /// s with, alternated).
    pub checkpoint_wall: std::time::Duration,
}

/// The default least wall time between checkpoints.
pub const CHECKPOINT_WALL: std::time::Duration = std::time::Duration::from_secs(120);

impl Default for RunSettings {
    fn default() -> Self {
        Self {
            busy: Busy::Skip,
            checkpoint_wall: CHECKPOINT_WALL,
        }
    }
}

/// How a worker treats a case another live process claims.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Busy {
    /// Leave it to that process (count it as [`SweepOutcome::elsewhere`]).
    #[default]
    Skip,
    /// Wait until that process ends (complete, failed, or gone: then run
    /// it), as the one task of a Slurm array that owns the case must.
    Wait,
}

/// How often a waiting worker looks at a claim again.
const WAIT_POLL: std::time::Duration = std::time::Duration::from_secs(5);

/// One cached packing with its sampling wall time (s), or why it failed.
type PackingCell = OnceLock<std::result::Result<(Packing, f64), String>>;

/// Packings shared between the workers: the first case that needs one
/// samples it (or reads the store's copy), the others wait for it.
#[derive(Default)]
struct Packings {
    map: Mutex<HashMap<String, Arc<PackingCell>>>,
}

/// The order cases start in. Realizations in rounds: every case of the
/// first seed before any of the second, so a sweep stopped early has
/// covered every state point. Within a round the costliest first
/// (largest N, longest strain), so the big cases do not run alone at the
/// end while the other cores idle; ties keep file order.
fn run_order(todo: &mut [&Case], cases: &[Case]) {
    let mut seeds: Vec<u64> = cases.iter().map(|c| c.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let round = |c: &Case| seeds.binary_search(&c.seed).unwrap_or(0);
    // the keys once per case: `cost` parses the case's parameters
    let mut keyed: Vec<(usize, f64, &Case)> =
        todo.iter().map(|&c| (round(c), cost(c), c)).collect();
    keyed.sort_by(|a, b| a.0.cmp(&b.0).then_with(|| b.1.total_cmp(&a.1)));
    for (slot, (_, _, c)) in todo.iter_mut().zip(keyed) {
        *slot = c;
    }
}

/// The next case to start: the first not yet taken whose packing no other
/// worker is sampling now (a worker that took it would only wait), else
/// the first not yet taken; `None` when every case is taken.
fn next_case(todo: &[&Case], taken: &[bool], sampling: impl Fn(&Case) -> bool) -> Option<usize> {
    let mut free = (0..todo.len()).filter(|&k| !taken[k]);
    let first = free.next()?;
    if !sampling(todo[first]) {
        return Some(first);
    }
    Some(free.find(|&k| !sampling(todo[k])).unwrap_or(first))
}

impl Packings {
    /// Whether another worker is sampling (or reading) the packing of `c`
    /// right now.
    fn sampling(&self, c: &Case) -> bool {
        self.map
            .lock()
            .expect("packing map")
            .get(&c.packing_key())
            .is_some_and(|cell| cell.get().is_none())
    }

    /// The cell of the packing of `c`, created empty if no case has asked
    /// for it yet (a worker claims it when it takes the case, so that the
    /// others see it as being sampled from then on).
    fn cell(&self, c: &Case) -> Arc<PackingCell> {
        self.map
            .lock()
            .expect("packing map")
            .entry(c.packing_key())
            .or_default()
            .clone()
    }

    fn get(&self, store: &Store, c: &Case) -> Result<(Packing, f64)> {
        let cell = self.cell(c);
        let r = cell.get_or_init(|| {
            if let Some(p) = store.cached_packing(c).map_err(|e| e.to_string())? {
                return Ok((p, 0.0));
            }
            let t = Instant::now();
            let cfg = SamplerConfig {
                n: c.n,
                phi: c.phi,
                tau: c.tau,
                seed: c.seed,
                passes: c.passes,
                ..Default::default()
            };
            let sample = shs::sample(&cfg, |_| {}).map_err(|e| e.to_string())?;
            let p = Packing::from_sample(&cfg, &sample).map_err(|e| e.to_string())?;
            store.save_packing(c, &p).map_err(|e| e.to_string())?;
            Ok((p, t.elapsed().as_secs_f64()))
        });
        r.clone().map_err(Error::Other)
    }
}

/// The pipeline's progress reports, forwarded to the sweep's as fractions.
struct CaseProgress<'a> {
    case: &'a Case,
    progress: &'a dyn Progress,
    schedule: Option<experiment::compression::Schedule>,
}

impl experiment::Progress for CaseProgress<'_> {
    fn started(
        &mut self,
        _info: &experiment::SpecimenInfo,
        _law: experiment::BondLawKind,
        schedule: &experiment::compression::Schedule,
    ) {
        self.schedule = Some(*schedule);
    }
    fn row(&mut self, row: &experiment::CurveRow) {
        if let Some(s) = &self.schedule {
            self.progress.advanced(self.case, s.progress(row));
        }
    }
}

/// The compression of one case into `dir` by the library pipeline
/// (tables, figures, summary.json) and the measured record.
fn run_compression(
    store: &Store,
    c: &Case,
    packing: &Packing,
    dir: &Path,
    stop: &AtomicBool,
    checkpoint_wall: std::time::Duration,
    progress: &dyn Progress,
) -> Result<(Measured, CompressionRun)> {
    let params = c.experiment_params()?;
    let resume_path = store.resume_path(c);
    let resume = resumable(&resume_path, packing, &params);
    match &resume {
        Some(Ok(cp)) => progress.resumed(c, Ok(cp.strain)),
        Some(Err(why)) => {
            progress.resumed(c, Err(why.clone()));
            let _ = std::fs::remove_file(&resume_path);
        }
        None => {}
    }
    let mut case_progress = CaseProgress {
        case: c,
        progress,
        schedule: None,
    };
    let outcome = experiment::run(
        packing,
        "sweep packing cache",
        &params,
        dir,
        experiment::RunOptions {
            progress: Some(&mut case_progress),
            stop: Some(stop),
            // the case's directory is a staging one: no partial curve
            checkpoint: None,
            checkpoint_file: Some(experiment::CheckpointPlan {
                path: resume_path,
                every_strain: RESUME_EVERY_STRAIN,
                min_wall_interval: Some(checkpoint_wall),
            }),
            resume: resume.and_then(|r| r.ok()),
        },
    )?;
    let info = outcome.summary.specimen.clone();
    let verdicts = (
        outcome.summary.analysis.quasi_static,
        outcome.summary.analysis.warnings.clone(),
    );
    let run = outcome.run;
    let CurveColumns {
        strain,
        stress,
        phi,
        broken,
    } = CurveColumns::of(&run.rows);
    let opts = ReadingOptions {
        strength: params.analysis.strength_options(),
        consolidation: crate::analysis::ConsolidationOptions {
            strain_max: params.analysis.lambda_strain_max,
            ..Default::default()
        },
        ..Default::default()
    };
    let r = readings(&strain, &stress, &phi, &broken, info.phi0, &opts);
    let (status, reason) = match &run.status {
        RunStatus::Completed => ("completed", None),
        RunStatus::Interrupted { reason } => ("interrupted", Some(reason.clone())),
        RunStatus::Unstable { reason } => ("unstable", Some(reason.clone())),
    };
    let v_sphere = 4.0 / 3.0 * std::f64::consts::PI * info.radius.powi(3);
    let phi0_nominal = packing.phi;
    let mut m = Measured {
        status: status.into(),
        reason,
        radius: info.radius,
        bonds: info.bonds,
        height: info.height,
        area: info.area,
        phi0_nominal,
        phi0_wall: info.n as f64 * v_sphere / (info.area * info.height),
        z_c0: info.z_c0,
        z_c_shs: info.z_c_shs,
        z_py: packing.z_py,
        nu_c0: info.nu_c0,
        nu_c0_nominal: info.z_c0 * phi0_nominal,
        nu_c0_shs: info.z_c_shs * phi0_nominal,
        spanning: info.spanning,
        bond_modulus: params.bond.modulus(),
        tensile_strength: params.bond.beam().tensile_strength,
        e_tangent: None,
        e_secant: None,
        e_initial: None,
        sigma_c_sustained: None,
        sigma_c_first_drop: None,
        first_failure: None,
        lambda: None,
        lambda_r2: None,
        convexity: None,
        elastic_regime: false,
        collapse_before_densification: false,
        notes: Vec::new(),
        quasi_static: verdicts.0,
        warnings: Some(verdicts.1),
        strain_reached: run.rows.last().map_or(0.0, |r| r.strain),
        steps: run.steps,
        dt: run.dt,
        sampling_seconds: 0.0,
        compression_seconds: run.wall_seconds,
    };
    if info.spanning {
        m.set_readings(&r);
    } else {
        m.notes
            .push("no bonded cluster spans the platens: E, sigma_c and lambda undefined".into());
    }
    Ok((m, run))
}

/// The checkpoint an interrupted run of the case left, if it continues
/// this case (`Err`: it exists but cannot: why).
fn resumable(
    path: &Path,
    packing: &Packing,
    params: &crate::experiment::ExperimentParams,
) -> Option<std::result::Result<experiment::CompressionCheckpoint, String>> {
    if !path.is_file() {
        return None;
    }
    Some(
        experiment::CompressionCheckpoint::load(path)
            .map_err(|e| e.to_string())
            .and_then(|cp| {
                let mut saved = cp.params.clone();
                saved.solver.threads = params.solver.threads;
                if saved == *params && cp.packing == *packing {
                    Ok(cp)
                } else {
                    Err("it was written for other inputs".into())
                }
            }),
    )
}

/// How one case ended in this process.
#[derive(Debug, Clone, PartialEq)]
enum CaseEnd {
    /// Run and complete.
    Completed,
    /// Run and failed (recorded).
    Failed,
    /// Complete by the time its claim was had (another process ran it).
    DoneBefore,
    /// Claimed by another live process.
    Elsewhere,
}

/// Run one case into the store under its claim. An interrupted
/// compression is not recorded (it continues from its checkpoint next
/// time).
fn run_case(
    store: &Store,
    packings: &Packings,
    c: &Case,
    stop: &AtomicBool,
    settings: RunSettings,
    progress: &dyn Progress,
) -> Result<CaseEnd> {
    let busy = settings.busy;
    let claim = loop {
        match store.claim(c)? {
            Ok(claim) => break claim,
            Err(holder) => {
                progress.busy(c, &holder, busy == Busy::Wait);
                if busy == Busy::Skip {
                    return Ok(CaseEnd::Elsewhere);
                }
                let t = std::time::Instant::now();
                while t.elapsed() < WAIT_POLL {
                    if stop.load(Ordering::Relaxed) {
                        return Err(Error::Other("interrupted".into()));
                    }
                    std::thread::sleep(std::time::Duration::from_millis(100));
                }
            }
        }
    };
    // another process may have completed it since the list was made
    if matches!(store.state(c), CaseState::Done(_)) {
        return Ok(CaseEnd::DoneBefore);
    }
    let staging = store.staging(c)?;
    crate::io::write_json(&staging.join("case.json"), c)?;
    let result = packings.get(store, c).and_then(|(p, secs)| {
        let (mut m, _run) = run_compression(
            store,
            c,
            &p,
            &staging,
            stop,
            settings.checkpoint_wall,
            progress,
        )?;
        m.sampling_seconds = secs;
        Ok(m)
    });
    let program = crate::io::program_version();
    let record = match result {
        Ok(m) if m.status == "interrupted" => {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(Error::Other("interrupted".into()));
        }
        Ok(m) => CaseRecord {
            program,
            case: CaseId::from(c),
            measured: Some(m),
            error: None,
        },
        Err(e) => CaseRecord {
            program,
            case: CaseId::from(c),
            measured: None,
            error: Some(e.to_string()),
        },
    };
    let ok = record.error.is_none();
    if !claim.still_held() {
        // another process took the claim for abandoned (this one was
        // stopped for longer than STALE_AFTER): its result stands
        let _ = std::fs::remove_dir_all(&staging);
        return Ok(CaseEnd::Elsewhere);
    }
    store.commit(c, &staging, &record)?;
    let _ = std::fs::remove_file(store.resume_path(c));
    drop(claim);
    Ok(if ok {
        CaseEnd::Completed
    } else {
        CaseEnd::Failed
    })
}

/// Run the cases that are not complete, `jobs` at a time (0: one per
/// core), the lowest seed of every state point first and within a seed
/// the costliest first (see [`run_order`], [`next_case`]). Stops starting
/// new cases when `stop` is set (running cases stop at their next output
/// row and are not recorded). Cases another process runs are left to it.
pub fn run(
    store: &Store,
    cases: &[Case],
    jobs: usize,
    stop: &AtomicBool,
    progress: &dyn Progress,
) -> Result<SweepOutcome> {
    run_among(
        store,
        cases,
        cases,
        jobs,
        RunSettings::default(),
        stop,
        progress,
    )
}

/// [`run`] for `cases` selected from the sweep's `all` (`--case k`, a Slurm
/// task): a selected case whose twin (same hash) anywhere in `all` is
/// complete is copied from it, not rerun.
pub fn run_among(
    store: &Store,
    all: &[Case],
    cases: &[Case],
    jobs: usize,
    settings: RunSettings,
    stop: &AtomicBool,
    progress: &dyn Progress,
) -> Result<SweepOutcome> {
    let mut out = SweepOutcome::default();
    let mut pending: Vec<&Case> = cases
        .iter()
        .filter(|c| match store.state(c) {
            CaseState::Done(_) => {
                out.skipped += 1;
                false
            }
            _ => true,
        })
        .collect();
    // a case whose twin is complete is copied, not rerun; of twins still
    // to run, only the first runs. Twins: the same resolved inputs (state
    // point, seed, N, passes, validated parameters with defaults filled
    // in), so the variants of several groups that all equal the reference
    // protocol (v0.01, f0.6, rho1e4: other hashes, the tables differ) run
    // once; the hash where the parameters do not resolve.
    let twin_key = |c: &Case| resolved_key(c).unwrap_or_else(|| c.hash.clone());
    let mut first_of: HashMap<String, &Case> = HashMap::new();
    for c in all.iter().chain(cases) {
        if matches!(store.state(c), CaseState::Done(_)) {
            first_of.entry(twin_key(c)).or_insert(c);
        }
    }
    let mut todo: Vec<&Case> = Vec::new();
    let mut twins: Vec<(&Case, String)> = Vec::new();
    for c in pending.drain(..) {
        match first_of.entry(twin_key(c)) {
            Entry::Occupied(e) => twins.push((c, e.key().clone())),
            Entry::Vacant(e) => {
                e.insert(c);
                todo.push(c);
            }
        }
    }
    run_order(&mut todo, cases);
    let jobs = if jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        jobs
    }
    .min(todo.len().max(1));
    let taken = Mutex::new(vec![false; todo.len()]);
    let (done, failed) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let (before, elsewhere) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let fatal: Mutex<Option<Error>> = Mutex::new(None);
    let packings = Packings::default();
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| {
                loop {
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                    let k = {
                        let mut taken = taken.lock().expect("taken");
                        let Some(k) = next_case(&todo, &taken, |c| packings.sampling(c)) else {
                            break;
                        };
                        taken[k] = true;
                        packings.cell(todo[k]);
                        k
                    };
                    let c = todo[k];
                    progress.started(c);
                    match run_case(store, &packings, c, stop, settings, progress) {
                        Ok(CaseEnd::Completed) => {
                            done.fetch_add(1, Ordering::Relaxed);
                            progress.finished(c, true, "");
                        }
                        Ok(CaseEnd::DoneBefore) => {
                            before.fetch_add(1, Ordering::Relaxed);
                            progress.finished(c, true, "");
                        }
                        Ok(CaseEnd::Elsewhere) => {
                            elsewhere.fetch_add(1, Ordering::Relaxed);
                        }
                        Ok(CaseEnd::Failed) => {
                            failed.fetch_add(1, Ordering::Relaxed);
                            let msg = match store.state(c) {
                                CaseState::Failed(e) => e,
                                _ => String::new(),
                            };
                            progress.finished(c, false, &msg);
                        }
                        Err(e) => {
                            if !stop.load(Ordering::Relaxed) {
                                *fatal.lock().expect("fatal") = Some(e);
                                stop.store(true, Ordering::Relaxed);
                            }
                            break;
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = fatal.into_inner().expect("fatal") {
        return Err(e);
    }
    out.completed = done.into_inner();
    out.failed = failed.into_inner();
    out.elsewhere = elsewhere.into_inner();
    let before = before.into_inner();
    out.skipped += before;
    out.not_started = todo.len() - out.completed - out.failed - out.elsewhere - before;
    for (dup, key) in twins {
        let src = first_of[&key];
        match store.state(src) {
            CaseState::Done(r) => {
                let mut r = *r;
                r.case = CaseId::from(dup);
                if store.copy_case(src, dup, &r)? {
                    progress.finished(dup, true, "");
                    out.completed += 1;
                } else {
                    out.elsewhere += 1;
                }
            }
            _ if store.running_elsewhere(src).is_some() => out.elsewhere += 1,
            _ => out.not_started += 1,
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::SweepConfig;

    fn cases() -> Vec<Case> {
        SweepConfig::from_toml_str(
            r#"
[defaults]
seeds = [1, 2]
seating = ["grip", "touch"]
[defaults.params]
compression.strain_max = 0.2
[[group]]
name = "small"
points = [[0.3, 0.13]]
n = 256
[[group]]
name = "large"
points = [[0.3, 0.13]]
n = 1024
"#,
        )
        .unwrap()
        .cases()
        .unwrap()
    }

    #[test]
    fn rounds_by_seed_then_the_costliest_first() {
        let all = cases();
        let mut todo: Vec<&Case> = all.iter().collect();
        run_order(&mut todo, &all);
        let order: Vec<(u64, usize, &str)> = todo
            .iter()
            .map(|c| (c.seed, c.n, c.seating.as_str()))
            .collect();
        assert_eq!(
            order,
            [
                (1, 1024, "grip"),
                (1, 1024, "touch"),
                (1, 256, "grip"),
                (1, 256, "touch"),
                (2, 1024, "grip"),
                (2, 1024, "touch"),
                (2, 256, "grip"),
                (2, 256, "touch"),
            ]
        );
    }

    #[test]
    fn a_worker_skips_a_case_whose_packing_is_being_sampled() {
        let all = cases();
        let mut todo: Vec<&Case> = all.iter().collect();
        run_order(&mut todo, &all);
        let busy = todo[0].packing_key();
        let sampling = |c: &Case| c.packing_key() == busy;
        // the first case is taken and its packing is being sampled: the
        // second (the same packing, touch) waits, the third starts
        let mut taken = vec![false; todo.len()];
        taken[0] = true;
        assert_eq!(next_case(&todo, &taken, sampling), Some(2));
        // nothing else free: take the waiting one rather than idle
        let taken = [true, false, true, true, true, true, true, true];
        assert_eq!(next_case(&todo, &taken, sampling), Some(1));
        assert_eq!(next_case(&todo, &[true; 8], sampling), None);
        // no packing busy: file order
        assert_eq!(next_case(&todo, &[false; 8], |_| false), Some(0));
    }

    #[test]
    fn a_claimed_packing_counts_as_sampling_until_it_is_ready() {
        let all = cases();
        let p = Packings::default();
        assert!(!p.sampling(&all[0]));
        let cell = p.cell(&all[0]);
        assert!(p.sampling(&all[0]));
        // grip and touch of one seed share the packing
        assert!(p.sampling(&all[2]));
        assert!(!p.sampling(&all[1]));
        let _ = cell.set(Err("test".into()));
        assert!(!p.sampling(&all[0]));
    }
}
