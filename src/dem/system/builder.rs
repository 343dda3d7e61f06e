//! [`SystemBuilder`]: particles, bonds (explicit pairs and the gap rule),
//! walls and parameters, validated; `build` evaluates the forces once so the
//! first step starts from a consistent state.

use super::chunks::{CHUNK, MAX_WALLS, NO_PAIR, Partial};
use super::kinematics::sphere_pair;
use super::scratch::{Reserved, Scratch};
use super::{Bond, Energies, Simulation, Slot, System};
use crate::dem::laws::{BondLaw, ContactLaw, LinearContact, PairForce, ParallelBond};
use crate::dem::neighbor::{Csr, NeighborList};
use crate::dem::params::{MaterialParams, SolverParams};
use crate::dem::state::{ParticleSpec, ParticleState};
use crate::dem::walls::Wall;
use crate::error::{Error, Result};

/// The widest gap of an explicitly bonded pair, over the sum of the radii:
/// the gap rule bonds at 0.015 of it; a pair whose centres are farther
/// apart than the sum of its diameters is refused as a mistake.
pub const MAX_BOND_GAP_RATIO: f64 = 1.0;
use crate::space::PeriodicBox;
use nalgebra::Vector3;
use std::sync::Arc;

/// Builder of a [`System`].
#[derive(Debug, Clone)]
pub struct SystemBuilder {
    bx: PeriodicBox,
    material: MaterialParams,
    solver: SolverParams,
    particles: Vec<ParticleSpec>,
    bond_pairs: Vec<(usize, usize)>,
    gap_ratio: Option<f64>,
    walls: Vec<Wall>,
}

impl SystemBuilder {
    /// Start with a box (e.g. periodic in x and y, open in z) and Table I defaults.
    pub fn new(bx: PeriodicBox) -> Self {
        Self {
            bx,
            material: MaterialParams::default(),
            solver: SolverParams::default(),
            particles: Vec::new(),
            bond_pairs: Vec::new(),
            gap_ratio: None,
            walls: Vec::new(),
        }
    }
    /// Material parameters.
    pub fn material(mut self, m: MaterialParams) -> Self {
        self.material = m;
        self
    }
    /// Solver parameters.
    pub fn solver(mut self, s: SolverParams) -> Self {
        self.solver = s;
        self
    }
    /// Add one sphere.
    pub fn particle(mut self, p: ParticleSpec) -> Self {
        self.particles.push(p);
        self
    }
    /// Add spheres.
    pub fn particles(mut self, ps: impl IntoIterator<Item = ParticleSpec>) -> Self {
        self.particles.extend(ps);
        self
    }
    /// Add spheres of one radius at `positions`, at rest.
    pub fn spheres(self, positions: &[Vector3<f64>], radius: f64) -> Self {
        self.particles(positions.iter().map(|p| ParticleSpec::new(*p, radius)))
    }
    /// Bond an explicit pair.
    pub fn bond(mut self, i: usize, j: usize) -> Self {
        self.bond_pairs.push((i, j));
        self
    }
    /// Bond explicit pairs.
    pub fn bonds(mut self, pairs: impl IntoIterator<Item = (usize, usize)>) -> Self {
        self.bond_pairs.extend(pairs);
        self
    }
    /// Also bond every pair with gap < `g_rel` (R1 + R2) (default rule: 0.015).
    pub fn bonds_by_gap(mut self, g_rel: f64) -> Self {
        self.gap_ratio = Some(g_rel);
        self
    }
    /// Add a wall.
    pub fn wall(mut self, w: Wall) -> Self {
        self.walls.push(w);
        self
    }

    /// Build with the paper's laws.
    pub fn build(self) -> Result<Simulation> {
        let c = LinearContact::from_params(&self.material.linear_contact());
        let b = ParallelBond::from_params(&self.material.parallel_bond());
        self.build_with(c, b)
    }

