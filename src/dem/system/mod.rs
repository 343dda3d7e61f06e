//! The simulation: particles, bonds, contacts, walls and the step loop.
//!
//! One step (velocity Verlet, translation and rotation), [`System::step`]:
//! 1. half kick v += F/m dt/2, w += T/I dt/2 (skipped for prescribed motion),
//!    drift x += v dt, q <- exp(w dt) q, wrap x into the box; walls move
//!    (`integrate`); a deforming cell moves first and carries the particles
//!    affinely, x += (v + L x) dt (`cell`);
//! 2. rebuild the contact neighbour list if some particle moved > skin/2
//!    (`topology`);
//! 3. forces: every bond, listed contact pair and sphere-wall pair evaluated
//!    (in parallel, by fixed chunks of body 1) into its own slot, and added
//!    at once into the bodies that lie in the chunk (`pairs`, `bonds`,
//!    `contacts`); the loads on a body 2 of another chunk are added
//!    afterwards from their slots in a fixed order (CSR), so results are
//!    bit-identical for any number of rayon threads; optional local damping
//!    (`particles`);
//! 4. half kick (in the same particle pass); failures recorded (`bonds`);
//!    work/energy bookkeeping (`energy`); stability checks.
//!
//! Three parallel passes per step, each over fixed chunks of `CHUNK` (64)
//! particles (`chunks`; reductions summed per chunk, then in chunk order):
//! (1) kick, drift and the largest displacement; (3a) bonds and contact
//! pairs, split by the chunk of body 1 (bonds and pairs are sorted by
//! (i, j); the contact of an intact bonded pair is evaluated with its bond,
//! from the bond's kinematics, the other listed pairs after the bonds;
//! forces, torques, dissipation and largest overlap accumulated per chunk);
//! (3b) wall contacts, the loads from other chunks, local damping, the wall
//! forces, and the second half kick (4) with the work and the finite check.
//! Nothing is allocated in a step (buffers are reused; a neighbour rebuild
//! may grow them).
//!
//! Forces are evaluated with the half-step velocities, so the incremental
//! displacements V_c dt are exactly the displacements of the drift.
//!
//! # Persistent state and scratch
//!
//! The fields of [`System`] are its persistent state, what a checkpoint
//! keeps: the configuration (box, parameters, laws); the particles, with the
//! forces and torques of the last evaluation (the next first half kick uses
//! them); the bonds in evaluation order with their ids and law states; the
//! neighbour list (listed pairs, reference positions, build count) with a
//! contact state and a live flag per listed pair; the walls with their
//! contact states, live flags and last forces (the wall work of the next
//! step is trapezoidal in them); the clock; the energy account and budget;
//! the undrained failure events and the `state_mut` flag. `Scratch` holds
//! the rest: the slots of the last evaluation, the index of the pair pass,
//! the kick factors, working buffers and the thread pool.
//!
//! What a restored system needs to continue bit for bit:
//! - the bonds in their evaluation order (after failures the broken ones
//!   sit behind the intact ones of their chunk; the order fixes the order
//!   in which loads are summed), not only in id order;
//! - the listed pairs in their order with their states and live flags, and
//!   the reference positions: the next rebuild happens when a particle has
//!   moved skin/2 from them, and a rebuild at another step would list other
//!   pairs and reset their slots (already the sign of a zero force differs);
//! - the time as accumulated (time += dt each step), not step dt;
//! - a rebuilt scratch: zero slots (a slot that is not live is zero, a live
//!   one is rewritten by the pass before anything reads it), the index from
//!   the bonds and the listed pairs (`map_bonded_pairs`, the bond and
//!   contact CSRs), `kick_h` NaN (the factors are the same quotients again),
//!   `external_loads` from the state.
//!
//! Until its first step a restored system reports zeros for what the
//! scratch slots hold (`bond_force`, `contact_forces`, `touching_contacts`,
//! the contact part of `energies`, which a pending `state_mut` adds to the
//! energy budget); a checkpoint that must report them at once stores the
//! slots as well.

mod bonds;
mod builder;
mod cell;
mod checkpoint;
mod chunks;
mod contacts;
mod energy;
mod integrate;
mod kinematics;
mod pairs;
mod particles;
mod scratch;
mod timestep;
mod topology;

pub use builder::SystemBuilder;
pub use cell::CellState;
pub use checkpoint::SystemState;
pub use chunks::MAX_WALLS;
pub use energy::Energies;

