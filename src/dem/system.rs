//! The simulation: particles, bonds, contacts, walls and the step loop.
//!
//! One step (velocity Verlet, translation and rotation):
//! 1. half kick v += F/m dt/2, w += T/I dt/2 (skipped for prescribed motion),
//!    drift x += v dt, q <- exp(w dt) q, wrap x into the box; walls move;
//! 2. rebuild the contact neighbour list if some particle moved > skin/2;
//! 3. forces: every bond, listed contact pair and sphere-wall pair evaluated
//!    (in parallel, by fixed chunks of body 1) into its own slot, and added
//!    at once into the bodies that lie in the chunk; the loads on a body 2
//!    of another chunk are added afterwards from their slots in a fixed
//!    order (CSR), so results are bit-identical for any number of rayon
//!    threads; optional local damping;
//! 4. half kick; work/energy bookkeeping; stability checks.
//!
//! Three parallel passes per step, each over fixed chunks of `CHUNK` (64)
//! particles (reductions summed per chunk, then in chunk order): (1) kick,
//! drift and the largest displacement; (3a) bonds and contact pairs, split
//! by the chunk of body 1 (bonds and pairs are sorted by (i, j); the contact
//! of an intact bonded pair is evaluated with its bond, from the bond's
//! kinematics, the other listed pairs after the bonds; forces, torques,
//! dissipation and largest overlap accumulated per chunk); (3b) wall
//! contacts, the loads from other chunks, local damping, the wall forces,
//! and the second half kick (4) with the work and the finite check.
//! Nothing is allocated in a step (buffers are reused; a neighbour rebuild
//! may grow them).
//!
//! Forces are evaluated with the half-step velocities, so the incremental
//! displacements V_c dt are exactly the displacements of the drift.

use crate::dem::laws::{
    BondLaw, BondReport, ContactLaw, Failure, FailureMode, LinearContact, PairForce, PairKind,
    PairKinematics, PairKinematics4, ParallelBond,
    simd::{F4, V4},
};
use crate::dem::neighbor::{Csr, NeighborList};
use crate::dem::params::{MaterialParams, SolverParams};
use crate::dem::stability;
use crate::dem::state::{ParticleSpec, ParticleState};
use crate::dem::walls::Wall;
use crate::error::{Error, Result};
use crate::space::PeriodicBox;
use nalgebra::{UnitQuaternion, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The system with the paper's laws.
pub type Simulation = System<LinearContact, ParallelBond>;

/// Default bond creation rule: gap < 1.5 % of the mean diameter R1 + R2.
pub const DEFAULT_BOND_GAP_RATIO: f64 = 0.015;

/// Minimum slice length per rayon task of the bond-only benchmark pass.
const MIN_LEN: usize = 128;

/// One bond: a pair i < j, its law state, intact flag and failure (if any).
#[derive(Debug, Clone)]
pub struct Bond<S> {
    /// First particle (i < j).
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// False once failed (never restored).
    pub intact: bool,
    /// Law state.
    pub state: S,
    /// How it failed.
    pub failure: Option<Failure>,
}

/// A bond failure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FailureEvent {
    /// Step at which it failed.
    pub step: u64,
    /// Time, s.
    pub time: f64,
    /// The bond's id (its index in [`System::bonds`]).
    pub bond: usize,
    /// First particle.
    pub i: usize,
    /// Second particle.
    pub j: usize,
    /// Mode.
    pub mode: FailureMode,
    /// Contact point at failure, m.
    pub contact_point: Vector3<f64>,
    /// Eq. 4 at failure, Pa.
    pub sigma_t_max: f64,
    /// Eq. 5 at failure, Pa.
    pub sigma_s_max: f64,
}

/// Energy account, J.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Energies {
    /// sum m v^2 / 2.
    pub kinetic_translational: f64,
    /// sum I w^2 / 2.
    pub kinetic_rotational: f64,
    /// Elastic energy of intact bonds.
    pub bond_elastic: f64,
    /// Elastic energy of contacts (sphere-sphere and sphere-wall).
    pub contact_elastic: f64,
    /// Work done on the particles by the walls since the start.
    pub work_walls: f64,
    /// Work done by external forces/torques and by prescribed motion since the start.
    pub work_external: f64,
    /// Energy dissipated by dashpots, friction slip, contact opening (shear
    /// spring energy) and local damping, as booked by the laws (see
    /// [`crate::dem::laws::linear_contact`]); the account closes to the
    /// O(dt^2) energy error of Verlet (`tests/dem_invariants.rs`).
    pub dissipated: f64,
    /// Elastic energy lost when bonds failed.
    pub released_by_failures: f64,
}

impl Energies {
    /// Kinetic + elastic.
    pub fn mechanical(&self) -> f64 {
        self.kinetic_translational
            + self.kinetic_rotational
            + self.bond_elastic
            + self.contact_elastic
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    force: PairForce,
    energy: f64,
    dissipated: f64,
    overlap_ratio: f64,
}

/// Per-chunk partial sums of a step (fixed chunks of [`CHUNK`] items, summed
/// in chunk order afterwards: deterministic for any thread count).
#[derive(Debug, Clone, Copy, Default)]
struct Partial {
    work: f64,
    dissipated: f64,
    max_overlap: f64,
    max_disp2: f64,
    non_finite: bool,
    wall_force: [Vector3<f64>; MAX_WALLS],
}

/// Particles per chunk of the parallel passes and of their deterministic
/// reductions. Small chunks keep the threads evenly loaded, so none idles
/// long enough within a pass to go to sleep (waking a thread costs tens of
/// microseconds, a large part of a step): 64 measured best on the benchmark
/// (2 threads 1.5x -> 1.85x with 256).
const CHUNK: usize = 64;

/// No listed contact pair (see `System::bond_pair`).
const NO_PAIR: u32 = u32::MAX;

/// Most walls a system may have (fixed-size per-step buffers).
pub const MAX_WALLS: usize = 8;

/// Fold partials in their (chunk) order.
fn fold_partials(buf: &[Partial]) -> Partial {
    let mut t = Partial::default();
    for p in buf {
        t.work += p.work;
        t.dissipated += p.dissipated;
        t.max_overlap = t.max_overlap.max(p.max_overlap);
        t.max_disp2 = t.max_disp2.max(p.max_disp2);
        t.non_finite |= p.non_finite;
        for (a, b) in t.wall_force.iter_mut().zip(&p.wall_force) {
            *a += b;
        }
    }
    t
}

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
        let c = LinearContact::new(&self.material);
        let b = ParallelBond::new(&self.material);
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
            zlo = zlo.min(w.z);
            zhi = zhi.max(w.z);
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
            pairs.push((i.min(j) as u32, i.max(j) as u32));
        }
        let lo = [0.0, 0.0, zlo - cutoff];
        let hi = [bx.lengths[0], bx.lengths[1], zhi + cutoff];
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
            let k = sphere_pair(&state, &bx, i as usize, j as usize, 0.0);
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
        let mut sys = System {
            state,
            bx,
            material: self.material,
            solver: self.solver,
            contact_law: contact,
            bond_law: bond,
            bonds,
            bond_id: (0..pairs.len() as u32).collect(),
            bond_slot: (0..pairs.len() as u32).collect(),
            bond_scratch: Vec::with_capacity(pairs.len()),
            force_scratch: Vec::with_capacity(pairs.len()),
            id_scratch: Vec::with_capacity(pairs.len()),
            bond_out: vec![PairForce::default(); pairs.len()],
            bond_failure_point: vec![Vector3::zeros(); pairs.len()],
            bond_csr,
            neighbors,
            contact_states: Vec::new(),
            contact_out: Vec::new(),
            contact_live: Vec::new(),
            contact_csr: Csr::default(),
            old_pairs: Vec::new(),
            old_states: Vec::new(),
            bond_pair: vec![NO_PAIR; pairs.len()],
            free_pairs: Vec::new(),
            bond_cut: Vec::new(),
            pair_cut: Vec::new(),
            free_cut: Vec::new(),
            walls: self.walls,
            wall_states: vec![C::State::default(); n * nw.max(1)],
            wall_out: vec![Slot::default(); n * nw.max(1)],
            wall_live: vec![false; n * nw.max(1)],
            wall_forces: vec![Vector3::zeros(); nw],
            work_buf: vec![0.0; n],
            dt: 0.0,
            step: 0,
            time: 0.0,
            events: Vec::new(),
            energy: Energies::default(),
            energy_budget: 0.0,
            energy_floor,
            state_touched: false,
            kick_h: f64::NAN,
            h_over_mass: Vec::new(),
            h_over_inertia: Vec::new(),
            external_loads: true,
            partials: Vec::new(),
            energy_buf: Vec::new(),
            forces_totals: Partial::default(),
            pool,
        };
        sys.external_loads = sys.state.has_external_loads();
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

/// Particles, bonds, contacts, walls and their laws; see the module docs.
pub struct System<C: ContactLaw, B: BondLaw> {
    state: ParticleState,
    bx: PeriodicBox,
    material: MaterialParams,
    solver: SolverParams,
    contact_law: C,
    bond_law: B,
    /// The bonds in evaluation order: sorted by (i, j) when built; after
    /// failures, per particle chunk the intact bonds first (still sorted) and
    /// the broken ones after, so groups of four stay intact (SIMD lanes).
    /// The per-bond arrays below follow this order; the public accessors use
    /// the bond's id (its index when built) through `bond_slot`.
    bonds: Vec<Bond<B::State>>,
    /// Per slot: the bond's id.
    bond_id: Vec<u32>,
    /// Per id: the bond's slot.
    bond_slot: Vec<u32>,
    /// Room for reordering the bonds without allocating inside a step.
    bond_scratch: Vec<Bond<B::State>>,
    force_scratch: Vec<PairForce>,
    id_scratch: Vec<u32>,
    bond_out: Vec<PairForce>,
    /// Contact point of a bond that failed in this step's pass, read by the
    /// failure scan of the same step (before `compact_bonds`; not reordered).
    bond_failure_point: Vec<Vector3<f64>>,
    bond_csr: Csr,
    neighbors: NeighborList,
    contact_states: Vec<C::State>,
    contact_out: Vec<Slot>,
    /// Per pair: its slot is non-default (touching, or holding the last
    /// dissipation of a separation). A byte per pair, so the pair pass skips
    /// idle pairs after the gap test; a slot that is not live is all zero.
    contact_live: Vec<bool>,
    contact_csr: Csr,
    old_pairs: Vec<(u32, u32)>,
    old_states: Vec<C::State>,
    /// Per bond: the index of its pair in the contact neighbour list
    /// ([`NO_PAIR`] when not listed or the bond is broken). The bond pass
    /// evaluates the contact of an intact bonded pair with the bond's
    /// kinematics; the contact pass takes only `free_pairs`.
    bond_pair: Vec<u32>,
    /// Listed contact pairs without an intact bond (increasing).
    free_pairs: Vec<u32>,
    /// Per particle chunk c (and one past the last): the number of bonds,
    /// listed pairs and `free_pairs` with body 1 < c CHUNK (the split points
    /// of the pair pass, refreshed with the lists).
    bond_cut: Vec<u32>,
    pair_cut: Vec<u32>,
    free_cut: Vec<u32>,
    walls: Vec<Wall>,
    wall_states: Vec<C::State>,
    wall_out: Vec<Slot>,
    wall_live: Vec<bool>,
    wall_forces: Vec<Vector3<f64>>,
    work_buf: Vec<f64>,
    dt: f64,
    step: u64,
    time: f64,
    events: Vec<FailureEvent>,
    energy: Energies,
    energy_budget: f64,
    energy_floor: f64,
    state_touched: bool,
    /// The half step dt/2 for which `h_over_mass` and `h_over_inertia` hold
    /// (NaN: not computed yet).
    kick_h: f64,
    /// Per particle (dt/2)/m and (dt/2)/I, the kick factors, refreshed when
    /// dt changes or the state was handed out mutably (the same quotients
    /// the kicks computed every step, without the divisions).
    h_over_mass: Vec<f64>,
    h_over_inertia: Vec<f64>,
    /// Some particle has a non-zero external force or torque (refreshed when
    /// the state was handed out mutably); passes skip reading them otherwise.
    external_loads: bool,
    partials: Vec<Partial>,
    energy_buf: Vec<f64>,
    forces_totals: Partial,
    pool: Option<Arc<rayon::ThreadPool>>,
}

