//! Interaction laws behind two small traits. The step loop is generic over
//! them (static dispatch) and never knows which law it runs: a new law is one
//! new file implementing [`ContactLaw`] or [`BondLaw`].
//!
//! Conventions shared by every law:
//! - body 1 and body 2 of a pair; the normal `n` points from 1 to 2; for a
//!   sphere-wall pair body 2 is the wall and `n` is the wall's outward normal;
//! - the law returns the force on body 2 at the contact point (body 1 gets
//!   the opposite) and the full torques on both bodies (branch x force plus
//!   any couple), see [`PairForce`];
//! - per-interaction state is owned by the caller and handed in by `&mut`.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use simd::{F4, V4};

pub mod bpm_rotational;
pub mod central_spring;
pub mod linear_contact;
pub mod parallel_bond;
pub mod simd;

pub use bpm_rotational::{BpmCoeffs, BpmParams, BpmRotational, BpmState};
pub use central_spring::{CentralSpring, CentralSpringParams, CentralSpringState};
pub use linear_contact::{CoulombNormal, LinearContact, LinearContactParams, LinearContactState};
pub use parallel_bond::{ParallelBond, ParallelBondParams, ParallelBondState};

/// Poisson ratio of an isotropic elastic solid.
pub(crate) const POISSON: crate::validate::Range = crate::validate::Range::open_closed(-1.0, 0.5);
/// Bond radius over the smaller sphere radius (a bond no wider than its spheres).
pub(crate) const RADIUS_RATIO: crate::validate::Range =
    crate::validate::Range::open_closed(0.0, 1.0);

/// What body 2 is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PairKind {
    /// Two spheres.
    SphereSphere,
    /// A sphere (body 1) and a rigid plane wall (body 2).
    SphereWall,
}

/// Everything a law may need about a pair at the current step, computed by the
/// solver (minimum image applied: `x2 = x1 + distance * normal` even across a
/// periodic face).
#[derive(Debug, Clone, Copy)]
pub struct PairKinematics {
    /// Sphere-sphere or sphere-wall.
    pub kind: PairKind,
    /// Unit normal from body 1 to body 2.
    pub normal: Vector3<f64>,
    /// Centre distance (sphere-wall: centre to plane), m.
    pub distance: f64,
    /// Gap g = distance - R1 - R2 (R2 = 0 for a wall), m; negative in overlap.
    pub gap: f64,
    /// Radius of body 1, m.
    pub r1: f64,
    /// Radius of body 2 (0 for a wall), m.
    pub r2: f64,
    /// Lever of body 1: x_c - x1 = l1 n with l1 = R1 + g/2 (contact point in
    /// the middle of the gap or overlap), m. See [`PairKinematics::branch1`].
    pub lever1: f64,
    /// Lever of body 2: x_c - x2 = -l2 n with l2 = R2 + g/2, m.
    pub lever2: f64,
    /// Relative velocity of body 2 to body 1 at the contact point,
    /// (v2 + w2 x b2) - (v1 + w1 x b1), m/s.
    pub rel_velocity: Vector3<f64>,
    /// Angular velocity of body 1, rad/s.
    pub w1: Vector3<f64>,
    /// Angular velocity of body 2, rad/s.
    pub w2: Vector3<f64>,
    /// Orientation of body 1.
    pub q1: UnitQuaternion<f64>,
    /// Orientation of body 2 (identity for a wall).
    pub q2: UnitQuaternion<f64>,
    /// Centre of body 1, m.
    pub x1: Vector3<f64>,
    /// Centre of body 2 as the image nearest to body 1 (a wall: the foot of the normal), m.
    pub x2: Vector3<f64>,
    /// Effective mass m1 m2 / (m1 + m2) (m1 for a wall), kg.
    pub m_eff: f64,
    /// Time step, s.
    pub dt: f64,
}

