//! PFC parallel bond (Potyondy & Cundall 2004), as used by Gaume et al. 2017.
//!
//! Parameters: [`ParallelBondParams`], `[bond] law = "pfc"` in a parameter
//! file:
//!
//! | key | symbol | unit | default (Table I) | range |
//! |---|---|---|---|---|
//! | `modulus` | E_b | Pa | 10e6 | > 0 |
//! | `poisson` | nu_b | - | 0.3 | (-1, 0.5]; only for kappa_b when `kappa` is absent |
//! | `kappa` | kn_b/ks_b | - | 2 (1 + nu_b) = 2.6 | > 0 |
//! | `tensile_strength` | sigma_t | Pa | 1e6 | > 0 |
//! | `shear_strength` | sigma_s | Pa | 1e6 | > 0 |
//! | `radius_ratio` | lambda = r_b / min(R1, R2) | - | 0.5 | (0, 1] |
//!
//! Restrictions: bonds are made once, stress-free, at the start, and never
//! re-form; no damping in the bond (the contact's dashpot and the solver's
//! damping dissipate); the incremental shear, twist and bending springs
//! are path-dependent (PFC's form), not a total formulation (use `bpm` for
//! LAMMPS's total one); brittle: the loads drop to zero in the step the
//! criterion is met.
//!
//! Bond disc: A = pi r_b^2, I = pi r_b^4 / 4, J = pi r_b^4 / 2; stiffness per
//! area kn_b = E_b / (R1 + R2) (Pa/m), ks_b = kn_b / kappa_b.
//!
//! Loads on body 2 (body 1 gets the opposite force and couple):
//! - normal force N n with N = kn_b A (d0 - d), positive in compression, d0 the
//!   centre distance at creation. This is the incremental law
//!   N <- N - kn_b A dUn integrated exactly (dUn sums to d - d0), which keeps
//!   the normal part conservative (no drift of the energy test);
//! - shear force Fs <- R(Fs) - ks_b A dUs;
//! - twisting moment Mt n, Mt <- Mt - ks_b J dTheta.n;
//! - bending moment Mb <- R(Mb) - kn_b I dTheta_b (dTheta_b = dTheta - (dTheta.n) n);
//!
//! where R carries the tangential vectors into the new contact plane
//! ([`carry_tangential`]: the rotation n_old -> n_new, then the mean spin
//! about n). The force acts at the contact point (middle of the gap), the
//! moments as a couple.
//!
//! Failure (Eqs. 4-5 of the paper, beam theory): sigma_t_max = -N/A + |Mb| r_b / I,
//! sigma_s_max = |Fs| / A + |Mt| r_b / J. Tension failure when
//! sigma_t_max >= sigma_t (checked first), shear failure when
//! sigma_s_max >= sigma_s; the bond then carries nothing, and only the
//! linear contact in parallel remains.
//!
//! Energy: N^2/(2 kn_b A) + |Fs|^2/(2 ks_b A) + Mt^2/(2 ks_b J) + |Mb|^2/(2 kn_b I).

use super::simd::{F4, V4};
use super::{
    BondLaw, BondOutcome, BondReport, Failure, FailureMode, PairForce, PairKinematics,
    PairKinematics4, PlaneCarry, Stiffness,
};
use crate::error::Result;
use crate::validate::{Range, check, check_opt};
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The law's parameters, SI units, Table I by default; every key optional
/// in a parameter file (`[bond] law = "pfc"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ParallelBondParams {
    /// E_b: bond Young's modulus, Pa, > 0. Table I: 10 MPa.
    pub modulus: f64,
    /// nu_b: Poisson ratio in (-1, 0.5], used only for kappa_b when
    /// `kappa` is absent. Table I: 0.3.
    pub poisson: f64,
    /// kappa_b = kn_b/ks_b, > 0; absent: 2 (1 + nu_b), 2.6 at nu_b = 0.3.
    pub kappa: Option<f64>,
    /// sigma_t: tensile strength, Pa, > 0. Table I: 1 MPa.
    pub tensile_strength: f64,
    /// sigma_s: shear strength, Pa, > 0. Table I: 1 MPa.
    pub shear_strength: f64,
    /// lambda = r_b / min(R1, R2), in (0, 1]. Table I: 0.5.
    pub radius_ratio: f64,
}

impl Default for ParallelBondParams {
    fn default() -> Self {
        Self {
            modulus: 10e6,
            poisson: 0.3,
            kappa: None,
            tensile_strength: 1e6,
            shear_strength: 1e6,
            radius_ratio: 0.5,
        }
    }
}

impl ParallelBondParams {
    /// kn_b/ks_b.
    pub fn kappa(&self) -> f64 {
        self.kappa.unwrap_or(2.0 * (1.0 + self.poisson))
    }

