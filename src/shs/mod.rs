//! Baxter's sticky hard spheres: closed forms ([`py`]), the Monte Carlo
//! sampler ([`monte_carlo`]) and the packing file ([`packing`]).

pub(crate) mod mc;
pub mod monte_carlo;
pub mod packing;
pub mod packing_rules;
pub mod py;
pub mod run_checks;

pub use monte_carlo::{PassDiagnostics, Sample, SamplerConfig, sample};
pub use packing::{Packing, PackingDefect};
