//! The LAMMPS `bond_style bpm/rotational` law (BPM package, LAMMPS 22Jul2025;
//! Wang 2009, Mora & Wang 2009, damping after Wang, Alonso-Marroquin & Guo
//! 2015), ported operation by operation so that the native solver and LAMMPS
//! run the same physics (and, on the same kinematics, the same floating-point
//! numbers).
//!
//! Conventions (LAMMPS names in brackets): body 1 is the bond's first
//! particle (the smaller atom id, `i1`), body 2 the second (`i2`). The bond
//! vector points from 2 to 1, r = x1 - x2, and its value r0 at creation is
//! kept in the lab frame (total formulation; orientations start as identity).
//! All elastic loads are computed in body 2's frame and rotated back by q2.
//!
//! Elastic part, in body 2's frame (rb = q2^-1 r):
//! - normal force Fr = Kr (|r| - |r0|), positive in tension, along rb;
//! - the "shear" of the bond direction: gamma = angle between r0 and rb; a
//!   force Ks |r| gamma along rb x (rb x r0) (normalised) and a torque
//!   Ks |r|^2 gamma / 2 along r0 x rb (normalised);
//! - the relative rotation q21 = mq^-1 (q2^-1 q1) mq, expressed in the frame
//!   whose z axis is rb (mq: the X'Y'Z' rotation of Mora & Wang taking z to
//!   rb): twist angle psi = 2 acos(q21_w / sqrt(q21_w^2 + q21_z^2)) with the
//!   sign of q21_z; bending angle theta = acos(w^2 - x^2 - y^2 + z^2) in the
//!   plane direction phi; twist moment Tt = Kt psi along z, bending moment Tb
//!   = Kb theta (-sin phi, cos phi, 0), an extra shear force
//!   -Ks |r| theta (cos phi, sin phi, 0) / 2 and torque
//!   Ks |r|^2 theta (sin phi, -cos phi, 0) / 4, all rotated by mq;
//! - force on body 2: q2 (Fr rb/|r| + Fs); torque on body 2:
//!   q2 (Ts + Tt + Tb); torque on body 1: q2 (Ts - Tt - Tb) (the shear torque
//!   acts on both as if the force acted at the bond's midpoint).
//!
//! Breaking: B = max(0, Fr/Fcr + |Fs|/Fcs + |Tb|/Tcb + |Tt|/Tct); the bond
//! breaks in the step where B >= 1 and then carries nothing (the force of
//! that step is zero). Otherwise damping is added (lab frame, rhat = r/|r|):
//! normal gn (v1.rhat - v2.rhat) rhat, tangential gs (s1 - s2) with the
//! objective velocities s1 = -w1 x r/2 - (vt2 - vt1)/2, s2 = w2 x r/2 +
//! (vt2 - vt1)/2 (and its torque r x F/2 on both), rolling
//! gr r x (w1 x rhat - w2 x rhat)/2 and twisting gt ((w1 - w2).rhat) rhat/2
//! (+ on body 2, - on body 1). With `smooth` every force and torque is then
//! scaled by 1 - B^4 (1 without).
//!
//! Parameters: [`BpmParams`], `[bond] law = "bpm"` in a parameter file:
//!
//! | key | symbol | unit | default (Table I) | range |
//! |---|---|---|---|---|
//! | `modulus` | E_b | Pa | 10e6 | > 0 |
//! | `poisson` | nu_b | - | 0.3 | (-1, 0.5]; only for kappa_b when `kappa` is absent |
//! | `kappa` | kn_b/ks_b | - | 2 (1 + nu_b) = 2.6 | > 0 |
//! | `tensile_strength` | sigma_t | Pa | 1e6 | > 0 |
//! | `shear_strength` | sigma_s | Pa | 1e6 | > 0 |
//! | `radius_ratio` | lambda = r_b / min(R1, R2) | - | 0.5 | (0, 1] |
//! | `smooth` | - | - | false | LAMMPS `smooth yes` when true |
//!
//! Restrictions: dampings gn, gs, gr, gt are 0 from a parameter file (the
//! paper's bond has none); orientations must start as identity (total
//! formulation from the creation state); brittle unless `smooth`.
//!
//! The coefficients follow from the
//! parallel bond ([`BpmRotational::from_params`], per pair from
//! its radii, damping 0): Kr = kn_b A, Ks = ks_b A, Kt = ks_b J, Kb = kn_b I,
//! Fcr = sigma_t A, Fcs = sigma_s A, Tct = sigma_s J / r_b, Tcb = sigma_t I / r_b.
//! Note the LAMMPS `bond_coeff` order `Kr Ks Kt Kb Fcr Fcs Tct Tcb gn gs gr
//! gt`: the 7th value is the twist limit, the 8th the bending limit.

