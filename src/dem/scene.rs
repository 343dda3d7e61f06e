//! Scene files: a small DEM problem described in JSON, run to completion,
//! with a trajectory of probed particles and a final state. The format is
//! documented in the README ("Scene format").
//!
//! Every object is read with `deny_unknown_fields`, so a misspelt key is an
//! error naming it; missing required keys are named too (serde's messages,
//! with line and column).

use crate::dem::laws::{BondReport, FailureMode};
use crate::dem::{
    DEFAULT_BOND_GAP_RATIO, Energies, FailureEvent, MaterialParams, ParticleSpec, Simulation,
    SolverParams, SystemBuilder, Wall,
};
use crate::error::{Error, Result};
use crate::io::{program_version, write_atomic, write_csv, write_json};
use crate::space::PeriodicBox;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Version of the scene and `final.json` formats.
pub const SCENE_FORMAT_VERSION: u32 = 1;

fn zero() -> Vector3<f64> {
    Vector3::zeros()
}

/// One sphere of a scene.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneParticle {
    /// Centre [x, y, z], m.
    pub position: Vector3<f64>,
    /// Radius, m.
    pub radius: f64,
    /// Density, kg/m^3 (default: the material's).
    #[serde(default)]
    pub density: Option<f64>,
    /// Initial velocity, m/s.
    #[serde(default = "zero")]
    pub velocity: Vector3<f64>,
    /// Initial angular velocity, rad/s.
    #[serde(default = "zero")]
    pub angular_velocity: Vector3<f64>,
    /// Velocity prescribed (kept whatever the forces).
    #[serde(default)]
    pub fixed_translation: bool,
    /// Angular velocity prescribed.
    #[serde(default)]
    pub fixed_rotation: bool,
    /// Constant external force, N.
    #[serde(default = "zero")]
    pub external_force: Vector3<f64>,
    /// Constant external torque, N m.
    #[serde(default = "zero")]
    pub external_torque: Vector3<f64>,
    /// Record this particle in `trajectory.csv`.
    #[serde(default)]
    pub probe: bool,
}

fn default_gap() -> Option<f64> {
    Some(DEFAULT_BOND_GAP_RATIO)
}

/// Bond creation: explicit pairs and/or the gap rule.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneBonds {
    /// Explicit pairs of particle indices.
    #[serde(default)]
    pub pairs: Vec<(usize, usize)>,
    /// Bond every pair with gap < gap_ratio (R1 + R2); `null` switches the
    /// rule off. Default 0.015 (the paper's 1.5 %).
    #[serde(default = "default_gap")]
    pub gap_ratio: Option<f64>,
}

impl Default for SceneBonds {
    fn default() -> Self {
        Self {
            pairs: Vec::new(),
            gap_ratio: default_gap(),
        }
    }
}

fn default_box() -> PeriodicBox {
    PeriodicBox {
        lengths: [1.0; 3],
        periodic: [true, true, false],
        tilt: [0.0; 3],
    }
}

/// The box of a scene.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneBox {
    /// Side lengths, m.
    pub lengths: [f64; 3],
    /// Periodic axes (default [true, true, false]).
    #[serde(default = "default_periodic")]
    pub periodic: [bool; 3],
}

fn default_periodic() -> [bool; 3] {
    [true, true, false]
}

fn default_output_interval() -> u64 {
    100
}

/// A scene file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The spheres (required).
    pub particles: Vec<SceneParticle>,
    /// Bond creation (default: gap rule 0.015, no explicit pairs).
    #[serde(default)]
    pub bonds: SceneBonds,
    /// Plane walls (the z form or the general form, see [`Wall`]).
    #[serde(default)]
    pub walls: Vec<Wall>,
    /// The box (default: unit cube, periodic in x and y).
    #[serde(default, rename = "box")]
    pub bx: Option<SceneBox>,
    /// Material (defaults: Table I; any subset of fields).
    #[serde(default)]
    pub material: MaterialParams,
    /// Solver (dt_factor or dt, local damping, ...).
    #[serde(default)]
    pub solver: SolverParams,
    /// Number of steps to run (required).
    pub steps: u64,
    /// Steps between trajectory rows and last-good-state snapshots (default 100).
    #[serde(default = "default_output_interval")]
    pub output_interval: u64,
}

