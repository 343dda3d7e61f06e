//! Subcommands of the `shsdem` binary.

#[cfg(feature = "bench")]
pub mod bench;
pub mod compress;
pub mod export;
pub mod load;
pub mod modulus;
pub mod output_dir;
pub mod pack;
pub mod report;
pub mod scene;
pub mod study;
pub mod sweep;
pub mod validate;
