//! The Markov chain state of the bond-state sampler and its moves. See
//! [`crate::shs::monte_carlo`] for the ensemble and the detailed-balance proof.

use super::geometry::{
    circle_point, pair_measure, perpendicular_basis, triplet_measure_sides, triplet_point,
    unit_vector,
};
use super::sumtree::SumTree;
use crate::space::{CellList, PeriodicBox};
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Relative tolerance of an exact contact: `| |r| - d | < TOL d`.
pub(crate) const CONTACT_TOL: f64 = 1e-9;
/// Failed rejection redraws of a partner pair/triplet before the exact enumeration.
const MAX_REDRAWS: usize = 64;

/// Move counters (reset by the caller whenever it likes).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Counters {
    /// Bond-state trial moves (skipped ones included).
    pub bond_attempts: u64,
    pub bond_accepted: u64,
    /// Bond-state moves skipped because the particle had more than 3 contacts.
    pub bond_skipped: u64,
    /// Proposed / accepted bond states alpha = 0..3.
    pub proposed: [u64; 4],
    pub accepted: [u64; 4],
    /// Local moves attempted (particles with 0, 1 or 2 contacts) and accepted.
    pub local_attempts: u64,
    pub local_accepted: u64,
    /// Exact-enumeration fallbacks of the partner draw.
    pub fallbacks: u64,
}

/// Which lattice the start used (recorded in the settings).
#[derive(Debug, Clone, Copy)]
pub(crate) struct InitReport {
    pub lattice: &'static str,
    pub spacing_over_d: f64,
    pub sweeps: u32,
    pub final_step_over_d: f64,
    pub final_acceptance: f64,
    /// Sweeps of diameter growth needed when the lattice was too fine (small N at high phi).
    pub growth_sweeps: u32,
}

/// Sampler state: positions, exact contacts, pair/triplet bookkeeping.
pub(crate) struct State {
    pub bx: PeriodicBox,
    pub l: f64,
    pub d: f64,
    /// Contact weight `w = d / (12 tau)` (m).
    pub w: f64,
    pub pos: Vec<Vector3<f64>>,
    /// Exact contacts of each particle.
    pub contacts: Vec<Vec<u32>>,
    near: CellList,
    far: CellList,
    /// Neighbours within 2d with the pair measure `2 pi d^2 / s`.
    nbr: Vec<Vec<(u32, f64)>>,
    /// `P_i`: sum of the pair measures of the pairs containing i.
    pair_tree: SumTree,
    /// `T_i`: sum of the triplet measures of the triplets containing i.
    trip_tree: SumTree,
    trip_count: Vec<u32>,
    n_pairs: u64,
    n_trips: u64,
    pub rng: ChaCha8Rng,
    pub counters: Counters,
    /// Local-move step (units of d).
    pub local_step: f64,
    pub init: InitReport,
    // scratch
    s_d2: Vec<f64>,
    s_rel: Vec<[f64; 3]>,
    s_trip: Vec<(u32, u32, f64)>,
    s_pairs: Vec<(u32, f64)>,
    s_partners: Vec<u32>,
    s_touched: Vec<u32>,
    acc_p: Vec<f64>,
    acc_t: Vec<f64>,
}

/// Minimum image of `b - a` for points already wrapped into `[0, l)^3`
/// (branches instead of `round`, which is a libm call on baseline x86-64).
#[inline(always)]
fn mi(l: f64, a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    let h = 0.5 * l;
    let mut d = b - a;
    for c in 0..3 {
        if d[c] > h {
            d[c] -= l;
        } else if d[c] < -h {
            d[c] += l;
        }
    }
    d
}

fn ceil_root(n: usize, k: u32) -> usize {
    let mut m = (n as f64).powf(1.0 / k as f64).ceil() as usize;
    while m.pow(k) < n {
        m += 1;
    }
    while m > 1 && (m - 1).pow(k) >= n {
        m -= 1;
    }
    m.max(1)
}

