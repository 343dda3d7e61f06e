//! Bond-state Monte Carlo sampler of Baxter's sticky-hard-sphere (SHS) ensemble
//! (Kranendonk & Frenkel; Seaton & Glandt; the paper's Sec. II C).
//!
//! # Ensemble
//!
//! `N` spheres of diameter `d` in a cubic periodic box of side `L`,
//! `phi = N pi d^3 / (6 L^3)`. The pair Boltzmann factor of the `delta -> 0`
//! limit of the paper's Eq. (1) is
//!
//! ```text
//! e(r) = theta(r - d) + w delta(r - d),     w = d / (12 tau)   (m)
//! ```
//!
//! so the configuration measure is `prod_{i<j} e(r_ij)`: bonds are exact
//! contacts, each worth a factor `w` times the surface measure of the constraint.
//!
//! # The bond-state move (exact heat bath of one particle)
//!
//! Fix every particle but `k`. Expanding `prod_j e(r_kj)` over which partners
//! `k` touches, the conditional measure of `k`'s position is
//!
//! ```text
//! pi(x | rest) ∝ 1[no overlap] * ( dx  +  w sum_j dS_j  +  w^2 sum_{i<j} dC_ij  +  w^3 sum_{i<j<l} dP_ijl + ... )
//! ```
//!
//! where `dS_j` is the area measure on the sphere of radius `d` about `j`,
//! `dC_ij = delta(|x-x_i|-d) delta(|x-x_j|-d) d^3x` the double-contact measure
//! and `dP_ijl` the triple one (four or more simultaneous contacts of `k` have
//! zero measure given generic positions of the others). The co-area formula
//! (derived in the crate-internal module `shs::mc::geometry`) gives their totals:
//!
//! * `V_0 = L^3` (position uniform in the box);
//! * `V_1 = w (N-1) 4 pi d^2` (partner uniform, position uniform on its sphere);
//! * `V_2 = w^2 sum_{pairs, s_ij < 2d} 2 pi d^2 / s_ij`: the measure of the
//!   circle is its length `2 pi rho` divided by `|n_i x n_j| = s rho / d^2`,
//!   **not** the circumference `2 pi rho` of some book descriptions; the
//!   Jacobian is constant along the circle, so the position is uniform on it;
//! * `V_3 = w^3 sum_{triplets} 2 d^3 / (h |a x b|)`: the sum over the two
//!   intersection points of `1 / |det(n_i, n_j, n_l)|`, both points equally
//!   likely.
//!
//! The move draws `alpha` with probability `V_alpha / V_tot`, then the partner
//! (particle, pair, triplet) with probability proportional to its measure, then
//! the position on the manifold as above. Its proposal density (as a measure)
//! is therefore `q(x') = mu(x') / V_tot`, where `mu` is the overlap-blind
//! measure in the bracket above and `V_tot = sum V_alpha` depends only on the
//! other particles. Since `pi(x' | rest) = 1[no overlap](x') mu(x') / Z_k`,
//!
//! ```text
//! pi(x) q(x') = 1[x ok] 1[x' ok] mu(x) mu(x') / (Z_k V_tot) = pi(x') q(x)   when both are overlap-free,
//! ```
//!
//! so detailed balance holds with acceptance probability one for overlap-free
//! targets and zero otherwise: the move is an independence sampler whose
//! acceptance is "no overlap". Particles with more than three contacts are
//! skipped (counted as rejected): such states are never proposed, so the
//! move can neither enter nor leave them, and skipping is the identity on that
//! class, which keeps detailed balance. Those particles are freed when a
//! partner moves away.
//!
//! After acceptance `k`'s old contacts are broken and its new ones are exactly
//! the chosen partners: positions are computed on the manifold to round-off,
//! and a proposal that comes within the contact tolerance (`| |r| - d | <
//! 1e-9 d`) of any other sphere is refused, like an overlap (a set of
//! relative measure ~1e-9, symmetric between forward and reverse moves).
//!
//! # Local moves (optional, off by default)
//!
//! The global move's acceptance is small in dense states (about 3 % at
//! `phi = 0.3`, `tau = 0.13`). After the bond-state moves of each pass,
//! `local_sweeps` sweeps of contact-set preserving moves visit every particle
//! in index order:
//!
//! * no contact: translation by a vector uniform in a cube of half-side
//!   `local_step d` (symmetric);
//! * one contact with `j`: the direction `n` from `j` becomes
//!   `normalise(n + local_step * g)`, `g` uniform in the unit ball; the law of
//!   the new direction is invariant under rotations about `n`, so its density
//!   on the sphere is a function of the angle only: symmetric;
//! * two contacts `i, j`: rotation about the axis `i-j` by an angle uniform in
//!   `[-psi_m, psi_m]`, `psi_m = local_step d / rho` (symmetric; the target
//!   density along the circle is constant);
//! * three or more contacts: no local move (the position is fixed given the others).
//!
//! Each keeps `k` on the same contact manifold (whose target measure is the
//! uniform one used by the proposal), proposes symmetrically and is accepted
//! iff the new position overlaps nothing and makes no new contact; detailed
//! balance is exact. The chain is the composition of moves each of which
//! leaves the SHS measure invariant (a systematic-scan sampler: invariance, not
//! detailed balance of the composite).
//!
//! They are off by default because, measured, they do not pay for themselves
//! here: an accepted local move costs a full update of the moved particle's
//! pairs and triplets (~6.5 us per attempt), as much as ~4 global
//! proposals (~1.7 us each), and one or two local sweeps per pass shorten the
//! approach of `z_c` to its plateau by at most ~20 % in passes while doubling
//! or tripling the time per pass (N = 1024 and 2048 at `(0.3, 0.13)` and
//! `(0.35, 0.07)`). The global move is itself a heat bath over the whole
//! box. Enable them (`local_sweeps = 1`, `local_step = 0.3`, acceptance ~0.75)
//! where relaxation within the bond network matters more than `z_c`.
//!
//! # Bookkeeping
//!
//! Neighbour lists within `2d` (cell list of side `>= 2d`) carry the pair
//! measures; per-particle sums `P_i` (pairs containing `i`) and `T_i`
//! (triplets containing `i`) live in Fenwick trees, with integer counts of
//! pairs and triplets. `V_2(k) = w^2 (S_2 - P_k)`, `V_3(k) = w^3 (S_3 - T_k)`;
//! the counts decide exactly whether they are zero. A pair is drawn by drawing
//! `i ∝ P_i`, then a neighbour `j ∝ 2 pi d^2 / s_ij` (so a pair has probability
//! `∝` its measure, reachable from both ends), redrawing if it contains `k`;
//! a triplet by drawing `i ∝ T_i` and one of `i`'s triplets by an
//! early-stopping scan with `u ~ U(0, T_i (1 + 1e-6))` (an overshoot past the
//! last triplet is redrawn, so the stored `T_i` cancels and each triplet has
//! probability `∝` its measure up to the round-off of the prefix sums),
//! redrawing if it contains `k`. Triplet
//! measures are computed from the three directly computed squared sides,
//! sorted, so every member gets the same bits and removal undoes addition. After 64 failed redraws the partner is drawn
//! by exact enumeration (rejection then fallback is still exact). An accepted
//! move updates only what touches the moved particle; the sums are recomputed
//! from scratch every [`REFRESH_PASSES`] passes and the tree prefix sums every
//! pass, against round-off drift. Overlap checks use a second cell list of side
//! `>= d`. Minimum image is unique because `L >= 4d` is required (partners are
//! within `2d` of each other).
//!
//! # Start and passes
//!
//! A lattice (simple, body- or face-centred cubic, whichever has the largest
//! spacing; `N` of its sites drawn at random), then `init_sweeps` sweeps of
//! hard-sphere Metropolis shuffling (as in the paper), then `passes` passes.
//! One pass = `N` bond-state trial moves, particles in index order, then the
//! local sweeps. Everything is drawn from one `ChaCha8Rng` seeded with `seed`.

