//! Other countings of nu_c0 = z_c0 phi0, to test whether the paper's
//! prefactors differ from ours by how nu_c0 is counted (one factor k on
//! nu_c0 maps both our laws onto the paper's if k ~ 1.25-1.28:
//! `validation/prefactor_gap.md`, section 6).
//!
//! Each counting is a ratio k = nu(counting) / nu_c0 on one specimen, where
//! nu_c0 = (2 bonds / N) (N V / (A H0)) is this tool's (`SpecimenInfo`).

use super::setup::{Member, Specimen};
use crate::dem::laws::{BondLaw, ContactLaw};
use serde::Serialize;

/// The k-core of a graph on `n` vertices: every vertex left has at least
/// `k` neighbours among those left (vertices of lower degree removed until
/// none is). Returns the vertices kept.
pub fn k_core(n: usize, edges: &[(usize, usize)], k: usize) -> Vec<bool> {
    let mut adj = vec![Vec::new(); n];
    for &(i, j) in edges {
        adj[i].push(j);
        adj[j].push(i);
    }
    let mut deg: Vec<usize> = adj.iter().map(Vec::len).collect();
    let mut keep = vec![true; n];
    let mut stack: Vec<usize> = (0..n).filter(|&i| deg[i] < k).collect();
    for &i in &stack {
        keep[i] = false;
    }
    while let Some(i) = stack.pop() {
        for &j in &adj[i] {
            if keep[j] {
                deg[j] -= 1;
                if deg[j] < k {
                    keep[j] = false;
                    stack.push(j);
                }
            }
        }
    }
    keep
}

/// The vertices of the connected components that hold a vertex of both
/// `a` and `b` (the bonded clusters that span the platens).
pub fn spanning(n: usize, edges: &[(usize, usize)], a: &[bool], b: &[bool]) -> Vec<bool> {
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for &(i, j) in edges {
        let (x, y) = (root(&mut parent, i), root(&mut parent, j));
        if x != y {
            parent[x.max(y)] = x.min(y);
        }
    }
    let (mut ha, mut hb) = (vec![false; n], vec![false; n]);
    for i in 0..n {
        let r = root(&mut parent, i);
        ha[r] |= a[i];
        hb[r] |= b[i];
    }
    (0..n)
        .map(|i| {
            let r = root(&mut parent, i);
            ha[r] && hb[r]
        })
        .collect()
}

/// z over a subset: 2 (bonds with both ends kept) / (spheres kept), and
/// the fraction of the spheres kept.
fn z_over(keep: &[bool], edges: &[(usize, usize)]) -> (f64, f64) {
    let n = keep.iter().filter(|&&k| k).count();
    let b = edges.iter().filter(|&&(i, j)| keep[i] && keep[j]).count();
    if n == 0 {
        return (0.0, 0.0);
    }
    (2.0 * b as f64 / n as f64, n as f64 / keep.len() as f64)
}

/// The countings of one specimen, each as k = nu / nu_c0.
#[derive(Debug, Clone, Serialize)]
pub struct Countings {
    pub nu_c0: f64,
    pub z_c0: f64,
    pub phi0: f64,
    /// z over the spanning bonded cluster's spheres, phi0 kept.
    pub k_spanning_z: f64,
    /// z and phi both over the spanning cluster's spheres.
    pub k_spanning_z_phi: f64,
    /// z over the bond network's 2-core (no dangling ends), phi0 kept.
    pub k_2core: f64,
    /// z over the 3-core, phi0 kept.
    pub k_3core: f64,
    /// z over the free spheres (the grips' layers left out), phi0 kept.
    pub k_free_z: f64,
    /// phi over the walls' gap A (H0 + 2R) (grip: the walls sit R beyond
    /// the cut), z_c0 kept.
    pub k_walls_phi: f64,
    /// The SHS packing's exact contacts (periodic in z) for z.
    pub k_shs_z: f64,
    /// Fractions of the spheres in the spanning cluster, the 2- and 3-core.
    pub frac_spanning: f64,
    pub frac_2core: f64,
    pub frac_3core: f64,
}

/// Measure the countings on a prepared specimen.
pub fn countings<B: BondLaw, C: ContactLaw>(s: &Specimen<B, C>) -> Countings {
    let info = &s.info;
    let n = info.n;
    let edges: Vec<(usize, usize)> = s
        .sim
        .bonds()
        .map(|b| (b.i as usize, b.j as usize))
        .collect();
    // the layers the spanning test uses: the grips, or the extreme layers
    let z: Vec<f64> = s.sim.state().position.iter().map(|p| p.z).collect();
    let (zmin, zmax) = z.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, &v| {
        (a.0.min(v), a.1.max(v))
    });
    let r = info.radius;
    let grip = s.member.iter().any(|m| *m != Member::Free);
    let bottom: Vec<bool> = (0..n)
        .map(|i| {
            if grip {
                s.member[i] == Member::Bottom
            } else {
                z[i] < zmin + r
            }
        })
        .collect();
    let top: Vec<bool> = (0..n)
        .map(|i| {
            if grip {
                s.member[i] == Member::Top
            } else {
                z[i] > zmax - r
            }
        })
        .collect();
    let span = spanning(n, &edges, &bottom, &top);
    let (z_span, f_span) = z_over(&span, &edges);
    let core2 = k_core(n, &edges, 2);
    let (z2, f2) = z_over(&core2, &edges);
    let core3 = k_core(n, &edges, 3);
    let (z3, f3) = z_over(&core3, &edges);
    let free: Vec<bool> = s.member.iter().map(|m| *m == Member::Free).collect();
    let (z_free, _) = z_over(&free, &edges);
    let walls = s.sim.walls();
    let gap = (walls[1].point.z - walls[0].point.z).abs();
    Countings {
        nu_c0: info.nu_c0,
        z_c0: info.z_c0,
        phi0: info.phi0,
        k_spanning_z: z_span / info.z_c0,
        k_spanning_z_phi: z_span * f_span / info.z_c0,
        k_2core: z2 / info.z_c0,
        k_3core: z3 / info.z_c0,
        k_free_z: z_free / info.z_c0,
        k_walls_phi: info.height / gap,
        k_shs_z: info.z_c_shs / info.z_c0,
        frac_spanning: f_span,
        frac_2core: f2,
        frac_3core: f3,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k_core_peels_dangling_ends() {
        // a triangle 0-1-2 with a tail 2-3-4 and an isolated 5
        let e = [(0, 1), (1, 2), (2, 0), (2, 3), (3, 4)];
        assert_eq!(
            k_core(6, &e, 2),
            vec![true, true, true, false, false, false]
        );
        assert_eq!(k_core(6, &e, 3), vec![false; 6]);
        // K4 is its own 3-core
        let k4 = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];
        assert_eq!(k_core(4, &k4, 3), vec![true; 4]);
        // z over the triangle: 2 * 3 / 3 = 2, half the spheres
        assert_eq!(z_over(&k_core(6, &e, 2), &e), (2.0, 0.5));
    }

    #[test]
    fn spanning_keeps_only_clusters_touching_both_sets() {
        let e = [(0, 1), (1, 2), (3, 4)];
        let a = [true, false, false, true, false];
        let b = [false, false, true, false, false];
        assert_eq!(
            spanning(5, &e, &a, &b),
            vec![true, true, true, false, false]
        );
    }
}
