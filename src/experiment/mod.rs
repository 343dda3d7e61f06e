//! Experiments on packings: the paper's uniaxial compression (Sec. III-IV).
//!
//! [`run`] is the whole experiment in one call ([`pipeline`]): packing ->
//! [`AnySpecimen::prepare`] (seating, bonds, platens, [`setup`]; the bond
//! law, [`laws`]) -> [`compress`] (the platen loading on the shared run
//! loop, [`driver`]; its rows made of [`probes`]) -> tables ([`output`]) -> [`analyse`] (E, sigma_c, lambda by
//! [`crate::analysis`]) -> figures -> `summary.json` ([`summary`]).

pub mod cell_loading;
pub mod cell_setup;
pub mod cell_summary;
pub mod checkpoint;
pub mod compression;
pub mod counting;
pub mod driver;
pub mod known_gap;
pub mod laws;
pub mod output;
pub mod params;
pub mod pipeline;
pub mod probes;
pub mod setup;
pub mod summary;

pub use checkpoint::CompressionCheckpoint;
pub use compression::{
    CompressionRun, CurveColumns, CurveRow, LoopState, Observer, Resume, RunStatus, Schedule,
    Silent, compress, compress_from,
};
pub use laws::AnySpecimen;
pub use params::{
    Accuracy, AnalysisParams, BondLawKind, BondParams, CONSOLIDATION_RAMP_STRAIN,
    CompressionParams, Consolidation, ContactParams, ExperimentParams, LEGACY_MATERIAL_KEYS,
    Seating, SpecimenMaterial, Until, canonical_path,
};
pub use pipeline::{CheckpointPlan, Outcome, Progress, RunOptions, run, run_specimen};
pub use setup::{Specimen, SpecimenInfo, prepare, prepare_with, prepare_with_laws};
pub use summary::{CurveAnalysis, Summary, analyse, summarize};
