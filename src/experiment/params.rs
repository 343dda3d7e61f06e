//! Parameters of the uniaxial compression experiment: plain serde data with
//! the paper's defaults, read from TOML (`--params FILE.toml`) and overridden
//! from the command line, written back into every output.
//!
//! A parameter file may give any subset; each law's section holds that
//! law's own keys (the law's parameter struct, Table I by default):
//! ```toml
//! [material]            # SpecimenMaterial: what is not a law's
//! density = 10000.0
//! [contact]             # ContactParams
//! law = "linear"        # LinearContactParams: modulus, poisson, kappa,
//! friction = 0.2        #   friction, coulomb_normal, restitution
//! [bond]                # BondParams: which bond law and its keys
//! law = "pfc"           # pfc | bpm | central (ParallelBondParams,
//! modulus = 20e6        #   BpmParams, CentralSpringParams)
//! [solver]              # shsdem::dem::SolverParams
//! dt_factor = 0.3
//! [compression]         # CompressionParams
//! wall_speed = 0.005
//! strain_max = 0.5
//! [analysis]            # AnalysisParams
//! drop_fraction = 0.05
//! ```
//! The earlier layout, every law's key in `[material]` (`bond_modulus`,
//! `contact_kappa`, ...), is still read: [`LEGACY_MATERIAL_KEYS`] maps each
//! old key onto its law's section, so old parameter files, sweep files and
//! run directories keep working; outputs are written in the layout above.

use crate::dem::laws::{BpmParams, CentralSpringParams, LinearContactParams, ParallelBondParams};
use crate::dem::{DEFAULT_BOND_GAP_RATIO, MaterialParams, SolverParams};
use crate::error::{Error, Result};
use crate::validate::{Range, check, check_each, check_noted};
use serde::{Deserialize, Serialize};
use serde_json::Value;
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

/// Which bond law a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BondLawKind {
    /// PFC parallel bond (the paper's model, Eqs. 4-5): the default.
    Pfc,
    /// LAMMPS `bond_style bpm/rotational` (total formulation, summed
    /// breaking criterion): runs the same physics as LAMMPS BPM.
    Bpm,
    /// A harmonic central spring per bond, no failure: what LIGGGHTS and
    /// Debian's LAMMPS run.
    Central,
}

impl BondLawKind {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            BondLawKind::Pfc => "pfc",
            BondLawKind::Bpm => "bpm",
            BondLawKind::Central => "central",
        }
    }
}

/// `[material]`: what is not a law's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpecimenMaterial {
    /// Particle density, kg/m^3, > 0. Paper: 10000.
    pub density: f64,
}

impl Default for SpecimenMaterial {
    fn default() -> Self {
        Self {
            density: MaterialParams::default().density,
        }
    }
}

impl SpecimenMaterial {
    /// Check the density.
    pub fn validate(&self) -> Result<()> {
        check("material.density", self.density, Range::POSITIVE)
    }
}

/// `[contact]`: the unbonded contact law, tagged by `law`, with its own keys.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "lowercase")]
pub enum ContactParams {
    /// Linear spring-dashpot with Coulomb friction (PFC's linear model; the
    /// paper's): [`LinearContactParams`].
    Linear(LinearContactParams),
}

impl Default for ContactParams {
    fn default() -> Self {
        ContactParams::Linear(LinearContactParams::default())
    }
}

impl ContactParams {
    /// The linear contact's parameters.
    pub fn linear(&self) -> &LinearContactParams {
        let ContactParams::Linear(p) = self;
        p
    }
    /// The linear contact's parameters, to change.
    pub fn linear_mut(&mut self) -> &mut LinearContactParams {
        let ContactParams::Linear(p) = self;
        p
    }
    /// The law's name in files.
    pub fn name(&self) -> &'static str {
        match self {
            ContactParams::Linear(_) => "linear",
        }
    }
    /// Check the law's parameters.
    pub fn validate(&self) -> Result<()> {
        match self {
            ContactParams::Linear(p) => p.validate(),
        }
    }
}

/// `[bond]`: the bond law, tagged by `law`, with its own keys.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "lowercase")]
pub enum BondParams {
    /// PFC parallel bond (the paper's, Eqs. 4-5): [`ParallelBondParams`].
    Pfc(ParallelBondParams),
    /// LAMMPS `bond_style bpm/rotational`: [`BpmParams`].
    Bpm(BpmParams),
    /// Harmonic central spring, no failure: [`CentralSpringParams`].
    Central(CentralSpringParams),
}