    /// Check every field; the error names it as `bond.<field>`.
    pub fn validate(&self) -> Result<()> {
        check("bond.modulus", self.modulus, Range::POSITIVE)?;
        check("bond.poisson", self.poisson, super::POISSON)?;
        check_opt("bond.kappa", self.kappa, Range::POSITIVE)?;
        check(
            "bond.tensile_strength",
            self.tensile_strength,
            Range::POSITIVE,
        )?;
        check("bond.shear_strength", self.shear_strength, Range::POSITIVE)?;
        check("bond.radius_ratio", self.radius_ratio, super::RADIUS_RATIO)
    }
}

/// The law with its parameters resolved.
#[derive(Debug, Clone, Copy)]
pub struct ParallelBond {
    /// E_b, Pa.
    pub modulus: f64,
    /// kn_b / ks_b.
    pub kappa: f64,
    /// sigma_t, Pa.
    pub tensile_strength: f64,
    /// sigma_s, Pa.
    pub shear_strength: f64,
    /// lambda = r_b / min(R1, R2).
    pub radius_ratio: f64,
}

impl ParallelBond {
    /// From its parameters (assumed validated).
    pub fn from_params(p: &ParallelBondParams) -> Self {
        Self {
            modulus: p.modulus,
            kappa: p.kappa(),
            tensile_strength: p.tensile_strength,
            shear_strength: p.shear_strength,
            radius_ratio: p.radius_ratio,
        }
    }
}

/// Geometry and stiffness of one bond, fixed at creation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BondGeometry {
    /// r_b, m.
    pub radius: f64,
    /// A, m^2.
    pub area: f64,
    /// I, m^4.
    pub inertia: f64,
    /// J, m^4.
    pub polar: f64,
    /// kn_b, Pa/m.
    pub kn: f64,
    /// ks_b, Pa/m.
    pub ks: f64,
    /// 1 / A, 1/m^2 (precomputed for the stress checks).
    pub inv_area: f64,
    /// r_b / I, 1/m^3.
    pub rb_over_i: f64,
    /// r_b / J, 1/m^3.
    pub rb_over_j: f64,
}

/// State of one parallel bond.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ParallelBondState {
    /// Fixed geometry.
    pub geometry: BondGeometry,
    /// Centre distance at creation, m.
    pub d0: f64,
    /// Normal at creation in body 1's frame (reference direction for
    /// total-formulation laws and diagnostics).
    pub normal_ref_body1: Vector3<f64>,
    /// Normal at the last evaluation.
    pub normal: Vector3<f64>,
    /// N (compression positive), N.
    pub normal_force: f64,
    /// Fs on body 2, N.
    pub shear_force: Vector3<f64>,
    /// Mt on body 2, N m.
    pub twist_moment: f64,
    /// Mb on body 2, N m.
    pub bending_moment: Vector3<f64>,
}

impl ParallelBondState {
    /// Eq. 4, Pa.
    pub fn sigma_t_max(&self) -> f64 {
        let g = &self.geometry;
        -self.normal_force * g.inv_area + self.bending_moment.norm() * g.rb_over_i
    }
    /// Eq. 5, Pa.
    pub fn sigma_s_max(&self) -> f64 {
        let g = &self.geometry;
        self.shear_force.norm() * g.inv_area + self.twist_moment.abs() * g.rb_over_j
    }
    /// Elastic energy, J.
    pub fn energy(&self) -> f64 {
        let g = &self.geometry;
        self.normal_force.powi(2) / (2.0 * g.kn * g.area)
            + self.shear_force.norm_squared() / (2.0 * g.ks * g.area)
            + self.twist_moment.powi(2) / (2.0 * g.ks * g.polar)
            + self.bending_moment.norm_squared() / (2.0 * g.kn * g.inertia)
    }
}

/// Lanes of a scalar field of four items: `lanes!(k.distance)`.
macro_rules! lanes {
    ($a:ident . $($f:tt)+) => {
        F4([$a[0].$($f)+, $a[1].$($f)+, $a[2].$($f)+, $a[3].$($f)+])
    };
}

/// Lanes of a vector field of four items: `vlanes!(k.normal)`.
macro_rules! vlanes {
    ($a:ident . $($f:tt)+) => {
        V4::gather([&$a[0].$($f)+, &$a[1].$($f)+, &$a[2].$($f)+, &$a[3].$($f)+])
    };
}

/// [`PlaneCarry::apply`] on four lanes (same operations).
#[inline(always)]
fn carry4(a: &V4, n: &V4, cos: F4, sin: F4, v: V4) -> V4 {
    let v1 = v - a.scale(v.dot(n));
    let v2 = v1.scale(cos) + n.cross(&v1).scale(sin);
    v2 - n.scale(n.dot(&v2))
}

