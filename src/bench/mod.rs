//! Speed benchmarks of `shsdem bench`: the SHS sampler ([`shs`]) and the
//! DEM step loop on an SHS packing ([`dem`]). Kept out of `shs` and `dem` so
//! that the solver does not depend on the sampler; behind the `bench`
//! feature (on by default, so `cargo run --release -- bench dem` works).

pub mod dem;
pub mod shs;
