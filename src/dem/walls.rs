//! Rigid plane walls moving at a prescribed velocity.
//!
//! A wall is the plane through `point` with unit *outward* normal `normal`,
//! pointing from the particles towards (and through) the wall: the bottom
//! wall of a column has normal -z (particles above it), the top wall +z
//! ([`Wall::bottom`], [`Wall::top`]). The plane translates with `velocity`
//! (it does not rotate). Particles interact with a wall through the contact
//! law with [`PairKind::SphereWall`](crate::dem::laws::PairKind) (L = R,
//! m_c = m). A wall sees the particles as they are stored (wrapped into the
//! box), so its normal may not have a component along a periodic axis (the
//! builder refuses it).
//!
//! In a scene file a wall is written either in the z form (`z`, `normal_z`
//! = +1 or -1, `velocity_z`) or in the general form (`point`, `normal`,
//! `velocity`); `final.json` writes a wall normal to z in the z form.

use crate::error::{Error, Result};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// One plane wall.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "WallSpec", into = "WallSpec")]
pub struct Wall {
    /// A point of the plane, m (it moves with the wall).
    pub point: Vector3<f64>,
    /// Unit outward normal: the side away from the particles.
    pub normal: Vector3<f64>,
    /// Prescribed velocity, m/s.
    pub velocity: Vector3<f64>,
}

impl Wall {
    /// A wall through `point` with outward normal `normal` (any non-zero
    /// length; normalised here), moving at `velocity`.
    pub fn new(point: Vector3<f64>, normal: Vector3<f64>, velocity: Vector3<f64>) -> Self {
        Self {
            point,
            normal: normal.normalize(),
            velocity,
        }
    }
    /// A bottom wall: the plane at height `z` with the particles above it,
    /// moving along z at `velocity_z`.
    pub fn bottom(z: f64, velocity_z: f64) -> Self {
        Self::normal_to_z(z, -1.0, velocity_z)
    }
    /// A top wall: the plane at height `z` with the particles below it,
    /// moving along z at `velocity_z`.
    pub fn top(z: f64, velocity_z: f64) -> Self {
        Self::normal_to_z(z, 1.0, velocity_z)
    }
    /// The plane at height `z`, outward normal `normal_z` (+1 or -1) times
    /// the z axis, moving along z at `velocity_z` (zero x and y components:
    /// the general formulas then give the bits of a z-only computation).
    fn normal_to_z(z: f64, normal_z: f64, velocity_z: f64) -> Self {
        Self {
            point: Vector3::new(0.0, 0.0, z),
            normal: Vector3::new(0.0, 0.0, normal_z),
            velocity: Vector3::new(0.0, 0.0, velocity_z),
        }
    }

    /// Signed distance from a centre `x` to the plane along the outward
    /// normal (positive on the particle side), m.
    #[inline(always)]
    pub fn distance(&self, x: &Vector3<f64>) -> f64 {
        (self.point - x).dot(&self.normal)
    }

    /// Move the wall by its velocity over `dt` (s).
    #[inline]
    pub fn advance(&mut self, dt: f64) {
        self.point += self.velocity * dt;
    }

    /// Check the fields.
    pub fn validate(&self) -> Result<()> {
        let finite = |v: &Vector3<f64>| v.iter().all(|c| c.is_finite());
        if !finite(&self.point) {
            return Err(Error::invalid("wall.point", vec3(&self.point), "finite"));
        }
        if !finite(&self.normal) || (self.normal.norm_squared() - 1.0).abs() > 1e-12 {
            return Err(Error::invalid(
                "wall.normal",
                vec3(&self.normal),
                "a unit vector",
            ));
        }
        if !finite(&self.velocity) {
            return Err(Error::invalid(
                "wall.velocity",
                vec3(&self.velocity),
                "finite",
            ));
        }
        Ok(())
    }
}

fn vec3(v: &Vector3<f64>) -> String {
    format!("[{}, {}, {}]", v.x, v.y, v.z)
}

/// A wall as a scene file writes it: the z form or the general form.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct WallSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    z: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    normal_z: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    velocity_z: Option<f64>,
    // as arrays, not nalgebra vectors: a wrong type or length is then
    // "expected an array of length 3", not "expected a matrix array"
    #[serde(default, skip_serializing_if = "Option::is_none")]
    point: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    normal: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    velocity: Option<[f64; 3]>,
}

