//! The bonded discrete element solver: spheres with rotation, linear
//! spring-dashpot contact with Coulomb friction, PFC parallel bonds,
//! periodic lateral boundaries and rigid z-walls (Gaume et al. 2017, Sec. III).
//!
//! Build a [`Simulation`] with [`SystemBuilder`], call [`System::step`] /
//! [`System::run`], read wall forces, bond counts, failure events and
//! energies through its accessors. Laws live in [`laws`] behind
//! [`laws::ContactLaw`] and [`laws::BondLaw`].

pub mod bench;
pub mod laws;
pub mod neighbor;
pub mod params;
pub mod scene;
pub mod stability;
pub mod state;
pub mod system;
pub mod testpack;
pub mod walls;

pub use params::{DEFAULT_DT_FACTOR, MaterialParams, SolverParams};
pub use state::{ParticleSpec, ParticleState};
pub use system::{
    Bond, DEFAULT_BOND_GAP_RATIO, Energies, FailureEvent, Simulation, System, SystemBuilder,
};
pub use walls::Wall;