impl PairKinematics {
    /// Branch vector of body 1, x_c - x1 = (R1 + g/2) n, m.
    #[inline(always)]
    pub fn branch1(&self) -> Vector3<f64> {
        self.normal * self.lever1
    }
    /// Branch vector of body 2, x_c - x2 = -(R2 + g/2) n, m.
    #[inline(always)]
    pub fn branch2(&self) -> Vector3<f64> {
        self.normal * (-self.lever2)
    }
    /// Contact point x_c = x1 + (R1 + g/2) n (middle of the gap or overlap), m.
    #[inline(always)]
    pub fn contact_point(&self) -> Vector3<f64> {
        self.x1 + self.branch1()
    }
    /// Incremental relative displacement at the contact point in this step, V_c dt.
    #[inline]
    pub fn d_u(&self) -> Vector3<f64> {
        self.rel_velocity * self.dt
    }
    /// Incremental relative rotation (w2 - w1) dt.
    #[inline]
    pub fn d_theta(&self) -> Vector3<f64> {
        (self.w2 - self.w1) * self.dt
    }
    /// Rotation angle of the contact plane about n in this step: the mean spin
    /// 0.5 (w1 + w2) . n dt.
    #[inline]
    pub fn twist_angle(&self) -> f64 {
        0.5 * (self.w1 + self.w2).dot(&self.normal) * self.dt
    }
}

/// The [`PairKinematics`] fields of four sphere-sphere pairs in SIMD lanes
/// (the solver's batched bond pass; the same values, bit for bit).
#[derive(Debug, Clone, Copy)]
pub struct PairKinematics4 {
    /// Unit normals.
    pub normal: V4,
    /// Centre distances, m.
    pub distance: F4,
    /// Gaps, m.
    pub gap: F4,
    /// Radii of body 1, m.
    pub r1: F4,
    /// Radii of body 2, m.
    pub r2: F4,
    /// Levers of body 1, m.
    pub lever1: F4,
    /// Levers of body 2, m.
    pub lever2: F4,
    /// Relative velocities at the contact point, m/s.
    pub rel_velocity: V4,
    /// Angular velocities of body 1, rad/s.
    pub w1: V4,
    /// Angular velocities of body 2, rad/s.
    pub w2: V4,
    /// Effective masses, kg.
    pub m_eff: F4,
    /// Time step, s (the same in every lane).
    pub dt: F4,
}

impl PairKinematics4 {
    /// The lanes of four sphere-sphere [`PairKinematics`] (tests; the
    /// solver fills the lanes straight from the particle arrays).
    pub fn from_lanes(k: &[PairKinematics; 4]) -> Self {
        let f = |g: fn(&PairKinematics) -> f64| F4::from_fn(|l| g(&k[l]));
        let v = |g: fn(&PairKinematics) -> Vector3<f64>| {
            V4::gather([&g(&k[0]), &g(&k[1]), &g(&k[2]), &g(&k[3])])
        };
        Self {
            normal: v(|k| k.normal),
            distance: f(|k| k.distance),
            gap: f(|k| k.gap),
            r1: f(|k| k.r1),
            r2: f(|k| k.r2),
            lever1: f(|k| k.lever1),
            lever2: f(|k| k.lever2),
            rel_velocity: v(|k| k.rel_velocity),
            w1: v(|k| k.w1),
            w2: v(|k| k.w2),
            m_eff: f(|k| k.m_eff),
            dt: f(|k| k.dt),
        }
    }
}

/// Four [`ContactOutcome`]s in lanes.
#[derive(Debug, Clone, Copy)]
pub struct ContactOutcome4 {
    /// Forces on body 2, N.
    pub force: V4,
    /// Torques on body 1, N m.
    pub torque1: V4,
    /// Torques on body 2, N m.
    pub torque2: V4,
    /// Elastic energies, J.
    pub energy: F4,
    /// Dissipated energies, J.
    pub dissipated: F4,
}

impl ContactOutcome4 {
    /// Set lane `l` to `o`.
    #[inline(always)]
    pub fn set_lane(&mut self, l: usize, o: &ContactOutcome) {
        self.force.set_lane(l, &o.force.force);
        self.torque1.set_lane(l, &o.force.torque1);
        self.torque2.set_lane(l, &o.force.torque2);
        self.energy.0[l] = o.energy;
        self.dissipated.0[l] = o.dissipated;
    }
    /// All lanes zero.
    #[inline(always)]
    pub fn zero() -> Self {
        let z = V4 {
            x: F4::splat(0.0),
            y: F4::splat(0.0),
            z: F4::splat(0.0),
        };
        Self {
            force: z,
            torque1: z,
            torque2: z,
            energy: F4::splat(0.0),
            dissipated: F4::splat(0.0),
        }
    }
}

/// Force on body 2 (body 1 gets `-force`) and torques on both bodies.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PairForce {
    /// Force on body 2, N.
    pub force: Vector3<f64>,
    /// Torque on body 1, N m.
    pub torque1: Vector3<f64>,
    /// Torque on body 2, N m.
    pub torque2: Vector3<f64>,
}