    /// Build with any laws (validated parameters are still those of `material`).
    pub fn build_with<C: ContactLaw, B: BondLaw>(
        self,
        contact: C,
        bond: B,
    ) -> Result<System<C, B>> {
        self.material.validate()?;
        self.solver.validate()?;
        let bx = self.bx;
        for a in 0..3 {
            if !(bx.lengths[a] > 0.0 && bx.lengths[a].is_finite()) {
                return Err(Error::invalid("box.lengths", bx.lengths[a], "(0, inf)"));
            }
        }
        if bx.is_tilted() {
            // the drift, the pair kinematics and the walls assume an
            // orthorhombic box; the deforming cell of issue 27 brings the rest
            return Err(Error::invalid(
                "box.tilt",
                format!("{:?}", bx.tilt),
                "[0, 0, 0]: the solver does not step a triclinic box yet",
            ));
        }
        if self.particles.is_empty() {
            return Err(Error::invalid("particles", 0, "at least one particle"));
        }
        let mut state = ParticleState::default();
        let mut r_max: f64 = 0.0;
        let (mut zlo, mut zhi) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in &self.particles {
            if !(p.radius > 0.0 && p.radius.is_finite()) {
                return Err(Error::invalid("particle.radius", p.radius, "(0, inf)"));
            }
            let rho = p.density.unwrap_or(self.material.density);
            if !(rho > 0.0 && rho.is_finite()) {
                return Err(Error::invalid("particle.density", rho, "(0, inf)"));
            }
            let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
            if !finite(&p.position) || !finite(&p.velocity) || !finite(&p.angular_velocity) {
                return Err(Error::invalid(
                    "particle.position/velocity",
                    format!("{:?}", p.position),
                    "finite",
                ));
            }
            r_max = r_max.max(p.radius);
            zlo = zlo.min(p.position.z);
            zhi = zhi.max(p.position.z);
            let mut s = p.clone();
            s.position = bx.wrap(s.position);
            state.push(&s, rho);
        }
        if self.walls.len() > MAX_WALLS {
            return Err(Error::invalid(
                "walls",
                self.walls.len(),
                format!("at most {MAX_WALLS} walls"),
            ));
        }
        for w in &self.walls {
            w.validate()?;
            // a wall sees the wrapped positions: it may bound open axes only
            if (0..3).any(|a| bx.periodic[a] && w.normal[a] != 0.0) {
                return Err(Error::invalid(
                    "wall.normal",
                    format!("[{}, {}, {}]", w.normal.x, w.normal.y, w.normal.z),
                    "no component along a periodic axis",
                ));
            }
            if w.normal.z != 0.0 {
                zlo = zlo.min(w.point.z);
                zhi = zhi.max(w.point.z);
            }
        }
        let skin = self.solver.skin_ratio * r_max;
        let cutoff = 2.0 * r_max + skin;
        if bx.min_periodic_side() <= 2.0 * cutoff {
            return Err(Error::invalid(
                "box.lengths",
                bx.min_periodic_side(),
                format!(
                    "> {} along periodic axes (twice the contact cutoff 2 R_max + skin, for a unique minimum image)",
                    2.0 * cutoff
                ),
            ));
        }
        let n = state.len();
        // Bonds: explicit pairs plus the gap rule.
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for &(i, j) in &self.bond_pairs {
            if i >= n || j >= n || i == j {
                return Err(Error::invalid(
                    "bonds",
                    format!("({i}, {j})"),
                    format!("two different particle indices in [0, {n})"),
                ));
            }
            // a bond is a short beam between neighbours: one across a gap
            // wider than the two radii (20 R apart was bonded silently) is
            // a wrong index, not a bond
            let sum = state.radius[i] + state.radius[j];
            let d = bx.delta(&state.position[i], &state.position[j]).norm();
            if d - sum > MAX_BOND_GAP_RATIO * sum {
                return Err(Error::invalid(
                    "bonds",
                    format!(
                        "({i}, {j}), whose gap is {:.3} (R_i + R_j) (centres {d:.6e} m apart)",
                        (d - sum) / sum
                    ),
                    format!("pairs with a gap of at most {MAX_BOND_GAP_RATIO} (R_i + R_j)"),
                ));
            }
            pairs.push((i.min(j) as u32, i.max(j) as u32));
        }
        let lo = [0.0, 0.0, zlo - cutoff];
        let hi = [bx.lengths[0], bx.lengths[1], zhi + cutoff];
        // spheres that start overlapping past the stability limit are an
        // input error, named by pair (the overlap check at step 1 blamed
        // the time step)
        let mut nl = NeighborList::new(&bx, r_max, 1e-12 * r_max, lo, hi);
        nl.rebuild(&bx, &state.position, &state.radius);
        let limit = self.solver.max_overlap_ratio;
        let worst = nl
            .pairs()
            .iter()
            .map(|&(i, j)| {
                let (iu, ju) = (i as usize, j as usize);
                let sum = state.radius[iu] + state.radius[ju];
                let d = bx.delta(&state.position[iu], &state.position[ju]).norm();
                let ratio = (sum - d) / state.radius[iu].min(state.radius[ju]);
                (ratio, iu.min(ju), iu.max(ju))
            })
            .filter(|&(ratio, _, _)| ratio > limit)
            .min_by_key(|&(_, i, j)| (i, j));
        if let Some((ratio, i, j)) = worst {
            return Err(Error::Other(format!(
                "particles {i} and {j} overlap by {ratio:.3} of the smaller radius at the \
                 start, more than `max_overlap_ratio` = {limit}: move them apart (this is the \
                 input, not the time step)"
            )));
        }
        if let Some(g) = self.gap_ratio {
            if !(0.0..1.0).contains(&g) {
                return Err(Error::invalid("bond_gap_ratio", g, "[0, 1)"));
            }
            let mut nl =
                NeighborList::new(&bx, r_max, (2.0 * g * r_max).max(1e-12 * r_max), lo, hi);
            nl.rebuild(&bx, &state.position, &state.radius);
            for &(i, j) in nl.pairs() {
                let (iu, ju) = (i as usize, j as usize);
                let sum = state.radius[iu] + state.radius[ju];
                let d = bx.delta(&state.position[iu], &state.position[ju]).norm();
                if d - sum < g * sum {
                    pairs.push((i, j));
                }
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        let mut bonds = Vec::with_capacity(pairs.len());
        for &(i, j) in &pairs {
            let k = sphere_pair(&state, &bx, None, i as usize, j as usize, 0.0);
            bonds.push(Bond {
                i,
                j,
                intact: true,
                state: bond.create(&k),
                failure: None,
            });
        }
        let mut bond_csr = Csr::default();
        bond_csr.build(n, CHUNK, pairs.iter().copied());
        let neighbors = NeighborList::new(&bx, r_max, skin, lo, hi);
        let pool = if self.solver.threads > 0 {
            Some(Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(self.solver.threads)
                    .build()
                    .map_err(|e| Error::Other(e.to_string()))?,
            ))
        } else {
            None
        };
        let nw = self.walls.len();
        let energy_floor: f64 = state
            .mass
            .iter()
            .zip(&state.radius)
            .map(|(m, r)| {
                let rho = m / (4.0 / 3.0 * std::f64::consts::PI * r.powi(3));
                1e-6 * m * self.material.contact_modulus / rho
            })
            .sum();
        let nb = pairs.len();
        let wall_slots = n * nw.max(1);
        let mut sys = System {
            bx,
            material: self.material,
            solver: self.solver,
            contact_law: contact,
            bond_law: bond,
            state,
            bonds,
            bond_id: (0..nb as u32).collect(),
            bond_slot: (0..nb as u32).collect(),
            neighbors,
            contact_states: Vec::new(),
            contact_live: Vec::new(),
            walls: self.walls,
            wall_states: vec![C::State::default(); wall_slots],
            wall_live: vec![false; wall_slots],
            wall_forces: vec![Vector3::zeros(); nw],
            cell: None,
            dt: 0.0,
            step: 0,
            time: 0.0,
            events: Vec::new(),
            energy: Energies::default(),
            energy_budget: 0.0,
            energy_floor,
            state_touched: false,
            scratch: Scratch {
                bond_out: vec![PairForce::default(); nb],
                bond_failure_point: vec![Vector3::zeros(); nb],
                contact_out: Vec::new(),
                wall_out: vec![Slot::default(); wall_slots],
                forces_totals: Partial::default(),
                bond_pair: vec![NO_PAIR; nb],
                free_pairs: Reserved::default(),
                bond_cut: Vec::new(),
                pair_cut: Vec::new(),
                free_cut: Vec::new(),
                bond_csr,
                contact_csr: Csr::default(),
                kick_h: f64::NAN,
                h_over_mass: Vec::new(),
                h_over_inertia: Vec::new(),
                external_loads: true,
                work_buf: vec![0.0; n],
                partials: Vec::new(),
                energy_buf: Vec::new(),
                virial_buf: Vec::new(),
                bond_scratch: Reserved(Vec::with_capacity(nb)),
                force_scratch: Reserved(Vec::with_capacity(nb)),
                id_scratch: Reserved(Vec::with_capacity(nb)),
                old_pairs: Vec::new(),
                old_states: Vec::new(),
                pool,
            },
        };
        sys.scratch.external_loads = sys.state.has_external_loads();
        sys.rebuild_contacts();
        sys.dt = match sys.solver.dt {
            Some(dt) => dt,
            None => sys.solver.dt_factor * sys.critical_time_scale(),
        };
        // bonds are created stress-free: no failure at the first evaluation
        let _ = sys.run_in_pool(|s| s.compute_forces(false));
        let e = sys.energies();
        sys.energy_budget = e.mechanical();
        Ok(sys)
    }
}
