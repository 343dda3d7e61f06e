//! `shsdem load`: a named test of the periodic cell (mixed stress/strain
//! control, [`shsdem::experiment::cell_loading`]) on a packing; writes
//! `curve.csv`, `events.csv`, `summary.json` and `curve.png`/`.svg`.

use super::compress::UntilArg;
use super::output_dir::Staged;
use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use shsdem::experiment::cell_loading::{CellProtocol, CellRow, CellTest, ControlState, load_cell};
use shsdem::experiment::cell_setup::prepare_cell;
use shsdem::experiment::cell_summary::cell_readings;
use shsdem::experiment::summary::PackingInfo;
use shsdem::experiment::{ExperimentParams, Observer};
use shsdem::io::program_version;
use shsdem::report::chart::{Axis, Chart, Layer, Legend, Mark, Panel, save_chart};
use shsdem::shs::Packing;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The named tests.
#[derive(Clone, Copy, ValueEnum)]
pub enum TestArg {
    /// Uniaxial strain along z, every other strain held (the paper's loading, in the cell).
    Oedometric,
    /// Equal compressive strain rates on the three axes.
    Isotropic,
    /// Isotropic consolidation to --confining, then axial strain with the lateral stresses held.
    Triaxial,
    /// Axial compression, lateral stresses held at zero.
    Unconfined,
    /// Axial extension, lateral stresses at zero (--confined: lateral strains held).
    Tension,
    /// Simple shear gamma_xz at sigma_zz = --normal-stress (without: at constant volume).
    Shear,
}

#[derive(Args)]
pub struct LoadArgs {
    /// Packing JSON (from `shsdem pack`).
    pub packing: PathBuf,
    /// The test.
    #[arg(long = "test", value_enum)]
    pub test: TestArg,
    /// Output directory (replaced as a whole when the run ends).
    #[arg(long)]
    pub out: PathBuf,
    /// Final strain of the test (from the initial shape).
    #[arg(long, default_value_t = 0.02)]
    pub strain_max: f64,
    /// Engineering strain rate of the driven component, 1/s [default: the
    /// platen speed of `compress` over the cell height, the same rate].
    #[arg(long)]
    pub strain_rate: Option<f64>,
    /// Triaxial: the lateral stress, Pa (compression positive).
    #[arg(long)]
    pub confining: Option<f64>,
    /// Shear: the held sigma_zz, Pa (compression positive).
    #[arg(long)]
    pub normal_stress: Option<f64>,
    /// Tension: hold the lateral strains at zero instead of the lateral stresses.
    #[arg(long)]
    pub confined: bool,
    /// Experiment parameters (TOML, as `compress --params`): material,
    /// laws, solver, the gap rule and the output interval.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// When the run ends.
    #[arg(long, value_enum)]
    pub until: Option<UntilArg>,
    /// Solver threads (0: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

impl LoadArgs {
    fn test(&self) -> anyhow::Result<CellTest> {
        let only = |flag: &str, given: bool, test: &str| -> anyhow::Result<()> {
            if given {
                bail!("{flag} applies to --test {test} only");
            }
            Ok(())
        };
        let t = match self.test {
            TestArg::Triaxial => CellTest::Triaxial {
                confining: self.confining.context(
                    "--test triaxial needs --confining PA (the lateral stress, compression positive)",
                )?,
            },
            TestArg::Shear => CellTest::Shear {
                normal_stress: self.normal_stress,
            },
            TestArg::Tension => CellTest::Tension {
                confined: self.confined,
            },
            TestArg::Oedometric => CellTest::Oedometric,
            TestArg::Isotropic => CellTest::Isotropic,
            TestArg::Unconfined => CellTest::Unconfined,
        };
        only(
            "--confining",
            self.confining.is_some() && !matches!(t, CellTest::Triaxial { .. }),
            "triaxial",
        )?;
        only(
            "--normal-stress",
            self.normal_stress.is_some() && !matches!(t, CellTest::Shear { .. }),
            "shear",
        )?;
        only(
            "--confined",
            self.confined && !matches!(t, CellTest::Tension { .. }),
            "tension",
        )?;
        Ok(t)
    }
}

/// Progress lines on stderr, about every 10 % of the strain.
struct Progress {
    quiet: bool,
    strain_max: f64,
    next: f64,
}

impl<B: shsdem::dem::laws::BondLaw, C: shsdem::dem::laws::ContactLaw>
    Observer<B, C, CellRow, ControlState> for Progress
{
    fn row(&mut self, rows: &[CellRow], _: &shsdem::dem::System<C, B>) {
        let r = rows.last().expect("a row");
        if self.quiet || r.strain < self.next {
            return;
        }
        self.next = r.strain + 0.1 * self.strain_max;
        eprintln!(
            "  strain {:.4e}{}: stress {:.4e} Pa, {} bonds broken",
            r.strain,
            if r.consolidating {
                " (consolidating)"
            } else {
                ""
            },
            r.stress,
            r.broken_tension + r.broken_shear
        );
    }
}

pub fn run(a: LoadArgs) -> anyhow::Result<()> {
    let test = a.test()?;
    let mut params = match &a.params {
        Some(f) => ExperimentParams::from_toml_file(f)?,
        None => ExperimentParams::default(),
    };
    if let Some(t) = a.threads {
        params.solver.threads = t;
    }
    params.validate()?;
    let packing = Packing::load(&a.packing)?;
    let rate = a
        .strain_rate
        .unwrap_or(params.compression.wall_speed / packing.box_lengths[2]);
    let mut protocol = CellProtocol::new(test, rate, a.strain_max);
    protocol.output_strain_interval = params.compression.output_strain_interval;
    if let Some(u) = a.until {
        protocol.until = u.into();
    }
    protocol.validate()?;
    let staged = Staged::begin(&a.out)?;
    let mut spec = prepare_cell(&packing, &params)?;
    if !a.quiet {
        eprintln!(
            "{} cell: N = {}, phi0 = {:.4}, z_c0 = {:.3}, {} bonds; strain rate {rate:.3e} 1/s to {}, dt {:.3e} s",
            test.name(),
            spec.info.n,
            spec.info.phi0,
            spec.info.z_c0,
            spec.info.bonds,
            a.strain_max,
            spec.sim.dt()
        );
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let s = stop.clone();
        let _ = ctrlc::set_handler(move || s.store(true, Ordering::Relaxed));
    }
    let mut progress = Progress {
        quiet: a.quiet,
        strain_max: a.strain_max,
        next: 0.0,
    };
    let run = load_cell(
        &mut spec.sim,
        &spec.packing_index,
        protocol.clone(),
        &params.analysis,
        &params.bond,
        &stop,
        &mut progress,
    )?;
    let readings = cell_readings(&run, &protocol, &params.analysis);
    let dir = staged.dir();
    let mut w = csv::Writer::from_path(dir.join("curve.csv"))?;
    for r in &run.rows {
        w.serialize(r)?;
    }
    w.flush()?;
    let mut w = csv::Writer::from_path(dir.join("events.csv"))?;
    for e in &run.events {
        w.serialize(e)?;
    }
    w.flush()?;
    let title = format!(
        "shsdem load --test {}: N = {}, φ = {}, τ = {}, seed {}",
        test.name(),
        packing.n,
        packing.phi,
        packing.tau,
        packing.seed
    );
    let figures = curve_figure(&run.rows, &test, &title, dir)?;
    let n = spec.info.n as f64;
    let summary = serde_json::json!({
        "program": program_version(),
        "test": test,
        "status": run.status,
        "readings": readings,
        "steps": run.steps,
        "dt": spec.sim.dt(),
        "wall_seconds": run.wall_seconds,
        "ns_per_particle_step": run.wall_seconds * 1e9 / (run.steps.max(1) as f64 * n),
        "bonds_broken": run.events.len(),
        "controller": {
            "stiffness": run.loading.stiffness,
            "time_constant": run.loading.time_constant,
            "main_phase_from_step": run.loading.main_from.map(|m| m.0),
        },
        "protocol": protocol,
        "specimen": spec.info,
        "packing": PackingInfo::of(&packing, &a.packing.display().to_string()),
        "params": params,
        "files": ["curve.csv", "events.csv", "summary.json", figures[0].file_name().and_then(|f| f.to_str()), figures[1].file_name().and_then(|f| f.to_str())],
    });
    std::fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(&summary)? + "\n",
    )?;
    staged.commit()?;
    let r = &readings;
    let show = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.4e}"));
    println!(
        "{}: {} {} Pa, first broken bond at strain {}, peak {} Pa ({}); control held: {}, quasi-static: {}",
        test.name(),
        r.modulus_name,
        show(r.modulus),
        show(r.first_broken_bond.map(|f| f.strain)),
        show(r.peak_before_drop.map(|f| f.stress)),
        match &run.status {
            shsdem::experiment::RunStatus::Completed => "completed".to_string(),
            other => format!("{other:?}"),
        },
        r.control_held,
        r.quasi_static.map_or("-".into(), |q| q.to_string()),
    );
    for note in &r.notes {
        println!("  note: {note}");
    }
    println!("wrote {}", a.out.display());
    Ok(())
}

