//! # shsdem
//!
//! Sticky-hard-sphere packings and a bonded discrete element method for loose
//! cohesive granular matter, after Gaume, Löwe, Tan & Tsang, Phys. Rev. E 96,
//! 032914 (2017).
//!
//! Data flows one way; each arrow hands on a plain value or a file:
//!
//! ```text
//! packing (shs: SHS Monte Carlo, or a file)
//!   -> scene (walls, periodic box, bonds from gaps, material parameters)
//!   -> solver loop (dem: neighbour search -> contact/bond laws -> integrator -> walls)
//!   -> probes (wall stress, strain, coordination, bond stresses, energies, events)
//!   -> analysis (E, sigma_c, lambda, fits) -> reports and plots
//! ```
//!
//! The two pipelines are library calls: [`experiment::run()`] (a packing
//! compressed into a directory: curve, events, bond stresses, analysis,
//! figures, summary) and [`peers::validate()`] (the same scene run by a peer
//! code and natively, compared); the `shsdem` binary only parses, calls and
//! prints.
//!
//! SI units throughout (m, kg, s, N, Pa); state in `f64`. Features: `bench`
//! (default) adds the speed benchmarks (`shsdem::bench`); `test-support` the
//! helpers only the crate's own tests use.

pub mod analysis;
#[cfg(feature = "bench")]
pub mod bench;
pub mod dem;
pub mod error;
pub mod experiment;
pub mod io;
pub mod ownership;
pub mod peers;
pub mod report;
pub mod shs;
pub mod space;
pub mod statics;
pub mod sweep;
pub mod validate;

pub use error::{Error, Result};

#[cfg(test)]
mod project_files {
    //! The licence and citation files agree with Cargo.toml (issue 30).

    fn read(name: &str) -> String {
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(name))
            .unwrap_or_else(|e| panic!("{name}: {e}"))
    }

    #[test]
    fn licence_and_citation_match_the_package() {
        assert_eq!(env!("CARGO_PKG_LICENSE"), "MIT");
        assert!(read("LICENSE").starts_with("MIT License"));
        let cff = read("CITATION.cff");
        assert!(cff.contains(&format!("version: {}", env!("CARGO_PKG_VERSION"))));
        assert!(cff.contains("license: MIT"));
        assert!(cff.contains("10.1103/PhysRevE.96.032914"));
        assert!(read("README.md").contains("## How to cite"));
    }
}
