//! Linear spring-dashpot contact with Coulomb friction (PFC "linear" model).
//!
//! Parameters: [`LinearContactParams`], `[contact] law = "linear"` in a
//! parameter file:
//!
//! | key | symbol | unit | default (Table I) | range |
//! |---|---|---|---|---|
//! | `modulus` | E_u | Pa | 10e6 | > 0 |
//! | `poisson` | nu_u | - | 0.3 | (-1, 0.5]; only for kappa when `kappa` is absent |
//! | `kappa` | kn/ks | - | 2 (1 + nu_u) = 2.6 | > 0 |
//! | `friction` | mu_u | - | 0.2 | >= 0 |
//! | `coulomb_normal` | - | - | `"elastic"` | `"elastic"` (PFC), `"total"` (LAMMPS, LIGGGHTS) |
//! | `restitution` | e_u | - | 0.1 | (0, 1]; 1 = no dashpot |
//!
//! Restrictions: repulsive in overlap only (no cohesion, range 0); no
//! rolling or twisting resistance; kn does not grow with the overlap
//! (linear, not Hertz); the normal dashpot is not clipped (below).
//!
//! Equations, in overlap only (g < 0, overlap u = -g):
//! - normal stiffness by PFC's deformability rule kn = A E_u / L with
//!   A = pi rmin^2, rmin = min(R1, R2), L = R1 + R2 between spheres and
//!   A = pi R^2, L = R between a sphere and a wall. Equal spheres: kn = pi E_u R / 2
//!   (physics.md); unequal spheres: the contact is as stiff as a cylinder of the
//!   smaller radius spanning both centres, as in PFC;
//! - ks = kn / kappa;
//! - normal force on body 2 along n: Fn = kn u - c_n v_n, v_n = V_c . n
//!   (positive opening), c_n = 2 beta sqrt(m_c kn), beta = -ln e / sqrt(pi^2 + ln^2 e),
//!   m_c = m1 m2 / (m1 + m2) (m for a wall). **Full dashpot**: the viscous term
//!   is not clipped, so Fn may be slightly attractive at the end of a contact;
//!   this is what makes the restitution of a head-on collision exactly e and the
//!   contact time pi / (w0 sqrt(1 - beta^2)), w0 = sqrt(kn / m_c)
//!   (clipping would give e = 0.253 for an input 0.1);
//! - shear: incremental, Fs <- R(Fs) - ks dUs, with R carrying the stored
//!   force into the new contact plane ([`carry_tangential`]: n_old -> n_new,
//!   then the mean spin about n); then |Fs| <= mu kn u (Coulomb, on the
//!   elastic normal force, as PFC), scaling Fs back onto the cone when it slips
//!   ([`CoulombNormal::Total`]: mu |kn u - c_n v_n|, as LAMMPS and LIGGGHTS);
//! - history reset when the bodies separate;
//! - energy: kn u^2 / 2 + |Fs|^2 / (2 ks); dissipation: the work of each
//!   step's viscous force over the two half kicks it drives,
//!   c_n v_n (v_n + v_n') dt / 2 (v_n' the next half-step velocity, booked one
//!   step later), the friction work at a slip, mu kn u (|Fs_trial| - |Fs|) / ks
//!   (force times slip distance), and the shear-spring energy left when the
//!   contact opens.

use super::simd::{F4, V4};
use super::{
    ContactLaw, ContactOutcome, ContactOutcome4, PairForce, PairKind, PairKinematics,
    PairKinematics4, Stiffness, carry_tangential,
};
use crate::error::Result;
use crate::validate::{Range, check, check_opt};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Which normal force bounds the Coulomb friction of a contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CoulombNormal {
    /// |Fs| <= mu kn u, the elastic normal force (PFC's linear model; the
    /// paper's, default).
    #[default]
    Elastic,
    /// |Fs| <= mu |kn u - c_n v_n|, the total normal force with the dashpot
    /// (LAMMPS `pair granular` and LIGGGHTS): used when the native solver is
    /// compared with them.
    Total,
}

/// The law's parameters, SI units, Table I by default; every key optional
/// in a parameter file (`[contact] law = "linear"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LinearContactParams {
    /// E_u: contact Young's modulus, Pa, > 0. Table I: 10 MPa.
    pub modulus: f64,
    /// nu_u: Poisson ratio in (-1, 0.5], used only for kappa when `kappa`
    /// is absent. Table I: 0.3.
    pub poisson: f64,
    /// kappa = kn/ks, > 0; absent: 2 (1 + nu_u) (E/G of an isotropic
    /// beam), 2.6 at nu_u = 0.3.
    pub kappa: Option<f64>,
    /// mu_u: Coulomb friction coefficient, >= 0. Table I: 0.2.
    pub friction: f64,
    /// The normal force of the Coulomb bound (see [`CoulombNormal`]).
    pub coulomb_normal: CoulombNormal,
    /// e_u: normal restitution coefficient in (0, 1]; 1 switches the
    /// dashpot off. Table I: 0.1.
    pub restitution: f64,
}