use super::parallel_bond::{ParallelBond, ParallelBondParams};
use super::{
    BondLaw, BondOutcome, BondReport, Failure, FailureMode, PairForce, PairKinematics, Stiffness,
};
use crate::error::Result;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, SQRT_2};

/// The law's parameters, SI units, Table I by default; every key optional
/// in a parameter file (`[bond] law = "bpm"`). The elastic and strength
/// keys are the parallel bond's ([`ParallelBondParams`]), mapped onto the
/// LAMMPS coefficients by [`BpmCoeffs::from_parallel_bond`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BpmParams {
    /// E_b: bond Young's modulus, Pa, > 0. Table I: 10 MPa.
    pub modulus: f64,
    /// nu_b: Poisson ratio in (-1, 0.5], used only for kappa_b when
    /// `kappa` is absent. Table I: 0.3.
    pub poisson: f64,
    /// kappa_b = kn_b/ks_b, > 0; absent: 2 (1 + nu_b).
    pub kappa: Option<f64>,
    /// sigma_t: tensile strength, Pa, > 0 (Fcr = sigma_t A, Tcb =
    /// sigma_t I / r_b). Table I: 1 MPa.
    pub tensile_strength: f64,
    /// sigma_s: shear strength, Pa, > 0 (Fcs = sigma_s A, Tct =
    /// sigma_s J / r_b). Table I: 1 MPa.
    pub shear_strength: f64,
    /// lambda = r_b / min(R1, R2), in (0, 1]. Table I: 0.5.
    pub radius_ratio: f64,
    /// Scale the loads by 1 - B^4 before the bond breaks (LAMMPS's
    /// `smooth yes`); false (`smooth no`, default) keeps bonds brittle.
    pub smooth: bool,
}

impl Default for BpmParams {
    fn default() -> Self {
        Self::of_beam(&ParallelBondParams::default(), false)
    }
}

impl BpmParams {
    /// The parallel bond's parameters with `smooth`.
    pub fn of_beam(p: &ParallelBondParams, smooth: bool) -> Self {
        Self {
            modulus: p.modulus,
            poisson: p.poisson,
            kappa: p.kappa,
            tensile_strength: p.tensile_strength,
            shear_strength: p.shear_strength,
            radius_ratio: p.radius_ratio,
            smooth,
        }
    }

    /// The parallel bond the coefficients are mapped from.
    pub fn beam(&self) -> ParallelBondParams {
        ParallelBondParams {
            modulus: self.modulus,
            poisson: self.poisson,
            kappa: self.kappa,
            tensile_strength: self.tensile_strength,
            shear_strength: self.shear_strength,
            radius_ratio: self.radius_ratio,
        }
    }

    /// Check every field; the error names it as `bond.<field>`.
    pub fn validate(&self) -> Result<()> {
        self.beam().validate()
    }
}

/// The coefficients of one LAMMPS bond type, SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BpmCoeffs {
    /// Kr: normal stiffness, N/m.
    pub kr: f64,
    /// Ks: shear stiffness, N/m.
    pub ks: f64,
    /// Kt: twisting stiffness, N m/rad.
    pub kt: f64,
    /// Kb: bending stiffness, N m/rad.
    pub kb: f64,
    /// Fcr: critical normal (tensile) force, N.
    pub fcr: f64,
    /// Fcs: critical shear force, N.
    pub fcs: f64,
    /// Tct: critical twisting moment, N m (the 7th `bond_coeff` value).
    pub tct: f64,
    /// Tcb: critical bending moment, N m (the 8th `bond_coeff` value).
    pub tcb: f64,
    /// gn: normal damping, N s/m.
    pub gn: f64,
    /// gs: tangential (sliding) damping, N s/m.
    pub gs: f64,
    /// gr: rolling damping, N s/m (times m^2/rad: torque = gr |r| |r| dw / 2).
    pub gr: f64,
    /// gt: twisting damping, N m s/rad.
    pub gt: f64,
}

impl BpmCoeffs {
    /// [`BpmCoeffs::from_parallel_bond`] of the parallel bond of `p`.
    pub fn from_params(p: &ParallelBondParams, r1: f64, r2: f64) -> Self {
        Self::from_parallel_bond(&ParallelBond::from_params(p), r1, r2)
    }

    /// The mapping from the parallel bond for a pair of radii r1, r2 (damping 0).
    pub fn from_parallel_bond(p: &ParallelBond, r1: f64, r2: f64) -> Self {
        let (a, i, j, rb) = disc(p.radius_ratio, r1, r2);
        let kn = p.modulus / (r1 + r2);
        let ks = kn / p.kappa;
        Self {
            kr: kn * a,
            ks: ks * a,
            kt: ks * j,
            kb: kn * i,
            fcr: p.tensile_strength * a,
            fcs: p.shear_strength * a,
            tct: p.shear_strength * j / rb,
            tcb: p.tensile_strength * i / rb,
            gn: 0.0,
            gs: 0.0,
            gr: 0.0,
            gt: 0.0,
        }
    }

