//! Experiments on packings: the paper's uniaxial compression (Sec. III-IV).
//!
//! packing -> [`setup::prepare`] (seating, bonds, platens) -> [`compression::compress`]
//! (the loading loop and its probes) -> measurements handed to
//! [`crate::analysis`] and written by [`output`].

pub mod compression;
pub mod laws;
pub mod output;
pub mod params;
pub mod probes;
pub mod setup;
pub mod summary;

pub use compression::{CompressionRun, CurveRow, Observer, RunStatus, Schedule, Silent, compress};
pub use laws::{WithBondLaw, dispatch};
pub use params::{
    AnalysisParams, BondLawKind, BondParams, CompressionParams, ExperimentParams, Seating,
};
pub use setup::{Specimen, SpecimenInfo, prepare, prepare_with};
pub use summary::{CurveAnalysis, Summary, analyse, summarize};
