//! Deterministic sums of interactions over threads: the bodies cut into shards, and the
//! index of the terms that cross from one shard into a later one.
//!
//! An interaction of K bodies (a contact or a bond: 2; a corner-edge contact of deformable
//! blocks or a triangular zone: 3) puts one term (a force, a force and a moment) on each of its
//! bodies. The bodies are cut into shards of consecutive indices, as many as the body count
//! alone decides ([`Shards::count_for`]), never the thread count. Interactions come sorted by
//! their first body, which is their smallest, so each shard owns a run of interactions: those
//! whose first body it holds. Evaluated by their shard in order, an interaction adds its terms
//! at once to the bodies in its own shard; a term for a body in a later shard (a *crossing*
//! term) is set aside in a record, in the shard's order, and the destination shard adds it
//! afterwards. For that the index lists, per destination shard, its *arrivals*: (rank in the
//! source's record, body within the destination), by source shard in increasing order and in
//! record order within a source. A body thus receives its own shard's terms in interaction
//! order, then its arrivals in a fixed order, whichever thread runs which shard: the sums
//! have the same bits on any number of threads.
//!
//! [`scatter`] runs the two phases for a stage's interactions (on rayon's threads with the
//! `parallel` feature); dem-contact's pair kernel runs its own, tuned, over the same index.

use crate::error::InputError;
use std::ops::AddAssign;

/// The shard partition of the bodies and the index of crossing terms, for one list of
/// interactions.
#[derive(Clone, Debug, Default)]
pub struct Shards {
    /// Bodies per shard (the last may have fewer).
    pub size: usize,
    /// Interactions `item_start[b]..item_start[b + 1]` have their first body in shard `b`.
    pub item_start: Vec<usize>,
    /// Shard `b`'s record of crossing terms: `crossing_start[b]..crossing_start[b + 1]` in
    /// the record of all shards.
    pub crossing_start: Vec<usize>,
    /// Arrivals `(rank in the source's record, body index within the destination shard)`,
    /// by destination shard, then source shard, then record order.
    arrivals: Vec<(u32, u32)>,
    /// Runs of arrivals from one source: `(source shard, one past its last arrival)`;
    /// destination `d`'s runs are `runs[run_start[d]..run_start[d + 1]]`.
    runs: Vec<(u32, u32)>,
    run_start: Vec<usize>,
    /// Scratch of the build: crossing terms as (destination, source, rank, body within the
    /// destination).
    scratch: Vec<(u32, u32, u32, u32)>,
    /// What this index was built for, as its builder names it (dem-contact: the
    /// neighbour-list build and the particle count).
    pub built_for: Option<(u64, usize)>,
}

/// One run of arrivals into a shard: the source shard and the (rank, body) entries.
pub type Run<'b> = (usize, &'b [(u32, u32)]);

impl Shards {
    /// Most shards (enough for 16 threads).
    pub const MAX: usize = 16;
    /// Fewest bodies per shard.
    const MIN_SIZE: usize = 2500;

    /// Number of shards for `n` bodies: one per 2500, between 1 and 16.
    pub fn count_for(n: usize) -> usize {
        (n / Self::MIN_SIZE).clamp(1, Self::MAX)
    }