    /// The `bond_coeff` arguments after the type, in LAMMPS order
    /// (Kr Ks Kt Kb Fcr Fcs Tct Tcb gn gs gr gt).
    pub fn lammps_args(&self) -> [f64; 12] {
        [
            self.kr, self.ks, self.kt, self.kb, self.fcr, self.fcs, self.tct, self.tcb, self.gn,
            self.gs, self.gr, self.gt,
        ]
    }
}

/// A, I, J and r_b of the bond disc of radius lambda min(r1, r2).
fn disc(lambda: f64, r1: f64, r2: f64) -> (f64, f64, f64, f64) {
    let rb = lambda * r1.min(r2);
    (
        PI * rb * rb,
        PI * rb.powi(4) / 4.0,
        PI * rb.powi(4) / 2.0,
        rb,
    )
}

/// The law: fixed coefficients, or coefficients per pair from a material.
#[derive(Debug, Clone, Copy)]
pub struct BpmRotational {
    /// The coefficients of every bond when `per_pair` is `None`; with
    /// `per_pair` only the dampings are taken from here (the elastic and
    /// strength values follow from the material and the pair radii).
    pub coeffs: BpmCoeffs,
    /// `smooth yes`: forces scaled by 1 - B^4.
    pub smooth: bool,
    /// The parallel bond whose material gives each bond's coefficients at
    /// creation (from its radii), or `None` for fixed `coeffs`.
    pub per_pair: Option<ParallelBond>,
}

impl BpmRotational {
    /// The bpm/rotational equivalent of the parallel bond of `m`: the
    /// coefficients of each bond are computed at creation from its radii (for
    /// equal radii R = 0.5 mm and Table I: the numbers of peers.md), damping 0.
    pub fn from_params(p: &BpmParams) -> Self {
        let beam = ParallelBond::from_params(&p.beam());
        Self {
            coeffs: BpmCoeffs::from_parallel_bond(&beam, 1.0, 1.0),
            smooth: p.smooth,
            per_pair: Some(beam),
        }
    }

    /// Fixed coefficients for every bond (one LAMMPS bond type).
    pub fn from_coeffs(coeffs: BpmCoeffs, smooth: bool) -> Self {
        Self {
            coeffs,
            smooth,
            per_pair: None,
        }
    }

    /// The coefficients a bond between radii r1, r2 gets.
    pub fn coeffs_for(&self, r1: f64, r2: f64) -> BpmCoeffs {
        match &self.per_pair {
            None => self.coeffs,
            Some(p) => {
                let mut c = BpmCoeffs::from_parallel_bond(p, r1, r2);
                c.gn = self.coeffs.gn;
                c.gs = self.coeffs.gs;
                c.gr = self.coeffs.gr;
                c.gt = self.coeffs.gt;
                c
            }
        }
    }
}

/// State of one bond.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BpmState {
    /// The bond's coefficients.
    pub coeffs: BpmCoeffs,
    /// Bond radius for the stress outputs (lambda min(R1, R2), or
    /// 2 sqrt(Kb/Kr) for fixed coefficients), m.
    pub radius: f64,
    /// |r0|, m.
    pub r0_mag: f64,
    /// r0 / |r0| in the lab frame (r = x1 - x2 at creation).
    pub r0_dir: [f64; 3],
    /// Fr of the last evaluation (tension positive, unsmoothed), N.
    pub fr: f64,
    /// Shear force on body 2 (lab frame, unsmoothed), N.
    pub fs: Vector3<f64>,
    /// Twisting moment on body 2 (lab frame, unsmoothed), N m.
    pub tt: Vector3<f64>,
    /// Bending moment on body 2 (lab frame, unsmoothed), N m.
    pub tb: Vector3<f64>,
    /// The breaking measure B of the last evaluation.
    pub breaking: f64,
    /// Unit normal from 1 to 2 at the last evaluation.
    pub normal: Vector3<f64>,
}