impl State {
    /// Non-overlapping start (lattice + hard-sphere Metropolis shuffle), then
    /// the bookkeeping. `Err` with a reason when no lattice fits.
    pub(crate) fn new(
        n: usize,
        l: f64,
        d: f64,
        w: f64,
        seed: u64,
        init_sweeps: u32,
        local_step: f64,
    ) -> Result<Self, String> {
        let bx = PeriodicBox::cube(l);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Lattice with the largest nearest-neighbour spacing holding n sites.
        let sc = ceil_root(n, 3);
        let bcc = ceil_root(n.div_ceil(2), 3);
        let fcc = ceil_root(n.div_ceil(4), 3);
        let options = [
            ("simple cubic", sc, l / sc as f64, vec![[0.0, 0.0, 0.0]]),
            (
                "body-centred cubic",
                bcc,
                l / bcc as f64 * 3f64.sqrt() / 2.0,
                vec![[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]],
            ),
            (
                "face-centred cubic",
                fcc,
                l / fcc as f64 / 2f64.sqrt(),
                vec![
                    [0.0, 0.0, 0.0],
                    [0.5, 0.5, 0.0],
                    [0.5, 0.0, 0.5],
                    [0.0, 0.5, 0.5],
                ],
            ),
        ];
        let (name, m, spacing, basis) = options
            .into_iter()
            .max_by(|a, b| a.2.total_cmp(&b.2))
            .expect("three options");
        let a = l / m as f64;
        let mut sites = Vec::with_capacity(m * m * m * basis.len());
        for z in 0..m {
            for y in 0..m {
                for x in 0..m {
                    for bb in &basis {
                        sites.push(Vector3::new(
                            (x as f64 + bb[0] + 0.25) * a,
                            (y as f64 + bb[1] + 0.25) * a,
                            (z as f64 + bb[2] + 0.25) * a,
                        ));
                    }
                }
            }
        }
        // n sites drawn at random (partial Fisher-Yates).
        for i in 0..n {
            let j = rng.random_range(i..sites.len());
            sites.swap(i, j);
        }
        sites.truncate(n);
        let pos: Vec<Vector3<f64>> = sites.into_iter().map(|p| bx.wrap(p)).collect();

        // cells a little wider than d: every sphere within the contact
        // tolerance of a point is in the adjacent cells; never more than
        // 4 n^(1/3) cells a side, so a dilute box (phi < pi / 384) gets at
        // most 64 n cells, not (L / d)^3 (denser boxes are not affected)
        let coarsest = l / (4.0 * (n as f64).cbrt());
        let near_side = (d * (1.0 + 4.0 * CONTACT_TOL)).max(coarsest);
        let mut near = CellList::new(&bx, near_side, [0.0; 3], [l; 3]);
        let mut far = CellList::new(&bx, (2.0 * d).max(coarsest), [0.0; 3], [l; 3]);
        near.rebuild(&pos);
        far.rebuild(&pos);
        let mut st = Self {
            bx,
            l,
            d,
            w,
            pos,
            contacts: vec![Vec::new(); n],
            near,
            far,
            nbr: vec![Vec::new(); n],
            pair_tree: SumTree::new(n),
            trip_tree: SumTree::new(n),
            trip_count: vec![0; n],
            n_pairs: 0,
            n_trips: 0,
            rng,
            counters: Counters::default(),
            local_step,
            init: InitReport {
                lattice: name,
                spacing_over_d: spacing / d,
                sweeps: init_sweeps,
                final_step_over_d: 0.0,
                final_acceptance: 0.0,
                growth_sweeps: 0,
            },
            s_d2: Vec::new(),
            s_rel: Vec::new(),
            s_trip: Vec::new(),
            s_pairs: Vec::new(),
            s_partners: Vec::new(),
            s_touched: Vec::new(),
            acc_p: vec![0.0; n],
            acc_t: vec![0.0; n],
        };
        let target = d * (1.0 + 2.0 * CONTACT_TOL);
        if spacing < target * (1.0 + 1e-6) {
            st.grow(spacing * (1.0 - 1e-9), target)?;
        }
        st.shuffle(init_sweeps);
        st.build_bookkeeping();
        Ok(st)
    }

    pub(crate) fn n(&self) -> usize {
        self.pos.len()
    }

    /// Hard-sphere Metropolis shuffle of the lattice start (no contacts are
    /// made: moves that come within the contact tolerance are refused). The
    /// step is adapted between sweeps; this only prepares the start.
    fn shuffle(&mut self, sweeps: u32) {
        let n = self.n();
        let mut step = 0.5 * self.d;
        let mut acc_frac = 0.0;
        for _ in 0..sweeps {
            let mut acc = 0usize;
            for k in 0..n {
                let dx = Vector3::new(
                    self.rng.random::<f64>() - 0.5,
                    self.rng.random::<f64>() - 0.5,
                    self.rng.random::<f64>() - 0.5,
                ) * (2.0 * step);
                let x = self.bx.wrap(self.pos[k] + dx);
                if self.clear(k, &x, &[]) {
                    self.pos[k] = x;
                    self.near.move_particle(k, &x);
                    self.far.move_particle(k, &x);
                    acc += 1;
                }
            }
            acc_frac = acc as f64 / n as f64;
            if acc_frac < 0.3 {
                step *= 0.7;
            } else if acc_frac > 0.5 {
                step = (step * 1.3).min(self.d);
            }
            step = step.max(1e-4 * self.d);
        }
        self.init.final_step_over_d = step / self.d;
        self.init.final_acceptance = acc_frac;
    }