impl Scene {
    /// Parse a scene from JSON text; `path` names the file in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Self> {
        // the path of the key at fault (`walls[0].normal`), then serde's
        // message with line and column
        let de = &mut serde_json::Deserializer::from_str(text);
        let s: Scene = serde_path_to_error::deserialize(de).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            reason: match e.path().to_string().as_str() {
                "." => format!("invalid scene: {}", e.inner()),
                at => format!("invalid scene at `{at}`: {}", e.inner()),
            },
        })?;
        if s.output_interval == 0 {
            return Err(Error::invalid("output_interval", 0, "[1, inf)"));
        }
        Ok(s)
    }

    /// The periodic box.
    pub fn periodic_box(&self) -> PeriodicBox {
        self.bx
            .as_ref()
            .map(|b| PeriodicBox {
                lengths: b.lengths,
                periodic: b.periodic,
                tilt: [0.0; 3],
            })
            .unwrap_or_else(default_box)
    }

    /// Build the simulation.
    pub fn build(&self) -> Result<Simulation> {
        let mut b = SystemBuilder::new(self.periodic_box())
            .material(self.material.clone())
            .solver(self.solver.clone())
            .particles(self.particles.iter().map(|p| ParticleSpec {
                position: p.position,
                radius: p.radius,
                density: p.density,
                velocity: p.velocity,
                angular_velocity: p.angular_velocity,
                fixed_translation: p.fixed_translation,
                fixed_rotation: p.fixed_rotation,
                external_force: p.external_force,
                external_torque: p.external_torque,
            }))
            .bonds(self.bonds.pairs.iter().copied());
        if let Some(g) = self.bonds.gap_ratio {
            b = b.bonds_by_gap(g);
        }
        for w in &self.walls {
            b = b.wall(*w);
        }
        b.build()
    }
}

/// One row of `trajectory.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct TrajectoryRow {
    /// Step.
    pub step: u64,
    /// Time, s.
    pub time: f64,
    /// Particle index.
    pub id: usize,
    /// Position, m.
    pub x: f64,
    /// m.
    pub y: f64,
    /// m.
    pub z: f64,
    /// Velocity, m/s.
    pub vx: f64,
    /// m/s.
    pub vy: f64,
    /// m/s.
    pub vz: f64,
    /// Angular velocity, rad/s.
    pub wx: f64,
    /// rad/s.
    pub wy: f64,
    /// rad/s.
    pub wz: f64,
}

/// One particle in `final.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FinalParticle {
    /// Index.
    pub id: usize,
    /// m.
    pub position: Vector3<f64>,
    /// m/s.
    pub velocity: Vector3<f64>,
    /// rad/s.
    pub angular_velocity: Vector3<f64>,
    /// Unit quaternion [w, x, y, z].
    pub orientation: [f64; 4],
    /// N.
    pub force: Vector3<f64>,
    /// N m.
    pub torque: Vector3<f64>,
    /// m.
    pub radius: f64,
    /// kg.
    pub mass: f64,
}

/// One bond in `final.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FinalBond {
    /// Index in the bond list.
    pub index: usize,
    /// First particle.
    pub i: usize,
    /// Second particle.
    pub j: usize,
    /// Intact?
    pub intact: bool,
    /// Failure mode if broken.
    pub failure_mode: Option<FailureMode>,
    /// Force on particle j, N.
    pub force_on_j: Vector3<f64>,
    /// Loads and stresses (zero when broken).
    pub report: BondReport,
}

/// One wall in `final.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FinalWall {
    /// The wall now.
    pub wall: Wall,
    /// Force the particles exert on it, N.
    pub force: Vector3<f64>,
}

/// `final.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FinalState {
    /// Format version.
    pub version: u32,
    /// Program and version.
    pub program: String,
    /// "ok" or "unstable".
    pub status: String,
    /// Error message when unstable.
    pub message: Option<String>,
    /// Material used.
    pub material: MaterialParams,
    /// Solver used.
    pub solver: SolverParams,
    /// Box.
    pub periodic_box: PeriodicBox,
    /// Time step, s.
    pub dt: f64,
    /// Steps done.
    pub step: u64,
    /// Time, s.
    pub time: f64,
    /// Intact bonds.
    pub intact_bonds: usize,
    /// Broken bonds.
    pub broken_bonds: usize,
    /// Energies, J.
    pub energies: Energies,
    /// Walls and their forces.
    pub walls: Vec<FinalWall>,
    /// Failure events in order.
    pub failure_events: Vec<FailureEvent>,
    /// Particles.
    pub particles: Vec<FinalParticle>,
    /// Bonds.
    pub bonds: Vec<FinalBond>,
}