use super::mc::state::{CONTACT_TOL, State};
use crate::error::{Error, Result};
use crate::validate::{Range, check, check_noted};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Passes between full recomputations of the pair and triplet sums.
pub const REFRESH_PASSES: u64 = 20;

fn default_local_sweeps() -> u32 {
    0
}
fn default_local_step() -> f64 {
    0.3
}
fn default_init_sweeps() -> u32 {
    50
}

/// What to sample and how. Lengths in metres.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SamplerConfig {
    /// Number of spheres, 2..=65536.
    pub n: usize,
    /// Volume fraction `N pi d^3 / (6 L^3)`, in [1e-6, 0.5] and at most
    /// `n pi / 384` (box side at least 4 diameters).
    pub phi: f64,
    /// Baxter stickiness, > 0.
    pub tau: f64,
    /// Seed of every random choice.
    pub seed: u64,
    /// Bond-state passes (one pass = one trial move per particle), at most 10^7.
    pub passes: u64,
    /// Side of the cubic periodic box (m), in [1e-9, 1e9].
    pub box_side: f64,
    /// Sweeps of local (contact-preserving) moves after each pass; 0 = off.
    #[serde(default = "default_local_sweeps")]
    pub local_sweeps: u32,
    /// Local-move step in units of d (translation half-width, rolling scale,
    /// arc length along the contact circle), in (0, 1].
    #[serde(default = "default_local_step")]
    pub local_step: f64,
    /// Hard-sphere Metropolis shuffle sweeps of the lattice start.
    #[serde(default = "default_init_sweeps")]
    pub init_sweeps: u32,
}