    /// Diameter growth from `dc` (no overlap at `dc`) to `target` by hard-sphere
    /// shuffling at the current diameter, raising it to the smallest pair distance
    /// after every sweep (only for lattices too fine for `d`: small N, high phi).
    fn grow(&mut self, mut dc: f64, target: f64) -> Result<(), String> {
        let n = self.n();
        let mut sweeps = 0u32;
        while dc < target {
            let step = 0.2 * dc;
            for k in 0..n {
                let dx = Vector3::new(
                    self.rng.random::<f64>() - 0.5,
                    self.rng.random::<f64>() - 0.5,
                    self.rng.random::<f64>() - 0.5,
                ) * (2.0 * step);
                let x = self.bx.wrap(self.pos[k] + dx);
                if self.hs_clear(k, &x, dc) {
                    self.pos[k] = x;
                    self.near.move_particle(k, &x);
                    self.far.move_particle(k, &x);
                }
            }
            dc = self.min_distance().min(target);
            sweeps += 1;
            if sweeps > 100_000 {
                return Err(format!(
                    "could not grow the start to d = {:.6e} m (reached {dc:.6e} m)",
                    self.d
                ));
            }
        }
        self.init.growth_sweeps = sweeps;
        Ok(())
    }

    /// Hard-sphere test at diameter `dc` (no contact within the tolerance).
    fn hs_clear(&self, k: usize, x: &Vector3<f64>, dc: f64) -> bool {
        let hi = dc * (1.0 + CONTACT_TOL);
        let hi2 = hi * hi;
        let mut ok = true;
        let pos = &self.pos;
        let l = self.l;
        self.near.for_each_near(x, |j| {
            if ok && j != k && mi(l, x, &pos[j]).norm_squared() < hi2 {
                ok = false;
            }
        });
        ok
    }

    /// Smallest centre distance among pairs in neighbouring cells (infinite if none).
    fn min_distance(&self) -> f64 {
        let mut m2 = f64::INFINITY;
        let l = self.l;
        for (i, xi) in self.pos.iter().enumerate() {
            self.near.for_each_near(xi, |j| {
                if j > i {
                    m2 = m2.min(mi(l, xi, &self.pos[j]).norm_squared());
                }
            });
        }
        m2.sqrt()
    }

    /// True when `x` (for particle k) overlaps nothing and touches exactly
    /// `partners` (within the contact tolerance) and nothing else.
    #[inline]
    fn clear(&self, k: usize, x: &Vector3<f64>, partners: &[u32]) -> bool {
        let lo = self.d * (1.0 - CONTACT_TOL);
        let hi = self.d * (1.0 + CONTACT_TOL);
        let (lo2, hi2) = (lo * lo, hi * hi);
        let mut ok = true;
        let pos = &self.pos;
        let l = self.l;
        self.near.for_each_near(x, |j| {
            if !ok || j == k {
                return;
            }
            let r2 = mi(l, x, &pos[j]).norm_squared();
            if r2 < hi2 && !(r2 > lo2 && partners.contains(&(j as u32))) {
                ok = false;
            }
        });
        ok
    }

    /// Triplets `{i, j, l}` containing i whose three d-spheres meet, with their measure.
    ///
    /// The measure is a symmetric function of the three squared distances,
    /// each computed directly between its two members, so a triplet gets
    /// bit-identical measures from every member: what is added to `T_j` is
    /// exactly what is later removed. This matters for nearly degenerate
    /// triplets, whose measure `~ 1/h` is large and sensitive to round-off.
    fn collect_triplets(&mut self, i: usize) {
        let mut out = std::mem::take(&mut self.s_trip);
        out.clear();
        self.scan_triplets(i, |j, l, m| {
            out.push((j, l, m));
            false
        });
        self.s_trip = out;
    }

    /// Enumerate the triplets of i (see [`State::collect_triplets`]) until `f` returns true.
    #[inline]
    fn scan_triplets(&mut self, i: usize, mut f: impl FnMut(u32, u32, f64) -> bool) {
        let d = self.d;
        let four_d2 = 4.0 * d * d;
        // prefilter on i-relative vectors (local, vectorisable), with a margin;
        // the exact side is then computed directly between j and l
        let pre = four_d2 * (1.0 + 1e-9);
        self.s_d2.clear();
        self.s_rel.clear();
        let xi = self.pos[i];
        for &(j, _) in &self.nbr[i] {
            let v = mi(self.l, &xi, &self.pos[j as usize]);
            self.s_d2.push(v.norm_squared());
            self.s_rel.push([v.x, v.y, v.z]);
        }
        let nb = &self.nbr[i];
        let rel = &self.s_rel;
        for a in 0..nb.len() {
            let ra = rel[a];
            let mut xj = None;
            for b in (a + 1)..nb.len() {
                let rb = rel[b];
                let (dx, dy, dz) = (rb[0] - ra[0], rb[1] - ra[1], rb[2] - ra[2]);
                if dx * dx + dy * dy + dz * dz >= pre {
                    continue;
                }
                let xj = *xj.get_or_insert(self.pos[nb[a].0 as usize]);
                let l = nb[b].0 as usize;
                let r = mi(self.l, &xj, &self.pos[l]).norm_squared();
                if r >= four_d2 {
                    continue;
                }
                if let Some(m) = triplet_measure_sides(self.s_d2[a], self.s_d2[b], r, d)
                    && f(nb[a].0, l as u32, m)
                {
                    return;
                }
            }
        }
    }

