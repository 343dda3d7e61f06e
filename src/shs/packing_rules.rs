//! The rules a packing file must keep, checked in full before any work
//! starts: what [`super::Packing::validate`] checks and what it reports.
//!
//! Every defect names the offending key, sphere, pair or contact and the
//! rule with its tolerance. The tolerances:
//!
//! * centres inside `[0, L)` on each axis, to [`POSITION_TOL`] `L`;
//! * no overlap beyond [`OVERLAP_TOL`] `d` (the sampler's contacts are
//!   exact to 1e-9 `d`; overlaps of that order are round-off, deeper ones
//!   are a broken file);
//! * a listed contact at `| |r| - d | <= `[`CONTACT_TOL`]` d` (the
//!   sampler's rule), and every pair that close listed (checked at half
//!   the tolerance, so round-off at the boundary cannot fail a sampled file);
//! * `phi` and `z_c` equal to what the spheres and contacts give, to
//!   [`DERIVED_TOL`] relative.
//!
//! The overlap scan uses a cell list ([`crate::space::CellList`]): O(N).

use super::Packing;
use super::packing::{FORMAT, VERSION};
use super::py::PHI_CLOSE_PACKED;
use crate::space::{CellList, PeriodicBox};
use crate::validate::number;
use nalgebra::Vector3;
use std::f64::consts::PI;
use thiserror::Error;

/// Tolerance of a centre outside the box, relative to the side.
pub const POSITION_TOL: f64 = 1e-9;
/// Largest overlap of two spheres, relative to the diameter.
pub const OVERLAP_TOL: f64 = 1e-6;
/// Largest `| |r| - d | / d` of a listed contact (the sampler's).
pub const CONTACT_TOL: f64 = super::mc::state::CONTACT_TOL;
/// Relative tolerance of `phi` and `z_c` against the values the spheres give.
pub const DERIVED_TOL: f64 = 1e-9;
/// Fewest spheres in a packing (the sampler's minimum).
pub const MIN_SPHERES: usize = super::monte_carlo::MIN_N;
/// Smallest box side in diameters (the sampler's rule: the minimum image of
/// every pair within `2 d` is unique).
pub const MIN_SIDE_OVER_D: f64 = 4.0;

const AXES: [char; 3] = ['x', 'y', 'z'];

