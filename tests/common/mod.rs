//! Shared helpers of the tests (DEM set-ups, running the binary).
#![allow(dead_code)]

use nalgebra::Vector3;
use shsdem::dem::{MaterialParams, ParticleSpec, SolverParams, SystemBuilder};
use shsdem::space::PeriodicBox;
use std::f64::consts::PI;
use std::process::{Command, Output};

/// One row of a CSV the program wrote, by column name.
pub type CsvRow = std::collections::HashMap<String, String>;

/// Every row of the CSV at `path`.
pub fn read_csv_rows(path: &std::path::Path) -> Vec<CsvRow> {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            head.iter()
                .cloned()
                .zip(rec.unwrap().iter().map(String::from))
                .collect()
        })
        .collect()
}

/// Column `k` of `r` as a number (a panic names the column otherwise).
pub fn num(r: &CsvRow, k: &str) -> f64 {
    r[k].parse()
        .unwrap_or_else(|_| panic!("{k} = {:?} is not a number", r[k]))
}

/// Run the `shsdem` binary with `args` and its output captured.
pub fn shsdem(args: &[&str]) -> Output {
    shsdem_with_env(args, &[])
}

/// The binary under test: `SHSDEM_BIN` when set (to check that a test
/// fails on an older build), else this build's.
pub fn shsdem_bin() -> std::path::PathBuf {
    std::env::var_os("SHSDEM_BIN")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| env!("CARGO_BIN_EXE_shsdem").into())
}

/// [`shsdem`] with extra environment variables.
pub fn shsdem_with_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(shsdem_bin());
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run shsdem")
}

/// A bonded aggregate of `n` spheres (phi = 0.3, seed 3) in [`unit_box`],
/// bonds from the 1.5 % gap rule, a fixed bottom wall under the lowest sphere
/// and a top wall on the highest moving down at 0.3 m/s (fast: contacts
/// form, bonds fail and the neighbour list is rebuilt within a few thousand
/// steps). Returns the system and the sphere radius, m.
pub fn pressed_aggregate(n: usize, solver: SolverParams) -> (shsdem::dem::Simulation, f64) {
    use shsdem::dem::Wall;
    use shsdem::dem::testpack::{radius_for, random_aggregate};
    let bx = unit_box();
    let r = radius_for(n, 0.3, 1.0);
    let pos = random_aggregate(n, r, &bx, 0.0, 1.0, 3);
    let zmin = pos.iter().map(|p| p.z).fold(f64::INFINITY, f64::min) - r;
    let zmax = pos.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max) + r;
    let sim = SystemBuilder::new(bx)
        .solver(solver)
        .spheres(&pos, r)
        .bonds_by_gap(0.015)
        .wall(Wall::bottom(zmin, 0.0))
        .wall(Wall::top(zmax, -0.3))
        .build()
        .unwrap();
    (sim, r)
}

/// Sphere radius of the two-sphere tests, m.
pub const R: f64 = 0.01;

/// Lateral-periodic unit box (the paper's).
pub fn unit_box() -> PeriodicBox {
    PeriodicBox {
        lengths: [1.0; 3],
        periodic: [true, true, false],
        tilt: [0.0; 3],
    }
}

/// Bond geometry at Table I for two spheres of radius R.
pub struct BondConst {
    pub rb: f64,
    pub a: f64,
    pub i: f64,
    pub j: f64,
    pub kn: f64,
    pub ks: f64,
    pub m: f64,
    pub ip: f64,
}

pub fn bond_const(mat: &MaterialParams) -> BondConst {
    let rb = mat.bond_radius_ratio * R;
    let kn = mat.bond_modulus / (2.0 * R);
    let m = 4.0 / 3.0 * PI * R.powi(3) * mat.density;
    BondConst {
        rb,
        a: PI * rb * rb,
        i: PI * rb.powi(4) / 4.0,
        j: PI * rb.powi(4) / 2.0,
        kn,
        ks: kn / mat.bond_kappa(),
        m,
        ip: 0.4 * m * R * R,
    }
}

/// Two spheres on the x axis at the box centre, centre distance 2R (1 + gap_rel),
/// bonded.
pub fn bonded_pair(gap_rel: f64, mat: MaterialParams, solver: SolverParams) -> SystemBuilder {
    let c = Vector3::new(0.5, 0.5, 0.5);
    let h = R * (1.0 + gap_rel);
    SystemBuilder::new(unit_box())
        .material(mat)
        .solver(solver)
        .particle(ParticleSpec::new(c - Vector3::x() * h, R))
        .particle(ParticleSpec::new(c + Vector3::x() * h, R))
        .bond(0, 1)
}

/// Times of sign changes of a sampled signal (linear interpolation).
pub fn zero_crossings(t: &[f64], y: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    for k in 1..y.len() {
        if (y[k - 1] < 0.0 && y[k] >= 0.0) || (y[k - 1] > 0.0 && y[k] <= 0.0) {
            let f = y[k - 1] / (y[k - 1] - y[k]);
            out.push(t[k - 1] + f * (t[k] - t[k - 1]));
        }
    }
    out
}

/// Angular frequency from zero crossings (two per period), rad/s.
pub fn omega_from_crossings(c: &[f64]) -> f64 {
    assert!(c.len() >= 5, "too few zero crossings: {}", c.len());
    let half_periods = (c.len() - 1) as f64;
    let period = 2.0 * (c[c.len() - 1] - c[0]) / half_periods;
    2.0 * PI / period
}

/// A packing of the library's sampler at (phi, tau) with `n` spheres,
/// `seed` and `passes` (no file).
pub fn sampled_packing(
    n: usize,
    phi: f64,
    tau: f64,
    seed: u64,
    passes: u64,
) -> shsdem::shs::Packing {
    let cfg = shsdem::shs::SamplerConfig {
        n,
        phi,
        tau,
        seed,
        passes,
        ..Default::default()
    };
    let s = shsdem::shs::sample(&cfg, |_| {}).expect("sampling");
    shsdem::shs::Packing::from_sample(&cfg, &s).expect("packing")
}

/// `shsdem pack` at (0.3, 0.13) into `dir/p.json`: `n` spheres, `seed`,
/// `passes`. Returns the file.
pub fn pack_file(dir: &std::path::Path, n: usize, seed: u64, passes: u64) -> std::path::PathBuf {
    let p = dir.join("p.json");
    let (n, seed, passes) = (n.to_string(), seed.to_string(), passes.to_string());
    let o = shsdem(&[
        "pack",
        "--n",
        &n,
        "--phi",
        "0.3",
        "--tau",
        "0.13",
        "--seed",
        &seed,
        "--passes",
        &passes,
        "--out",
        p.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    p
}

/// The command `shsdem compress PACKING --out OUT ARGS...`, for the caller
/// to give its output handling and spawn (a run to kill or signal) or run.
pub fn compress_command(
    packing: &std::path::Path,
    out: &std::path::Path,
    args: &[&str],
) -> Command {
    let mut c = Command::new(shsdem_bin());
    c.arg("compress")
        .arg(packing)
        .arg("--out")
        .arg(out)
        .args(args);
    c
}
