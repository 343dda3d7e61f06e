//! Material and solver parameters: plain data with serde, defaults equal to
//! the paper's Table I (Gaume et al. 2017), validated before use.

use crate::error::{Error, Result};
use crate::validate::{Range, check, check_opt};
use serde::{Deserialize, Serialize};

pub use crate::dem::laws::CoulombNormal;
use crate::dem::laws::{
    BpmParams, CentralSpringParams, LinearContactParams, POISSON, ParallelBondParams, RADIUS_RATIO,
};

/// Material of the contact (unbonded) and bonded parts, SI units.
///
/// Every field has a default (Table I), so a JSON/TOML object may give any
/// subset. `contact_kappa`/`bond_kappa` are the stiffness ratios kn/ks; when
/// absent they follow from the Poisson ratio as `kappa = 2 (1 + nu)` (E/G of
/// an isotropic beam), 2.6 at nu = 0.3.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MaterialParams {
    /// E_u: contact (unbonded) Young's modulus, Pa. Table I: 10 MPa.
    pub contact_modulus: f64,
    /// nu_u: contact Poisson ratio (only used for kappa when `contact_kappa` is absent).
    pub contact_poisson: f64,
    /// kappa = kn/ks of the contact; `None` -> 2 (1 + nu_u).
    pub contact_kappa: Option<f64>,
    /// mu_u: Coulomb friction coefficient.
    pub friction: f64,
    /// The normal force of the Coulomb bound (see [`CoulombNormal`]).
    pub coulomb_normal: CoulombNormal,
    /// e_u: normal restitution coefficient, in (0, 1]; 1 switches the dashpot off.
    pub restitution: f64,
    /// E_b: bond Young's modulus, Pa. Table I: 10 MPa.
    pub bond_modulus: f64,
    /// nu_b: bond Poisson ratio (only used for kappa when `bond_kappa` is absent).
    pub bond_poisson: f64,
    /// kappa_b = kn_b/ks_b of the bond; `None` -> 2 (1 + nu_b).
    pub bond_kappa: Option<f64>,
    /// sigma_t: bond tensile strength, Pa. Table I: 1 MPa.
    pub tensile_strength: f64,
    /// sigma_s: bond shear strength, Pa. Table I: 1 MPa.
    pub shear_strength: f64,
    /// lambda: bond radius over the smaller sphere radius, r_b = lambda min(R1, R2). Table I: 0.5.
    pub bond_radius_ratio: f64,
    /// Particle density, kg/m^3 (default for particles that give none). Paper: 10000.
    pub density: f64,
}

impl Default for MaterialParams {
    fn default() -> Self {
        Self {
            contact_modulus: 10e6,
            contact_poisson: 0.3,
            contact_kappa: None,
            friction: 0.2,
            coulomb_normal: CoulombNormal::Elastic,
            restitution: 0.1,
            bond_modulus: 10e6,
            bond_poisson: 0.3,
            bond_kappa: None,
            tensile_strength: 1e6,
            shear_strength: 1e6,
            bond_radius_ratio: 0.5,
            density: 10000.0,
        }
    }
}

impl MaterialParams {
    /// kn/ks of the contact.
    pub fn contact_kappa(&self) -> f64 {
        self.linear_contact().kappa()
    }
    /// kn_b/ks_b of the bond.
    pub fn bond_kappa(&self) -> f64 {
        self.parallel_bond().kappa()
    }

    /// Damping ratio of the normal dashpot, beta = -ln e / sqrt(pi^2 + ln^2 e).
    pub fn damping_ratio(&self) -> f64 {
        self.linear_contact().damping_ratio()
    }

    /// Check every field (finite and in range, [`crate::validate`]); the
    /// error names the first one out of range.
    pub fn validate(&self) -> Result<()> {
        check("contact_modulus", self.contact_modulus, Range::POSITIVE)?;
        check("bond_modulus", self.bond_modulus, Range::POSITIVE)?;
        check("tensile_strength", self.tensile_strength, Range::POSITIVE)?;
        check("shear_strength", self.shear_strength, Range::POSITIVE)?;
        check("density", self.density, Range::POSITIVE)?;
        check("contact_poisson", self.contact_poisson, POISSON)?;
        check("bond_poisson", self.bond_poisson, POISSON)?;
        check_opt("contact_kappa", self.contact_kappa, Range::POSITIVE)?;
        check_opt("bond_kappa", self.bond_kappa, Range::POSITIVE)?;
        check("friction", self.friction, Range::NON_NEGATIVE)?;
        check(
            "restitution",
            self.restitution,
            Range::open_closed(0.0, 1.0),
        )?;
        check("bond_radius_ratio", self.bond_radius_ratio, RADIUS_RATIO)?;
        Ok(())
    }

    /// The pooled view of a linear contact, a parallel bond and a density
    /// (the inverse of [`MaterialParams::linear_contact`] and
    /// [`MaterialParams::parallel_bond`]).
    pub fn from_laws(c: &LinearContactParams, b: &ParallelBondParams, density: f64) -> Self {
        Self {
            contact_modulus: c.modulus,
            contact_poisson: c.poisson,
            contact_kappa: c.kappa,
            friction: c.friction,
            coulomb_normal: c.coulomb_normal,
            restitution: c.restitution,
            bond_modulus: b.modulus,
            bond_poisson: b.poisson,
            bond_kappa: b.kappa,
            tensile_strength: b.tensile_strength,
            shear_strength: b.shear_strength,
            bond_radius_ratio: b.radius_ratio,
            density,
        }
    }