impl<C: ContactLaw + Clone, B: BondLaw + Clone> Clone for System<C, B> {
    fn clone(&self) -> Self {
        Self {
            state: self.state.clone(),
            bx: self.bx,
            material: self.material.clone(),
            solver: self.solver.clone(),
            contact_law: self.contact_law.clone(),
            bond_law: self.bond_law.clone(),
            bonds: self.bonds.clone(),
            bond_id: self.bond_id.clone(),
            bond_slot: self.bond_slot.clone(),
            bond_scratch: Vec::with_capacity(self.bond_scratch.capacity()),
            force_scratch: Vec::with_capacity(self.force_scratch.capacity()),
            id_scratch: Vec::with_capacity(self.id_scratch.capacity()),
            bond_out: self.bond_out.clone(),
            bond_failure_point: self.bond_failure_point.clone(),
            bond_csr: self.bond_csr.clone(),
            neighbors: self.neighbors.clone(),
            contact_states: self.contact_states.clone(),
            contact_out: self.contact_out.clone(),
            contact_live: self.contact_live.clone(),
            contact_csr: self.contact_csr.clone(),
            old_pairs: self.old_pairs.clone(),
            old_states: self.old_states.clone(),
            bond_pair: self.bond_pair.clone(),
            free_pairs: self.free_pairs.clone(),
            bond_cut: self.bond_cut.clone(),
            pair_cut: self.pair_cut.clone(),
            free_cut: self.free_cut.clone(),
            walls: self.walls.clone(),
            wall_states: self.wall_states.clone(),
            wall_out: self.wall_out.clone(),
            wall_live: self.wall_live.clone(),
            wall_forces: self.wall_forces.clone(),
            work_buf: self.work_buf.clone(),
            dt: self.dt,
            step: self.step,
            time: self.time,
            events: self.events.clone(),
            energy: self.energy,
            energy_budget: self.energy_budget,
            energy_floor: self.energy_floor,
            state_touched: self.state_touched,
            kick_h: self.kick_h,
            h_over_mass: self.h_over_mass.clone(),
            h_over_inertia: self.h_over_inertia.clone(),
            external_loads: self.external_loads,
            partials: self.partials.clone(),
            energy_buf: self.energy_buf.clone(),
            forces_totals: self.forces_totals,
            pool: self.pool.clone(),
        }
    }
}

/// q <- exp(dth) q: the rotation by the vector `dth` (rad) applied after `q`,
/// with the small-angle series for the half angle; renormalised (first-order
/// Newton step, no square root) so round-off cannot accumulate.
#[inline(always)]
fn rotate_by(q: &UnitQuaternion<f64>, dth: &Vector3<f64>) -> UnitQuaternion<f64> {
    let a2 = dth.norm_squared();
    if a2 == 0.0 {
        return *q;
    }
    // exp(dth/2) = (cos(a/2), sin(a/2)/a dth); series below a = 1e-2
    // (truncation ~a^6/1e5 < 1e-17), no square root or division.
    let (c, s_over_a) = if a2 < 1e-4 {
        (
            1.0 - a2 * 0.125 * (1.0 - a2 * (1.0 / 48.0)),
            0.5 * (1.0 - a2 * (1.0 / 24.0) * (1.0 - a2 * (1.0 / 80.0))),
        )
    } else {
        let a = a2.sqrt();
        let (s, c) = (0.5 * a).sin_cos();
        (c, s / a)
    };
    let v = dth * s_over_a;
    let r = nalgebra::Quaternion::new(c, v.x, v.y, v.z);
    let mut out = UnitQuaternion::new_unchecked(r * q.quaternion());
    out.renormalize_fast();
    out
}

/// Inputs of the first half kick and drift.
struct DriftCtx<'a> {
    force: &'a [Vector3<f64>],
    torque: &'a [Vector3<f64>],
    hm: &'a [f64],
    hi: &'a [f64],
    ft: &'a [bool],
    fr: &'a [bool],
    ef: &'a [Vector3<f64>],
    et: &'a [Vector3<f64>],
    external: bool,
    /// Positions at the last neighbour build.
    reference: &'a [Vector3<f64>],
    bx: PeriodicBox,
    dt: f64,
}

/// First half kick and drift of particle `i`; its work of external loads and
/// prescribed motion into `work`. Returns its squared displacement since the
/// last neighbour build.
#[inline(always)]
fn drift_one(
    c: &DriftCtx<'_>,
    i: usize,
    x: &mut Vector3<f64>,
    v: &mut Vector3<f64>,
    w: &mut Vector3<f64>,
    q: &mut UnitQuaternion<f64>,
    work: &mut f64,
) -> f64 {
    let (dt, bx) = (c.dt, &c.bx);
    if !c.ft[i] {
        *v += c.force[i] * c.hm[i];
    }
    if !c.fr[i] {
        *w += c.torque[i] * c.hi[i];
    }
    let dx = *v * dt;
    let dth = *w * dt;
    *x = bx.wrap_near(*x + dx);
    let disp2 = bx.delta_wrapped(&c.reference[i], x).norm_squared();
    *q = rotate_by(q, &dth);
    // work of external loads; prescribed motion: the constraint
    // balances the other forces (half now, half after the new forces)
    let mut wk = if c.external {
        c.ef[i].dot(&dx) + c.et[i].dot(&dth)
    } else {
        0.0
    };
    if c.ft[i] {
        wk -= 0.5 * c.force[i].dot(&dx);
    }
    if c.fr[i] {
        wk -= 0.5 * c.torque[i].dot(&dth);
    }
    *work = wk;
    disp2
}

/// [`drift_one`] of particles `i..i + 4` in SIMD lanes (the same operations
/// lane by lane, so the same bits), squared displacements max-ed into `m`.
/// Only for the common case (no external load, no prescribed motion, a
/// wrap by at most one box length, a rotation inside the series of
/// [`rotate_by`]); returns false, having written nothing, otherwise.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn drift4(
    c: &DriftCtx<'_>,
    i: usize,
    x: &mut [Vector3<f64>],
    v: &mut [Vector3<f64>],
    w: &mut [Vector3<f64>],
    q: &mut [UnitQuaternion<f64>],
    work: &mut [f64],
    m: &mut F4,
) -> bool {
    let r = i..i + 4;
    if c.external || c.ft[r.clone()].iter().chain(&c.fr[r]).any(|&b| b) {
        return false;
    }
    let g = |s: &[Vector3<f64>]| V4::gather([&s[0], &s[1], &s[2], &s[3]]);
    let gi = |s: &[Vector3<f64>]| V4::gather([&s[i], &s[i + 1], &s[i + 2], &s[i + 3]]);
    let si = |s: &[f64]| F4([s[i], s[i + 1], s[i + 2], s[i + 3]]);
    let dt = F4::splat(c.dt);
    let vn = g(v) + gi(c.force).scale(si(c.hm));
    let wn = g(w) + gi(c.torque).scale(si(c.hi));
    let dx = vn.scale(dt);
    let dth = wn.scale(dt);
    // `PeriodicBox::wrap_near`, then `delta_wrapped` from the reference
    let mut xn = g(x) + dx;
    let mut d = xn - gi(c.reference);
    let mut ok = true;
    for (a, (xa, da)) in [
        (&mut xn.x, &mut d.x),
        (&mut xn.y, &mut d.y),
        (&mut xn.z, &mut d.z),
    ]
    .into_iter()
    .enumerate()
    {
        if c.bx.periodic[a] {
            let l = c.bx.lengths[a];
            let p = xa.0;
            let pw = F4::from_fn(|k| {
                if p[k] >= l {
                    p[k] - l
                } else if p[k] < 0.0 {
                    p[k] + l
                } else {
                    p[k]
                }
            });
            ok &= pw.ge_mask(F4::splat(0.0)) & pw.lt_mask(F4::splat(l)) == 0xF;
            *xa = pw;
            // (the separation from the wrapped position)
            let rf = [
                c.reference[i],
                c.reference[i + 1],
                c.reference[i + 2],
                c.reference[i + 3],
            ];
            let h = 0.5 * l;
            *da = F4::from_fn(|k| {
                let e = pw.0[k] - rf[k][a];
                if e > h {
                    e - l
                } else if e < -h {
                    e + l
                } else {
                    e
                }
            });
        }
    }
    // `rotate_by`, series branch (a2 == 0 keeps q)
    let a2 = dth.dot(&dth);
    let series = a2.lt_mask(F4::splat(1e-4));
    if !ok || series != 0xF {
        return false;
    }
    let one = F4::splat(1.0);
    let cw = one - a2 * 0.125 * (one - a2 * (1.0 / 48.0));
    let soa = F4::splat(0.5) * (one - a2 * (1.0 / 24.0) * (one - a2 * (1.0 / 80.0)));
    let u = dth.scale(soa);
    let (r0, r1, r2, r3) = (u.x, u.y, u.z, cw);
    let qf = |f: fn(&UnitQuaternion<f64>) -> f64| F4([f(&q[0]), f(&q[1]), f(&q[2]), f(&q[3])]);
    let (q0, q1, q2, q3) = (qf(|q| q.i), qf(|q| q.j), qf(|q| q.k), qf(|q| q.w));
    let nw = r3 * q3 - r0 * q0 - r1 * q1 - r2 * q2;
    let ni = r3 * q0 + r0 * q3 + r1 * q2 - r2 * q1;
    let nj = r3 * q1 - r0 * q2 + r1 * q3 + r2 * q0;
    let nk = r3 * q2 + r0 * q1 - r1 * q0 + r2 * q3;
    // `renormalize_fast`: |q|^2 as nalgebra's dot of four, (c0² + c2²) + (c1² + c3²)
    let sq = (ni * ni + nk * nk) + (nj * nj + nw * nw);
    let fac = F4::splat(0.5) * (F4::splat(3.0) - sq);
    let (ni, nj, nk, nw) = (ni * fac, nj * fac, nk * fac, nw * fac);
    let d2 = d.dot(&d);
    *m = F4::from_fn(|k| m.0[k].max(d2.0[k]));
    let moved = a2.gt_mask(F4::splat(0.0));
    for k in 0..4 {
        v[k] = vn.lane(k);
        w[k] = wn.lane(k);
        x[k] = xn.lane(k);
        if moved >> k & 1 != 0 {
            q[k] = UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
                nw.0[k], ni.0[k], nj.0[k], nk.0[k],
            ));
        }
        work[k] = 0.0;
    }
    true
}

