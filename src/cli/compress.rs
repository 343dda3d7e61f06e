//! `shsdem compress` and `shsdem demo`: parse the options, call
//! [`shsdem::experiment::run`], print.

use super::output_dir::Staged;
use anyhow::bail;
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use shsdem::experiment::{
    self, Accuracy, BondLawKind, BondParams, CONSOLIDATION_RAMP_STRAIN, Consolidation, CurveRow,
    ExperimentParams, Outcome, Progress, RunStatus, Schedule, Seating, SpecimenInfo, Summary,
    Until,
};
use shsdem::shs::{self, Packing, SamplerConfig};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

#[derive(Clone, Copy, ValueEnum)]
pub enum SeatingArg {
    /// Platens grip the spheres the box faces cut (no toe; default).
    Grip,
    /// Walls touch the lowest and highest sphere (PFC-like; convex toe).
    Touch,
}

impl From<SeatingArg> for Seating {
    fn from(s: SeatingArg) -> Self {
        match s {
            SeatingArg::Grip => Seating::Grip,
            SeatingArg::Touch => Seating::Touch,
        }
    }
}

/// When a run ends ([`Until`]).
#[derive(Clone, Copy, ValueEnum)]
pub enum UntilArg {
    /// At --strain-max (the paper's protocol; default).
    StrainMax,
    /// As soon as sigma_c is established (E and sigma_c as a full run gives them; no lambda); --strain-max stays the cap.
    Failure,
}

impl From<UntilArg> for Until {
    fn from(u: UntilArg) -> Self {
        match u {
            UntilArg::StrainMax => Until::StrainMax,
            UntilArg::Failure => Until::Failure,
        }
    }
}

/// Loading presets ([`Accuracy`]).
#[derive(Clone, Copy, ValueEnum)]
pub enum AccuracyArg {
    /// The paper's protocol: 0.01 m/s, dt factor 0.6, to --strain-max.
    Paper,
    /// 0.02 m/s, dt factor 0.9, stopped at failure: E within 0.4 %, sigma_c within 2.6 % at (0.3, 0.13), 3x fewer steps, no lambda; not quasi-static in loose states (phi0 = 0.2: E off by ~9 %, the run warns): use paper there.
    Fast,
    /// 0.01 m/s to sigma_c, then a ramp to 0.2 m/s to --strain-max, dt factor 0.9: E, sigma_c and lambda at every state point (phi0 = 0.2 included); against the paper's protocol over its 13 state points E median 0.15 %, first failure 0.45 %, lambda 5.2 %, 4.7x fewer steps to 0.5 (median; 1.5-7.8).
    TwoSpeed,
}

impl From<AccuracyArg> for Accuracy {
    fn from(a: AccuracyArg) -> Self {
        match a {
            AccuracyArg::Paper => Accuracy::Paper,
            AccuracyArg::Fast => Accuracy::Fast,
            AccuracyArg::TwoSpeed => Accuracy::TwoSpeed,
        }
    }
}

/// The bond laws on the command line ([`BondLawKind`]).
#[derive(Clone, Copy, ValueEnum)]
pub enum BondLawArg {
    /// PFC parallel bond (the paper's model, Eqs. 4-5): the default.
    Pfc,
    /// LAMMPS `bond_style bpm/rotational` (total formulation, summed
    /// breaking criterion): runs the same physics as LAMMPS BPM.
    Bpm,
    /// A harmonic central spring per bond, no failure: what LIGGGHTS and
    /// Debian's LAMMPS run.
    Central,
}

impl From<BondLawArg> for BondLawKind {
    fn from(b: BondLawArg) -> Self {
        match b {
            BondLawArg::Pfc => BondLawKind::Pfc,
            BondLawArg::Bpm => BondLawKind::Bpm,
            BondLawArg::Central => BondLawKind::Central,
        }
    }
}

