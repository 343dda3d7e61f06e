//! The native bpm/rotational law against the real LAMMPS 22Jul2025
//! (`bond_style bpm/rotational`, BPM package), on identical kinematics.
//!
//! Two bonded spheres, R = 0.5 mm, Table I material mapped by
//! [`BpmCoeffs::from_params`], bond created at the centre distance
//! 2R * 1.01 along a general direction, no gravity, no contact (`pair_style
//! zero`). Both spheres are prescribed with `fix move` (nothing is
//! integrated), one mode per scene: stretch, shear, bending, twist (each to
//! failure), a rigid rotation of the pair and a mixed motion (with and
//! without damping), each with `smooth no` and `smooth yes`. LAMMPS dumps
//! every step the positions, quaternions, velocities, angular velocities,
//! forces, torques and the bond count (17 significant digits, exact); the
//! native law is evaluated on exactly the dumped kinematics and must give
//! the same forces and torques (relative 1e-6 of the run's largest load,
//! see `TOL`) and break in the same step.
//!
//! LAMMPS is the venv of `./validation/setup.sh`: `$SHSDEM_PEERS_VENV/bin/lmp`
//! or `<crate>/target/peers/venv/bin/lmp`. Without it the test fails.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use shsdem::dem::laws::{BondLaw, BpmCoeffs, BpmRotational, PairKind, PairKinematics};
use shsdem::dem::laws::{FailureMode, LinearContact, ParallelBond};
use shsdem::dem::{MaterialParams, ParticleSpec, SolverParams, SystemBuilder};
use shsdem::space::PeriodicBox;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::Command;

/// Sphere radius, m.
const R: f64 = 0.5e-3;
/// Time step, s.
const DT: f64 = 1e-6;
/// Steps per scene.
const STEPS: usize = 300;
/// Largest allowed difference, relative to the run's largest force (torque).
/// The port repeats LAMMPS's operations in the same order, so on the same
/// kinematics the two agree to round-off (measured: see the printed
/// summary); 1e-6 leaves room for a different libm `acos`, whose ulp
/// differences near c = 1 are amplified to ~1e-8 rad by the sqrt(2 eps)
/// conditioning of acos there.
const TOL: f64 = 1e-6;

fn lmp_path() -> PathBuf {
    let venv = match std::env::var_os("SHSDEM_PEERS_VENV") {
        Some(v) => PathBuf::from(v),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/peers/venv"),
    };
    let p = venv.join("bin/lmp");
    assert!(
        p.exists(),
        "LAMMPS not found at {}: run ./validation/setup.sh (or set SHSDEM_PEERS_VENV)",
        p.display()
    );
    p
}

/// How one atom moves (`fix move`).
#[derive(Clone, Copy)]
enum Motion {
    /// `move linear v`.
    Linear(Vector3<f64>),
    /// `move rotate` about point p, axis a, period T.
    Rotate(Vector3<f64>, Vector3<f64>, f64),
}

impl Motion {
    fn lammps(&self) -> String {
        match self {
            Motion::Linear(v) => format!("linear {:e} {:e} {:e}", v.x, v.y, v.z),
            Motion::Rotate(p, a, t) => format!(
                "rotate {:e} {:e} {:e} {:e} {:e} {:e} {:e}",
                p.x, p.y, p.z, a.x, a.y, a.z, t
            ),
        }
    }
}

struct Scene {
    name: &'static str,
    m1: Motion,
    m2: Motion,
    smooth: bool,
    damping: [f64; 4],
    expect_break: bool,
}

/// One dumped atom at one step.
#[derive(Clone, Copy, Debug)]
struct Atom {
    x: Vector3<f64>,
    q: [f64; 4],
    v: Vector3<f64>,
    w: Vector3<f64>,
    f: Vector3<f64>,
    t: Vector3<f64>,
    nbond: f64,
}

fn geometry() -> (Vector3<f64>, Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let d = Vector3::new(1.0, 0.4, -0.3).normalize();
    let e1 = d.cross(&Vector3::z()).normalize();
    let x1 = Vector3::new(1e-4, -2e-4, 3e-4);
    let x2 = x1 + d * (2.0 * R * 1.01);
    (x1, x2, d, e1)
}

fn coeffs(damping: [f64; 4]) -> BpmCoeffs {
    let mut c = BpmCoeffs::from_params(&MaterialParams::default().parallel_bond(), R, R);
    c.gn = damping[0];
    c.gs = damping[1];
    c.gr = damping[2];
    c.gt = damping[3];
    c
}

