//! One conformance suite run on every interaction law (issue 14 step 3):
//! generic checks over [`BondLaw`] and [`ContactLaw`], instantiated for
//! ParallelBond (PFC), BpmRotational, CentralSpring and LinearContact.
//!
//! Properties: (a) the four-lane `evaluate4` equals four scalar `evaluate`s
//! bit for bit (forces, failures and carried states); (b) stress-free at
//! creation; (c) objectivity: the same loading history in a rigidly rotated
//! frame gives the rotated forces and torques; (d) the force is consistent
//! with the reported elastic energy (central finite differences); (e) zero
//! load after failure (bonds) or separation (contacts).
//!
//! The pair kinematics are built here as the solver builds them
//! (`dem::system::kinematics::sphere_pair_d`, mid-step branch vectors), from
//! two bodies moved by a seeded random history.

use nalgebra::{UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shsdem::dem::MaterialParams;
use shsdem::dem::laws::{
    BondLaw, BpmRotational, CentralSpring, ContactLaw, Failure, LinearContact, LinearContactParams,
    PairForce, PairKind, PairKinematics, PairKinematics4, ParallelBond, Stiffness,
};
use std::f64::consts::PI;

// ---------------------------------------------------------------- bodies

/// One sphere: centre, velocity, spin, orientation, radius, mass.
#[derive(Debug, Clone, Copy)]
struct Body {
    x: Vector3<f64>,
    v: Vector3<f64>,
    w: Vector3<f64>,
    q: UnitQuaternion<f64>,
    r: f64,
    m: f64,
}

impl Body {
    fn at(x: Vector3<f64>, r: f64) -> Self {
        Body {
            x,
            v: Vector3::zeros(),
            w: Vector3::zeros(),
            q: UnitQuaternion::identity(),
            r,
            m: 4.0 / 3.0 * PI * r.powi(3) * MaterialParams::default().density,
        }
    }
    /// Move by one step of the current velocities.
    fn advance(&mut self, dt: f64) {
        self.x += self.v * dt;
        self.q = UnitQuaternion::from_scaled_axis(self.w * dt) * self.q;
    }
    /// The same body in a frame rotated by `rot` (orientations: see
    /// [`Frame`]).
    fn rotated(&self, rot: &UnitQuaternion<f64>, frame: Frame) -> Self {
        Body {
            x: rot * self.x,
            v: rot * self.v,
            w: rot * self.w,
            q: match frame {
                Frame::Lab => rot * self.q,
                Frame::Material => rot * self.q * rot.inverse(),
            },
            ..*self
        }
    }
}

/// How a rigid rotation Q acts on orientations. `Lab`: q -> Q q, the body
/// frames turn with the world. `Material`: q -> Q q Q^-1, the world turns
/// and each body's reference axes are relabelled so that an identity
/// orientation stays identity (the frame a total-formulation law that
/// assumes identity orientations at creation needs, see BpmRotational).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Frame {
    Lab,
    Material,
}

/// The solver's pair kinematics of bodies 1 and 2 (as `sphere_pair_d`).
fn kin(b1: &Body, b2: &Body, dt: f64) -> PairKinematics {
    let d = b2.x - b1.x;
    let dist = d.norm();
    let normal = d * (1.0 / dist);
    let gap = dist - b1.r - b2.r;
    let (l1, l2) = (b1.r + 0.5 * gap, b2.r + 0.5 * gap);
    let dv = b2.v - b1.v;
    let d_mid = d - dv * (0.5 * dt);
    let n_mid = d_mid * (1.0 / d_mid.norm());
    PairKinematics {
        kind: PairKind::SphereSphere,
        normal,
        distance: dist,
        gap,
        r1: b1.r,
        r2: b2.r,
        lever1: l1,
        lever2: l2,
        rel_velocity: dv - (b1.w * l1 + b2.w * l2).cross(&n_mid),
        w1: b1.w,
        w2: b2.w,
        q1: b1.q,
        q2: b2.q,
        x1: b1.x,
        x2: b1.x + d,
        m_eff: b1.m * b2.m / (b1.m + b2.m),
        dt,
    }
}

/// Loading modes of a history: body 2 moves relative to body 1.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Tension,
    Compression,
    Shear,
    Bending,
    Twist,
    Mixed,
}
const MODES: [Mode; 6] = [
    Mode::Tension,
    Mode::Compression,
    Mode::Shear,
    Mode::Bending,
    Mode::Twist,
    Mode::Mixed,
];

/// Time step of the histories, s.
const DT: f64 = 1e-7;

fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
        );
        if v.norm() > 0.1 && v.norm() < 0.5 {
            return v.normalize();
        }
    }
}

/// A random pair (radii 0.4-0.6 mm, gap within +-1 % of R1 + R2, random
/// direction and orientations unless `identity`) with velocities that load
/// it in `mode`: per step about `du` m of relative displacement and `dth`
/// rad of relative rotation.
fn random_pair(
    rng: &mut ChaCha8Rng,
    mode: Mode,
    identity: bool,
    du: f64,
    dth: f64,
) -> (Body, Body) {
    random_pair_spun(rng, mode, identity, du, dth, 0.2)
}

