//! One static equilibrium of the linearised network at a platen
//! displacement delta, with the contacts' active set found by iteration.
//!
//! Per pair with fixed normal n and levers l_a, l_b, the relative
//! displacement of the contact point and the relative rotation are
//! dU = (u_b + theta_b x b_b) - (u_a + theta_a x b_a), dTheta = theta_b - theta_a,
//! b_a = l_a n, b_b = -l_b n (the explicit laws' kinematics to first order).
//! The loads on body b are F = -D_t dU + F0, M = -D_r dTheta; body a gets
//! -F and the torques follow from the branch vectors, so the element
//! stiffness is B^T D B (12 x 12) and F0 enters the right-hand side.
//!
//! - Bond: D_t = kn_b A n n^T + ks_b A (1 - n n^T), D_r = ks_b J n n^T + kn_b I (1 - n n^T).
//! - Contact, open: nothing. Closed (gap g0 + dU.n < 0): normal force
//!   kn (-(g0 + dU.n)) n; sticking: the shear spring of the explicit law
//!   counted from the previous equilibrium (or from where the gap closed),
//!   Fs = Fs0 - ks (1 - n n^T)(dU - dU0); slipping: Fs = mu Fn t with the
//!   slip direction t of the trial shear force (D_t = kn (n + mu t) n^T,
//!   unsymmetric).
//!
//! The iteration is Newton's on the out-of-balance load with each contact
//! in the state its gap and trial shear give at the iterate (a semismooth
//! Newton: the open / stick / slip pattern is the active set), with a
//! backtracking step and factorisations reused while they still converge.

use super::StaticsError;
use super::network::{Link, Motion, Network};
use super::sparse::{BlockMatrix, Factor};
use nalgebra::{Matrix3, Matrix6, Vector3};

/// State of one contact at an equilibrium.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactState {
    /// Closed (in compression).
    pub active: bool,
    /// Slipping (|Fs| = mu Fn).
    pub slip: bool,
    /// Slip direction (unit, tangential) when slipping.
    pub direction: Vector3<f64>,
    /// Shear force on body b, N.
    pub shear: Vector3<f64>,
    /// Normal force (compression positive), N.
    pub normal_force: f64,
    /// Relative displacement dU of the contact point, m.
    pub displacement: Vector3<f64>,
}

/// The loads in one bond (the explicit law's report quantities).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BondLoad {
    /// Normal force N, compression positive, N.
    pub normal_force: f64,
    /// Shear force on body b, N.
    pub shear: Vector3<f64>,
    /// Twisting moment (along n) on body b, N m.
    pub twist: f64,
    /// Bending moment on body b, N m.
    pub bending: Vector3<f64>,
}

impl BondLoad {
    /// `self + t (other - self)`.
    pub fn lerp(&self, other: &BondLoad, t: f64) -> BondLoad {
        BondLoad {
            normal_force: self.normal_force + t * (other.normal_force - self.normal_force),
            shear: self.shear + (other.shear - self.shear) * t,
            twist: self.twist + t * (other.twist - self.twist),
            bending: self.bending + (other.bending - self.bending) * t,
        }
    }
}

/// An equilibrium.
#[derive(Debug, Clone)]
pub struct Equilibrium {
    /// Platen displacement, m (the top platen moved by -delta along z).
    pub delta: f64,
    /// Displacements and rotations of the free unknowns (m, rad).
    pub q: Vec<f64>,
    /// Every candidate contact.
    pub contacts: Vec<ContactState>,
    /// Every bond element, in the network's order.
    pub bonds: Vec<BondLoad>,
    /// Force of the particles on the top platen (grips and wall), N,
    /// compression positive.
    pub reaction_top: f64,
    /// The same on the bottom platen, N.
    pub reaction_bottom: f64,
    /// Active-set iterations taken.
    pub iterations: usize,
}

impl Equilibrium {
    /// Closed contacts.
    pub fn active_contacts(&self) -> usize {
        self.contacts.iter().filter(|c| c.active).count()
    }
    /// Slipping contacts.
    pub fn slipping_contacts(&self) -> usize {
        self.contacts.iter().filter(|c| c.active && c.slip).count()
    }
}