/// Snapshot the system as `final.json` content.
pub fn final_state(
    s: &Simulation,
    events: &[FailureEvent],
    status: &str,
    message: Option<String>,
) -> FinalState {
    let st = s.state();
    FinalState {
        version: SCENE_FORMAT_VERSION,
        program: program_version(),
        status: status.into(),
        message,
        material: s.material().clone(),
        solver: s.solver().clone(),
        periodic_box: *s.periodic_box(),
        dt: s.dt(),
        step: s.step_count(),
        time: s.time(),
        intact_bonds: s.intact_bonds(),
        broken_bonds: s.broken_bonds(),
        energies: s.energies(),
        walls: s
            .walls()
            .iter()
            .zip(s.wall_forces())
            .map(|(w, f)| FinalWall {
                wall: *w,
                force: *f,
            })
            .collect(),
        failure_events: events.to_vec(),
        particles: (0..st.len())
            .map(|i| {
                let q = st.orientation[i].quaternion();
                FinalParticle {
                    id: i,
                    position: st.position[i],
                    velocity: st.velocity[i],
                    angular_velocity: st.angular_velocity[i],
                    orientation: [q.w, q.i, q.j, q.k],
                    force: st.force[i],
                    torque: st.torque[i],
                    radius: st.radius[i],
                    mass: st.mass[i],
                }
            })
            .collect(),
        bonds: s
            .bonds()
            .enumerate()
            .map(|(k, b)| FinalBond {
                index: k,
                i: b.i as usize,
                j: b.j as usize,
                intact: b.intact,
                failure_mode: b.failure.map(|f| f.mode),
                force_on_j: s.bond_force(k).force,
                report: s.bond_report(k),
            })
            .collect(),
    }
}

/// What a finished scene reports.
#[derive(Debug, Clone)]
pub struct SceneSummary {
    /// Steps done.
    pub steps: u64,
    /// Time step, s.
    pub dt: f64,
    /// Bonds created.
    pub bonds: usize,
    /// Bonds broken.
    pub broken: usize,
}

fn write_trajectory(path: &Path, rows: &[TrajectoryRow]) -> Result<()> {
    if rows.is_empty() {
        return write_atomic(path, b"step,time,id,x,y,z,vx,vy,vz,wx,wy,wz\n");
    }
    write_csv(path, rows)
}

/// Run the scene in `scene_path`, writing `out/trajectory.csv` and
/// `out/final.json`. On a stability stop, `final.json` holds the last good
/// snapshot (taken every `output_interval` steps) with `status: "unstable"`
/// and the message, and the error is returned.
pub fn run_scene(scene_path: &Path, out: &Path) -> Result<SceneSummary> {
    let text = std::fs::read_to_string(scene_path).map_err(|e| Error::io(scene_path, e))?;
    let scene = Scene::from_json(&text, scene_path)?;
    let mut sim = scene.build()?;
    let probes: Vec<usize> = scene
        .particles
        .iter()
        .enumerate()
        .filter(|(_, p)| p.probe)
        .map(|(i, _)| i)
        .collect();
    let mut rows = Vec::new();
    let record = |sim: &Simulation, rows: &mut Vec<TrajectoryRow>| {
        let st = sim.state();
        for &i in &probes {
            let (x, v, w) = (st.position[i], st.velocity[i], st.angular_velocity[i]);
            rows.push(TrajectoryRow {
                step: sim.step_count(),
                time: sim.time(),
                id: i,
                x: x.x,
                y: x.y,
                z: x.z,
                vx: v.x,
                vy: v.y,
                vz: v.z,
                wx: w.x,
                wy: w.y,
                wz: w.z,
            });
        }
    };
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    record(&sim, &mut rows);
    let mut events: Vec<FailureEvent> = Vec::new();
    let mut good = sim.clone();
    let mut good_events = 0usize;
    let mut good_rows = rows.len();
    let mut done = 0u64;
    while done < scene.steps {
        let n = scene.output_interval.min(scene.steps - done);
        if let Err(e) = sim.run(n) {
            let msg = e.to_string();
            write_trajectory(&out.join("trajectory.csv"), &rows[..good_rows])?;
            write_json(
                &out.join("final.json"),
                &final_state(&good, &events[..good_events], "unstable", Some(msg)),
            )?;
            return Err(e);
        }
        done += n;
        events.extend(sim.drain_failure_events());
        record(&sim, &mut rows);
        good = sim.clone();
        good_events = events.len();
        good_rows = rows.len();
    }
    write_trajectory(&out.join("trajectory.csv"), &rows)?;
    write_json(
        &out.join("final.json"),
        &final_state(&sim, &events, "ok", None),
    )?;
    Ok(SceneSummary {
        steps: done,
        dt: sim.dt(),
        bonds: sim.bonds().len(),
        broken: sim.broken_bonds(),
    })
}
