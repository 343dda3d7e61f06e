//! The elastic modulus from static solves of the bonded network, without
//! time stepping (issue 12).
//!
//! The specimen of the compression experiment (same bonds, grips and walls)
//! is linearised about its initial state: 6 unknowns per sphere (u, theta),
//! the bonds' small-strain stiffness (the same springs as the explicit law),
//! the linear contact in parallel on every pair that may touch (active only
//! in compression, sticking or Coulomb-slipping, found by an active-set
//! iteration), periodic in x and y through the minimum image of the branch
//! vectors, the platens (gripped layers, walls) as prescribed
//! displacements. The stiffness is factorised by faer's sparse Cholesky
//! (LU once a contact slips). Spheres in no bonded cluster held by a platen
//! (rattlers, floating clusters) carry no load and are left out.
//!
//! ```text
//! System + platens -> network (bodies, DOFs, elements)
//!   -> equilibrium (assemble, factor, solve, active set)
//!   -> modulus (tangent E, load path, window-matched E, first failure)
//!   -> failure path (bond failures one by one to sigma_c)
//! ```
//!
//! Details and measurements: `docs/statics.md`.

pub mod equilibrium;
pub mod failure_path;
pub mod linear_bond;
pub mod modulus;
pub mod network;
pub mod sparse;

pub use equilibrium::{BondLoad, ContactState, Equilibrium, EquilibriumSolver, Start};
pub use failure_path::{
    FailureEvent, FailurePath, FailurePathOptions, FailurePoint, PathPeak, failure_path,
};
pub use linear_bond::{BondSpring, LinearBond};
pub use modulus::{
    BondRate, ContactCounts, FirstFailure, PathPoint, StaticModulus, StaticsOptions, static_modulus,
};
pub use network::{Motion, Network, NetworkOptions, SphereCounts};

use crate::experiment::Specimen;

/// Why a static solve has no answer.
#[derive(Debug, thiserror::Error)]
pub enum StaticsError {
    /// No bonded cluster joins the two platens.
    #[error("no bonded cluster joins the two platens: no load path, E undefined")]
    NoLoadPath,
    /// A singular stiffness.
    #[error(
        "the stiffness matrix is singular: part of the network is a mechanism \
         (a cluster held by contacts alone; grip seating avoids it)"
    )]
    Mechanism,
    /// The Newton iteration (contact states) did not converge.
    #[error(
        "the equilibrium did not converge at delta = {delta:.4e} m after {iterations} \
         iterations (relative out-of-balance load {residual:.2e})"
    )]
    ActiveSet {
        /// Platen displacement, m.
        delta: f64,
        /// Iterations done.
        iterations: usize,
        /// |R| over the norm of the load magnitudes at the last iterate.
        residual: f64,
    },
    /// The sparse solver refused the matrix.
    #[error("sparse solver: {0}")]
    Solver(String),
    /// Inconsistent input.
    #[error("{0}")]
    Input(String),
}

/// [`static_modulus`] of a compression specimen; the failing bond's spheres
/// are named by their index in the packing.
pub fn specimen_modulus<B: LinearBond>(
    spec: &Specimen<B>,
    opts: &StaticsOptions,
) -> Result<StaticModulus, StaticsError> {
    let mut m = static_modulus(
        &spec.sim,
        &spec.member,
        spec.info.height,
        spec.info.area,
        opts,
    )?;
    let map = |f: &mut FirstFailure| {
        f.i = spec.packing_index[f.i];
        f.j = spec.packing_index[f.j];
    };
    m.tangent_failure.as_mut().map(map);
    m.path_failure.as_mut().map(map);
    for r in &mut m.bond_rates {
        r.i = spec.packing_index[r.i];
        r.j = spec.packing_index[r.j];
    }
    Ok(m)
}

/// [`failure_path`] of a compression specimen (bond indices are the
/// system's, as in [`FirstFailure::bond`]).
pub fn specimen_failure_path<B: LinearBond>(
    spec: &Specimen<B>,
    opts: &FailurePathOptions,
    progress: impl FnMut(&FailurePoint),
) -> Result<FailurePath, StaticsError> {
    failure_path(
        &spec.sim,
        &spec.member,
        spec.info.height,
        spec.info.area,
        opts,
        progress,
    )
}