/// What a solve starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// The tangent about the initial state: only touching pairs (gap 0)
    /// may close, every shear spring starts at zero (the problem is then
    /// homogeneous: the solution scales with delta).
    Tangent,
    /// A load step from a previous equilibrium (its contact states are the
    /// shear history and the first guess of the active set).
    Step,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Trial {
    active: bool,
    slip: bool,
    direction: Vector3<f64>,
    /// Shear force the stick spring starts from, N.
    shear0: Vector3<f64>,
    /// dU the stick spring counts from, m.
    reference: Vector3<f64>,
    /// Slipping: the iterate the slip law is linearised about (dU, the
    /// normal force and the norm of the trial shear force there).
    lin: Vector3<f64>,
    fn_lin: f64,
    trial_norm: f64,
}

/// The out-of-balance load at an iterate.
struct Residual {
    /// Its norm (torques over R), N.
    norm: f64,
    /// The same norm of the loads' magnitudes (what round-off is relative to), N.
    scale: f64,
    /// R on every free unknown, N and N m.
    vector: Vec<f64>,
    /// The contact states at the iterate.
    states: Vec<Trial>,
}

/// The stiffnesses and initial loads of one element in its state.
struct Springs {
    dt: Matrix3<f64>,
    dr: Matrix3<f64>,
    f0: Vector3<f64>,
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

/// Block (x, y) of B^T D B, with s_a = -1, s_b = +1 and X = [l n]x.
fn block(sx: f64, sy: f64, xx: &Matrix3<f64>, xy: &Matrix3<f64>, s: &Springs) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    let sxy = sx * sy;
    let uu = s.dt * sxy;
    let ut = s.dt * xy * sx;
    let tu = xx.transpose() * s.dt * sy;
    let tt = xx.transpose() * s.dt * xy + s.dr * sxy;
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&uu);
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&ut);
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&tu);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&tt);
    m
}

/// Solver state for one network: the matrix pattern and the last factor.
pub struct EquilibriumSolver<'n> {
    net: &'n Network,
    matrix: BlockMatrix,
    /// Per element (bonds, then contacts): block slots of (aa, ab, ba, bb).
    blocks: Vec<[Option<usize>; 4]>,
    factor: Option<(Factor, Vec<u8>)>,
    /// Bonds removed by [`EquilibriumSolver::break_bond`] (network order).
    broken: Vec<bool>,
    /// Bodies cut loose (in no bonded cluster held by a platen any more):
    /// their contacts stay open.
    released: Vec<bool>,
    /// Bumped by each break: a factor of an older generation is stale.
    generation: usize,
    /// Generation of the kept factor.
    factor_generation: usize,
    /// Per free body: the block slot of its ground spring.
    ground_slots: Vec<usize>,
    /// Ground spring on every free unknown, N/m (torques: N m per rad over
    /// R^2); 0 unless built by [`EquilibriumSolver::with_ground`].
    ground: f64,
    /// Iterate every Newton step with the kept factor as preconditioner
    /// (else only the tangent's).
    pub krylov_steps: bool,
    /// Numeric factorisations done.
    pub factorizations: usize,
    /// Triangular solves done.
    pub solves: usize,
}

/// BiCGSTAB's relative tolerance on a Newton step (an inexact Newton step:
/// the outer iteration still ends at 1e-10 of the loads).
const KRYLOV_TOLERANCE: f64 = 1e-9;
/// Iterations before the Newton step refactorises instead.
const KRYLOV_ITERATIONS: usize = 40;

fn free(m: Motion) -> Option<usize> {
    match m {
        Motion::Free(d) => Some(d),
        _ => None,
    }
}

impl<'n> EquilibriumSolver<'n> {
    /// Build the pattern of `net` (every bond and candidate contact).
    pub fn new(net: &'n Network) -> Result<Self, StaticsError> {
        Self::with_ground(net, 0.0)
    }