/// The first half kick and drift of one chunk of particles (`base`: the
/// index of its first), four at a time where [`drift4`] takes them.
/// Returns the largest squared displacement since the last neighbour build.
#[inline(always)]
fn drift_chunk(
    c: &DriftCtx<'_>,
    base: usize,
    x: &mut [Vector3<f64>],
    v: &mut [Vector3<f64>],
    w: &mut [Vector3<f64>],
    q: &mut [UnitQuaternion<f64>],
    work: &mut [f64],
) -> f64 {
    let n = x.len();
    let mut m = 0.0f64;
    let mut m4 = F4::splat(0.0);
    let mut ii = 0;
    while ii < n {
        let e = ii + 4;
        if e > n
            || !drift4(
                c,
                base + ii,
                &mut x[ii..e],
                &mut v[ii..e],
                &mut w[ii..e],
                &mut q[ii..e],
                &mut work[ii..e],
                &mut m4,
            )
        {
            for k in ii..e.min(n) {
                let d2 = drift_one(
                    c,
                    base + k,
                    &mut x[k],
                    &mut v[k],
                    &mut w[k],
                    &mut q[k],
                    &mut work[k],
                );
                m = m.max(d2);
            }
        }
        ii = e;
    }
    // (max is exact, so any order gives the same bits)
    m.max(m4.0[0]).max(m4.0[1]).max(m4.0[2]).max(m4.0[3])
}

/// [`drift_chunk`] compiled with AVX (as [`pair_leaf_avx`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn drift_chunk_avx(
    c: &DriftCtx<'_>,
    base: usize,
    x: &mut [Vector3<f64>],
    v: &mut [Vector3<f64>],
    w: &mut [Vector3<f64>],
    q: &mut [UnitQuaternion<f64>],
    work: &mut [f64],
) -> f64 {
    drift_chunk(c, base, x, v, w, q, work)
}

/// Kinematics of the sphere pair (i, j) with the minimum image.
#[inline(always)]
fn sphere_pair(
    st: &ParticleState,
    bx: &PeriodicBox,
    i: usize,
    j: usize,
    dt: f64,
) -> PairKinematics {
    let x1 = st.position[i];
    let d = bx.delta_wrapped(&x1, &st.position[j]);
    sphere_pair_d(st, i, j, x1, d, dt)
}

/// [`sphere_pair`] with the minimum-image separation `d` = x2 - x1 given.
#[inline(always)]
fn sphere_pair_d(
    st: &ParticleState,
    i: usize,
    j: usize,
    x1: Vector3<f64>,
    d: Vector3<f64>,
    dt: f64,
) -> PairKinematics {
    let dist = d.norm();
    let normal = if dist > 0.0 {
        d * (1.0 / dist)
    } else {
        Vector3::z()
    };
    let (r1, r2) = (st.radius[i], st.radius[j]);
    let (v1, v2) = (st.velocity[i], st.velocity[j]);
    let gap = dist - r1 - r2;
    let (l1, l2) = (r1 + 0.5 * gap, r2 + 0.5 * gap);
    let (w1, w2) = (st.angular_velocity[i], st.angular_velocity[j]);
    // The spin terms use the branch vectors of the mid-step configuration
    // d - (v2 - v1) dt/2: with the half-step velocities this makes V_c dt the
    // displacement of a rigid motion to second order (the end-of-step branch
    // leaves an O((w dt)^2) tangential error per step, which accumulates to
    // O(w dt) over a large rotation and spoils objectivity).
    // With b1 = l1 n_mid, b2 = -l2 n_mid:
    // (v2 + w2 x b2) - (v1 + w1 x b1) = (v2 - v1) - (l1 w1 + l2 w2) x n_mid.
    let dv = v2 - v1;
    let d_mid = d - dv * (0.5 * dt);
    let n_mid = d_mid * (1.0 / d_mid.norm().max(f64::MIN_POSITIVE));
    let rel_velocity = dv - (w1 * l1 + w2 * l2).cross(&n_mid);
    let (m1, m2) = (st.mass[i], st.mass[j]);
    PairKinematics {
        kind: PairKind::SphereSphere,
        normal,
        distance: dist,
        gap,
        r1,
        r2,
        lever1: l1,
        lever2: l2,
        rel_velocity,
        w1,
        w2,
        q1: st.orientation[i],
        q2: st.orientation[j],
        x1,
        x2: x1 + d,
        m_eff: m1 * m2 / (m1 + m2),
        dt,
    }
}

/// [`sphere_pair`] of four pairs in SIMD lanes, with the minimum-image
/// separations given (the same operations lane by lane, so the same bits);
/// `None` when some pair has coincident centres.
#[inline(always)]
fn sphere_pair4_d(
    st: &ParticleState,
    ij: [(usize, usize); 4],
    dl: [&Vector3<f64>; 4],
    dt: f64,
) -> Option<PairKinematics4> {
    let [(i0, j0), (i1, j1), (i2, j2), (i3, j3)] = ij;
    let (v, w, r, m) = (&st.velocity, &st.angular_velocity, &st.radius, &st.mass);
    let d = V4::gather(dl);
    let dist = d.dot(&d).sqrt();
    if dist.gt_mask(F4::splat(0.0)) != 0xF {
        return None;
    }
    let one = F4::splat(1.0);
    let normal = d.scale(one / dist);
    let r1 = F4([r[i0], r[i1], r[i2], r[i3]]);
    let r2 = F4([r[j0], r[j1], r[j2], r[j3]]);
    let gap = dist - r1 - r2;
    let half = F4::splat(0.5);
    let (l1, l2) = (r1 + half * gap, r2 + half * gap);
    let v1 = V4::gather([&v[i0], &v[i1], &v[i2], &v[i3]]);
    let v2 = V4::gather([&v[j0], &v[j1], &v[j2], &v[j3]]);
    let w1 = V4::gather([&w[i0], &w[i1], &w[i2], &w[i3]]);
    let w2 = V4::gather([&w[j0], &w[j1], &w[j2], &w[j3]]);
    // as in `sphere_pair_d`
    let dv = v2 - v1;
    let d_mid = d - dv.scale(F4::splat(0.5 * dt));
    let n_mid = d_mid.scale(one / d_mid.dot(&d_mid).sqrt().max_f64(f64::MIN_POSITIVE));
    let rel_velocity = dv - (w1.scale(l1) + w2.scale(l2)).cross(&n_mid);
    Some(PairKinematics4 {
        normal,
        distance: dist,
        gap,
        r1,
        r2,
        lever1: l1,
        lever2: l2,
        rel_velocity,
        w1,
        w2,
        m_eff: {
            let m1 = F4([m[i0], m[i1], m[i2], m[i3]]);
            let m2 = F4([m[j0], m[j1], m[j2], m[j3]]);
            m1 * m2 / (m1 + m2)
        },
        dt: F4::splat(dt),
    })
}

/// The bond pass alone (the benchmark hook [`System::bench_bond_pass`]; a step
/// evaluates bonds in [`pair_region`]). Returns true when some bond failed.
fn bond_pass<B: BondLaw>(
    all: BondSlices<'_, B::State>,
    st: &ParticleState,
    bx: &PeriodicBox,
    bl: &B,
    dt: f64,
) -> bool {
    all.bonds
        .par_chunks_mut(MIN_LEN)
        .zip(all.out.par_chunks_mut(MIN_LEN))
        .zip(all.point.par_chunks_mut(MIN_LEN))
        .zip(all.pair.par_chunks(MIN_LEN))
        .map(|(((bonds, out), point), pair)| {
            let bonds = BondSlices {
                bonds,
                out,
                point,
                pair,
                start: 0, // (not split)
            };
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx") {
                // SAFETY: the CPU has AVX (checked just above).
                return unsafe { eval_bonds_avx(bl, st, bx, dt, bonds) };
            }
            eval_bonds(bl, st, bx, dt, bonds, &mut ())
        })
        .reduce(|| false, |a, b| a || b)
}

/// [`eval_bonds`] compiled with AVX (as [`pair_leaf_avx`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn eval_bonds_avx<B: BondLaw>(
    bl: &B,
    st: &ParticleState,
    bx: &PeriodicBox,
    dt: f64,
    bonds: BondSlices<'_, B::State>,
) -> bool {
    eval_bonds(bl, st, bx, dt, bonds, &mut ())
}

/// What the bond pass does with the kinematics of each intact bond besides
/// the bond law: nothing (`()`, the bench hook), or the contact of the pair
/// ([`BondedContacts`]).
trait BondSink {
    /// Four intact bonds: kinematics in lanes, pairs, separations, and their
    /// listed contact pairs (global indices, [`NO_PAIR`] when not listed).
    fn quad(
        &mut self,
        k4: &PairKinematics4,
        ij: [(usize, usize); 4],
        d: [&Vector3<f64>; 4],
        pair: [u32; 4],
    );
    /// One intact bond (pair (i, j), kinematics `k`).
    fn one(&mut self, k: &PairKinematics, i: usize, j: usize, pair: u32);
    /// After the last bond.
    fn finish(&mut self);
    /// The loads `f` of bond (i, j) (evaluated, possibly failed: then zero).
    fn deposit(&mut self, i: usize, j: usize, f: &PairForce);
}

impl BondSink for () {
    #[inline(always)]
    fn quad(
        &mut self,
        _: &PairKinematics4,
        _: [(usize, usize); 4],
        _: [&Vector3<f64>; 4],
        _: [u32; 4],
    ) {
    }
    #[inline(always)]
    fn one(&mut self, _: &PairKinematics, _: usize, _: usize, _: u32) {}
    #[inline(always)]
    fn finish(&mut self) {}
    #[inline(always)]
    fn deposit(&mut self, _: usize, _: usize, _: &PairForce) {}
}

