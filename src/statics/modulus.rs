//! E and the first bond failure from static solves, no time stepping.
//!
//! Two moduli, because the explicit E is a fit over a strain window in
//! which contacts close:
//! - the **initial tangent**: one homogeneous solve about the initial
//!   state (only touching pairs may close), E_0 = (reaction / A) per unit
//!   strain. Every load in it scales with the strain, so the bond stresses
//!   per unit strain give the first failure "in the linear regime" at once:
//!   the smallest strain at which some bond reaches sigma_t (Eq. 4) or
//!   sigma_s (Eq. 5);
//! - the **window-matched** E: load steps from zero to the first failure
//!   with the active set updated at each step (contacts that close, open or
//!   slip; shear springs carried from step to step as the explicit law
//!   does), the curve sampled at the explicit run's row spacing and fitted
//!   by the explicit rule ([`crate::analysis::elastic_modulus`]: the rows
//!   before the first failure, stresses within 10-90 % of their peak).
//!
//! Within a step the bond loads are interpolated linearly between its two
//! equilibria (exact while the active set holds), so the path's first
//! failure is located inside the step where it occurs.

use super::StaticsError;
use super::equilibrium::{BondLoad, ContactState, Equilibrium, EquilibriumSolver, Start};
use super::linear_bond::{BondSpring, LinearBond};
use super::network::{Network, NetworkOptions, SphereCounts};
use crate::analysis::{Modulus, ModulusOptions, elastic_modulus};
use crate::dem::System;
use crate::dem::laws::{FailureMode, LinearContact};
use crate::experiment::setup::Member;
use serde::Serialize;
use std::time::Instant;

/// Settings of the static modulus.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticsOptions {
    /// The linearisation.
    pub network: NetworkOptions,
    /// Load steps up to the tangent's first-failure strain (the path goes
    /// on with the same step until a bond fails).
    pub steps_to_failure: usize,
    /// The path gives up beyond this strain.
    pub max_strain: f64,
    /// Active-set iterations allowed per solve.
    pub max_iterations: usize,
    /// Strain between the rows the window-matched fit samples (the
    /// explicit run's `output_strain_interval`).
    pub row_strain_interval: f64,
    /// The explicit E's fit rule.
    pub modulus: ModulusOptions,
    /// Follow the load path (window-matched E, path failure); `false`:
    /// the initial tangent only, the cheap answer (one homogeneous solve).
    pub path: bool,
}

impl Default for StaticsOptions {
    fn default() -> Self {
        Self {
            network: NetworkOptions::default(),
            steps_to_failure: 8,
            max_strain: 0.2,
            max_iterations: 50,
            row_strain_interval: 5e-4,
            modulus: ModulusOptions::default(),
            path: true,
        }
    }
}

/// The first bond to reach its strength.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FirstFailure {
    /// Axial strain at failure.
    pub strain: f64,
    /// Axial stress at failure, Pa (compression positive).
    pub stress: f64,
    /// Index of the bond in the system's list.
    pub bond: usize,
    /// Its spheres (indices of the system; the specimen-level call maps
    /// them to the packing's).
    pub i: usize,
    pub j: usize,
    /// Which criterion.
    pub mode: FailureMode,
    /// Eq. 4 at failure, Pa.
    pub sigma_t_max: f64,
    /// Eq. 5 at failure, Pa.
    pub sigma_s_max: f64,
}

/// Stresses of one bond per unit axial strain about the initial state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BondRate {
    /// Index in the system's bond list.
    pub bond: usize,
    /// Its spheres (system indices).
    pub i: usize,
    pub j: usize,
    /// Normal force per unit strain, N (compression positive).
    pub normal_force: f64,
    /// Eq. 4 per unit strain, Pa.
    pub sigma_t_max: f64,
    /// Eq. 5 per unit strain, Pa.
    pub sigma_s_max: f64,
}