    /// [`EquilibriumSolver::new`] with a ground spring of `ground` (N/m;
    /// N m/rad times 1/R^2 on the rotations) on every free unknown, in the
    /// matrix and the residual alike: it keeps a piece cut loose by broken
    /// bonds from making the matrix singular. A tiny value (1e-9 of the
    /// contact stiffness) changes loaded equilibria by that fraction. Its
    /// blocks enter the pattern only when `ground > 0` (they change the
    /// factor's round-off, ~1e-15 of E).
    pub fn with_ground(net: &'n Network, ground: f64) -> Result<Self, StaticsError> {
        let mut pattern = Vec::new();
        let mut blocks = Vec::new();
        let links = net
            .bonds
            .iter()
            .map(|b| &b.link)
            .chain(net.contacts.iter().map(|c| &c.link));
        for l in links {
            let (fa, fb) = (free(net.motion[l.a]), free(net.motion[l.b]));
            let mut slot = [None; 4];
            let pairs = [(fa, fa), (fa, fb), (fb, fa), (fb, fb)];
            for (k, (r, c)) in pairs.into_iter().enumerate() {
                if let (Some(r), Some(c)) = (r, c) {
                    slot[k] = Some(pattern.len());
                    pattern.push((r, c));
                }
            }
            blocks.push(slot);
        }
        let mut ground_slots = Vec::new();
        if ground > 0.0 {
            for d in (0..net.dofs).step_by(6) {
                ground_slots.push(pattern.len());
                pattern.push((d, d));
            }
        }
        let matrix = BlockMatrix::new(net.dofs, &pattern)?;
        Ok(Self {
            net,
            matrix,
            blocks,
            factor: None,
            broken: vec![false; net.bonds.len()],
            released: vec![false; net.motion.len()],
            generation: 0,
            factor_generation: 0,
            ground_slots,
            ground,
            krylov_steps: false,
            factorizations: 0,
            solves: 0,
        })
    }

    /// Remove bond `k` (network order) from every later solve: a bond
    /// that failed. The pair's contact (in parallel) stays.
    pub fn break_bond(&mut self, k: usize) {
        if !self.broken[k] {
            self.broken[k] = true;
            self.generation += 1;
        }
    }

    /// Leave body `b` out of every contact from now on (a piece cut loose
    /// by broken bonds: free to move off, it carries no load, as the
    /// network leaves out a floppy cluster from the start).
    pub fn release(&mut self, b: usize) {
        if !self.released[b] {
            self.released[b] = true;
            self.generation += 1;
        }
    }

    /// Whether body `b` was released.
    pub fn is_released(&self, b: usize) -> bool {
        self.released[b]
    }

    /// Whether bond `k` was broken.
    pub fn is_broken(&self, k: usize) -> bool {
        self.broken[k]
    }

    /// Stored entries of the matrix.
    pub fn nnz(&self) -> usize {
        self.matrix.nnz()
    }

    fn body_motion(&self, body: usize, delta: f64, q: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
        match self.net.motion[body] {
            Motion::Free(d) => (
                Vector3::new(q[d], q[d + 1], q[d + 2]),
                Vector3::new(q[d + 3], q[d + 4], q[d + 5]),
            ),
            Motion::Platen => (Vector3::new(0.0, 0.0, -delta), Vector3::zeros()),
            Motion::Fixed | Motion::Excluded => (Vector3::zeros(), Vector3::zeros()),
        }
    }

    /// The gap of `l` (not necessarily an element) at the equilibrium, m.
    pub fn gap_at(&self, l: &Link, eq: &Equilibrium) -> f64 {
        l.gap + self.relative(l, eq.delta, &eq.q).0.dot(&l.normal)
    }

    /// (dU, dTheta) of a link.
    fn relative(&self, l: &Link, delta: f64, q: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
        let (ua, ta) = self.body_motion(l.a, delta, q);
        let (ub, tb) = self.body_motion(l.b, delta, q);
        let ba = l.normal * l.lever_a;
        let bb = -l.normal * l.lever_b;
        ((ub + tb.cross(&bb)) - (ua + ta.cross(&ba)), tb - ta)
    }

    fn contact_springs(&self, k: usize, t: &Trial) -> Option<Springs> {
        if !t.active {
            return None;
        }
        let c = &self.net.contacts[k];
        let n = c.link.normal;
        let nn = n * n.transpose();
        let p = Matrix3::identity() - nn;
        let mu = self.net.friction;
        Some(if t.slip {
            // Fs = mu Fn t(dU), t the direction of the trial force
            // Fs0 - ks (1 - n n^T)(dU - dU0): Newton's tangent about the
            // last iterate, dF = -[kn (n + mu t) n^T + mu Fn ks / |trial| (P - t t^T)] d(dU)
            // (the second term is the turning of t; without it the slip
            // directions converge slowly or not at all)
            let tt = t.direction * t.direction.transpose();
            let turn = (p - tt) * (mu * t.fn_lin * c.ks / t.trial_norm);
            let a = n + t.direction * mu;
            Springs {
                dt: a * n.transpose() * c.kn + turn,
                dr: Matrix3::zeros(),
                f0: -a * (c.kn * c.link.gap) + turn * t.lin,
            }
        } else {
            Springs {
                dt: nn * c.kn + p * c.ks,
                dr: Matrix3::zeros(),
                f0: -n * (c.kn * c.link.gap) + t.shear0 + p * t.reference * c.ks,
            }
        })
    }