/// Evaluate a range of bonds (four at a time, see below) into their slots,
/// handing the kinematics of intact bonds to `sink`.
/// Returns true when some bond failed.
#[inline(always)]
fn eval_bonds<B: BondLaw, K: BondSink>(
    bl: &B,
    st: &ParticleState,
    bx: &PeriodicBox,
    dt: f64,
    bonds: BondSlices<'_, B::State>,
    sink: &mut K,
) -> bool {
    let mut failed = false;
    // the outcome into the bond's slots; true when it failed
    let record = |b: &mut Bond<B::State>,
                  out: &mut PairForce,
                  point: &mut Vector3<f64>,
                  k: &PairKinematics,
                  o: crate::dem::laws::BondOutcome| {
        *out = o.force;
        if let Some(f) = o.failure {
            // still `intact` until the serial pass of this step records it
            b.failure = Some(f);
            *point = k.contact_point();
            return true;
        }
        false
    };
    // Four bonds at a time: their kinematics (square roots and divisions, a
    // long dependency chain) are computed side by side, so the core overlaps
    // them, and the law evaluates them together (`BondLaw::evaluate4`: the
    // parallel bond runs them in SIMD lanes); each bond is still evaluated
    // exactly as alone.
    let mut bi = bonds.bonds.chunks_exact_mut(4);
    let mut oi = bonds.out.chunks_exact_mut(4);
    let mut pi = bonds.point.chunks_exact_mut(4);
    let mut qi = bonds.pair.chunks_exact(4);
    for (((b4, o4), p4), q4) in (&mut bi).zip(&mut oi).zip(&mut pi).zip(&mut qi) {
        let ([b0, b1, b2, b3], [o0, o1, o2, o3], [p0, p1, p2, p3]) = (b4, o4, p4) else {
            unreachable!("chunks of four")
        };
        let ij = [
            (b0.i as usize, b0.j as usize),
            (b1.i as usize, b1.j as usize),
            (b2.i as usize, b2.j as usize),
            (b3.i as usize, b3.j as usize),
        ];
        let pair = [q4[0], q4[1], q4[2], q4[3]];
        let mut k4 = None;
        if b0.intact && b1.intact && b2.intact && b3.intact {
            let x = &st.position;
            let dl = [
                bx.delta_wrapped(&x[ij[0].0], &x[ij[0].1]),
                bx.delta_wrapped(&x[ij[1].0], &x[ij[1].1]),
                bx.delta_wrapped(&x[ij[2].0], &x[ij[2].1]),
                bx.delta_wrapped(&x[ij[3].0], &x[ij[3].1]),
            ];
            let dr = [&dl[0], &dl[1], &dl[2], &dl[3]];
            k4 = sphere_pair4_d(st, ij, dr, dt);
            if let Some(k4) = &k4 {
                sink.quad(k4, ij, dr, pair);
            }
        }
        if let Some(k4) = k4 {
            let kin = |l: usize| sphere_pair(st, bx, ij[l].0, ij[l].1, dt);
            let f = bl.evaluate4(
                [&mut b0.state, &mut b1.state, &mut b2.state, &mut b3.state],
                &k4,
                kin,
                [&mut *o0, &mut *o1, &mut *o2, &mut *o3],
                [
                    &mut b0.failure,
                    &mut b1.failure,
                    &mut b2.failure,
                    &mut b3.failure,
                ],
            );
            for (l, o) in [&*o0, &*o1, &*o2, &*o3].into_iter().enumerate() {
                sink.deposit(ij[l].0, ij[l].1, o);
            }
            if f {
                // (rare) the contact points of the failed bonds
                failed = true;
                for (l, (b, point)) in [(b0, p0), (b1, p1), (b2, p2), (b3, p3)]
                    .into_iter()
                    .enumerate()
                {
                    if b.failure.is_some() {
                        *point = kin(l).contact_point();
                    }
                }
            }
        } else {
            for (l, (b, out, point)) in [(b0, o0, p0), (b1, o1, p1), (b2, o2, p2), (b3, o3, p3)]
                .into_iter()
                .enumerate()
            {
                if b.intact {
                    let (i, j) = (b.i as usize, b.j as usize);
                    let k = sphere_pair(st, bx, i, j, dt);
                    sink.one(&k, i, j, pair[l]);
                    let o = bl.evaluate(&mut b.state, &k);
                    failed |= record(b, out, point, &k, o);
                    sink.deposit(i, j, out);
                }
            }
        }
    }
    for (((b, out), point), &q) in bi
        .into_remainder()
        .iter_mut()
        .zip(oi.into_remainder().iter_mut())
        .zip(pi.into_remainder().iter_mut())
        .zip(qi.remainder())
    {
        if b.intact {
            let (i, j) = (b.i as usize, b.j as usize);
            let k = sphere_pair(st, bx, i, j, dt);
            sink.one(&k, i, j, q);
            let o = bl.evaluate(&mut b.state, &k);
            failed |= record(b, out, point, &k, o);
            sink.deposit(i, j, out);
        }
    }
    sink.finish();
    failed
}

/// Shared inputs of the pair passes.
struct PairCtx<'a, C, B> {
    st: &'a ParticleState,
    bx: &'a PeriodicBox,
    bl: &'a B,
    cl: &'a C,
    dt: f64,
    bond_cut: &'a [u32],
    pair_cut: &'a [u32],
    free_cut: &'a [u32],
}

/// A contiguous range of bonds with their outputs.
struct BondSlices<'a, S> {
    bonds: &'a mut [Bond<S>],
    out: &'a mut [PairForce],
    point: &'a mut [Vector3<f64>],
    /// Their listed contact pairs (`System::bond_pair`).
    pair: &'a [u32],
    /// Global index of the first bond.
    start: usize,
}

impl<'a, S> BondSlices<'a, S> {
    /// Split before the first bond with body 1 in particle chunk `c`
    /// (`cut`: `System::bond_cut`).
    fn split(self, c: usize, cut: &[u32]) -> (Self, Self) {
        let k = cut[c] as usize - self.start;
        let (b0, b1) = self.bonds.split_at_mut(k);
        let (o0, o1) = self.out.split_at_mut(k);
        let (p0, p1) = self.point.split_at_mut(k);
        let (q0, q1) = self.pair.split_at(k);
        (
            Self {
                bonds: b0,
                out: o0,
                point: p0,
                pair: q0,
                start: self.start,
            },
            Self {
                bonds: b1,
                out: o1,
                point: p1,
                pair: q1,
                start: self.start + k,
            },
        )
    }
}

/// A contiguous range of listed contact pairs with their states and slots.
struct ContactSlices<'a, S> {
    /// Global index of the first pair of the range.
    base: usize,
    pairs: &'a [(u32, u32)],
    states: &'a mut [S],
    out: &'a mut [Slot],
    live: &'a mut [bool],
    /// Global indices of the pairs of the range without an intact bond
    /// (evaluated by the contact pass; the others by the bond pass).
    free: &'a [u32],
    /// Index of `free[0]` in `System::free_pairs`.
    free_start: usize,
}

impl<'a, S> ContactSlices<'a, S> {
    /// Split before the first pair with body 1 in particle chunk `c`
    /// (`cut`, `free_cut`: `System::pair_cut`, `System::free_cut`).
    fn split(self, c: usize, cut: &[u32], free_cut: &[u32]) -> (Self, Self) {
        let k = cut[c] as usize - self.base;
        let (q0, q1) = self.pairs.split_at(k);
        let (s0, s1) = self.states.split_at_mut(k);
        let (o0, o1) = self.out.split_at_mut(k);
        let (l0, l1) = self.live.split_at_mut(k);
        let kf = free_cut[c] as usize - self.free_start;
        let (f0, f1) = self.free.split_at(kf);
        (
            Self {
                base: self.base,
                pairs: q0,
                states: s0,
                out: o0,
                live: l0,
                free: f0,
                free_start: self.free_start,
            },
            Self {
                base: self.base + k,
                pairs: q1,
                states: s1,
                out: o1,
                live: l1,
                free: f1,
                free_start: self.free_start + kf,
            },
        )
    }
}

/// Forces and torques of a range of particles (whole chunks), accumulated
/// by the pair pass: an interaction adds into body 1 (always in the chunk
/// of the pass) and into body 2 when it is in the same chunk (the others
/// from their slots, see [`Csr`]); and the dissipation and largest overlap
/// of the contacts, each booked by its body 1.
struct Acc<'a> {
    /// Index of the first particle.
    base: usize,
    force: &'a mut [Vector3<f64>],
    torque: &'a mut [Vector3<f64>],
    dissipated: f64,
    max_overlap: f64,
}

impl<'a> Acc<'a> {
    /// Split before particle chunk `c`.
    fn split(self, c: usize) -> (Self, Self) {
        let k = c * CHUNK - self.base;
        let (f0, f1) = self.force.split_at_mut(k);
        let (t0, t1) = self.torque.split_at_mut(k);
        (
            Acc {
                base: self.base,
                force: f0,
                torque: t0,
                dissipated: 0.0,
                max_overlap: 0.0,
            },
            Acc {
                base: self.base + k,
                force: f1,
                torque: t1,
                dissipated: 0.0,
                max_overlap: 0.0,
            },
        )
    }

    /// The loads `f` of pair (i, j) (i in the range) into its bodies.
    #[inline(always)]
    fn deposit(&mut self, i: usize, j: usize, f: &PairForce) {
        let a = i - self.base;
        self.force[a] -= f.force;
        self.torque[a] += f.torque1;
        let b = j.wrapping_sub(self.base);
        if b < self.force.len() {
            self.force[b] += f.force;
            self.torque[b] += f.torque2;
        }
    }

    /// A contact slot of pair (i, j): its loads, dissipation and overlap.
    #[inline(always)]
    fn contact(&mut self, i: usize, j: usize, s: &Slot) {
        self.deposit(i, j, &s.force);
        self.dissipated += s.dissipated;
        self.max_overlap = self.max_overlap.max(s.overlap_ratio);
    }
}

/// What a pair region returns: a bond failed, the dissipation and largest
/// overlap of its contacts.
#[derive(Debug, Clone, Copy, Default)]
struct PairTotals {
    failed: bool,
    dissipated: f64,
    max_overlap: f64,
}

/// Evaluate the bonds and contact pairs whose body 1 lies in the particle
/// chunks `chunks` (halving recursively with `rayon::join`; no allocation).
/// Returns true when some bond failed.
fn pair_region<C: ContactLaw, B: BondLaw>(
    ctx: &PairCtx<'_, C, B>,
    chunks: std::ops::Range<usize>,
    bonds: BondSlices<'_, B::State>,
    contacts: ContactSlices<'_, C::State>,
    acc: Acc<'_>,
) -> PairTotals {
    if chunks.len() > 1 {
        let mid = chunks.start + chunks.len() / 2;
        let (b0, b1) = bonds.split(mid, ctx.bond_cut);
        let (c0, c1) = contacts.split(mid, ctx.pair_cut, ctx.free_cut);
        let (a0, a1) = acc.split(mid);
        let (t0, t1) = rayon::join(
            || pair_region(ctx, chunks.start..mid, b0, c0, a0),
            || pair_region(ctx, mid..chunks.end, b1, c1, a1),
        );
        // (a fixed tree of chunks: the same sums for any thread count)
        return PairTotals {
            failed: t0.failed || t1.failed,
            dissipated: t0.dissipated + t1.dissipated,
            max_overlap: t0.max_overlap.max(t1.max_overlap),
        };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX (checked just above).
        return unsafe { pair_leaf_avx(ctx, bonds, contacts, acc) };
    }
    pair_leaf(ctx, bonds, contacts, acc)
}

/// [`pair_leaf`] compiled with AVX: the batched bond kernel gets 4-lane
/// registers. No FMA and no reassociation, so every operation rounds as in
/// the baseline build (bit-identical results).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn pair_leaf_avx<C: ContactLaw, B: BondLaw>(
    ctx: &PairCtx<'_, C, B>,
    bonds: BondSlices<'_, B::State>,
    contacts: ContactSlices<'_, C::State>,
    acc: Acc<'_>,
) -> PairTotals {
    pair_leaf(ctx, bonds, contacts, acc)
}

/// The bonds and contact pairs of one chunk of body-1 particles: the bonds
/// with the contacts of their pairs, then the other listed pairs.
#[inline(always)]
fn pair_leaf<C: ContactLaw, B: BondLaw>(
    ctx: &PairCtx<'_, C, B>,
    bonds: BondSlices<'_, B::State>,
    mut contacts: ContactSlices<'_, C::State>,
    mut acc: Acc<'_>,
) -> PairTotals {
    let (st, bx, dt) = (ctx.st, ctx.bx, ctx.dt);
    acc.force.fill(Vector3::zeros());
    acc.torque.fill(Vector3::zeros());
    let mut sink = BondedContacts {
        ctx,
        c: &mut contacts,
        acc: &mut acc,
        pend: zero_kinematics4(),
        pend_p: [0; 4],
        pend_ij: [(0, 0); 4],
        pend_far: [false; 4],
        n: 0,
    };
    let failed = eval_bonds(ctx.bl, st, bx, dt, bonds, &mut sink);
    eval_contacts(ctx, contacts, &mut acc);
    PairTotals {
        failed,
        dissipated: acc.dissipated,
        max_overlap: acc.max_overlap,
    }
}

