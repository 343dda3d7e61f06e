//! From a packing to a loaded specimen: the seating rule, the bonds, the
//! platens and the specimen's initial descriptors (phi0, z_c0, nu_c0,
//! whether a bonded cluster spans the platens).
//!
//! The SHS box is periodic in z; the experiment cuts it at z = 0 = L_z
//! (pairs across that face get no bond: the DEM box is open in z) and puts
//! a platen on each side, by the [`Seating`] rule.

use super::params::{ExperimentParams, Seating};
use crate::dem::laws::{BondLaw, ContactLaw, LinearContact, ParallelBond};
use crate::dem::{ParticleSpec, System, SystemBuilder, Wall};
use crate::error::{Error, Result};
use crate::shs::Packing;
use crate::space::PeriodicBox;
use nalgebra::Vector3;
use serde::Serialize;

/// Which platen a sphere belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Member {
    /// Free sphere.
    Free,
    /// Moves with the bottom platen.
    Bottom,
    /// Moves with the top platen.
    Top,
}

/// Initial descriptors of the specimen, as reported in `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct SpecimenInfo {
    /// Spheres.
    pub n: usize,
    /// Sphere radius, m.
    pub radius: f64,
    /// Platen rule.
    pub seating: Seating,
    /// Initial height H0 (gauge length of the strain), m.
    pub height: f64,
    /// Cross-section A = Lx Ly, m^2.
    pub area: f64,
    /// Initial volume fraction N V_sphere / (A H0).
    pub phi0: f64,
    /// Bonds created by the gap rule.
    pub bonds: usize,
    /// z_c0 = 2 bonds / N (the DEM's initial cohesive coordination number).
    pub z_c0: f64,
    /// nu_c0 = z_c0 phi0 (the paper's cohesive contact density).
    pub nu_c0: f64,
    /// The packing's SHS coordination number (exact contacts, periodic in z).
    pub z_c_shs: f64,
    /// Spheres moving with the bottom / top platen (grip seating).
    pub grip_bottom: usize,
    pub grip_top: usize,
    /// Whether one bonded cluster connects the bottom and top layers
    /// (the grips, or the spheres within R of the extreme centres).
    pub spanning: bool,
    /// Spheres in the largest bonded cluster, over N.
    pub largest_cluster_fraction: f64,
}

/// A specimen ready to compress, with bond law `B` and contact law `C`
/// (the paper's parallel bond and linear contact by default).
pub struct Specimen<B: BondLaw = ParallelBond, C: ContactLaw = LinearContact> {
    /// The DEM system (walls 0 = bottom, 1 = top).
    pub sim: System<C, B>,
    /// Platen membership per sphere.
    pub member: Vec<Member>,
    /// Per sphere of `sim`: its index in the packing. The specimen orders
    /// the spheres by cells of 4 R ([`crate::space::spatial_order`]) so
    /// that neighbours have nearby indices (memory locality, and fewer loads
    /// crossing the solver's thread ranges); outputs that name spheres use
    /// the packing's indices.
    pub packing_index: Vec<usize>,
    /// Descriptors.
    pub info: SpecimenInfo,
}