impl Default for BondParams {
    fn default() -> Self {
        BondParams::Pfc(ParallelBondParams::default())
    }
}

impl BondParams {
    /// Which law.
    pub fn law(&self) -> BondLawKind {
        match self {
            BondParams::Pfc(_) => BondLawKind::Pfc,
            BondParams::Bpm(_) => BondLawKind::Bpm,
            BondParams::Central(_) => BondLawKind::Central,
        }
    }

    /// The parallel bond these parameters describe: the pfc law's own, the
    /// beam bpm maps from, or the central spring's modulus and radius with
    /// Table I for what it lacks.
    pub fn beam(&self) -> ParallelBondParams {
        match self {
            BondParams::Pfc(p) => *p,
            BondParams::Bpm(p) => p.beam(),
            BondParams::Central(p) => ParallelBondParams {
                modulus: p.modulus,
                radius_ratio: p.radius_ratio,
                ..ParallelBondParams::default()
            },
        }
    }

    /// The same bond with another law: the keys the two laws share are
    /// kept (modulus, radius ratio, and Poisson ratio, kappa and strengths
    /// between pfc and bpm), the others take their defaults.
    pub fn with_law(&self, law: BondLawKind) -> Self {
        if law == self.law() {
            return *self;
        }
        let beam = self.beam();
        match law {
            BondLawKind::Pfc => BondParams::Pfc(beam),
            BondLawKind::Bpm => BondParams::Bpm(BpmParams::of_beam(&beam, false)),
            BondLawKind::Central => BondParams::Central(CentralSpringParams {
                modulus: beam.modulus,
                radius_ratio: beam.radius_ratio,
            }),
        }
    }

    /// E_b, Pa.
    pub fn modulus(&self) -> f64 {
        self.beam().modulus
    }

    /// r_b / min(R1, R2).
    pub fn radius_ratio(&self) -> f64 {
        self.beam().radius_ratio
    }

    /// (sigma_t, sigma_s), Pa, of a law that fails by them (none for the
    /// central spring, which does not fail).
    pub fn strengths(&self) -> Option<(f64, f64)> {
        match self {
            BondParams::Central(_) => None,
            _ => {
                let b = self.beam();
                Some((b.tensile_strength, b.shear_strength))
            }
        }
    }

    /// Check the law's parameters.
    pub fn validate(&self) -> Result<()> {
        match self {
            BondParams::Pfc(p) => p.validate(),
            BondParams::Bpm(p) => p.validate(),
            BondParams::Central(p) => p.validate(),
        }
    }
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
    /// When the run ends: at `strain_max`, or as soon as sigma_c is
    /// established (see [`Until`]).
    pub until: Until,
    /// A faster platen once sigma_c is established, for the consolidation
    /// curve (lambda, Eq. 8) at a fraction of the cost; none by default (the
    /// paper's one speed). See [`Consolidation`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub consolidation: Option<Consolidation>,
    /// A ramped start: the platen accelerates at a constant rate from rest
    /// and reaches `wall_speed` after this axial strain (speed set at every
    /// row, at the ramp's speed of the row's middle, so the first row moves
    /// at wall_speed sqrt(interval / (2 ramp))); none by default (the
    /// paper's start at full speed). Meant for the start-up transient of a
    /// fast platen: the stress wave a jump to full speed sends through the
    /// sample (issue 12).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_ramp_strain: Option<f64>,
}

/// The two-speed protocol: the platen moves at `wall_speed` until the
/// default sigma_c reading is settled (as for [`Until::Failure`]), then its
/// speed rises linearly in strain over `ramp_strain` to `speed` and stays
/// there to `strain_max`. Every reading of the curve up to that row (E by
/// all definitions, sigma_c, the first failure) is bit for bit the
/// one-speed run's; only the consolidation is loaded faster. Why it is
/// sound: lambda is read on ln sigma over sigma_c, and it moved by 3-6 %
/// (its chaotic floor) between 0.005 and 0.2 m/s runs to 0.5 at (0.3, 0.13)
/// (validation/speed_accuracy.md, "lambda against the loading"), while E
/// is off by 64 % at 0.2 m/s: so only the part after the failure is sped
/// up. The ramp keeps each speed change to a fraction of the paper's own
/// start from rest (the speed is set at every row, so a step is at most
/// `speed` x `output_strain_interval` / `ramp_strain`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Consolidation {
    /// Platen speed after the ramp, m/s, at least `wall_speed`.
    pub speed: f64,
    /// Axial strain over which the speed rises from `wall_speed` to
    /// `speed` (0: at once). Default [`CONSOLIDATION_RAMP_STRAIN`].
    #[serde(default = "default_ramp_strain")]
    pub ramp_strain: f64,
}