impl BpmState {
    fn area(&self) -> f64 {
        PI * self.radius * self.radius
    }
    /// Eq. 4 analogue: Fr/A + |Tb| r_b / I, Pa.
    pub fn sigma_t_max(&self) -> f64 {
        let rb = self.radius;
        self.fr / self.area() + self.tb.norm() * rb / (PI * rb.powi(4) / 4.0)
    }
    /// Eq. 5 analogue: |Fs|/A + |Tt| r_b / J, Pa.
    pub fn sigma_s_max(&self) -> f64 {
        let rb = self.radius;
        self.fs.norm() / self.area() + self.tt.norm() * rb / (PI * rb.powi(4) / 2.0)
    }
    /// Elastic energy of springs with the current loads (the quadratic
    /// analogue; the total form is not exactly a potential in shear), J.
    pub fn energy(&self) -> f64 {
        let c = &self.coeffs;
        let e = |f2: f64, k: f64| if k > 0.0 { f2 / (2.0 * k) } else { 0.0 };
        e(self.fr * self.fr, c.kr)
            + e(self.fs.norm_squared(), c.ks)
            + e(self.tt.norm_squared(), c.kt)
            + e(self.tb.norm_squared(), c.kb)
    }
}

// ---- the LAMMPS MathExtra operations, with the same operation order ----

type V = [f64; 3];
type Q = [f64; 4];

#[inline(always)]
fn dot(a: &V, b: &V) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline(always)]
fn cross(a: &V, b: &V) -> V {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
#[inline(always)]
fn scale(s: f64, a: &V) -> V {
    [s * a[0], s * a[1], s * a[2]]
}
#[inline(always)]
fn add(a: &V, b: &V) -> V {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline(always)]
fn sub(a: &V, b: &V) -> V {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline(always)]
fn len(a: &V) -> f64 {
    dot(a, a).sqrt()
}
/// Normalise in place when nonzero (else leave as is).
#[inline(always)]
fn normalize(a: &mut V) {
    let n2 = dot(a, a);
    if n2 > 0.0 {
        let s = 1.0 / n2.sqrt();
        a[0] *= s;
        a[1] *= s;
        a[2] *= s;
    }
}
#[inline(always)]
fn conj(q: &Q) -> Q {
    [q[0], -q[1], -q[2], -q[3]]
}
/// Hamilton product a b (scalar first).
#[inline(always)]
fn qmul(a: &Q, b: &Q) -> Q {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + b[0] * a[1] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] + b[0] * a[2] + a[3] * b[1] - a[1] * b[3],
        a[0] * b[3] + b[0] * a[3] + a[1] * b[2] - a[2] * b[1],
    ]
}
/// Rotate v by q: q v q*, as (q v) then times q*.
#[inline(always)]
fn qrot(a: &Q, v: &V) -> V {
    let t0 = -a[1] * v[0] - a[2] * v[1] - a[3] * v[2];
    let t1 = a[0] * v[0] + a[2] * v[2] - a[3] * v[1];
    let t2 = a[0] * v[1] + a[3] * v[0] - a[1] * v[2];
    let t3 = a[0] * v[2] + a[1] * v[1] - a[2] * v[0];
    [
        -a[1] * t0 + a[0] * t1 - a[3] * t2 + a[2] * t3,
        -a[2] * t0 + a[3] * t1 + a[0] * t2 - a[1] * t3,
        -a[3] * t0 - a[2] * t1 + a[1] * t2 + a[0] * t3,
    ]
}
#[inline(always)]
fn acos_clamped(c: f64) -> f64 {
    c.clamp(-1.0, 1.0).acos()
}
#[inline(always)]
fn quat(q: &UnitQuaternion<f64>) -> Q {
    let c = q.quaternion();
    [c.w, c.i, c.j, c.k]
}
#[inline(always)]
fn arr(v: &Vector3<f64>) -> V {
    [v.x, v.y, v.z]
}
#[inline(always)]
fn vec(v: &V) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

/// Elastic loads of one evaluation.
struct Elastic {
    force1on2: V,
    torque1on2: V,
    torque2on1: V,
    fr: f64,
    fs: V,
    tt: V,
    tb: V,
    breaking: f64,
}

