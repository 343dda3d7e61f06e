//! The critical time scale of the system, from which dt = f t_c.

use super::System;
use crate::dem::laws::{BondLaw, ContactLaw, PairKind};

impl<C: ContactLaw, B: BondLaw> System<C, B> {
    /// The smallest of sqrt(m / sum k) and sqrt(I / sum k_rot) over the
    /// particles, s. sum k counts each bond's normal stiffness plus the
    /// contact normal stiffness in parallel (it acts once the pair touches),
    /// and every other listed neighbour's contact stiffness; a particle with
    /// none counts one wall contact (the stiffest contact it can meet).
    /// sum k_rot counts each bond's rotational stiffness (max of kn_b I,
    /// ks_b J) and the shear springs (bond + contact) times the lever |b|^2.
    pub fn critical_time_scale(&self) -> f64 {
        let n = self.state.len();
        let mut kt = vec![0.0; n];
        let mut kr = vec![0.0; n];
        let mut add = |i: usize, ktr: f64, krot: f64| {
            kt[i] += ktr;
            kr[i] += krot;
        };
        let st = &self.state;
        for b in &self.bonds {
            let (i, j) = (b.i as usize, b.j as usize);
            let sb = self.bond_law.stiffness(&b.state);
            let sc = self
                .contact_law
                .stiffness(PairKind::SphereSphere, st.radius[i], st.radius[j]);
            let kshear = sb.shear + sc.shear;
            add(
                i,
                sb.normal + sc.normal,
                sb.rotation + kshear * st.radius[i].powi(2),
            );
            add(
                j,
                sb.normal + sc.normal,
                sb.rotation + kshear * st.radius[j].powi(2),
            );
        }
        for &(i, j) in self.neighbors.pairs() {
            let (i, j) = (i as usize, j as usize);
            let bonded = self
                .bonds
                .binary_search_by(|b| (b.i as usize, b.j as usize).cmp(&(i, j)))
                .is_ok();
            if bonded {
                continue;
            }
            let sc = self
                .contact_law
                .stiffness(PairKind::SphereSphere, st.radius[i], st.radius[j]);
            add(i, sc.normal, sc.shear * st.radius[i].powi(2));
            add(j, sc.normal, sc.shear * st.radius[j].powi(2));
        }
        let mut t = f64::INFINITY;
        for i in 0..n {
            let (mut ktr, mut krot) = (kt[i], kr[i]);
            if ktr == 0.0 {
                let sc = self
                    .contact_law
                    .stiffness(PairKind::SphereWall, st.radius[i], 0.0);
                ktr = sc.normal;
                krot = sc.shear * st.radius[i].powi(2);
            }
            t = t.min((st.mass[i] / ktr).sqrt());
            if krot > 0.0 {
                t = t.min((st.inertia[i] / krot).sqrt());
            }
        }
        t
    }
}