    /// Indexes `items` interactions for `n` bodies, interaction `k` joining `bodies(k)`: its
    /// first body the smallest, the interactions sorted by it, every body below `n`; refused
    /// otherwise, the index then unusable until a build succeeds. `built_for` is kept for the
    /// caller.
    pub fn build<const K: usize>(
        &mut self,
        items: usize,
        bodies: impl Fn(usize) -> [u32; K],
        n: usize,
        built_for: (u64, usize),
    ) -> Result<(), InputError> {
        self.built_for = None;
        let count = Self::count_for(n);
        self.size = n.div_ceil(count).max(1);
        let size = self.size;
        let shard = |a: u32| a as usize / size;
        self.item_start.clear();
        self.crossing_start.clear();
        self.scratch.clear();
        let mut k = 0;
        let mut previous = 0;
        for b in 0..count {
            self.item_start.push(k);
            let first = self.scratch.len();
            self.crossing_start.push(first);
            while k < items {
                let body = bodies(k);
                if body[0] < previous || body.iter().any(|&x| x < body[0] || x as usize >= n) {
                    return Err(InputError::InvalidShape {
                        what: "interaction list",
                        detail: format!(
                            "interaction {k} joins bodies {body:?}: the first must be the smallest, \
                             in non-decreasing order over the list, and every body below {n}"
                        ),
                    });
                }
                if shard(body[0]) != b {
                    break;
                }
                previous = body[0];
                for &x in &body[1..] {
                    let d = shard(x);
                    if d != b {
                        let rank = self.scratch.len() - first;
                        let within = x as usize - d * size;
                        self.scratch.push((d as u32, b as u32, rank as u32, within as u32));
                    }
                }
                k += 1;
            }
        }
        self.item_start.push(items);
        self.crossing_start.push(self.scratch.len());
        // By destination, then source, then rank (record order); the entries are distinct,
        // and an unstable sort needs no buffer.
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
        self.built_for = Some(built_for);
        Ok(())
    }

    /// Number of shards.
    pub fn count(&self) -> usize {
        self.item_start.len().saturating_sub(1)
    }

    /// Crossing terms of all shards.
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

/// Evaluates every interaction indexed by `shards` and adds its terms to `out` (one entry per
/// body), deterministically: `eval(k, &mut states[k])` gives interaction `k`'s term on each
/// of its bodies (`bodies(k)`, as at the index's build); `records` is scratch for the
/// crossing terms. Shards run on rayon's threads with the `parallel` feature; the sums have
/// the same bits on any number of threads (see the module docs). `out` is added to, not
/// zeroed.
pub fn scatter<const K: usize, S, T, B, E>(
    shards: &Shards,
    bodies: B,
    states: &mut [S],
    eval: E,
    records: &mut Vec<T>,
    out: &mut [T],
) where
    S: Send,
    T: Copy + Default + AddAssign + Send + Sync,
    B: Fn(usize) -> [u32; K] + Sync,
    E: Fn(usize, &mut S) -> [T; K] + Sync,
{
    let batch = |b: Batch, states: &mut &mut [S], _: &mut (), terms: &mut [[T; K]]| {
        for (m, term) in terms.iter_mut().enumerate() {
            *term = eval(b.at + m, &mut states[b.local + m]);
        }
    };
    scatter_batched(shards, bodies, states, batch, records, out, &mut Vec::new());
}

/// Interactions evaluated per batch by [`scatter_batched`].
pub const BATCH: usize = 32;

/// Interactions' states that split in two at an index, as a mutable slice does: a stage's
/// states one after another, or in columns, one per field.
pub trait SplitAt: Sized + Send {
    /// The states before `k`, and from `k` on.
    fn split_at(self, k: usize) -> (Self, Self);
}

impl<S: Send> SplitAt for &mut [S] {
    #[inline]
    fn split_at(self, k: usize) -> (Self, Self) {
        self.split_at_mut(k)
    }
}

impl<A: SplitAt, B: SplitAt> SplitAt for (A, B) {
    #[inline]
    fn split_at(self, k: usize) -> (Self, Self) {
        let (a, b) = (self.0.split_at(k), self.1.split_at(k));
        ((a.0, b.0), (a.1, b.1))
    }
}

/// A batch of consecutive interactions in [`scatter_batched`]: interactions `at..at + len`,
/// whose states are `local..local + len` of their shard's part.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Batch {
    /// The first interaction's index.
    pub at: usize,
    /// Its index within its shard's states.
    pub local: usize,
    /// Number of interactions (at most [`BATCH`]).
    pub len: usize,
}