    /// Recompute the pair and triplet sums from scratch (removes round-off drift).
    pub(crate) fn build_bookkeeping(&mut self) {
        let n = self.n();
        let d = self.d;
        for l in &mut self.nbr {
            l.clear();
        }
        for i in 0..n {
            let xi = self.pos[i];
            let pos = &self.pos;
            let l = self.l;
            let buf = &mut self.s_pairs;
            buf.clear();
            self.far.for_each_near(&xi, |j| {
                if j > i {
                    let s = mi(l, &xi, &pos[j]).norm();
                    if s < 2.0 * d {
                        buf.push((j as u32, pair_measure(d, s)));
                    }
                }
            });
            for &(j, m) in &self.s_pairs {
                self.nbr[i].push((j, m));
                self.nbr[j as usize].push((i as u32, m));
            }
        }
        self.refresh_sums();
    }

    /// Recompute `P_i`, `T_i` and the totals from the (exact) neighbour lists.
    pub(crate) fn refresh_sums(&mut self) {
        let n = self.n();
        self.n_pairs = self.nbr.iter().map(|l| l.len() as u64).sum::<u64>() / 2;
        let pv: Vec<f64> = self
            .nbr
            .iter()
            .map(|l| l.iter().map(|e| e.1).sum())
            .collect();
        self.pair_tree.rebuild_from(pv.into_iter());
        let mut tv = vec![0.0; n];
        self.trip_count.iter_mut().for_each(|c| *c = 0);
        let mut total = 0u64;
        for i in 0..n {
            self.collect_triplets(i);
            for &(j, l, m) in &self.s_trip {
                let (j, l) = (j as usize, l as usize);
                if j > i && l > i {
                    tv[i] += m;
                    tv[j] += m;
                    tv[l] += m;
                    self.trip_count[i] += 1;
                    self.trip_count[j] += 1;
                    self.trip_count[l] += 1;
                    total += 1;
                }
            }
        }
        self.n_trips = total;
        self.trip_tree.rebuild_from(tv.into_iter());
    }

    /// Rebuild the prefix sums only (cheap, once per pass).
    pub(crate) fn rebuild_trees(&mut self) {
        self.pair_tree.rebuild();
        self.trip_tree.rebuild();
    }

    /// Move k to `x` with exactly the contacts `partners`; update everything touching k.
    fn relocate(&mut self, k: usize, x: Vector3<f64>, partners: &[u32]) {
        let d = self.d;
        // Changes of P_j and T_j are accumulated per particle (all of them
        // neighbours of k, old or new) and applied to the trees once each.
        // 1. old triplets of k
        self.collect_triplets(k);
        for &(j, l, m) in &self.s_trip {
            for q in [j as usize, l as usize] {
                self.trip_count[q] -= 1;
                self.acc_t[q] -= m;
            }
        }
        self.n_trips -= self.s_trip.len() as u64;
        self.trip_count[k] = 0;
        self.trip_tree.set(k, 0.0);
        // 2. old pairs of k
        let mut old = std::mem::take(&mut self.nbr[k]);
        self.s_touched.clear();
        for &(j, m) in &old {
            self.s_touched.push(j);
            let lj = &mut self.nbr[j as usize];
            if let Some(p) = lj.iter().position(|e| e.0 as usize == k) {
                lj.swap_remove(p);
            }
            self.acc_p[j as usize] -= m;
        }
        self.n_pairs -= old.len() as u64;
        self.pair_tree.set(k, 0.0);
        // 3. contacts
        let oldc = std::mem::take(&mut self.contacts[k]);
        for &j in &oldc {
            let cj = &mut self.contacts[j as usize];
            if let Some(p) = cj.iter().position(|&e| e as usize == k) {
                cj.swap_remove(p);
            }
        }
        let mut newc = oldc;
        newc.clear();
        newc.extend_from_slice(partners);
        for &j in partners {
            self.contacts[j as usize].push(k as u32);
        }
        self.contacts[k] = newc;
        // 4. move
        let x = self.bx.wrap(x);
        self.pos[k] = x;
        self.near.move_particle(k, &x);
        self.far.move_particle(k, &x);
        // 5. new pairs
        let mut mine = std::mem::take(&mut self.s_pairs);
        mine.clear();
        {
            let pos = &self.pos;
            let l = self.l;
            self.far.for_each_near(&x, |j| {
                if j != k {
                    let s = mi(l, &x, &pos[j]).norm();
                    if s < 2.0 * d {
                        mine.push((j as u32, pair_measure(d, s)));
                    }
                }
            });
        }
        let mut pk = 0.0;
        for &(j, m) in &mine {
            self.s_touched.push(j);
            self.nbr[j as usize].push((k as u32, m));
            self.acc_p[j as usize] += m;
            pk += m;
        }
        self.n_pairs += mine.len() as u64;
        // the old list's allocation becomes the scratch buffer
        old.clear();
        self.s_pairs = old;
        self.nbr[k] = mine;
        self.pair_tree.set(k, pk);
        // 6. new triplets
        self.collect_triplets(k);
        let mut tk = 0.0;
        for &(j, l, m) in &self.s_trip {
            for q in [j as usize, l as usize] {
                self.trip_count[q] += 1;
                self.acc_t[q] += m;
            }
            tk += m;
        }
        self.n_trips += self.s_trip.len() as u64;
        self.trip_count[k] = self.s_trip.len() as u32;
        self.trip_tree.set(k, tk);
        // 7. apply the accumulated changes to the old and new neighbours
        let touched = std::mem::take(&mut self.s_touched);
        for &j in &touched {
            self.apply_acc(j as usize);
        }
        self.s_touched = touched;
    }

