//! The small-strain stiffness of a bond law, and the geometry of its
//! failure rule: what the static solve needs from a law that the explicit
//! solver integrates incrementally.
//!
//! Only laws whose small-strain form is written down here can be solved
//! statically; the others are refused by name (see [`LinearBond`]).

use crate::dem::laws::parallel_bond::ParallelBondState;
use crate::dem::laws::{BondLaw, ParallelBond};

/// Stiffnesses of one bond about its stress-free state and the constants of
/// the paper's Eqs. 4-5.
///
/// The loads on body 2, for a relative displacement dU of the contact point
/// and a relative rotation dTheta (body 2 minus body 1), are
/// F = -(normal n n^T + shear (1 - n n^T)) dU and
/// M = -(twist n n^T + bending (1 - n n^T)) dTheta.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BondSpring {
    /// kn_b A, N/m.
    pub normal: f64,
    /// ks_b A, N/m.
    pub shear: f64,
    /// ks_b J, N m/rad.
    pub twist: f64,
    /// kn_b I, N m/rad.
    pub bending: f64,
    /// 1 / A, 1/m^2.
    pub inv_area: f64,
    /// r_b / I, 1/m^3.
    pub rb_over_i: f64,
    /// r_b / J, 1/m^3.
    pub rb_over_j: f64,
    /// sigma_t, Pa.
    pub tensile_strength: f64,
    /// sigma_s, Pa.
    pub shear_strength: f64,
}

impl BondSpring {
    /// Eq. 4, sigma_t,max = -N/A + |Mb| r_b / I (tension positive), Pa, for
    /// the normal force N (compression positive) and the bending moment's norm.
    pub fn sigma_t_max(&self, normal_force: f64, bending: f64) -> f64 {
        -normal_force * self.inv_area + bending * self.rb_over_i
    }
    /// Eq. 5, tau_max = |Fs| / A + |Mt| r_b / J, Pa.
    pub fn sigma_s_max(&self, shear: f64, twist: f64) -> f64 {
        shear * self.inv_area + twist * self.rb_over_j
    }
}

/// A bond law with a small-strain stiffness about its creation state.
pub trait LinearBond: BondLaw {
    /// The law's name in refusals and outputs.
    const NAME: &'static str;
    /// The springs of one bond.
    fn spring(&self, state: &Self::State) -> BondSpring;
}

/// The PFC parallel bond: its increments are exactly linear in dU and
/// dTheta (`src/dem/laws/parallel_bond.rs`), so the small-strain form is the
/// law itself with the contact plane held fixed.
impl LinearBond for ParallelBond {
    const NAME: &'static str = "pfc";
    fn spring(&self, s: &ParallelBondState) -> BondSpring {
        let g = &s.geometry;
        BondSpring {
            normal: g.kn * g.area,
            shear: g.ks * g.area,
            twist: g.ks * g.polar,
            bending: g.kn * g.inertia,
            inv_area: g.inv_area,
            rb_over_i: g.rb_over_i,
            rb_over_j: g.rb_over_j,
            tensile_strength: self.tensile_strength,
            shear_strength: self.shear_strength,
        }
    }
}