impl PairForce {
    /// Force `f` on body 2 at the contact point plus couple `m` on body 2 (-m on body 1).
    /// Both branch vectors lie along n, so the torques share one cross
    /// product: b1 x f = l1 (n x f), b2 x f = -l2 (n x f).
    #[inline(always)]
    pub fn at_contact(k: &PairKinematics, f: Vector3<f64>, m: Vector3<f64>) -> Self {
        let nxf = k.normal.cross(&f);
        Self {
            force: f,
            torque1: -(nxf * k.lever1) - m,
            torque2: -(nxf * k.lever2) + m,
        }
    }
}

/// Stiffnesses of one interaction for the time-step estimate.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stiffness {
    /// Normal, N/m.
    pub normal: f64,
    /// Shear, N/m.
    pub shear: f64,
    /// Rotational (the larger of twist and bending), N m/rad.
    pub rotation: f64,
}

/// Result of one contact evaluation.
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactOutcome {
    /// Forces and torques.
    pub force: PairForce,
    /// Elastic energy stored after the step, J.
    pub energy: f64,
    /// Energy dissipated in the step (dashpot, friction slip), J.
    pub dissipated: f64,
}

/// An unbonded contact law. State is the history (e.g. the shear force).
pub trait ContactLaw: Send + Sync {
    /// Per-contact history, reset (`Default`) when the bodies separate.
    type State: Clone
        + Default
        + Send
        + Sync
        + std::fmt::Debug
        + serde::Serialize
        + serde::de::DeserializeOwned;
    /// Forces of one step; called for listed pairs with gap < [`ContactLaw::range`]
    /// (a law should still return zero and reset the state when out of its range:
    /// the solver sums the slots of pairs out of range without looking, so their
    /// force, dissipation and overlap must be zero once the law has booked the
    /// separation).
    fn evaluate(&self, state: &mut Self::State, k: &PairKinematics) -> ContactOutcome;
    /// Four sphere-sphere pairs at once, each exactly as
    /// [`ContactLaw::evaluate`] would (outcomes in lanes). `k` holds the
    /// kinematics in lanes, `kin(l)` computes the full [`PairKinematics`] of
    /// lane `l` (bit-identical to the lanes). A law may override it with a
    /// batched kernel; the default evaluates the four one by one, in order.
    #[inline(always)]
    fn evaluate4(
        &self,
        states: [&mut Self::State; 4],
        k: &PairKinematics4,
        kin: impl Fn(usize) -> PairKinematics,
    ) -> ContactOutcome4 {
        let _ = k;
        let mut out = ContactOutcome4::zero();
        for (l, s) in states.into_iter().enumerate() {
            out.set_lane(l, &self.evaluate(s, &kin(l)));
        }
        out
    }
    /// Stiffness of this pair when in contact (for the time step).
    fn stiffness(&self, kind: PairKind, r1: f64, r2: f64) -> Stiffness;
    /// Range beyond touching, m: the solver skips the law (and resets the
    /// state to `Default`) for pairs with gap >= range. 0 for a law that acts
    /// only in overlap.
    fn range(&self, _r1: f64, _r2: f64) -> f64 {
        0.0
    }
}

/// How a bond failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FailureMode {
    /// sigma_t_max >= sigma_t (Eq. 4).
    Tension,
    /// sigma_s_max >= sigma_s (Eq. 5).
    Shear,
}

/// Failure reported by a bond law. `mode`, `utilisation` and `energy` are
/// law-neutral; the Eq. 4-5 stresses are the report fields of laws with a
/// beam cross-section (the parallel bond's criterion; bpm reports them for
/// comparison).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    /// Mode, the paper's two classes (a law with another criterion files
    /// its dominant term under the nearer of the two: bpm's normal term is
    /// `Tension`, the others `Shear`).
    pub mode: FailureMode,
    /// The criterion that was reached, in the law's own words: an index
    /// into [`BondLaw::criteria`] (pfc: Eq. 4 or Eq. 5; bpm: the dominant
    /// term of its summed B). [`CRITERION_UNRECORDED`] in records written
    /// before it was kept.
    #[serde(default = "criterion_unrecorded")]
    pub criterion: u8,
    /// The largest of the law's load-over-strength ratios at failure, >= 1:
    /// max(sigma_t_max / sigma_t, sigma_s_max / sigma_s) for the parallel
    /// bond, the summed B for bpm. 0 in records written before it was kept.
    #[serde(default)]
    pub utilisation: f64,
    /// Maximum tensile stress at failure, Pa (Eq. 4).
    pub sigma_t_max: f64,
    /// Maximum shear stress at failure, Pa (Eq. 5).
    pub sigma_s_max: f64,
    /// Elastic energy released by the failure, J.
    pub energy: f64,
}