    #[inline]
    fn apply_acc(&mut self, j: usize) {
        let dp = std::mem::take(&mut self.acc_p[j]);
        if self.nbr[j].is_empty() {
            self.pair_tree.set(j, 0.0);
        } else if dp != 0.0 {
            self.pair_tree.add(j, dp);
        }
        let dt = std::mem::take(&mut self.acc_t[j]);
        if self.trip_count[j] == 0 {
            self.trip_tree.set(j, 0.0);
        } else if dt != 0.0 {
            self.trip_tree.add(j, dt);
        }
    }

    /// Draw an index `i != k` with probability proportional to the tree weights.
    #[inline]
    fn draw_owner(rng: &mut ChaCha8Rng, tree: &SumTree, k: usize) -> Option<usize> {
        let t = tree.total();
        if t <= 0.0 {
            return None;
        }
        let i = tree.find(rng.random::<f64>() * t);
        (i != k && tree.value(i) > 0.0).then_some(i)
    }

    /// A pair `{i, j}` not containing k with probability proportional to its measure.
    fn draw_pair(&mut self, k: usize) -> (usize, usize) {
        for _ in 0..MAX_REDRAWS {
            let Some(i) = Self::draw_owner(&mut self.rng, &self.pair_tree, k) else {
                continue;
            };
            let nb = &self.nbr[i];
            let tot: f64 = nb.iter().map(|e| e.1).sum();
            let mut u = self.rng.random::<f64>() * tot;
            let mut pick = nb.len() - 1;
            for (q, e) in nb.iter().enumerate() {
                if u < e.1 {
                    pick = q;
                    break;
                }
                u -= e.1;
            }
            let j = nb[pick].0 as usize;
            if j != k {
                return (i, j);
            }
        }
        // exact enumeration (rare: only when most of the pair measure touches k)
        self.counters.fallbacks += 1;
        let mut tot = 0.0;
        for (i, nb) in self.nbr.iter().enumerate() {
            if i == k {
                continue;
            }
            for &(j, m) in nb {
                if j as usize > i && j as usize != k {
                    tot += m;
                }
            }
        }
        let mut u = self.rng.random::<f64>() * tot;
        let mut last = (0, 0);
        for (i, nb) in self.nbr.iter().enumerate() {
            if i == k {
                continue;
            }
            for &(j, m) in nb {
                if j as usize > i && j as usize != k {
                    last = (i, j as usize);
                    if u < m {
                        return last;
                    }
                    u -= m;
                }
            }
        }
        last
    }

    /// A triplet not containing k with probability proportional to its measure.
    ///
    /// The owner i is drawn with probability `T_i / sum T` (tree values) and
    /// one of its triplets by an early-stopping scan with `u` uniform in
    /// `[0, T_i (1 + 1e-6))`, the overshoot (`u` beyond the fresh sum) being
    /// rejected and redrawn. The tree value cancels, so a triplet is drawn with
    /// probability proportional to its measure whatever round-off the stored
    /// `T_i` carries (as long as it is below a relative 1e-6, far above the
    /// drift), up to the round-off of the tree's prefix sums.
    fn draw_triplet(&mut self, k: usize) -> (usize, usize, usize) {
        for _ in 0..MAX_REDRAWS {
            let Some(i) = Self::draw_owner(&mut self.rng, &self.trip_tree, k) else {
                continue;
            };
            let mut u = self.rng.random::<f64>() * self.trip_tree.value(i) * (1.0 + 1e-6);
            let mut pick = None;
            self.scan_triplets(i, |j, l, m| {
                if u < m {
                    pick = Some((j as usize, l as usize));
                    true
                } else {
                    u -= m;
                    false
                }
            });
            if let Some((j, l)) = pick
                && j != k
                && l != k
            {
                return (i, j, l);
            }
        }
        self.counters.fallbacks += 1;
        // exact enumeration: total measure, then the draw over the same order
        let mut tot = 0.0;
        self.visit_triplets_without(k, |_, m| {
            tot += m;
            false
        });
        let mut u = self.rng.random::<f64>() * tot;
        let mut last = (0, 0, 0);
        let picked = self.visit_triplets_without(k, |t, m| {
            last = t;
            if u < m {
                true
            } else {
                u -= m;
                false
            }
        });
        picked.unwrap_or(last)
    }