/// The elastic part and the breaking measure (body 2's frame, rotated back)
/// of the bond vector `r` (|r| and 1/|r| given, as `rm`) with reference `r0`
/// (|r0| given), orientations `q` = (q1, q2).
fn elastic(c: &BpmCoeffs, r: &V, rm: (f64, f64), r0: &V, r0_mag: f64, q: (&Q, &Q)) -> Elastic {
    let (r_mag, r_mag_inv) = rm;
    let (q1, q2) = q;
    let (kr, ks) = (c.kr, c.ks);
    let r0_mag_inv = 1.0 / r0_mag;
    let q2inv = conj(q2);
    let rb = qrot(&q2inv, r);
    let fr = kr * (r_mag - r0_mag);
    let mut f_rot = scale(fr * r_mag_inv, &rb);

    // the bond direction turned away from r0 (in body 2's frame)
    let cg = dot(r0, &rb) * r_mag_inv * r0_mag_inv;
    let gamma = acos_clamped(cg);
    let mut s = cross(&rb, &cross(&rb, r0));
    normalize(&mut s);
    let mut fs = scale(ks * r_mag * gamma, &s);
    let mut t = cross(r0, &rb);
    normalize(&mut t);
    let mut ts = scale(0.5 * r_mag * ks * r_mag * gamma, &t);

    // mq: the rotation taking z to rb (X'Y'Z' of Wang & Mora)
    let mut mq = [0.0; 4];
    mq[0] = SQRT_2 * 0.5 * ((r_mag + rb[2]).max(0.0) * r_mag_inv).sqrt();
    let rxy = (rb[0] * rb[0] + rb[1] * rb[1]).sqrt();
    if rxy != 0.0 {
        let mut m1 = -SQRT_2 * 0.5 / rxy;
        m1 *= ((r_mag - rb[2]).max(0.0) * r_mag_inv).sqrt();
        let m2 = -m1;
        mq[1] = m1 * rb[1];
        mq[2] = m2 * rb[0];
    }

    // relative rotation in the bond frame
    let qp21 = qmul(&q2inv, q1);
    let qtmp = qmul(&conj(&mq), &qp21);
    let q21 = qmul(&qtmp, &mq);
    let wz = (q21[0] * q21[0] + q21[3] * q21[3]).sqrt();
    let mut psi = if wz != 0.0 {
        2.0 * acos_clamped(q21[0] / wz)
    } else {
        0.0
    };
    if q21[3] < 0.0 {
        psi = -psi;
    }
    if q21[3] == 0.0 {
        psi = 0.0;
    }
    let theta = acos_clamped(q21[0] * q21[0] - q21[1] * q21[1] - q21[2] * q21[2] + q21[3] * q21[3]);
    let mag_out = q21[0] * q21[0] + q21[3] * q21[3];
    let mag_in = q21[1] * q21[1] + q21[2] * q21[2];
    let (cos_phi, sin_phi) = if mag_in == 0.0 {
        (0.0, 0.0)
    } else if mag_out == 0.0 {
        (q21[2] / mag_in.sqrt(), -q21[1] / mag_in.sqrt())
    } else {
        let d = (mag_out * mag_in).sqrt();
        (
            (q21[1] * q21[3] + q21[0] * q21[2]) / d,
            (q21[2] * q21[3] - q21[0] * q21[1]) / d,
        )
    };
    let kb = c.kb;
    let tbp = [-kb * theta * sin_phi, kb * theta * cos_phi, 0.0];
    let ttp = [0.0, 0.0, c.kt * psi];
    let fsp = [
        -0.5 * ks * r_mag * theta * cos_phi,
        -0.5 * ks * r_mag * theta * sin_phi,
        0.0,
    ];
    let tsp = [
        0.25 * ks * r_mag * r_mag * theta * sin_phi,
        -0.25 * ks * r_mag * r_mag * theta * cos_phi,
        0.0,
    ];
    fs = add(&fs, &qrot(&mq, &fsp));
    ts = add(&ts, &qrot(&mq, &tsp));
    let tb = qrot(&mq, &tbp);
    let tt = qrot(&mq, &ttp);

    f_rot = add(&f_rot, &fs);
    let force1on2 = qrot(q2, &f_rot);
    let torque1on2 = qrot(q2, &add(&add(&ts, &tt), &tb));
    let torque2on1 = qrot(q2, &sub(&sub(&ts, &tt), &tb));
    let breaking = fr / c.fcr + len(&fs) / c.fcs + len(&tb) / c.tcb + len(&tt) / c.tct;
    Elastic {
        force1on2,
        torque1on2,
        torque2on1,
        fr,
        fs,
        tt,
        tb,
        breaking: breaking.max(0.0),
    }
}

impl BondLaw for BpmRotational {
    type State = BpmState;

    fn create(&self, k: &PairKinematics) -> BpmState {
        let coeffs = self.coeffs_for(k.r1, k.r2);
        let radius = match &self.per_pair {
            Some(p) => p.radius_ratio * k.r1.min(k.r2),
            None => 2.0 * (coeffs.kb / coeffs.kr).sqrt(),
        };
        let d = sub(&arr(&k.x1), &arr(&k.x2));
        let r = len(&d);
        let rinv = 1.0 / r;
        BpmState {
            coeffs,
            radius,
            r0_mag: r,
            r0_dir: scale(rinv, &d),
            fr: 0.0,
            fs: Vector3::zeros(),
            tt: Vector3::zeros(),
            tb: Vector3::zeros(),
            breaking: 0.0,
            normal: k.normal,
        }
    }

