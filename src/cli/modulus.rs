//! `shsdem modulus`: E and the first bond failure from static solves.

use super::compress::{BondLawArg, RunOptions, SeatingArg, params_from};
use anyhow::{Context, bail};
use clap::Args;
use serde::Serialize;
use shsdem::experiment::params::Seating;
use shsdem::experiment::{BondLawKind, ExperimentParams, SpecimenInfo, prepare};
use shsdem::io::{program_version, write_json};
use shsdem::shs::Packing;
use shsdem::statics::{
    FailurePath, FailurePathOptions, StaticModulus, StaticsOptions, specimen_failure_path,
    specimen_modulus,
};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args)]
pub struct ModulusArgs {
    /// Packing file written by `shsdem pack`.
    pub packing: PathBuf,
    /// Parameter file (TOML, as for `compress`: [material], [contact], [bond], [compression] seating, bond_gap_ratio, output_strain_interval).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Platen rule.
    #[arg(long, value_enum)]
    pub seating: Option<SeatingArg>,
    /// Bond law (only pfc has a static form; others are refused).
    #[arg(long, value_enum)]
    pub bond_law: Option<BondLawArg>,
    /// Write the result as JSON to this file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The initial tangent only (E_0 and the linear-regime first failure),
    /// without the load path: the cheap answer, ~10x faster than the full solve.
    #[arg(long)]
    pub tangent_only: bool,
    /// Also follow the static failure path to sigma_c: bonds removed one by
    /// one at their strength, each avalanche re-solved at fixed platen
    /// (small strain; minutes at N = 2048). A diagnostic, not a route to
    /// sigma_c: at the paper's state points it reached one at 2 of 13
    /// packings, 38-70 % below the explicit sigma_c (docs/statics.md).
    #[arg(long)]
    pub peak: bool,
    /// Print the JSON on standard output instead of the text summary.
    #[arg(long)]
    pub json: bool,
}

/// What `--out` and `--json` write.
#[derive(Serialize)]
struct Report<'a> {
    program: &'static str,
    version: String,
    packing: PackingRef<'a>,
    parameters: &'a ExperimentParams,
    specimen: &'a SpecimenInfo,
    /// Wall-clock time of preparing the specimen (bonds, grips), s.
    seconds_prepare: f64,
    result: &'a StaticModulus,
    /// With `--peak`.
    #[serde(skip_serializing_if = "Option::is_none")]
    failure_path: Option<&'a FailurePath>,
}

#[derive(Serialize)]
struct PackingRef<'a> {
    file: &'a str,
    n: usize,
    phi: f64,
    tau: f64,
    seed: u64,
    passes: u64,
}