/// Run LAMMPS on a scene; the dumped atoms 1 and 2 per step 0..=STEPS.
fn run_lammps(lmp: &PathBuf, sc: &Scene) -> Vec<[Atom; 2]> {
    let dir = tempfile::tempdir().unwrap();
    let (x1, x2, _, _) = geometry();
    let mut data = String::new();
    writeln!(
        data,
        "bpm two spheres\n\n2 atoms\n1 bonds\n1 atom types\n1 bond types"
    )
    .unwrap();
    writeln!(data, "2 extra bond per atom\n2 extra special per atom\n").unwrap();
    for a in ["x", "y", "z"] {
        writeln!(data, "-0.01 0.01 {a}lo {a}hi").unwrap();
    }
    writeln!(data, "\nAtoms # bpm/sphere\n").unwrap();
    let density = MaterialParams::default().density;
    for (id, x) in [(1, x1), (2, x2)] {
        writeln!(
            data,
            "{id} 1 1 {:e} {:e} {:e} {:e} {:e}",
            2.0 * R,
            density,
            x.x,
            x.y,
            x.z
        )
        .unwrap();
    }
    writeln!(data, "\nBonds\n\n1 1 1 2").unwrap();
    std::fs::write(dir.path().join("data.txt"), data).unwrap();

    let args: Vec<String> = coeffs(sc.damping)
        .lammps_args()
        .iter()
        .map(|v| format!("{v:e}"))
        .collect();
    let input = format!(
        "units si
dimension 3
boundary f f f
atom_style bpm/sphere
newton on off
comm_modify vel yes cutoff 0.004
read_data data.txt
special_bonds lj/coul 1 1 1
pair_style zero 0.003
pair_coeff * *
bond_style bpm/rotational overlay/pair yes smooth {smooth}
bond_coeff 1 {args}
timestep {DT:e}
group g1 id 1
group g2 id 2
fix m1 g1 move {m1}
fix m2 g2 move {m2}
compute q all property/atom quatw quati quatj quatk
compute nb all nbond/atom
dump d all custom 1 dump.txt id x y z c_q[1] c_q[2] c_q[3] c_q[4] vx vy vz omegax omegay omegaz fx fy fz tqx tqy tqz c_nb
dump_modify d format float %.17g sort id
thermo 0
run {STEPS}
",
        smooth = if sc.smooth { "yes" } else { "no" },
        args = args.join(" "),
        m1 = sc.m1.lammps(),
        m2 = sc.m2.lammps(),
    );
    std::fs::write(dir.path().join("in.lmp"), input).unwrap();
    let out = Command::new(lmp)
        .args([
            "-in",
            "in.lmp",
            "-log",
            "log.lammps",
            "-screen",
            "none",
            "-nocite",
        ])
        .current_dir(dir.path())
        .output()
        .expect("start lmp");
    let log = std::fs::read_to_string(dir.path().join("log.lammps")).unwrap_or_default();
    assert!(
        out.status.success(),
        "lmp failed on {}: {}\n{}",
        sc.name,
        String::from_utf8_lossy(&out.stderr),
        log
    );
    parse_dump(&std::fs::read_to_string(dir.path().join("dump.txt")).unwrap())
}

fn parse_dump(text: &str) -> Vec<[Atom; 2]> {
    let mut frames = Vec::new();
    let mut lines = text.lines();
    while let Some(l) = lines.next() {
        if !l.starts_with("ITEM: ATOMS") {
            continue;
        }
        let mut fr = [None, None];
        for _ in 0..2 {
            let v: Vec<f64> = lines
                .next()
                .unwrap()
                .split_whitespace()
                .map(|s| s.parse().unwrap())
                .collect();
            let vec = |k: usize| Vector3::new(v[k], v[k + 1], v[k + 2]);
            fr[v[0] as usize - 1] = Some(Atom {
                x: vec(1),
                q: [v[4], v[5], v[6], v[7]],
                v: vec(8),
                w: vec(11),
                f: vec(14),
                t: vec(17),
                nbond: v[20],
            });
        }
        frames.push([fr[0].unwrap(), fr[1].unwrap()]);
    }
    assert_eq!(frames.len(), STEPS + 1);
    frames
}

/// The solver's kinematics of the dumped pair.
fn kinematics(a: &[Atom; 2]) -> PairKinematics {
    let (x1, x2) = (a[0].x, a[1].x);
    let d = (x2 - x1).norm();
    let n = (x2 - x1) / d;
    let gap = d - 2.0 * R;
    let l = R + 0.5 * gap;
    let q = |q: [f64; 4]| UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3]));
    let (b1, b2) = (n * l, -n * l);
    PairKinematics {
        kind: PairKind::SphereSphere,
        normal: n,
        distance: d,
        gap,
        r1: R,
        r2: R,
        lever1: l,
        lever2: l,
        rel_velocity: (a[1].v + a[1].w.cross(&b2)) - (a[0].v + a[0].w.cross(&b1)),
        w1: a[0].w,
        w2: a[1].w,
        q1: q(a[0].q),
        q2: q(a[1].q),
        x1,
        x2,
        m_eff: 1e-6,
        dt: DT,
    }
}