/// [`random_pair`] with a common spin of `spin` dth per step on both bodies.
fn random_pair_spun(
    rng: &mut ChaCha8Rng,
    mode: Mode,
    identity: bool,
    du: f64,
    dth: f64,
    spin: f64,
) -> (Body, Body) {
    let r1 = 0.5e-3 * (0.8 + 0.4 * rng.random::<f64>());
    let r2 = 0.5e-3 * (0.8 + 0.4 * rng.random::<f64>());
    let n = unit(rng);
    let d = (r1 + r2) * (1.0 + 0.02 * (rng.random::<f64>() - 0.5));
    let x1 = Vector3::new(1e-4, -2e-4, 3e-4) * rng.random::<f64>();
    let mut b1 = Body::at(x1, r1);
    let mut b2 = Body::at(x1 + n * d, r2);
    if !identity {
        b1.q = UnitQuaternion::from_scaled_axis(unit(rng) * 2.0);
        b2.q = UnitQuaternion::from_scaled_axis(unit(rng) * 2.0);
    }
    let t = (n.cross(&unit(rng))).normalize(); // a tangent
    let (v, w) = (du / DT, dth / DT);
    let common = unit(rng) * (0.3 * v);
    let spin = unit(rng) * (spin * w);
    b1.v = common;
    b2.v = common;
    b1.w = spin;
    b2.w = spin;
    match mode {
        Mode::Tension => b2.v += n * v,
        Mode::Compression => b2.v -= n * v,
        Mode::Shear => b2.v += t * v,
        Mode::Bending => {
            b1.w -= t * (0.5 * w);
            b2.w += t * (0.5 * w);
        }
        Mode::Twist => {
            b1.w -= n * (0.5 * w);
            b2.w += n * (0.5 * w);
        }
        Mode::Mixed => {
            b2.v += unit(rng) * v;
            b1.w += unit(rng) * (0.5 * w);
            b2.w += unit(rng) * (0.5 * w);
        }
    }
    (b1, b2)
}