/// Options shared by `compress` and `demo`.
#[derive(Args)]
pub struct RunOptions {
    /// Final axial strain, in (0, 0.95] [default: 0.7 for compress and export, 0.5 for demo, 0.2 for validate --peer lammps, 0.1 for the central-spring peers].
    #[arg(long, allow_negative_numbers = true)]
    pub strain_max: Option<f64>,
    /// Speed of the top wall, m/s, > 0 (it moves down) [default: 0.01].
    #[arg(long, allow_negative_numbers = true)]
    pub wall_velocity: Option<f64>,
    /// Parameter file (TOML: [material], [contact], [bond], [solver], [compression], [analysis]); flags override it.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Platen rule.
    #[arg(long, value_enum)]
    pub seating: Option<SeatingArg>,
    /// When the run ends [default: strain-max].
    #[arg(long, value_enum)]
    pub until: Option<UntilArg>,
    /// Loading preset (wall speed, dt factor, end rule) over the parameter file; the individual flags override it.
    #[arg(long, value_enum)]
    pub accuracy: Option<AccuracyArg>,
    /// Time-step factor f in dt = f min sqrt(m / sum k).
    #[arg(long, allow_negative_numbers = true)]
    pub dt_factor: Option<f64>,
    /// Once sigma_c is established, speed the platen up to this speed (m/s, at least the wall speed; ramped over 0.02 of strain) for the consolidation (lambda) to --strain-max; E and sigma_c are the one-speed run's bit for bit. Runs to --strain-max (it overrides the fast preset's end at failure).
    #[arg(long, value_name = "M_PER_S", allow_negative_numbers = true)]
    pub consolidation_speed: Option<f64>,
    /// Start from rest: the platen accelerates at a constant rate and reaches the wall speed after this axial strain (in (0, --strain-max)); without it the platen starts at full speed (the paper's).
    #[arg(long, value_name = "STRAIN", allow_negative_numbers = true)]
    pub start_ramp: Option<f64>,
    /// Rayon threads (0 = all cores, at most 1024). Results do not depend on it.
    #[arg(long, value_parser = parse_threads)]
    pub threads: Option<usize>,
    /// Strain between rows of curve.csv.
    #[arg(long)]
    pub output_interval: Option<f64>,
    /// Strains at which bond stresses are written (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub bond_stress_at: Option<Vec<f64>>,
    /// Write dump.lammpstrj (OVITO-readable) every K steps.
    #[arg(long, value_name = "K")]
    pub dump_every: Option<u64>,
    /// Bond law: pfc (the paper's parallel bond), bpm (LAMMPS bpm/rotational), central (harmonic spring, no failure).
    #[arg(long, value_enum)]
    pub bond_law: Option<BondLawArg>,
    /// bpm only: LAMMPS's `smooth yes` (loads scaled by 1 - B^4 before breaking).
    #[arg(long)]
    pub bond_smooth: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

impl RunOptions {
    /// The bond law the user chose (a flag, or a parameter file, which
    /// always names one), `None` when neither was given.
    pub fn chosen_law(&self, params: &ExperimentParams) -> Option<BondLawKind> {
        (self.bond_law.is_some() || self.params.is_some()).then_some(params.bond.law())
    }
}

#[derive(Args)]
pub struct CompressArgs {
    /// Packing file written by `shsdem pack` (not with --resume, which takes it from the checkpoint).
    #[arg(required_unless_present = "resume", conflicts_with = "resume")]
    pub packing: Option<PathBuf>,
    /// Output directory: the run writes beside it and replaces it as a whole when the run ends (completed, interrupted or unstable); a killed run leaves it as it was.
    #[arg(long)]
    pub out: PathBuf,
    /// Write a checkpoint, OUT.checkpoint.json, every STRAIN of axial strain (> 0): the full solver state and the outputs so far; `--resume` continues from it bit for bit. It stays after the run.
    #[arg(long, value_name = "STRAIN", allow_negative_numbers = true)]
    pub checkpoint_every: Option<f64>,
    /// Continue the run a checkpoint saved (packing and parameters come from it; only --threads, --quiet and --checkpoint-every may be given). The curve, events and readings are those of the uninterrupted run.
    #[arg(long, value_name = "CHECKPOINT.json")]
    pub resume: Option<PathBuf>,
    #[command(flatten)]
    pub run: RunOptions,
}

/// `--threads N`: a count in [0, `shsdem::dem::params::MAX_THREADS`] (0 = all cores).
fn parse_threads(text: &str) -> Result<usize, String> {
    use shsdem::dem::params::MAX_THREADS;
    match text.parse::<usize>() {
        Ok(n) if n <= MAX_THREADS => Ok(n),
        _ => Err(format!(
            "must be a count in [0, {MAX_THREADS}] (0 = all cores; results do not depend on it)"
        )),
    }
}

/// Where `--checkpoint-every` writes: `OUT.checkpoint.json` beside the
/// output directory (which is replaced as a whole at the end).
pub fn checkpoint_path(out: &Path) -> PathBuf {
    let mut name = out
        .file_name()
        .map_or_else(|| "run".into(), |n| n.to_os_string());
    name.push(".checkpoint.json");
    out.with_file_name(name)
}

/// The flags that set parameters, named as the user typed them, when
/// given (refused with --resume).
pub(super) fn parameter_flags(o: &RunOptions) -> Vec<&'static str> {
    [
        ("--strain-max", o.strain_max.is_some()),
        ("--wall-velocity", o.wall_velocity.is_some()),
        ("--params", o.params.is_some()),
        ("--seating", o.seating.is_some()),
        ("--until", o.until.is_some()),
        ("--accuracy", o.accuracy.is_some()),
        ("--dt-factor", o.dt_factor.is_some()),
        ("--output-interval", o.output_interval.is_some()),
        ("--bond-stress-at", o.bond_stress_at.is_some()),
        ("--dump-every", o.dump_every.is_some()),
        ("--bond-law", o.bond_law.is_some()),
        ("--bond-smooth", o.bond_smooth),
    ]
    .into_iter()
    .filter_map(|(name, given)| given.then_some(name))
    .collect()
}

