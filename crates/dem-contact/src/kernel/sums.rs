//! The deterministic sums of the pair kernel's phase 1: a shard's particles' force and moment
//! sums, held in registers over a first particle's run of pairs and zeroed as the pairs reach
//! them, and the record of the crossing pairs' terms for phase 2.

use dem_core::lanes::LANES;
use dem_core::{Dim, Vector};

/// What a touching pair puts on its particles: its force F on the second, and the moments of F
/// about the two centres, arm_1 x F and arm_2 x F (the first particle receives the first's
/// opposite, the second the second).
pub(super) type PairLoads<D> = (<D as Dim>::Vector, <D as Dim>::Angular, <D as Dim>::Angular);

/// What the crossing pairs set aside in phase 1 for phase 2, in each shard's pair order: the
/// force and (with rotation, else empty) the moment on each one's second particle. A pair that
/// does not touch leaves -0.0 in every component, the one value whose addition changes no sum,
/// so phase 2 adds every entry with no test and the sums keep the bits of adding touching
/// pairs only.
#[derive(Clone, Debug, Default)]
pub(crate) struct Deferred<D: Dim> {
    pub(super) force: Vec<D::Vector>,
    pub(super) moment: Vec<D::Angular>,
}

/// -0.0 in every component: x + (-0.0) = x for every x, +0.0 and -0.0 included.
#[inline(always)]
pub(super) fn additive_identity<V: Vector>() -> V {
    V::ZERO * -1.0
}

/// Adds the touching pairs of one shard onto its particles, pair by pair in pair order: onto
/// the first particle always, onto the second when it lies in the shard, else its moment
/// set aside for phase 2.
///
/// The first particle's sums are held in registers over its run of pairs: pairs come sorted
/// by first particle, and a pair's second particle comes after its first, so no other pair
/// adds to the held particle meanwhile. The sums are taken in the same order as in memory,
/// so with the same bits.
///
/// When the sums start from zero, they are set to zero a stretch at a time just ahead of the
/// first pair that reaches them, not in a pass of their own before the shard: the pairs reach
/// the particles in increasing order of their first index, and the second lies ahead of it,
/// so every sum is zeroed before any term lands on it, while its cache line is being fetched
/// for that term anyway. A whole batch of touching pairs readies everything up to its
/// largest index at once, the shard's end when one of its pairs crosses, so that its loop
/// neither tests nor zeroes. What no pair reaches is zeroed at the shard's end
/// ([`Self::finish`]).
#[derive(Clone, Copy)]
pub(super) struct ShardSums<D: Dim> {
    /// The held particle (index in the shard; none at first) and its force and moment.
    pub(super) held: (usize, D::Vector, D::Angular),
    /// Crossing pairs seen so far.
    pub(super) crossing: usize,
    /// The sums before this index in the shard are ready for terms (zeroed when asked).
    pub(super) ready: usize,
}

/// A batch's forces on the second particles and moments on the first and second.
pub(super) type BatchLoads<'a, D> = (
    &'a [<D as Dim>::Vector; LANES],
    &'a [<D as Dim>::Angular; LANES],
    &'a [<D as Dim>::Angular; LANES],
);

/// How many sums past the one a pair reaches are zeroed with it.
pub(super) const ZERO_AHEAD: usize = 64;

impl<D: Dim> ShardSums<D> {
    /// The sums of the shard of `c`; with `zero`, they start from zero.
    #[inline(always)]
    pub(super) fn new(c: &SumColumns<'_, D>, zero: bool) -> Self {
        ShardSums {
            held: (usize::MAX, D::Vector::ZERO, D::Angular::ZERO),
            crossing: 0,
            ready: if zero { 0 } else { c.out_force.len() },
        }
    }

