//! A harmonic central spring per bond: the bond model LIGGGHTS
//! (`bond_style harmonic`) and Debian's LAMMPS can run, so the native solver
//! can be compared with them like for like.
//!
//! Force on body 2 along n: F = -k (d - d0) n, with k = kn_b A (the parallel
//! bond's normal stiffness, [`ParallelBond`] geometry) and d0 the centre
//! distance at creation (its own rest length per bond). No shear, bending or
//! twisting stiffness and no failure: the network of such springs is a
//! mechanism at z ~ 3-4, so its stress is far below the full model's (which
//! is why only LAMMPS BPM can check shear, bending and failure).
//!
//! Energy k (d - d0)^2 / 2. LAMMPS and LIGGGHTS write E = K (r - r0)^2, so
//! their K is k / 2.
//!
//! Parameters: [`CentralSpringParams`], `[bond] law = "central"` in a
//! parameter file:
//!
//! | key | symbol | unit | default (Table I) | range |
//! |---|---|---|---|---|
//! | `modulus` | E_b | Pa | 10e6 | > 0 |
//! | `radius_ratio` | lambda = r_b / min(R1, R2) | - | 0.5 | (0, 1] |
//!
//! Restrictions: no shear, bending or twisting stiffness, no failure, no
//! damping; a comparison law for the peers that cannot run more, not a
//! model of a cohesive granular material.

use super::simd::F4;
use super::{
    BondLaw, BondOutcome, BondReport, Failure, PairForce, PairKinematics, PairKinematics4,
    Stiffness,
};
use crate::error::Result;
use crate::validate::{Range, check};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The law's parameters, SI units, Table I by default; every key optional
/// in a parameter file (`[bond] law = "central"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CentralSpringParams {
    /// E_b: bond Young's modulus, Pa, > 0 (k = kn_b A as the parallel
    /// bond's normal stiffness). Table I: 10 MPa.
    pub modulus: f64,
    /// lambda = r_b / min(R1, R2), in (0, 1] (the cross-section A). Table I: 0.5.
    pub radius_ratio: f64,
}

impl Default for CentralSpringParams {
    fn default() -> Self {
        Self {
            modulus: 10e6,
            radius_ratio: 0.5,
        }
    }
}

impl CentralSpringParams {
    /// Check every field; the error names it as `bond.<field>`.
    pub fn validate(&self) -> Result<()> {
        check("bond.modulus", self.modulus, Range::POSITIVE)?;
        check("bond.radius_ratio", self.radius_ratio, super::RADIUS_RATIO)
    }
}

/// The law with its parameters resolved.
#[derive(Debug, Clone, Copy)]
pub struct CentralSpring {
    /// E_b, Pa.
    pub modulus: f64,
    /// lambda = r_b / min(R1, R2).
    pub radius_ratio: f64,
}

/// State of one central spring.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CentralSpringState {
    /// Spring constant k = kn_b A, N/m.
    pub stiffness: f64,
    /// Rest length d0 (centre distance at creation), m.
    pub rest_length: f64,
    /// Tension T = k (d - d0) after the last evaluation, N (positive stretched).
    pub tension: f64,
    /// Bond cross-section A = pi r_b^2 (for the reported stress T / A), m^2.
    pub area: f64,
}

impl CentralSpring {
    /// From its parameters (assumed validated).
    pub fn from_params(p: &CentralSpringParams) -> Self {
        Self {
            modulus: p.modulus,
            radius_ratio: p.radius_ratio,
        }
    }

    /// k = kn_b A of a pair with radii r1, r2: kn_b = E_b / (R1 + R2),
    /// A = pi (lambda min(R1, R2))^2, N/m.
    pub fn spring_constant(&self, r1: f64, r2: f64) -> f64 {
        self.modulus / (r1 + r2) * self.area(r1, r2)
    }

    /// Bond cross-section A = pi (lambda min(R1, R2))^2, m^2.
    pub fn area(&self, r1: f64, r2: f64) -> f64 {
        let rb = self.radius_ratio * r1.min(r2);
        PI * rb * rb
    }
}

impl BondLaw for CentralSpring {
    type State = CentralSpringState;

    fn create(&self, k: &PairKinematics) -> CentralSpringState {
        CentralSpringState {
            stiffness: self.spring_constant(k.r1, k.r2),
            rest_length: k.distance,
            tension: 0.0,
            area: self.area(k.r1, k.r2),
        }
    }

    #[inline]
    fn evaluate(&self, s: &mut CentralSpringState, k: &PairKinematics) -> BondOutcome {
        s.tension = s.stiffness * (k.distance - s.rest_length);
        // a stretched spring pulls body 2 back towards body 1
        let f = k.normal * (-s.tension);
        BondOutcome {
            force: PairForce {
                force: f,
                torque1: nalgebra::Vector3::zeros(),
                torque2: nalgebra::Vector3::zeros(),
            },
            failure: None,
        }
    }

