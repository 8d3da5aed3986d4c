//! The contact kernel's shards: consecutive particles cut into a few runs, and the index of
//! the pairs that cross from one shard to a later one (see [`crate::kernel`]).
//!
//! Pairs `(i, j)`, `i < j`, come sorted by `i`, so each shard owns a run of pairs (those
//! whose first particle it holds). A pair whose second particle lies in a later shard is a
//! *crossing* pair: its source shard sets its term aside in a record, in the source's pair
//! order, and the destination shard adds it later. For that the index lists, per destination
//! shard, its *arrivals*: (rank in the source's record, particle within the destination),
//! grouped by source shard in increasing order and in pair order within a source. A
//! particle thus receives its crossing terms in pair order, whichever shard the pairs start
//! in: the order of its sums never depends on how the shards are scheduled.

/// The shard partition of the particles and the index of crossing pairs, for one pair list.
#[derive(Clone, Debug, Default)]
pub(crate) struct Shards {
    /// Particles per shard (the last may have fewer).
    pub size: usize,
    /// Pairs `pair_start[b]..pair_start[b + 1]` have their first particle in shard `b`.
    pub pair_start: Vec<usize>,
    /// Shard `b`'s record of crossing pairs: `crossing_start[b]..crossing_start[b + 1]` in
    /// the record of all shards.
    pub crossing_start: Vec<usize>,
    /// Arrivals `(rank in the source's record, particle index within the destination shard)`,
    /// by destination shard, then source shard, then pair order.
    arrivals: Vec<(u32, u32)>,
    /// Runs of arrivals from one source: `(source shard, one past its last arrival)`;
    /// destination `d`'s runs are `runs[run_start[d]..run_start[d + 1]]`.
    runs: Vec<(u32, u32)>,
    run_start: Vec<usize>,
    /// Scratch of the build: crossing pairs as (destination, source, rank, particle within
    /// the destination).
    scratch: Vec<(u32, u32, u32, u32)>,
    /// The neighbour-list build and particle count this index was made for.
    pub built_for: Option<(u64, usize)>,
}

/// One run of arrivals into a shard: the source shard and the (rank, particle) entries.
pub(crate) type Run<'b> = (usize, &'b [(u32, u32)]);

impl Shards {
    /// Most shards (enough for 16 threads).
    pub const MAX: usize = 16;
    /// Fewest particles per shard.
    const MIN_SIZE: usize = 2500;

    /// Number of shards for `n` particles: one per 2500, between 1 and 16.
    pub fn count_for(n: usize) -> usize {
        (n / Self::MIN_SIZE).clamp(1, Self::MAX)
    }

    /// Indexes `pairs` (sorted, `i < j < n`) for `n` particles.
    pub fn build(&mut self, pairs: &[(u32, u32)], n: usize, build: u64) {
        let count = Self::count_for(n);
        self.size = n.div_ceil(count).max(1);
        let size = self.size;
        let shard = |a: u32| a as usize / size;
        self.pair_start.clear();
        self.crossing_start.clear();
        self.scratch.clear();
        let mut k = 0;
        for b in 0..count {
            self.pair_start.push(k);
            let first = self.scratch.len();
            self.crossing_start.push(first);
            while k < pairs.len() && shard(pairs[k].0) == b {
                let (_, j) = pairs[k];
                let d = shard(j);
                if d != b {
                    let rank = self.scratch.len() - first;
                    let within = j as usize - d * size;
                    self.scratch.push((d as u32, b as u32, rank as u32, within as u32));
                }
                k += 1;
            }
        }
        self.pair_start.push(pairs.len());
        self.crossing_start.push(self.scratch.len());
        // By destination, then source, then rank (pair order); the entries are distinct, and
        // an unstable sort needs no buffer.
        self.scratch.sort_unstable();
        self.arrivals.clear();
        self.runs.clear();
        self.run_start.clear();
        let mut next = self.scratch.iter().peekable();
        for d in 0..count as u32 {
            self.run_start.push(self.runs.len());
            while let Some(&&(_, s, _, _)) = next.peek().filter(|a| a.0 == d) {
                while let Some(&(_, _, rank, within)) = next.next_if(|a| a.0 == d && a.1 == s) {
                    self.arrivals.push((rank, within));
                }
                self.runs.push((s, self.arrivals.len() as u32));
            }
        }
        self.run_start.push(self.runs.len());
        self.built_for = Some((build, n));
    }

    /// Number of shards.
    pub fn count(&self) -> usize {
        self.pair_start.len() - 1
    }

    /// Crossing pairs of all shards.
    pub fn crossings(&self) -> usize {
        self.crossing_start.last().copied().unwrap_or(0)
    }

    /// The runs of arrivals into shard `d`, by increasing source shard.
    pub fn runs_into(&self, d: usize) -> impl Iterator<Item = Run<'_>> + '_ {
        let runs = &self.runs[self.run_start[d]..self.run_start[d + 1]];
        let mut begin = match self.run_start[d] {
            0 => 0,
            r => self.runs[r - 1].1 as usize,
        };
        runs.iter().map(move |&(s, end)| {
            let run = &self.arrivals[begin..end as usize];
            begin = end as usize;
            (s as usize, run)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::Shards;

    #[test]
    fn shards_index_the_crossing_pairs_by_destination_then_source() {
        // 7500 particles: three shards of 2500. Pairs sorted by (i, j).
        let pairs = [
            (0, 1),
            (0, 2600),    // 0 -> 1, rank 0 of shard 0
            (1, 2499),    //
            (2, 5001),    // 0 -> 2, rank 1
            (3, 2600),    // 0 -> 1, rank 2
            (2499, 2500), // 0 -> 1, rank 3
            (2500, 2501),
            (2600, 5000), // 1 -> 2, rank 0 of shard 1
            (2601, 5001), // 1 -> 2, rank 1
            (5000, 5001),
        ];
        let mut b = Shards::default();
        b.build(&pairs, 7500, 3);
        assert_eq!(Shards::count_for(7500), 3);
        assert_eq!((b.size, b.count(), b.crossings()), (2500, 3, 6));
        assert_eq!(b.pair_start, vec![0, 6, 9, 10]);
        assert_eq!(b.crossing_start, vec![0, 4, 6, 6]);
        let runs = |d: usize| b.runs_into(d).map(|(s, r)| (s, r.to_vec())).collect::<Vec<_>>();
        assert_eq!(runs(0), vec![]);
        // Particle 2600 (100 within shard 1) receives ranks 0 and 2 of shard 0, in pair order.
        assert_eq!(runs(1), vec![(0, vec![(0, 100), (2, 100), (3, 0)])]);
        // Shard 2: shard 0's pair first, then shard 1's, each in pair order.
        assert_eq!(runs(2), vec![(0, vec![(1, 1)]), (1, vec![(0, 0), (1, 1)])]);
        assert_eq!(b.built_for, Some((3, 7500)));
        assert_eq!((Shards::count_for(10), Shards::count_for(10_000_000)), (1, 16));
    }
}
