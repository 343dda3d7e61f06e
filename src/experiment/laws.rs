//! The run-time choice of bond law ([`BondLawKind`]) and the static type the
//! solver is generic over: [`AnySpecimen`] holds a specimen with the law
//! `params.bond.law()` names, so the pipeline ([`super::pipeline`]), the
//! peers' export and the command line need no generics; inside the crate,
//! `with_specimen!` runs generic code on whichever specimen it holds.

use super::compression::Schedule;
use super::params::{BondLawKind, BondParams, CompressionParams, ExperimentParams};
use super::setup::{Specimen, SpecimenInfo, prepare_with};
use crate::dem::laws::{BpmRotational, CentralSpring, ParallelBond};
use crate::error::Result;
use crate::shs::Packing;

/// A prepared specimen with one of the native bond laws.
pub enum AnySpecimen {
    /// PFC parallel bond (the paper's).
    Pfc(Specimen<ParallelBond>),
    /// LAMMPS bpm/rotational.
    Bpm(Specimen<BpmRotational>),
    /// Harmonic central spring.
    Central(Specimen<CentralSpring>),
}

/// Evaluate `$body` with `$spec` bound to the specimen inside an
/// [`AnySpecimen`] (by value, reference or mutable reference, as `$any`
/// is given), whatever its bond law: each arm is the same generic code.
macro_rules! with_specimen {
    ($any:expr, $spec:ident => $body:expr) => {
        match $any {
            $crate::experiment::AnySpecimen::Pfc($spec) => $body,
            $crate::experiment::AnySpecimen::Bpm($spec) => $body,
            $crate::experiment::AnySpecimen::Central($spec) => $body,
        }
    };
}
pub(crate) use with_specimen;

impl AnySpecimen {
    /// Build the specimen of `packing` with the bond law `params.bond`
    /// selects, made from its parameters (see [`prepare_with`]).
    pub fn prepare(packing: &Packing, params: &ExperimentParams) -> Result<Self> {
        Ok(match &params.bond {
            BondParams::Pfc(p) => {
                Self::Pfc(prepare_with(packing, params, ParallelBond::from_params(p))?)
            }
            BondParams::Bpm(p) => Self::Bpm(prepare_with(
                packing,
                params,
                BpmRotational::from_params(p),
            )?),
            BondParams::Central(p) => Self::Central(prepare_with(
                packing,
                params,
                CentralSpring::from_params(p),
            )?),
        })
    }

    /// Which law it runs.
    pub fn law(&self) -> BondLawKind {
        match self {
            Self::Pfc(_) => BondLawKind::Pfc,
            Self::Bpm(_) => BondLawKind::Bpm,
            Self::Central(_) => BondLawKind::Central,
        }
    }

    /// Its initial descriptors.
    pub fn info(&self) -> &SpecimenInfo {
        with_specimen!(self, s => &s.info)
    }

    /// The step and row schedule of `protocol` on it.
    pub fn schedule(&self, protocol: &CompressionParams) -> Schedule {
        with_specimen!(self, s => Schedule::of(s, protocol))
    }
}
