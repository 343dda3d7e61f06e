//! sigma_c by a sequence of static equilibria, no time stepping (issue 12's
//! "event-driven static path"; sequential linear analysis with the
//! contacts' active set).
//!
//! The platen advances in steps; between two equilibria the bond loads are
//! interpolated linearly (exact while the active set holds), which locates
//! the strain at which the next bond reaches its strength (Eq. 4 or 5).
//! There the network is re-solved, that bond removed and the network
//! re-solved at the same strain; any bond now beyond its strength fails
//! next, the most overloaded first, one per solve (an avalanche at fixed
//! platen, the static stand-in for what inertia carries in the explicit
//! run). The curve of these equilibria (each failure gives two rows at
//! one strain: before and after) is read by the explicit rule for sigma_c
//! ([`crate::analysis::compressive_strength_at_failure`], the sustained 5 %
//! drop of [`crate::analysis::readings`]), and the path stops once that
//! rule has its answer.
//!
//! It is small-strain like the rest of [`crate::statics`]: the geometry
//! (normals, levers, gaps) is the initial one, so it cannot follow the
//! finite-strain stiffening the explicit curve shows before its peak
//! (docs/statics.md). A piece cut loose by broken bonds is held by a ground
//! spring 1e-9 of the contact stiffness ([`EquilibriumSolver::with_ground`])
//! and its contacts are left open, as the network leaves out floppy
//! clusters from the start; two sides of a closed contact that move apart
//! by more than [`COLLAPSE_DISPLACEMENT`] radii end the path as a local
//! collapse (beyond small strain).
//!
//! Measured at the paper's 13 state points (docs/statics.md): it reaches
//! the sigma_c rule at 2, 38-70 % below the explicit sigma_c, ends early
//! (collapse, no convergence) at the others and is slower than the explicit
//! run: a diagnostic, not a route to sigma_c.

use super::StaticsError;
use super::equilibrium::{BondLoad, ContactState, Equilibrium, EquilibriumSolver, Start};
use super::linear_bond::{BondSpring, LinearBond};
use super::modulus::{StaticsOptions, crossing, ratio};
use super::network::{Motion, Network, root};
use crate::analysis::{ReadingOptions, StrengthOptions, compressive_strength_at_failure};
use crate::dem::System;
use crate::dem::laws::{FailureMode, LinearContact};
use crate::experiment::setup::Member;
use serde::Serialize;
use std::time::Instant;

/// Ground spring over the contact stiffness.
pub const GROUND_RATIO: f64 = 1e-9;
/// The two sides of a closed contact displaced by more than this many
/// radii relative to each other: a local collapse, beyond what a
/// small-strain solve represents.
pub const COLLAPSE_DISPLACEMENT: f64 = 2.0;

/// Settings of the failure path.
#[derive(Debug, Clone, PartialEq)]
pub struct FailurePathOptions {
    /// The linearisation, the load step (`steps_to_failure` steps up to the
    /// tangent's first failure), `max_strain` and the Newton iterations.
    pub statics: StaticsOptions,
    /// The explicit reading's sigma_c rule (sustained 5 % drop).
    pub strength: StrengthOptions,
    /// The path gives up after this many bond failures.
    pub max_failures: usize,
    /// Largest load step, strain (a quarter of the sustained rule's
    /// window, so the window is read on a few rows).
    pub max_step: f64,
}

impl Default for FailurePathOptions {
    fn default() -> Self {
        Self {
            statics: StaticsOptions::default(),
            strength: ReadingOptions::default().strength,
            max_failures: 1000,
            max_step: 2.5e-3,
        }
    }
}

/// One equilibrium of the failure path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FailurePoint {
    /// Axial strain.
    pub strain: f64,
    /// Top-platen stress, Pa (compression positive).
    pub stress: f64,
    /// Bonds broken so far.
    pub broken: usize,
}

/// A bond failure of the path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FailureEvent {
    /// Strain, stress (Pa) before the bond was removed.
    pub strain: f64,
    pub stress: f64,
    /// Index of the bond in the system's list.
    pub bond: usize,
    /// Which criterion.
    pub mode: FailureMode,
    /// Its load over its strength (1 for the bond that starts an
    /// avalanche, above for those the avalanche overloads).
    pub overload: f64,
}

/// A stress peak of the path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PathPeak {
    /// Pa.
    pub stress: f64,
    pub strain: f64,
    /// Bonds broken before it.
    pub broken: usize,
}