    /// The springs of bond `k`; none once it is broken.
    fn bond_springs(&self, k: usize) -> Option<Springs> {
        if self.broken[k] {
            return None;
        }
        let b = &self.net.bonds[k];
        let n = b.link.normal;
        let nn = n * n.transpose();
        let p = Matrix3::identity() - nn;
        let s = &b.spring;
        Some(Springs {
            dt: nn * s.normal + p * s.shear,
            dr: nn * s.twist + p * s.bending,
            f0: Vector3::zeros(),
        })
    }

    /// Assemble the matrix and the right-hand side for the trial states.
    fn assemble(&mut self, delta: f64, load: f64, trial: &[Trial], rhs: &mut [f64]) {
        self.matrix.clear();
        for (r, e) in rhs.iter_mut().zip(&self.net.external) {
            *r = load * e;
        }
        let nb = self.net.bonds.len();
        for e in 0..nb + self.net.contacts.len() {
            let (link, springs) = if e < nb {
                (self.net.bonds[e].link, self.bond_springs(e))
            } else {
                (
                    self.net.contacts[e - nb].link,
                    self.contact_springs(e - nb, &trial[e - nb]),
                )
            };
            let Some(s) = springs else { continue };
            let x = [
                skew(&(link.normal * link.lever_a)),
                skew(&(link.normal * link.lever_b)),
            ];
            let sign = [-1.0, 1.0];
            let bodies = [link.a, link.b];
            let slots = self.blocks[e];
            for xi in 0..2 {
                let Some(row) = free(self.net.motion[bodies[xi]]) else {
                    continue;
                };
                // B_x^T F0
                let fu = s.f0 * sign[xi];
                let ft = x[xi].transpose() * s.f0;
                for c in 0..3 {
                    rhs[row + c] += fu[c];
                    rhs[row + 3 + c] += ft[c];
                }
                for yi in 0..2 {
                    let m = block(sign[xi], sign[yi], &x[xi], &x[yi], &s);
                    match self.net.motion[bodies[yi]] {
                        Motion::Free(_) => {
                            let slot = slots[2 * xi + yi].expect("free pair has a slot");
                            self.matrix.set_block(slot, &m);
                        }
                        Motion::Platen => {
                            // - K_xy q_y, q_y = (0, 0, -delta, 0, 0, 0)
                            for r in 0..6 {
                                rhs[row + r] += m[(r, 2)] * delta;
                            }
                        }
                        Motion::Fixed | Motion::Excluded => {}
                    }
                }
            }
        }
        if self.ground > 0.0 {
            let kr = self.ground * self.net.radius * self.net.radius;
            let g = Matrix6::from_diagonal(&nalgebra::Vector6::new(
                self.ground,
                self.ground,
                self.ground,
                kr,
                kr,
                kr,
            ));
            for &slot in &self.ground_slots {
                self.matrix.set_block(slot, &g);
            }
        }
    }