pub fn run(a: ModulusArgs) -> anyhow::Result<()> {
    let opts = RunOptions {
        strain_max: None,
        wall_velocity: None,
        params: a.params.clone(),
        seating: a.seating,
        until: None,
        accuracy: None,
        dt_factor: None,
        consolidation_speed: None,
        start_ramp: None,
        threads: None,
        output_interval: None,
        bond_stress_at: None,
        dump_every: None,
        bond_law: a.bond_law,
        bond_smooth: false,
        quiet: true,
    };
    let params = params_from(&opts, ExperimentParams::default().compression.strain_max)?;
    if params.bond.law() != BondLawKind::Pfc {
        bail!(
            "`shsdem modulus` solves the pfc bond law only; `{}` has no small-strain form here \
             (use `shsdem compress --bond-law {}` for its explicit E)",
            params.bond.law().name(),
            params.bond.law().name()
        );
    }
    let packing = Packing::load(&a.packing)?;
    let t0 = Instant::now();
    let spec = prepare(&packing, &params)?;
    let seconds_prepare = t0.elapsed().as_secs_f64();
    let sopts = StaticsOptions {
        row_strain_interval: params.compression.output_strain_interval,
        path: !a.tangent_only,
        ..Default::default()
    };
    let m = match specimen_modulus(&spec, &sopts) {
        Err(shsdem::statics::StaticsError::NoLoadPath)
            if matches!(params.compression.seating, Seating::Touch) =>
        {
            // said as "no bonded cluster joins the platens" where `compress
            // --seating touch` of the same packing finds one
            bail!(
                "static modulus of {}: with --seating touch each platen touches only the \
                 highest or the lowest sphere at the start, and no bonded cluster joins those \
                 two, so the static solve (at zero strain) has no load path; `compress \
                 --seating touch` finds one because its platen closes the gaps as it moves \
                 (the convex toe). Use --seating grip (the default, the paper's) for a static E",
                a.packing.display()
            )
        }
        m => m.with_context(|| format!("static modulus of {}", a.packing.display()))?,
    };
    let fp = if a.peak {
        let popts = FailurePathOptions {
            statics: sopts.clone(),
            ..Default::default()
        };
        let mut last = std::time::Instant::now();
        let quiet = a.json;
        Some(
            specimen_failure_path(&spec, &popts, |p| {
                if !quiet && last.elapsed().as_secs_f64() > 5.0 {
                    eprintln!(
                        "failure path: strain {:.4e}, stress {:.4e} Pa, {} bonds broken",
                        p.strain, p.stress, p.broken
                    );
                    last = std::time::Instant::now();
                }
            })
            .with_context(|| format!("static failure path of {}", a.packing.display()))?,
        )
    } else {
        None
    };
    let source = a.packing.display().to_string();
    let report = Report {
        program: "shsdem modulus",
        version: program_version(),
        packing: PackingRef {
            file: &source,
            n: packing.n,
            phi: packing.phi,
            tau: packing.tau,
            seed: packing.seed,
            passes: packing.generator.passes,
        },
        parameters: &params,
        specimen: &spec.info,
        seconds_prepare,
        result: &m,
        failure_path: fp.as_ref(),
    };
    if let Some(out) = &a.out {
        write_json(out, &report)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    print_summary(&spec.info, &m);
    if let Some(f) = &fp {
        print_failure_path(f);
    }
    if let Some(out) = &a.out {
        println!("wrote {}", out.display());
    }
    Ok(())
}

fn print_summary(info: &SpecimenInfo, m: &StaticModulus) {
    println!(
        "specimen: N = {}, seating {:?}, H0 = {:.4} m, A = {:.4} m^2, bonds {}, nu_c0 = {:.3}",
        info.n, info.seating, info.height, info.area, info.bonds, info.nu_c0
    );
    println!(
        "spheres: {} load-bearing, {} dangling (one platen), {} gripped, {} floppy (left out)",
        m.spheres.load_bearing, m.spheres.dangling, m.spheres.gripped, m.spheres.floppy
    );
    println!(
        "E (initial tangent) = {:.5e} Pa   [{} of {} contacts closed, {} slipping]",
        m.tangent_modulus,
        m.contacts.active_tangent,
        m.contacts.candidates,
        m.contacts.slipping_tangent
    );
    match (&m.window_modulus, &m.window_note) {
        (Some(w), _) => println!(
            "E (explicit rule on the load path: rows {:.4}-{:.4}, R^2 {:.5}) = {:.5e} Pa",
            w.strain_min, w.strain_max, w.r2, w.modulus
        ),
        (None, Some(n)) => println!("E (window-matched): undefined ({n})"),
        (None, None) => {}
    }
    let show = |what: &str, f: &Option<shsdem::statics::FirstFailure>| match f {
        Some(f) => println!(
            "first failure, {what}: strain {:.5e}, stress {:.5e} Pa, bond {} ({}-{}), {:?} \
             (sigma_t,max {:.4e} Pa, tau_max {:.4e} Pa)",
            f.strain, f.stress, f.bond, f.i, f.j, f.mode, f.sigma_t_max, f.sigma_s_max
        ),
        None => println!("first failure, {what}: none"),
    };
    show("linear (initial tangent)", &m.tangent_failure);
    if m.path.len() > 1 {
        show("load path", &m.path_failure);
        println!(
            "contacts at the path's end: {} closed, {} slipping; unmodelled pairs closed: {}",
            m.contacts.active_end, m.contacts.slipping_end, m.contacts.unmodelled_closed
        );
    }
    println!(
        "solve: {} unknowns, {} stored entries, {} factorisations, {} solves, {} equilibria; \
         {:.3} s (tangent {:.3} s)",
        m.dofs,
        m.nnz,
        m.factorizations,
        m.solves,
        m.path.len() - 1,
        m.seconds,
        m.seconds_tangent
    );
}

fn print_failure_path(f: &FailurePath) {
    let peak = |what: &str, p: &Option<shsdem::statics::PathPeak>| match p {
        Some(p) => println!(
            "{what} (static failure path) = {:.5e} Pa at strain {:.5e}, {} bonds broken before it",
            p.stress, p.strain, p.broken
        ),
        None => println!(
            "{what} (static failure path): none (largest stress {:.5e} Pa)",
            f.max_stress
        ),
    };
    println!(
        "note: the static failure path is small-strain; it is not the explicit sigma_c \
         (measured 38-70 % below it where it reaches one, docs/statics.md)"
    );
    peak("sigma_c", &f.sigma_c);
    peak("sigma_c (first drop)", &f.sigma_c_first_drop);
    println!(
        "failure path: {} of {} bonds broken, {} equilibria, {} factorisations, {:.2} s; ended: {}",
        f.broken, f.bonds, f.solves, f.factorizations, f.seconds, f.end
    );
}
