//! A native run continued in a peer code from its checkpoint
//! (`shsdem export --checkpoint FILE --to PEER`): the scene of the run at
//! creation plus the checkpoint's state, and a statement of what the
//! peer's files cannot hold.
//!
//! What is carried: positions, velocities, angular velocities and (LAMMPS
//! BPM) orientations at the checkpoint; the bonds still intact (broken ones
//! are left out) with their reference state; the top wall where it stands;
//! the steps that remain, with the native step and strain at the peer's
//! step 0. The bond reference travels two ways:
//! - Debian LAMMPS and LIGGGHTS (harmonic central bonds): a bond's whole
//!   state is its rest length, written per bond type; the data file holds
//!   the checkpoint's configuration;
//! - LAMMPS BPM: `bpm/rotational` takes each bond's reference length and
//!   orientation at the first `run`, and a data file has no field for it
//!   (only a binary restart of the same build does). So the data file holds
//!   the spheres where the bonds were created (stress-free), the script
//!   (`lammps_inputs/continue_bpm.in`) runs 0 steps there to take the
//!   references, and `state.in` then `set`s every sphere's position,
//!   velocity, angular velocity and orientation to the checkpoint's.
//!
//! What is lost, and said in `params.in`, `scene.json` and on the screen:
//! contact and wall tangential histories (the peers' `linear_history`
//! springs restart at zero; normal forces follow from the overlaps and are
//! kept); the native friction bound when the run did not use the peers'
//! (`contact.coulomb_normal = "total"`); the pfc law's incremental bond
//! state (LAMMPS runs bpm bonds referenced at creation); the curve so far
//! (it stays in the checkpoint and the native run).

use super::Peer;
use super::export::{export, header};
use super::scene::PeerScene;
use crate::dem::laws::BondLaw;
use crate::dem::{CoulombNormal, SystemState};
use crate::error::{Error, Result};
use crate::experiment::checkpoint::CompressionCheckpoint;
use crate::experiment::laws::with_specimen;
use crate::experiment::params::BondLawKind;
use crate::experiment::{AnySpecimen, Specimen};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The part of a scene that continues a native run.
#[derive(Debug, Clone, Serialize)]
pub struct Continuation {
    /// Native step at the peer's step 0.
    pub step0: u64,
    /// Axial strain at the peer's step 0 (the checkpoint's last row).
    pub strain0: f64,
    /// Top-platen stress of the native run there, Pa (bonds and contacts).
    pub stress0: f64,
    /// Centres at the checkpoint, m (specimen order, as the scene's; the
    /// scene's own `positions` are these, except for LAMMPS BPM, whose data
    /// file holds the spheres at creation).
    pub positions: Vec<[f64; 3]>,
    /// Velocities at the checkpoint, m/s.
    pub velocities: Vec<[f64; 3]>,
    /// Angular velocities at the checkpoint, rad/s.
    pub angular_velocities: Vec<[f64; 3]>,
    /// Orientations at the checkpoint (w, x, y, z), identity at creation.
    pub orientations: Vec<[f64; 4]>,
    /// Bonds broken before the checkpoint (not in the data file).
    pub broken_bonds: usize,
    /// What the peer's files cannot hold, one sentence each.
    pub lost: Vec<String>,
}

/// Export the checkpoint `cp` (read from `source`) for `peer` into `dir`:
/// the run's specimen is prepared from the checkpoint's packing and
/// parameters, its saved state restored, and the scene of that state
/// written. Refused when the peer cannot run the checkpoint's bond law.
pub fn export_checkpoint(
    cp: &CompressionCheckpoint,
    source: &str,
    peer: Peer,
    dir: &Path,
) -> Result<(PeerScene, Vec<PathBuf>)> {
    let law = cp.params.bond.law();
    if !peer.supports(law) {
        return Err(Error::Other(format!(
            "the checkpoint is of bond law {}, which {} cannot run (it runs bond law {}); \
             export it with --to {}",
            law.name(),
            peer.name(),
            peer.matching_law().name(),
            match law {
                BondLawKind::Central => "lammps-debian or --to liggghts",
                _ => "lammps",
            }
        )));
    }
    let mut specimen = AnySpecimen::prepare(&cp.packing, &cp.params)?;
    // the scene at creation: rest lengths and the run's full schedule
    let created = PeerScene::of_any(&specimen, &cp.params);
    let scene = with_specimen!(&mut specimen, s => {
        let state = serde_json::from_value(cp.system.clone()).map_err(|e| {
            Error::Other(format!(
                "checkpoint {source}: the solver state is not one of bond law {}: {e}",
                law.name()
            ))
        })?;
        continued(s, state, created, cp, peer)?
    });
    let head = format!(
        "{}, continued from checkpoint {source} at strain {} (step {})",
        header(&cp.packing, &cp.packing_source, &cp.params),
        cp.strain,
        cp.step
    );
    let files = export(&scene, peer, dir, &head)?;
    Ok((scene, files))
}