/// Default ramp of [`Consolidation`]: 0.02 of strain, 40 rows at the
/// default output interval.
pub const CONSOLIDATION_RAMP_STRAIN: f64 = 0.02;

fn default_ramp_strain() -> f64 {
    CONSOLIDATION_RAMP_STRAIN
}

/// The platen speed at `strain` (m/s) of a ramped start that reaches
/// `wall_speed` at `ramp` (strain) with a constant acceleration (so the
/// speed goes as the square root of the travel), evaluated for a row that
/// starts at `strain` and spans `interval`: at its middle.
pub fn start_ramp_speed(wall_speed: f64, ramp: f64, interval: f64, strain: f64) -> f64 {
    wall_speed * ((strain + 0.5 * interval) / ramp).clamp(0.0, 1.0).sqrt()
}

impl Consolidation {
    /// The platen speed at `strain`, m/s, for a switch at `from` (strain)
    /// and a first speed `wall_speed`.
    pub fn speed_at(&self, wall_speed: f64, from: f64, strain: f64) -> f64 {
        if self.ramp_strain <= 0.0 {
            return self.speed;
        }
        let t = ((strain - from) / self.ramp_strain).clamp(0.0, 1.0);
        wall_speed + (self.speed - wall_speed) * t
    }
}

/// The end of a compression run.
///
/// `Failure` stops at the first row where the default sigma_c reading (the
/// peak before the first drop of `analysis.drop_fraction` with bond
/// failures that lasts `analysis.drop_sustain_strain`) is settled: a drop
/// was found and the curve extends past its sustain window. Every reading
/// that depends only on the curve up to there (E by all definitions,
/// sigma_c sustained and first drop, the first failure, the verdicts) is
/// then the same as in a run to `strain_max`, which stays the cap; lambda
/// (Eq. 8, the curve to 0.5) is not measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Until {
    /// Run to `strain_max` (the paper's protocol).
    #[default]
    StrainMax,
    /// Stop once sigma_c is established (or at `strain_max`).
    Failure,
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
            until: Until::StrainMax,
            consolidation: None,
            start_ramp_strain: None,
        }
    }
}

