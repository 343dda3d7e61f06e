//! Rigid plane walls normal to z, moving at a prescribed velocity.
//!
//! A wall is the plane z = `z`; `normal_z` = +1 or -1 is its *outward*
//! normal, pointing from the particles towards (and through) the wall: the
//! bottom wall of a column has `normal_z = -1` (particles above it), the top
//! wall `+1`. Particles interact with a wall through the contact law with
//! [`PairKind::SphereWall`](crate::dem::laws::PairKind) (L = R, m_c = m).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// One plane wall.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    /// Position of the plane, m.
    pub z: f64,
    /// Outward normal (+1 or -1): the side away from the particles.
    pub normal_z: f64,
    /// Prescribed velocity along z, m/s.
    #[serde(default)]
    pub velocity_z: f64,
}

impl Wall {
    /// A bottom wall at `z` (particles above it), moving at `velocity_z`.
    pub fn bottom(z: f64, velocity_z: f64) -> Self {
        Self {
            z,
            normal_z: -1.0,
            velocity_z,
        }
    }
    /// A top wall at `z` (particles below it), moving at `velocity_z`.
    pub fn top(z: f64, velocity_z: f64) -> Self {
        Self {
            z,
            normal_z: 1.0,
            velocity_z,
        }
    }

    /// Signed distance from a centre at height `zc` to the plane along the
    /// outward normal (positive on the particle side), m.
    #[inline]
    pub fn distance(&self, zc: f64) -> f64 {
        (self.z - zc) * self.normal_z
    }

    /// Check the fields.
    pub fn validate(&self) -> Result<()> {
        if !self.z.is_finite() {
            return Err(Error::invalid("wall.z", self.z, "finite"));
        }
        if self.normal_z != 1.0 && self.normal_z != -1.0 {
            return Err(Error::invalid("wall.normal_z", self.normal_z, "{-1, +1}"));
        }
        if !self.velocity_z.is_finite() {
            return Err(Error::invalid("wall.velocity_z", self.velocity_z, "finite"));
        }
        Ok(())
    }
}