/// What the failure path found.
#[derive(Debug, Clone, Serialize)]
pub struct FailurePath {
    /// sigma_c by the explicit rule (sustained drop); none if the path
    /// ended first.
    pub sigma_c: Option<PathPeak>,
    /// The peak before the first 5 % drop with failures (not sustained).
    pub sigma_c_first_drop: Option<PathPeak>,
    /// The largest stress of the path.
    pub max_stress: f64,
    /// Bonds broken at the end, and in the network.
    pub broken: usize,
    pub bonds: usize,
    /// Why the path stopped.
    pub end: String,
    /// Every equilibrium (strain 0 first).
    pub points: Vec<FailurePoint>,
    /// Every failure in order.
    pub events: Vec<FailureEvent>,
    /// Equilibria solved, numeric factorisations.
    pub solves: usize,
    pub factorizations: usize,
    /// Wall-clock time, s.
    pub seconds: f64,
}

/// Load over strength of a bond: (ratio, mode).
fn overload(s: &BondSpring, l: &BondLoad) -> (f64, FailureMode) {
    let (t, sh) = ratio(s, l);
    let (t, sh) = (t / s.tensile_strength, sh / s.shear_strength);
    if t >= sh {
        (t, FailureMode::Tension)
    } else {
        (sh, FailureMode::Shear)
    }
}

struct Path<'a, 'n> {
    solver: EquilibriumSolver<'n>,
    net: &'n Network,
    height: f64,
    area: f64,
    opts: &'a FailurePathOptions,
    solves: usize,
}

impl Path<'_, '_> {
    fn solve(
        &mut self,
        strain: f64,
        from: &Equilibrium,
        predictor: &[f64],
    ) -> Result<Equilibrium, StaticsError> {
        self.solves += 1;
        let eq = self.solver.solve(
            strain * self.height,
            0.0,
            &from.contacts,
            predictor,
            Start::Step,
            self.opts.statics.max_iterations,
        )?;
        Ok(eq)
    }

    fn stress(&self, eq: &Equilibrium) -> f64 {
        eq.reaction_top / self.area
    }

    /// Largest relative displacement of a closed contact's two sides, in
    /// radii (a piece sliding over its neighbours).
    fn largest_move(&self, eq: &Equilibrium) -> f64 {
        eq.contacts
            .iter()
            .filter(|c| c.active)
            .map(|c| c.displacement.norm())
            .fold(0.0, f64::max)
            / self.net.radius
    }

    /// Release every sphere whose bonded cluster (intact bonds) no longer
    /// holds a gripped sphere or touches a wall at the start; returns how
    /// many were released now.
    fn release_loose(&mut self) -> usize {
        let net = self.net;
        let n = net.n_spheres;
        let mut parent: Vec<usize> = (0..n).collect();
        for (k, b) in net.bonds.iter().enumerate() {
            if self.solver.is_broken(k) || b.link.b >= n {
                continue;
            }
            let (x, y) = (root(&mut parent, b.link.a), root(&mut parent, b.link.b));
            if x != y {
                parent[x.max(y)] = x.min(y);
            }
        }
        let mut held = vec![false; n];
        for i in 0..n {
            if !matches!(net.motion[i], Motion::Free(_) | Motion::Excluded) {
                let r = root(&mut parent, i);
                held[r] = true;
            }
        }
        for c in &net.contacts {
            if c.link.b >= n && c.link.gap == 0.0 {
                let r = root(&mut parent, c.link.a);
                held[r] = true;
            }
        }
        let mut released = 0;
        for i in 0..n {
            if matches!(net.motion[i], Motion::Free(_)) && !self.solver.is_released(i) {
                let r = root(&mut parent, i);
                if !held[r] {
                    self.solver.release(i);
                    released += 1;
                }
            }
        }
        released
    }

    /// The intact bond nearest its strength at `eq`: (bond, load over
    /// strength, mode).
    fn most_loaded(&self, eq: &Equilibrium) -> Option<(usize, f64, FailureMode)> {
        let mut worst: Option<(usize, f64, FailureMode)> = None;
        for (k, (b, l)) in self.net.bonds.iter().zip(&eq.bonds).enumerate() {
            if self.solver.is_broken(k) {
                continue;
            }
            let (r, mode) = overload(&b.spring, l);
            if worst.is_none_or(|w| r > w.1) {
                worst = Some((k, r, mode));
            }
        }
        worst
    }
}

