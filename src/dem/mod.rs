//! The bonded discrete element solver (in progress).
pub mod bench;