impl CompressionParams {
    /// Check every field (finite and in range, [`crate::validate`]); the
    /// error names the first one out of range.
    pub fn validate(&self) -> Result<()> {
        check_noted(
            "wall_speed",
            self.wall_speed,
            Range::POSITIVE,
            "m/s (a speed: the top wall always moves down)",
        )?;
        check("strain_max", self.strain_max, Range::open_closed(0.0, 0.95))?;
        check_noted(
            "output_strain_interval",
            self.output_strain_interval,
            Range::open_closed(0.0, self.strain_max),
            "(at most strain_max)",
        )?;
        check(
            "bond_gap_ratio",
            self.bond_gap_ratio,
            Range::closed_open(0.0, 0.5),
        )?;
        check_each(
            "bond_stress_strains",
            &self.bond_stress_strains,
            Range::NON_NEGATIVE,
            "(values above strain_max are skipped)",
        )?;
        if let Some(r) = self.start_ramp_strain {
            check_noted(
                "start_ramp_strain",
                r,
                Range::open(0.0, self.strain_max),
                "(a strain below strain_max; leave it out for the paper's start at full speed)",
            )?;
        }
        if let Some(k) = &self.consolidation {
            check_noted(
                "consolidation.speed",
                k.speed,
                Range::at_least(self.wall_speed),
                "m/s (at least wall_speed: the platen speeds up after the failure)",
            )?;
            check_noted(
                "consolidation.ramp_strain",
                k.ramp_strain,
                Range::closed_open(0.0, self.strain_max),
                "(below strain_max)",
            )?;
            if self.until == Until::Failure {
                return Err(Error::Other(
                    "parameter `consolidation` needs until = \"strain_max\" (--until strain-max): \
                     a run stopped at the failure (until = \"failure\") has no consolidation to \
                     speed up"
                        .into(),
                ));
            }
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
    /// sigma_c: the drop must last this much strain (the stress stays below
    /// the peak): the release of a single bond, which recovers within a few
    /// 1e-3 of strain, is not the macroscopic collapse the paper calls
    /// failure (the choice is measured in docs/compression.md).
    pub drop_sustain_strain: f64,
    /// lambda: fit Eq. 8 up to this strain.
    pub lambda_strain_max: f64,
}

impl Default for AnalysisParams {
    fn default() -> Self {
        Self {
            drop_fraction: 0.05,
            drop_sustain_strain: 0.01,
            lambda_strain_max: 0.5,
        }
    }
}

impl AnalysisParams {
    /// The sigma_c rule's options with these values (the rest default).
    pub fn strength_options(&self) -> crate::analysis::strength::StrengthOptions {
        crate::analysis::strength::StrengthOptions {
            drop_fraction: self.drop_fraction,
            sustain_strain: self.drop_sustain_strain,
            ..Default::default()
        }
    }

    /// Check every field (finite and in range, [`crate::validate`]).
    pub fn validate(&self) -> Result<()> {
        check("drop_fraction", self.drop_fraction, Range::open(0.0, 1.0))?;
        check(
            "drop_sustain_strain",
            self.drop_sustain_strain,
            Range::NON_NEGATIVE,
        )?;
        check("lambda_strain_max", self.lambda_strain_max, Range::POSITIVE)
    }
}

/// Time-step factor of the compression experiment (the solver's general
/// default is 0.3): E and sigma_c do not change between 0.3 and 1.0, so 0.6
/// halves the cost of 0.3 and keeps a margin to the stability limit
/// (measured in docs/compression.md, "Loading and time step").
pub const COMPRESSION_DT_FACTOR: f64 = 0.6;

/// Overlap bound of the compression experiment's stability check, over the
/// smaller radius (the solver's general default is 0.5). A packing at
/// phi0 = 0.3 compressed to the paper's eps = 0.7 has a nominal phi of 1.0:
/// in the jamming regime the soft contacts (E_u) overlap by ~0.5 R, as the
/// paper notes (quasi-rigid limit lost), which is physics, not instability.
pub const COMPRESSION_MAX_OVERLAP: f64 = 1.0;

/// A loading protocol chosen by the accuracy it keeps (`--accuracy`), set
/// over the parameter file and under the individual flags. Measured in
/// validation/speed_accuracy.md (N = 2048, (0.3, 0.13), 2 realizations,
/// against the paper's protocol): `Fast` keeps the E tangent within 0.4 %
/// and the first-failure stress within 0.8 %, the sustained sigma_c within
/// 2.6 % (past the first failure the trajectory is chaotic: any change of
/// the protocol moves it by realization-like amounts), with 3.1x fewer
/// steps to failure and no lambda; the initial slope is 10-16 % low there
/// (the start-up transient of a faster platen). Across the paper's 13
/// state points (validation/sweeps/paper_fast.toml, 39 cases against the
/// paper's protocol) it holds where phi0 >= 0.25 (E tangent median 0.14 %,
/// max 5.6 %; first failure max 2.9 %) but not in the loose phi0 = 0.2
/// states, where 0.02 m/s is not quasi-static: E off by 8.6 % (median, to
/// 18 %), and the run says so ("not quasi-static", 8 of 9 cases); use
/// `Paper` there.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Accuracy {
    /// The paper's protocol: 0.01 m/s, dt factor 0.6, to `strain_max`.
    Paper,
    /// [`FAST_WALL_SPEED`], [`FAST_DT_FACTOR`], stopped at failure.
    Fast,
    /// The paper's wall speed until sigma_c is established, then a ramp to
    /// [`TWO_SPEED_CONSOLIDATION_SPEED`] to `strain_max`; time-step factor
    /// [`FAST_DT_FACTOR`]. E, sigma_c and lambda at every state point of
    /// the paper, phi0 = 0.2 included (the protocol of paper.toml in
    /// validation/sweeps/reproduction_fast.toml: against the paper's
    /// protocol, 78 cases, E tangent median 0.15 %, first failure 0.45 %,
    /// lambda 5.2 %; the scaling laws the same within their intervals).
    TwoSpeed,
}

/// Platen speed of [`Accuracy::TwoSpeed`] after sigma_c, m/s (lambda
/// within 1.9 % of a 0.005 m/s run at (0.3, 0.13),
/// accuracy_consolidation.toml).
pub const TWO_SPEED_CONSOLIDATION_SPEED: f64 = 0.2;

/// Wall speed of [`Accuracy::Fast`], m/s (0.05 m/s lowers E by 6-9 %).
pub const FAST_WALL_SPEED: f64 = 0.02;
/// Time-step factor of [`Accuracy::Fast`] (E within 0.1 % of 0.3-0.6's).
pub const FAST_DT_FACTOR: f64 = 0.9;

impl Accuracy {
    /// Set the protocol's wall speed, time-step factor and end rule.
    pub fn apply(self, p: &mut ExperimentParams) {
        let (speed, f, until) = match self {
            Accuracy::Paper => (
                CompressionParams::default().wall_speed,
                COMPRESSION_DT_FACTOR,
                Until::StrainMax,
            ),
            Accuracy::Fast => (FAST_WALL_SPEED, FAST_DT_FACTOR, Until::Failure),
            Accuracy::TwoSpeed => (
                CompressionParams::default().wall_speed,
                FAST_DT_FACTOR,
                Until::StrainMax,
            ),
        };
        if self == Accuracy::TwoSpeed {
            p.compression.consolidation = Some(Consolidation {
                speed: TWO_SPEED_CONSOLIDATION_SPEED,
                ramp_strain: CONSOLIDATION_RAMP_STRAIN,
            });
        }
        p.compression.wall_speed = speed;
        p.compression.until = until;
        p.solver.dt_factor = f;
        p.solver.dt = None;
    }
}

/// The solver parameters of the compression experiment: the solver's
/// defaults with [`COMPRESSION_DT_FACTOR`] and [`COMPRESSION_MAX_OVERLAP`].
pub fn compression_solver() -> SolverParams {
    SolverParams {
        dt_factor: COMPRESSION_DT_FACTOR,
        max_overlap_ratio: COMPRESSION_MAX_OVERLAP,
        ..SolverParams::default()
    }
}

/// Everything a compression run needs besides the packing.
///
/// Read through [`LEGACY_MATERIAL_KEYS`] (the layout before the laws had
/// their own sections), written in the layout of the module docs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Value")]
pub struct ExperimentParams {
    /// What is not a law's (the density).
    pub material: SpecimenMaterial,
    /// The contact law and its parameters (Table I).
    pub contact: ContactParams,
    /// The bond law and its parameters (Table I).
    pub bond: BondParams,
    /// Time step, damping, stability checks, threads.
    pub solver: SolverParams,
    /// Loading and outputs.
    pub compression: CompressionParams,
    /// Curve analysis.
    pub analysis: AnalysisParams,
}

impl Default for ExperimentParams {
    fn default() -> Self {
        Written::default().into()
    }
}

impl From<Written> for ExperimentParams {
    fn from(w: Written) -> Self {
        Self {
            material: w.material,
            contact: w.contact,
            bond: w.bond,
            solver: w.solver,
            compression: w.compression,
            analysis: w.analysis,
        }
    }
}

/// The sections as a file gives them, after [`translate_legacy`].
#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Written {
    material: SpecimenMaterial,
    contact: ContactParams,
    bond: BondParams,
    solver: SolverParams,
    compression: CompressionParams,
    analysis: AnalysisParams,
}

