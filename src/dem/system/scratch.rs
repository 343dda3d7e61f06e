//! The non-persistent part of a [`System`](super::System): what a step
//! rebuilds or overwrites, kept between steps only so that nothing is
//! allocated inside a step. See the module docs of `system` for what is
//! persistent and what a restored system needs.

use super::chunks::Partial;
use super::{Bond, Slot};
use crate::dem::laws::PairForce;
use crate::dem::neighbor::Csr;
use nalgebra::Vector3;
use std::ops::{Deref, DerefMut};
use std::sync::Arc;

/// A `Vec` whose clone keeps its capacity (a plain clone has capacity =
/// length), for buffers that must take a step's growth without allocating
/// in a clone too.
#[derive(Debug, Default)]
pub(super) struct Reserved<T>(pub(super) Vec<T>);

impl<T: Clone> Clone for Reserved<T> {
    fn clone(&self) -> Self {
        let mut v = Vec::with_capacity(self.0.capacity());
        v.extend_from_slice(&self.0);
        Self(v)
    }
}

impl<T> Deref for Reserved<T> {
    type Target = Vec<T>;
    fn deref(&self) -> &Vec<T> {
        &self.0
    }
}

impl<T> DerefMut for Reserved<T> {
    fn deref_mut(&mut self) -> &mut Vec<T> {
        &mut self.0
    }
}

/// Buffers, caches and indexes of a system with contact states `CS` and
/// bond states `BS`; everything here follows from the persistent state (and
/// a zeroed `Scratch` with rebuilt indexes continues bit-identically).
#[derive(Clone)]
pub(super) struct Scratch<CS, BS> {
    // -- outputs of the last evaluation (rewritten before they are read)
    /// Per bond slot: its loads (force on body 2); zero once broken.
    pub(super) bond_out: Vec<PairForce>,
    /// Contact point of a bond that failed in this step's pass, read by the
    /// failure scan of the same step (before `compact_bonds`; not reordered).
    pub(super) bond_failure_point: Vec<Vector3<f64>>,
    /// Per listed pair: its slot (all zero when the pair is not live).
    pub(super) contact_out: Vec<Slot>,
    /// Per particle and wall (stride `System::wall_stride`): its slot.
    pub(super) wall_out: Vec<Slot>,
    /// The reductions of the last force evaluation.
    pub(super) forces_totals: Partial,

    // -- the index of the pair pass (from the bonds and the listed pairs)
    /// Per bond: the index of its pair in the contact neighbour list
    /// ([`NO_PAIR`](super::chunks::NO_PAIR) when not listed or the bond is
    /// broken). The bond pass evaluates the contact of an intact bonded pair
    /// with the bond's kinematics; the contact pass takes only `free_pairs`.
    pub(super) bond_pair: Vec<u32>,
    /// Listed contact pairs without an intact bond (increasing); room for
    /// all listed pairs, so a failure adds one without allocating.
    pub(super) free_pairs: Reserved<u32>,
    /// Per particle chunk c (and one past the last): the number of bonds,
    /// listed pairs and `free_pairs` with body 1 < c CHUNK (the split points
    /// of the pair pass, refreshed with the lists).
    pub(super) bond_cut: Vec<u32>,
    pub(super) pair_cut: Vec<u32>,
    pub(super) free_cut: Vec<u32>,
    /// Bonds and listed pairs whose body 2 lies in a later chunk than body 1.
    pub(super) bond_csr: Csr,
    pub(super) contact_csr: Csr,

    // -- caches
    /// The half step dt/2 for which `h_over_mass` and `h_over_inertia` hold
    /// (NaN: not computed yet).
    pub(super) kick_h: f64,
    /// Per particle (dt/2)/m and (dt/2)/I, the kick factors, refreshed when
    /// dt changes or the state was handed out mutably (the same quotients
    /// the kicks computed every step, without the divisions).
    pub(super) h_over_mass: Vec<f64>,
    pub(super) h_over_inertia: Vec<f64>,
    /// Some particle has a non-zero external force or torque (refreshed when
    /// the state was handed out mutably); passes skip reading them otherwise.
    pub(super) external_loads: bool,

    // -- working buffers
    /// Per particle: the work of external loads and prescribed motion in
    /// this step.
    pub(super) work_buf: Vec<f64>,
    /// Per chunk partial sums of a pass.
    pub(super) partials: Vec<Partial>,
    /// Per chunk energies of the energy check.
    pub(super) energy_buf: Vec<f64>,
    /// Per chunk of bonds or contacts: a deforming cell's pair virial.
    pub(super) virial_buf: Vec<nalgebra::Matrix3<f64>>,
    /// Room for reordering the bonds without allocating inside a step.
    pub(super) bond_scratch: Reserved<Bond<BS>>,
    pub(super) force_scratch: Reserved<PairForce>,
    pub(super) id_scratch: Reserved<u32>,
    /// The listed pairs and contact states before a neighbour rebuild.
    pub(super) old_pairs: Vec<(u32, u32)>,
    pub(super) old_states: Vec<CS>,
    /// The system's own thread pool (`SolverParams::threads` > 0).
    pub(super) pool: Option<Arc<rayon::ThreadPool>>,
}
