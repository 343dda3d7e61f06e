//! The persistent state of a [`System`] as data (a checkpoint), and its
//! restoration into a system built from the same inputs, so that the
//! restored system continues bit for bit (see "Persistent state and
//! scratch" in the module docs for what that takes).

use super::chunks::CHUNK;
use super::energy::Energies;
use super::{Bond, FailureEvent, Slot, System};
use crate::dem::laws::{BondLaw, ContactLaw, PairForce};
use crate::dem::state::ParticleState;
use crate::dem::walls::Wall;
use crate::error::{Error, Result};
use nalgebra::Vector3;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// Everything of a system that is not configuration or scratch: particles
/// (with the forces of the last evaluation), bonds in evaluation order,
/// the neighbour list with its contact states, walls with theirs, the
/// clock and the energy account. The configuration (box, parameters,
/// laws) comes from the system it is restored into.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(bound(
    serialize = "CS: Serialize, BS: Serialize",
    deserialize = "CS: DeserializeOwned, BS: DeserializeOwned"
))]
pub struct SystemState<CS, BS> {
    pub particles: ParticleState,
    /// Bonds in evaluation order, with their ids (slot -> id).
    pub bonds: Vec<Bond<BS>>,
    pub bond_id: Vec<u32>,
    /// Listed contact pairs (sorted), their states and live flags, and the
    /// positions at the last build of the list (m) and the build count.
    pub pairs: Vec<(u32, u32)>,
    pub contact_states: Vec<CS>,
    pub contact_live: Vec<bool>,
    pub reference_positions: Vec<Vector3<f64>>,
    pub neighbor_builds: u64,
    pub walls: Vec<Wall>,
    /// Per particle and wall.
    pub wall_states: Vec<CS>,
    pub wall_live: Vec<bool>,
    /// Force of the particles on each wall at the last evaluation, N.
    pub wall_forces: Vec<Vector3<f64>>,
    /// Time step (s), steps done, time as accumulated (s).
    pub dt: f64,
    pub step: u64,
    pub time: f64,
    pub events: Vec<FailureEvent>,
    pub energy: Energies,
    /// J.
    pub energy_budget: f64,
    pub energy_floor: f64,
    pub state_touched: bool,
    /// A deforming cell's box and motion (left out for a fixed box, whose
    /// saved form stays as before).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cell: Option<super::CellState>,
}

impl<C: ContactLaw, B: BondLaw> System<C, B> {
    /// The persistent state, to continue this run later with
    /// [`System::restore_state`].
    pub fn save_state(&self) -> SystemState<C::State, B::State> {
        SystemState {
            particles: self.state.clone(),
            bonds: self.bonds.clone(),
            bond_id: self.bond_id.clone(),
            pairs: self.neighbors.pairs().to_vec(),
            contact_states: self.contact_states.clone(),
            contact_live: self.contact_live.clone(),
            reference_positions: self.neighbors.reference().to_vec(),
            neighbor_builds: self.neighbors.builds(),
            walls: self.walls.clone(),
            wall_states: self.wall_states.clone(),
            wall_live: self.wall_live.clone(),
            wall_forces: self.wall_forces.clone(),
            dt: self.dt,
            step: self.step,
            time: self.time,
            events: self.events.clone(),
            energy: self.energy,
            energy_budget: self.energy_budget,
            energy_floor: self.energy_floor,
            state_touched: self.state_touched,
            cell: self.cell_state(),
        }
    }

    /// Continue from `s`, saved from a system built from the same inputs
    /// (particles, bonds, walls, parameters): the next step is the one the
    /// saved system would have taken. Sizes that do not match this system
    /// are refused, naming the part; the scratch is rebuilt (zero slots,
    /// the pair-pass index from the bonds and listed pairs).
    pub fn restore_state(&mut self, s: SystemState<C::State, B::State>) -> Result<()> {
        let n = self.state.len();
        let nb = self.bonds.len();
        let np = s.pairs.len();
        let mismatch = |what: &str, got: usize, want: usize| {
            Error::Other(format!(
                "checkpoint does not fit this system: {what} {got}, the system has {want} \
                 (a checkpoint continues only the run it was written by: same packing and parameters)"
            ))
        };
        for (what, got, want) in [
            ("particles", s.particles.len(), n),
            ("bonds", s.bonds.len(), nb),
            ("bond ids", s.bond_id.len(), nb),
            ("contact states", s.contact_states.len(), np),
            ("contact live flags", s.contact_live.len(), np),
            ("reference positions", s.reference_positions.len(), n),
            ("walls", s.walls.len(), self.walls.len()),
            ("wall states", s.wall_states.len(), self.wall_states.len()),
            ("wall live flags", s.wall_live.len(), self.wall_live.len()),
            ("wall forces", s.wall_forces.len(), self.wall_forces.len()),
        ] {
            if got != want {
                return Err(mismatch(what, got, want));
            }
        }
        if s.pairs.iter().any(|&(i, j)| i >= j || j as usize >= n)
            || s.pairs.windows(2).any(|w| w[0] >= w[1])
            || s.bonds.iter().any(|b| b.i >= b.j || b.j as usize >= n)
        {
            return Err(Error::Other(
                "checkpoint: pairs and bonds must be i < j < particles, pairs sorted".into(),
            ));
        }
        let mut slot = vec![u32::MAX; nb];
        for (k, &id) in s.bond_id.iter().enumerate() {
            match slot.get_mut(id as usize) {
                Some(x) if *x == u32::MAX => *x = k as u32,
                _ => {
                    return Err(Error::Other(format!(
                        "checkpoint: bond ids must be a permutation of 0..{nb} (id {id})"
                    )));
                }
            }
        }
        if !(s.dt.is_finite() && s.dt > 0.0) {
            return Err(Error::Other(format!(
                "checkpoint: dt = {} s, must be finite and > 0",
                s.dt
            )));
        }
        self.restore_cell(s.cell)?;
        self.state = s.particles;
        self.bonds = s.bonds;
        self.bond_id = s.bond_id;
        self.bond_slot = slot;
        self.neighbors
            .restore(s.reference_positions, s.pairs, s.neighbor_builds);
        self.contact_states = s.contact_states;
        self.contact_live = s.contact_live;
        self.walls = s.walls;
        self.wall_states = s.wall_states;
        self.wall_live = s.wall_live;
        self.wall_forces = s.wall_forces;
        self.dt = s.dt;
        self.step = s.step;
        self.time = s.time;
        self.events = s.events;
        self.energy = s.energy;
        self.energy_budget = s.energy_budget;
        self.energy_floor = s.energy_floor;
        self.state_touched = s.state_touched;
        // the scratch, as a step would find it
        let sc = &mut self.scratch;
        sc.bond_out.clear();
        sc.bond_out.resize(nb, PairForce::default());
        sc.bond_failure_point.clear();
        sc.bond_failure_point.resize(nb, Vector3::zeros());
        sc.contact_out.clear();
        sc.contact_out.resize(np, Slot::default());
        let nw = sc.wall_out.len();
        sc.wall_out.clear();
        sc.wall_out.resize(nw, Slot::default());
        sc.kick_h = f64::NAN;
        sc.external_loads = self.state.has_external_loads();
        sc.contact_csr
            .build(n, CHUNK, self.neighbors.pairs().iter().copied());
        sc.bond_csr
            .build(n, CHUNK, self.bonds.iter().map(|b| (b.i, b.j)));
        self.map_bonded_pairs();
        let free = self.scratch.free_pairs.len();
        self.scratch.free_pairs.reserve(np.saturating_sub(free));
        Ok(())
    }
}