impl Default for Written {
    fn default() -> Self {
        Self {
            material: SpecimenMaterial::default(),
            contact: ContactParams::default(),
            bond: BondParams::default(),
            solver: compression_solver(),
            compression: CompressionParams::default(),
            analysis: AnalysisParams::default(),
        }
    }
}

impl TryFrom<Value> for ExperimentParams {
    type Error = String;
    /// From JSON (summaries, checkpoints, case records): a null is an
    /// absent key (an `Option` left out), then as from TOML.
    fn try_from(v: Value) -> std::result::Result<Self, String> {
        match json_to_toml(v) {
            Some(toml::Value::Table(t)) => Self::from_table(t),
            _ => Err("parameters must be a table".into()),
        }
    }
}

/// JSON as TOML, nulls dropped (TOML has none; every nullable parameter is
/// an `Option`, absent = `None`).
fn json_to_toml(v: Value) -> Option<toml::Value> {
    Some(match v {
        Value::Null => return None,
        Value::Bool(b) => toml::Value::Boolean(b),
        Value::Number(n) => match n.as_i64() {
            Some(i) => toml::Value::Integer(i),
            None => toml::Value::Float(n.as_f64()?),
        },
        Value::String(s) => toml::Value::String(s),
        Value::Array(a) => toml::Value::Array(a.into_iter().filter_map(json_to_toml).collect()),
        Value::Object(m) => toml::Value::Table(
            m.into_iter()
                .filter_map(|(k, v)| json_to_toml(v).map(|v| (k, v)))
                .collect(),
        ),
    })
}