/// A broken rule of the packing format.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PackingDefect {
    #[error("`format` is {found:?}, expected \"{FORMAT}\"")]
    Format { found: String },
    #[error("`version` is {found}; this program reads version {VERSION}")]
    Version { found: u32 },
    #[error("`n` = {n}: a packing needs at least {MIN_SPHERES} spheres")]
    TooFewSpheres { n: usize },
    #[error("`n` = {n} but `positions` holds {positions} spheres (rule: they are equal)")]
    CountMismatch { n: usize, positions: usize },
    #[error("`radius` = {value} m: must be finite and > 0")]
    Radius { value: f64 },
    #[error("`box` side {} = {value} m: must be finite and > 0", AXES[*axis])]
    BoxSide { axis: usize, value: f64 },
    #[error(
        "`box` side {} = {side} m is {:.4} diameters (d = {diameter} m): \
         must be at least {MIN_SIDE_OVER_D} d (the sampler's rule; the minimum image of a pair must be unique)",
        AXES[*axis], side / diameter
    )]
    BoxTooSmall {
        axis: usize,
        side: f64,
        diameter: f64,
    },
    #[error(
        "`phi` = {stated} contradicts the spheres: n pi d^3 / (6 Lx Ly Lz) = {computed} \
         (rule: equal to {derived_tol} relative)",
        derived_tol = number(DERIVED_TOL)
    )]
    Phi { stated: f64, computed: f64 },
    #[error(
        "the spheres fill phi = n pi d^3 / (6 Lx Ly Lz) = {computed} of the box: must be in \
         (0, {}) (equal spheres cannot be packed denser than pi / (3 sqrt 2))",
        number(PHI_CLOSE_PACKED)
    )]
    PhiRange { computed: f64 },
    #[error("`tau` = {value}: must be finite and > 0")]
    Tau { value: f64 },
    #[error(
        "sphere {sphere}: {} = {value} m is outside the box [0, {side}) m \
         (rule: every centre inside the box, to {pos_tol} L)",
        AXES[*axis],
        pos_tol = number(POSITION_TOL)
    )]
    Position {
        sphere: usize,
        axis: usize,
        value: f64,
        side: f64,
    },
    #[error(
        "spheres {i} and {j} overlap: centre distance {distance_over_d} d \
         (rule: no overlap beyond {overlap_tol} d)",
        overlap_tol = number(OVERLAP_TOL)
    )]
    Overlap {
        i: usize,
        j: usize,
        distance_over_d: f64,
    },
    #[error("contact {index} = [{i}, {j}]: must name two spheres i < j < n = {n}")]
    ContactIndex {
        index: usize,
        i: usize,
        j: usize,
        n: usize,
    },
    #[error("contacts {first} and {second} are both [{i}, {j}] (rule: each contact listed once)")]
    DuplicateContact {
        first: usize,
        second: usize,
        i: usize,
        j: usize,
    },
    #[error(
        "contact {index} = [{i}, {j}] is not a contact: centre distance {distance_over_d} d \
         (rule: | r - d | <= {contact_tol} d)",
        contact_tol = number(CONTACT_TOL)
    )]
    ContactDistance {
        index: usize,
        i: usize,
        j: usize,
        distance_over_d: f64,
    },
    #[error(
        "spheres {i} and {j} touch (centre distance {distance_over_d} d) but are not in \
         `contacts` (rule: every pair within {contact_tol} d of contact is listed)",
        contact_tol = number(CONTACT_TOL)
    )]
    MissingContact {
        i: usize,
        j: usize,
        distance_over_d: f64,
    },
    #[error(
        "`z_c` = {stated} contradicts the contacts: 2 x {contacts} / n = {computed} \
         (rule: equal to {derived_tol} relative)",
        derived_tol = number(DERIVED_TOL)
    )]
    ZC {
        stated: f64,
        contacts: usize,
        computed: f64,
    },
    #[error("`z_py` = {value}: must be null or finite and >= 0")]
    ZPy { value: f64 },
}

fn close(stated: f64, computed: f64) -> bool {
    (stated - computed).abs() <= DERIVED_TOL * computed.abs().max(f64::MIN_POSITIVE)
}

/// Check every rule; the first broken one is returned.
pub(super) fn check(p: &Packing) -> Result<(), PackingDefect> {
    use PackingDefect as D;
    if p.format != FORMAT {
        return Err(D::Format {
            found: p.format.clone(),
        });
    }
    if p.version != VERSION {
        return Err(D::Version { found: p.version });
    }
    if p.n < MIN_SPHERES {
        return Err(D::TooFewSpheres { n: p.n });
    }
    if p.positions.len() != p.n {
        return Err(D::CountMismatch {
            n: p.n,
            positions: p.positions.len(),
        });
    }
    if !(p.radius.is_finite() && p.radius > 0.0) {
        return Err(D::Radius { value: p.radius });
    }
    let d = 2.0 * p.radius;
    for (axis, &side) in p.box_lengths.iter().enumerate() {
        if !(side.is_finite() && side > 0.0) {
            return Err(D::BoxSide { axis, value: side });
        }
    }
    for (axis, &side) in p.box_lengths.iter().enumerate() {
        if side < MIN_SIDE_OVER_D * d * (1.0 - DERIVED_TOL) {
            return Err(D::BoxTooSmall {
                axis,
                side,
                diameter: d,
            });
        }
    }
    let volume: f64 = p.box_lengths.iter().product();
    let phi = p.n as f64 * PI * d.powi(3) / (6.0 * volume);
    if !(phi > 0.0 && phi < PHI_CLOSE_PACKED) {
        return Err(D::PhiRange { computed: phi });
    }
    if !close(p.phi, phi) {
        return Err(D::Phi {
            stated: p.phi,
            computed: phi,
        });
    }
    if !(p.tau.is_finite() && p.tau > 0.0) {
        return Err(D::Tau { value: p.tau });
    }
    let z = 2.0 * p.contacts.len() as f64 / p.n as f64;
    if !close(p.z_c, z) {
        return Err(D::ZC {
            stated: p.z_c,
            contacts: p.contacts.len(),
            computed: z,
        });
    }
    if let Some(v) = p.z_py.filter(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err(D::ZPy { value: v });
    }
    for (sphere, x) in p.positions.iter().enumerate() {
        for (axis, (&value, &side)) in x.iter().zip(&p.box_lengths).enumerate() {
            let tol = POSITION_TOL * side;
            if !(value >= -tol && value < side + tol) {
                return Err(D::Position {
                    sphere,
                    axis,
                    value,
                    side,
                });
            }
        }
    }
    let sorted = check_contact_list(p)?;
    let bx = PeriodicBox {
        lengths: p.box_lengths,
        periodic: [true; 3],
        tilt: [0.0; 3],
    };
    let centres = p.centres();
    let distance = |i: usize, j: usize| bx.delta(&centres[i], &centres[j]).norm() / d;
    for (index, &[i, j]) in p.contacts.iter().enumerate() {
        let r = distance(i, j);
        if (r - 1.0).abs().is_nan() || (r - 1.0).abs() > CONTACT_TOL {
            return Err(D::ContactDistance {
                index,
                i,
                j,
                distance_over_d: r,
            });
        }
    }
    check_pairs(&bx, &centres, d, &sorted)
}