/// [`Failure::criterion`] of a record written before criteria were kept.
pub const CRITERION_UNRECORDED: u8 = u8::MAX;

/// Serde's default of [`Failure::criterion`].
pub fn criterion_unrecorded() -> u8 {
    CRITERION_UNRECORDED
}

/// Result of one bond evaluation.
#[derive(Debug, Clone, Copy, Default)]
pub struct BondOutcome {
    /// Forces and torques (zero when the bond failed in this step).
    pub force: PairForce,
    /// `Some` when the bond failed in this step.
    pub failure: Option<Failure>,
}

/// Internal loads of a bond, for outputs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct BondReport {
    /// Normal force N, positive in compression (the N of Eq. 4), N.
    pub normal_force: f64,
    /// Shear force vector on body 2, N.
    pub shear_force: Vector3<f64>,
    /// Twisting moment (component along n) on body 2, N m.
    pub twist_moment: f64,
    /// Bending moment vector on body 2, N m.
    pub bending_moment: Vector3<f64>,
    /// Eq. 4, Pa (tension positive).
    pub sigma_t_max: f64,
    /// Eq. 5, Pa.
    pub sigma_s_max: f64,
    /// Elastic energy, J.
    pub energy: f64,
}

/// A cohesive bond law. State is created once, stress-free, from the
/// kinematics at bond creation; bonds are never created during a run.
pub trait BondLaw: Send + Sync {
    /// Per-bond state (carried forces, reference geometry); serializable
    /// for checkpoints.
    type State: Clone
        + Send
        + Sync
        + std::fmt::Debug
        + serde::Serialize
        + serde::de::DeserializeOwned;
    /// State of a new, stress-free bond between the pair as it is now.
    fn create(&self, k: &PairKinematics) -> Self::State;
    /// Forces of one step; `failure` set when the bond breaks in this step
    /// (then the forces are zero and the caller marks it broken).
    fn evaluate(&self, state: &mut Self::State, k: &PairKinematics) -> BondOutcome;
    /// Four bonds at once, each exactly as [`BondLaw::evaluate`] would: the
    /// force of lane `l` goes to `forces[l]`, a failure to `failures[l]`
    /// (left alone when the bond holds); returns true when some bond failed.
    /// `k` holds the kinematics in lanes, `kin(l)` computes the full
    /// [`PairKinematics`] of lane `l` (bit-identical to the lanes). A law may
    /// override it with a batched kernel; the default evaluates the four one
    /// by one, in order.
    #[inline(always)]
    fn evaluate4(
        &self,
        states: [&mut Self::State; 4],
        k: &PairKinematics4,
        kin: impl Fn(usize) -> PairKinematics,
        forces: [&mut PairForce; 4],
        failures: [&mut Option<Failure>; 4],
    ) -> bool {
        let _ = k;
        let mut failed = false;
        for (l, ((s, f), fail)) in states.into_iter().zip(forces).zip(failures).enumerate() {
            let o = self.evaluate(s, &kin(l));
            *f = o.force;
            if let Some(x) = o.failure {
                *fail = Some(x);
                failed = true;
            }
        }
        failed
    }
    /// Loads, stresses and elastic energy after the last evaluation (the
    /// solver calls it only for outputs and the energy account, not per step).
    fn report(&self, state: &Self::State) -> BondReport;
    /// Elastic energy after the last evaluation, J (the `energy` of
    /// [`BondLaw::report`]; a law may compute it alone, for the energy check).
    fn energy(&self, state: &Self::State) -> f64 {
        self.report(state).energy
    }
    /// Translational and rotational stiffnesses (for the time step).
    fn stiffness(&self, state: &Self::State) -> Stiffness;
    /// The names of the law's failure criteria, which
    /// [`Failure::criterion`] indexes (events.csv's `criterion`); none for
    /// a law that does not fail.
    fn criteria(&self) -> &'static [&'static str] {
        &[]
    }
    /// The name of criterion `index` ("unrecorded" for an index the law
    /// does not list).
    fn criterion_name(&self, index: u8) -> &'static str {
        self.criteria()
            .get(index as usize)
            .copied()
            .unwrap_or("unrecorded")
    }
}