/// The keys of the earlier `[material]` section that belong to a law:
/// (old key, section, key there).
pub const LEGACY_MATERIAL_KEYS: &[(&str, &str, &str)] = &[
    ("contact_modulus", "contact", "modulus"),
    ("contact_poisson", "contact", "poisson"),
    ("contact_kappa", "contact", "kappa"),
    ("friction", "contact", "friction"),
    ("coulomb_normal", "contact", "coulomb_normal"),
    ("restitution", "contact", "restitution"),
    ("bond_modulus", "bond", "modulus"),
    ("bond_poisson", "bond", "poisson"),
    ("bond_kappa", "bond", "kappa"),
    ("tensile_strength", "bond", "tensile_strength"),
    ("shear_strength", "bond", "shear_strength"),
    ("bond_radius_ratio", "bond", "radius_ratio"),
];

/// A dotted parameter path in the present layout: `material.bond_modulus`
/// becomes `bond.modulus`; any other path is returned as it is.
pub fn canonical_path(path: &str) -> String {
    if let Some(key) = path.strip_prefix("material.") {
        if let Some((_, sec, new)) = LEGACY_MATERIAL_KEYS.iter().find(|(old, _, _)| *old == key) {
            return format!("{sec}.{new}");
        }
    }
    path.to_string()
}

/// Move the law keys of an earlier `[material]` section into `[contact]`
/// and `[bond]` (a key given both ways is refused), and give a section
/// without `law` the default law. The earlier layout let the central
/// spring carry the parallel bond's keys and ignored them (and `smooth`
/// outside bpm): an old key the chosen law does not take, and `smooth =
/// false`, are dropped as they were ignored; written in the new layout
/// they are refused by name.
/// The error of `[bond]` or `[contact]` (tagged by `law`) with the key it
/// is at: such a section is read through serde's buffered content, whose
/// errors name only the section; reading it as its law's own parameters
/// names the key (`bond.modulus`). `None` when both read.
fn law_section_error(table: &toml::Table) -> Option<String> {
    fn probe<T: serde::de::DeserializeOwned>(t: toml::Table) -> std::result::Result<(), String> {
        serde_path_to_error::deserialize::<_, T>(toml::Value::Table(t))
            .map(|_| ())
            .map_err(|e| format!("{}: {}", e.path(), e.inner().message()))
    }
    for sec in ["bond", "contact"] {
        let Some(toml::Value::Table(t)) = table.get(sec) else {
            continue;
        };
        let mut t = t.clone();
        let law = t.remove("law");
        let law = law.as_ref().and_then(|l| l.as_str()).unwrap_or("");
        let read = match (sec, law) {
            ("bond", "pfc") => probe::<ParallelBondParams>(t),
            ("bond", "bpm") => probe::<BpmParams>(t),
            ("bond", "central") => probe::<CentralSpringParams>(t),
            ("contact", "linear") => probe::<LinearContactParams>(t),
            _ => continue,
        };
        if let Err(e) = read {
            let (key, why) = e.split_once(": ").unwrap_or(("?", e.as_str()));
            return Some(format!("`{sec}.{key}` (of `{sec}.law` = {law:?}): {why}"));
        }
    }
    None
}

fn translate_legacy(obj: &mut toml::Table) -> std::result::Result<(), String> {
    let mut moved: Vec<(&str, &str, &str, toml::Value)> = Vec::new();
    if let Some(toml::Value::Table(m)) = obj.get_mut("material") {
        for &(old, sec, new) in LEGACY_MATERIAL_KEYS {
            if let Some(x) = m.remove(old) {
                moved.push((old, sec, new, x));
            }
        }
    }
    for (sec, law) in [("contact", "linear"), ("bond", "pfc")] {
        let t = obj
            .entry(sec)
            .or_insert_with(|| toml::Value::Table(Default::default()));
        if let toml::Value::Table(t) = t {
            t.entry("law")
                .or_insert_with(|| toml::Value::String(law.into()));
        }
    }
    let bond_law = obj
        .get("bond")
        .and_then(|b| b.get("law"))
        .and_then(|l| l.as_str())
        .unwrap_or("pfc")
        .to_string();
    // the central spring's own keys, read off its parameter struct
    let central_keys = match toml::Value::try_from(CentralSpringParams::default()) {
        Ok(toml::Value::Table(t)) => t,
        _ => toml::Table::new(),
    };
    for (old, sec, new, x) in moved {
        if sec == "bond" && bond_law == "central" && !central_keys.contains_key(new) {
            continue;
        }
        let Some(toml::Value::Table(t)) = obj.get_mut(sec) else {
            return Err(format!("parameter `{sec}` must be a table"));
        };
        if t.contains_key(new) {
            return Err(format!(
                "parameter `material.{old}` (the earlier name) and `{sec}.{new}` are both \
                 given: keep `{sec}.{new}`"
            ));
        }
        t.insert(new.into(), x);
    }
    if bond_law != "bpm" {
        if let Some(toml::Value::Table(b)) = obj.get_mut("bond") {
            if b.get("smooth") == Some(&toml::Value::Boolean(false)) {
                b.remove("smooth");
            }
        }
    }
    Ok(())
}