    /// The state a contact takes for the solution `q`.
    #[allow(clippy::too_many_arguments)]
    fn update(
        &self,
        k: usize,
        delta: f64,
        q: &[f64],
        hist: &ContactState,
        old: &Trial,
        start: Start,
        gap_tolerance: f64,
    ) -> Trial {
        let c = &self.net.contacts[k];
        let n = c.link.normal;
        let (du, _) = self.relative(&c.link, delta, q);
        let gap = c.link.gap + du.dot(&n);
        let inactive = Trial {
            active: false,
            slip: false,
            direction: Vector3::zeros(),
            shear0: Vector3::zeros(),
            reference: Vector3::zeros(),
            lin: Vector3::zeros(),
            fn_lin: 0.0,
            trial_norm: 0.0,
        };
        if gap + gap_tolerance >= 0.0
            || (start == Start::Tangent && c.link.gap != 0.0)
            || self.released[c.link.a]
            || self.released[c.link.b]
        {
            return inactive;
        }
        let (shear0, reference) = if hist.active {
            (hist.shear, hist.displacement)
        } else if old.active {
            (old.shear0, old.reference)
        } else {
            // it closed in this step: the spring starts where the gap did
            // (linear between the previous equilibrium and this solution)
            let g_prev = c.link.gap + hist.displacement.dot(&n);
            let a = if g_prev > 0.0 {
                g_prev / (g_prev - gap)
            } else {
                0.0
            };
            (
                Vector3::zeros(),
                hist.displacement + (du - hist.displacement) * a,
            )
        };
        let p = Matrix3::identity() - n * n.transpose();
        let trial = shear0 - p * (du - reference) * c.ks;
        let fn_ = -c.kn * gap;
        let cap = self.net.friction * fn_;
        let norm = trial.norm();
        let slip = norm > cap && norm > 0.0;
        Trial {
            active: true,
            slip,
            direction: if slip { trial / norm } else { Vector3::zeros() },
            shear0,
            reference,
            lin: du,
            fn_lin: fn_,
            trial_norm: norm,
        }
    }

    /// The out-of-balance load on the free unknowns at `q` with every
    /// contact in the state it takes there (the exact laws; `old` holds
    /// the spring origins of contacts that closed in this step).
    fn residual(
        &self,
        delta: f64,
        load: f64,
        q: &[f64],
        history: &[ContactState],
        old: &[Trial],
        start: Start,
    ) -> Residual {
        let net = self.net;
        // a pair whose gap stays zero to round-off (a touching pair moved
        // sideways, as in a lattice) carries nothing either way: it counts
        // as open, or it would flip with the round-off
        let scale = q
            .chunks(6)
            .map(|b| b[0].abs().max(b[1].abs()).max(b[2].abs()))
            .fold(delta.abs(), f64::max);
        let tol = 1e-12 * scale;
        let states: Vec<Trial> = (0..net.contacts.len())
            .map(|k| self.update(k, delta, q, &history[k], &old[k], start, tol))
            .collect();
        let mut r: Vec<f64> = net.external.iter().map(|e| load * e).collect();
        let mut mag: Vec<f64> = r.iter().map(|x| x.abs()).collect();
        let mut add = |l: &Link, f: &Vector3<f64>, m: &Vector3<f64>| {
            for (body, sign, lever) in [(l.a, -1.0, l.lever_a), (l.b, 1.0, l.lever_b)] {
                if let Motion::Free(d) = net.motion[body] {
                    let t = -(l.normal * lever).cross(f) + m * sign;
                    for c in 0..3 {
                        r[d + c] += sign * f[c];
                        r[d + 3 + c] += t[c];
                        mag[d + c] += f[c].abs();
                        mag[d + 3 + c] += t[c].abs();
                    }
                }
            }
        };
        for (k, b) in net.bonds.iter().enumerate() {
            let Some(s) = self.bond_springs(k) else {
                continue;
            };
            let (du, dth) = self.relative(&b.link, delta, q);
            add(&b.link, &(-(s.dt * du)), &(-(s.dr * dth)));
        }
        let mu = net.friction;
        for (c, t) in net.contacts.iter().zip(&states) {
            if !t.active {
                continue;
            }
            let n = c.link.normal;
            let (du, _) = self.relative(&c.link, delta, q);
            let fn_ = -c.kn * (c.link.gap + du.dot(&n));
            let f = if t.slip {
                (n + t.direction * mu) * fn_
            } else {
                let p = Matrix3::identity() - n * n.transpose();
                n * fn_ + t.shear0 - p * (du - t.reference) * c.ks
            };
            add(&c.link, &f, &Vector3::zeros());
        }
        if self.ground > 0.0 {
            let kr = self.ground * net.radius * net.radius;
            for (d, x) in q.iter().enumerate() {
                let f = -x * if d % 6 < 3 { self.ground } else { kr };
                r[d] += f;
                mag[d] += f.abs();
            }
        }
        // torques weighed by 1 / R so both parts count alike
        let inv_r2 = 1.0 / (net.radius * net.radius);
        let weighed = |v: &[f64]| -> f64 {
            v.chunks(6)
                .map(|b| {
                    b[..3].iter().map(|x| x * x).sum::<f64>()
                        + inv_r2 * b[3..].iter().map(|x| x * x).sum::<f64>()
                })
                .sum::<f64>()
                .sqrt()
        };
        Residual {
            norm: weighed(&r),
            scale: weighed(&mag).max(f64::MIN_POSITIVE),
            vector: r,
            states,
        }
    }