    fn evaluate(&self, s: &mut BpmState, k: &PairKinematics) -> BondOutcome {
        let c = s.coeffs;
        let r0 = scale(s.r0_mag, &s.r0_dir);
        let r = sub(&arr(&k.x1), &arr(&k.x2));
        let r_mag = dot(&r, &r).sqrt();
        let r_mag_inv = 1.0 / r_mag;
        let rhat = scale(r_mag_inv, &r);
        let (q1, q2) = (quat(&k.q1), quat(&k.q2));
        let e = elastic(&c, &r, (r_mag, r_mag_inv), &r0, s.r0_mag, (&q1, &q2));
        s.fr = e.fr;
        s.fs = k.q2 * vec(&e.fs);
        s.tt = k.q2 * vec(&e.tt);
        s.tb = k.q2 * vec(&e.tb);
        s.breaking = e.breaking;
        s.normal = k.normal;
        if e.breaking >= 1.0 {
            let terms = [
                e.fr / c.fcr,
                len(&e.fs) / c.fcs,
                len(&e.tb) / c.tcb,
                len(&e.tt) / c.tct,
            ];
            // the dominant term (the first of equals), and the paper's class
            let mut dominant = 0;
            for (t, v) in terms.iter().enumerate() {
                if *v > terms[dominant] {
                    dominant = t;
                }
            }
            let mode = if dominant == 0 {
                FailureMode::Tension
            } else {
                FailureMode::Shear
            };
            return BondOutcome {
                force: PairForce::default(),
                failure: Some(Failure {
                    mode,
                    criterion: dominant as u8,
                    utilisation: e.breaking,
                    sigma_t_max: s.sigma_t_max(),
                    sigma_s_max: s.sigma_s_max(),
                    energy: s.energy(),
                }),
            };
        }
        let (mut f12, mut t12, mut t21) = (e.force1on2, e.torque1on2, e.torque2on1);
        if c.gn != 0.0 || c.gs != 0.0 || c.gr != 0.0 || c.gt != 0.0 {
            // damping (lab frame); v2 - v1 from the relative contact velocity
            let (w1, w2) = (arr(&k.w1), arr(&k.w2));
            let dv = arr(&(k.rel_velocity - k.w2.cross(&k.branch2()) + k.w1.cross(&k.branch1())));
            let dvn = dot(&dv, &rhat);
            // normal: gn (v1.rhat - v2.rhat) rhat
            f12 = add(&f12, &scale(-c.gn * dvn, &rhat));
            // tangential objective velocities
            let half_dvt = scale(0.5, &sub(&dv, &scale(dvn, &rhat)));
            let s1 = sub(&scale(-0.5, &cross(&w1, &r)), &half_dvt);
            let s2 = add(&scale(0.5, &cross(&w2, &r)), &half_dvt);
            let fsd = scale(c.gs, &sub(&s1, &s2));
            f12 = add(&f12, &fsd);
            let td = scale(0.5, &cross(&r, &fsd));
            t12 = add(&t12, &td);
            t21 = add(&t21, &td);
            // rolling
            let vroll = sub(&cross(&w1, &rhat), &cross(&w2, &rhat));
            let td = scale(0.5 * c.gr, &cross(&r, &vroll));
            t12 = add(&t12, &td);
            t21 = sub(&t21, &td);
            // twisting
            let wn = scale(dot(&w1, &rhat), &rhat);
            let wn2 = scale(dot(&w2, &rhat), &rhat);
            let td = scale(0.5 * c.gt, &sub(&wn, &wn2));
            t12 = add(&t12, &td);
            t21 = sub(&t21, &td);
        }
        let sm = if self.smooth {
            let b2 = e.breaking * e.breaking;
            1.0 - b2 * b2
        } else {
            1.0
        };
        BondOutcome {
            force: PairForce {
                force: vec(&f12) * sm,
                torque1: vec(&t21) * sm,
                torque2: vec(&t12) * sm,
            },
            failure: None,
        }
    }

    fn report(&self, s: &BpmState) -> BondReport {
        let n = s.normal;
        BondReport {
            normal_force: -s.fr,
            shear_force: s.fs,
            twist_moment: s.tt.dot(&n),
            bending_moment: s.tb,
            sigma_t_max: s.sigma_t_max(),
            sigma_s_max: s.sigma_s_max(),
            energy: s.energy(),
        }
    }

    fn energy(&self, s: &BpmState) -> f64 {
        s.energy()
    }