impl ParallelBond {
    /// Four bonds in lanes: the operations of [`BondLaw::evaluate`], lane by
    /// lane in the same order, so each result is bit-identical to the scalar
    /// one. The rare cases (a failure, a twist outside the sine series, a
    /// near half turn of the normal) go to the scalar code for all four
    /// (nothing is written before that test).
    #[inline(always)]
    fn kernel4(
        &self,
        s: [&mut ParallelBondState; 4],
        k: &PairKinematics4,
        kin: impl Fn(usize) -> PairKinematics,
        forces: [&mut PairForce; 4],
        failures: [&mut Option<Failure>; 4],
    ) -> bool {
        let dt = k.dt;
        let n = k.normal;
        let (w1, w2) = (k.w1, k.w2);
        let twist = F4::splat(0.5) * (w1 + w2).dot(&n) * dt;
        let n_old = vlanes!(s.normal);
        let c = n_old.dot(&n);
        let regular = c.gt_mask(F4::splat(-0.999_999)) & twist.abs().lt_mask(F4::splat(1e-2));
        if regular != 0xF {
            return self.scalar4(s, kin, forces, failures);
        }
        let a = (n_old + n).scale((F4::splat(1.0) + c).recip());
        let t2 = twist * twist;
        let one = F4::splat(1.0);
        let sin = twist * (one - t2 * (1.0 / 6.0) * (one - t2 * (1.0 / 20.0)));
        let cos = one - t2 * 0.5 * (one - t2 * (1.0 / 12.0) * (one - t2 * (1.0 / 30.0)));
        let mut fs = carry4(&a, &n, cos, sin, vlanes!(s.shear_force));
        let mut mb = carry4(&a, &n, cos, sin, vlanes!(s.bending_moment));
        let du = k.rel_velocity.scale(dt);
        let dus = du - n.scale(du.dot(&n));
        let (ks, kn) = (lanes!(s.geometry.ks), lanes!(s.geometry.kn));
        let area = lanes!(s.geometry.area);
        fs = fs - dus.scale(ks * area);
        let dth = (w2 - w1).scale(dt);
        let dtn = dth.dot(&n);
        let dtb = dth - n.scale(dtn);
        mb = mb - dtb.scale(kn * lanes!(s.geometry.inertia));
        let mt = lanes!(s.twist_moment) - ks * lanes!(s.geometry.polar) * dtn;
        let nf = kn * area * (lanes!(s.d0) - k.distance);
        let inv_area = lanes!(s.geometry.inv_area);
        let rbi = lanes!(s.geometry.rb_over_i);
        let zero = F4::splat(0.0);
        let t_room = F4::splat(self.tensile_strength) + nf * inv_area;
        let tension = t_room.le_mask(zero) | (mb.dot(&mb) * rbi * rbi).ge_mask(t_room * t_room);
        let s_room = F4::splat(self.shear_strength) - mt.abs() * lanes!(s.geometry.rb_over_j);
        let shear =
            s_room.le_mask(zero) | (fs.dot(&fs) * inv_area * inv_area).ge_mask(s_room * s_room);
        if tension | shear != 0 {
            return self.scalar4(s, kin, forces, failures);
        }
        let f = n.scale(nf) + fs;
        let m = n.scale(mt) + mb;
        let nxf = n.cross(&f);
        let tq1 = -(nxf.scale(k.lever1)) - m;
        let tq2 = -(nxf.scale(k.lever2)) + m;
        for (l, (st, o)) in s.into_iter().zip(forces).enumerate() {
            st.normal = n.lane(l);
            st.normal_force = nf.0[l];
            st.shear_force = fs.lane(l);
            st.twist_moment = mt.0[l];
            st.bending_moment = mb.lane(l);
            *o = PairForce {
                force: f.lane(l),
                torque1: tq1.lane(l),
                torque2: tq2.lane(l),
            };
        }
        false
    }

    /// The four bonds one by one (the scalar law).
    #[inline(never)]
    fn scalar4(
        &self,
        s: [&mut ParallelBondState; 4],
        kin: impl Fn(usize) -> PairKinematics,
        forces: [&mut PairForce; 4],
        failures: [&mut Option<Failure>; 4],
    ) -> bool {
        let mut failed = false;
        for (l, ((s, f), fail)) in s.into_iter().zip(forces).zip(failures).enumerate() {
            let o = self.evaluate(s, &kin(l));
            *f = o.force;
            if let Some(x) = o.failure {
                *fail = Some(x);
                failed = true;
            }
        }
        failed
    }
}

fn body_frame(q: &UnitQuaternion<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    q.inverse_transform_vector(v)
}

impl BondLaw for ParallelBond {
    type State = ParallelBondState;