impl Default for LinearContactParams {
    fn default() -> Self {
        Self {
            modulus: 10e6,
            poisson: 0.3,
            kappa: None,
            friction: 0.2,
            coulomb_normal: CoulombNormal::Elastic,
            restitution: 0.1,
        }
    }
}

impl LinearContactParams {
    /// kn/ks.
    pub fn kappa(&self) -> f64 {
        self.kappa.unwrap_or(2.0 * (1.0 + self.poisson))
    }

    /// Damping ratio of the normal dashpot, beta = -ln e / sqrt(pi^2 + ln^2 e).
    pub fn damping_ratio(&self) -> f64 {
        let l = self.restitution.ln();
        -l / (PI.powi(2) + l * l).sqrt()
    }

    /// Check every field; the error names it as `contact.<field>`.
    pub fn validate(&self) -> Result<()> {
        check("contact.modulus", self.modulus, Range::POSITIVE)?;
        check("contact.poisson", self.poisson, super::POISSON)?;
        check_opt("contact.kappa", self.kappa, Range::POSITIVE)?;
        check("contact.friction", self.friction, Range::NON_NEGATIVE)?;
        check(
            "contact.restitution",
            self.restitution,
            Range::open_closed(0.0, 1.0),
        )
    }
}

/// The law with its parameters resolved.
#[derive(Debug, Clone, Copy)]
pub struct LinearContact {
    /// E_u, Pa.
    pub modulus: f64,
    /// kn / ks.
    pub kappa: f64,
    /// Coulomb coefficient.
    pub friction: f64,
    /// Damping ratio beta of the normal dashpot.
    pub beta: f64,
    /// Normal force of the Coulomb bound.
    pub coulomb_normal: CoulombNormal,
}

/// Shear history of one contact.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct LinearContactState {
    /// Carried shear force on body 2, N.
    pub shear_force: Vector3<f64>,
    /// Normal at the last evaluation.
    pub normal: Vector3<f64>,
    /// In contact at the last evaluation.
    pub active: bool,
    /// Viscous force c_n v_n of the last evaluation (along n, resisting opening), N.
    pub damping_force: f64,
    /// Normal relative velocity v_n at the last evaluation, m/s.
    pub vn: f64,
}

impl LinearContact {
    /// From its parameters (assumed validated).
    pub fn from_params(p: &LinearContactParams) -> Self {
        Self {
            modulus: p.modulus,
            kappa: p.kappa(),
            friction: p.friction,
            beta: p.damping_ratio(),
            coulomb_normal: p.coulomb_normal,
        }
    }

    /// kn of the pair (deformability rule), N/m.
    #[inline]
    pub fn kn(&self, kind: PairKind, r1: f64, r2: f64) -> f64 {
        match kind {
            PairKind::SphereSphere => {
                let rmin = r1.min(r2);
                PI * rmin * rmin * self.modulus / (r1 + r2)
            }
            PairKind::SphereWall => PI * r1 * self.modulus,
        }
    }

    /// Normal dashpot coefficient c_n = 2 beta sqrt(m_c kn), N s/m.
    #[inline]
    pub fn cn(&self, kn: f64, m_eff: f64) -> f64 {
        2.0 * self.beta * (m_eff * kn).sqrt()
    }
}

impl ContactLaw for LinearContact {
    type State = LinearContactState;