    /// The four springs in SIMD lanes from the lane kinematics (the
    /// operations of [`BondLaw::evaluate`], bit-identical; without this the
    /// default rebuilds the full kinematics of every lane). Never fails.
    #[inline(always)]
    fn evaluate4(
        &self,
        s: [&mut CentralSpringState; 4],
        k: &PairKinematics4,
        _kin: impl Fn(usize) -> PairKinematics,
        forces: [&mut PairForce; 4],
        _failures: [&mut Option<Failure>; 4],
    ) -> bool {
        let stiffness = F4::from_fn(|l| s[l].stiffness);
        let rest = F4::from_fn(|l| s[l].rest_length);
        let tension = stiffness * (k.distance - rest);
        let f = k.normal.scale(-tension);
        for (l, (st, out)) in s.into_iter().zip(forces).enumerate() {
            st.tension = tension.0[l];
            *out = PairForce {
                force: f.lane(l),
                torque1: nalgebra::Vector3::zeros(),
                torque2: nalgebra::Vector3::zeros(),
            };
        }
        false
    }

    fn report(&self, s: &CentralSpringState) -> BondReport {
        BondReport {
            normal_force: -s.tension,
            sigma_t_max: s.tension / s.area,
            energy: self.energy(s),
            ..BondReport::default()
        }
    }

    fn energy(&self, s: &CentralSpringState) -> f64 {
        0.5 * s.tension * s.tension / s.stiffness
    }

    fn stiffness(&self, s: &CentralSpringState) -> Stiffness {
        Stiffness {
            normal: s.stiffness,
            shear: 0.0,
            rotation: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::laws::PairKind;
    use nalgebra::{UnitQuaternion, Vector3};

    fn kin(d: f64) -> PairKinematics {
        let r = 0.5e-3;
        PairKinematics {
            kind: PairKind::SphereSphere,
            normal: Vector3::x(),
            distance: d,
            gap: d - 2.0 * r,
            r1: r,
            r2: r,
            lever1: r + (d - 2.0 * r) / 2.0,
            lever2: r + (d - 2.0 * r) / 2.0,
            rel_velocity: Vector3::zeros(),
            w1: Vector3::zeros(),
            w2: Vector3::zeros(),
            q1: UnitQuaternion::identity(),
            q2: UnitQuaternion::identity(),
            x1: Vector3::zeros(),
            x2: Vector3::x() * d,
            m_eff: 1e-7,
            dt: 1e-6,
        }
    }

    #[test]
    fn force_is_k_times_stretch_with_the_peers_k() {
        let law = CentralSpring::from_params(&CentralSpringParams::default());
        let d0 = 1.01e-3;
        let mut s = law.create(&kin(d0));
        // Table I: k = kn_b A = 1963.5 N/m (peers.md, Kr), LAMMPS K = k/2
        assert!((s.stiffness - 1963.495).abs() < 0.01, "{}", s.stiffness);
        let stretch = 2e-6;
        let o = law.evaluate(&mut s, &kin(d0 + stretch));
        assert!((o.force.force.x + s.stiffness * stretch).abs() < 1e-12);
        assert!(o.failure.is_none());
        let e = law.energy(&s);
        assert!((e - 0.5 * s.stiffness * stretch * stretch).abs() < 1e-18);
        // compressed: pushes body 2 away
        let o = law.evaluate(&mut s, &kin(d0 - stretch));
        assert!(o.force.force.x > 0.0);
        assert_eq!(o.force.torque1, Vector3::zeros());
    }

    /// Four springs, stretched and compressed along different normals: the
    /// lanes give the scalar law's bits (forces and carried tension).
    #[test]
    fn lanes_are_the_scalar_law_bit_for_bit() {
        let law = CentralSpring::from_params(&CentralSpringParams::default());
        let d0 = 1.01e-3;
        let lane = |l: usize| {
            let mut k = kin(d0 * (1.0 + 0.013 * (l as f64 - 1.7)));
            k.normal = Vector3::new(1.0, 0.1 * l as f64, -0.3).normalize();
            k
        };
        let ks: [PairKinematics; 4] = std::array::from_fn(lane);
        let created = law.create(&kin(d0));
        let mut scalar = [created; 4];
        let expected: Vec<PairForce> = (0..4)
            .map(|l| law.evaluate(&mut scalar[l], &ks[l]).force)
            .collect();
        let mut lanes = [created; 4];
        let mut out = [PairForce::default(); 4];
        let mut fail = [None; 4];
        let [a, b, c, d] = &mut lanes;
        let [o0, o1, o2, o3] = &mut out;
        let [f0, f1, f2, f3] = &mut fail;
        let k4 = PairKinematics4::from_lanes(&ks);
        let failed = law.evaluate4(
            [a, b, c, d],
            &k4,
            |l| ks[l],
            [o0, o1, o2, o3],
            [f0, f1, f2, f3],
        );
        assert!(!failed);
        let bits = |v: &Vector3<f64>| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
        for l in 0..4 {
            assert_eq!(bits(&out[l].force), bits(&expected[l].force), "lane {l}");
            assert_eq!(out[l].torque1, Vector3::zeros());
            assert_eq!(out[l].torque2, Vector3::zeros());
            assert_eq!(lanes[l].tension.to_bits(), scalar[l].tension.to_bits());
            assert_ne!(lanes[l].tension, 0.0);
        }
    }
}
