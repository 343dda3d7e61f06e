//! Particle state as struct-of-arrays: one `Vec` per quantity, indexed by
//! particle id, so hot loops stream flat arrays. SI units, `f64`.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Description of one sphere handed to the builder.
///
/// `fixed_translation` / `fixed_rotation` mean *prescribed* motion: the
/// velocity (angular velocity) is kept at its current value whatever the
/// forces, and the position (orientation) still advances with it. A clamp is
/// a fixed particle with zero velocity; a driven particle is a fixed one with
/// a non-zero velocity (tests and loading set it through
/// [`crate::dem::System::state_mut`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParticleSpec {
    /// Centre, m.
    pub position: Vector3<f64>,
    /// Radius, m.
    pub radius: f64,
    /// Density, kg/m^3; `None` -> the material's.
    pub density: Option<f64>,
    /// Initial velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Initial angular velocity, rad/s.
    pub angular_velocity: Vector3<f64>,
    /// Translation prescribed (velocity kept).
    pub fixed_translation: bool,
    /// Rotation prescribed (angular velocity kept).
    pub fixed_rotation: bool,
    /// Constant external force, N.
    pub external_force: Vector3<f64>,
    /// Constant external torque, N m.
    pub external_torque: Vector3<f64>,
}

impl ParticleSpec {
    /// A free sphere at rest.
    pub fn new(position: Vector3<f64>, radius: f64) -> Self {
        Self {
            position,
            radius,
            density: None,
            velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            fixed_translation: false,
            fixed_rotation: false,
            external_force: Vector3::zeros(),
            external_torque: Vector3::zeros(),
        }
    }
}

/// The state of all spheres (struct-of-arrays).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ParticleState {
    /// Centres, m (wrapped into the box along periodic axes).
    pub position: Vec<Vector3<f64>>,
    /// Velocities, m/s.
    pub velocity: Vec<Vector3<f64>>,
    /// Angular velocities, rad/s.
    pub angular_velocity: Vec<Vector3<f64>>,
    /// Orientations (body to lab).
    pub orientation: Vec<UnitQuaternion<f64>>,
    /// Total force of the last evaluation, N.
    pub force: Vec<Vector3<f64>>,
    /// Total torque of the last evaluation, N m.
    pub torque: Vec<Vector3<f64>>,
    /// Radii, m.
    pub radius: Vec<f64>,
    /// Masses, kg.
    pub mass: Vec<f64>,
    /// Moments of inertia 2/5 m R^2, kg m^2.
    pub inertia: Vec<f64>,
    /// Translation prescribed.
    pub fixed_translation: Vec<bool>,
    /// Rotation prescribed.
    pub fixed_rotation: Vec<bool>,
    /// Constant external forces, N.
    pub external_force: Vec<Vector3<f64>>,
    /// Constant external torques, N m.
    pub external_torque: Vec<Vector3<f64>>,
}

impl ParticleState {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// True when there is no particle.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Append a sphere of density `rho` (kg/m^3).
    pub fn push(&mut self, s: &ParticleSpec, rho: f64) {
        let m = 4.0 / 3.0 * std::f64::consts::PI * s.radius.powi(3) * rho;
        self.position.push(s.position);
        self.velocity.push(s.velocity);
        self.angular_velocity.push(s.angular_velocity);
        self.orientation.push(UnitQuaternion::identity());
        self.force.push(Vector3::zeros());
        self.torque.push(Vector3::zeros());
        self.radius.push(s.radius);
        self.mass.push(m);
        self.inertia.push(0.4 * m * s.radius * s.radius);
        self.fixed_translation.push(s.fixed_translation);
        self.fixed_rotation.push(s.fixed_rotation);
        self.external_force.push(s.external_force);
        self.external_torque.push(s.external_torque);
    }

    /// True when some particle has a non-zero external force or torque.
    pub fn has_external_loads(&self) -> bool {
        let nz = |v: &Vector3<f64>| v.x != 0.0 || v.y != 0.0 || v.z != 0.0;
        self.external_force.iter().any(nz) || self.external_torque.iter().any(nz)
    }

    /// Translational kinetic energy, J (fixed order sum: deterministic).
    pub fn kinetic_translational(&self) -> f64 {
        self.velocity
            .iter()
            .zip(&self.mass)
            .map(|(v, m)| 0.5 * m * v.norm_squared())
            .sum()
    }

    /// Rotational kinetic energy, J.
    pub fn kinetic_rotational(&self) -> f64 {
        self.angular_velocity
            .iter()
            .zip(&self.inertia)
            .map(|(w, i)| 0.5 * i * w.norm_squared())
            .sum()
    }
}