impl ExperimentParams {
    /// Parse TOML text (any subset of the sections and keys; unknown keys
    /// are refused by name). A `[solver]` table that omits `dt_factor` (and
    /// `dt`) or `max_overlap_ratio` gets the experiment's values, not the
    /// solver's general ones.
    pub fn from_toml_str(text: &str) -> std::result::Result<Self, String> {
        let mut table: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
        if let Some(toml::Value::Table(solver)) = table.get_mut("solver") {
            if !solver.contains_key("dt_factor") && !solver.contains_key("dt") {
                solver.insert("dt_factor".into(), COMPRESSION_DT_FACTOR.into());
            }
            if !solver.contains_key("max_overlap_ratio") {
                solver.insert("max_overlap_ratio".into(), COMPRESSION_MAX_OVERLAP.into());
            }
        }
        Self::from_table(table)
    }

    /// From a parsed table, in either layout ([`LEGACY_MATERIAL_KEYS`]).
    fn from_table(mut table: toml::Table) -> std::result::Result<Self, String> {
        translate_legacy(&mut table)?;
        let w: Written =
            toml::Value::Table(table.clone())
                .try_into()
                .map_err(|e: toml::de::Error| {
                    // a tagged section's error names the section only ("in
                    // `bond`"): read it again as its law's keys to name the key
                    law_section_error(&table).unwrap_or_else(|| e.to_string())
                })?;
        Ok(w.into())
    }

    /// The dem layer's pooled view of these parameters, which the solver's
    /// builder checks and scales its energy floor with and a scene file
    /// writes: the density, the linear contact's parameters and the bond's
    /// [`BondParams::beam`].
    pub fn solver_material(&self) -> MaterialParams {
        MaterialParams::from_laws(
            self.contact.linear(),
            &self.bond.beam(),
            self.material.density,
        )
    }

    /// The number at a dotted parameter path ("bond.modulus", or the
    /// earlier "material.bond_modulus": [`canonical_path`]), defaults
    /// included; `None` where the path names no number.
    pub fn number_at(&self, path: &str) -> Option<f64> {
        let v = serde_json::to_value(self).ok()?;
        let mut at = &v;
        for k in canonical_path(path).split('.') {
            at = at.get(k)?;
        }
        at.as_f64()
    }