impl Default for SamplerConfig {
    fn default() -> Self {
        Self {
            n: 2048,
            phi: 0.3,
            tau: 0.13,
            seed: 1,
            passes: 3000,
            box_side: 1.0,
            local_sweeps: default_local_sweeps(),
            local_step: default_local_step(),
            init_sweeps: default_init_sweeps(),
        }
    }
}

impl SamplerConfig {
    /// Sphere diameter from `n`, `phi` and the box side.
    pub fn diameter(&self) -> f64 {
        (6.0 * self.phi * self.box_side.powi(3) / (std::f64::consts::PI * self.n as f64)).cbrt()
    }

    /// Largest `phi` for `n` spheres with a box of at least 4 diameters.
    pub fn max_phi(n: usize) -> f64 {
        (n as f64 * std::f64::consts::PI / 384.0).min(MAX_PHI)
    }

    /// Refuse what the sampler cannot do, naming the parameter and its range.
    pub fn validate(&self) -> Result<()> {
        if !(MIN_N..=MAX_N).contains(&self.n) {
            return Err(Error::invalid("n", self.n, format!("[{MIN_N}, {MAX_N}]")));
        }
        check("phi", self.phi, Range::closed(MIN_PHI, MAX_PHI))?;
        let pmax = Self::max_phi(self.n);
        if self.phi > pmax {
            return Err(Error::invalid(
                "phi",
                self.phi,
                format!(
                    "[{}, {pmax:.6}] for n = {}: the box side must be at least 4 diameters \
                     (phi <= n pi / 384); use more spheres or a lower phi",
                    crate::validate::number(MIN_PHI),
                    self.n
                ),
            ));
        }
        check("tau", self.tau, Range::POSITIVE)?;
        check_noted(
            "box_side",
            self.box_side,
            Range::closed(MIN_BOX_SIDE, MAX_BOX_SIDE),
            "m",
        )?;
        check("local_step", self.local_step, Range::open_closed(0.0, 1.0))?;
        if self.passes > MAX_PASSES {
            return Err(Error::invalid(
                "passes",
                self.passes,
                format!(
                    "[0, {MAX_PASSES}] (the per-pass diagnostics hold one row per pass in memory)"
                ),
            ));
        }
        Ok(())
    }
}

