//! Speed benchmarks of `shsdem bench`: the SHS sampler ([`shs`]), the
//! DEM step loop on an SHS packing ([`dem`]), its growth with N
//! ([`scaling`]) and the native solver beside LAMMPS BPM ([`peers`]). Kept out of `shs` and `dem` so
//! that the solver does not depend on the sampler; behind the `bench`
//! feature (on by default, so `cargo run --release -- bench dem` works).

pub mod dem;
pub mod peers;
pub mod scaling;
pub mod shs;
