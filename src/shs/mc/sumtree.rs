//! A Fenwick (binary indexed) tree of non-negative weights: O(log N) update,
//! O(log N) draw of an index with probability proportional to its weight.

/// Weights `vals[i] >= 0` with prefix sums for sampling.
#[derive(Debug, Clone)]
pub(crate) struct SumTree {
    vals: Vec<f64>,
    fen: Vec<f64>,
    top: usize,
    total: f64,
}

impl SumTree {
    pub(crate) fn new(n: usize) -> Self {
        let mut top = 1;
        while top * 2 <= n {
            top *= 2;
        }
        Self {
            vals: vec![0.0; n],
            fen: vec![0.0; n + 1],
            top,
            total: 0.0,
        }
    }

    /// Weight of `i`.
    #[inline]
    pub(crate) fn value(&self, i: usize) -> f64 {
        self.vals[i]
    }

    /// Sum of all weights.
    #[inline]
    pub(crate) fn total(&self) -> f64 {
        self.total
    }

    /// Add `dv` to the weight of `i`.
    #[inline]
    pub(crate) fn add(&mut self, i: usize, dv: f64) {
        self.vals[i] += dv;
        self.total += dv;
        let n = self.vals.len();
        let mut p = i + 1;
        while p <= n {
            self.fen[p] += dv;
            p += p & p.wrapping_neg();
        }
    }

    /// Set the weight of `i` to `v`.
    #[inline]
    pub(crate) fn set(&mut self, i: usize, v: f64) {
        let dv = v - self.vals[i];
        if dv != 0.0 {
            self.add(i, dv);
        }
        // store exactly what was asked (add() accumulates round-off)
        self.vals[i] = v;
    }

    /// Replace every weight and rebuild the prefix sums from scratch (O(N)),
    /// which also removes the round-off accumulated by [`SumTree::add`].
    pub(crate) fn rebuild_from(&mut self, vals: impl Iterator<Item = f64>) {
        for (slot, v) in self.vals.iter_mut().zip(vals) {
            *slot = v;
        }
        self.rebuild();
    }

    /// Rebuild the prefix sums from the stored weights.
    pub(crate) fn rebuild(&mut self) {
        let n = self.vals.len();
        self.fen.iter_mut().for_each(|f| *f = 0.0);
        for i in 1..=n {
            self.fen[i] += self.vals[i - 1];
            let p = i + (i & i.wrapping_neg());
            if p <= n {
                let v = self.fen[i];
                self.fen[p] += v;
            }
        }
        self.total = self.vals.iter().sum();
    }

    /// The index `i` with `prefix(i) <= u < prefix(i + 1)`, `u` in `[0, total)`.
    #[inline]
    pub(crate) fn find(&self, mut u: f64) -> usize {
        let n = self.vals.len();
        let mut pos = 0;
        let mut step = self.top;
        while step > 0 {
            let nxt = pos + step;
            if nxt <= n && self.fen[nxt] <= u {
                pos = nxt;
                u -= self.fen[nxt];
            }
            step >>= 1;
        }
        pos.min(n - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn find_matches_prefix_sums() {
        let vals = [0.5, 0.0, 2.0, 1.0, 0.0, 3.5, 1.0];
        let mut t = SumTree::new(vals.len());
        t.rebuild_from(vals.iter().copied());
        assert!((t.total() - 8.0).abs() < 1e-12);
        let mut acc = 0.0;
        for (i, &v) in vals.iter().enumerate() {
            if v > 0.0 {
                assert_eq!(t.find(acc + 0.25 * v), i);
                assert_eq!(t.find(acc + 0.99 * v), i);
            }
            acc += v;
        }
        t.add(1, 1.0);
        t.set(5, 0.0);
        assert!((t.total() - 5.5).abs() < 1e-12);
        assert_eq!(t.find(0.7), 1);
        assert_eq!(t.find(4.6), 6);
    }
}
