//! Subcommands of the `shsdem` binary.

pub mod bench;
pub mod compress;
pub mod export;
pub mod modulus;
pub mod pack;
pub mod scene;
pub mod validate;
