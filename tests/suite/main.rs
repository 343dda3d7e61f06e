//! The integration tests as one binary: each file of this folder is a
//! module (run one with `cargo test --release --test suite NAME::`). One
//! binary instead of one per file: each links the whole library with fat
//! LTO, and linking 50 of them dominated the test build on a 2-core machine.
//! `dem_alloc` stays its own binary: it installs a counting global
//! allocator, which would count every other test's allocations.

#[path = "../common/mod.rs"]
mod common;

mod bad_inputs;
mod bench_peers;
mod bench_scaling;
mod bpm_rotational_vs_lammps;
mod cell_deformation;
mod cell_loadings;
mod checkpoint_resume;
mod cli_compress;
mod cli_load;
mod cli_pack;
mod cli_pipe;
mod consolidation;
mod contact_law_generic;
mod dem_bond;
mod dem_bond_order;
mod dem_cantilever;
mod dem_contact;
mod dem_invariants;
mod dem_scene;
mod dem_stability;
mod experiment_compress;
mod experiment_pipeline;
mod golden;
mod kill_output;
mod law_conformance;
mod peers_continuation;
mod peers_export;
mod peers_lookup;
mod peers_validate;
mod platen_damping;
mod presets;
mod props_json;
mod props_params;
mod props_py;
mod py_closed_forms;
mod quasi_static_verdict;
mod report_cli;
mod report_synthetic;
mod shs_exact;
mod shs_props;
mod shs_py;
mod shs_virial;
mod signals;
mod statics_active_set;
mod statics_closed_form;
mod statics_explicit;
mod statics_failure_path;
mod study_accuracy;
mod study_statics;
mod sweep_cli;
mod sweep_files;
mod until_failure;