use crate::dem::laws::{
    BondLaw, BondReport, ContactLaw, Failure, FailureMode, LinearContact, PairForce, ParallelBond,
};
use crate::dem::neighbor::NeighborList;
use crate::dem::params::{MaterialParams, SolverParams};
use crate::dem::stability;
use crate::dem::state::ParticleState;
use crate::dem::walls::Wall;
use crate::error::{Error, Result};
use crate::space::PeriodicBox;
use nalgebra::Vector3;
use scratch::Scratch;
use serde::{Deserialize, Serialize};

/// The system with the paper's laws.
pub type Simulation = System<LinearContact, ParallelBond>;

/// Default bond creation rule: gap < 1.5 % of the mean diameter R1 + R2.
pub const DEFAULT_BOND_GAP_RATIO: f64 = 0.015;

/// One bond: a pair i < j, its law state, intact flag and failure (if any).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Bond<S> {
    /// First particle (i < j).
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// False once failed (never restored).
    pub intact: bool,
    /// Law state.
    pub state: S,
    /// How it failed.
    pub failure: Option<Failure>,
}

/// A bond failure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FailureEvent {
    /// Step at which it failed.
    pub step: u64,
    /// Time, s.
    pub time: f64,
    /// The bond's id (its index in [`System::bonds`]).
    pub bond: usize,
    /// First particle.
    pub i: usize,
    /// Second particle.
    pub j: usize,
    /// Mode.
    pub mode: FailureMode,
    /// Contact point at failure, m.
    pub contact_point: Vector3<f64>,
    /// Eq. 4 at failure, Pa.
    pub sigma_t_max: f64,
    /// Eq. 5 at failure, Pa.
    pub sigma_s_max: f64,
    /// The law's criterion ([`Failure::criterion`], named by
    /// [`BondLaw::criterion_name`]).
    #[serde(default = "crate::dem::laws::criterion_unrecorded")]
    pub criterion: u8,
    /// The law's load over strength at failure ([`Failure::utilisation`]);
    /// 0 in records written before it was kept.
    #[serde(default)]
    pub utilisation: f64,
    /// Elastic energy the failure released, J (0 in older records).
    #[serde(default)]
    pub energy: f64,
}

/// The outputs of one contact evaluation (sphere-sphere or sphere-wall).
#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    force: PairForce,
    energy: f64,
    dissipated: f64,
    overlap_ratio: f64,
}

/// Particles, bonds, contacts, walls and their laws; see the module docs.
/// The fields here are the persistent state; `Scratch` holds the rest.
#[derive(Clone)]
pub struct System<C: ContactLaw, B: BondLaw> {
    // -- configuration
    /// The box (state while it is a deforming cell: `cell`).
    bx: PeriodicBox,
    material: MaterialParams,
    solver: SolverParams,
    contact_law: C,
    bond_law: B,
    // -- particles (with the forces and torques of the last evaluation,
    // which the next first half kick uses)
    state: ParticleState,
    // -- bonds
    /// The bonds in evaluation order: sorted by (i, j) when built; after
    /// failures, per particle chunk the intact bonds first (still sorted) and
    /// the broken ones after, so groups of four stay intact (SIMD lanes).
    /// The per-bond arrays follow this order; the public accessors use the
    /// bond's id (its index when built) through `bond_slot`.
    bonds: Vec<Bond<B::State>>,
    /// Per slot: the bond's id.
    bond_id: Vec<u32>,
    /// Per id: the bond's slot.
    bond_slot: Vec<u32>,
    // -- contacts
    /// Listed pairs (sorted by (i, j)), the positions at the last build and
    /// the build count.
    neighbors: NeighborList,
    /// Per listed pair: the contact law's history.
    contact_states: Vec<C::State>,
    /// Per listed pair: its slot is non-default (touching, or holding the last
    /// dissipation of a separation). A byte per pair, so the pair pass skips
    /// idle pairs after the gap test; a slot that is not live is all zero.
    contact_live: Vec<bool>,
    // -- walls
    walls: Vec<Wall>,
    /// Per particle and wall (stride `wall_stride`): the contact history.
    wall_states: Vec<C::State>,
    /// Per particle and wall: as `contact_live`.
    wall_live: Vec<bool>,
    /// Force of the particles on each wall at the last evaluation (the wall
    /// work of the next step is trapezoidal in it), N.
    wall_forces: Vec<Vector3<f64>>,
    // -- the deforming cell (None: the box is fixed)
    cell: Option<cell::CellMotion>,
    // -- clock
    dt: f64,
    step: u64,
    /// Accumulated as time += dt (not step dt).
    time: f64,
    // -- account
    /// Failure events since the last drain.
    events: Vec<FailureEvent>,
    energy: Energies,
    /// Energy the energy check allows: initial mechanical energy plus the
    /// positive work put in since.
    energy_budget: f64,
    /// Slack of the energy check on top of the budget (so a system
    /// starting at rest is not stopped by round-off), J.
    energy_floor: f64,
    /// The state was handed out mutably since the last step.
    state_touched: bool,
    scratch: Scratch<C::State, B::State>,
}