    /// Visit every triplet not involving `k` once (from its smallest member),
    /// in a fixed order, until `f(triplet, measure)` returns true; returns
    /// that triplet.
    fn visit_triplets_without(
        &mut self,
        k: usize,
        mut f: impl FnMut((usize, usize, usize), f64) -> bool,
    ) -> Option<(usize, usize, usize)> {
        for i in 0..self.n() {
            if i == k {
                continue;
            }
            self.collect_triplets(i);
            for &(j, l, m) in &self.s_trip {
                let (j, l) = (j as usize, l as usize);
                if j > i && l > i && j != k && l != k && f((i, j, l), m) {
                    return Some((i, j, l));
                }
            }
        }
        None
    }

    /// Effective volumes `V_alpha(k)`, alpha = 0..3 (m^3).
    pub(crate) fn effective_volumes(&self, k: usize) -> [f64; 4] {
        let n = self.n();
        let d = self.d;
        let w = self.w;
        let v0 = self.l * self.l * self.l;
        let v1 = w * (n - 1) as f64 * 4.0 * PI * d * d;
        let v2 = if self.n_pairs > self.nbr[k].len() as u64 {
            w * w * (0.5 * self.pair_tree.total() - self.pair_tree.value(k)).max(0.0)
        } else {
            0.0
        };
        let v3 = if self.n_trips > self.trip_count[k] as u64 {
            w * w * w * (self.trip_tree.total() / 3.0 - self.trip_tree.value(k)).max(0.0)
        } else {
            0.0
        };
        [v0, v1, v2, v3]
    }

    /// One bond-state (heat-bath) trial move of particle k. Returns whether it was accepted.
    pub(crate) fn bond_move(&mut self, k: usize) -> bool {
        self.counters.bond_attempts += 1;
        if self.contacts[k].len() > 3 {
            self.counters.bond_skipped += 1;
            return false;
        }
        let v = self.effective_volumes(k);
        let vt = v[0] + v[1] + v[2] + v[3];
        let mut u = self.rng.random::<f64>() * vt;
        let mut alpha = 3;
        for (a, &va) in v.iter().enumerate() {
            if u < va {
                alpha = a;
                break;
            }
            u -= va;
        }
        // guard against round-off landing on an empty state
        while v[alpha] <= 0.0 {
            alpha -= 1;
        }
        self.counters.proposed[alpha] += 1;
        let d = self.d;
        let mut partners = std::mem::take(&mut self.s_partners);
        partners.clear();
        let x = match alpha {
            0 => {
                Vector3::new(
                    self.rng.random::<f64>(),
                    self.rng.random::<f64>(),
                    self.rng.random::<f64>(),
                ) * self.l
            }
            1 => {
                let mut j = self.rng.random_range(0..self.n() - 1);
                if j >= k {
                    j += 1;
                }
                partners.push(j as u32);
                let e = unit_vector(self.rng.random::<f64>(), self.rng.random::<f64>());
                self.pos[j] + e * d
            }
            2 => {
                let (i, j) = self.draw_pair(k);
                partners.extend([i as u32, j as u32]);
                let a = mi(self.l, &self.pos[i], &self.pos[j]);
                let psi = 2.0 * PI * self.rng.random::<f64>();
                self.pos[i] + circle_point(&a, d, psi)
            }
            _ => {
                let (i, j, l) = self.draw_triplet(k);
                partners.extend([i as u32, j as u32, l as u32]);
                let a = mi(self.l, &self.pos[i], &self.pos[j]);
                let b = mi(self.l, &self.pos[i], &self.pos[l]);
                let up = self.rng.random::<f64>() < 0.5;
                match triplet_point(&a, &b, d, up) {
                    Some(p) => self.pos[i] + p,
                    None => {
                        // cannot happen for a triplet from the lists; refuse safely
                        self.s_partners = partners;
                        return false;
                    }
                }
            }
        };
        let x = self.bx.wrap(x);
        let ok = self.clear(k, &x, &partners);
        if ok {
            self.relocate(k, x, &partners);
            self.counters.bond_accepted += 1;
            self.counters.accepted[alpha] += 1;
        }
        self.s_partners = partners;
        ok
    }