#[derive(Args)]
pub struct DemoArgs {
    /// Output directory (replaced as a whole when the run ends, as for compress).
    #[arg(long, default_value = "demo")]
    pub out: PathBuf,
    /// Spheres of the built-in packing (phi = 0.3, tau = 0.13, seed 1).
    #[arg(long, default_value_t = DEMO_N)]
    pub n: usize,
    #[command(flatten)]
    pub run: RunOptions,
}

/// The demo's default size (a run of well under a minute on two cores).
pub const DEMO_N: usize = 1024;
/// The demo's default final strain (the lambda fit needs the curve to 0.5).
pub const DEMO_STRAIN: f64 = 0.5;

/// The experiment parameters of the options: the parameter file (or the
/// defaults with `default_strain`), the flags over it, validated.
pub fn params_from(o: &RunOptions, default_strain: f64) -> anyhow::Result<ExperimentParams> {
    let mut p = match &o.params {
        Some(f) => ExperimentParams::from_toml_file(f)?,
        None => {
            let mut p = ExperimentParams::default();
            p.compression.strain_max = default_strain;
            p
        }
    };
    if let Some(a) = o.accuracy {
        Accuracy::from(a).apply(&mut p);
    }
    if let Some(v) = o.strain_max {
        p.compression.strain_max = v;
    }
    if let Some(v) = o.wall_velocity {
        p.compression.wall_speed = v;
    }
    if let Some(s) = o.seating {
        p.compression.seating = s.into();
    }
    if let Some(u) = o.until {
        p.compression.until = u.into();
    }
    if let Some(r) = o.start_ramp {
        p.compression.start_ramp_strain = Some(r);
    }
    if let Some(v) = o.consolidation_speed {
        let ramp = p
            .compression
            .consolidation
            .map_or(CONSOLIDATION_RAMP_STRAIN, |c| c.ramp_strain);
        p.compression.consolidation = Some(Consolidation {
            speed: v,
            ramp_strain: ramp,
        });
        if o.until.is_none() {
            p.compression.until = Until::StrainMax;
        }
    }
    if let Some(v) = o.dt_factor {
        p.solver.dt_factor = v;
        p.solver.dt = None;
    }
    if let Some(v) = o.threads {
        p.solver.threads = v;
    }
    if let Some(v) = o.output_interval {
        p.compression.output_strain_interval = v;
    }
    if let Some(v) = &o.bond_stress_at {
        p.compression.bond_stress_strains = v.clone();
    }
    if let Some(v) = o.dump_every {
        p.compression.dump_interval = v;
    }
    if let Some(v) = o.bond_law {
        p.bond = p.bond.with_law(v.into());
    }
    if o.bond_smooth {
        match &mut p.bond {
            BondParams::Bpm(b) => b.smooth = true,
            other => {
                bail!(
                    "--bond-smooth applies to the bpm bond law only (this run's is {}): \
                     add --bond-law bpm or leave --bond-smooth out",
                    other.law().name()
                );
            }
        }
    }
    p.validate()?;
    Ok(p)
}

/// Resolution of the progress bar (by strain).
const PROGRESS_TICKS: u64 = 10_000;

/// The terminal's view of a run: the specimen line, a progress bar
/// (unless quiet), and the stop flag Ctrl-C sets.
pub struct Terminal {
    bar: Option<ProgressBar>,
    started: Instant,
    n: usize,
    schedule: Option<Schedule>,
    stop: Arc<AtomicBool>,
}