/// Outcome of one scene: max differences over the run's largest loads, the
/// break steps.
struct Agreement {
    force: f64,
    torque: f64,
    pointwise: f64,
    f_scale: f64,
    t_scale: f64,
    break_lammps: Option<usize>,
    break_native: Option<usize>,
}

fn compare(sc: &Scene, frames: &[[Atom; 2]]) -> Agreement {
    let law = BpmRotational::from_coeffs(coeffs(sc.damping), sc.smooth);
    let mut state = law.create(&kinematics(&frames[0]));
    let f_scale = frames.iter().map(|a| a[1].f.norm()).fold(0.0, f64::max);
    let t_scale = frames
        .iter()
        .map(|a| a[0].t.norm().max(a[1].t.norm()))
        .fold(0.0, f64::max);
    assert!(f_scale > 0.0 && t_scale > 0.0, "{}: no loads", sc.name);
    let (mut df, mut dtq, mut pw) = (0.0f64, 0.0f64, 0.0f64);
    let mut break_native = None;
    let break_lammps = frames.iter().position(|a| a[0].nbond == 0.0);
    for (step, a) in frames.iter().enumerate() {
        let (f, t1, t2) = if break_native.is_some() {
            (Vector3::zeros(), Vector3::zeros(), Vector3::zeros())
        } else {
            let o = law.evaluate(&mut state, &kinematics(a));
            if o.failure.is_some() {
                break_native = Some(step);
            }
            (o.force.force, o.force.torque1, o.force.torque2)
        };
        let e = [
            (f - a[1].f).norm() / f_scale,
            (-f - a[0].f).norm() / f_scale,
            (t1 - a[0].t).norm() / t_scale,
            (t2 - a[1].t).norm() / t_scale,
        ];
        df = df.max(e[0]).max(e[1]);
        dtq = dtq.max(e[2]).max(e[3]);
        // pointwise relative difference where the load is not tiny
        for (d, m) in [
            ((f - a[1].f).norm(), a[1].f.norm() / f_scale),
            ((t1 - a[0].t).norm(), a[0].t.norm() / t_scale),
            ((t2 - a[1].t).norm(), a[1].t.norm() / t_scale),
        ]
        .into_iter()
        .zip([f_scale, t_scale, t_scale])
        .map(|((d, m), s)| (d / s, m))
        {
            if m > 1e-3 {
                pw = pw.max(d / m);
            }
        }
        if std::env::var_os("BPM_DEBUG").is_some() && e.iter().any(|&x| x > TOL) {
            eprintln!(
                "{} step {step}: native f {f:?} t1 {t1:?} t2 {t2:?}\n  lammps f {:?} t1 {:?} t2 {:?}",
                sc.name, a[1].f, a[0].t, a[1].t
            );
        }
    }
    Agreement {
        force: df,
        torque: dtq,
        pointwise: pw,
        f_scale,
        t_scale,
        break_lammps,
        break_native,
    }
}

fn scenes() -> Vec<Scene> {
    let (x1, x2, d, e1) = geometry();
    let still = Motion::Linear(Vector3::zeros());
    let mid = (x1 + x2) * 0.5;
    let mut out = Vec::new();
    let none = [0.0; 4];
    for smooth in [false, true] {
        let s = |name, m1, m2, damping, expect_break| Scene {
            name,
            m1,
            m2,
            smooth,
            damping,
            expect_break,
        };
        out.push(s("stretch", still, Motion::Linear(d * 0.537), none, true));
        out.push(s("shear", still, Motion::Linear(e1 * 1.37), none, true));
        out.push(s(
            "bending",
            still,
            Motion::Rotate(x2, e1, 3.3e-3),
            none,
            true,
        ));
        out.push(s("twist", still, Motion::Rotate(x2, d, 1.2e-3), none, true));
        let axis = Vector3::new(0.3, -1.0, 0.7).normalize();
        out.push(s(
            "rigid rotation",
            Motion::Rotate(mid, axis, 2.1e-3),
            Motion::Rotate(mid, axis, 2.1e-3),
            none,
            false,
        ));
        let m1 = Motion::Linear(Vector3::new(0.1, -0.2, 0.15));
        let m2 = Motion::Rotate(
            x2 + Vector3::new(0.2e-3, -0.1e-3, 0.3e-3),
            Vector3::new(0.5, 0.8, -0.3).normalize(),
            8e-3,
        );
        out.push(s("mixed", m1, m2, none, false));
        out.push(s("mixed damped", m1, m2, [0.02, 0.03, 2e-7, 3e-10], false));
    }
    out
}

