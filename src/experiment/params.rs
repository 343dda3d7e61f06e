//! Parameters of the uniaxial compression experiment: plain serde data with
//! the paper's defaults, read from TOML (`--params FILE.toml`) and overridden
//! from the command line, written back into every output.
//!
//! A parameter file may give any subset:
//! ```toml
//! [material]            # shsdem::dem::MaterialParams (Table I by default)
//! bond_modulus = 20e6
//! [solver]              # shsdem::dem::SolverParams
//! dt_factor = 0.3
//! [compression]         # CompressionParams
//! wall_speed = 0.005
//! strain_max = 0.5
//! [analysis]            # AnalysisParams
//! drop_fraction = 0.05
//! ```

use crate::dem::{DEFAULT_BOND_GAP_RATIO, MaterialParams, SolverParams};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How the periodic z direction of the SHS box becomes the wall-bounded one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Seating {
    /// The box is cut at its z faces; each platen is a wall plus the spheres
    /// the face cuts (centre within R of it), which move rigidly with the
    /// wall and keep their bonds into the sample. Load is carried from the
    /// first step: no toe. Walls sit R outside the faces (touching no grip
    /// sphere) and stop free spheres that slip through the grip layer.
    Grip,
    /// PFC-like: the box is cut at its z faces, bonds across them dropped,
    /// and the walls placed touching the lowest and highest sphere. The
    /// walls pick up spheres one by one: a convex toe (kept for comparison).
    Touch,
}

/// The loading and output protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CompressionParams {
    /// Speed of the top wall, m/s (it moves down). Paper: 0.01.
    pub wall_speed: f64,
    /// Final axial strain (wall displacement over initial height), in (0, 0.95].
    pub strain_max: f64,
    /// Axial strain between two rows of `curve.csv`.
    pub output_strain_interval: f64,
    /// Bonds between pairs with gap < ratio (R1 + R2). Paper: 1.5 %.
    pub bond_gap_ratio: f64,
    /// Platen rule (see [`Seating`]).
    pub seating: Seating,
    /// Strains at which the stresses of every intact bond are written
    /// (`bond_stress_<strain>.csv`, the paper's Fig. 7); values above
    /// `strain_max` are skipped.
    pub bond_stress_strains: Vec<f64>,
    /// Steps between frames of `dump.lammpstrj` (LAMMPS text dump, OVITO
    /// reads it); 0 = no dump.
    pub dump_interval: u64,
}

impl Default for CompressionParams {
    fn default() -> Self {
        Self {
            wall_speed: 0.01,
            strain_max: 0.7,
            output_strain_interval: 5e-4,
            bond_gap_ratio: DEFAULT_BOND_GAP_RATIO,
            seating: Seating::Grip,
            bond_stress_strains: vec![0.1, 0.3, 0.5, 0.7],
            dump_interval: 0,
        }
    }
}

fn check(name: &'static str, v: f64, ok: bool, range: &str) -> Result<()> {
    if ok && v.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(name, v, range))
    }
}

impl CompressionParams {
    /// Check every field; the error names the first one out of range.
    pub fn validate(&self) -> Result<()> {
        check(
            "wall_speed",
            self.wall_speed,
            self.wall_speed > 0.0,
            "(0, inf) m/s (a speed: the top wall always moves down)",
        )?;
        check(
            "strain_max",
            self.strain_max,
            self.strain_max > 0.0 && self.strain_max <= 0.95,
            "(0, 0.95]",
        )?;
        check(
            "output_strain_interval",
            self.output_strain_interval,
            self.output_strain_interval > 0.0 && self.output_strain_interval <= self.strain_max,
            "(0, strain_max]",
        )?;
        check(
            "bond_gap_ratio",
            self.bond_gap_ratio,
            (0.0..0.5).contains(&self.bond_gap_ratio),
            "[0, 0.5)",
        )?;
        for &s in &self.bond_stress_strains {
            check("bond_stress_strains", s, s >= 0.0, "[0, strain_max]")?;
        }
        Ok(())
    }
}

/// Options of the curve analysis (E, sigma_c, lambda).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnalysisParams {
    /// sigma_c: relative stress drop below the running maximum that ends the
    /// elastic regime.
    pub drop_fraction: f64,
    /// lambda: fit Eq. 8 up to this strain.
    pub lambda_strain_max: f64,
}

impl Default for AnalysisParams {
    fn default() -> Self {
        Self {
            drop_fraction: 0.05,
            lambda_strain_max: 0.5,
        }
    }
}

impl AnalysisParams {
    /// Check every field.
    pub fn validate(&self) -> Result<()> {
        check(
            "drop_fraction",
            self.drop_fraction,
            self.drop_fraction > 0.0 && self.drop_fraction < 1.0,
            "(0, 1)",
        )?;
        check(
            "lambda_strain_max",
            self.lambda_strain_max,
            self.lambda_strain_max > 0.0,
            "(0, inf)",
        )
    }
}

/// Everything a compression run needs besides the packing.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExperimentParams {
    /// Contact and bond material (Table I).
    pub material: MaterialParams,
    /// Time step, damping, stability checks, threads.
    pub solver: SolverParams,
    /// Loading and outputs.
    pub compression: CompressionParams,
    /// Curve analysis.
    pub analysis: AnalysisParams,
}

impl ExperimentParams {
    /// Read a TOML file (any subset of the sections and keys; unknown keys
    /// are refused by name).
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        toml::from_str(&text).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            reason: format!("invalid parameter file: {e}"),
        })
    }

    /// Validate every section.
    pub fn validate(&self) -> Result<()> {
        self.material.validate()?;
        self.solver.validate()?;
        self.compression.validate()?;
        self.analysis.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_partial_toml_keeps_defaults() {
        ExperimentParams::default().validate().unwrap();
        let p: ExperimentParams =
            toml::from_str("[compression]\nwall_speed = 0.005\n[material]\nfriction = 0.3\n")
                .unwrap();
        assert_eq!(p.compression.wall_speed, 0.005);
        assert_eq!(p.compression.strain_max, 0.7);
        assert_eq!(p.material.friction, 0.3);
        assert_eq!(p.material.bond_modulus, 10e6);
    }

    #[test]
    fn unknown_key_is_named() {
        let e = toml::from_str::<ExperimentParams>("[compression]\nwall_sped = 1.0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("wall_sped"), "{e}");
    }

    #[test]
    fn bad_values_name_the_parameter() {
        let mut p = ExperimentParams::default();
        p.compression.wall_speed = -0.01;
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("wall_speed"), "{e}");
        p.compression.wall_speed = 0.01;
        p.compression.strain_max = 0.0;
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("strain_max"), "{e}");
    }
}