impl Terminal {
    /// A progress display; Ctrl-C from now on asks the run to stop.
    pub fn new(quiet: bool) -> Self {
        let bar = (!quiet).then(|| {
            let b = ProgressBar::new(1);
            b.set_style(
                ProgressStyle::with_template("[{elapsed_precise}] {bar:30} {percent:>3}% {msg}")
                    .expect("valid template"),
            );
            b
        });
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        // one handler per process (a second cannot be installed, and no
        // command runs two experiments); ignore that error
        let _ = ctrlc::set_handler(move || s.store(true, Ordering::Relaxed));
        Self {
            bar,
            started: Instant::now(),
            n: 0,
            schedule: None,
            stop,
        }
    }

    /// The flag Ctrl-C sets.
    pub fn stop(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }
}

impl Progress for Terminal {
    fn started(&mut self, info: &SpecimenInfo, law: BondLawKind, schedule: &Schedule) {
        println!(
            "specimen: bond law {}, N = {}, R = {:.4e} m, seating {:?}, H0 = {:.4} m, phi0 = {:.4}, bonds {} \
             (z_c0 = {:.3}; SHS z_c = {:.3}), nu_c0 = {:.3}, grips {}/{}, spanning cluster: {}",
            law.name(),
            info.n,
            info.radius,
            info.seating,
            info.height,
            info.phi0,
            info.bonds,
            info.z_c0,
            info.z_c_shs,
            info.nu_c0,
            info.grip_bottom,
            info.grip_top,
            if info.spanning { "yes" } else { "NO" }
        );
        if !info.spanning {
            eprintln!(
                "warning: no bonded cluster spans the platens; E, sigma_c and lambda will be reported as undefined"
            );
        }
        self.n = info.n;
        self.started = Instant::now();
        self.schedule = Some(*schedule);
        if let Some(b) = &self.bar {
            b.set_length(PROGRESS_TICKS);
        }
    }

    fn row(&mut self, r: &CurveRow) {
        if let (Some(b), Some(s)) = (&self.bar, &self.schedule) {
            b.set_position((s.progress(r) * PROGRESS_TICKS as f64) as u64);
            let el = self.started.elapsed().as_secs_f64();
            let ns = el * 1e9 / (r.step.max(1) as f64 * self.n as f64);
            b.set_message(format!(
                "strain {:.4}  stress {:.4e} Pa  z_c {:.3}  broken {}  {:.0} ns/particle-step",
                r.strain,
                r.stress,
                r.z_c,
                r.broken(),
                ns
            ));
        }
    }