#[test]
fn bpm_rotational_matches_lammps() {
    let lmp = lmp_path();
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    let mut failures = Vec::new();
    let mut undamped: Option<Vec<[Atom; 2]>> = None;
    for sc in scenes() {
        let frames = run_lammps(&lmp, &sc);
        let a = compare(&sc, &frames);
        // the damped scene must load the bond visibly differently
        if sc.name == "mixed" {
            undamped = Some(frames.clone());
        } else if sc.name == "mixed damped" {
            let u = undamped.as_ref().unwrap();
            let fs = u.iter().map(|a| a[1].f.norm()).fold(0.0, f64::max);
            let ts = u.iter().map(|a| a[1].t.norm()).fold(0.0, f64::max);
            let (mut df, mut dt) = (0.0f64, 0.0f64);
            for (a, b) in frames.iter().zip(u) {
                df = df.max((a[1].f - b[1].f).norm() / fs);
                dt = dt.max((a[0].t - b[0].t).norm().max((a[1].t - b[1].t).norm()) / ts);
            }
            eprintln!("damping changes the loads by {df:.2e} (force), {dt:.2e} (torque)");
            assert!(df > 1e-2 && dt > 1e-2, "damping too weak to be checked");
        }
        eprintln!(
            "{:>14} smooth {:>5}: Fmax {:.3e} N, Tmax {:.3e} N m, max |dF|/Fmax {:.2e}, |dT|/Tmax {:.2e}, pointwise {:.2e}, break lammps {:?} native {:?}",
            sc.name,
            sc.smooth,
            a.f_scale,
            a.t_scale,
            a.force,
            a.torque,
            a.pointwise,
            a.break_lammps,
            a.break_native
        );
        worst = (
            worst.0.max(a.force),
            worst.1.max(a.torque),
            worst.2.max(a.pointwise),
        );
        if a.force > TOL || a.torque > TOL {
            failures.push(format!("{} (smooth {}): loads differ", sc.name, sc.smooth));
        }
        if a.break_lammps != a.break_native {
            failures.push(format!(
                "{} (smooth {}): break step lammps {:?} vs native {:?}",
                sc.name, sc.smooth, a.break_lammps, a.break_native
            ));
        }
        if sc.expect_break != a.break_lammps.is_some() {
            failures.push(format!(
                "{} (smooth {}): expected break {} got {:?}",
                sc.name, sc.smooth, sc.expect_break, a.break_lammps
            ));
        }
    }
    eprintln!(
        "worst: force {:.2e}, torque {:.2e}, pointwise {:.2e} (tolerance {TOL:e})",
        worst.0, worst.1, worst.2
    );
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The law in the native solver (beside the parallel bond): same time step,
/// tensile failure within one step of Fr = Fcr under a prescribed stretch.
#[test]
fn bpm_rotational_runs_in_the_solver() {
    let mat = MaterialParams::default();
    let builder = || {
        let c = Vector3::new(0.005, 0.005, 0.005);
        let h = R * 1.01;
        SystemBuilder::new(PeriodicBox {
            lengths: [0.01; 3],
            periodic: [true, true, false],
            tilt: [0.0; 3],
        })
        .material(mat.clone())
        .solver(SolverParams::default())
        .particle(ParticleSpec::new(c - Vector3::x() * h, R))
        .particle(ParticleSpec::new(c + Vector3::x() * h, R))
        .bond(0, 1)
    };
    let pb = builder()
        .build_with(
            LinearContact::from_params(&mat.linear_contact()),
            ParallelBond::from_params(&mat.parallel_bond()),
        )
        .unwrap();
    let mut s = builder()
        .build_with(
            LinearContact::from_params(&mat.linear_contact()),
            BpmRotational::from_params(&mat.bpm(false)),
        )
        .unwrap();
    assert_eq!(s.dt(), pb.dt(), "the time step must not change");
    let v = 0.05;
    {
        let st = s.state_mut();
        for k in 0..2 {
            st.fixed_translation[k] = true;
            st.fixed_rotation[k] = true;
        }
        st.velocity[1] = Vector3::x() * v;
    }
    let c = BpmCoeffs::from_params(&mat.parallel_bond(), R, R);
    let d_th = c.fcr / c.kr;
    let d0 = 2.0 * R * 1.01;
    for _ in 0..1_000_000 {
        s.step().unwrap();
        if let Some(e) = s.failure_events().first() {
            let d = (s.state().position[1] - s.state().position[0]).norm() - d0;
            assert_eq!(e.mode, FailureMode::Tension);
            assert!(
                d >= d_th * (1.0 - 1e-9) && d < d_th + 1.0001 * v * s.dt(),
                "failed at stretch {d}, threshold {d_th}"
            );
            assert!((e.sigma_t_max / mat.tensile_strength - 1.0).abs() < 1e-2);
            s.step().unwrap();
            assert_eq!(s.bond_force(0).force.norm(), 0.0);
            return;
        }
    }
    panic!("no failure");
}