/// A [`PairKinematics4`] of zeros.
#[inline(always)]
fn zero_kinematics4() -> PairKinematics4 {
    let z = F4::splat(0.0);
    let zv = V4 { x: z, y: z, z };
    PairKinematics4 {
        normal: zv,
        distance: z,
        gap: z,
        r1: z,
        r2: z,
        lever1: z,
        lever2: z,
        rel_velocity: zv,
        w1: zv,
        w2: zv,
        m_eff: z,
        dt: z,
    }
}

/// Lane `sl` of `src` into lane `dl` of `dst`.
#[inline(always)]
fn copy_lane(dst: &mut PairKinematics4, dl: usize, src: &PairKinematics4, sl: usize) {
    macro_rules! f4 {
        ($($f:ident),*) => { $( dst.$f.0[dl] = src.$f.0[sl]; )* };
    }
    macro_rules! v4 {
        ($($f:ident),*) => { $(
            dst.$f.x.0[dl] = src.$f.x.0[sl];
            dst.$f.y.0[dl] = src.$f.y.0[sl];
            dst.$f.z.0[dl] = src.$f.z.0[sl];
        )* };
    }
    f4!(distance, gap, r1, r2, lever1, lever2, m_eff, dt);
    v4!(normal, rel_velocity, w1, w2);
}

/// The contacts of intact bonded pairs, evaluated in the bond pass with the
/// bond's kinematics (the same bits the contact pass would compute): the
/// pairs to evaluate (in range, or live) are staged lane by lane and go
/// through [`ContactLaw::evaluate4`] four at a time, the rest (fewer than
/// four at the end) one by one.
struct BondedContacts<'c, 'a, 'f, C: ContactLaw, B> {
    ctx: &'c PairCtx<'c, C, B>,
    c: &'c mut ContactSlices<'a, C::State>,
    acc: &'c mut Acc<'f>,
    pend: PairKinematics4,
    /// Local pair indices of the staged lanes (increasing).
    pend_p: [usize; 4],
    pend_ij: [(usize, usize); 4],
    pend_far: [bool; 4],
    n: usize,
}

impl<C: ContactLaw, B> BondedContacts<'_, '_, '_, C, B> {
    /// Listed pair `pair` (global), separation `d`: its local index and
    /// whether it is out of range, or None when there is nothing to do (not
    /// listed; out of range and not live, as in [`eval_contacts`]).
    #[inline(always)]
    fn select(&self, pair: u32, r1: f64, r2: f64, d: &Vector3<f64>) -> Option<(usize, bool)> {
        if pair == NO_PAIR {
            return None;
        }
        let p = pair as usize - self.c.base;
        let cut = r1 + r2 + self.ctx.cl.range(r1, r2);
        let far = d.norm_squared() >= cut * cut;
        (!far || self.c.live[p]).then_some((p, far))
    }

    /// Evaluate four pairs with kinematics `k4` (local indices `q` increasing).
    #[inline(always)]
    fn eval4(
        ctx: &PairCtx<'_, C, B>,
        c: &mut ContactSlices<'_, C::State>,
        acc: &mut Acc<'_>,
        k4: &PairKinematics4,
        q: [usize; 4],
        ij: [(usize, usize); 4],
        far: [bool; 4],
    ) {
        let (st, bx, dt) = (ctx.st, ctx.bx, ctx.dt);
        let kin = |l: usize| sphere_pair(st, bx, ij[l].0, ij[l].1, dt);
        let [s0, s1, s2, s3] = four_mut(c.states, q);
        let o4 = ctx.cl.evaluate4([s0, s1, s2, s3], k4, kin);
        store4(c.out, c.live, acc, q, ij, far, k4, &o4);
    }
}

impl<C: ContactLaw, B> BondSink for BondedContacts<'_, '_, '_, C, B> {
    #[inline(always)]
    fn quad(
        &mut self,
        k4: &PairKinematics4,
        ij: [(usize, usize); 4],
        d: [&Vector3<f64>; 4],
        pair: [u32; 4],
    ) {
        // explicit lanes: `array::map` is not always inlined
        let sel = |l: usize| self.select(pair[l], k4.r1.0[l], k4.r2.0[l], d[l]);
        let sel = [sel(0), sel(1), sel(2), sel(3)];
        if self.n == 0 {
            if let [Some(a), Some(b), Some(c), Some(e)] = sel {
                // all four: straight from the bond's lanes
                Self::eval4(
                    self.ctx,
                    self.c,
                    self.acc,
                    k4,
                    [a.0, b.0, c.0, e.0],
                    ij,
                    [a.1, b.1, c.1, e.1],
                );
                return;
            }
        }
        for (l, s) in sel.into_iter().enumerate() {
            if let Some((p, far)) = s {
                let n = self.n;
                copy_lane(&mut self.pend, n, k4, l);
                self.pend_p[n] = p;
                self.pend_ij[n] = ij[l];
                self.pend_far[n] = far;
                self.n = n + 1;
                if self.n == 4 {
                    Self::eval4(
                        self.ctx,
                        self.c,
                        self.acc,
                        &self.pend,
                        self.pend_p,
                        self.pend_ij,
                        self.pend_far,
                    );
                    self.n = 0;
                }
            }
        }
    }

    #[inline(always)]
    fn one(&mut self, k: &PairKinematics, i: usize, j: usize, pair: u32) {
        let st = self.ctx.st;
        let d = self.ctx.bx.delta_wrapped(&st.position[i], &st.position[j]);
        if let Some((p, far)) = self.select(pair, k.r1, k.r2, &d) {
            contact_one_k(self.ctx.cl, self.c, self.acc, p, (i, j), k, far);
        }
    }

    #[inline(always)]
    fn finish(&mut self) {
        let (st, bx, dt) = (self.ctx.st, self.ctx.bx, self.ctx.dt);
        for l in 0..self.n {
            let (i, j) = self.pend_ij[l];
            let k = sphere_pair(st, bx, i, j, dt);
            let (p, far) = (self.pend_p[l], self.pend_far[l]);
            contact_one_k(self.ctx.cl, self.c, self.acc, p, (i, j), &k, far);
        }
        self.n = 0;
    }

    #[inline(always)]
    fn deposit(&mut self, i: usize, j: usize, f: &PairForce) {
        self.acc.deposit(i, j, f);
    }
}

/// The outcomes `o4` of four pairs (local indices `q`, out of range `far`,
/// kinematics `k4`) into their slots.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn store4(
    out: &mut [Slot],
    live: &mut [bool],
    acc: &mut Acc<'_>,
    q: [usize; 4],
    ij: [(usize, usize); 4],
    far: [bool; 4],
    k4: &PairKinematics4,
    o4: &crate::dem::laws::ContactOutcome4,
) {
    let ratio = (-k4.gap).max_f64(0.0) / k4.r1.min(k4.r2);
    for (l, &p) in q.iter().enumerate() {
        let dissipated = o4.dissipated.0[l];
        let slot = Slot {
            force: PairForce {
                force: o4.force.lane(l),
                torque1: o4.torque1.lane(l),
                torque2: o4.torque2.lane(l),
            },
            energy: o4.energy.0[l],
            dissipated,
            overlap_ratio: ratio.0[l],
        };
        acc.contact(ij[l].0, ij[l].1, &slot);
        out[p] = slot;
        live[p] = !far[l] || dissipated != 0.0;
    }
}

/// The listed pairs of a range (body 1 in one chunk) that have no intact bond.
#[inline(always)]
fn eval_contacts<C: ContactLaw, B: BondLaw>(
    ctx: &PairCtx<'_, C, B>,
    mut contacts: ContactSlices<'_, C::State>,
    acc: &mut Acc<'_>,
) {
    let (st, bx, dt) = (ctx.st, ctx.bx, ctx.dt);
    let cl = ctx.cl;
    // Contacts in blocks of `BLOCK` pairs: first the cheap range test
    // of the whole block (no branch), keeping the pairs to evaluate; then
    // those four at a time (`ContactLaw::evaluate4`, kinematics in lanes),
    // the rest one by one. Each pair is evaluated exactly as alone.
    const BLOCK: usize = 64;
    let free = contacts.free;
    let base = contacts.base;
    let nf = free.len();
    let mut fb = 0;
    while fb < nf {
        let end = (fb + BLOCK).min(nf);
        let mut keep = [0u8; BLOCK];
        let mut seps = [Vector3::zeros(); BLOCK];
        let mut far_bits: u64 = 0;
        let mut cnt = 0;
        for o in 0..end - fb {
            let p = free[fb + o] as usize - base;
            let (i, j) = contacts.pairs[p];
            let (i, j) = (i as usize, j as usize);
            let (r1, r2) = (st.radius[i], st.radius[j]);
            let cut = r1 + r2 + cl.range(r1, r2);
            let d = bx.delta_wrapped(&st.position[i], &st.position[j]);
            let far = d.norm_squared() >= cut * cut;
            far_bits |= (far as u64) << o;
            seps[o] = d;
            // Out of range and already out last step, with nothing left in
            // the slot: nothing to do (the law saw the separating step, reset
            // its state and booked its last dissipation then).
            keep[cnt] = o as u8;
            cnt += (!far || contacts.live[p]) as usize;
        }
        let lp = |o: usize| free[fb + o] as usize - base;
        let mut quads = keep[..cnt].chunks_exact(4);
        for q in &mut quads {
            let q = [q[0] as usize, q[1] as usize, q[2] as usize, q[3] as usize];
            let ps = [lp(q[0]), lp(q[1]), lp(q[2]), lp(q[3])];
            let pr = |p: usize| {
                let (i, j) = contacts.pairs[p];
                (i as usize, j as usize)
            };
            let ij = [pr(ps[0]), pr(ps[1]), pr(ps[2]), pr(ps[3])];
            let fr = |o: usize| far_bits >> o & 1 != 0;
            let far = [fr(q[0]), fr(q[1]), fr(q[2]), fr(q[3])];
            let k4 = sphere_pair4_d(
                st,
                ij,
                [&seps[q[0]], &seps[q[1]], &seps[q[2]], &seps[q[3]]],
                dt,
            );
            let Some(k4) = k4 else {
                for (l, &o) in q.iter().enumerate() {
                    contact_one(ctx, &mut contacts, acc, ps[l], seps[o], far[l]);
                }
                continue;
            };
            let kin = |l: usize| {
                sphere_pair_d(st, ij[l].0, ij[l].1, st.position[ij[l].0], seps[q[l]], dt)
            };
            let [s0, s1, s2, s3] = four_mut(contacts.states, ps);
            let o4 = cl.evaluate4([s0, s1, s2, s3], &k4, kin);
            store4(contacts.out, contacts.live, acc, ps, ij, far, &k4, &o4);
        }
        for &o in quads.remainder() {
            let o = o as usize;
            let far = far_bits >> o & 1 != 0;
            contact_one(ctx, &mut contacts, acc, lp(o), seps[o], far);
        }
        fb = end;
    }
}

/// Four distinct items of `s` at strictly increasing indices `q`.
#[inline(always)]
fn four_mut<T>(s: &mut [T], q: [usize; 4]) -> [&mut T; 4] {
    let (a, r) = s[q[0]..].split_first_mut().expect("index");
    let (b, r) = r[q[1] - q[0] - 1..].split_first_mut().expect("index");
    let (c, r) = r[q[2] - q[1] - 1..].split_first_mut().expect("index");
    let d = &mut r[q[3] - q[2] - 1];
    [a, b, c, d]
}