/// The test's stress against its strain, and the three normal stresses.
fn curve_figure(
    rows: &[CellRow],
    test: &CellTest,
    title: &str,
    dir: &std::path::Path,
) -> anyhow::Result<[PathBuf; 2]> {
    let pts = |f: fn(&CellRow) -> f64| rows.iter().map(|r| (r.strain, f(r))).collect::<Vec<_>>();
    let (g, sign) = test.gauge();
    let name = shsdem::experiment::cell_loading::COMPONENTS[g];
    // the test's strain and stress are positive along it: extension plots -eps_zz
    let minus = if sign < 0.0 { "−" } else { "" };
    let strain_label = if g == 4 {
        "γ_xz".to_string()
    } else {
        format!("{minus}ε_zz")
    };
    let x = || Axis::linear(strain_label.clone());
    let main = Panel::new(
        format!("{}: {minus}σ_{name}", test.name()),
        x(),
        Axis::linear("stress (Pa)"),
    )
    .with(Layer::new(
        format!("{minus}σ_{name}"),
        pts(|r| r.stress),
        Mark::Line,
    ))
    .legend(Legend::UpperLeft);
    let normal = Panel::new("normal stresses", x(), Axis::linear("stress (Pa)"))
        .with(Layer::new("σ_xx", pts(|r| r.stress_xx), Mark::Line))
        .with(Layer::new("σ_yy", pts(|r| r.stress_yy), Mark::Line))
        .with(Layer::new("σ_zz", pts(|r| r.stress_zz), Mark::Line))
        // extension: the stresses fall from zero, the lower left is free
        .legend(if sign < 0.0 {
            Legend::LowerLeft
        } else {
            Legend::UpperLeft
        });
    let chart = Chart::new(title, vec![main, normal]);
    Ok(save_chart(&chart, &dir.join("curve"))?)
}