    /// Open (0), sticking (1) or slipping (2), per contact: what a
    /// factorisation is reused for.
    fn signature(trial: &[Trial]) -> Vec<u8> {
        trial
            .iter()
            .map(|t| u8::from(t.active) + u8::from(t.active && t.slip))
            .collect()
    }

    /// Solve at platen displacement `delta` with the external loads scaled
    /// by `load`, from the contact states `history` (the previous
    /// equilibrium; all open for the first), starting from the iterate
    /// `initial` (a predictor; zeros for none). The tangent's first
    /// linearisation has every touching pair closed. `max_iterations`
    /// bounds the Newton iteration.
    ///
    /// Newton on the out-of-balance load R(q) (the exact laws, each contact
    /// in the state its gap and trial shear give at q): dq = K^-1 R with K
    /// the tangent of the states at q, a step halved while it does not
    /// lower |R|, and a factorisation kept while the open / stick / slip
    /// pattern holds and each iteration still cuts |R| by 4 (modified
    /// Newton), until |R| is round-off.
    pub fn solve(
        &mut self,
        delta: f64,
        load: f64,
        history: &[ContactState],
        initial: &[f64],
        start: Start,
        max_iterations: usize,
    ) -> Result<Equilibrium, StaticsError> {
        let net = self.net;
        let nc = net.contacts.len();
        assert_eq!(history.len(), nc, "one history entry per contact");
        assert_eq!(initial.len(), net.dofs, "one initial value per unknown");
        let trace = std::env::var_os("SHSDEM_STATICS_TRACE").is_some();
        let from_history: Vec<Trial> = history
            .iter()
            .map(|h| Trial {
                active: false,
                slip: false,
                direction: Vector3::zeros(),
                shear0: h.shear,
                reference: h.displacement,
                lin: Vector3::zeros(),
                fn_lin: 0.0,
                trial_norm: 0.0,
            })
            .collect();
        let mut q = initial.to_vec();
        let mut res = self.residual(delta, load, &q, history, &from_history, start);
        // the states the next tangent is taken in
        let mut lin = match start {
            Start::Tangent => net
                .contacts
                .iter()
                .zip(&from_history)
                .map(|(c, t)| Trial {
                    active: c.link.gap == 0.0,
                    ..*t
                })
                .collect(),
            Start::Step => res.states.clone(),
        };
        let mut refactor = true;
        // the initial tangent's active set is found from the all-stick
        // Cholesky factor as the preconditioner of every Newton step
        // (measured: one factorisation instead of 8-16); on the load path
        // consecutive equilibria are close and a kept factor does better
        let krylov = start == Start::Tangent || self.krylov_steps;
        let mut dq = vec![0.0; net.dofs];
        let mut iterations = 0;
        loop {
            if res.norm <= 1e-10 * res.scale {
                break;
            }
            if iterations >= max_iterations {
                return Err(StaticsError::ActiveSet {
                    delta,
                    iterations,
                    residual: res.norm / res.scale,
                });
            }
            iterations += 1;
            let sig = Self::signature(&lin);
            let stale = refactor
                || self.factor_generation != self.generation
                || !matches!(&self.factor, Some((_, s)) if *s == sig);
            if stale {
                // (dq is the assembly's scratch right-hand side)
                self.assemble(delta, load, &lin, &mut dq);
            }
            dq.copy_from_slice(&res.vector);
            // a stale factor preconditions the new tangent (it differs in
            // the contacts whose state changed); refactorise only when that
            // does not converge quickly
            let iterated = stale
                && match self.factor.as_ref().filter(|_| krylov) {
                    Some((f, _)) => self
                        .matrix
                        .solve_preconditioned(f, &mut dq, KRYLOV_TOLERANCE, KRYLOV_ITERATIONS)?
                        .is_some(),
                    None => false,
                };
            if !iterated {
                if stale {
                    let symmetric = !lin.iter().any(|t| t.active && t.slip);
                    let f = self.matrix.factor(symmetric)?;
                    self.factorizations += 1;
                    self.factor = Some((f, sig));
                    self.factor_generation = self.generation;
                }
                let (f, _) = self.factor.as_ref().expect("factor set");
                f.solve_in_place(&mut dq);
                self.solves += 1;
            }
            if dq.iter().any(|v| !v.is_finite()) {
                return Err(StaticsError::Mechanism);
            }
            // the full step, halved while it does not lower |R| (a full
            // step can jump between active sets and cycle)
            let mut alpha = 1.0;
            let mut q_try: Vec<f64> = q.iter().zip(&dq).map(|(a, d)| a + d).collect();
            let mut next = self.residual(delta, load, &q_try, history, &lin, start);
            while next.norm > (1.0 - 1e-4 * alpha) * res.norm && alpha > 1.0 / 64.0 {
                alpha *= 0.5;
                for ((x, a), d) in q_try.iter_mut().zip(&q).zip(&dq) {
                    *x = a + alpha * d;
                }
                next = self.residual(delta, load, &q_try, history, &lin, start);
            }
            if trace {
                let act = next.states.iter().filter(|t| t.active).count();
                let sl = next.states.iter().filter(|t| t.active && t.slip).count();
                let changed = Self::signature(&next.states)
                    .iter()
                    .zip(Self::signature(&lin))
                    .filter(|(a, b)| *a != b)
                    .count();
                eprintln!(
                    "statics: delta {delta:.4e} it {iterations}: active {act} slip {sl} changed {changed}, \
                     alpha {alpha}, |R| {:.3e} (relative {:.3e}), factorisations {}",
                    next.norm,
                    next.norm / next.scale,
                    self.factorizations
                );
            }
            // a weak cut means the kept factorisation is stale
            refactor = next.norm > 0.25 * res.norm;
            q = q_try;
            lin.clone_from(&next.states);
            res = next;
        }
        Ok(self.evaluate(delta, q, &res.states, iterations))
    }