/// Evaluate listed pair `p` (local index; separation `d`, out of range or
/// not) into its slot.
#[inline(always)]
fn contact_one<C: ContactLaw, B: BondLaw>(
    ctx: &PairCtx<'_, C, B>,
    contacts: &mut ContactSlices<'_, C::State>,
    acc: &mut Acc<'_>,
    p: usize,
    d: Vector3<f64>,
    far: bool,
) {
    let st = ctx.st;
    let (i, j) = contacts.pairs[p];
    let (i, j) = (i as usize, j as usize);
    let k = sphere_pair_d(st, i, j, st.position[i], d, ctx.dt);
    contact_one_k(ctx.cl, contacts, acc, p, (i, j), &k, far);
}

/// Evaluate listed pair `p` (local index) with kinematics `k` into its slot.
#[inline(always)]
fn contact_one_k<C: ContactLaw>(
    cl: &C,
    contacts: &mut ContactSlices<'_, C::State>,
    acc: &mut Acc<'_>,
    p: usize,
    (i, j): (usize, usize),
    k: &PairKinematics,
    far: bool,
) {
    let o = cl.evaluate(&mut contacts.states[p], k);
    let slot = Slot {
        force: o.force,
        energy: o.energy,
        dissipated: o.dissipated,
        overlap_ratio: (-k.gap).max(0.0) / k.r1.min(k.r2),
    };
    acc.contact(i, j, &slot);
    contacts.out[p] = slot;
    contacts.live[p] = !far || o.dissipated != 0.0;
}

/// Kinematics of sphere i against wall w
/// (`v1`, `w1`: its velocity and angular velocity.)
#[inline(always)]
fn sphere_wall(
    st: &ParticleState,
    w: &Wall,
    i: usize,
    v1: Vector3<f64>,
    w1: Vector3<f64>,
    dt: f64,
) -> PairKinematics {
    let x1 = st.position[i];
    let r1 = st.radius[i];
    let dist = w.distance(x1.z);
    let normal = Vector3::new(0.0, 0.0, w.normal_z);
    let gap = dist - r1;
    let l1 = r1 + 0.5 * gap;
    let rel_velocity = Vector3::new(0.0, 0.0, w.velocity_z) - (v1 + w1.cross(&(normal * l1)));
    PairKinematics {
        kind: PairKind::SphereWall,
        normal,
        distance: dist,
        gap,
        r1,
        r2: 0.0,
        lever1: l1,
        lever2: 0.5 * gap,
        rel_velocity,
        w1,
        w2: Vector3::zeros(),
        q1: st.orientation[i],
        q2: UnitQuaternion::identity(),
        x1,
        x2: x1 + normal * dist,
        m_eff: st.mass[i],
        dt,
    }
}

impl<C: ContactLaw, B: BondLaw> System<C, B> {
    fn run_in_pool<R: Send>(&mut self, f: impl FnOnce(&mut Self) -> R + Send) -> R
    where
        Self: Send,
    {
        match self.pool.clone() {
            Some(p) => p.install(|| f(self)),
            None => f(self),
        }
    }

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

    /// Wall slots per particle (at least 1, so per-particle chunks exist
    /// without walls).
    fn wall_stride(&self) -> usize {
        self.walls.len().max(1)
    }

    fn rebuild_contacts(&mut self) {
        self.old_pairs.clear();
        self.old_pairs.extend_from_slice(self.neighbors.pairs());
        std::mem::swap(&mut self.old_states, &mut self.contact_states);
        self.neighbors
            .rebuild(&self.bx, &self.state.position, &self.state.radius);
        self.contact_states.clear();
        let mut k = 0;
        for &p in self.neighbors.pairs() {
            while k < self.old_pairs.len() && self.old_pairs[k] < p {
                k += 1;
            }
            if k < self.old_pairs.len() && self.old_pairs[k] == p {
                self.contact_states.push(self.old_states[k].clone());
            } else {
                self.contact_states.push(C::State::default());
            }
        }
        let np = self.neighbors.pairs().len();
        self.contact_out.clear();
        self.contact_out.resize(np, Slot::default());
        // a carried active state is live (it is evaluated next step)
        self.contact_live.clear();
        self.contact_live.resize(np, true);
        self.contact_csr.build(
            self.state.len(),
            CHUNK,
            self.neighbors.pairs().iter().copied(),
        );
        self.map_bonded_pairs();
        // a failure moves a pair to `free_pairs`: room for all, no allocation
        let free = self.free_pairs.len();
        self.free_pairs.reserve(np - free);
    }

    /// Move the broken bonds of each particle chunk behind its intact ones
    /// (stable: the intact bonds stay sorted by (i, j)), with their outputs
    /// and ids, and rebuild the cross-chunk index. Serial, after failures
    /// only; no allocation (room reserved when built).
    fn compact_bonds(&mut self) {
        let chunks = self.state.len().div_ceil(CHUNK);
        let (bs, fs, is) = (
            &mut self.bond_scratch,
            &mut self.force_scratch,
            &mut self.id_scratch,
        );
        bs.clear();
        fs.clear();
        is.clear();
        for c in 0..chunks {
            let range = self.bond_cut[c] as usize..self.bond_cut[c + 1] as usize;
            for intact in [true, false] {
                for k in range.clone() {
                    if self.bonds[k].intact == intact {
                        bs.push(self.bonds[k].clone());
                        fs.push(self.bond_out[k]);
                        is.push(self.bond_id[k]);
                    }
                }
            }
        }
        std::mem::swap(&mut self.bonds, bs);
        std::mem::swap(&mut self.bond_out, fs);
        std::mem::swap(&mut self.bond_id, is);
        for (slot, &id) in self.bond_id.iter().enumerate() {
            self.bond_slot[id as usize] = slot as u32;
        }
        let n = self.state.len();
        self.bond_csr
            .build(n, CHUNK, self.bonds.iter().map(|b| (b.i, b.j)));
    }

    /// `bond_pair` and `free_pairs` from the listed pairs and the intact
    /// bonds (both sorted by (i, j); see `bonds`).
    fn map_bonded_pairs(&mut self) {
        let pairs = self.neighbors.pairs();
        self.bond_pair.clear();
        self.free_pairs.clear();
        let mut k = 0;
        for b in &self.bonds {
            if !b.intact {
                // (its listed pair, if any, is passed over below: free)
                self.bond_pair.push(NO_PAIR);
                continue;
            }
            let key = (b.i, b.j);
            while k < pairs.len() && pairs[k] < key {
                self.free_pairs.push(k as u32);
                k += 1;
            }
            if k < pairs.len() && pairs[k] == key {
                self.bond_pair.push(k as u32);
                k += 1;
            } else {
                self.bond_pair.push(NO_PAIR);
            }
        }
        self.free_pairs.extend(k as u32..pairs.len() as u32);
        let chunks = self.state.len().div_ceil(CHUNK);
        let (bonds, free) = (&self.bonds, &self.free_pairs);
        let cut = |c: usize| c * CHUNK;
        self.bond_cut.clear();
        self.bond_cut.extend(
            (0..=chunks).map(|c| bonds.partition_point(|b| (b.i as usize) < cut(c)) as u32),
        );
        self.pair_cut.clear();
        self.pair_cut.extend(
            (0..=chunks).map(|c| pairs.partition_point(|&(i, _)| (i as usize) < cut(c)) as u32),
        );
        self.free_cut.clear();
        self.free_cut
            .extend((0..=chunks).map(|c| {
                free.partition_point(|&f| (pairs[f as usize].0 as usize) < cut(c)) as u32
            }));
    }

    /// Benchmark hook: break the bonds `ids` now, without failure events, as
    /// if they had failed earlier.
    #[doc(hidden)]
    pub fn bench_break_bonds(&mut self, ids: &[usize]) {
        for &b in ids {
            let k = self.bond_slot[b] as usize;
            self.bonds[k].intact = false;
            self.bond_out[k] = PairForce::default();
        }
        self.compact_bonds();
        self.map_bonded_pairs();
    }

    /// Benchmark hook: run only the bond pass of a step (parallel, as in
    /// [`System::step`]) `reps` times. Bond states advance (by zero when the
    /// particles are at rest); use it on a clone.
    #[doc(hidden)]
    pub fn bench_bond_pass(&mut self, reps: usize) {
        self.run_in_pool(|s| {
            for _ in 0..reps {
                s.bond_pass();
            }
        })
    }

    /// Returns true when some bond failed in this pass.
    fn bond_pass(&mut self) -> bool {
        bond_pass(
            BondSlices {
                bonds: &mut self.bonds,
                out: &mut self.bond_out,
                point: &mut self.bond_failure_point,
                pair: &self.bond_pair,
                start: 0,
            },
            &self.state,
            &self.bx,
            &self.bond_law,
            self.dt,
        )
    }