    /// One local move of particle k, keeping its contact set: free particles
    /// translate, single-contact ones roll on the partner's sphere,
    /// double-contact ones slide along the contact circle. Returns
    /// `None` when k has 3 or more contacts (no local move exists).
    pub(crate) fn local_move(&mut self, k: usize) -> Option<bool> {
        let nc = self.contacts[k].len();
        if nc > 2 {
            return None;
        }
        let d = self.d;
        let delta = self.local_step;
        let mut partners = std::mem::take(&mut self.s_partners);
        partners.clear();
        partners.extend_from_slice(&self.contacts[k]);
        let x = match nc {
            0 => {
                self.pos[k]
                    + Vector3::new(
                        self.rng.random::<f64>() - 0.5,
                        self.rng.random::<f64>() - 0.5,
                        self.rng.random::<f64>() - 0.5,
                    ) * (2.0 * delta * d)
            }
            1 => {
                let j = partners[0] as usize;
                let n0 = mi(self.l, &self.pos[j], &self.pos[k]) / d;
                // isotropic perturbation (uniform in the unit ball): the
                // density of the new direction depends only on its angle to n0
                let g = loop {
                    let g = Vector3::new(
                        2.0 * self.rng.random::<f64>() - 1.0,
                        2.0 * self.rng.random::<f64>() - 1.0,
                        2.0 * self.rng.random::<f64>() - 1.0,
                    );
                    if g.norm_squared() <= 1.0 {
                        break g;
                    }
                };
                let n1 = (n0 + g * delta.min(0.5)).normalize();
                self.pos[j] + n1 * d
            }
            _ => {
                let (i, j) = (partners[0] as usize, partners[1] as usize);
                let a = mi(self.l, &self.pos[i], &self.pos[j]);
                let s = a.norm();
                let e = a / s;
                let rho = (d * d - 0.25 * s * s).max(0.0).sqrt();
                let c = self.bx.wrap(self.pos[i] + a * 0.5);
                let v = mi(self.l, &c, &self.pos[k]);
                let vp = v - e * v.dot(&e);
                let dpsi = (delta * d / rho.max(1e-300)).min(PI);
                let psi = dpsi * (2.0 * self.rng.random::<f64>() - 1.0);
                let r = vp * psi.cos() + e.cross(&vp) * psi.sin();
                let nr = r.norm();
                let r = if nr > 0.0 {
                    r * (rho / nr)
                } else {
                    perpendicular_basis(&e).0 * rho
                };
                c + r
            }
        };
        self.counters.local_attempts += 1;
        let x = self.bx.wrap(x);
        let ok = self.clear(k, &x, &partners);
        if ok {
            self.relocate(k, x, &partners);
            self.counters.local_accepted += 1;
        }
        self.s_partners = partners;
        Some(ok)
    }

    /// Contacts `i < j`, sorted.
    pub(crate) fn contact_list(&self) -> Vec<[usize; 2]> {
        let mut out = Vec::new();
        for (i, c) in self.contacts.iter().enumerate() {
            for &j in c {
                if (j as usize) > i {
                    out.push([i, j as usize]);
                }
            }
        }
        out.sort_unstable();
        out
    }

    /// `z_c = 2 * contacts / N`.
    pub(crate) fn z_c(&self) -> f64 {
        self.contacts.iter().map(|c| c.len()).sum::<usize>() as f64 / self.n() as f64
    }