    /// B >= 1, named by its largest term: Fr/Fcr, |Fs|/Fcs, |Tb|/Tcb, |Tt|/Tct.
    fn criteria(&self) -> &'static [&'static str] {
        &[
            "summed_normal",
            "summed_shear",
            "summed_bending",
            "summed_twist",
        ]
    }

    fn stiffness(&self, s: &BpmState) -> Stiffness {
        let c = &s.coeffs;
        Stiffness {
            normal: c.kr,
            shear: c.ks,
            rotation: c.kb.max(c.kt),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::laws::PairKind;
    use nalgebra::Unit;

    const R: f64 = 0.5e-3;

    /// Kinematics of two spheres of radius R at x1, x2 with orientations q1, q2.
    fn kin(
        x1: Vector3<f64>,
        x2: Vector3<f64>,
        q1: UnitQuaternion<f64>,
        q2: UnitQuaternion<f64>,
    ) -> PairKinematics {
        let d = (x2 - x1).norm();
        let gap = d - 2.0 * R;
        PairKinematics {
            kind: PairKind::SphereSphere,
            normal: (x2 - x1) / d,
            distance: d,
            gap,
            r1: R,
            r2: R,
            lever1: R + 0.5 * gap,
            lever2: R + 0.5 * gap,
            rel_velocity: Vector3::zeros(),
            w1: Vector3::zeros(),
            w2: Vector3::zeros(),
            q1,
            q2,
            x1,
            x2,
            m_eff: 1e-6,
            dt: 1e-7,
        }
    }

    fn id() -> UnitQuaternion<f64> {
        UnitQuaternion::identity()
    }

    fn setup(smooth: bool) -> (BpmRotational, BpmState, Vector3<f64>, Vector3<f64>) {
        let law = BpmRotational::from_params(&BpmParams {
            smooth,
            ..BpmParams::default()
        });
        let x1 = Vector3::new(1e-3, 2e-3, 3e-3);
        let dir = Vector3::new(1.0, 0.4, -0.3).normalize();
        let x2 = x1 + dir * (2.0 * R * 1.01);
        let st = law.create(&kin(x1, x2, id(), id()));
        (law, st, x1, x2)
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * a.abs().max(b.abs())
    }

    #[test]
    fn coefficients_are_the_peers_numbers() {
        let c = BpmCoeffs::from_params(&ParallelBondParams::default(), R, R);
        for (got, want) in [
            (c.kr, 1963.5),
            (c.ks, 755.19),
            (c.kt, 2.3600e-5),
            (c.kb, 3.0680e-5),
            (c.fcr, 0.19635),
            (c.fcs, 0.19635),
            (c.tct, 2.4544e-5),
            (c.tcb, 1.2272e-5),
        ] {
            assert!(close(got, want, 2e-4), "{got} vs {want}");
        }
        // the time step sees the parallel bond's stiffnesses
        let (law, st, x1, x2) = setup(false);
        let pb = ParallelBond::from_params(&ParallelBondParams::default());
        let ps = pb.create(&kin(x1, x2, id(), id()));
        let (a, b) = (law.stiffness(&st), pb.stiffness(&ps));
        assert!(close(a.normal, b.normal, 1e-14));
        assert!(close(a.shear, b.shear, 1e-14));
        assert!(close(a.rotation, b.rotation, 1e-14));
    }

    #[test]
    fn pure_stretch_force_is_kr_times_elongation() {
        let (law, mut st, x1, x2) = setup(false);
        let n = (x2 - x1).normalize();
        let du = 3e-5;
        let o = law.evaluate(&mut st, &kin(x1, x2 + n * du, id(), id()));
        assert!(o.failure.is_none());
        let want = -n * (st.coeffs.kr * du); // force on 2 pulls it back
        assert!(
            (o.force.force - want).norm() < 1e-9 * want.norm(),
            "{:?}",
            o.force
        );
        assert!(o.force.torque1.norm() < 1e-15 && o.force.torque2.norm() < 1e-15);
        let rep = law.report(&st);
        assert!(close(rep.normal_force, -st.coeffs.kr * du, 1e-9));
    }

    #[test]
    fn rigid_rotation_gives_zero_force() {
        let (law, mut st, x1, x2) = setup(true);
        let rot = UnitQuaternion::from_axis_angle(
            &Unit::new_normalize(Vector3::new(0.3, -1.0, 0.7)),
            1.1,
        );
        let c = (x1 + x2) * 0.5;
        let y1 = c + rot * (x1 - c);
        let y2 = c + rot * (x2 - c);
        let o = law.evaluate(&mut st, &kin(y1, y2, rot, rot));
        assert!(o.failure.is_none());
        // zero up to the round-off of the angles: acos(c) near c = 1 resolves
        // angles only to sqrt(2 eps) ~ 2e-8 rad (as in LAMMPS), so the
        // residual is ~1e-7 of the strengths, not ~1e-16
        let f_scale = st.coeffs.fcr;
        let t_scale = st.coeffs.tcb;
        assert!(o.force.force.norm() < 1e-6 * f_scale, "{:?}", o.force);
        assert!(o.force.torque1.norm() < 1e-6 * t_scale, "{:?}", o.force);
        assert!(o.force.torque2.norm() < 1e-6 * t_scale, "{:?}", o.force);
        assert!(st.breaking < 1e-6);
    }

    #[test]
    fn twist_moment_is_kt_psi() {
        let (law, mut st, x1, x2) = setup(false);
        let n = Unit::new_normalize(x2 - x1);
        let psi = 0.3;
        // body 2 turns by psi about n (from 1 to 2)
        let q2 = UnitQuaternion::from_axis_angle(&n, psi);
        let o = law.evaluate(&mut st, &kin(x1, x2, id(), q2));
        let want = -n.into_inner() * (st.coeffs.kt * psi); // restoring on body 2
        assert!(
            (o.force.torque2 - want).norm() < 1e-9 * want.norm(),
            "{:?}",
            o.force
        );
        assert!((o.force.torque1 + want).norm() < 1e-9 * want.norm());
        assert!(o.force.force.norm() < 1e-12);
        assert!(close(
            law.report(&st).twist_moment,
            -st.coeffs.kt * psi,
            1e-9
        ));
    }

    #[test]
    fn bending_moment_is_kb_theta() {
        let (law, mut st, x1, x2) = setup(false);
        let n = (x2 - x1).normalize();
        let axis = Unit::new_normalize(n.cross(&Vector3::z()));
        let theta = 0.2;
        // both bodies bend by -+theta/2: no shear, pure bending
        let q1 = UnitQuaternion::from_axis_angle(&axis, -0.5 * theta);
        let q2 = UnitQuaternion::from_axis_angle(&axis, 0.5 * theta);
        let o = law.evaluate(&mut st, &kin(x1, x2, q1, q2));
        let kb = st.coeffs.kb;
        let m = law.report(&st).bending_moment;
        assert!(
            close(m.norm(), kb * theta, 1e-9),
            "{} vs {}",
            m.norm(),
            kb * theta
        );
        assert!((m.normalize() + axis.into_inner()).norm() < 1e-9, "{m:?}");
        assert!(close(o.force.torque2.dot(&axis), -kb * theta, 1e-6));
        assert!(close(o.force.torque1.dot(&axis), kb * theta, 1e-6));
    }

    #[test]
    fn breaks_exactly_when_b_crosses_one() {
        let (law, mut st, x1, x2) = setup(false);
        let n = (x2 - x1).normalize();
        let du_c = st.coeffs.fcr / st.coeffs.kr;
        let o = law.evaluate(&mut st, &kin(x1, x2 + n * (du_c * 0.999), id(), id()));
        assert!(o.failure.is_none() && st.breaking < 1.0);
        let f = o.force.force.norm();
        assert!(close(f, 0.999 * st.coeffs.fcr, 1e-6));
        let o = law.evaluate(&mut st, &kin(x1, x2 + n * (du_c * 1.001), id(), id()));
        let fail = o.failure.expect("breaks");
        assert_eq!(fail.mode, FailureMode::Tension);
        assert_eq!(law.criterion_name(fail.criterion), "summed_normal");
        assert!(close(fail.utilisation, 1.001, 1e-6), "{}", fail.utilisation);
        assert_eq!(o.force, PairForce::default());
        assert!(
            close(fail.sigma_t_max, 1.001e6, 1e-6),
            "{}",
            fail.sigma_t_max
        );
        // a twist past Tct breaks in shear
        let (law, mut st, x1, x2) = setup(false);
        let psi = st.coeffs.tct / st.coeffs.kt * 1.01;
        let q2 = UnitQuaternion::from_axis_angle(&Unit::new_normalize(x2 - x1), psi);
        let o = law.evaluate(&mut st, &kin(x1, x2, id(), q2));
        assert_eq!(o.failure.map(|f| f.mode), Some(FailureMode::Shear));
        // a pure twist: the twist term dominates B
        let c = o.failure.map(|f| law.criterion_name(f.criterion));
        assert_eq!(c, Some("summed_twist"));
    }

    #[test]
    fn smooth_scales_by_one_minus_b4() {
        let (hard, mut s1, x1, x2) = setup(false);
        let (soft, mut s2, _, _) = setup(true);
        let n = (x2 - x1).normalize();
        let du = 0.8 * s1.coeffs.fcr / s1.coeffs.kr;
        let k = kin(x1, x2 + n * du, id(), id());
        let a = hard.evaluate(&mut s1, &k).force;
        let b = soft.evaluate(&mut s2, &k).force;
        let b_meas = s2.breaking;
        assert!(close(b_meas, 0.8, 1e-9));
        let sm = 1.0 - b_meas.powi(4);
        assert!((b.force - a.force * sm).norm() < 1e-15 * a.force.norm());
        assert!(close(
            b.force.norm(),
            a.force.norm() * (1.0 - 0.8f64.powi(4)),
            1e-9
        ));
    }
}
