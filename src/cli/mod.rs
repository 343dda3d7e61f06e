//! Subcommands of the `shsdem` binary.

pub mod bench;
pub mod compress;
pub mod export;
pub mod pack;
pub mod report;
pub mod scene;
pub mod sweep;
pub mod validate;