impl TryFrom<WallSpec> for Wall {
    type Error = String;

    fn try_from(s: WallSpec) -> std::result::Result<Self, String> {
        let z_form = s.z.is_some() || s.normal_z.is_some() || s.velocity_z.is_some();
        let general = s.point.is_some() || s.normal.is_some() || s.velocity.is_some();
        match (z_form, general) {
            (true, true) => Err(
                "a wall is either `z`, `normal_z`, `velocity_z` or `point`, `normal`, `velocity`, not both"
                    .into(),
            ),
            (true, false) => Ok(Self::normal_to_z(
                s.z.ok_or("missing field `z` of a wall")?,
                s.normal_z.ok_or("missing field `normal_z` of a wall")?,
                s.velocity_z.unwrap_or(0.0),
            )),
            (false, _) => {
                let point = Vector3::from(s.point.ok_or("missing field `point` (or `z`) of a wall")?);
                let normal = Vector3::from(s.normal.ok_or("missing field `normal` of a wall")?);
                if !(normal.norm_squared() > 0.0 && normal.iter().all(|c| c.is_finite())) {
                    return Err(format!(
                        "wall.normal = {} must be a non-zero finite vector",
                        vec3(&normal)
                    ));
                }
                Ok(Self::new(
                    point,
                    normal,
                    s.velocity.map_or_else(Vector3::zeros, Vector3::from),
                ))
            }
        }
    }
}

impl From<Wall> for WallSpec {
    fn from(w: Wall) -> Self {
        let along_z = w.point.x == 0.0
            && w.point.y == 0.0
            && w.normal.x == 0.0
            && w.normal.y == 0.0
            && w.normal.z.abs() == 1.0
            && w.velocity.x == 0.0
            && w.velocity.y == 0.0;
        if along_z {
            Self {
                z: Some(w.point.z),
                normal_z: Some(w.normal.z),
                velocity_z: Some(w.velocity.z),
                point: None,
                normal: None,
                velocity: None,
            }
        } else {
            Self {
                z: None,
                normal_z: None,
                velocity_z: None,
                point: Some(w.point.into()),
                normal: Some(w.normal.into()),
                velocity: Some(w.velocity.into()),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_forms_read_and_write_back() {
        let z: Wall = serde_json::from_str(r#"{"z": 0.3, "normal_z": -1.0}"#).unwrap();
        assert_eq!(z, Wall::bottom(0.3, 0.0));
        let text = serde_json::to_string(&Wall::top(0.7, -0.01)).unwrap();
        assert_eq!(text, r#"{"z":0.7,"normal_z":1.0,"velocity_z":-0.01}"#);
        let g: Wall = serde_json::from_str(
            r#"{"point": [0.1, 0, 0], "normal": [-2, 0, 0], "velocity": [0.5, 0, 0]}"#,
        )
        .unwrap();
        assert_eq!(g.normal, Vector3::new(-1.0, 0.0, 0.0));
        let back: Wall = serde_json::from_str(&serde_json::to_string(&g).unwrap()).unwrap();
        assert_eq!(back, g);
        for bad in [
            r#"{"z": 0.3, "normal": [0, 0, 1]}"#,
            r#"{"normal_z": 1.0}"#,
            r#"{"point": [0, 0, 0], "normal": [0, 0, 0]}"#,
            r#"{"z": 0.3, "normal_z": 1.0, "speed": 1.0}"#,
        ] {
            assert!(serde_json::from_str::<Wall>(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn distance_is_signed_along_the_outward_normal() {
        let x = Vector3::new(0.2, 0.4, 0.5);
        assert!((Wall::bottom(0.1, 0.0).distance(&x) - 0.4).abs() < 1e-15);
        assert!((Wall::top(0.9, 0.0).distance(&x) - 0.4).abs() < 1e-15);
        let tilted = Wall::new(
            Vector3::zeros(),
            Vector3::new(-3.0, 0.0, -4.0),
            Vector3::zeros(),
        );
        assert!((tilted.distance(&x) - (0.6 + 2.0) / 5.0).abs() < 1e-15);
    }
}