fn bits(v: &Vector3<f64>) -> [u64; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

fn force_bits(f: &PairForce) -> [[u64; 3]; 3] {
    [bits(&f.force), bits(&f.torque1), bits(&f.torque2)]
}

/// |F| + |T1| + |T2| (a load scale for relative tolerances).
fn load_norm(f: &PairForce) -> f64 {
    f.force.norm() + f.torque1.norm() + f.torque2.norm()
}

// ---------------------------------------------------------------- bond laws

/// What a bond law claims, so that the generic checks skip what does not
/// apply instead of faking it.
#[derive(Debug, Clone, Copy)]
struct BondSpec {
    /// The law carries shear, bending and twist (CentralSpring does not).
    moments: bool,
    /// The law can fail (CentralSpring cannot).
    fails: bool,
    /// The law is stress-free at creation for any orientations (a total
    /// formulation that keeps r0 in the lab frame is not: BpmRotational).
    any_creation_orientation: bool,
    /// Bound on |load| at creation, relative to the law's load scale (0: exact).
    stress_free_tol: f64,
    /// Bound on |F_rot - Q F| relative to |F| + |T1| + |T2| (objectivity).
    objectivity_tol: f64,
    /// Modes along which the energy must be a potential of the force.
    energy_modes: &'static [Mode],
    /// Common spin of both bodies in the energy histories (relative to the
    /// loading rotation): 0 where spinning in place loads a term that is
    /// not a potential.
    energy_spin: f64,
    /// Resolution of the law's angles near zero, rad (0: exact; see
    /// [`BPM_ANGLE_FLOOR`]).
    angle_floor: f64,
}

/// The angle floor of a law that takes its angles as acos(c) of a cosine c
/// computed to a relative error of n u (u = 2^-53, n = 16 roundings: the
/// dot product, the norms and the quaternion rotation before it): an angle
/// of ~0 reads as up to sqrt(2 n u) = 6.0e-8 rad, with the direction of
/// the (accurate) cross products. BpmRotational ports LAMMPS's acos op by op
/// (as LAMMPS, it cannot resolve a bond angle below this), so its loads
/// carry a floor of stiffness x this angle that differs between two frames
/// and is not the gradient of the energy, whose changes along a
/// perturbation are resolved.
const BPM_ANGLE_FLOOR: f64 = 5.96e-8;

/// The force and the torque (per body) that a spurious angle `a` (rad) can
/// carry in a bond of stiffnesses `k` and length `r` (m): the direction
/// shear Ks r a plus the bending term's Ks r a / 2, and the torques
/// Ks r^2 a / 2 + Ks r^2 a / 4 + Kb a (Kb: the larger rotational stiffness).
fn floor_loads(k: &Stiffness, r: f64, a: f64) -> (f64, f64) {
    (
        1.5 * k.shear * r * a,
        (0.75 * k.shear * r * r + k.rotation) * a,
    )
}

/// Materials: the default, and one with strengths a tenth (failures within
/// a history).
fn materials() -> [MaterialParams; 2] {
    let weak = MaterialParams {
        tensile_strength: 1e5,
        shear_strength: 1e5,
        ..Default::default()
    };
    [MaterialParams::default(), weak]
}

fn unbreakable() -> MaterialParams {
    MaterialParams {
        tensile_strength: 1e30,
        shear_strength: 1e30,
        ..Default::default()
    }
}

/// (a) Four bonds in lanes, over 200 seeded histories (each lane its own
/// random pair and mode, 25 steps, some with a failure or a large-twist
/// step, which take the kernel's scalar fallback): `evaluate4` gives the
/// bits of four scalar `evaluate`s, in forces, failures and states. A lane
/// that failed is dropped from the history (as the solver marks it broken).
fn bond_kernel_is_scalar<B: BondLaw>(make: impl Fn(&MaterialParams) -> B, spec: BondSpec) {
    let mut rng = ChaCha8Rng::seed_from_u64(143);
    let mut failures_seen = 0;
    let mut lanes_checked = 0;
    for round in 0..200 {
        let mat = &materials()[round % 2];
        let law = make(mat);
        let mut pairs: [(Body, Body); 4] = std::array::from_fn(|_| {
            let mode = MODES[rng.random_range(0..MODES.len())];
            random_pair(&mut rng, mode, !spec.any_creation_orientation, 3e-6, 4e-3)
        });
        let mut states: [B::State; 4] =
            std::array::from_fn(|l| law.create(&kin(&pairs[l].0, &pairs[l].1, DT)));
        let mut alive = [true; 4];
        for step in 0..25 {
            if alive.iter().any(|a| !a) {
                break;
            }
            if step == 12 && round % 5 == 0 {
                // a twist step beyond the kernel's sine series
                let p = &mut pairs[round / 5 % 4];
                p.1.w += p.0.x.normalize() * (0.05 / DT);
            }
            for p in pairs.iter_mut() {
                p.0.advance(DT);
                p.1.advance(DT);
            }
            let ks: [PairKinematics; 4] =
                std::array::from_fn(|l| kin(&pairs[l].0, &pairs[l].1, DT));
            let mut scalar = states.clone();
            let expected: Vec<_> = (0..4)
                .map(|l| law.evaluate(&mut scalar[l], &ks[l]))
                .collect();
            let mut lanes = states.clone();
            let mut out = [PairForce::default(); 4];
            let mut fail: [Option<Failure>; 4] = [None; 4];
            let [s0, s1, s2, s3] = &mut lanes;
            let [o0, o1, o2, o3] = &mut out;
            let [f0, f1, f2, f3] = &mut fail;
            let k4 = PairKinematics4::from_lanes(&ks);
            let failed = law.evaluate4(
                [s0, s1, s2, s3],
                &k4,
                |l| ks[l],
                [o0, o1, o2, o3],
                [f0, f1, f2, f3],
            );
            assert_eq!(
                failed,
                expected.iter().any(|e| e.failure.is_some()),
                "round {round} step {step}: failure flag"
            );
            for l in 0..4 {
                let e = &expected[l];
                assert_eq!(
                    force_bits(&out[l]),
                    force_bits(&e.force),
                    "round {round} step {step} lane {l}: force {:?} vs scalar {:?}",
                    out[l],
                    e.force
                );
                assert_eq!(
                    format!("{:?}", fail[l]),
                    format!("{:?}", e.failure),
                    "round {round} step {step} lane {l}: failure"
                );
                // Debug prints each f64 in its shortest round-trip form, so
                // equal text is equal bits (signed zeros included)
                assert_eq!(
                    format!("{:?}", lanes[l]),
                    format!("{:?}", scalar[l]),
                    "round {round} step {step} lane {l}: state"
                );
                if e.failure.is_some() {
                    alive[l] = false;
                    failures_seen += 1;
                }
                lanes_checked += 1;
            }
            states = scalar;
        }
    }
    assert!(lanes_checked > 10_000, "{lanes_checked} lanes");
    if spec.fails {
        assert!(
            failures_seen >= 20,
            "only {failures_seen} failures exercised"
        );
    }
}

/// (b) A bond created at the current geometry (random pair, moving and
/// spinning bodies) and evaluated at that geometry with the bodies at rest
/// carries nothing. Exact zero for the incremental laws; for BpmRotational
/// acos resolves an angle near 0 only to sqrt(2 eps) ~ 2e-8 rad (as in
/// LAMMPS), so its loads are bounded by `stress_free_tol` of its strengths.
fn bond_stress_free<B: BondLaw>(make: impl Fn(&MaterialParams) -> B, spec: BondSpec) {
    let mut rng = ChaCha8Rng::seed_from_u64(1431);
    let law = make(&MaterialParams::default());
    for i in 0..200 {
        let mode = MODES[i % MODES.len()];
        let (mut b1, mut b2) =
            random_pair(&mut rng, mode, !spec.any_creation_orientation, 3e-6, 4e-3);
        let mut s = law.create(&kin(&b1, &b2, DT));
        for b in [&mut b1, &mut b2] {
            b.v = Vector3::zeros();
            b.w = Vector3::zeros();
        }
        let k = kin(&b1, &b2, DT);
        let o = law.evaluate(&mut s, &k);
        assert!(o.failure.is_none());
        let st = law.stiffness(&s);
        // load scales: the stiffness times 1 % of the distance (force) and
        // the rotational stiffness times 0.01 rad (moment)
        let f_scale = st.normal * 0.01 * k.distance;
        let m_scale = st.rotation.max(st.normal * k.distance * k.distance) * 0.01;
        let f = o.force;
        let tol = spec.stress_free_tol;
        assert!(
            f.force.norm() <= tol * f_scale
                && f.torque1.norm() <= tol * m_scale
                && f.torque2.norm() <= tol * m_scale,
            "pair {i}: load at creation {f:?} (scales {f_scale:e} N, {m_scale:e} N m)"
        );
        assert!(
            law.energy(&s) <= tol * tol * f_scale * k.distance,
            "energy {}",
            law.energy(&s)
        );
    }
}

/// (c) Objectivity: a 25-step loading history and the same history in a
/// frame rotated by a random Q (positions, velocities, spins, orientations:
/// both [`Frame`]s where the law accepts any creation orientation) give
/// F' = Q F and T' = Q T within `objectivity_tol` of the load plus the
/// loads of the law's angle floor in each frame ([`floor_loads`]).
fn bond_objective<B: BondLaw>(make: impl Fn(&MaterialParams) -> B, spec: BondSpec) {
    let mut rng = ChaCha8Rng::seed_from_u64(1432);
    let law = make(&unbreakable());
    let frames: &[Frame] = if spec.any_creation_orientation {
        &[Frame::Lab, Frame::Material]
    } else {
        &[Frame::Material]
    };
    let mut worst: f64 = 0.0;
    for i in 0..60 {
        let mode = MODES[i % MODES.len()];
        let (a1, a2) = random_pair(&mut rng, mode, !spec.any_creation_orientation, 3e-6, 4e-3);
        let rot =
            UnitQuaternion::from_scaled_axis(unit(&mut rng) * (0.5 + 2.5 * rng.random::<f64>()));
        for &frame in frames {
            let (mut b1, mut b2) = (a1, a2);
            let (mut c1, mut c2) = (a1.rotated(&rot, frame), a2.rotated(&rot, frame));
            let mut s = law.create(&kin(&b1, &b2, DT));
            let mut sr = law.create(&kin(&c1, &c2, DT));
            for step in 0..25 {
                for b in [&mut b1, &mut b2, &mut c1, &mut c2] {
                    b.advance(DT);
                }
                let o = law.evaluate(&mut s, &kin(&b1, &b2, DT));
                let or = law.evaluate(&mut sr, &kin(&c1, &c2, DT));
                assert!(o.failure.is_none() && or.failure.is_none());
                let (f, g) = (o.force, or.force);
                let err = (g.force - rot * f.force).norm()
                    + (g.torque1 - rot * f.torque1).norm()
                    + (g.torque2 - rot * f.torque2).norm();
                let scale = load_norm(&f);
                // the floor of each frame's spurious angles (two frames, a
                // force and two torques: see floor_loads)
                let (ff, ft) =
                    floor_loads(&law.stiffness(&s), (b2.x - b1.x).norm(), spec.angle_floor);
                let floor = 2.0 * (ff + 2.0 * ft);
                if scale < 1e-12 {
                    // a mode the law carries no load in (CentralSpring in
                    // bending and twist: round-off only, the histories'
                    // loads are ~1e-3 N): none in the rotated frame either
                    assert!(load_norm(&g) < 1e-12, "pair {i} ({mode:?}) step {step}");
                    continue;
                }
                worst = worst.max(err / (spec.objectivity_tol * scale + floor));
                assert!(
                    err <= spec.objectivity_tol * scale + floor,
                    "pair {i} ({mode:?}, {frame:?}) step {step}: |F' - Q F| = {err:e} of load {scale:e} (angle floor {floor:e})"
                );
            }
        }
    }
    println!("objectivity: worst error {worst:.2e} of the bound");
}

/// (d) Energy consistency: from a state loaded by a 25-step history in
/// each of `energy_modes`, the central difference of the reported energy
/// over one step of +-h along a random 12-vector of displacements and
/// rotations of both bodies equals minus the virtual work of the base
/// loads, F.(dx2 - dx1) + T1.dth1 + T2.dth2, within 1e-6 of |work| plus
/// twice the work of the angle floor's loads ([`floor_loads`]; for
/// BpmRotational the measured mismatch, 5e-6 to 9e-6 of the work, is the
/// same fraction for h from 1e-2 to 10 times the default: a first-order
/// term, the spurious base loads, not truncation or round-off of dE).
/// h is 1e-4 of the loading displacement: the truncation error is
/// O(h^2) ~ 1e-8 relative and the round-off eps E / (h F) ~ 1e-11.
fn bond_energy_is_potential<B: BondLaw>(make: impl Fn(&MaterialParams) -> B, spec: BondSpec) {
    let mut rng = ChaCha8Rng::seed_from_u64(1433);
    let law = make(&unbreakable());
    let mut worst: f64 = 0.0;
    for i in 0..60 {
        let mode = spec.energy_modes[i % spec.energy_modes.len()];
        let (mut b1, mut b2) = random_pair_spun(
            &mut rng,
            mode,
            !spec.any_creation_orientation,
            3e-6,
            4e-3,
            spec.energy_spin,
        );
        let mut s = law.create(&kin(&b1, &b2, DT));
        for _ in 0..25 {
            b1.advance(DT);
            b2.advance(DT);
            law.evaluate(&mut s, &kin(&b1, &b2, DT));
        }
        for b in [&mut b1, &mut b2] {
            b.v = Vector3::zeros();
            b.w = Vector3::zeros();
        }
        let base = law.evaluate(&mut s, &kin(&b1, &b2, DT)).force;
        let h = 3e-6 * 25.0 * 1e-4;
        let (dx1, dx2) = (unit(&mut rng) * h, unit(&mut rng) * h);
        let (dt1, dt2) = if spec.moments {
            (unit(&mut rng) * (h / 1e-3), unit(&mut rng) * (h / 1e-3))
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        let energy_after = |sign: f64| {
            let mut st = s.clone();
            let (mut c1, mut c2) = (b1, b2);
            c1.v = dx1 * (sign / DT);
            c2.v = dx2 * (sign / DT);
            c1.w = dt1 * (sign / DT);
            c2.w = dt2 * (sign / DT);
            c1.advance(DT);
            c2.advance(DT);
            let o = law.evaluate(&mut st, &kin(&c1, &c2, DT));
            assert!(o.failure.is_none());
            law.energy(&st)
        };
        let de = 0.5 * (energy_after(1.0) - energy_after(-1.0));
        let work = base.force.dot(&(dx2 - dx1)) + base.torque1.dot(&dt1) + base.torque2.dot(&dt2);
        let scale = base.force.norm() * (dx2 - dx1).norm()
            + base.torque1.norm() * dt1.norm()
            + base.torque2.norm() * dt2.norm();
        // the work of the base state's spurious-angle loads, which the
        // energy's resolved changes do not see (twice: either side may err)
        let (ff, ft) = floor_loads(&law.stiffness(&s), (b2.x - b1.x).norm(), spec.angle_floor);
        let floor = 2.0 * (ff * (dx2 - dx1).norm() + ft * (dt1.norm() + dt2.norm()));
        let bound = 1e-6 * scale + floor;
        let err = (de + work).abs();
        worst = worst.max(err / bound);
        assert!(
            err <= bound,
            "pair {i} ({mode:?}): dE = {de:e} J, -work = {:e} J (error {:e} of the work scale, angle floor {:e})",
            -work,
            err / scale,
            floor / scale
        );
    }
    println!("energy: worst error {worst:.2e} of the bound");
}

/// (e) Zero load after failure: a bond driven past its strength in each
/// mode reports the failure, and the failing step's load is zero (the
/// caller then never evaluates it again; tests/suite/dem_bond.rs checks that the
/// solver applies nothing after the failure). The evaluation just before
/// carries a load, so the zero is the failure's doing.
fn bond_zero_after_failure<B: BondLaw>(make: impl Fn(&MaterialParams) -> B, spec: BondSpec) {
    assert!(spec.fails);
    let mut rng = ChaCha8Rng::seed_from_u64(1434);
    let law = make(&MaterialParams::default());
    for i in 0..30 {
        let mode = MODES[i % MODES.len()];
        if mode == Mode::Compression {
            continue; // the laws fail in tension and shear only
        }
        let (mut b1, mut b2) =
            random_pair(&mut rng, mode, !spec.any_creation_orientation, 1e-5, 2e-3);
        let mut s = law.create(&kin(&b1, &b2, DT));
        let mut last = PairForce::default();
        let mut failed = None;
        for step in 0..5000 {
            b1.advance(DT);
            b2.advance(DT);
            let o = law.evaluate(&mut s, &kin(&b1, &b2, DT));
            if let Some(f) = o.failure {
                failed = Some((step, f));
                assert_eq!(
                    force_bits(&o.force),
                    force_bits(&PairForce::default()),
                    "pair {i} ({mode:?}): load in the failing step"
                );
                assert!(f.energy > 0.0, "pair {i}: released energy {}", f.energy);
                // the law-neutral measure: at failure some criterion is
                // reached, overshot by at most the failing step's load
                // increment (these histories fail within a few hundred
                // steps, so one step adds ~10 % of the strength: 1.104
                // seen); unset (0) or NaN fails
                assert!(
                    (1.0..1.5).contains(&f.utilisation),
                    "pair {i} ({mode:?}): utilisation {} at failure",
                    f.utilisation
                );
                // and names its criterion in its own words
                assert!(
                    law.criteria().contains(&law.criterion_name(f.criterion)),
                    "pair {i}: criterion {} not among {:?}",
                    f.criterion,
                    law.criteria()
                );
                break;
            }
            last = o.force;
        }
        let (step, _) = failed.unwrap_or_else(|| panic!("pair {i} ({mode:?}) never failed"));
        assert!(
            step > 0 && load_norm(&last) > 0.0,
            "pair {i}: failed at once"
        );
    }
}

const PFC: BondSpec = BondSpec {
    moments: true,
    fails: true,
    any_creation_orientation: true,
    stress_free_tol: 0.0,
    objectivity_tol: 1e-9,
    energy_modes: &MODES,
    energy_spin: 0.2,
    angle_floor: 0.0,
};

/// BpmRotational: the energy is the quadratic analogue of the total form,
/// a potential of the stretch, twist and bending loads but not of the
/// direction-shear term (documented in bpm_rotational.rs), so (d) checks
/// tension, compression and twist only, without a common spin (spheres
/// spinning in place turn the bond direction in their frames: shear).
const BPM: BondSpec = BondSpec {
    moments: true,
    fails: true,
    any_creation_orientation: false,
    stress_free_tol: 1e-5,
    objectivity_tol: 1e-6,
    energy_modes: &[Mode::Tension, Mode::Compression, Mode::Twist],
    energy_spin: 0.0,
    angle_floor: BPM_ANGLE_FLOOR,
};

/// CentralSpring: no moments, no failure (so (e) does not apply); rotations
/// load nothing, so (d) uses the modes that stretch it.
const CENTRAL: BondSpec = BondSpec {
    moments: false,
    fails: false,
    any_creation_orientation: true,
    stress_free_tol: 0.0,
    objectivity_tol: 1e-9,
    energy_modes: &[Mode::Tension, Mode::Compression, Mode::Shear, Mode::Mixed],
    energy_spin: 0.2,
    angle_floor: 0.0,
};

fn pfc(m: &MaterialParams) -> ParallelBond {
    ParallelBond::from_params(&m.parallel_bond())
}
fn bpm(m: &MaterialParams) -> BpmRotational {
    BpmRotational::from_params(&m.bpm(false))
}
fn central(m: &MaterialParams) -> CentralSpring {
    CentralSpring::from_params(&m.central_spring())
}

#[test]
fn pfc_kernel4_is_scalar_bit_for_bit() {
    bond_kernel_is_scalar(pfc, PFC);
}
#[test]
fn pfc_stress_free_at_creation() {
    bond_stress_free(pfc, PFC);
}
#[test]
fn pfc_objective() {
    bond_objective(pfc, PFC);
}
#[test]
fn pfc_energy_is_potential() {
    bond_energy_is_potential(pfc, PFC);
}
#[test]
fn pfc_zero_load_after_failure() {
    bond_zero_after_failure(pfc, PFC);
}

/// BpmRotational has no batched kernel (the trait's default runs the four
/// lanes one by one); the check guards that default.
#[test]
fn bpm_evaluate4_is_scalar_bit_for_bit() {
    bond_kernel_is_scalar(bpm, BPM);
}
#[test]
fn bpm_stress_free_at_creation() {
    bond_stress_free(bpm, BPM);
}
#[test]
fn bpm_objective() {
    bond_objective(bpm, BPM);
}
#[test]
fn bpm_energy_is_potential() {
    bond_energy_is_potential(bpm, BPM);
}
#[test]
fn bpm_zero_load_after_failure() {
    bond_zero_after_failure(bpm, BPM);
}

#[test]
fn central_kernel4_is_scalar_bit_for_bit() {
    bond_kernel_is_scalar(central, CENTRAL);
}
#[test]
fn central_stress_free_at_creation() {
    bond_stress_free(central, CENTRAL);
}
#[test]
fn central_objective() {
    bond_objective(central, CENTRAL);
}
#[test]
fn central_energy_is_potential() {
    bond_energy_is_potential(central, CENTRAL);
}

// ---------------------------------------------------------------- contact laws

/// LinearContact without damping (restitution 1) and with friction `mu`:
/// the elastic part alone, for the energy and objectivity checks.
fn linear(mu: f64, restitution: f64) -> LinearContact {
    LinearContact::from_params(&LinearContactParams {
        friction: mu,
        restitution,
        ..Default::default()
    })
}

/// A contact history: a random pair starting just apart (gap +2e-3 R1+R2)
/// and approaching at `du` m per step along n, plus a tangential slide of
/// `slide` m per step and random spins.
fn approaching_pair(rng: &mut ChaCha8Rng, du: f64, slide: f64) -> (Body, Body) {
    let (b1, mut b2) = random_pair(rng, Mode::Mixed, false, 0.0, 2e-3);
    let n = (b2.x - b1.x).normalize();
    b2.x = b1.x + n * ((b1.r + b2.r) * (1.0 + 2e-3));
    let t = n.cross(&unit(rng)).normalize();
    b2.v = b1.v - n * (du / DT) + t * (slide / DT);
    (b1, b2)
}

/// (a) Four contacts in lanes, over 200 seeded histories of 60 steps
/// (lanes start apart, come into overlap, stick or slide at the Coulomb
/// limit, some separate again; both Coulomb rules, damped): `evaluate4`
/// gives the bits of four scalar `evaluate`s in outcomes and states.
fn contact_kernel_is_scalar<C: ContactLaw>(make: impl Fn(usize) -> C) {
    let mut rng = ChaCha8Rng::seed_from_u64(1435);
    let (mut slipping, mut separating, mut checked) = (0, 0, 0);
    for round in 0..200 {
        let law = make(round);
        let mut pairs: [(Body, Body); 4] = std::array::from_fn(|_| {
            let slide = [0.0, 2e-8, 2e-6][rng.random_range(0..3)];
            approaching_pair(&mut rng, 1e-7, slide)
        });
        let mut states: [C::State; 4] = std::array::from_fn(|_| C::State::default());
        for step in 0..60 {
            if step == 30 {
                for p in pairs.iter_mut().step_by(2) {
                    // half the lanes reverse and open again
                    p.1.v = p.0.v + (p.0.v - p.1.v) * 2.0;
                }
            }
            for p in pairs.iter_mut() {
                p.0.advance(DT);
                p.1.advance(DT);
            }
            let ks: [PairKinematics; 4] =
                std::array::from_fn(|l| kin(&pairs[l].0, &pairs[l].1, DT));
            let mut scalar = states.clone();
            let expected: Vec<_> = (0..4)
                .map(|l| law.evaluate(&mut scalar[l], &ks[l]))
                .collect();
            let mut lanes = states.clone();
            let [s0, s1, s2, s3] = &mut lanes;
            let k4 = PairKinematics4::from_lanes(&ks);
            let o4 = law.evaluate4([s0, s1, s2, s3], &k4, |l| ks[l]);
            for l in 0..4 {
                let e = &expected[l];
                let at = format!("round {round} step {step} lane {l}");
                assert_eq!(bits(&o4.force.lane(l)), bits(&e.force.force), "{at}: force");
                assert_eq!(
                    bits(&o4.torque1.lane(l)),
                    bits(&e.force.torque1),
                    "{at}: torque1"
                );
                assert_eq!(
                    bits(&o4.torque2.lane(l)),
                    bits(&e.force.torque2),
                    "{at}: torque2"
                );
                assert_eq!(o4.energy.0[l].to_bits(), e.energy.to_bits(), "{at}: energy");
                assert_eq!(
                    o4.dissipated.0[l].to_bits(),
                    e.dissipated.to_bits(),
                    "{at}: dissipated"
                );
                assert_eq!(
                    format!("{:?}", lanes[l]),
                    format!("{:?}", scalar[l]),
                    "{at}: state"
                );
                let overlap = ks[l].gap < 0.0;
                let was = format!("{:?}", states[l]) != format!("{:?}", C::State::default());
                separating += (was && !overlap) as usize;
                // at the Coulomb limit the shear force is mu times the normal one
                let f = e.force.force;
                let fnorm = f.dot(&ks[l].normal);
                let ft = (f - ks[l].normal * fnorm).norm();
                slipping += (overlap && ft > 0.0 && e.dissipated > 0.0 && step > 0) as usize;
                checked += 1;
            }
            states = scalar;
        }
    }
    assert!(checked == 200 * 60 * 4);
    assert!(
        slipping > 1000 && separating > 100,
        "{slipping} slipping, {separating} separating"
    );
}

#[test]
fn linear_contact_kernel4_is_scalar_bit_for_bit() {
    use shsdem::dem::CoulombNormal;
    contact_kernel_is_scalar(|round| {
        LinearContact::from_params(&LinearContactParams {
            coulomb_normal: if round % 2 == 0 {
                CoulombNormal::Elastic
            } else {
                CoulombNormal::Total
            },
            restitution: [1.0, 0.5, 0.1][round % 3],
            ..Default::default()
        })
    });
}

/// (b) Stress-free at zero overlap: exactly touching (gap 0) and apart
/// (gap > 0) give zero force, energy and dissipation, whatever the
/// velocities; the first overlap gives a force that goes to zero with it
/// (|F| <= (kn u + c_n |v_n|) (1 + mu), either Coulomb rule).
#[test]
fn linear_contact_zero_force_at_zero_overlap() {
    let mut rng = ChaCha8Rng::seed_from_u64(1436);
    let law = linear(0.5, 0.5);
    for i in 0..200 {
        let (b1, mut b2) = approaching_pair(&mut rng, 1e-7, 2e-6);
        let n = (b2.x - b1.x).normalize();
        for gap in [0.0, 1e-12, 1e-6] {
            b2.x = b1.x + n * (b1.r + b2.r + gap);
            // "exactly touching" within the round-off of |x2 - x1|: nudge
            // out by an ulp of the distance until the gap reads >= 0
            while kin(&b1, &b2, DT).gap < 0.0 {
                b2.x += n * ((b1.r + b2.r) * f64::EPSILON);
            }
            let k = kin(&b1, &b2, DT);
            assert!(k.gap >= 0.0 && k.gap <= gap + 1e-15);
            let mut s = LinearContactState::default();
            let o = law.evaluate(&mut s, &k);
            assert_eq!(
                force_bits(&o.force),
                force_bits(&PairForce::default()),
                "pair {i} gap {gap}"
            );
            assert_eq!((o.energy, o.dissipated), (0.0, 0.0));
        }
        b2.x = b1.x + n * (b1.r + b2.r - 1e-12);
        let k = kin(&b1, &b2, DT);
        let mut s = LinearContactState::default();
        let o = law.evaluate(&mut s, &k);
        let kn = law.kn(PairKind::SphereSphere, k.r1, k.r2);
        let fn_total = -k.gap * kn + law.cn(kn, k.m_eff) * k.rel_velocity.dot(&k.normal).abs();
        let bound = fn_total * (1.0 + law.friction);
        assert!(
            o.force.force.norm() <= bound * (1.0 + 1e-12),
            "pair {i}: {:?} > {bound:e}",
            o.force
        );
    }
}
use shsdem::dem::laws::linear_contact::LinearContactState;

/// (c) Objectivity of the contact: a 40-step history into overlap (stick
/// and slip) and the same history rigidly rotated (both [`Frame`]s) give
/// the rotated forces and torques within 1e-9 of the load (round-off of the
/// rotated positions in the overlap, eps (R1 + R2) / u ~ 1e-12, amplified
/// by the carried shear).
#[test]
fn linear_contact_objective() {
    let mut rng = ChaCha8Rng::seed_from_u64(1437);
    let law = linear(0.5, 0.5);
    let mut worst: f64 = 0.0;
    for i in 0..60 {
        let slide = [0.0, 2e-8, 2e-6][i % 3];
        let (a1, a2) = approaching_pair(&mut rng, 1e-7, slide);
        let rot =
            UnitQuaternion::from_scaled_axis(unit(&mut rng) * (0.5 + 2.5 * rng.random::<f64>()));
        for frame in [Frame::Lab, Frame::Material] {
            let (mut b1, mut b2) = (a1, a2);
            let (mut c1, mut c2) = (a1.rotated(&rot, frame), a2.rotated(&rot, frame));
            let (mut s, mut sr) = (LinearContactState::default(), LinearContactState::default());
            for step in 0..40 {
                for b in [&mut b1, &mut b2, &mut c1, &mut c2] {
                    b.advance(DT);
                }
                let f = law.evaluate(&mut s, &kin(&b1, &b2, DT)).force;
                let g = law.evaluate(&mut sr, &kin(&c1, &c2, DT)).force;
                let err = (g.force - rot * f.force).norm()
                    + (g.torque1 - rot * f.torque1).norm()
                    + (g.torque2 - rot * f.torque2).norm();
                let scale = load_norm(&f);
                if scale == 0.0 {
                    assert_eq!(load_norm(&g), 0.0, "pair {i} step {step}");
                    continue;
                }
                worst = worst.max(err / scale);
                assert!(
                    err <= 1e-9 * scale,
                    "pair {i} ({frame:?}) step {step}: {err:e} of {scale:e}"
                );
            }
        }
    }
    println!("contact objectivity: worst relative error {worst:.2e}");
}

/// (d) The reported elastic energy kn u^2/2 + |Fs|^2/(2 ks) is a potential
/// of the force while the contact sticks (no dashpot, mu large): central
/// differences as for the bonds, within 1e-6.
#[test]
fn linear_contact_energy_is_potential() {
    let mut rng = ChaCha8Rng::seed_from_u64(1438);
    let law = linear(1e3, 1.0);
    let mut worst: f64 = 0.0;
    for i in 0..60 {
        let (mut b1, mut b2) = approaching_pair(&mut rng, 1e-7, 5e-8);
        let mut s = LinearContactState::default();
        for _ in 0..40 {
            b1.advance(DT);
            b2.advance(DT);
            law.evaluate(&mut s, &kin(&b1, &b2, DT));
        }
        for b in [&mut b1, &mut b2] {
            b.v = Vector3::zeros();
            b.w = Vector3::zeros();
        }
        let base = law.evaluate(&mut s, &kin(&b1, &b2, DT));
        assert!(base.energy > 0.0 && s.shear_force.norm() > 0.0);
        let h = 1e-7 * 20.0 * 1e-4;
        let (dx1, dx2) = (unit(&mut rng) * h, unit(&mut rng) * h);
        let (dt1, dt2) = (unit(&mut rng) * (h / 1e-3), unit(&mut rng) * (h / 1e-3));
        let energy_after = |sign: f64| {
            let mut st = s;
            let (mut c1, mut c2) = (b1, b2);
            c1.v = dx1 * (sign / DT);
            c2.v = dx2 * (sign / DT);
            c1.w = dt1 * (sign / DT);
            c2.w = dt2 * (sign / DT);
            c1.advance(DT);
            c2.advance(DT);
            let o = law.evaluate(&mut st, &kin(&c1, &c2, DT));
            assert_eq!(o.dissipated, 0.0, "pair {i} slips");
            o.energy
        };
        let de = 0.5 * (energy_after(1.0) - energy_after(-1.0));
        let f = base.force;
        let work = f.force.dot(&(dx2 - dx1)) + f.torque1.dot(&dt1) + f.torque2.dot(&dt2);
        let scale = f.force.norm() * (dx2 - dx1).norm()
            + f.torque1.norm() * dt1.norm()
            + f.torque2.norm() * dt2.norm();
        let err = (de + work).abs() / scale;
        worst = worst.max(err);
        assert!(
            err <= 1e-6,
            "pair {i}: dE = {de:e} J, -work = {:e} J ({err:e})",
            -work
        );
    }
    println!("contact energy: worst relative error {worst:.2e}");
}

/// (e) Zero load after separation: a contact loaded in overlap (stick and
/// slip) that opens gives zero force, energy and (after the booking of the
/// step it opens) zero dissipation, and its history is reset, so that the
/// next touch starts without shear.
#[test]
fn linear_contact_zero_load_after_separation() {
    let mut rng = ChaCha8Rng::seed_from_u64(1439);
    let law = linear(0.5, 0.5);
    for i in 0..60 {
        // stick (2e-8 per step) and slip (2e-7: the shear reaches mu Fn
        // within the 20 steps in overlap); a faster slide would open the
        // gap geometrically (40 x 2e-6 m across a 1e-3 m distance adds
        // 3e-6 m, more than the approach)
        let slide = [2e-8, 2e-7][i % 2];
        let (mut b1, mut b2) = approaching_pair(&mut rng, 1e-7, slide);
        let mut s = LinearContactState::default();
        let mut loaded = false;
        for _ in 0..40 {
            b1.advance(DT);
            b2.advance(DT);
            let o = law.evaluate(&mut s, &kin(&b1, &b2, DT));
            loaded |= o.force.force.norm() > 0.0;
        }
        assert!(loaded && s.shear_force.norm() > 0.0);
        b2.v = b1.v + (b2.x - b1.x).normalize() * (1e-6 / DT);
        let mut opened = 0;
        for _ in 0..80 {
            b1.advance(DT);
            b2.advance(DT);
            let k = kin(&b1, &b2, DT);
            let o = law.evaluate(&mut s, &k);
            if k.gap >= 0.0 {
                assert_eq!(
                    force_bits(&o.force),
                    force_bits(&PairForce::default()),
                    "pair {i}"
                );
                assert_eq!(o.energy, 0.0);
                if opened > 0 {
                    assert_eq!(o.dissipated, 0.0, "pair {i}: dissipation after opening");
                }
                assert_eq!(
                    format!("{s:?}"),
                    format!("{:?}", LinearContactState::default())
                );
                opened += 1;
            }
        }
        assert!(opened > 10, "pair {i} did not open");
    }
}