    fn finished(&mut self, _status: &RunStatus) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// The checkpoints of a run: where and how often to write them, and the
/// one it continues (none for the demo).
#[derive(Default)]
struct Checkpoints {
    plan: Option<experiment::CheckpointPlan>,
    resume: Option<experiment::CompressionCheckpoint>,
}

/// Compress `packing` into the staging directory on the terminal, replace
/// `--out` with it, print the result; an interrupted or unstable run has
/// written every file and is an error.
fn run_on_terminal(
    packing: &Packing,
    source: &str,
    params: &ExperimentParams,
    staged: Staged,
    out: &Path,
    quiet: bool,
    checkpoints: Checkpoints,
) -> anyhow::Result<Outcome> {
    let Checkpoints { plan, resume } = checkpoints;
    let mut terminal = Terminal::new(quiet);
    let stop = terminal.stop();
    let outcome = experiment::run(
        packing,
        source,
        params,
        staged.dir(),
        experiment::RunOptions {
            progress: Some(&mut terminal),
            stop: Some(&stop),
            checkpoint_file: plan,
            resume,
            ..Default::default()
        },
    )?;
    staged.commit()?;
    report(&outcome, out)?;
    Ok(outcome)
}

/// Print a finished run (warnings, summary); an error when it stopped early.
pub fn report(outcome: &Outcome, dir: &Path) -> anyhow::Result<()> {
    for w in &outcome.warnings {
        eprintln!("warning: {w}");
    }
    let s = &outcome.summary;
    print_summary(s, dir);
    match &s.status {
        RunStatus::Completed => Ok(()),
        RunStatus::Interrupted { reason } | RunStatus::Unstable { reason } => bail!(
            "run stopped at strain {:.4}: {reason}; the outputs so far are in {}",
            s.strain_reached,
            dir.display()
        ),
    }
}

fn fmt_opt(v: Option<f64>, unit: &str) -> String {
    match v {
        Some(x) => format!("{x:.4e}{unit}"),
        None => "undefined".into(),
    }
}

fn print_summary(s: &Summary, dir: &Path) {
    println!(
        "{} steps, dt = {:.3e} s, {:.1} s wall, {:.0} ns per particle-step",
        s.steps, s.dt, s.wall_seconds, s.ns_per_particle_step
    );
    println!(
        "E       = {}   (paper's fit at nu_c0 = {:.3}: {:.4e} Pa)",
        fmt_opt(s.e, " Pa"),
        s.nu_c0,
        s.paper_prediction.e
    );
    println!(
        "sigma_c = {}   at strain {}   (paper's fit: {:.4e} Pa)",
        fmt_opt(s.sigma_c, " Pa"),
        s.strain_c.map_or("-".into(), |x| format!("{x:.4}")),
        s.paper_prediction.sigma_c
    );
    println!(
        "lambda  = {}   (R^2 = {}; paper: ~0.5)",
        s.lambda.map_or("undefined".into(), |x| format!("{x:.4}")),
        s.lambda_r2.map_or("-".into(), |x| format!("{x:.4}"))
    );
    println!("{}", s.known_gap.line());
    for n in &s.analysis.notes {
        println!("note: {n}");
    }
    println!(
        "wrote {} (plot: {})",
        dir.join("summary.json").display(),
        dir.join("stress_strain.png").display()
    );
}

pub fn run(a: CompressArgs) -> anyhow::Result<()> {
    let plan = match a.checkpoint_every {
        None => None,
        Some(e) if e.is_finite() && e > 0.0 => Some(experiment::CheckpointPlan {
            path: checkpoint_path(&a.out),
            every_strain: e,
            min_wall_interval: None,
        }),
        Some(e) => bail!("--checkpoint-every {e}: must be a strain > 0 (e.g. 0.05)"),
    };
    let (packing, source, params, resume) = match &a.resume {
        Some(file) => {
            let flags = parameter_flags(&a.run);
            if !flags.is_empty() {
                bail!(
                    "--resume continues the run as its checkpoint set it up (packing and parameters); \
                     {} cannot change it (only --threads, --quiet and --checkpoint-every may be given)",
                    flags.join(", ")
                );
            }
            let cp = experiment::CompressionCheckpoint::load(file)?;
            let mut params = cp.params.clone();
            if let Some(t) = a.run.threads {
                // results do not depend on the thread count
                params.solver.threads = t;
            }
            println!(
                "resuming {} at strain {:.4} (step {}), written by {}",
                cp.packing_source, cp.strain, cp.step, cp.program
            );
            if params.compression.dump_interval > 0 {
                eprintln!(
                    "note: dump.lammpstrj of the resumed run holds the frames from strain {:.4} on",
                    cp.strain
                );
            }
            (
                cp.packing.clone(),
                cp.packing_source.clone(),
                params,
                Some(cp),
            )
        }
        None => {
            let params = params_from(&a.run, ExperimentParams::default().compression.strain_max)?;
            let file = a
                .packing
                .as_ref()
                .expect("clap requires PACKING without --resume");
            (
                Packing::load(file)?,
                file.display().to_string(),
                params,
                None,
            )
        }
    };
    let staged = Staged::begin(&a.out)?;
    run_on_terminal(
        &packing,
        &source,
        &params,
        staged,
        &a.out,
        a.run.quiet,
        Checkpoints { plan, resume },
    )?;
    Ok(())
}

pub fn run_demo(a: DemoArgs) -> anyhow::Result<()> {
    let params = params_from(&a.run, DEMO_STRAIN)?;
    let cfg = SamplerConfig {
        n: a.n,
        phi: 0.3,
        tau: 0.13,
        seed: 1,
        ..Default::default()
    };
    println!(
        "demo: sampling an SHS packing (N = {}, phi = 0.3, tau = 0.13, seed 1, {} passes), then compressing it to strain {}",
        cfg.n, cfg.passes, params.compression.strain_max
    );
    let staged = Staged::begin(&a.out)?;
    let t0 = Instant::now();
    let sample = shs::sample(&cfg, |_| {})?;
    let packing = Packing::from_sample(&cfg, &sample)?;
    packing.save(&staged.dir().join("packing.json"))?;
    println!(
        "packing: z_c = {:.3} (PY {:.3}), {:.1} s; saved with the run as {}",
        packing.z_c,
        packing.z_py.unwrap_or(f64::NAN),
        t0.elapsed().as_secs_f64(),
        a.out.join("packing.json").display()
    );
    run_on_terminal(
        &packing,
        "built-in (demo)",
        &params,
        staged,
        &a.out,
        a.run.quiet,
        Checkpoints::default(),
    )?;
    println!("demo done in {:.1} s", t0.elapsed().as_secs_f64());
    Ok(())
}