    /// Read a TOML file (see [`ExperimentParams::from_toml_str`]).
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_toml_str(&text).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            reason: format!("invalid parameter file: {e}"),
        })
    }

    /// Validate every section.
    pub fn validate(&self) -> Result<()> {
        self.material.validate()?;
        self.contact.validate()?;
        self.bond.validate()?;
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
        let p = ExperimentParams::from_toml_str(
            "[compression]\nwall_speed = 0.005\n[material]\nfriction = 0.3\n[solver]\nthreads = 1\n",
        )
        .unwrap();
        assert_eq!(p.solver.dt_factor, COMPRESSION_DT_FACTOR);
        assert_eq!(p.solver.max_overlap_ratio, COMPRESSION_MAX_OVERLAP);
        assert_eq!(p.solver.threads, 1);
        assert_eq!(
            ExperimentParams::from_toml_str("").unwrap(),
            ExperimentParams::default()
        );
        assert_eq!(p.compression.wall_speed, 0.005);
        assert_eq!(p.compression.strain_max, 0.7);
        assert_eq!(p.contact.linear().friction, 0.3);
        assert_eq!(p.bond.modulus(), 10e6);
    }

    /// Every key of the earlier `[material]` layout lands on its law's key:
    /// a value set the old way and the same value set the new way give the
    /// same parameters, and the written form is the new layout, which reads
    /// back to the same parameters.
    #[test]
    fn legacy_material_keys_translate_one_by_one() {
        let value = |key: &str| match key {
            "coulomb_normal" => "\"total\"".to_string(),
            "contact_poisson" | "bond_poisson" => "0.25".to_string(),
            "restitution" | "bond_radius_ratio" => "0.7".to_string(),
            _ => "3.5e5".to_string(),
        };
        for &(old, sec, new) in LEGACY_MATERIAL_KEYS {
            let v = value(old);
            let legacy = ExperimentParams::from_toml_str(&format!("[material]\n{old} = {v}\n"))
                .unwrap_or_else(|e| panic!("{old}: {e}"));
            let current = ExperimentParams::from_toml_str(&format!("[{sec}]\n{new} = {v}\n"))
                .unwrap_or_else(|e| panic!("{sec}.{new}: {e}"));
            assert_eq!(legacy, current, "{old} -> {sec}.{new}");
            assert_ne!(legacy, ExperimentParams::default(), "{old} changed nothing");
            assert_eq!(
                canonical_path(&format!("material.{old}")),
                format!("{sec}.{new}")
            );
            if old != "coulomb_normal" {
                let want: f64 = v.parse().unwrap();
                assert_eq!(legacy.number_at(&format!("material.{old}")), Some(want));
                assert_eq!(legacy.number_at(&format!("{sec}.{new}")), Some(want));
            }
            let written = toml::to_string(&legacy).unwrap();
            assert!(!written.contains(old) || old == new, "{written}");
            assert_eq!(ExperimentParams::from_toml_str(&written).unwrap(), legacy);
            let json = serde_json::to_string(&legacy).unwrap();
            assert_eq!(
                serde_json::from_str::<ExperimentParams>(&json).unwrap(),
                legacy
            );
        }
        assert_eq!(canonical_path("material.density"), "material.density");
        assert_eq!(
            canonical_path("compression.wall_speed"),
            "compression.wall_speed"
        );
    }

    #[test]
    fn laws_take_their_own_keys_and_refuse_others() {
        let p = ExperimentParams::from_toml_str(
            "[bond]\nlaw = \"bpm\"\nsmooth = true\nmodulus = 2e7\n[contact]\nfriction = 0.4\n",
        )
        .unwrap();
        let BondParams::Bpm(b) = p.bond else {
            panic!("{:?}", p.bond)
        };
        assert!(b.smooth);
        assert_eq!(b.modulus, 2e7);
        assert_eq!(p.contact.linear().friction, 0.4);
        // a key the chosen law does not take, written the new way: refused by name
        let e =
            ExperimentParams::from_toml_str("[bond]\nlaw = \"central\"\ntensile_strength = 1e5\n")
                .unwrap_err();
        assert!(e.contains("tensile_strength"), "{e}");
        let e =
            ExperimentParams::from_toml_str("[bond]\nlaw = \"pfc\"\nsmooth = true\n").unwrap_err();
        assert!(e.contains("smooth"), "{e}");
        let e = ExperimentParams::from_toml_str("[bond]\nlaw = \"beam\"\n").unwrap_err();
        assert!(e.contains("beam"), "{e}");
        // the earlier layout: the central spring ignored the strengths, and
        // every law carried smooth = false
        let p = ExperimentParams::from_toml_str(
            "[material]\ntensile_strength = 1e5\nbond_modulus = 3e6\n[bond]\nlaw = \"central\"\nsmooth = false\n",
        )
        .unwrap();
        assert_eq!(
            p.bond,
            BondParams::Central(CentralSpringParams {
                modulus: 3e6,
                ..Default::default()
            })
        );
        // one key given both ways: refused, naming both
        let e = ExperimentParams::from_toml_str(
            "[material]\nbond_modulus = 3e6\n[bond]\nmodulus = 4e6\n",
        )
        .unwrap_err();
        assert!(
            e.contains("material.bond_modulus") && e.contains("bond.modulus"),
            "{e}"
        );
        // out of range: the law's key is named
        let mut p = ExperimentParams::default();
        p.contact.linear_mut().restitution = 0.0;
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("contact.restitution"), "{e}");
    }

    #[test]
    fn changing_the_bond_law_keeps_the_shared_keys() {
        let p = ExperimentParams::from_toml_str(
            "[bond]\nmodulus = 2e7\ntensile_strength = 5e5\nradius_ratio = 0.4\n",
        )
        .unwrap();
        let bpm = p.bond.with_law(BondLawKind::Bpm);
        assert_eq!(bpm.beam(), p.bond.beam());
        let central = bpm.with_law(BondLawKind::Central);
        assert_eq!((central.modulus(), central.radius_ratio()), (2e7, 0.4));
        assert_eq!(central.strengths(), None);
        assert_eq!(bpm.strengths(), Some((5e5, 1e6)));
    }

    #[test]
    fn unknown_key_is_named() {
        let e = ExperimentParams::from_toml_str("[compression]\nwall_sped = 1.0\n").unwrap_err();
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