    /// Fractions of particles with 0, 1, 2, 3 and >= 4 contacts.
    pub(crate) fn bond_state_fractions(&self) -> [f64; 5] {
        let mut h = [0usize; 5];
        for c in &self.contacts {
            h[c.len().min(4)] += 1;
        }
        let n = self.n() as f64;
        h.map(|x| x as f64 / n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(n: usize, phi: f64, tau: f64, seed: u64, step: f64) -> State {
        let l = 1.0;
        let d = (6.0 * phi / (PI * n as f64)).cbrt();
        State::new(n, l, d, d / (12.0 * tau), seed, 20, step).expect("start")
    }

    /// The incrementally updated neighbour lists, sums and counts equal a
    /// fresh computation after many accepted moves of both kinds.
    #[test]
    fn incremental_bookkeeping_matches_fresh() {
        let mut st = state(400, 0.3, 0.13, 5, 0.3);
        for _ in 0..40 {
            for k in 0..st.n() {
                st.bond_move(k);
                st.local_move(k);
            }
        }
        assert!(st.counters.bond_accepted > 500 && st.counters.local_accepted > 500);
        let n = st.n();
        let p: Vec<f64> = (0..n).map(|i| st.pair_tree.value(i)).collect();
        let t: Vec<f64> = (0..n).map(|i| st.trip_tree.value(i)).collect();
        let (pt, tt) = (st.pair_tree.total(), st.trip_tree.total());
        let counts = st.trip_count.clone();
        let (np, nt) = (st.n_pairs, st.n_trips);
        let mut nb: Vec<Vec<u32>> = st
            .nbr
            .iter()
            .map(|l| l.iter().map(|e| e.0).collect())
            .collect();
        nb.iter_mut().for_each(|l| l.sort_unstable());
        st.build_bookkeeping();
        let mut nb2: Vec<Vec<u32>> = st
            .nbr
            .iter()
            .map(|l| l.iter().map(|e| e.0).collect())
            .collect();
        nb2.iter_mut().for_each(|l| l.sort_unstable());
        assert_eq!(nb, nb2);
        assert_eq!((np, nt), (st.n_pairs, st.n_trips));
        assert_eq!(counts, st.trip_count);
        assert!(nt > 1000, "few triplets: {nt}");
        for i in 0..n {
            assert!((p[i] - st.pair_tree.value(i)).abs() <= 1e-9 * p[i].max(1.0));
            assert!((t[i] - st.trip_tree.value(i)).abs() <= 1e-9 * t[i].max(1.0));
        }
        assert!((pt - st.pair_tree.total()).abs() < 1e-9 * pt);
        assert!((tt - st.trip_tree.total()).abs() < 1e-9 * tt);
        // contacts: symmetric and exactly the pairs at distance d
        for i in 0..n {
            for j in (i + 1)..n {
                let r = mi(st.l, &st.pos[i], &st.pos[j]).norm();
                let touching = (r - st.d).abs() < CONTACT_TOL * st.d;
                assert_eq!(
                    touching,
                    st.contacts[i].contains(&(j as u32)),
                    "{i} {j} {r}"
                );
                assert_eq!(touching, st.contacts[j].contains(&(i as u32)));
                assert!(r >= st.d * (1.0 - CONTACT_TOL));
            }
        }
    }

    /// Rolling on a partner's sphere (one contact) samples the uniform
    /// measure on the part of the sphere not excluded: for the chain
    /// 0-1-2 with centre 1, cos(angle 0-1-2) is uniform on [-1, 1/2].
    #[test]
    fn rolling_is_uniform_on_the_free_sphere() {
        let mut st = state(3, 0.005, 1.0, 3, 0.4);
        let d = st.d;
        let c = Vector3::new(0.5, 0.5, 0.5);
        let p0 = c + Vector3::new(d, 0.0, 0.0);
        let p2 = c + Vector3::new(0.0, d, 0.0);
        st.relocate(1, c, &[]);
        st.relocate(0, p0, &[1]);
        st.relocate(2, p2, &[1]);
        assert_eq!(st.contacts[1].len(), 2);
        let (mut sum, mut pos_frac, m) = (0.0, 0.0, 200_000);
        for _ in 0..m {
            st.local_move(2);
            let a = mi(st.l, &st.pos[1], &st.pos[0]) / d;
            let b = mi(st.l, &st.pos[1], &st.pos[2]) / d;
            let cs = a.dot(&b);
            sum += cs;
            pos_frac += f64::from(cs > 0.0);
        }
        let (mean, frac) = (sum / m as f64, pos_frac / m as f64);
        // exact: mean -1/4, P(cos > 0) = 1/3; correlated chain, generous bounds
        assert!((mean + 0.25).abs() < 0.02, "mean cos {mean}");
        assert!((frac - 1.0 / 3.0).abs() < 0.02, "P(cos > 0) {frac}");
        assert!(st.counters.local_accepted > m as u64 / 3);
    }

    /// Sliding along the contact circle is uniform on the free arc: sphere 3
    /// on the circle of 0-1 with sphere 2 blocking part of it.
    #[test]
    fn circle_slide_is_uniform_on_the_free_arc() {
        let mut st = state(4, 0.005, 1.0, 4, 0.5);
        let d = st.d;
        let c = Vector3::new(0.5, 0.5, 0.5);
        let s = 1.2 * d;
        let rho = (d * d - s * s / 4.0).sqrt();
        st.relocate(0, c, &[]);
        st.relocate(1, c + Vector3::new(s, 0.0, 0.0), &[0]);
        // blocker far enough from 0 and 1, close to the circle at angle 0 (the +y side)
        st.relocate(2, c + Vector3::new(0.5 * s, rho + 0.9 * d, 0.0), &[]);
        st.relocate(3, c + Vector3::new(0.5 * s, 0.0, -rho), &[0, 1]);
        assert_eq!(st.contacts[3].len(), 2);
        assert_eq!(st.contacts[2].len(), 0);
        // free arc: angle psi (from +y towards +z) with |x3 - x2| >= d
        let free = |psi: f64| {
            let x3 = Vector3::new(0.5 * s, rho * psi.cos(), rho * psi.sin());
            (x3 - Vector3::new(0.5 * s, rho + 0.9 * d, 0.0)).norm() >= d
        };
        let bins = 8;
        let mut exact = vec![0.0; bins];
        let fine = 80_000;
        for q in 0..fine {
            let psi = -PI + 2.0 * PI * (q as f64 + 0.5) / fine as f64;
            if free(psi) {
                exact[((psi + PI) / (2.0 * PI) * bins as f64) as usize] += 1.0;
            }
        }
        let tot: f64 = exact.iter().sum();
        exact.iter_mut().for_each(|x| *x /= tot);
        let mut hist = vec![0.0; bins];
        let m = 400_000;
        for _ in 0..m {
            st.local_move(3);
            let v = mi(st.l, &(c + Vector3::new(0.5 * s, 0.0, 0.0)), &st.pos[3]);
            let psi = v.z.atan2(v.y);
            hist[(((psi + PI) / (2.0 * PI) * bins as f64) as usize).min(bins - 1)] +=
                1.0 / m as f64;
        }
        for b in 0..bins {
            assert!(
                (hist[b] - exact[b]).abs() < 0.015,
                "bin {b}: {} vs {}",
                hist[b],
                exact[b]
            );
        }
        assert!(
            exact.iter().any(|&x| x < 0.08),
            "the blocker blocks nothing"
        );
    }
}