impl<C: ContactLaw, B: BondLaw> System<C, B> {
    fn run_in_pool<R: Send>(&mut self, f: impl FnOnce(&mut Self) -> R + Send) -> R
    where
        Self: Send,
    {
        match self.scratch.pool.clone() {
            Some(p) => p.install(|| f(self)),
            None => f(self),
        }
    }

    /// Evaluate all interactions and accumulate forces and torques.
    /// With `kick`, the pass over the particles also does the second half
    /// kick of the step, the work of prescribed motion and the finite check
    /// (totals in `forces_totals`). Returns true when some bond failed.
    fn compute_forces(&mut self, kick: bool) -> bool {
        // forces and torques (here) and velocities (in the particle pass)
        // move out of the state for the passes (no copy), so the kinematics
        // can read the rest
        let mut force = std::mem::take(&mut self.state.force);
        let mut torque = std::mem::take(&mut self.state.torque);
        let pairs = self.pair_pass(&mut force, &mut torque);
        self.particle_pass(&mut force, &mut torque, kick, &pairs);
        self.state.force = force;
        self.state.torque = torque;
        pairs.failed
    }

    /// Advance one step. On `Err(Unstable)` the state is the failing one; keep
    /// a clone from before if you need the last good state.
    pub fn step(&mut self) -> Result<()> {
        self.run_in_pool(|s| s.step_inner())
    }

    /// Advance `n` steps (stops at the first error).
    pub fn run(&mut self, n: u64) -> Result<()> {
        self.run_in_pool(|s| {
            for _ in 0..n {
                s.step_inner()?;
            }
            Ok(())
        })
    }

    fn step_inner(&mut self) -> Result<()> {
        // wall forces on the particles before the step (for the work)
        let wall_f_old = self.wall_loads_on_particles();
        self.take_outside_changes();
        self.advance_cell()?;
        let max_disp2 = self.drift();
        self.advance_walls_and_clock();
        let rebuild = if self.cell.is_some() {
            self.neighbors.exceeded_in(&self.bx, max_disp2)
        } else {
            self.neighbors.exceeded_max(max_disp2)
        };
        if rebuild {
            self.rebuild_contacts();
        }
        // forces, and the second half kick in the same pass
        if self.compute_forces(true) {
            self.record_failures();
        }
        self.book_energy(&wall_f_old);
        self.check()
    }

    /// Take in what changed between steps: a state handed out mutably (its
    /// external loads, the energy put in by hand) and a new dt (the kick
    /// factors).
    fn take_outside_changes(&mut self) {
        let h = 0.5 * self.dt;
        let refresh_kick = self.state_touched || self.scratch.kick_h.to_bits() != h.to_bits();
        if self.state_touched {
            self.state_touched = false;
            self.scratch.external_loads = self.state.has_external_loads();
            self.energy_budget += self.energies().mechanical();
        }
        if refresh_kick {
            self.refresh_kick_factors(h);
        }
    }

    /// The walls move by their velocity, the clock by one step.
    fn advance_walls_and_clock(&mut self) {
        let dt = self.dt;
        for w in &mut self.walls {
            w.advance(dt);
        }
        self.time += dt;
        self.step += 1;
    }

    fn check(&mut self) -> Result<()> {
        let st = &self.state;
        if self.scratch.forces_totals.non_finite {
            // find and name the particle (rare path)
            stability::check_finite(self.step, &st.position, &st.velocity, &st.angular_velocity)?;
        }
        stability::check_overlap(
            self.step,
            self.scratch.forces_totals.max_overlap,
            self.solver.max_overlap_ratio,
        )?;
        let every = self.solver.energy_check_interval;
        if every > 0 && self.step % every == 0 {
            let e = self.mechanical_energy();
            stability::check_energy(
                self.step,
                e,
                self.energy_budget,
                self.solver.energy_growth_factor,
                self.energy_floor,
            )?;
        }
        Ok(())
    }