    /// Loads of every element for the solution.
    fn evaluate(&self, delta: f64, q: Vec<f64>, trial: &[Trial], iterations: usize) -> Equilibrium {
        let net = self.net;
        let (mut top, mut bottom) = (0.0, 0.0);
        let mut react = |l: &Link, f: &Vector3<f64>| {
            for (body, sign) in [(l.a, -1.0), (l.b, 1.0)] {
                match net.motion[body] {
                    Motion::Platen => top += sign * f.z,
                    Motion::Fixed => bottom -= sign * f.z,
                    _ => {}
                }
            }
        };
        let mut bonds = Vec::with_capacity(net.bonds.len());
        for (k, b) in net.bonds.iter().enumerate() {
            let Some(s) = self.bond_springs(k) else {
                bonds.push(BondLoad::default());
                continue;
            };
            let (du, dth) = self.relative(&b.link, delta, &q);
            let f = -(s.dt * du);
            let m = -(s.dr * dth);
            react(&b.link, &f);
            let n = b.link.normal;
            bonds.push(BondLoad {
                normal_force: f.dot(&n),
                shear: f - n * f.dot(&n),
                twist: m.dot(&n),
                bending: m - n * m.dot(&n),
            });
        }
        let mut contacts = Vec::with_capacity(net.contacts.len());
        for (k, c) in net.contacts.iter().enumerate() {
            let (du, _) = self.relative(&c.link, delta, &q);
            let mut state = ContactState {
                displacement: du,
                ..Default::default()
            };
            if let Some(s) = self.contact_springs(k, &trial[k]) {
                let t = &trial[k];
                let n = c.link.normal;
                let f = if t.slip {
                    // the slip law itself at the solution (not its tangent)
                    let fn_ = -c.kn * (c.link.gap + du.dot(&n));
                    (n + t.direction * self.net.friction) * fn_
                } else {
                    -(s.dt * du) + s.f0
                };
                react(&c.link, &f);
                state.active = true;
                state.slip = trial[k].slip;
                state.direction = trial[k].direction;
                state.normal_force = f.dot(&n);
                state.shear = f - n * f.dot(&n);
            }
            contacts.push(state);
        }
        Equilibrium {
            delta,
            q,
            contacts,
            bonds,
            reaction_top: top,
            reaction_bottom: bottom,
            iterations,
        }
    }
}