/// Contacts name two spheres `i < j < n`, each pair once. Returns the pairs sorted.
fn check_contact_list(p: &Packing) -> Result<Vec<[usize; 2]>, PackingDefect> {
    for (index, &[i, j]) in p.contacts.iter().enumerate() {
        if !(i < j && j < p.n) {
            return Err(PackingDefect::ContactIndex {
                index,
                i,
                j,
                n: p.n,
            });
        }
    }
    let mut order: Vec<usize> = (0..p.contacts.len()).collect();
    order.sort_by_key(|&k| (p.contacts[k], k));
    for w in order.windows(2) {
        if p.contacts[w[0]] == p.contacts[w[1]] {
            let [i, j] = p.contacts[w[0]];
            return Err(PackingDefect::DuplicateContact {
                first: w[0],
                second: w[1],
                i,
                j,
            });
        }
    }
    Ok(order.into_iter().map(|k| p.contacts[k]).collect())
}

/// No pair overlaps, every touching pair is listed (`sorted`: the contacts, sorted).
fn check_pairs(
    bx: &PeriodicBox,
    centres: &[Vector3<f64>],
    d: f64,
    sorted: &[[usize; 2]],
) -> Result<(), PackingDefect> {
    let n = centres.len();
    // cells no finer than 4 n^(1/3) a side: at most 64 n of them, whatever d / L
    let longest = bx.lengths.iter().copied().fold(0.0, f64::max);
    let cutoff = (d * (1.0 + OVERLAP_TOL)).max(longest / (4.0 * (n as f64).cbrt()));
    let mut cells = CellList::new(bx, cutoff, [0.0; 3], bx.lengths);
    let wrapped: Vec<Vector3<f64>> = centres.iter().map(|c| bx.wrap(*c)).collect();
    cells.rebuild(&wrapped);
    let mut found = Ok(());
    for (i, c) in wrapped.iter().enumerate() {
        cells.for_each_near(c, |j| {
            if j <= i || found.is_err() {
                return;
            }
            let r = bx.delta(c, &wrapped[j]).norm() / d;
            if r < 1.0 - OVERLAP_TOL {
                found = Err(PackingDefect::Overlap {
                    i,
                    j,
                    distance_over_d: r,
                });
            } else if (r - 1.0).abs() < 0.5 * CONTACT_TOL && sorted.binary_search(&[i, j]).is_err()
            {
                found = Err(PackingDefect::MissingContact {
                    i,
                    j,
                    distance_over_d: r,
                });
            }
        });
        found.clone()?;
    }
    found
}
