//! From a packing to a periodic cell specimen: the SHS box as it was
//! sampled, periodic on every axis, every pair within the gap rule bonded
//! (across every face: nothing is cut), no walls. The cell's loadings are
//! in [`super::cell_loading`].

use super::params::ExperimentParams;
use crate::dem::laws::{BondLaw, ContactLaw, LinearContact, ParallelBond};
use crate::dem::{ParticleSpec, System, SystemBuilder};
use crate::error::{Error, Result};
use crate::shs::Packing;
use crate::space::PeriodicBox;
use nalgebra::Vector3;
use serde::Serialize;

/// Initial descriptors of a cell specimen, as `summary.json` reports them.
#[derive(Debug, Clone, Serialize)]
pub struct CellInfo {
    /// Spheres.
    pub n: usize,
    /// Sphere radius, m.
    pub radius: f64,
    /// Initial cell sides, m.
    pub lengths: [f64; 3],
    /// Initial volume fraction N V_sphere / V.
    pub phi0: f64,
    /// Bonds created by the gap rule (across every face).
    pub bonds: usize,
    /// z_c0 = 2 bonds / N.
    pub z_c0: f64,
    /// nu_c0 = z_c0 phi0.
    pub nu_c0: f64,
    /// The packing's SHS coordination number.
    pub z_c_shs: f64,
    /// Spheres in the largest bonded cluster, over N.
    pub largest_cluster_fraction: f64,
}

/// A periodic cell ready to load.
pub struct CellSpecimen<B: BondLaw = ParallelBond, C: ContactLaw = LinearContact> {
    /// The DEM system (no walls, periodic on every axis).
    pub sim: System<C, B>,
    /// Per sphere of `sim`: its index in the packing (spheres ordered by
    /// cells of 4 R, as the platen specimen).
    pub packing_index: Vec<usize>,
    /// Descriptors.
    pub info: CellInfo,
}

/// The periodic cell of `packing` with contact law `contact` and bond law
/// `bond` (`params` gives the material, the solver and the gap rule,
/// `compression.bond_gap_ratio`).
pub fn prepare_cell_with_laws<B: BondLaw, C: ContactLaw>(
    packing: &Packing,
    params: &ExperimentParams,
    contact: C,
    bond: B,
) -> Result<CellSpecimen<B, C>> {
    params.validate()?;
    let n = packing.positions.len();
    if n == 0 || n != packing.n {
        return Err(Error::Other(format!(
            "packing has {} positions but declares n = {}",
            n, packing.n
        )));
    }
    let r = packing.radius;
    let l = packing.box_lengths;
    if !(r > 0.0 && l.iter().all(|&s| s > 4.0 * r)) {
        return Err(Error::Other(format!(
            "packing box {l:?} must exceed 4 radii (R = {r}) on every side"
        )));
    }
    let bx = PeriodicBox::orthorhombic(l, [true; 3]);
    let pos: Vec<Vector3<f64>> = packing
        .positions
        .iter()
        .map(|p| {
            Vector3::new(
                p[0].rem_euclid(l[0]),
                p[1].rem_euclid(l[1]),
                p[2].rem_euclid(l[2]),
            )
        })
        .collect();
    let packing_index = crate::space::spatial_order(&pos, 4.0 * r);
    let specs = packing_index
        .iter()
        .map(|&k| ParticleSpec::new(bx.wrap(pos[k]), r));
    let sim = SystemBuilder::new(bx)
        .material(params.solver_material())
        .solver(params.solver.clone())
        .particles(specs)
        .bonds_by_gap(params.compression.bond_gap_ratio)
        .build_with(contact, bond)?;
    let bonds: Vec<(usize, usize)> = sim.bonds().map(|b| (b.i as usize, b.j as usize)).collect();
    let nowhere = vec![false; n];
    let (_, largest) = super::setup::clusters(n, &bonds, &nowhere, &nowhere);
    let v_sphere = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let phi0 = n as f64 * v_sphere / bx.volume();
    let z_c0 = 2.0 * bonds.len() as f64 / n as f64;
    let info = CellInfo {
        n,
        radius: r,
        lengths: l,
        phi0,
        bonds: bonds.len(),
        z_c0,
        nu_c0: z_c0 * phi0,
        z_c_shs: packing.z_c,
        largest_cluster_fraction: largest as f64 / n as f64,
    };
    Ok(CellSpecimen {
        sim,
        packing_index,
        info,
    })
}

/// The cell of `packing` with the paper's laws from `params`.
pub fn prepare_cell(packing: &Packing, params: &ExperimentParams) -> Result<CellSpecimen> {
    prepare_cell_with_laws(
        packing,
        params,
        LinearContact::from_params(params.contact.linear()),
        ParallelBond::from_params(&params.bond.beam()),
    )
}