    #[inline(always)]
    fn evaluate(&self, s: &mut LinearContactState, k: &PairKinematics) -> ContactOutcome {
        let vn = k.rel_velocity.dot(&k.normal);
        // Work of last step's viscous force over its two half kicks: the
        // relative velocity went from vn_prev to vn (v at the full step is the
        // exact midpoint), so it dissipated c vn_prev (vn_prev + vn)/2 dt.
        let mut dissipated = if s.active {
            s.damping_force * 0.5 * (s.vn + vn) * k.dt
        } else {
            0.0
        };
        if k.gap >= 0.0 {
            if s.active {
                // the shear-spring energy left at separation is lost
                let ks = self.kn(k.kind, k.r1, k.r2) / self.kappa;
                dissipated += s.shear_force.norm_squared() / (2.0 * ks);
                *s = LinearContactState::default();
            }
            return ContactOutcome {
                dissipated,
                ..Default::default()
            };
        }
        let n = k.normal;
        let overlap = -k.gap;
        let kn = self.kn(k.kind, k.r1, k.r2);
        let ks = kn / self.kappa;
        if !s.active {
            s.active = true;
            s.normal = n;
            s.shear_force = Vector3::zeros();
        }
        let mut fs = carry_tangential(s.shear_force, &s.normal, &n, k.twist_angle());
        s.normal = n;
        let du = k.d_u();
        let dus = du - n * du.dot(&n);
        fs -= dus * ks;
        let fn_el = kn * overlap;
        let cn = if self.beta > 0.0 {
            self.cn(kn, k.m_eff)
        } else {
            0.0
        };
        let cap = match self.coulomb_normal {
            CoulombNormal::Elastic => self.friction * fn_el,
            CoulombNormal::Total => self.friction * (fn_el - cn * vn).abs(),
        };
        let fs2 = fs.norm_squared();
        if fs2 > cap * cap {
            let scaled = if fs2 > 0.0 { cap / fs2.sqrt() } else { 0.0 };
            let fc = fs * scaled;
            // friction force times slip distance (|Fs_trial| - |Fs|) / ks
            dissipated += cap * (fs2.sqrt() - cap) / ks;
            fs = fc;
        }
        s.shear_force = fs;
        s.damping_force = cn * vn;
        s.vn = vn;
        let fnorm = fn_el - cn * vn;
        let f = n * fnorm + fs;
        ContactOutcome {
            force: PairForce::at_contact(k, f, Vector3::zeros()),
            energy: 0.5 * kn * overlap * overlap + fs.norm_squared() / (2.0 * ks),
            dissipated,
        }
    }

    /// Lanes of a continuing contact (active, still in overlap, regular
    /// carry) run the operations of [`ContactLaw::evaluate`] in SIMD lanes,
    /// in the same order (bit-identical); the others (a contact that starts
    /// or ends, a large twist, a near half turn) run the scalar law.
    #[inline(always)]
    fn evaluate4(
        &self,
        mut s: [&mut LinearContactState; 4],
        k: &PairKinematics4,
        kin: impl Fn(usize) -> PairKinematics,
    ) -> ContactOutcome4 {
        let dt = k.dt;
        let n = k.normal;
        let vn = k.rel_velocity.dot(&n);
        let active = (s[0].active as u8)
            | (s[1].active as u8) << 1
            | (s[2].active as u8) << 2
            | (s[3].active as u8) << 3;
        let zero = F4::splat(0.0);
        let one = F4::splat(1.0);
        let state_vn = F4([s[0].vn, s[1].vn, s[2].vn, s[3].vn]);
        let damping = F4([
            s[0].damping_force,
            s[1].damping_force,
            s[2].damping_force,
            s[3].damping_force,
        ]);
        let mut dissipated = damping * 0.5 * (state_vn + vn) * dt;
        // carry (as `PlaneCarry`)
        let twist = F4::splat(0.5) * (k.w1 + k.w2).dot(&n) * dt;
        let n_old = V4::gather([&s[0].normal, &s[1].normal, &s[2].normal, &s[3].normal]);
        let c = n_old.dot(&n);
        let regular = active
            & k.gap.lt_mask(zero)
            & c.gt_mask(F4::splat(-0.999_999))
            & twist.abs().lt_mask(F4::splat(1e-2));
        let mut out = ContactOutcome4::zero();
        if regular != 0 {
            let a = (n_old + n).scale((one + c).recip());
            let t2 = twist * twist;
            let sin = twist * (one - t2 * (1.0 / 6.0) * (one - t2 * (1.0 / 20.0)));
            let cos = one - t2 * 0.5 * (one - t2 * (1.0 / 12.0) * (one - t2 * (1.0 / 30.0)));
            let v = V4::gather([
                &s[0].shear_force,
                &s[1].shear_force,
                &s[2].shear_force,
                &s[3].shear_force,
            ]);
            let v1 = v - a.scale(v.dot(&n));
            let v2 = v1.scale(cos) + n.cross(&v1).scale(sin);
            let mut fs = v2 - n.scale(n.dot(&v2));
            let overlap = -k.gap;
            let rmin = k.r1.min(k.r2);
            let kn = F4::splat(PI) * rmin * rmin * self.modulus / (k.r1 + k.r2);
            let ks = kn / F4::splat(self.kappa);
            let du = k.rel_velocity.scale(dt);
            let dus = du - n.scale(du.dot(&n));
            fs = fs - dus.scale(ks);
            let fn_el = kn * overlap;
            let cn = if self.beta > 0.0 {
                F4::splat(2.0 * self.beta) * (k.m_eff * kn).sqrt()
            } else {
                zero
            };
            let cap = match self.coulomb_normal {
                CoulombNormal::Elastic => F4::splat(self.friction) * fn_el,
                CoulombNormal::Total => F4::splat(self.friction) * (fn_el - cn * vn).abs(),
            };
            let fs2 = fs.dot(&fs);
            let slip = fs2.gt_mask(cap * cap);
            if slip != 0 {
                let root = fs2.sqrt();
                let fc = fs.scale(cap / root);
                dissipated = dissipated.select(slip, dissipated + cap * (root - cap) / ks);
                fs = fs.select(slip, &fc);
            }
            let damping_force = cn * vn;
            let fnorm = fn_el - cn * vn;
            let f = n.scale(fnorm) + fs;
            let nxf = n.cross(&f);
            let zv = V4 {
                x: zero,
                y: zero,
                z: zero,
            };
            out = ContactOutcome4 {
                force: f,
                torque1: -(nxf.scale(k.lever1)) - zv,
                torque2: -(nxf.scale(k.lever2)) + zv,
                energy: F4::splat(0.5) * kn * overlap * overlap
                    + fs.dot(&fs) / (F4::splat(2.0) * ks),
                dissipated,
            };
            for (l, st) in s.iter_mut().enumerate() {
                if regular >> l & 1 != 0 {
                    st.normal = n.lane(l);
                    st.shear_force = fs.lane(l);
                    st.damping_force = damping_force.0[l];
                    st.vn = vn.0[l];
                }
            }
        }
        if regular != 0xF {
            for (l, st) in s.into_iter().enumerate() {
                if regular >> l & 1 == 0 {
                    out.set_lane(l, &self.evaluate(st, &kin(l)));
                }
            }
        }
        out
    }