/// Fewest spheres the sampler takes (a bond needs two).
pub const MIN_N: usize = 2;
/// Most spheres the sampler takes.
pub const MAX_N: usize = 65536;
/// Largest volume fraction: the bond-state move's acceptance (no overlap)
/// vanishes in the dense hard-sphere fluid.
pub const MAX_PHI: f64 = 0.5;
/// Smallest volume fraction: below it the diameter approaches the
/// resolution of the positions (d / L = 3e-4 at phi = 1e-6 and n = 65536,
/// while contacts are exact to 1e-9 d).
pub const MIN_PHI: f64 = 1e-6;
/// Box sides (m) from a nanometre to a million kilometres: any physical
/// specimen, and far from where `L^3` and the effective volumes of the
/// move (m^3) under- or overflow.
pub const MIN_BOX_SIDE: f64 = 1e-9;
/// See [`MIN_BOX_SIDE`].
pub const MAX_BOX_SIDE: f64 = 1e9;
/// Most passes: [`Sample::diagnostics`] keeps ~90 bytes per pass (0.9 GB here).
pub const MAX_PASSES: u64 = 10_000_000;

/// Diagnostics of one pass, written to the CSV beside the packing.
#[derive(Debug, Clone, Serialize)]
pub struct PassDiagnostics {
    pub pass: u64,
    /// Mean number of exact contacts per sphere after the pass.
    pub z_c: f64,
    /// Accepted / attempted bond-state moves in the pass (skipped ones count as rejected).
    pub acceptance: f64,
    /// Accepted / attempted local moves in the pass (0 when none was attempted).
    pub local_acceptance: f64,
    /// Local moves attempted in the pass.
    pub local_attempts: u64,
    /// Bond-state moves skipped because the particle had more than 3 contacts.
    pub skipped: u64,
    /// Fractions of spheres with 0, 1, 2, 3 and at least 4 contacts after the pass.
    pub frac_0: f64,
    pub frac_1: f64,
    pub frac_2: f64,
    pub frac_3: f64,
    pub frac_4plus: f64,
}

impl PassDiagnostics {
    /// The CSV header: the field names in order.
    pub const COLUMNS: [&'static str; 11] = [
        "pass",
        "z_c",
        "acceptance",
        "local_acceptance",
        "local_attempts",
        "skipped",
        "frac_0",
        "frac_1",
        "frac_2",
        "frac_3",
        "frac_4plus",
    ];

    /// Write `rows` as CSV atomically, the header always (also for a run of
    /// zero passes).
    pub fn write_csv(path: &std::path::Path, rows: &[PassDiagnostics]) -> Result<()> {
        let fail = |e: csv::Error| Error::Format {
            path: path.to_path_buf(),
            reason: e.to_string(),
        };
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        w.write_record(Self::COLUMNS).map_err(fail)?;
        for r in rows {
            w.serialize(r).map_err(fail)?;
        }
        let bytes = w.into_inner().map_err(|e| Error::Other(e.to_string()))?;
        crate::io::write_atomic(path, &bytes)
    }
}

/// A sampled configuration.
#[derive(Debug, Clone)]
pub struct Sample {
    /// Centres in `[0, L)^3` (m).
    pub positions: Vec<Vector3<f64>>,
    /// Diameter (m).
    pub diameter: f64,
    /// Exact contacts `i < j` with `| |r_ij| - d | < 1e-9 d`, sorted.
    pub contacts: Vec<[usize; 2]>,
    /// One row per pass.
    pub diagnostics: Vec<PassDiagnostics>,
    /// What the diagnostics say about the run (see [`super::run_checks`]).
    pub warnings: Vec<String>,
    /// The settings the sampler actually used (serialised into the packing).
    pub settings: serde_json::Value,
}

/// Build the start state (crate-internal: the benchmark times passes itself).
pub(crate) fn initial_state(cfg: &SamplerConfig) -> Result<State> {
    cfg.validate()?;
    let d = cfg.diameter();
    let w = d / (12.0 * cfg.tau);
    State::new(
        cfg.n,
        cfg.box_side,
        d,
        w,
        cfg.seed,
        cfg.init_sweeps,
        cfg.local_step,
    )
    .map_err(|reason| {
        Error::invalid(
            "phi",
            cfg.phi,
            format!("a value with a lattice start ({reason})"),
        )
    })
}