    /// The linear contact's parameters.
    pub fn linear_contact(&self) -> LinearContactParams {
        LinearContactParams {
            modulus: self.contact_modulus,
            poisson: self.contact_poisson,
            kappa: self.contact_kappa,
            friction: self.friction,
            coulomb_normal: self.coulomb_normal,
            restitution: self.restitution,
        }
    }

    /// The parallel bond's parameters.
    pub fn parallel_bond(&self) -> ParallelBondParams {
        ParallelBondParams {
            modulus: self.bond_modulus,
            poisson: self.bond_poisson,
            kappa: self.bond_kappa,
            tensile_strength: self.tensile_strength,
            shear_strength: self.shear_strength,
            radius_ratio: self.bond_radius_ratio,
        }
    }

    /// The bpm/rotational bond's parameters (the parallel bond's, with `smooth`).
    pub fn bpm(&self, smooth: bool) -> BpmParams {
        BpmParams::of_beam(&self.parallel_bond(), smooth)
    }

    /// The central spring's parameters.
    pub fn central_spring(&self) -> CentralSpringParams {
        CentralSpringParams {
            modulus: self.bond_modulus,
            radius_ratio: self.bond_radius_ratio,
        }
    }
}

/// Default time-step factor f in dt = f min(sqrt(m / sum k), sqrt(I / sum k_rot)).
///
/// Why 0.3. Theory: sum k over a particle's springs bounds the largest
/// eigenfrequency (Gershgorin) by w_max^2 <= 2 sum k / m, so the undamped
/// Verlet limit w_max dt < 2 holds for f < sqrt(2) = 1.41 whatever the
/// network; the dashpot at e = 0.1 lowers it by sqrt(1 + beta^2) - beta = 0.57,
/// to f < 0.81 *if every counted spring acts*. The estimate counts, for each
/// bond, the bond and the parallel contact (4x stiffer at Table I), most of
/// which are open at the start, so the measured limit of a loose bonded
/// packing (`tests/suite/dem_stability.rs`, 300 spheres, Table I, walls) lies
/// between 1.7 and 2.0. Under compression new contacts (each 4 kn_b A) can
/// raise sum k about 2.6-fold above the estimate made at build, lowering the
/// limit to ~1.1 (and to ~0.6 with the dashpot bound). 0.3 keeps a factor 2
/// below that worst case, and its frequency error (w dt)^2/24 is < 0.2 % in
/// the vibration tests.
pub const DEFAULT_DT_FACTOR: f64 = 0.3;

/// Numerical parameters of the solver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverParams {
    /// f in dt = f min over particles of sqrt(m / sum k) and sqrt(I / sum k_rot).
    pub dt_factor: f64,
    /// Explicit time step in s; overrides `dt_factor` when given.
    pub dt: Option<f64>,
    /// Cundall local damping coefficient alpha in [0, 1): each force/torque
    /// component is reduced by alpha |F| sign(v). 0 (off) by default.
    pub local_damping: f64,
    /// Verlet skin of the contact neighbour list, as a fraction of the largest radius.
    pub skin_ratio: f64,
    /// Stability: largest allowed overlap over the smaller radius of the pair.
    pub max_overlap_ratio: f64,
    /// Stability: steps between energy-budget checks (0 = off).
    pub energy_check_interval: u64,
    /// Stability: mechanical energy may not exceed this factor times
    /// (initial energy + energy put in by walls, external forces and prescribed motion).
    pub energy_growth_factor: f64,
    /// Rayon threads for this system (0 = the ambient pool). Results do not
    /// depend on it.
    pub threads: usize,
}

impl Default for SolverParams {
    fn default() -> Self {
        Self {
            dt_factor: DEFAULT_DT_FACTOR,
            dt: None,
            local_damping: 0.0,
            skin_ratio: 0.3,
            max_overlap_ratio: 0.5,
            energy_check_interval: 10,
            energy_growth_factor: 2.0,
            threads: 0,
        }
    }
}

/// The most threads a system may ask for (`solver.threads`, `--threads`).
/// Results do not depend on the count, threads beyond the cores only slow
/// a run down, and each one is an OS thread with its own stack: 100000
/// hung the start (and SIGTERM with it). 1024 is above the cores of any
/// one machine this runs on, and fixed, so a parameter file that works on
/// one machine is accepted on another.
pub const MAX_THREADS: usize = 1024;

impl SolverParams {
    /// Check every field (finite and in range, [`crate::validate`]); the
    /// error names the first one out of range.
    pub fn validate(&self) -> Result<()> {
        check("dt_factor", self.dt_factor, Range::POSITIVE)?;
        check_opt("dt", self.dt, Range::POSITIVE)?;
        check(
            "local_damping",
            self.local_damping,
            Range::closed_open(0.0, 1.0),
        )?;
        check("skin_ratio", self.skin_ratio, Range::open_closed(0.0, 2.0))?;
        check(
            "max_overlap_ratio",
            self.max_overlap_ratio,
            Range::open_closed(0.0, 2.0),
        )?;
        check(
            "energy_growth_factor",
            self.energy_growth_factor,
            Range::at_least(1.0),
        )?;
        if self.threads > MAX_THREADS {
            return Err(Error::invalid(
                "solver.threads",
                self.threads,
                format!("[0, {MAX_THREADS}] (0 = all cores)"),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_table_one() {
        let m = MaterialParams::default();
        m.validate().unwrap();
        assert!((m.contact_kappa() - 2.6).abs() < 1e-12);
        assert!((m.damping_ratio() - 0.591155).abs() < 1e-6);
        SolverParams::default().validate().unwrap();
    }
}
