//! The run-time choice of bond law ([`BondLawKind`]) turned into the static
//! type the solver is generic over: code that runs an experiment implements
//! [`WithBondLaw`] once and [`dispatch`] calls it with the chosen law.

use super::params::{BondLawKind, ExperimentParams};
use crate::dem::laws::{BondLaw, BpmRotational, CentralSpring, ParallelBond};

/// Something to do with a bond law of any type.
pub trait WithBondLaw {
    /// What it returns.
    type Output;
    /// Do it with `bond`.
    fn run<B: BondLaw + 'static>(self, bond: B) -> Self::Output;
}

/// Call `v` with the bond law `params.bond` selects, built from `params.material`.
pub fn dispatch<V: WithBondLaw>(params: &ExperimentParams, v: V) -> V::Output {
    let m = &params.material;
    match params.bond.law {
        BondLawKind::Pfc => v.run(ParallelBond::new(m)),
        BondLawKind::Central => v.run(CentralSpring::new(m)),
        BondLawKind::Bpm => v.run(BpmRotational::new(m, params.bond.smooth)),
    }
}