/// [`scatter`] with the interactions evaluated a batch at a time: `eval(batch, part, tally,
/// terms)` sets `terms[m]` to the terms of interaction `batch.at + m` on its bodies, whose
/// state is `batch.local + m` of `part`, its shard's share of `states` (split at the shards'
/// first interactions). A batch lets the evaluation overlap the long-latency arithmetic of
/// consecutive interactions (the square root and division of their normals) or run them in
/// vector lanes; the terms are then added one interaction at a time, as [`scatter`] adds them.
///
/// `eval` also gets its shard's tally (`tallies[b]` for shard b, reset to `A::default()`):
/// a sum over the shard's interactions in their order, such as a stage's stored energy or its
/// breaks, which the caller then adds up over the shards in order, with the same bits on any
/// number of threads.
pub fn scatter_batched<const K: usize, P, T, A, B, E>(
    shards: &Shards,
    bodies: B,
    states: P,
    eval: E,
    records: &mut Vec<T>,
    out: &mut [T],
    tallies: &mut Vec<A>,
) where
    P: SplitAt,
    T: Copy + Default + AddAssign + Send + Sync,
    A: Default + Send,
    B: Fn(usize) -> [u32; K] + Sync,
    E: Fn(Batch, &mut P, &mut A, &mut [[T; K]]) + Sync,
{
    let count = shards.count();
    let size = shards.size;
    records.clear();
    records.resize(shards.crossings(), T::default());
    tallies.clear();
    tallies.resize_with(count, A::default);
    // Phase 1, each shard on its interactions' states, its record and its bodies' sums (held
    // in arrays, so that a warm call allocates nothing).
    let mut parts: [Option<Part<'_, P, T, A>>; Shards::MAX] = std::array::from_fn(|_| None);
    let (mut st, mut rec, mut sums) = (Some(states), &mut records[..], &mut *out);
    for ((b, part), tally) in parts.iter_mut().enumerate().zip(tallies.iter_mut()) {
        let (s, rest) = st
            .take()
            .expect("a part per shard")
            .split_at(shards.item_start[b + 1] - shards.item_start[b]);
        st = Some(rest);
        let (r, rest) = std::mem::take(&mut rec).split_at_mut(shards.crossing_start[b + 1] - shards.crossing_start[b]);
        rec = rest;
        let own = size.min(sums.len());
        let (o, rest) = std::mem::take(&mut sums).split_at_mut(own);
        sums = rest;
        *part = Some((b, s, r, o, tally));
    }
    for_each_part(&mut parts[..count], |part| {
        let Some((b, s, r, o, tally)) = part else { return };
        let (first, start) = (*b * size, shards.item_start[*b]);
        let items = shards.item_start[*b + 1] - start;
        let mut crossing = 0;
        let mut terms = [[T::default(); K]; BATCH];
        for local in (0..items).step_by(BATCH) {
            let batch = Batch {
                at: start + local,
                local,
                len: BATCH.min(items - local),
            };
            let terms = &mut terms[..batch.len];
            eval(batch, s, tally, terms);
            for (m, item_terms) in terms.iter().enumerate() {
                for (x, &term) in bodies(batch.at + m).into_iter().zip(item_terms) {
                    match o.get_mut(x as usize - first) {
                        Some(sum) => *sum += term,
                        None => {
                            r[crossing] = term;
                            crossing += 1;
                        }
                    }
                }
            }
        }
    });
    // Phase 2 (the phase-1 parts' borrows end here), each shard adding its arrivals from the
    // whole record.
    let records = &records[..];
    let mut parts: [Option<(usize, &mut [T])>; Shards::MAX] = std::array::from_fn(|_| None);
    for (d, o) in out.chunks_mut(size.max(1)).take(count).enumerate() {
        parts[d] = Some((d, o));
    }
    for_each_part(&mut parts[..count], |part| {
        let Some((d, o)) = part else { return };
        for (source, run) in shards.runs_into(*d) {
            let record = &records[shards.crossing_start[source]..shards.crossing_start[source + 1]];
            for &(rank, body) in run {
                o[body as usize] += record[rank as usize];
            }
        }
    });
}

/// One shard's columns in phase 1: its index, its interactions' states, its record, its
/// bodies' sums and its tally.
type Part<'a, P, T, A> = (usize, P, &'a mut [T], &'a mut [T], &'a mut A);