/// The rotation that carries vectors lying in the old contact plane into the
/// new one: the rotation taking `n_old` to `n_new` (axis n_old x n_new), then
/// the rotation about `n_new` by `twist` radians (the mean spin of the pair
/// over the step); any normal component left by round-off is dropped. Both
/// rotations are exact (norm-preserving), so a rigid-body rotation of a pair
/// leaves carried forces unchanged in the body frame (objectivity) instead of
/// ratcheting. Built once per pair and step, applied to each carried vector.
///
/// The carried vectors are tangent to `n_old` (every law stores them
/// projected), for which the rotation n_old -> n_new reduces to
/// R v = v - (v . n_new) (n_old + n_new) / (1 + c), c = n_old . n_new
/// (Rodrigues with v . n_old = 0; a round-off normal component stays at
/// round-off and is projected out).
#[derive(Debug, Clone, Copy)]
pub struct PlaneCarry {
    n_new: Vector3<f64>,
    a: Vector3<f64>,
    sin: f64,
    cos: f64,
}

impl PlaneCarry {
    /// Carry from the plane normal to `n_old` to the plane normal to `n_new`, then twist.
    #[inline(always)]
    pub fn new(n_old: &Vector3<f64>, n_new: &Vector3<f64>, twist: f64) -> Self {
        let c = n_old.dot(n_new);
        // a half turn has no unique axis: keep the vector (then project)
        let a = if c > -0.999_999 {
            (n_old + n_new) * (1.0 / (1.0 + c))
        } else {
            Vector3::zeros()
        };
        let (sin, cos) = small_sin_cos(twist);
        Self {
            n_new: *n_new,
            a,
            sin,
            cos,
        }
    }

    /// Apply to `v` (tangent to `n_old`).
    #[inline(always)]
    pub fn apply(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let n = &self.n_new;
        let v1 = v - self.a * v.dot(n);
        // v1 is tangent to n (up to round-off), so the twist is a plane
        // rotation; the projection then removes the round-off.
        let v2 = v1 * self.cos + n.cross(&v1) * self.sin;
        v2 - n * n.dot(&v2)
    }
}

/// sin and cos of an angle, by the Taylor series for |t| < 1e-2 (the
/// per-step rotations of a stable run; the truncation error t^7/5040 and
/// t^8/40320 is below 2e-18, under round-off) and by `sin_cos` otherwise.
#[inline]
pub fn small_sin_cos(t: f64) -> (f64, f64) {
    if t.abs() < 1e-2 {
        let t2 = t * t;
        // reciprocal constants: a division by a constant is a real division
        let s = t * (1.0 - t2 * (1.0 / 6.0) * (1.0 - t2 * (1.0 / 20.0)));
        let c = 1.0 - t2 * 0.5 * (1.0 - t2 * (1.0 / 12.0) * (1.0 - t2 * (1.0 / 30.0)));
        (s, c)
    } else {
        t.sin_cos()
    }
}

/// One-shot form of [`PlaneCarry`]: carry `v` (tangent to `n_old`) from the
/// plane normal to `n_old` into the plane normal to `n_new`, then twist about
/// `n_new`.
#[inline]
pub fn carry_tangential(
    v: Vector3<f64>,
    n_old: &Vector3<f64>,
    n_new: &Vector3<f64>,
    twist: f64,
) -> Vector3<f64> {
    PlaneCarry::new(n_old, n_new, twist).apply(&v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_sin_cos_matches_libm() {
        for t in [0.0, 1e-8, -3e-4, 5e-3, -9.9e-3, 0.02, 1.3] {
            let (s, c) = small_sin_cos(t);
            assert!((s - t.sin()).abs() < 1e-17 + 1e-16 * t.abs());
            assert!((c - t.cos()).abs() < 2e-16);
        }
    }

    #[test]
    fn carry_is_the_rotation_of_the_plane() {
        // n turns by 0.3 rad about z, then twists by 0.1 rad: a tangent vector
        // follows the exact composite rotation and keeps its norm.
        let n0 = Vector3::x();
        let rz = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 0.3);
        let n1 = rz * n0;
        let v = Vector3::new(0.0, 0.6, 0.8);
        let got = carry_tangential(v, &n0, &n1, 0.1);
        let tw = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(n1), 0.1);
        let want = tw * (rz * v);
        assert!((got - want).norm() < 1e-15, "{got:?} vs {want:?}");
        assert!(got.dot(&n1).abs() < 1e-15);
    }
}