    /// Evaluate all interactions and accumulate forces and torques.
    /// With `kick`, the pass over the particles also does the second half
    /// kick of the step, the work of prescribed motion and the finite check
    /// (totals in `forces_totals`).
    fn compute_forces(&mut self, kick: bool) -> bool {
        let dt = self.dt;
        // forces and torques (here) and velocities (below) move out of the
        // state for the passes (no copy), so the kinematics can read the rest
        let mut force = std::mem::take(&mut self.state.force);
        let mut torque = std::mem::take(&mut self.state.torque);
        let st = &self.state;
        let bx = &self.bx;
        let cl = &self.contact_law;
        // Bonds and contacts in one parallel region, split by contiguous
        // ranges of body 1 aligned with the particle chunks of the other
        // passes, so that a thread mostly reads the particles it moved.
        let ctx = PairCtx {
            st,
            bx,
            bl: &self.bond_law,
            cl,
            dt,
            bond_cut: &self.bond_cut,
            pair_cut: &self.pair_cut,
            free_cut: &self.free_cut,
        };
        let chunks = st.len().div_ceil(CHUNK);
        let totals = pair_region(
            &ctx,
            0..chunks,
            BondSlices {
                bonds: &mut self.bonds,
                out: &mut self.bond_out,
                point: &mut self.bond_failure_point,
                pair: &self.bond_pair,
                start: 0,
            },
            ContactSlices {
                base: 0,
                pairs: self.neighbors.pairs(),
                states: &mut self.contact_states,
                out: &mut self.contact_out,
                live: &mut self.contact_live,
                free: &self.free_pairs,
                free_start: 0,
            },
            Acc {
                base: 0,
                force: &mut force,
                torque: &mut torque,
                dissipated: 0.0,
                max_overlap: 0.0,
            },
        );
        let failed = totals.failed;
        // Per particle: its wall contacts, then to what the pair pass
        // accumulated the loads from pairs of other chunks (in CSR order), its
        // walls and external loads, then local damping; in the same pass
        // (fixed chunks of particles) the wall forces and the walls'
        // dissipation and largest overlap (the pairs' came with `totals`).
        let nw = self.walls.len();
        let stride = self.wall_stride();
        let walls = &self.walls;
        let alpha = self.solver.local_damping;
        // plain slices (not `&Vec`s): the loop keeps their pointers in
        // registers instead of reloading them through the Vec per term
        let bond_out: &[PairForce] = &self.bond_out;
        let contact_out: &[Slot] = &self.contact_out;
        let (bond_csr, contact_csr) = (&self.bond_csr, &self.contact_csr);
        let ext_f = &self.state.external_force;
        let ext_t = &self.state.external_torque;
        let external = self.external_loads;
        let (hm, hi): (&[f64], &[f64]) = (&self.h_over_mass, &self.h_over_inertia);
        let mut velocity = std::mem::take(&mut self.state.velocity);
        let mut omega = std::mem::take(&mut self.state.angular_velocity);
        let st = &self.state;
        force
            .par_chunks_mut(CHUNK)
            .zip(torque.par_chunks_mut(CHUNK))
            .zip(velocity.par_chunks_mut(CHUNK))
            .zip(omega.par_chunks_mut(CHUNK))
            .zip(self.work_buf.par_chunks_mut(CHUNK))
            .zip(self.wall_states.par_chunks_mut(CHUNK * stride))
            .zip(self.wall_out.par_chunks_mut(CHUNK * stride))
            .zip(self.wall_live.par_chunks_mut(CHUNK * stride))
            .enumerate()
            .map(|(c, (((((((fc, tc), vc), wc), workc), wsc), woc), wlc))| {
                let mut p = Partial::default();
                // in registers (not in `p`, which lives in memory)
                let (mut diss, mut max_ov) = (0.0f64, 0.0f64);
                let finite =
                    |v: &Vector3<f64>| v.x.is_finite() && v.y.is_finite() && v.z.is_finite();
                for (ii, (((f, t), v), w)) in fc
                    .iter_mut()
                    .zip(tc.iter_mut())
                    .zip(vc.iter_mut())
                    .zip(wc.iter_mut())
                    .enumerate()
                {
                    let i = c * CHUNK + ii;
                    let wr = ii * stride..ii * stride + nw;
                    let (wss, wos, wls) =
                        (&mut wsc[wr.clone()], &mut woc[wr.clone()], &mut wlc[wr]);
                    for (wk, ((wall, s), (out, live))) in walls
                        .iter()
                        .zip(wss.iter_mut())
                        .zip(wos.iter_mut().zip(wls.iter_mut()))
                        .enumerate()
                    {
                        let r1 = st.radius[i];
                        let far = wall.distance(st.position[i].z) >= r1 + cl.range(r1, 0.0);
                        if far && !*live {
                            continue;
                        }
                        let k = sphere_wall(st, wall, i, *v, *w, dt);
                        let o = cl.evaluate(s, &k);
                        *out = Slot {
                            force: o.force,
                            energy: o.energy,
                            dissipated: o.dissipated,
                            overlap_ratio: (-k.gap).max(0.0) / k.r1,
                        };
                        *live = !far || o.dissipated != 0.0;
                        if *live {
                            diss += out.dissipated;
                            max_ov = max_ov.max(out.overlap_ratio);
                            p.wall_force[wk] += out.force.force;
                        }
                    }
                    // the pair pass accumulated all but the loads from
                    // earlier chunks (as body 2), added here from their slots
                    let (mut fi, mut ti) = (*f, *t);
                    for &k in bond_csr.of(i) {
                        let b = &bond_out[k as usize];
                        fi += b.force;
                        ti += b.torque2;
                    }
                    for &k in contact_csr.of(i) {
                        let c = &contact_out[k as usize].force;
                        fi += c.force;
                        ti += c.torque2;
                    }
                    for (slot, live) in wos[..nw].iter().zip(&wls[..nw]) {
                        if *live {
                            fi -= slot.force.force;
                            ti += slot.force.torque1;
                        }
                    }
                    if external {
                        fi += ext_f[i];
                        ti += ext_t[i];
                    }
                    if alpha > 0.0 {
                        let (v, w) = (*v, *w);
                        for a in 0..3 {
                            let df = alpha * fi[a].abs();
                            let dtq = alpha * ti[a].abs();
                            fi[a] -= df * v[a].signum() * (v[a] != 0.0) as u8 as f64;
                            ti[a] -= dtq * w[a].signum() * (w[a] != 0.0) as u8 as f64;
                            diss += (df * v[a].abs() + dtq * w[a].abs()) * dt;
                        }
                    }
                    *f = fi;
                    *t = ti;
                    if kick {
                        let work = &mut workc[ii];
                        if st.fixed_translation[i] {
                            *work -= 0.5 * fi.dot(&(*v * dt));
                        } else {
                            *v += fi * hm[i];
                        }
                        if st.fixed_rotation[i] {
                            *work -= 0.5 * ti.dot(&(*w * dt));
                        } else {
                            *w += ti * hi[i];
                        }
                        p.work += *work;
                        p.non_finite |= !(finite(&st.position[i]) && finite(v) && finite(w));
                    }
                }
                p.dissipated = diss;
                p.max_overlap = max_ov;
                p
            })
            .collect_into_vec(&mut self.partials);
        self.state.force = force;
        self.state.torque = torque;
        self.state.velocity = velocity;
        self.state.angular_velocity = omega;
        let mut tw = fold_partials(&self.partials);
        tw.dissipated += totals.dissipated;
        tw.max_overlap = tw.max_overlap.max(totals.max_overlap);
        for (w, wf) in self.wall_forces.iter_mut().enumerate() {
            *wf = tw.wall_force[w];
        }
        self.forces_totals = tw;
        failed
    }

    /// Advance one step. On `Err(Unstable)` the state is the failing one; keep
    /// a clone from before if you need the last good state.
    pub fn step(&mut self) -> Result<()> {
        self.run_in_pool(|s| s.step_inner())
    }

    /// Advance `n` steps (stops at the first error).
    pub fn run(&mut self, n: u64) -> Result<()> {
        self.run_in_pool(|s| {
            for _ in 0..n {
                s.step_inner()?;
            }
            Ok(())
        })
    }

    fn step_inner(&mut self) -> Result<()> {
        let dt = self.dt;
        let h = 0.5 * dt;
        let bx = self.bx;
        // wall forces on the particles before the step (for the work)
        let wall_f_old = self.wall_force_z_on_particles();
        let refresh_kick = self.state_touched || self.kick_h.to_bits() != h.to_bits();
        if self.state_touched {
            self.state_touched = false;
            self.external_loads = self.state.has_external_loads();
            self.energy_budget += self.energies().mechanical();
        }
        if refresh_kick {
            self.kick_h = h;
            let st = &self.state;
            self.h_over_mass.clear();
            self.h_over_mass.extend(st.mass.iter().map(|m| h / m));
            self.h_over_inertia.clear();
            self.h_over_inertia.extend(st.inertia.iter().map(|i| h / i));
        }
        {
            let st = &mut self.state;
            let ctx = DriftCtx {
                force: &st.force,
                torque: &st.torque,
                hm: &self.h_over_mass,
                hi: &self.h_over_inertia,
                ft: &st.fixed_translation,
                fr: &st.fixed_rotation,
                ef: &st.external_force,
                et: &st.external_torque,
                external: self.external_loads,
                reference: self.neighbors.reference(),
                bx,
                dt,
            };
            // first half kick and drift; the largest squared displacement since
            // the last neighbour build is reduced in the same pass
            st.position
                .par_chunks_mut(CHUNK)
                .zip(st.velocity.par_chunks_mut(CHUNK))
                .zip(st.angular_velocity.par_chunks_mut(CHUNK))
                .zip(st.orientation.par_chunks_mut(CHUNK))
                .zip(self.work_buf.par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(c, ((((xc, vc), wc), qc), workc))| {
                    let base = c * CHUNK;
                    #[cfg(target_arch = "x86_64")]
                    if std::arch::is_x86_feature_detected!("avx") {
                        // SAFETY: the CPU has AVX (checked just above).
                        let m = unsafe { drift_chunk_avx(&ctx, base, xc, vc, wc, qc, workc) };
                        return Partial {
                            max_disp2: m,
                            ..Default::default()
                        };
                    }
                    Partial {
                        max_disp2: drift_chunk(&ctx, base, xc, vc, wc, qc, workc),
                        ..Default::default()
                    }
                })
                .collect_into_vec(&mut self.partials);
        }
        let max_disp2 = fold_partials(&self.partials).max_disp2;
        for w in &mut self.walls {
            w.z += w.velocity_z * dt;
        }
        self.time += dt;
        self.step += 1;
        if self.neighbors.exceeded_max(max_disp2) {
            self.rebuild_contacts();
        }
        let failed = self.compute_forces(true);
        // failures (serial, rare: the scan runs only when some bond failed)
        let bonds = if failed { &mut self.bonds[..] } else { &mut [] };
        for (idx, b) in bonds.iter_mut().enumerate() {
            if let (true, Some(f)) = (b.intact, b.failure) {
                let cp = self.bond_failure_point[idx];
                b.intact = false;
                self.energy.released_by_failures += f.energy;
                self.bond_out[idx] = PairForce::default();
                self.events.push(FailureEvent {
                    step: self.step,
                    time: self.time,
                    bond: self.bond_id[idx] as usize,
                    i: b.i as usize,
                    j: b.j as usize,
                    mode: f.mode,
                    contact_point: bx.wrap(cp),
                    sigma_t_max: f.sigma_t_max,
                    sigma_s_max: f.sigma_s_max,
                });
            }
        }
        if failed {
            // the broken bonds leave the groups of four; the contacts of the
            // failed bonds go to the contact pass
            self.compact_bonds();
            self.map_bonded_pairs();
        }
        // (the second half kick ran in the force pass)
        let tp = self.forces_totals;
        // bookkeeping
        let wall_f_new = self.wall_force_z_on_particles();
        let mut w_walls = 0.0;
        for (k, w) in self.walls.iter().enumerate() {
            w_walls += 0.5 * (wall_f_old[k] + wall_f_new[k]) * w.velocity_z * dt;
        }
        let w_ext = tp.work;
        let diss = self.forces_totals.dissipated;
        self.energy.work_walls += w_walls;
        self.energy.work_external += w_ext;
        self.energy.dissipated += diss;
        self.energy_budget += w_walls.max(0.0) + w_ext.max(0.0);
        self.check()
    }

    fn wall_force_z_on_particles(&self) -> [f64; MAX_WALLS] {
        let mut out = [0.0; MAX_WALLS];
        for (k, f) in self.wall_forces.iter().enumerate() {
            out[k] = -f.z;
        }
        out
    }

    /// Kinetic + elastic energy (as [`Energies::mechanical`]) by fixed-chunk
    /// parallel sums (deterministic for any thread count), for the energy check.
    fn mechanical_energy(&mut self) -> f64 {
        let buf = &mut self.energy_buf;
        let bl = &self.bond_law;
        let mut total = 0.0;
        let st = &self.state;
        st.velocity
            .par_chunks(CHUNK)
            .zip(st.angular_velocity.par_chunks(CHUNK))
            .zip(st.mass.par_chunks(CHUNK))
            .zip(st.inertia.par_chunks(CHUNK))
            .map(|(((v, w), m), i)| {
                let mut e = 0.0;
                for k in 0..v.len() {
                    e += 0.5 * m[k] * v[k].norm_squared() + 0.5 * i[k] * w[k].norm_squared();
                }
                e
            })
            .collect_into_vec(buf);
        total += buf.iter().sum::<f64>();
        self.bonds
            .par_chunks(CHUNK)
            .map(|c| {
                c.iter()
                    .filter(|b| b.intact)
                    .map(|b| bl.energy(&b.state))
                    .sum::<f64>()
            })
            .collect_into_vec(buf);
        total += buf.iter().sum::<f64>();
        // slots that are not live hold no energy
        let slots = |out: &[Slot], live: &[bool], buf: &mut Vec<f64>| {
            out.par_chunks(CHUNK)
                .zip(live.par_chunks(CHUNK))
                .map(|(o, l)| {
                    o.iter()
                        .zip(l)
                        .filter(|(_, l)| **l)
                        .map(|(s, _)| s.energy)
                        .sum::<f64>()
                })
                .collect_into_vec(buf);
            buf.iter().sum::<f64>()
        };
        total += slots(&self.contact_out, &self.contact_live, buf);
        total += slots(&self.wall_out, &self.wall_live, buf);
        total
    }