fn union_find_root(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Bonded clusters: (spanning between the `bottom` and `top` sets, largest
/// cluster size).
pub(super) fn clusters(
    n: usize,
    bonds: &[(usize, usize)],
    bottom: &[bool],
    top: &[bool],
) -> (bool, usize) {
    let mut parent: Vec<usize> = (0..n).collect();
    for &(i, j) in bonds {
        let (a, b) = (
            union_find_root(&mut parent, i),
            union_find_root(&mut parent, j),
        );
        if a != b {
            parent[a.max(b)] = a.min(b);
        }
    }
    let mut size = vec![0usize; n];
    let mut has_bottom = vec![false; n];
    let mut has_top = vec![false; n];
    for i in 0..n {
        let r = union_find_root(&mut parent, i);
        size[r] += 1;
        has_bottom[r] |= bottom[i];
        has_top[r] |= top[i];
    }
    let spanning = (0..n).any(|r| has_bottom[r] && has_top[r]);
    (spanning, size.into_iter().max().unwrap_or(0))
}

/// Build the specimen from a packing (see the module docs and [`Seating`])
/// with the paper's parallel bond.
pub fn prepare(packing: &Packing, params: &ExperimentParams) -> Result<Specimen> {
    prepare_with(
        packing,
        params,
        ParallelBond::from_params(&params.bond.beam()),
    )
}

/// [`prepare`] with any bond law and the linear contact of
/// `params.contact`.
pub fn prepare_with<B: BondLaw>(
    packing: &Packing,
    params: &ExperimentParams,
    bond: B,
) -> Result<Specimen<B>> {
    prepare_with_laws(
        packing,
        params,
        LinearContact::from_params(params.contact.linear()),
        bond,
    )
}

/// [`prepare`] with any contact and bond law (`params.solver_material()` still
/// gives the density and the validated parameter set).
pub fn prepare_with_laws<B: BondLaw, C: ContactLaw>(
    packing: &Packing,
    params: &ExperimentParams,
    contact: C,
    bond: B,
) -> Result<Specimen<B, C>> {
    params.validate()?;
    let n = packing.positions.len();
    if n == 0 || n != packing.n {
        return Err(Error::Other(format!(
            "packing has {} positions but declares n = {}",
            n, packing.n
        )));
    }
    let r = packing.radius;
    let [lx, ly, lz] = packing.box_lengths;
    if !(r > 0.0 && lx > 4.0 * r && ly > 4.0 * r && lz > 4.0 * r) {
        return Err(Error::Other(format!(
            "packing box {:?} must exceed 4 radii (R = {r}) on every side",
            packing.box_lengths
        )));
    }
    let seating = params.compression.seating;
    let v = params.compression.wall_speed;
    let bx = PeriodicBox {
        lengths: [lx, ly, lz],
        periodic: [true, true, false],
        tilt: [0.0; 3],
    };
    // wrap into [0, L) on every axis: the cut is at z = 0 = Lz
    let pos: Vec<Vector3<f64>> = packing
        .positions
        .iter()
        .map(|p| {
            Vector3::new(
                p[0].rem_euclid(lx),
                p[1].rem_euclid(ly),
                p[2].rem_euclid(lz),
            )
        })
        .collect();
    let packing_index = crate::space::spatial_order(&pos, 4.0 * r);
    let pos: Vec<Vector3<f64>> = packing_index.iter().map(|&k| pos[k]).collect();
    let (zmin, zmax) = pos.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
        (a.0.min(p.z), a.1.max(p.z))
    });
    let (member, wall_bottom, wall_top, height, bottom_layer, top_layer): (
        Vec<Member>,
        f64,
        f64,
        f64,
        Vec<bool>,
        Vec<bool>,
    ) = match seating {
        Seating::Grip => {
            let m: Vec<Member> = pos
                .iter()
                .map(|p| {
                    if p.z < r {
                        Member::Bottom
                    } else if p.z > lz - r {
                        Member::Top
                    } else {
                        Member::Free
                    }
                })
                .collect();
            let b = m.iter().map(|&x| x == Member::Bottom).collect();
            let t = m.iter().map(|&x| x == Member::Top).collect();
            (m, -r, lz + r, lz, b, t)
        }
        Seating::Touch => {
            let b = pos.iter().map(|p| p.z < zmin + r).collect();
            let t = pos.iter().map(|p| p.z > zmax - r).collect();
            (
                vec![Member::Free; n],
                zmin - r,
                zmax + r,
                zmax - zmin + 2.0 * r,
                b,
                t,
            )
        }
    };
    let specs = pos.iter().zip(&member).map(|(p, m)| {
        let mut s = ParticleSpec::new(*p, r);
        if *m != Member::Free {
            s.fixed_translation = true;
            s.fixed_rotation = true;
            if *m == Member::Top {
                s.velocity = Vector3::new(0.0, 0.0, -v);
            }
        }
        s
    });
    let sim = SystemBuilder::new(bx)
        .material(params.solver_material())
        .solver(params.solver.clone())
        .particles(specs)
        .bonds_by_gap(params.compression.bond_gap_ratio)
        .wall(Wall::bottom(wall_bottom, 0.0))
        .wall(Wall::top(wall_top, -v))
        .build_with(contact, bond)?;
    let bond_pairs: Vec<(usize, usize)> =
        sim.bonds().map(|b| (b.i as usize, b.j as usize)).collect();
    let (spanning, largest) = clusters(n, &bond_pairs, &bottom_layer, &top_layer);
    let area = lx * ly;
    let v_sphere = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let phi0 = n as f64 * v_sphere / (area * height);
    let z_c0 = 2.0 * bond_pairs.len() as f64 / n as f64;
    let info = SpecimenInfo {
        n,
        radius: r,
        seating,
        height,
        area,
        phi0,
        bonds: bond_pairs.len(),
        z_c0,
        nu_c0: z_c0 * phi0,
        z_c_shs: packing.z_c,
        grip_bottom: member.iter().filter(|&&m| m == Member::Bottom).count(),
        grip_top: member.iter().filter(|&&m| m == Member::Top).count(),
        spanning,
        largest_cluster_fraction: largest as f64 / n as f64,
    };
    Ok(Specimen {
        sim,
        member,
        packing_index,
        info,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clusters_span_only_when_connected() {
        // chain 0-1-2 connects bottom 0 to top 2; 3 isolated
        let bottom = [true, false, false, false];
        let top = [false, false, true, true];
        assert_eq!(clusters(4, &[(0, 1), (1, 2)], &bottom, &top), (true, 3));
        assert_eq!(clusters(4, &[(0, 1)], &bottom, &top), (false, 2));
    }
}