    fn create(&self, k: &PairKinematics) -> ParallelBondState {
        let rb = self.radius_ratio * k.r1.min(k.r2);
        let kn = self.modulus / (k.r1 + k.r2);
        ParallelBondState {
            geometry: BondGeometry {
                radius: rb,
                area: PI * rb * rb,
                inertia: PI * rb.powi(4) / 4.0,
                polar: PI * rb.powi(4) / 2.0,
                kn,
                ks: kn / self.kappa,
                inv_area: 1.0 / (PI * rb * rb),
                rb_over_i: 4.0 / (PI * rb.powi(3)),
                rb_over_j: 2.0 / (PI * rb.powi(3)),
            },
            d0: k.distance,
            normal_ref_body1: body_frame(&k.q1, &k.normal),
            normal: k.normal,
            normal_force: 0.0,
            shear_force: Vector3::zeros(),
            twist_moment: 0.0,
            bending_moment: Vector3::zeros(),
        }
    }

    #[inline(always)]
    fn evaluate(&self, s: &mut ParallelBondState, k: &PairKinematics) -> BondOutcome {
        let g = s.geometry;
        let n = k.normal;
        let twist = k.twist_angle();
        let carry = PlaneCarry::new(&s.normal, &n, twist);
        let mut fs = carry.apply(&s.shear_force);
        let mut mb = carry.apply(&s.bending_moment);
        s.normal = n;
        let du = k.d_u();
        let dus = du - n * du.dot(&n);
        fs -= dus * (g.ks * g.area);
        let dth = k.d_theta();
        let dtn = dth.dot(&n);
        let dtb = dth - n * dtn;
        mb -= dtb * (g.kn * g.inertia);
        s.twist_moment -= g.ks * g.polar * dtn;
        s.normal_force = g.kn * g.area * (s.d0 - k.distance);
        s.shear_force = fs;
        s.bending_moment = mb;
        // Eqs. 4-5 without square roots on the (common) intact path:
        // -N/A + |Mb| r_b/I >= sigma_t  <=>  |Mb|^2 (r_b/I)^2 >= (sigma_t + N/A)^2 when
        // sigma_t + N/A > 0 (and always when it is <= 0); likewise for shear.
        let t_room = self.tensile_strength + s.normal_force * g.inv_area;
        let tension = t_room <= 0.0
            || s.bending_moment.norm_squared() * g.rb_over_i * g.rb_over_i >= t_room * t_room;
        let s_room = self.shear_strength - s.twist_moment.abs() * g.rb_over_j;
        let shear = s_room <= 0.0
            || s.shear_force.norm_squared() * g.inv_area * g.inv_area >= s_room * s_room;
        let mode = if tension {
            Some(FailureMode::Tension)
        } else if shear {
            Some(FailureMode::Shear)
        } else {
            None
        };
        if let Some(mode) = mode {
            let st = s.sigma_t_max();
            let ss = s.sigma_s_max();
            return BondOutcome {
                force: PairForce::default(),
                failure: Some(Failure {
                    mode,
                    criterion: match mode {
                        FailureMode::Tension => 0,
                        FailureMode::Shear => 1,
                    },
                    utilisation: (st / self.tensile_strength).max(ss / self.shear_strength),
                    sigma_t_max: st,
                    sigma_s_max: ss,
                    energy: s.energy(),
                }),
            };
        }
        let f = n * s.normal_force + fs;
        let m = n * s.twist_moment + mb;
        BondOutcome {
            force: PairForce::at_contact(k, f, m),
            failure: None,
        }
    }

    #[inline(always)]
    fn evaluate4(
        &self,
        s: [&mut ParallelBondState; 4],
        k: &PairKinematics4,
        kin: impl Fn(usize) -> PairKinematics,
        forces: [&mut PairForce; 4],
        failures: [&mut Option<Failure>; 4],
    ) -> bool {
        // (the solver calls it from code compiled with AVX where the CPU has it)
        self.kernel4(s, k, kin, forces, failures)
    }

    fn report(&self, s: &ParallelBondState) -> BondReport {
        BondReport {
            normal_force: s.normal_force,
            shear_force: s.shear_force,
            twist_moment: s.twist_moment,
            bending_moment: s.bending_moment,
            sigma_t_max: s.sigma_t_max(),
            sigma_s_max: s.sigma_s_max(),
            energy: s.energy(),
        }
    }

    fn energy(&self, s: &ParallelBondState) -> f64 {
        s.energy()
    }

    /// Eq. 4 (sigma_t_max >= sigma_t, checked first), then Eq. 5.
    fn criteria(&self) -> &'static [&'static str] {
        &["tensile_stress_eq4", "shear_stress_eq5"]
    }

    fn stiffness(&self, s: &ParallelBondState) -> Stiffness {
        let g = &s.geometry;
        Stiffness {
            normal: g.kn * g.area,
            shear: g.ks * g.area,
            rotation: (g.kn * g.inertia).max(g.ks * g.polar),
        }
    }
}