/// One pass: `N` bond-state moves in index order, then the local sweeps.
pub(crate) fn run_pass(st: &mut State, cfg: &SamplerConfig, pass: u64) -> PassDiagnostics {
    let n = st.n();
    if pass % REFRESH_PASSES == 0 {
        st.refresh_sums();
    } else {
        st.rebuild_trees();
    }
    let c0 = st.counters;
    for k in 0..n {
        st.bond_move(k);
    }
    for _ in 0..cfg.local_sweeps {
        for k in 0..n {
            st.local_move(k);
        }
    }
    let c1 = st.counters;
    let la = c1.local_attempts - c0.local_attempts;
    let f = st.bond_state_fractions();
    PassDiagnostics {
        pass: pass + 1,
        z_c: st.z_c(),
        acceptance: (c1.bond_accepted - c0.bond_accepted) as f64
            / (c1.bond_attempts - c0.bond_attempts).max(1) as f64,
        local_acceptance: if la > 0 {
            (c1.local_accepted - c0.local_accepted) as f64 / la as f64
        } else {
            0.0
        },
        local_attempts: la,
        skipped: c1.bond_skipped - c0.bond_skipped,
        frac_0: f[0],
        frac_1: f[1],
        frac_2: f[2],
        frac_3: f[3],
        frac_4plus: f[4],
    }
}

/// The protocol, as recorded in the packing file.
pub(crate) fn settings_json(cfg: &SamplerConfig, st: &State) -> serde_json::Value {
    let c = st.counters;
    serde_json::json!({
        "algorithm": "bond-state heat-bath Monte Carlo of Baxter SHS (Kranendonk-Frenkel \
                      effective volumes V0 = L^3, V1 = w(N-1)4 pi d^2, \
                      V2 = w^2 sum 2 pi d^2/s, V3 = w^3 sum 2 d^3/(h |a x b|)); \
                      acceptance = no overlap; particles with > 3 contacts skipped",
        "config": cfg,
        "contact_weight_w_over_d": 1.0 / (12.0 * cfg.tau),
        "contact_tolerance": CONTACT_TOL,
        "pass_order": "per pass: N bond-state moves, particles in index order 0..N-1; \
                       then local_sweeps sweeps of local moves in index order",
        "local_moves": {
            "sweeps_per_pass": cfg.local_sweeps,
            "step_over_d": cfg.local_step,
            "free": "translation uniform in a cube of half-side step*d",
            "one_contact": "roll on the partner sphere: n -> normalise(n + step*g), g uniform in the unit ball",
            "two_contacts": "rotation about the partner axis by U(-step*d/rho, step*d/rho)",
            "three_or_more": "none",
        },
        "initialisation": {
            "lattice": st.init.lattice,
            "spacing_over_d": st.init.spacing_over_d,
            "sites": "N lattice sites drawn at random",
            "hard_sphere_shuffle_sweeps": st.init.sweeps,
            "shuffle_final_step_over_d": st.init.final_step_over_d,
            "shuffle_final_acceptance": st.init.final_acceptance,
            "diameter_growth_sweeps": st.init.growth_sweeps,
        },
        "refresh_passes": REFRESH_PASSES,
        "rng": "rand_chacha::ChaCha8Rng::seed_from_u64(seed)",
        "totals": {
            "bond_attempts": c.bond_attempts,
            "bond_accepted": c.bond_accepted,
            "bond_skipped": c.bond_skipped,
            "proposed_by_alpha": c.proposed,
            "accepted_by_alpha": c.accepted,
            "local_attempts": c.local_attempts,
            "local_accepted": c.local_accepted,
            "partner_draw_fallbacks": c.fallbacks,
        },
    })
}

/// Run the sampler. `on_pass` is called after every pass (progress output).
pub fn sample(cfg: &SamplerConfig, mut on_pass: impl FnMut(&PassDiagnostics)) -> Result<Sample> {
    let mut st = initial_state(cfg)?;
    let mut diagnostics = Vec::with_capacity(cfg.passes.min(1 << 16) as usize);
    for pass in 0..cfg.passes {
        let dg = run_pass(&mut st, cfg, pass);
        on_pass(&dg);
        diagnostics.push(dg);
    }
    Ok(Sample {
        positions: st.pos.clone(),
        diameter: st.d,
        contacts: st.contact_list(),
        warnings: super::run_checks::warnings(&diagnostics, cfg.n),
        diagnostics,
        settings: settings_json(cfg, &st),
    })
}