/// One equilibrium of the load path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PathPoint {
    /// Axial strain.
    pub strain: f64,
    /// Top-platen stress, Pa.
    pub stress: f64,
    /// Bottom-platen stress, Pa.
    pub stress_bottom: f64,
    /// Closed contacts.
    pub active_contacts: usize,
    /// Slipping contacts.
    pub slipping_contacts: usize,
    /// Active-set iterations of this solve.
    pub iterations: usize,
}

/// Contact counts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ContactCounts {
    /// Candidate contacts (pairs and sphere-wall pairs within the range).
    pub candidates: usize,
    /// Of them touching at the start (gap 0).
    pub touching: usize,
    /// Closed in the initial tangent.
    pub active_tangent: usize,
    /// Slipping in the initial tangent.
    pub slipping_tangent: usize,
    /// Closed at the path's last equilibrium.
    pub active_end: usize,
    /// Slipping at the path's last equilibrium.
    pub slipping_end: usize,
    /// Pairs beyond the range that closed on the path (should be 0; raise
    /// `contact_range` otherwise).
    pub unmodelled_closed: usize,
}

/// Everything the static modulus measured.
#[derive(Debug, Clone, Serialize)]
pub struct StaticModulus {
    /// Initial tangent modulus, Pa.
    pub tangent_modulus: f64,
    /// First failure with the initial active set held (linear regime);
    /// none up to `max_strain`.
    pub tangent_failure: Option<FirstFailure>,
    /// The explicit rule's fit over the static path, Pa.
    pub window_modulus: Option<Modulus>,
    /// Why `window_modulus` is missing.
    pub window_note: Option<String>,
    /// First failure along the path (contacts updated).
    pub path_failure: Option<FirstFailure>,
    /// The path's equilibria (strain 0 first).
    pub path: Vec<PathPoint>,
    /// Bond stresses per unit strain, initial tangent.
    #[serde(skip)]
    pub bond_rates: Vec<BondRate>,
    /// Spheres by role.
    pub spheres: SphereCounts,
    /// Contacts.
    pub contacts: ContactCounts,
    /// Unknowns.
    pub dofs: usize,
    /// Stored entries of the stiffness matrix.
    pub nnz: usize,
    /// Numeric factorisations.
    pub factorizations: usize,
    /// Triangular solves.
    pub solves: usize,
    /// Wall-clock time of the tangent (network, pattern, first solves), s.
    pub seconds_tangent: f64,
    /// Wall-clock time of everything, s.
    pub seconds: f64,
}

/// Eq. 4 and Eq. 5 of a bond's loads, Pa.
pub(super) fn ratio(s: &BondSpring, l: &BondLoad) -> (f64, f64) {
    (
        s.sigma_t_max(l.normal_force, l.bending.norm()),
        s.sigma_s_max(l.shear.norm(), l.twist.abs()),
    )
}