    /// Makes sum `l` (an index in the shard) ready for terms: zeroes the stretch from the
    /// first not ready up to `l` and [`ZERO_AHEAD`] past it.
    #[inline(always)]
    pub(super) fn make_ready(&mut self, c: &mut SumColumns<'_, D>, l: usize) {
        if l >= self.ready {
            let to = (l + ZERO_AHEAD).min(c.out_force.len());
            c.zero_sums(self.ready..to);
            self.ready = to;
        }
    }

    /// Ends the shard's pairs: writes the held sums back and zeroes what no pair reached.
    #[inline(always)]
    pub(super) fn finish(&mut self, c: &mut SumColumns<'_, D>) {
        self.flush(c);
        c.zero_sums(self.ready..c.out_force.len());
        self.ready = c.out_force.len();
    }

    /// Pair `(i, j)`, the next in pair order; when it touches, `(f, on_i, on_j)` are its
    /// force on `j` and its moments on `i` and `j`.
    #[inline(always)]
    pub(super) fn pair(
        &mut self,
        c: &mut SumColumns<'_, D>,
        rotation: bool,
        (i, j): (usize, usize),
        touches: bool,
        loads: PairLoads<D>,
    ) {
        if touches {
            // The sums the pair reaches, ready: j's when in the shard (past i's), else i's.
            let (li, lj) = (i - c.first, j - c.first);
            self.make_ready(c, if lj < c.out_force.len() { lj } else { li });
            if rotation {
                self.touching::<true>(c, (i, j), loads);
            } else {
                self.touching::<false>(c, (i, j), loads);
            }
        } else if j - c.first >= c.out_force.len() {
            self.set_aside(c, rotation, (additive_identity(), additive_identity()));
        }
    }

    /// [`LANES`] touching pairs, the next in pair order, with their forces on the second
    /// particles and their moments on both, `largest` the largest index among them:
    /// [`Self::touching`] for each. Not inlined into the lane loop, so that the held sums and
    /// the columns' bounds stay in registers here; the sums are made ready and the rotation
    /// test is taken once for the batch.
    #[inline(never)]
    pub(super) fn touching_batch(
        &mut self,
        c: &mut SumColumns<'_, D>,
        rotation: bool,
        pairs: &[(u32, u32); LANES],
        loads: BatchLoads<'_, D>,
        largest: usize,
    ) {
        // Every index of the batch is at most `largest`, and at least `first`.
        self.make_ready(c, (largest - c.first).min(c.out_force.len() - 1));
        if rotation {
            self.touching_run::<true>(c, pairs, loads);
        } else {
            self.touching_run::<false>(c, pairs, loads);
        }
    }

    /// [`Self::touching_batch`] with its rotation test decided.
    #[inline(always)]
    pub(super) fn touching_run<const ROTATION: bool>(
        &mut self,
        c: &mut SumColumns<'_, D>,
        pairs: &[(u32, u32); LANES],
        (force, on_i, on_j): BatchLoads<'_, D>,
    ) {
        if ROTATION {
            // Said once, so that an index checked against the forces needs no second check.
            assert_eq!(c.out_moment.len(), c.out_force.len(), "a moment sum per force sum");
        }
        // On a local copy, which the compiler keeps in registers.
        let mut sums = *self;
        for (l, &(i, j)) in pairs.iter().enumerate() {
            sums.touching::<ROTATION>(c, (i as usize, j as usize), (force[l], on_i[l], on_j[l]));
        }
        *self = sums;
    }

    /// Touching pair `(i, j)`, the next in pair order, with force `f` on `j` and moments
    /// `on_i`, `on_j`: taken off the held sums of `i`, added to `j` in the shard, else set
    /// aside. The sums it reaches are ready ([`Self::make_ready`]); with `ROTATION`, the
    /// moment sums are as long as the force sums.
    #[inline(always)]
    pub(super) fn touching<const ROTATION: bool>(
        &mut self,
        c: &mut SumColumns<'_, D>,
        (i, j): (usize, usize),
        (f, on_i, on_j): PairLoads<D>,
    ) {
        let li = i - c.first;
        if li != self.held.0 {
            self.flush(c);
            let m = if ROTATION { c.out_moment[li] } else { D::Angular::ZERO };
            self.held = (li, c.out_force[li], m);
        }
        self.held.1 -= f;
        self.held.2 -= on_i;
        // j > i >= first: j lies in the shard exactly when its offset indexes the sums.
        let lj = j - c.first;
        if lj < c.out_force.len() {
            c.out_force[lj] += f;
            if ROTATION {
                c.out_moment[lj] += on_j;
            }
        } else {
            self.set_aside(c, ROTATION, (f, on_j));
        }
    }

