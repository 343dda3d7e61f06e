//! The bonded discrete element solver: spheres with rotation, linear
//! spring-dashpot contact with Coulomb friction, PFC parallel bonds,
//! periodic lateral boundaries and rigid plane walls (Gaume et al. 2017,
//! Sec. III).
//!
//! Build a [`Simulation`] with [`SystemBuilder`], call [`System::step`] /
//! [`System::run`], read wall forces, bond counts, failure events and
//! energies through its accessors. Laws live in [`laws`] behind
//! [`laws::ContactLaw`] and [`laws::BondLaw`].
//!
//! ```
//! use nalgebra::Vector3;
//! use shsdem::dem::{SystemBuilder, Wall, DEFAULT_BOND_GAP_RATIO};
//! use shsdem::space::PeriodicBox;
//!
//! // A short column of touching spheres between two walls, the top one moving down.
//! let r = 0.05;
//! let positions: Vec<Vector3<f64>> =
//!     (0..4).map(|k| Vector3::new(0.5, 0.5, r + 2.0 * r * k as f64)).collect();
//! let bx = PeriodicBox::orthorhombic([1.0; 3], [true, true, false]);
//! let mut sim = SystemBuilder::new(bx)
//!     .spheres(&positions, r)
//!     .bonds_by_gap(DEFAULT_BOND_GAP_RATIO)
//!     .wall(Wall::bottom(0.0, 0.0))
//!     .wall(Wall::top(8.0 * r, -0.01))
//!     .build()?;
//! assert_eq!(sim.bonds().len(), 3);
//! sim.run(1000)?;
//! let top_force = sim.wall_forces()[1].z; // force of the particles on the top wall, N
//! assert!(top_force > 0.0);
//! let events = sim.drain_failure_events();
//! println!("{} intact, {} broken, {} events", sim.intact_bonds(), sim.broken_bonds(), events.len());
//! # Ok::<(), shsdem::Error>(())
//! ```

pub mod laws;
pub mod neighbor;
pub mod params;
pub mod scene;
pub mod stability;
pub mod state;
pub mod system;
#[cfg(feature = "test-support")]
pub mod testpack;
pub mod walls;

pub use params::{CoulombNormal, DEFAULT_DT_FACTOR, MaterialParams, SolverParams};
pub use state::{ParticleSpec, ParticleState};
pub use system::{
    Bond, DEFAULT_BOND_GAP_RATIO, Energies, FailureEvent, Simulation, System, SystemBuilder,
    SystemState,
};
pub use walls::Wall;