/// Where along the segment `a -> b` (t in [0, 1]) a bond first reaches its
/// strength (`None` if it does not at b). Each stress is convex along a
/// segment of loads, so bisection on the first crossing is safe once b fails
/// and a does not.
pub(super) fn crossing(s: &BondSpring, a: &BondLoad, b: &BondLoad) -> Option<(f64, FailureMode)> {
    let fails = |l: &BondLoad| {
        let (t, sh) = ratio(s, l);
        if t >= s.tensile_strength {
            Some(FailureMode::Tension)
        } else if sh >= s.shear_strength {
            Some(FailureMode::Shear)
        } else {
            None
        }
    };
    fails(b)?;
    if fails(a).is_some() {
        return fails(a).map(|m| (0.0, m));
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if fails(&a.lerp(b, mid)).is_some() {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    fails(&a.lerp(b, hi)).map(|m| (hi, m))
}

/// E and the first failure of `sim` with platens `member`, gauge length
/// `height` (m) and cross-section `area` (m^2).
pub fn static_modulus<B: LinearBond>(
    sim: &System<LinearContact, B>,
    member: &[Member],
    height: f64,
    area: f64,
    opts: &StaticsOptions,
) -> Result<StaticModulus, StaticsError> {
    let t0 = Instant::now();
    let net = Network::new(sim, member, &opts.network)?;
    if net.spheres.load_bearing == 0 {
        return Err(StaticsError::NoLoadPath);
    }
    let mut solver = EquilibriumSolver::new(&net)?;
    let nc = net.contacts.len();
    let zero = vec![ContactState::default(); nc];
    let bond_pairs: Vec<(usize, usize)> =
        sim.bonds().map(|b| (b.i as usize, b.j as usize)).collect();

    // the tangent: strain 1, homogeneous
    let none = vec![0.0; net.dofs];
    let tan = solver.solve(
        height,
        0.0,
        &zero,
        &none,
        Start::Tangent,
        opts.max_iterations,
    )?;
    let tangent_modulus = tan.reaction_top / area;
    let mut bond_rates = Vec::with_capacity(net.bonds.len());
    let mut tangent_failure: Option<FirstFailure> = None;
    for (b, l) in net.bonds.iter().zip(&tan.bonds) {
        let (st, ss) = ratio(&b.spring, l);
        let (i, j) = bond_pairs[b.bond];
        bond_rates.push(BondRate {
            bond: b.bond,
            i,
            j,
            normal_force: l.normal_force,
            sigma_t_max: st,
            sigma_s_max: ss,
        });
        let et = if st > 0.0 {
            b.spring.tensile_strength / st
        } else {
            f64::INFINITY
        };
        let es = if ss > 0.0 {
            b.spring.shear_strength / ss
        } else {
            f64::INFINITY
        };
        let (e, mode) = if et <= es {
            (et, FailureMode::Tension)
        } else {
            (es, FailureMode::Shear)
        };
        if e <= opts.max_strain && tangent_failure.is_none_or(|f| e < f.strain) {
            tangent_failure = Some(FirstFailure {
                strain: e,
                stress: tangent_modulus * e,
                bond: b.bond,
                i,
                j,
                mode,
                sigma_t_max: st * e,
                sigma_s_max: ss * e,
            });
        }
    }
    let mut contacts = ContactCounts {
        candidates: nc,
        touching: net.contacts.iter().filter(|c| c.link.gap == 0.0).count(),
        active_tangent: tan.active_contacts(),
        slipping_tangent: tan.slipping_contacts(),
        ..Default::default()
    };
    let seconds_tangent = t0.elapsed().as_secs_f64();

    // the load path
    let step = tangent_failure
        .map(|f| f.strain / opts.steps_to_failure.max(1) as f64)
        .unwrap_or(opts.max_strain / 32.0)
        .min(opts.max_strain);
    let mut path = vec![PathPoint {
        strain: 0.0,
        stress: 0.0,
        stress_bottom: 0.0,
        active_contacts: 0,
        slipping_contacts: 0,
        iterations: 0,
    }];
    let mut prev: Option<Equilibrium> = None;
    let mut prev2: Option<Equilibrium> = None;
    let mut path_failure = None;
    let zero_loads = vec![BondLoad::default(); net.bonds.len()];
    let mut k = 0usize;
    loop {
        if !opts.path {
            break;
        }
        k += 1;
        let strain = step * k as f64;
        if strain > opts.max_strain * (1.0 + 1e-12) {
            break;
        }
        // predictor: the tangent for the first step, then linear
        // extrapolation of the last two equilibria
        let (hist, predictor): (&[ContactState], Vec<f64>) = match (&prev, &prev2) {
            (None, _) => (&zero, tan.q.iter().map(|x| x * strain).collect()),
            (Some(p), None) => (&p.contacts, p.q.iter().map(|x| 2.0 * x).collect()),
            (Some(p), Some(pp)) => (
                &p.contacts,
                p.q.iter().zip(&pp.q).map(|(a, b)| 2.0 * a - b).collect(),
            ),
        };
        let eq = solver.solve(
            strain * height,
            0.0,
            hist,
            &predictor,
            Start::Step,
            opts.max_iterations,
        )?;
        let last = path.last().copied().expect("path starts at 0");
        path.push(PathPoint {
            strain,
            stress: eq.reaction_top / area,
            stress_bottom: eq.reaction_bottom / area,
            active_contacts: eq.active_contacts(),
            slipping_contacts: eq.slipping_contacts(),
            iterations: eq.iterations,
        });
        let before = prev.as_ref().map_or(&zero_loads, |p| &p.bonds);
        let mut first: Option<(f64, usize, FailureMode)> = None;
        for (e, b) in net.bonds.iter().enumerate() {
            if let Some((t, mode)) = crossing(&b.spring, &before[e], &eq.bonds[e])
                && first.is_none_or(|f| t < f.0)
            {
                first = Some((t, e, mode));
            }
        }
        if let Some((t, e, mode)) = first {
            let now = path.last().copied().expect("just pushed");
            let b = &net.bonds[e];
            let l = before[e].lerp(&eq.bonds[e], t);
            let (st, ss) = ratio(&b.spring, &l);
            let (i, j) = bond_pairs[b.bond];
            path_failure = Some(FirstFailure {
                strain: last.strain + t * (now.strain - last.strain),
                stress: last.stress + t * (now.stress - last.stress),
                bond: b.bond,
                i,
                j,
                mode,
                sigma_t_max: st,
                sigma_s_max: ss,
            });
        }
        prev2 = prev.replace(eq);
        if path_failure.is_some() {
            break;
        }
    }
    let end = prev.as_ref().unwrap_or(&tan);
    contacts.active_end = end.active_contacts();
    contacts.slipping_end = end.slipping_contacts();
    contacts.unmodelled_closed = net
        .far_pairs
        .iter()
        .filter(|l| solver.gap_at(l, end) < 0.0)
        .count();

    // the explicit rule on the path, sampled at the explicit rows
    let (window_modulus, window_note) = match &path_failure {
        None if !opts.path => (None, Some("load path not followed (tangent only)".into())),
        None => (
            None,
            Some(format!("no bond failed up to strain {}", opts.max_strain)),
        ),
        Some(f) => {
            let (strain, stress) = sample_rows(&path, f, opts.row_strain_interval);
            let broken = vec![0; strain.len()];
            match elastic_modulus(&strain, &stress, &broken, &opts.modulus) {
                Ok(m) => (Some(m), None),
                Err(e) => (None, Some(e.to_string())),
            }
        }
    };
    Ok(StaticModulus {
        tangent_modulus,
        tangent_failure,
        window_modulus,
        window_note,
        path_failure,
        path,
        bond_rates,
        spheres: net.spheres,
        contacts,
        dofs: net.dofs,
        nnz: solver.nnz(),
        factorizations: solver.factorizations,
        solves: solver.solves,
        seconds_tangent,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// The path's stress at the rows r h (r = 0, 1, ...) before the failure
/// strain, linear between equilibria (the last segment ends at the failure).
fn sample_rows(path: &[PathPoint], f: &FirstFailure, h: f64) -> (Vec<f64>, Vec<f64>) {
    let mut pts: Vec<(f64, f64)> = path
        .iter()
        .filter(|p| p.strain < f.strain)
        .map(|p| (p.strain, p.stress))
        .collect();
    pts.push((f.strain, f.stress));
    let mut strain = Vec::new();
    let mut stress = Vec::new();
    let mut seg = 0;
    let mut r = 0usize;
    loop {
        let e = r as f64 * h;
        if e >= f.strain {
            break;
        }
        while seg + 2 < pts.len() && pts[seg + 1].0 <= e {
            seg += 1;
        }
        let (a, b) = (pts[seg], pts[seg + 1]);
        let t = if b.0 > a.0 {
            (e - a.0) / (b.0 - a.0)
        } else {
            0.0
        };
        strain.push(e);
        stress.push(a.1 + t * (b.1 - a.1));
        r += 1;
    }
    (strain, stress)
}