/// The failure path of `sim` with platens `member`, gauge length `height`
/// (m) and cross-section `area` (m^2), to sigma_c.
pub fn failure_path<B: LinearBond>(
    sim: &System<LinearContact, B>,
    member: &[Member],
    height: f64,
    area: f64,
    opts: &FailurePathOptions,
    mut progress: impl FnMut(&FailurePoint),
) -> Result<FailurePath, StaticsError> {
    let t0 = Instant::now();
    let net = Network::new(sim, member, &opts.statics.network)?;
    if net.spheres.load_bearing == 0 {
        return Err(StaticsError::NoLoadPath);
    }
    let kn = net.contacts.iter().map(|c| c.kn).fold(0.0, f64::max).max(
        net.bonds
            .iter()
            .map(|b| b.spring.normal)
            .fold(0.0, f64::max),
    );
    let mut solver = EquilibriumSolver::with_ground(&net, GROUND_RATIO * kn)?;
    let nc = net.contacts.len();
    let zero_contacts = vec![ContactState::default(); nc];
    let none = vec![0.0; net.dofs];
    let tan = solver.solve(
        height,
        0.0,
        &zero_contacts,
        &none,
        Start::Tangent,
        opts.statics.max_iterations,
    )?;
    // the step: the tangent's first failure over `steps_to_failure`
    let first = net
        .bonds
        .iter()
        .zip(&tan.bonds)
        .map(|(b, l)| overload(&b.spring, l).0)
        .fold(0.0, f64::max);
    let max_strain = opts.statics.max_strain;
    let step = if first > 0.0 {
        (1.0 / first) / opts.statics.steps_to_failure.max(1) as f64
    } else {
        max_strain / 32.0
    }
    .min(opts.max_step)
    .min(max_strain);
    let mut path = Path {
        solver,
        net: &net,
        height,
        area,
        opts,
        solves: 1,
    };
    let mut eq = Equilibrium {
        delta: 0.0,
        q: none.clone(),
        contacts: zero_contacts,
        bonds: vec![BondLoad::default(); net.bonds.len()],
        reaction_top: 0.0,
        reaction_bottom: 0.0,
        iterations: 0,
    };
    let mut strain = 0.0;
    // the equilibrium before `eq` on the same bonds: (strain, q)
    let mut prev: Option<(f64, Vec<f64>)> = None;
    let mut points = vec![FailurePoint {
        strain: 0.0,
        stress: 0.0,
        broken: 0,
    }];
    let mut events: Vec<FailureEvent> = Vec::new();
    let sustained = |pts: &[FailurePoint], o: &StrengthOptions| {
        let s: Vec<f64> = pts.iter().map(|p| p.strain).collect();
        let y: Vec<f64> = pts.iter().map(|p| p.stress).collect();
        let b: Vec<usize> = pts.iter().map(|p| p.broken).collect();
        compressive_strength_at_failure(&s, &y, &b, o).ok()
    };
    // an equilibrium after the last failure: a row, and the progress line
    let mut record = |pts: &mut Vec<FailurePoint>, strain: f64, stress: f64, broken: usize| {
        let p = FailurePoint {
            strain,
            stress,
            broken,
        };
        pts.push(p);
        progress(&p);
    };
    let end = loop {
        if events.len() >= opts.max_failures {
            break format!("{} bond failures (the path's limit)", opts.max_failures);
        }
        if let Some(s) = sustained(&points, &opts.strength).filter(|s| s.drop_found) {
            let dropped = s.drop_index.map_or(0.0, |k| points[k].strain);
            if strain >= dropped + opts.strength.sustain_strain {
                break "sigma_c established (sustained drop)".into();
            }
        }
        let next = strain + step;
        if next > max_strain * (1.0 + 1e-12) {
            break format!("strain {max_strain} reached");
        }
        // the step, predicted by the tangent (first step) or by linear
        // extrapolation of the last two equilibria of the same bonds
        let predictor: Vec<f64> = match &prev {
            Some(p) if strain > p.0 => {
                let w = (next - p.0) / (strain - p.0);
                eq.q.iter()
                    .zip(&p.1)
                    .map(|(a, b)| b + w * (a - b))
                    .collect()
            }
            _ if strain > 0.0 => eq.q.clone(),
            _ => tan.q.iter().map(|x| x * next).collect(),
        };
        // a step keeps its factor while the active set holds (measured
        // faster than iterating on the load path)
        path.solver.krylov_steps = false;
        let stepped = match path.solve(next, &eq, &predictor) {
            Ok(e) => e,
            Err(e) => break format!("{e} (stepping to strain {next:.4e})"),
        };
        let mut hit: Option<(f64, usize)> = None;
        for (k, b) in net.bonds.iter().enumerate() {
            if path.solver.is_broken(k) {
                continue;
            }
            if let Some((t, _)) = crossing(&b.spring, &eq.bonds[k], &stepped.bonds[k])
                && hit.is_none_or(|h| t < h.0)
            {
                hit = Some((t, k));
            }
        }
        let Some((t, _)) = hit else {
            prev = Some((strain, std::mem::take(&mut eq.q)));
            strain = next;
            eq = stepped;
            record(&mut points, strain, path.stress(&eq), events.len());
            continue;
        };
        // the equilibrium where the first bond reaches its strength
        let at = strain + t * step;
        let mut current = if t < 1.0 {
            let guess: Vec<f64> =
                eq.q.iter()
                    .zip(&stepped.q)
                    .map(|(a, b)| a + t * (b - a))
                    .collect();
            match path.solve(at, &eq, &guess) {
                Ok(e) => e,
                Err(e) => break format!("{e} (at strain {at:.4e})"),
            }
        } else {
            stepped
        };
        strain = at;
        points.push(FailurePoint {
            strain,
            stress: path.stress(&current),
            broken: events.len(),
        });
        // the avalanche at fixed platen. It opens with the most loaded bond
        // (the one the interpolation found may sit a hair under its
        // strength at the re-solved equilibrium: the active set is not
        // linear), then every bond at its strength, the most overloaded
        // first, one per solve
        // a failure changes the matrix by one bond: the kept factor
        // preconditions the re-solves
        path.solver.krylov_steps = true;
        prev = None;
        let mut failed = None;
        let mut opening = true;
        loop {
            let worst = if opening {
                path.most_loaded(&current)
            } else {
                path.most_loaded(&current).filter(|w| w.1 >= 1.0)
            };
            opening = false;
            let Some((k, r, mode)) = worst else {
                break;
            };
            events.push(FailureEvent {
                strain,
                stress: path.stress(&current),
                bond: net.bonds[k].bond,
                mode,
                overload: r,
            });
            path.solver.break_bond(k);
            path.release_loose();
            let guess = current.q.clone();
            match path.solve(strain, &current, &guess) {
                Ok(e) => current = e,
                Err(e) => {
                    failed = Some(format!(
                        "{e} (after {} bond failures at strain {strain:.4e})",
                        events.len()
                    ));
                    break;
                }
            }
            if std::env::var_os("SHSDEM_FP_TRACE").is_some() {
                let mut w = (0, 0.0);
                for (i, c) in current.contacts.iter().enumerate() {
                    if c.active && c.displacement.norm() > w.1 {
                        w = (i, c.displacement.norm());
                    }
                }
                let l = &net.contacts[w.0].link;
                eprintln!(
                    "fp: broke {k} r {r:.4}: contact {} ({}-{}, gap0 {:.2e}, bonded {}) |dU| {:.3e} R, n.dU {:.3e} R, fn {:.3e}, slip {}, it {}, move before {:.3e}",
                    w.0,
                    l.a,
                    l.b,
                    l.gap,
                    net.contacts[w.0].bonded,
                    w.1 / net.radius,
                    current.contacts[w.0].displacement.dot(&l.normal) / net.radius,
                    current.contacts[w.0].normal_force,
                    current.contacts[w.0].slip,
                    current.iterations,
                    path.largest_move(&eq)
                );
            }
            if path.largest_move(&current) > COLLAPSE_DISPLACEMENT {
                failed = Some(format!(
                    "local collapse at strain {strain:.4e} after {} bond failures: a closed \
                     contact slid by more than {COLLAPSE_DISPLACEMENT} radii (beyond small strain)",
                    events.len()
                ));
                break;
            }
            if events.len() >= opts.max_failures {
                break;
            }
        }
        eq = current;
        record(&mut points, strain, path.stress(&eq), events.len());
        if let Some(why) = failed {
            break why;
        }
    };
    let peak = |s: &crate::analysis::Strength| PathPeak {
        stress: s.sigma_c,
        strain: s.strain_c,
        broken: points[s.index].broken,
    };
    let sigma_c = sustained(&points, &opts.strength)
        .filter(|s| s.drop_found)
        .map(|s| peak(&s));
    let sigma_c_first_drop = sustained(
        &points,
        &StrengthOptions {
            sustain_strain: 0.0,
            ..opts.strength.clone()
        },
    )
    .filter(|s| s.drop_found)
    .map(|s| peak(&s));
    Ok(FailurePath {
        sigma_c,
        sigma_c_first_drop,
        max_stress: points.iter().map(|p| p.stress).fold(0.0, f64::max),
        broken: events.len(),
        bonds: net.bonds.len(),
        end,
        points,
        events,
        solves: path.solves,
        factorizations: path.solver.factorizations,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