/// Runs `f` on every part, on rayon's threads with the `parallel` feature.
pub fn for_each_part<P: Send>(parts: &mut [P], f: impl Fn(&mut P) + Sync) {
    #[cfg(feature = "parallel")]
    if parts.len() > 1 && rayon::current_num_threads() > 1 {
        use rayon::prelude::*;
        parts.par_iter_mut().for_each(&f);
        return;
    }
    parts.iter_mut().for_each(f);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair_shards(pairs: &[(u32, u32)], n: usize) -> Shards {
        let mut s = Shards::default();
        s.build(pairs.len(), |k| [pairs[k].0, pairs[k].1], n, (3, n)).unwrap();
        s
    }

    #[test]
    fn shards_index_the_crossing_terms_by_destination_then_source() {
        // 7500 bodies: three shards of 2500. Pairs sorted by (i, j).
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
        let b = pair_shards(&pairs, 7500);
        assert_eq!(Shards::count_for(7500), 3);
        assert_eq!((b.size, b.count(), b.crossings()), (2500, 3, 6));
        assert_eq!(b.item_start, vec![0, 6, 9, 10]);
        assert_eq!(b.crossing_start, vec![0, 4, 6, 6]);
        let runs = |d: usize| b.runs_into(d).map(|(s, r)| (s, r.to_vec())).collect::<Vec<_>>();
        assert_eq!(runs(0), vec![]);
        // Body 2600 (100 within shard 1) receives ranks 0 and 2 of shard 0, in pair order.
        assert_eq!(runs(1), vec![(0, vec![(0, 100), (2, 100), (3, 0)])]);
        // Shard 2: shard 0's pair first, then shard 1's, each in pair order.
        assert_eq!(runs(2), vec![(0, vec![(1, 1)]), (1, vec![(0, 0), (1, 1)])]);
        assert_eq!(b.built_for, Some((3, 7500)));
        assert_eq!((Shards::count_for(10), Shards::count_for(10_000_000)), (1, 16));
    }

    #[test]
    fn lists_out_of_order_are_refused() {
        let mut s = Shards::default();
        let unsorted = [[5u32, 6], [4, 9]];
        assert!(s.build(2, |k| unsorted[k], 10, (0, 10)).is_err());
        let first_not_smallest = [[5u32, 2]];
        assert!(s.build(1, |k| first_not_smallest[k], 10, (0, 10)).is_err());
        let beyond = [[1u32, 10]];
        assert!(s.build(1, |k| beyond[k], 10, (0, 10)).is_err());
        assert_eq!(s.built_for, None);
    }

    /// Three-body interactions spread over four shards: the scattered sums equal the sums
    /// taken one interaction after another in the order the module docs give (own shard in
    /// interaction order, then arrivals by source shard), bit for bit, and each state is
    /// updated once.
    #[test]
    fn scatter_adds_each_term_once_in_the_documented_order() {
        let n = 10_000;
        let mut items: Vec<[u32; 3]> = (0..n as u32 - 3000)
            .map(|a| [a, a + 1 + a % 7, a + 2500 + a % 500])
            .collect();
        items.sort();
        let shards = {
            let mut s = Shards::default();
            s.build(items.len(), |k| items[k], n, (0, n)).unwrap();
            s
        };
        assert_eq!(shards.count(), 4);
        assert!(shards.crossings() > 1000);
        let term = |k: usize, slot: usize| ((k * 3 + slot) as f64 * 0.1).sin() * 1e3;
        let mut states = vec![0u32; items.len()];
        let mut out = vec![0.0f64; n];
        let mut records = Vec::new();
        let eval = |k: usize, s: &mut u32| {
            *s += 1;
            [term(k, 0), term(k, 1), term(k, 2)]
        };
        scatter(&shards, |k| items[k], &mut states, eval, &mut records, &mut out);
        assert!(states.iter().all(|&s| s == 1));
        let mut want = vec![0.0f64; n];
        let shard = |x: u32| x as usize / shards.size;
        for (k, item) in items.iter().enumerate() {
            for (slot, &x) in item.iter().enumerate() {
                if shard(x) == shard(item[0]) {
                    want[x as usize] += term(k, slot);
                }
            }
        }
        for d in 0..shards.count() {
            for s in 0..d {
                for (k, item) in items.iter().enumerate().filter(|(_, i)| shard(i[0]) == s) {
                    for (slot, &x) in item.iter().enumerate().filter(|(_, &x)| shard(x) == d) {
                        want[x as usize] += term(k, slot);
                    }
                }
            }
        }
        assert!(out.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}
