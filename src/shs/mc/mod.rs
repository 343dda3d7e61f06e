//! Internals of the bond-state sampler: sum trees, contact geometry and the
//! Markov chain state. The public face is [`super::monte_carlo`].

pub(crate) mod geometry;
pub(crate) mod state;
pub(crate) mod sumtree;