    fn check(&mut self) -> Result<()> {
        let st = &self.state;
        if self.forces_totals.non_finite {
            // find and name the particle (rare path)
            stability::check_finite(self.step, &st.position, &st.velocity, &st.angular_velocity)?;
        }
        stability::check_overlap(
            self.step,
            self.forces_totals.max_overlap,
            self.solver.max_overlap_ratio,
        )?;
        let every = self.solver.energy_check_interval;
        if every > 0 && self.step % every == 0 {
            let e = self.mechanical_energy();
            stability::check_energy(
                self.step,
                e,
                self.energy_budget,
                self.solver.energy_growth_factor,
                self.energy_floor,
            )?;
        }
        Ok(())
    }

    // ----- accessors -----

    /// Time step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Change the time step (s); Verlet tolerates a change between steps.
    pub fn set_dt(&mut self, dt: f64) -> Result<()> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(Error::invalid("dt", dt, "(0, inf)"));
        }
        self.dt = dt;
        Ok(())
    }
    /// Steps done.
    pub fn step_count(&self) -> u64 {
        self.step
    }
    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Particle state.
    pub fn state(&self) -> &ParticleState {
        &self.state
    }
    /// Mutable particle state (prescribe velocities, change external loads).
    /// Positions changed here take effect at the next step; bonds keep their state.
    pub fn state_mut(&mut self) -> &mut ParticleState {
        // Energy put in by hand is not work the solver can see: the budget of
        // the energy check takes the energy present at the next step on top.
        self.state_touched = true;
        &mut self.state
    }
    /// The box.
    pub fn periodic_box(&self) -> &PeriodicBox {
        &self.bx
    }
    /// Material parameters.
    pub fn material(&self) -> &MaterialParams {
        &self.material
    }
    /// Solver parameters.
    pub fn solver(&self) -> &SolverParams {
        &self.solver
    }
    /// The bond law.
    pub fn bond_law(&self) -> &B {
        &self.bond_law
    }
    /// The contact law.
    pub fn contact_law(&self) -> &C {
        &self.contact_law
    }
    /// Walls (current positions).
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }
    /// Mutable walls (change a velocity between steps).
    pub fn walls_mut(&mut self) -> &mut [Wall] {
        &mut self.walls
    }
    /// Sum of the forces the particles exert on each wall at the last
    /// evaluation, N (the bottom wall of a compressed column sees -z).
    pub fn wall_forces(&self) -> &[Vector3<f64>] {
        &self.wall_forces
    }
    /// All bonds, by id (the order in which they were built: sorted by
    /// (i, j)); the id is what [`System::bond_report`], [`System::bond_force`]
    /// and [`FailureEvent::bond`] take.
    pub fn bonds(&self) -> impl ExactSizeIterator<Item = &Bond<B::State>> + '_ {
        self.bond_slot.iter().map(|&s| &self.bonds[s as usize])
    }
    /// Intact bonds.
    pub fn intact_bonds(&self) -> usize {
        self.bonds.iter().filter(|b| b.intact).count()
    }
    /// Broken bonds.
    pub fn broken_bonds(&self) -> usize {
        self.bonds.len() - self.intact_bonds()
    }
    /// Failure events since the last drain.
    pub fn failure_events(&self) -> &[FailureEvent] {
        &self.events
    }
    /// Take the failure events recorded since the last drain.
    pub fn drain_failure_events(&mut self) -> Vec<FailureEvent> {
        std::mem::take(&mut self.events)
    }
    /// Report of bond `b` (its id; loads after the last evaluation; zero
    /// after failure).
    pub fn bond_report(&self, b: usize) -> BondReport {
        let bond = &self.bonds[self.bond_slot[b] as usize];
        if bond.intact {
            self.bond_law.report(&bond.state)
        } else {
            BondReport::default()
        }
    }
    /// Force/torques of bond `b` (its id) at the last evaluation (force on
    /// particle j).
    pub fn bond_force(&self, b: usize) -> PairForce {
        self.bond_out[self.bond_slot[b] as usize]
    }
    /// Contact pairs currently in the neighbour list and their forces (force on j).
    pub fn contact_forces(&self) -> impl Iterator<Item = ((usize, usize), PairForce)> + '_ {
        self.neighbors
            .pairs()
            .iter()
            .zip(&self.contact_out)
            .filter(|(_, s)| s.overlap_ratio > 0.0)
            .map(|(&(i, j), s)| ((i as usize, j as usize), s.force))
    }
    /// Number of touching sphere-sphere contacts.
    pub fn touching_contacts(&self) -> usize {
        self.contact_out
            .iter()
            .filter(|s| s.overlap_ratio > 0.0)
            .count()
    }
    /// Neighbour-list builds so far.
    pub fn neighbor_builds(&self) -> u64 {
        self.neighbors.builds()
    }
    /// Energies now.
    pub fn energies(&self) -> Energies {
        let mut e = self.energy;
        e.kinetic_translational = self.state.kinetic_translational();
        e.kinetic_rotational = self.state.kinetic_rotational();
        e.bond_elastic = self
            .bonds
            .iter()
            .filter(|b| b.intact)
            .map(|b| self.bond_law.report(&b.state).energy)
            .sum();
        e.contact_elastic = self
            .contact_out
            .iter()
            .chain(&self.wall_out)
            .map(|s| s.energy)
            .sum();
        e
    }
    /// Total linear momentum, kg m/s.
    pub fn linear_momentum(&self) -> Vector3<f64> {
        let st = &self.state;
        st.velocity.iter().zip(&st.mass).map(|(v, m)| v * *m).sum()
    }
    /// Angular momentum about the centre of mass including spins, kg m^2/s.
    /// Positions are unwrapped relative to particle 0 by the minimum image
    /// (valid for a cluster smaller than half the box).
    pub fn angular_momentum(&self) -> Vector3<f64> {
        let st = &self.state;
        let x0 = st.position[0];
        let rel: Vec<Vector3<f64>> = st.position.iter().map(|p| self.bx.delta(&x0, p)).collect();
        let mt: f64 = st.mass.iter().sum();
        let com: Vector3<f64> = rel
            .iter()
            .zip(&st.mass)
            .map(|(r, m)| r * *m)
            .sum::<Vector3<f64>>()
            / mt;
        let mut l = Vector3::zeros();
        for (i, r) in rel.iter().enumerate() {
            l += (r - com).cross(&(st.velocity[i] * st.mass[i]))
                + st.angular_velocity[i] * st.inertia[i];
        }
        l
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drift4_is_drift_one_bit_for_bit() {
        // a small LCG: positions near the periodic faces (some cross them),
        // a few zero and a few large rotations, a few fixed particles
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let n = 203;
        let bx = PeriodicBox {
            lengths: [1.0, 0.8, 1.2],
            periodic: [true, true, false],
        };
        let v3 = |r: &mut dyn FnMut() -> f64, s: f64| Vector3::new(r() * s, r() * s, r() * s);
        let mut x: Vec<_> = (0..n)
            .map(|_| {
                let mut p = v3(&mut rnd, 2e-3);
                for a in 0..3 {
                    if rnd() > 0.0 {
                        p[a] += bx.lengths[a] * (rnd() + 0.5).floor().max(0.0);
                    }
                    p[a] = bx.wrap(p)[a];
                }
                p
            })
            .collect();
        let reference: Vec<_> = x.iter().map(|p| bx.wrap(p + v3(&mut rnd, 1e-3))).collect();
        let mut v: Vec<_> = (0..n).map(|_| v3(&mut rnd, 1.0)).collect();
        let mut w: Vec<_> = (0..n)
            .map(|k| match k % 17 {
                0 => Vector3::zeros(),
                1 => v3(&mut rnd, 1e3),
                _ => v3(&mut rnd, 10.0),
            })
            .collect();
        let mut q: Vec<_> = (0..n)
            .map(|_| UnitQuaternion::from_scaled_axis(v3(&mut rnd, 3.0)))
            .collect();
        let force: Vec<_> = (0..n).map(|_| v3(&mut rnd, 1e-3)).collect();
        let torque: Vec<_> = (0..n).map(|_| v3(&mut rnd, 1e-6)).collect();
        let hm: Vec<_> = (0..n).map(|_| 0.3 + rnd()).collect();
        let hi: Vec<_> = (0..n).map(|_| 20.0 + rnd()).collect();
        let ft: Vec<_> = (0..n).map(|k| k % 29 == 3).collect();
        let fr: Vec<_> = (0..n).map(|k| k % 31 == 5).collect();
        let zeros = vec![Vector3::zeros(); n];
        let c = DriftCtx {
            force: &force,
            torque: &torque,
            hm: &hm,
            hi: &hi,
            ft: &ft,
            fr: &fr,
            ef: &zeros,
            et: &zeros,
            external: false,
            reference: &reference,
            bx,
            dt: 1e-4,
        };
        let (mut x1, mut v1, mut w1, mut q1) = (x.clone(), v.clone(), w.clone(), q.clone());
        let mut work1 = vec![1.0; n];
        let mut m1 = 0.0f64;
        for k in 0..n {
            let d2 = drift_one(
                &c,
                k,
                &mut x1[k],
                &mut v1[k],
                &mut w1[k],
                &mut q1[k],
                &mut work1[k],
            );
            m1 = m1.max(d2);
        }
        // the lanes take a regular group
        let (mut x4, mut v4, mut w4, mut q4) = (x.clone(), v.clone(), w.clone(), q.clone());
        let mut m4 = F4::splat(0.0);
        let r = 8..12;
        assert!(drift4(
            &c,
            8,
            &mut x4[r.clone()],
            &mut v4[r.clone()],
            &mut w4[r.clone()],
            &mut q4[r.clone()],
            &mut [0.0; 4],
            &mut m4
        ));
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            let (mut x4, mut v4, mut w4, mut q4) = (x.clone(), v.clone(), w.clone(), q.clone());
            let mut work = vec![1.0; n];
            // SAFETY: the CPU has AVX (checked just above).
            let m =
                unsafe { drift_chunk_avx(&c, 0, &mut x4, &mut v4, &mut w4, &mut q4, &mut work) };
            assert_eq!(m.to_bits(), m1.to_bits());
            assert_eq!(x4, x1);
            assert_eq!(q4, q1);
        }
        let mut work = vec![1.0; n];
        let m = drift_chunk(&c, 0, &mut x, &mut v, &mut w, &mut q, &mut work);
        let bits = |a: &[Vector3<f64>]| {
            a.iter()
                .flat_map(|p| p.iter().map(|c| c.to_bits()))
                .collect::<Vec<_>>()
        };
        let qbits = |a: &[UnitQuaternion<f64>]| {
            a.iter()
                .flat_map(|p| p.coords.iter().map(|c| c.to_bits()))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&x), bits(&x1));
        assert_eq!(bits(&v), bits(&v1));
        assert_eq!(bits(&w), bits(&w1));
        assert_eq!(qbits(&q), qbits(&q1));
        assert_eq!(work, work1);
        assert_eq!(m.to_bits(), m1.to_bits());
    }

    #[test]
    fn rotate_by_matches_exponential_map() {
        let q0 = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.2, 0.9));
        for dth in [
            Vector3::new(1e-3, -2e-3, 4e-3),
            Vector3::new(0.2, 0.1, -0.3),
            Vector3::zeros(),
        ] {
            let want = UnitQuaternion::from_scaled_axis(dth) * q0;
            assert!(rotate_by(&q0, &dth).angle_to(&want) < 1e-14);
        }
    }
}