    /// Records the next crossing pair's force and moment on its second particle.
    #[inline(always)]
    pub(super) fn set_aside(&mut self, c: &mut SumColumns<'_, D>, rotation: bool, (f, on_j): (D::Vector, D::Angular)) {
        c.deferred_force[self.crossing] = f;
        if rotation {
            c.deferred_moment[self.crossing] = on_j;
        }
        self.crossing += 1;
    }

    /// Writes the held sums back (nothing when none is held).
    #[inline(always)]
    pub(super) fn flush(&self, c: &mut SumColumns<'_, D>) {
        if let Some(f) = c.out_force.get_mut(self.held.0) {
            *f = self.held.1;
            if let Some(m) = c.out_moment.get_mut(self.held.0) {
                *m = self.held.2;
            }
        }
    }
}

/// One shard's share of the columns: its pairs' columns, and the sums its pairs add to.
pub(super) struct ShardColumns<'t, D: Dim, S> {
    pub(super) pairs: &'t [(u32, u32)],
    pub(super) state: &'t mut [S],
    pub(super) touching: &'t mut [bool],
    pub(super) force: &'t mut [D::Vector],
    /// The pairs' kept normal velocities (empty unless the law extrapolates them).
    pub(super) velocity: &'t mut [f64],
    pub(super) sums: SumColumns<'t, D>,
}

/// What one shard's pairs add to: its particles' force and moment sums, and what its
/// crossing pairs set aside.
pub(super) struct SumColumns<'t, D: Dim> {
    /// Index of the shard's first particle.
    pub(super) first: usize,
    /// Forces and moments on the second particle of the shard's crossing pairs.
    pub(super) deferred_force: &'t mut [D::Vector],
    pub(super) deferred_moment: &'t mut [D::Angular],
    pub(super) out_force: &'t mut [D::Vector],
    pub(super) out_moment: &'t mut [D::Angular],
}

impl<D: Dim> SumColumns<'_, D> {
    /// Sets the force and moment sums of the shard's particles `range` to zero. Not inlined:
    /// rare, and so the pair loops' sums stay in registers.
    #[inline(never)]
    pub(super) fn zero_sums(&mut self, range: std::ops::Range<usize>) {
        if !self.out_moment.is_empty() {
            D::Angular::fill_zero(&mut self.out_moment[range.clone()]);
        }
        D::Vector::fill_zero(&mut self.out_force[range]);
    }
}

/// Splits `s` at `mid`, an empty slice giving two empty ones.
pub(super) fn cut<T>(s: &mut [T], mid: usize) -> (&mut [T], &mut [T]) {
    if s.is_empty() {
        (Default::default(), Default::default())
    } else {
        s.split_at_mut(mid)
    }
}

#[cfg(test)]
mod tests {
    use super::additive_identity;
    use glam::DVec3;

    #[test]
    fn the_entry_of_a_pair_apart_changes_no_sum_bit_for_bit() {
        let id: DVec3 = additive_identity();
        for x in [0.0, -0.0, 1.5, -2.0e-300, f64::MAX] {
            let sum = DVec3::splat(x) + id;
            // With x = -0.0 this fails for a plain zero, which turns -0.0 into +0.0.
            assert_eq!(sum.to_array().map(f64::to_bits), [x.to_bits(); 3], "{x}");
        }
    }
}