    fn stiffness(&self, kind: PairKind, r1: f64, r2: f64) -> Stiffness {
        let kn = self.kn(kind, r1, r2);
        Stiffness {
            normal: kn,
            shear: kn / self.kappa,
            rotation: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    /// A sphere pressed into a wall (overlap u) approaching at `vn` < 0 and
    /// sliding at `vt` along x for one step.
    fn kin(u: f64, vn: f64, vt: f64, dt: f64) -> PairKinematics {
        let r: f64 = 0.5e-3;
        let m = 4.0 / 3.0 * PI * r.powi(3) * 1e4;
        PairKinematics {
            kind: PairKind::SphereWall,
            normal: -Vector3::z(),
            distance: r - u,
            gap: -u,
            r1: r,
            r2: 0.0,
            lever1: r - u / 2.0,
            lever2: -u / 2.0,
            // body 2 (the wall) relative to the sphere: the sphere moves
            // down (towards the wall, -z) and along +x
            rel_velocity: Vector3::new(-vt, 0.0, -vn),
            w1: Vector3::zeros(),
            w2: Vector3::zeros(),
            q1: UnitQuaternion::identity(),
            q2: UnitQuaternion::identity(),
            x1: Vector3::zeros(),
            x2: Vector3::new(0.0, 0.0, -(r - u)),
            m_eff: m,
            dt,
        }
    }

    #[test]
    fn coulomb_bound_on_the_elastic_or_the_total_normal_force() {
        let mut m = LinearContactParams::default();
        let elastic = LinearContact::from_params(&m);
        m.coulomb_normal = CoulombNormal::Total;
        let total = LinearContact::from_params(&m);
        // approaching at 0.05 m/s, sliding fast enough to slip in one step
        let k = kin(1e-7, -0.05, 10.0, 1e-5);
        let kn = elastic.kn(PairKind::SphereWall, k.r1, 0.0);
        let cn = elastic.cn(kn, k.m_eff);
        let fn_el = kn * 1e-7;
        // the dashpot resists the approach: |Fn| = kn u + cn |vn|
        let fn_total = fn_el + cn * 0.05;
        assert!(cn * 0.05 > fn_el, "the case must separate the two rules");
        for (law, bound) in [(&elastic, fn_el), (&total, fn_total)] {
            let mut s = LinearContactState::default();
            let o = law.evaluate(&mut s, &k);
            let f = o.force.force;
            let ft = (f - k.normal * f.dot(&k.normal)).norm();
            assert!(
                (ft - 0.2 * bound).abs() <= 1e-12 * bound,
                "{ft} vs {}",
                0.2 * bound
            );
            assert!((f.dot(&k.normal).abs() - fn_total).abs() <= 1e-12 * fn_total);
        }
    }

    /// Four continuing sphere-sphere contacts (stick and slip, approaching
    /// and separating, damped): the SIMD lanes give the scalar law's bits for
    /// both Coulomb rules (outcomes and states).
    #[test]
    fn lanes_are_the_scalar_law_bit_for_bit() {
        let r = 0.03;
        let m = 4.0 / 3.0 * PI * r * r * r * 100.0;
        let lane = |l: usize| {
            let t = l as f64;
            let normal = Vector3::new(0.3 + 0.1 * t, -0.2 * t, 1.0).normalize();
            let u = 1e-5 * (1.0 + t);
            PairKinematics {
                kind: PairKind::SphereSphere,
                normal,
                distance: 2.0 * r - u,
                gap: -u,
                r1: r,
                r2: r * (1.0 + 0.05 * t),
                lever1: r - u / 2.0,
                lever2: r * (1.0 + 0.05 * t) - u / 2.0,
                rel_velocity: Vector3::new(0.01 * (1.0 + 3.0 * t), -0.02, 0.05 - 0.04 * t),
                w1: Vector3::new(0.1, -0.2 * t, 0.3),
                w2: Vector3::new(-0.1 * t, 0.05, 0.2),
                q1: UnitQuaternion::identity(),
                q2: UnitQuaternion::identity(),
                x1: Vector3::zeros(),
                x2: normal * (2.0 * r - u),
                m_eff: m / 2.0,
                dt: 1e-4,
            }
        };
        let ks: [PairKinematics; 4] = std::array::from_fn(lane);
        let k4 = PairKinematics4::from_lanes(&ks);
        // carried states: the old normal a little off, shear forces from
        // small (stick) to large (slip)
        let state = |l: usize| {
            let t = l as f64;
            let n_old = (ks[l].normal + Vector3::new(1e-3, -2e-3 * t, 0.0)).normalize();
            let shear = n_old.cross(&Vector3::new(0.0, 1.0, 0.5)) * (1e-3 * 30f64.powf(t));
            LinearContactState {
                shear_force: shear,
                normal: n_old,
                active: true,
                damping_force: 0.1 * (t - 1.5),
                vn: 0.02 * (1.0 - t),
            }
        };
        let bits = |v: &Vector3<f64>| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
        for rule in [CoulombNormal::Elastic, CoulombNormal::Total] {
            let law = LinearContact::from_params(&LinearContactParams {
                coulomb_normal: rule,
                ..Default::default()
            });
            let mut scalar: Vec<LinearContactState> = (0..4).map(state).collect();
            let expected: Vec<ContactOutcome> = scalar
                .iter_mut()
                .zip(&ks)
                .map(|(s, k)| law.evaluate(s, k))
                .collect();
            let mut lanes: Vec<LinearContactState> = (0..4).map(state).collect();
            let [a, b, c, d] = &mut lanes[..] else {
                unreachable!()
            };
            let o4 = law.evaluate4([a, b, c, d], &k4, |l| ks[l]);
            let mut slipping = 0;
            for l in 0..4 {
                let e = &expected[l];
                assert_eq!(
                    bits(&o4.force.lane(l)),
                    bits(&e.force.force),
                    "{rule:?} lane {l}"
                );
                assert_eq!(
                    bits(&o4.torque1.lane(l)),
                    bits(&e.force.torque1),
                    "{rule:?} {l}"
                );
                assert_eq!(
                    bits(&o4.torque2.lane(l)),
                    bits(&e.force.torque2),
                    "{rule:?} {l}"
                );
                assert_eq!(o4.energy.0[l].to_bits(), e.energy.to_bits(), "{rule:?} {l}");
                assert_eq!(
                    o4.dissipated.0[l].to_bits(),
                    e.dissipated.to_bits(),
                    "{rule:?} {l}"
                );
                assert_eq!(bits(&lanes[l].shear_force), bits(&scalar[l].shear_force));
                assert_eq!(bits(&lanes[l].normal), bits(&scalar[l].normal));
                assert_eq!(
                    lanes[l].damping_force.to_bits(),
                    scalar[l].damping_force.to_bits()
                );
                assert_eq!(lanes[l].vn.to_bits(), scalar[l].vn.to_bits());
                // (slip shows as friction work beyond the dashpot's)
                let s0 = state(l);
                let dashpot =
                    s0.damping_force * 0.5 * (s0.vn + ks[l].rel_velocity.dot(&ks[l].normal)) * 1e-4;
                slipping += (e.dissipated != dashpot) as usize;
            }
            assert!(
                (1..4).contains(&slipping),
                "{rule:?}: {slipping} lanes slip"
            );
        }
    }
}
