//! The readings the report fits, their normalizations and verdicts, the
//! abscissae, and the paper's values they are compared with.

use crate::experiment::summary::{PAPER_E_FIT, PAPER_SIGMA_C_FIT};
use crate::sweep::Measured;

/// R^2 of the paper's E fit (Fig. 8a) and of its sigma_c fit (Fig. 8b).
pub const PAPER_E_R2: f64 = 0.96;
pub const PAPER_SIGMA_C_R2: f64 = 0.94;
/// The paper's plasticity index, lambda ~ 0.5 (Sec. IV E).
pub const PAPER_LAMBDA: f64 = 0.5;

/// E or sigma_c.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    Modulus,
    Strength,
}

impl Quantity {
    /// The paper's (prefactor, exponent, R^2).
    pub fn paper(self) -> (f64, f64, f64) {
        match self {
            Quantity::Modulus => (PAPER_E_FIT.0, PAPER_E_FIT.1, PAPER_E_R2),
            Quantity::Strength => (PAPER_SIGMA_C_FIT.0, PAPER_SIGMA_C_FIT.1, PAPER_SIGMA_C_R2),
        }
    }

    /// The normalized symbol, e.g. "E/E_b".
    pub fn normalized(self) -> &'static str {
        match self {
            Quantity::Modulus => "E/E_b",
            Quantity::Strength => "sigma_c/sigma_t",
        }
    }

    /// Names of the fit's prefactor and exponent in the paper.
    pub fn symbols(self) -> (&'static str, &'static str) {
        match self {
            Quantity::Modulus => ("a", "mu"),
            Quantity::Strength => ("b", "alpha"),
        }
    }

    /// The verdict that qualifies a reading as the paper's quantity.
    pub fn verdict_name(self) -> &'static str {
        match self {
            Quantity::Modulus => "elastic_regime",
            Quantity::Strength => "collapse_before_densification",
        }
    }

    pub fn verdict(self, m: &Measured) -> bool {
        match self {
            Quantity::Modulus => m.elastic_regime,
            Quantity::Strength => m.collapse_before_densification,
        }
    }

    /// The normalizing material constant, Pa (E_b or sigma_t).
    pub fn scale(self, m: &Measured) -> f64 {
        match self {
            Quantity::Modulus => m.bond_modulus,
            Quantity::Strength => m.tensile_strength,
        }
    }

    /// The paper's fit at the case's nu_c0, Pa.
    pub fn paper_fit_at(self, m: &Measured) -> f64 {
        let (a, e, _) = self.paper();
        a * self.scale(m) * m.nu_c0.powf(e)
    }
}

/// One reading of E or sigma_c.
#[derive(Debug, Clone, Copy)]
pub struct Reading {
    pub quantity: Quantity,
    /// Its name in record.json's terms ("tangent", "sustained", ...).
    pub name: &'static str,
    /// The value, Pa.
    pub value: fn(&Measured) -> Option<f64>,
}

impl Reading {
    /// value / (E_b or sigma_t).
    pub fn normalized(&self, m: &Measured) -> Option<f64> {
        (self.value)(m).map(|v| v / self.quantity.scale(m))
    }

    /// value / the paper's fit at the case's nu_c0.
    pub fn over_paper_fit(&self, m: &Measured) -> Option<f64> {
        (self.value)(m).map(|v| v / self.quantity.paper_fit_at(m))
    }

    /// "E tangent", "sigma_c sustained".
    pub fn title(&self) -> String {
        match self.quantity {
            Quantity::Modulus => format!("E {}", self.name),
            Quantity::Strength => format!("sigma_c {}", self.name),
        }
    }
}

/// The E readings, the default first.
pub const E_READINGS: [Reading; 3] = [
    Reading {
        quantity: Quantity::Modulus,
        name: "tangent",
        value: |m| m.e_tangent,
    },
    Reading {
        quantity: Quantity::Modulus,
        name: "secant",
        value: |m| m.e_secant,
    },
    Reading {
        quantity: Quantity::Modulus,
        name: "initial",
        value: |m| m.e_initial,
    },
];

/// The sigma_c readings, the default first.
pub const SIGMA_READINGS: [Reading; 3] = [
    Reading {
        quantity: Quantity::Strength,
        name: "sustained",
        value: |m| m.sigma_c_sustained.map(|p| p.stress),
    },
    Reading {
        quantity: Quantity::Strength,
        name: "first_drop",
        value: |m| m.sigma_c_first_drop.map(|p| p.stress),
    },
    Reading {
        quantity: Quantity::Strength,
        name: "first_failure",
        value: |m| m.first_failure.map(|p| p.stress),
    },
];

/// The default E (tangent) and sigma_c (sustained).
pub const E_DEFAULT: Reading = E_READINGS[0];
pub const SIGMA_DEFAULT: Reading = SIGMA_READINGS[0];

/// An abscissa of the scaling fits.
#[derive(Debug, Clone, Copy)]
pub struct Abscissa {
    /// record.json's field name.
    pub name: &'static str,
    /// What it is, for the report.
    pub meaning: &'static str,
    pub value: fn(&Measured) -> f64,
}

/// nu_c0 (the default: z_c0 phi0 from the platens), then the variants.
pub const ABSCISSAE: [Abscissa; 3] = [
    Abscissa {
        name: "nu_c0",
        meaning: "z_c0 phi0_wall (DEM bonds, phi0 from the platens)",
        value: |m| m.nu_c0,
    },
    Abscissa {
        name: "nu_c0_nominal",
        meaning: "z_c0 phi0_nominal (DEM bonds, the packing's phi)",
        value: |m| m.nu_c0_nominal,
    },
    Abscissa {
        name: "nu_c0_shs",
        meaning: "z_c(SHS) phi0_nominal (the packing's exact contacts)",
        value: |m| m.nu_c0_shs,
    },
];