/// The scene `created` moved to the state `saved` of the run's system.
fn continued<B: BondLaw>(
    spec: &mut Specimen<B>,
    saved: SystemState<crate::dem::laws::LinearContactState, B::State>,
    created: PeerScene,
    cp: &CompressionCheckpoint,
    peer: Peer,
) -> Result<PeerScene> {
    let live_contacts = saved.contact_live.iter().filter(|&&l| l).count();
    let live_walls = saved.wall_live.iter().filter(|&&l| l).count();
    spec.sim.restore_state(saved)?;
    let sim = &spec.sim;
    let st = sim.state();
    let intact: Vec<bool> = sim.bonds().map(|b| b.intact).collect();
    let bonds: Vec<_> = created
        .bonds
        .iter()
        .zip(&intact)
        .filter(|(_, ok)| **ok)
        .map(|(b, _)| *b)
        .collect();
    let broken = created.bonds.len() - bonds.len();
    let step0 = sim.step_count();
    let stress0 = cp.loop_state.rows.last().map_or(0.0, |r| r.stress);
    let mut lost = Vec::new();
    if cp.params.bond.law() == BondLawKind::Pfc {
        lost.push(
            "the pfc law's incremental bond forces and moments: LAMMPS runs bpm/rotational \
             bonds (the same stiffnesses, total form) referenced at creation"
                .into(),
        );
    }
    lost.push(format!(
        "contact tangential history: the {live_contacts} sphere-sphere and {live_walls} \
         sphere-wall contacts with a shear spring restart it at zero (a data file holds no \
         pair history); normal forces follow from the overlaps and are kept"
    ));
    if cp.params.contact.linear().coulomb_normal != CoulombNormal::Total {
        lost.push(
            "the friction bound: the native run bounded the shear force by mu times the \
             elastic normal force; the peers bound it by the total one, dashpot included \
             (runs meant to continue in a peer set contact.coulomb_normal = \"total\", \
             as `validate` does)"
                .into(),
        );
    }
    if broken > 0 {
        lost.push(format!(
            "the {broken} bonds broken before the checkpoint are left out of the Bonds section"
        ));
    }
    lost.push(format!(
        "the curve to strain {}: it stays in the checkpoint; the peer's step 0 is native \
         step {step0} (strain = strain0 + v dt step / H0)",
        cp.strain
    ));
    let v3 = |v: &nalgebra::Vector3<f64>| [v.x, v.y, v.z];
    let positions: Vec<[f64; 3]> = st.position.iter().map(v3).collect();
    let wall_top = sim.walls()[1].point.z;
    Ok(PeerScene {
        // LAMMPS BPM reads the spheres at creation (to take the bond
        // references there) and the checkpoint's state from state.in
        positions: if peer == Peer::Lammps {
            created.positions.clone()
        } else {
            positions.clone()
        },
        bonds,
        wall_top,
        steps: created.steps.saturating_sub(step0),
        continuation: Some(Continuation {
            step0,
            strain0: cp.strain,
            stress0,
            positions,
            velocities: st.velocity.iter().map(v3).collect(),
            angular_velocities: st.angular_velocity.iter().map(v3).collect(),
            orientations: st
                .orientation
                .iter()
                .map(|q| [q.w, q.i, q.j, q.k])
                .collect(),
            broken_bonds: broken,
            lost,
        }),
        ..created
    })
}

/// `state.in` of a continued LAMMPS BPM scene: one `set atom` per sphere
/// with the checkpoint's position, velocity, angular velocity and
/// orientation (axis and angle in degrees, LAMMPS's `quat`).
pub fn state_in(c: &Continuation, header: &str) -> String {
    use std::fmt::Write as _;
    let mut s = format!(
        "# {header}\n# The checkpoint's state of every sphere, set after `run 0` has taken the \
         bonds' references\n# at creation (positions m, velocities m/s, angular velocities \
         rad/s, orientation axis + degrees).\n"
    );
    for (k, (((x, v), w), q)) in c
        .positions
        .iter()
        .zip(&c.velocities)
        .zip(&c.angular_velocities)
        .zip(&c.orientations)
        .enumerate()
    {
        let (axis, deg) = axis_angle_degrees(*q);
        let _ = writeln!(
            s,
            "set atom {} x {:e} y {:e} z {:e} vx {:e} vy {:e} vz {:e} omega {:e} {:e} {:e} \
             quat {:e} {:e} {:e} {:e}",
            k + 1,
            x[0],
            x[1],
            x[2],
            v[0],
            v[1],
            v[2],
            w[0],
            w[1],
            w[2],
            axis[0],
            axis[1],
            axis[2],
            deg
        );
    }
    s
}

/// A unit quaternion (w, x, y, z) as a unit axis and an angle in degrees;
/// the identity as (0, 0, 1) and 0. The angle comes from atan2, exact
/// for small rotations (acos(w) is not).
fn axis_angle_degrees(q: [f64; 4]) -> ([f64; 3], f64) {
    let [w, x, y, z] = q;
    let s = (x * x + y * y + z * z).sqrt();
    if s == 0.0 {
        return ([0.0, 0.0, 1.0], 0.0);
    }
    let angle = 2.0 * s.atan2(w);
    ([x / s, y / s, z / s], angle.to_degrees())
}

#[cfg(test)]
mod tests {
    use super::axis_angle_degrees;

    #[test]
    fn axis_angle_gives_back_the_quaternion() {
        for q in [
            [1.0, 0.0, 0.0, 0.0],
            [0.5f64.sqrt(), 0.0, 0.5f64.sqrt(), 0.0],
            [0.999_999_999_999, 1e-6, -3e-7, 2e-7],
            [-0.6, 0.0, 0.0, 0.8],
        ] {
            let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
            let q = q.map(|c| c / n);
            let (a, deg) = axis_angle_degrees(q);
            // what LAMMPS's `set quat a b c theta` builds
            let h = 0.5 * deg.to_radians();
            let back = [h.cos(), a[0] * h.sin(), a[1] * h.sin(), a[2] * h.sin()];
            for k in 0..4 {
                assert!((back[k] - q[k]).abs() < 1e-15, "{q:?} -> {back:?}");
            }
        }
    }
}