    // ----- accessors -----

    /// Time step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Change the time step (s); Verlet tolerates a change between steps.
    pub fn set_dt(&mut self, dt: f64) -> Result<()> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(Error::invalid("dt", dt, "(0, inf)"));
        }
        self.dt = dt;
        Ok(())
    }
    /// Steps done.
    pub fn step_count(&self) -> u64 {
        self.step
    }
    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Particle state.
    pub fn state(&self) -> &ParticleState {
        &self.state
    }
    /// Mutable particle state (prescribe velocities, change external loads).
    /// Positions changed here take effect at the next step; bonds keep their state.
    pub fn state_mut(&mut self) -> &mut ParticleState {
        // Energy put in by hand is not work the solver can see: the budget of
        // the energy check takes the energy present at the next step on top.
        self.state_touched = true;
        &mut self.state
    }
    /// The box.
    pub fn periodic_box(&self) -> &PeriodicBox {
        &self.bx
    }
    /// Material parameters.
    pub fn material(&self) -> &MaterialParams {
        &self.material
    }
    /// Solver parameters.
    pub fn solver(&self) -> &SolverParams {
        &self.solver
    }
    /// The bond law.
    pub fn bond_law(&self) -> &B {
        &self.bond_law
    }
    /// The contact law.
    pub fn contact_law(&self) -> &C {
        &self.contact_law
    }
    /// Walls (current positions).
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }
    /// Mutable walls (change a velocity between steps).
    pub fn walls_mut(&mut self) -> &mut [Wall] {
        &mut self.walls
    }
    /// Sum of the forces the particles exert on each wall at the last
    /// evaluation, N (the bottom wall of a compressed column sees -z).
    pub fn wall_forces(&self) -> &[Vector3<f64>] {
        &self.wall_forces
    }
    /// All bonds, by id (the order in which they were built: sorted by
    /// (i, j)); the id is what [`System::bond_report`], [`System::bond_force`]
    /// and [`FailureEvent::bond`] take.
    pub fn bonds(&self) -> impl ExactSizeIterator<Item = &Bond<B::State>> + '_ {
        self.bond_slot.iter().map(|&s| &self.bonds[s as usize])
    }
    /// Intact bonds.
    pub fn intact_bonds(&self) -> usize {
        self.bonds.iter().filter(|b| b.intact).count()
    }
    /// Broken bonds.
    pub fn broken_bonds(&self) -> usize {
        self.bonds.len() - self.intact_bonds()
    }
    /// Failure events since the last drain.
    pub fn failure_events(&self) -> &[FailureEvent] {
        &self.events
    }
    /// Take the failure events recorded since the last drain.
    pub fn drain_failure_events(&mut self) -> Vec<FailureEvent> {
        std::mem::take(&mut self.events)
    }
    /// Report of bond `b` (its id; loads after the last evaluation; zero
    /// after failure).
    pub fn bond_report(&self, b: usize) -> BondReport {
        let bond = &self.bonds[self.bond_slot[b] as usize];
        if bond.intact {
            self.bond_law.report(&bond.state)
        } else {
            BondReport::default()
        }
    }
    /// Force/torques of bond `b` (its id) at the last evaluation (force on
    /// particle j).
    pub fn bond_force(&self, b: usize) -> PairForce {
        self.scratch.bond_out[self.bond_slot[b] as usize]
    }
    /// Contact pairs currently in the neighbour list and their forces (force on j).
    pub fn contact_forces(&self) -> impl Iterator<Item = ((usize, usize), PairForce)> + '_ {
        self.neighbors
            .pairs()
            .iter()
            .zip(&self.scratch.contact_out)
            .filter(|(_, s)| s.overlap_ratio > 0.0)
            .map(|(&(i, j), s)| ((i as usize, j as usize), s.force))
    }
    /// Number of touching sphere-sphere contacts.
    pub fn touching_contacts(&self) -> usize {
        self.scratch
            .contact_out
            .iter()
            .filter(|s| s.overlap_ratio > 0.0)
            .count()
    }
    /// Neighbour-list builds so far.
    pub fn neighbor_builds(&self) -> u64 {
        self.neighbors.builds()
    }
}
