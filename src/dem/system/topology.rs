//! Who interacts with whom: the contact neighbour list rebuild (contact
//! states carried over by pair), the compaction of broken bonds behind the
//! intact ones, and the map from each bond to its listed contact pair with
//! the split points of the pair pass per particle chunk.

use super::chunks::{CHUNK, NO_PAIR};
use super::{Slot, System};
use crate::dem::laws::{BondLaw, ContactLaw, PairForce};

impl<C: ContactLaw, B: BondLaw> System<C, B> {
    /// Wall slots per particle (at least 1, so per-particle chunks exist
    /// without walls).
    pub(super) fn wall_stride(&self) -> usize {
        self.walls.len().max(1)
    }

    pub(super) fn rebuild_contacts(&mut self) {
        self.scratch.old_pairs.clear();
        self.scratch
            .old_pairs
            .extend_from_slice(self.neighbors.pairs());
        std::mem::swap(&mut self.scratch.old_states, &mut self.contact_states);
        self.neighbors
            .rebuild(&self.bx, &self.state.position, &self.state.radius);
        self.contact_states.clear();
        let mut k = 0;
        for &p in self.neighbors.pairs() {
            while k < self.scratch.old_pairs.len() && self.scratch.old_pairs[k] < p {
                k += 1;
            }
            if k < self.scratch.old_pairs.len() && self.scratch.old_pairs[k] == p {
                self.contact_states.push(self.scratch.old_states[k].clone());
            } else {
                self.contact_states.push(C::State::default());
            }
        }
        let np = self.neighbors.pairs().len();
        self.scratch.contact_out.clear();
        self.scratch.contact_out.resize(np, Slot::default());
        // a carried active state is live (it is evaluated next step)
        self.contact_live.clear();
        self.contact_live.resize(np, true);
        self.scratch.contact_csr.build(
            self.state.len(),
            CHUNK,
            self.neighbors.pairs().iter().copied(),
        );
        self.map_bonded_pairs();
        // a failure moves a pair to `free_pairs`: room for all, no allocation
        let free = self.scratch.free_pairs.len();
        self.scratch.free_pairs.reserve(np - free);
    }

    /// Move the broken bonds of each particle chunk behind its intact ones
    /// (stable: the intact bonds stay sorted by (i, j)), with their outputs
    /// and ids, and rebuild the cross-chunk index. Serial, after failures
    /// only; no allocation (room reserved when built).
    pub(super) fn compact_bonds(&mut self) {
        let chunks = self.state.len().div_ceil(CHUNK);
        let (bs, fs, is) = (
            &mut self.scratch.bond_scratch,
            &mut self.scratch.force_scratch,
            &mut self.scratch.id_scratch,
        );
        bs.clear();
        fs.clear();
        is.clear();
        for c in 0..chunks {
            let range = self.scratch.bond_cut[c] as usize..self.scratch.bond_cut[c + 1] as usize;
            for intact in [true, false] {
                for k in range.clone() {
                    if self.bonds[k].intact == intact {
                        bs.push(self.bonds[k].clone());
                        fs.push(self.scratch.bond_out[k]);
                        is.push(self.bond_id[k]);
                    }
                }
            }
        }
        std::mem::swap(&mut self.bonds, &mut bs.0);
        std::mem::swap(&mut self.scratch.bond_out, &mut fs.0);
        std::mem::swap(&mut self.bond_id, &mut is.0);
        for (slot, &id) in self.bond_id.iter().enumerate() {
            self.bond_slot[id as usize] = slot as u32;
        }
        let n = self.state.len();
        self.scratch
            .bond_csr
            .build(n, CHUNK, self.bonds.iter().map(|b| (b.i, b.j)));
    }

    /// `bond_pair` and `free_pairs` from the listed pairs and the intact
    /// bonds (both sorted by (i, j); see `bonds`).
    pub(super) fn map_bonded_pairs(&mut self) {
        let pairs = self.neighbors.pairs();
        self.scratch.bond_pair.clear();
        self.scratch.free_pairs.clear();
        let mut k = 0;
        for b in &self.bonds {
            if !b.intact {
                // (its listed pair, if any, is passed over below: free)
                self.scratch.bond_pair.push(NO_PAIR);
                continue;
            }
            let key = (b.i, b.j);
            while k < pairs.len() && pairs[k] < key {
                self.scratch.free_pairs.push(k as u32);
                k += 1;
            }
            if k < pairs.len() && pairs[k] == key {
                self.scratch.bond_pair.push(k as u32);
                k += 1;
            } else {
                self.scratch.bond_pair.push(NO_PAIR);
            }
        }
        self.scratch.free_pairs.extend(k as u32..pairs.len() as u32);
        let chunks = self.state.len().div_ceil(CHUNK);
        let (bonds, free) = (&self.bonds, &self.scratch.free_pairs);
        let cut = |c: usize| c * CHUNK;
        self.scratch.bond_cut.clear();
        self.scratch.bond_cut.extend(
            (0..=chunks).map(|c| bonds.partition_point(|b| (b.i as usize) < cut(c)) as u32),
        );
        self.scratch.pair_cut.clear();
        self.scratch.pair_cut.extend(
            (0..=chunks).map(|c| pairs.partition_point(|&(i, _)| (i as usize) < cut(c)) as u32),
        );
        self.scratch.free_cut.clear();
        self.scratch
            .free_cut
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
            self.scratch.bond_out[k] = PairForce::default();
        }
        self.compact_bonds();
        self.map_bonded_pairs();
    }
}
