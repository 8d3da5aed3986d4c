//! The particle-pair force kernel: overlap test, the law, and what each touching pair puts on
//! its two particles, on one thread or on many, in vector lanes or pair by pair, with the same
//! bits.
//!
//! The particles are cut into shards of consecutive indices ([`dem_core::shards`]); how many
//! depends on the number of particles only ([`Shards::count_for`]), never on the number of
//! threads. Pairs are sorted by their first particle, so each shard owns a run of pairs. Two
//! phases:
//!
//! 1. each shard evaluates its pairs in order and adds every force and moment to its own
//!    particles at once: to the first particle always, to the second when it lies in the same
//!    shard. A pair whose second particle lies in a later shard ("crossing") sets its force
//!    and moment on that particle aside, in the shard's pair order ([`Deferred`]);
//! 2. each shard adds to its particles the crossing pairs that end there, source shard by
//!    source shard in increasing order, in pair order within each, from those records (not
//!    from the contact table, which is then only written).
//!
//! Each particle thus receives its terms in pair order, whatever the schedule. Shards touch
//! disjoint particles, and a shard's phase 2 starts only once the phase 1 of that shard and of
//! the shards its arrivals come from are done, so the shards run on rayon's threads (feature
//! `parallel`) and results are bit-identical on 1, 2 or more threads. On several threads the
//! shards are cut into one run of consecutive shards per thread; each thread claims its own
//! run's tasks first (all phase 1, then the wall pass run beside if no thread has taken it,
//! then all phase 2), then what is left of the others': a thread keeps the same particles in
//! both phases and in the integration pass, and one that runs out of work takes the rest.
//! On one thread a shard's phase 2 runs right after its phase 1, while its particles are in
//! cache. Energy sums are per shard, added in shard order. With particles in spatial order
//! (as a lattice, or after sorting by cell) few pairs cross.
//!
//! In phase 1, with a lane token ([`dem_core::lanes`]: AVX-512 or AVX2), the geometry and
//! the law of eight consecutive pairs are computed together ([`ContactLaw::force_lanes`]),
//! then the results are stored and added pair by pair in order as above; lane arithmetic is
//! the scalar arithmetic, so the two ways give the same bits (`tests/parallel.rs` compares
//! them). The lane loop also prefetches the pair streams a few batches ahead: with a dozen
//! columns in flight the hardware's prefetcher alone leaves the kernel waiting on memory at
//! 1e6 particles.

use crate::law::{ContactInput, ContactLanes, ContactLaw, ContactOutput};
use crate::pairs::PairTable;
use crate::stage::ContactSettings;
use crate::table::ContactTable;
#[cfg(target_arch = "x86_64")]
use dem_core::lanes::{Avx2, Avx512};
use dem_core::lanes::{F64s, Isa, Lanes, Mask, Simd, LANES};
use dem_core::shards::Shards;
use dem_core::{
    AngularLanes, Body, BusyWait, Dim, ForceBuffers, Particles, Periodic, StageEnergy, StepError, Vector, VectorLanes,
};
#[cfg(feature = "parallel")]
use std::sync::atomic::AtomicUsize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, OnceLock};

/// Everything a pair's evaluation reads.
pub(crate) struct PairKernel<'a, D: Dim, L: ContactLaw<D>> {
    pub law: &'a L,
    pub params: &'a PairTable<L::Params>,
    pub settings: &'a ContactSettings,
    pub particles: &'a Particles<D>,
    /// The particles' periodic box (a copy, read by every pair).
    pub periodic: Periodic,
    pub rotation: bool,
    pub dt: f64,
    pub step: u64,
    /// The lane instruction set when pairs are evaluated with vector instructions.
    pub simd: Option<Isa>,
}

/// How many pairs ahead of the batch in hand the lane kernel prefetches the pair streams.
const PREFETCH_AHEAD: usize = 8 * LANES;

/// Prefetches the pair streams of the batch that starts at pair `k` ([`Simd::prefetch`]): its
/// pairs, states, recorded forces (if any) and contact flags, one entry per cache line's width.
/// Measured on the benchmark pack (median of 6 alternated runs, one thread): 6-17% faster at
/// 1e5 and 1e6 particles, in 2D and 3D, and no slower at 1e4, whose columns stay in cache.
#[inline(always)]
fn prefetch_batch<D: Dim, S, T: Simd>(t: T, c: &ShardColumns<'_, D, S>, k: usize) {
    /// Bytes per cache line.
    const LINE: usize = 64;
    #[inline(always)]
    fn lines<T: Simd, E>(t: T, column: &[E], k: usize) {
        // Entries per line (at least one); a batch spans LANES entries.
        let step = (LINE / std::mem::size_of::<E>().max(1)).max(1);
        for l in (0..LANES).step_by(step) {
            t.prefetch(column, k + l);
        }
    }
    lines(t, c.pairs, k);
    lines(t, c.state, k);
    if !c.force.is_empty() {
        lines(t, c.force, k);
    }
    lines(t, c.touching, k);
}

/// What a touching pair puts on its particles: its force F on the second, and the moments of F
/// about the two centres, arm_1 x F and arm_2 x F (the first particle receives the first's
/// opposite, the second the second).
type PairLoads<D> = (<D as Dim>::Vector, <D as Dim>::Angular, <D as Dim>::Angular);

/// What the crossing pairs set aside in phase 1 for phase 2, in each shard's pair order: the
/// force and (with rotation, else empty) the moment on each one's second particle. A pair that
/// does not touch leaves -0.0 in every component, the one value whose addition changes no sum,
/// so phase 2 adds every entry with no test and the sums keep the bits of adding touching
/// pairs only.
#[derive(Clone, Debug, Default)]
pub(crate) struct Deferred<D: Dim> {
    force: Vec<D::Vector>,
    moment: Vec<D::Angular>,
}

/// -0.0 in every component: x + (-0.0) = x for every x, +0.0 and -0.0 included.
#[inline(always)]
fn additive_identity<V: Vector>() -> V {
    V::ZERO * -1.0
}

/// The geometry of [`LANES`] pairs, computed together.
struct PairGeometry<D: Dim, T: Simd> {
    /// Lanes whose pair overlaps.
    touch: Mask<T>,
    input: ContactLanes<D, T>,
    /// Lever arms from the centres to the contact point: arm_1 = l_1 n, arm_2 = -l_2 n.
    lever: (F64s<T>, F64s<T>),
    /// The smaller radius of each pair.
    smaller: F64s<T>,
    /// The largest particle index of the pairs.
    largest: usize,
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
struct ShardSums<D: Dim> {
    /// The held particle (index in the shard; none at first) and its force and moment.
    held: (usize, D::Vector, D::Angular),
    /// Crossing pairs seen so far.
    crossing: usize,
    /// The sums before this index in the shard are ready for terms (zeroed when asked).
    ready: usize,
}

/// A batch's forces on the second particles and moments on the first and second.
type BatchLoads<'a, D> = (
    &'a [<D as Dim>::Vector; LANES],
    &'a [<D as Dim>::Angular; LANES],
    &'a [<D as Dim>::Angular; LANES],
);

/// How many sums past the one a pair reaches are zeroed with it.
const ZERO_AHEAD: usize = 64;

impl<D: Dim> ShardSums<D> {
    /// The sums of the shard of `c`; with `zero`, they start from zero.
    #[inline(always)]
    fn new(c: &SumColumns<'_, D>, zero: bool) -> Self {
        ShardSums {
            held: (usize::MAX, D::Vector::ZERO, D::Angular::ZERO),
            crossing: 0,
            ready: if zero { 0 } else { c.out_force.len() },
        }
    }

    /// Makes sum `l` (an index in the shard) ready for terms: zeroes the stretch from the
    /// first not ready up to `l` and [`ZERO_AHEAD`] past it.
    #[inline(always)]
    fn make_ready(&mut self, c: &mut SumColumns<'_, D>, l: usize) {
        if l >= self.ready {
            let to = (l + ZERO_AHEAD).min(c.out_force.len());
            c.zero_sums(self.ready..to);
            self.ready = to;
        }
    }

    /// Ends the shard's pairs: writes the held sums back and zeroes what no pair reached.
    #[inline(always)]
    fn finish(&mut self, c: &mut SumColumns<'_, D>) {
        self.flush(c);
        c.zero_sums(self.ready..c.out_force.len());
        self.ready = c.out_force.len();
    }

    /// Pair `(i, j)`, the next in pair order; when it touches, `(f, on_i, on_j)` are its
    /// force on `j` and its moments on `i` and `j`.
    #[inline(always)]
    fn pair(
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
    fn touching_batch(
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
    fn touching_run<const ROTATION: bool>(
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
    fn touching<const ROTATION: bool>(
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
    fn set_aside(&mut self, c: &mut SumColumns<'_, D>, rotation: bool, (f, on_j): (D::Vector, D::Angular)) {
        c.deferred_force[self.crossing] = f;
        if rotation {
            c.deferred_moment[self.crossing] = on_j;
        }
        self.crossing += 1;
    }

    /// Writes the held sums back (nothing when none is held).
    #[inline(always)]
    fn flush(&self, c: &mut SumColumns<'_, D>) {
        if let Some(f) = c.out_force.get_mut(self.held.0) {
            *f = self.held.1;
            if let Some(m) = c.out_moment.get_mut(self.held.0) {
                *m = self.held.2;
            }
        }
    }
}

/// One shard's share of the columns: its pairs' columns, and the sums its pairs add to.
struct ShardColumns<'t, D: Dim, S> {
    pairs: &'t [(u32, u32)],
    state: &'t mut [S],
    touching: &'t mut [bool],
    force: &'t mut [D::Vector],
    sums: SumColumns<'t, D>,
}

/// What one shard's pairs add to: its particles' force and moment sums, and what its
/// crossing pairs set aside.
struct SumColumns<'t, D: Dim> {
    /// Index of the shard's first particle.
    first: usize,
    /// Forces and moments on the second particle of the shard's crossing pairs.
    deferred_force: &'t mut [D::Vector],
    deferred_moment: &'t mut [D::Angular],
    out_force: &'t mut [D::Vector],
    out_moment: &'t mut [D::Angular],
}

impl<D: Dim> SumColumns<'_, D> {
    /// Sets the force and moment sums of the shard's particles `range` to zero. Not inlined:
    /// rare, and so the pair loops' sums stay in registers.
    #[inline(never)]
    fn zero_sums(&mut self, range: std::ops::Range<usize>) {
        if !self.out_moment.is_empty() {
            D::Angular::fill_zero(&mut self.out_moment[range.clone()]);
        }
        D::Vector::fill_zero(&mut self.out_force[range]);
    }
}

/// Splits `s` at `mid`, an empty slice giving two empty ones.
fn cut<T>(s: &mut [T], mid: usize) -> (&mut [T], &mut [T]) {
    if s.is_empty() {
        (Default::default(), Default::default())
    } else {
        s.split_at_mut(mid)
    }
}

impl<D: Dim, L: ContactLaw<D>> PairKernel<'_, D, L> {
    /// Evaluates pair `(i, j)`: updates its state, contact flag and recorded force (zero when
    /// apart; none when forces are not recorded), books its energy into `energy`, and returns
    /// its force on `j` and its moments when it touches.
    #[inline(always)]
    fn contact<const PERIODIC: bool, const TRACK: bool>(
        &self,
        (i, j): (u32, u32),
        state: &mut L::State,
        touching: &mut bool,
        force: Option<&mut D::Vector>,
        energy: &mut StageEnergy,
    ) -> Result<Option<PairLoads<D>>, StepError> {
        let p = self.particles;
        let (x, r) = (p.position(), p.radius());
        let (i, j) = (i as usize, j as usize);
        let mut d = x[j] - x[i];
        if PERIODIC {
            d = self.periodic.minimum_image(d);
        }
        let reach = r[i] + r[j];
        let dist2 = d.norm_squared();
        if dist2 >= reach * reach {
            separate(state, touching, force);
            return Ok(None);
        }
        let (v, w, m) = (p.velocity(), p.angular_velocity(), p.mass());
        let dist = dist2.sqrt();
        let overlap = reach - dist;
        let normal = if dist > 0.0 { d * (1.0 / dist) } else { D::unit(0) };
        // Lever arms from the centres to the contact point: arm_i = l_i n, arm_j = -l_j n.
        let lever_i = r[i] - 0.5 * overlap;
        let lever_j = r[j] - 0.5 * overlap;
        let mut rel = v[j] - v[i];
        let mut relative_spin = D::Angular::ZERO;
        if self.rotation {
            // w_j x arm_j - w_i x arm_i = -(l_i w_i + l_j w_j) x n: one cross product.
            rel -= D::spin_velocity(w[i] * lever_i + w[j] * lever_j, normal);
            if L::ROLLING {
                relative_spin = w[j] - w[i];
            }
        }
        let smaller = r[i].min(r[j]);
        if overlap > self.settings.max_overlap_fraction * smaller {
            let approach = -rel.dot(normal);
            let ids = (self.particles.id(i), Body::Particle(self.particles.id(j)));
            return Err(overlap_error(
                self.settings,
                self.step,
                ids,
                overlap,
                smaller,
                approach,
                self.dt,
            ));
        }
        let input = ContactInput {
            normal,
            overlap,
            relative_velocity: rel,
            relative_spin,
            effective_radius: r[i] * r[j] / reach,
            effective_mass: m[i] * m[j] / (m[i] + m[j]),
            dt: self.dt,
        };
        let mat = p.material();
        let res = self.law.force(self.params.get(mat[i], mat[j]), &input, state);
        *touching = true;
        if let Some(f) = force {
            *f = res.force;
        }
        if TRACK {
            book(energy, &res);
        }
        Ok(Some(if self.rotation {
            // arm x F for both arms from the one product n x F, and the law's couple.
            let nf = D::cross(normal, res.force);
            let (on_i, on_j) = (nf * lever_i, nf * -lever_j);
            if L::ROLLING {
                (res.force, on_i + res.moment, on_j + res.moment)
            } else {
                (res.force, on_i, on_j)
            }
        } else {
            (res.force, D::Angular::ZERO, D::Angular::ZERO)
        }))
    }

    /// Phase 1 for one shard, pair by pair: evaluates its pairs and adds what lands on its
    /// own particles.
    fn shard_scalar<const PERIODIC: bool, const TRACK: bool>(
        &self,
        c: &mut ShardColumns<'_, D, L::State>,
        zero: bool,
    ) -> Result<StageEnergy, StepError> {
        let mut energy = StageEnergy::default();
        let mut sums = ShardSums::new(&c.sums, zero);
        for k in 0..c.pairs.len() {
            let (i, j) = c.pairs[k];
            let touch = self.contact::<PERIODIC, TRACK>(
                (i, j),
                &mut c.state[k],
                &mut c.touching[k],
                c.force.get_mut(k),
                &mut energy,
            )?;
            let loads = touch.unwrap_or((D::Vector::ZERO, D::Angular::ZERO, D::Angular::ZERO));
            sums.pair(
                &mut c.sums,
                self.rotation,
                (i as usize, j as usize),
                touch.is_some(),
                loads,
            );
        }
        sums.finish(&mut c.sums);
        Ok(energy)
    }

    /// The geometry and kinematics of pairs `(i[l], j[l])`, as [`Self::contact`] computes
    /// them for one pair.
    #[inline(always)]
    fn geometry<const PERIODIC: bool, T: Simd>(&self, t: T, pairs: &[(u32, u32); LANES]) -> PairGeometry<D, T> {
        let p = self.particles;
        let (x, r, v, m) = (p.position(), p.radius(), p.velocity(), p.mass());
        let at = t.pair_indices(pairs, x.len());
        let (i, j) = (at.first, at.second);
        let mut d = VectorLanes::<D, T>::gather(x, j) - VectorLanes::<D, T>::gather(x, i);
        if PERIODIC {
            d = self.periodic.minimum_image_lanes(t, d);
        }
        let (ri, rj) = (F64s::gather(r, i), F64s::gather(r, j));
        let reach = ri + rj;
        let dist2 = d.norm_squared();
        let dist = dist2.sqrt();
        let overlap = reach - dist;
        let unit = VectorLanes::<D, T>::splat(t, D::unit(0));
        let normal = dist.gt(t.splat(0.0)).select(d * (t.splat(1.0) / dist), unit);
        let half = t.splat(0.5);
        let lever = (ri - half * overlap, rj - half * overlap);
        let mut rel = VectorLanes::<D, T>::gather(v, j) - VectorLanes::<D, T>::gather(v, i);
        let mut relative_spin = AngularLanes::<D, T>::splat(t, D::Angular::ZERO);
        if self.rotation {
            let w = p.angular_velocity();
            let (wi, wj) = (AngularLanes::<D, T>::gather(w, i), AngularLanes::<D, T>::gather(w, j));
            rel = rel - D::spin_velocity_lanes(wi * lever.0 + wj * lever.1, normal);
            if L::ROLLING {
                relative_spin = wj - wi;
            }
        }
        let (mi, mj) = (F64s::gather(m, i), F64s::gather(m, j));
        PairGeometry {
            touch: !dist2.ge(reach * reach),
            input: ContactLanes {
                normal,
                overlap,
                relative_velocity: rel,
                relative_spin,
                effective_radius: ri * rj / reach,
                effective_mass: mi * mj / (mi + mj),
                dt: self.dt,
                simd: t,
            },
            lever,
            smaller: ri.min(rj),
            largest: at.largest,
        }
    }

    /// Phase 1 for one shard, [`LANES`] pairs at a time: the geometry and the law for all
    /// lanes at once, then, pair by pair in order, what [`Self::shard_scalar`] does with the
    /// results. The same bits as [`Self::shard_scalar`].
    #[inline(always)]
    fn shard_lanes<const PERIODIC: bool, const TRACK: bool, T: Simd>(
        &self,
        t: T,
        c: &mut ShardColumns<'_, D, L::State>,
        zero: bool,
    ) -> Result<StageEnergy, StepError> {
        let mut energy = StageEnergy::default();
        let mat = self.particles.material();
        let mut sums = ShardSums::new(&c.sums, zero);
        for (index, batch) in c.pairs.chunks(LANES).enumerate() {
            let start = index * LANES;
            let len = batch.len();
            // Lanes past the last pair repeat it; their results are dropped.
            let lane = |l: usize| l.min(len - 1);
            let pairs: [(u32, u32); LANES] = match batch.try_into() {
                Ok(full) => full,
                Err(_) => std::array::from_fn(|l| batch[lane(l)]),
            };
            prefetch_batch(t, c, start + PREFETCH_AHEAD);
            let g = self.geometry::<PERIODIC, T>(t, &pairs);
            let params = if self.params.materials() == 1 {
                [self.params.get(0, 0); LANES]
            } else {
                std::array::from_fn(|l| self.params.get(mat[pairs[l].0 as usize], mat[pairs[l].1 as usize]))
            };
            let limit = t.splat(self.settings.max_overlap_fraction) * g.smaller;
            let too_deep = g.touch & g.input.overlap.gt(limit);
            // The common batch: eight pairs, all touching, none too deep. The law updates its
            // states in the table and its forces go there at once; any other batch works on
            // copies, kept pair by pair.
            let whole = len == LANES && g.touch.all() && !too_deep.any();
            let mut copies = None;
            let state: &mut [L::State; LANES] = if whole {
                (&mut c.state[start..start + LANES]).try_into().expect("a whole batch")
            } else {
                copies.insert(std::array::from_fn(|l| c.state[start + lane(l)]))
            };
            let out = self.law.force_lanes(&params, &g.input, state);
            // The moments arm x F on both particles from the one product n x F, and the law's
            // couple.
            let (on_i, on_j) = if self.rotation {
                let nf = D::cross_lanes(g.input.normal, out.force);
                let (on_i, on_j) = (nf * g.lever.0, nf * -g.lever.1);
                if L::ROLLING {
                    ((on_i + out.moment).to_lanes(), (on_j + out.moment).to_lanes())
                } else {
                    (on_i.to_lanes(), on_j.to_lanes())
                }
            } else {
                ([D::Angular::ZERO; LANES], [D::Angular::ZERO; LANES])
            };
            let strain = out.strain_energy.to_array();
            let (friction, viscous) = (out.friction_dissipated.to_array(), out.viscous_dissipated.to_array());
            if whole {
                // Into the table's force column when it records, else into registers.
                let unrecorded;
                let force: &[D::Vector; LANES] = match c.force.get_mut(start..start + LANES) {
                    Some(column) => {
                        let column: &mut [D::Vector; LANES] = column.try_into().expect("a whole batch");
                        out.force.store(column);
                        column
                    }
                    None => {
                        unrecorded = out.force.to_lanes();
                        &unrecorded
                    }
                };
                c.touching[start..start + LANES].fill(true);
                if TRACK {
                    for l in 0..LANES {
                        book_terms(&mut energy, strain[l], friction[l], viscous[l]);
                    }
                }
                let loads = (force, &on_i, &on_j);
                sums.touching_batch(&mut c.sums, self.rotation, &pairs, loads, g.largest);
                continue;
            }
            let force = out.force.to_lanes();
            let state = copies.expect("a batch that is not whole works on copies");
            for (l, &(i, j)) in batch.iter().enumerate() {
                let (k, i, j) = (start + l, i as usize, j as usize);
                let touches = g.touch.test(l);
                if !touches {
                    separate(&mut c.state[k], &mut c.touching[k], c.force.get_mut(k));
                } else {
                    if too_deep.test(l) {
                        let input = g.input.inputs()[l];
                        let approach = -input.relative_velocity.dot(input.normal);
                        let (overlap, smaller) = (input.overlap, g.smaller.to_array()[l]);
                        let (s, dt) = (self.settings, self.dt);
                        let ids = (self.particles.id(i), Body::Particle(self.particles.id(j)));
                        return Err(overlap_error(s, self.step, ids, overlap, smaller, approach, dt));
                    }
                    c.state[k] = state[l];
                    c.touching[k] = true;
                    if let Some(f) = c.force.get_mut(k) {
                        *f = force[l];
                    }
                    if TRACK {
                        book_terms(&mut energy, strain[l], friction[l], viscous[l]);
                    }
                }
                sums.pair(
                    &mut c.sums,
                    self.rotation,
                    (i, j),
                    touches,
                    (force[l], on_i[l], on_j[l]),
                );
            }
        }
        sums.finish(&mut c.sums);
        Ok(energy)
    }

    /// [`Self::shard_lanes`] compiled for AVX-512.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl")]
    fn shard_lanes_avx512<const PERIODIC: bool, const TRACK: bool>(
        &self,
        t: Avx512,
        c: &mut ShardColumns<'_, D, L::State>,
        zero: bool,
    ) -> Result<StageEnergy, StepError> {
        self.shard_lanes::<PERIODIC, TRACK, _>(t, c, zero)
    }

    /// [`Self::shard_lanes`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn shard_lanes_avx2<const PERIODIC: bool, const TRACK: bool>(
        &self,
        t: Avx2,
        c: &mut ShardColumns<'_, D, L::State>,
        zero: bool,
    ) -> Result<StageEnergy, StepError> {
        self.shard_lanes::<PERIODIC, TRACK, _>(t, c, zero)
    }

    /// Phase 1 for one shard (with `zero`, its sums start from zero): in lanes when the
    /// kernel has the token, else pair by pair.
    fn shard_pairs<const PERIODIC: bool, const TRACK: bool>(
        &self,
        c: &mut ShardColumns<'_, D, L::State>,
        zero: bool,
    ) -> Result<StageEnergy, StepError> {
        match self.simd {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the token exists only when the CPU has AVX-512F and VL.
            Some(Isa::Avx512(t)) => unsafe { self.shard_lanes_avx512::<PERIODIC, TRACK>(t, c, zero) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the token exists only when the CPU has AVX2.
            Some(Isa::Avx2(t)) => unsafe { self.shard_lanes_avx2::<PERIODIC, TRACK>(t, c, zero) },
            None => self.shard_scalar::<PERIODIC, TRACK>(c, zero),
        }
    }

    /// The columns of every shard, one after another: `table`, `deferred` and `out` cut at
    /// the shards' bounds.
    fn shard_columns<'t>(
        shards: &'t Shards,
        table: &'t mut ContactTable<L::State, D::Vector>,
        deferred: &'t mut Deferred<D>,
        out: &'t mut ForceBuffers<D>,
    ) -> impl Iterator<Item = ShardColumns<'t, D, L::State>> {
        let size = shards.size;
        let (mut pairs, mut state, mut touching, mut force) = (
            &table.pairs[..],
            &mut table.state[..],
            &mut table.touching[..],
            &mut table.force[..],
        );
        let mut def_force = &mut deferred.force[..];
        let mut def_moment = &mut deferred.moment[..];
        let mut of = &mut out.force[..];
        let mut om = &mut out.moment[..];
        (0..shards.count()).map(move |b| {
            let np = shards.item_start[b + 1] - shards.item_start[b];
            let nc = shards.crossing_start[b + 1] - shards.crossing_start[b];
            let nn = of.len().min(size);
            let (p, rest) = pairs.split_at(np);
            pairs = rest;
            let (s, rest) = std::mem::take(&mut state).split_at_mut(np);
            state = rest;
            let (t, rest) = std::mem::take(&mut touching).split_at_mut(np);
            touching = rest;
            // The force column is empty when forces are not recorded.
            let (f, rest) = cut(std::mem::take(&mut force), np);
            force = rest;
            let (df, rest) = std::mem::take(&mut def_force).split_at_mut(nc);
            def_force = rest;
            let (dm, rest) = cut(std::mem::take(&mut def_moment), nc);
            def_moment = rest;
            let (o, rest) = std::mem::take(&mut of).split_at_mut(nn);
            of = rest;
            let (m, rest) = cut(std::mem::take(&mut om), nn);
            om = rest;
            ShardColumns::<D, L::State> {
                pairs: p,
                state: s,
                touching: t,
                force: f,
                sums: SumColumns {
                    first: b * size,
                    deferred_force: df,
                    deferred_moment: dm,
                    out_force: o,
                    out_moment: m,
                },
            }
        })
    }

    /// Evaluates every pair of `table` (indexed by `shards`) and adds the forces and moments
    /// to `out`, shard by shard; with `zero`, each shard's sums start from zero (zeroed as its
    /// pairs reach them, [`ShardSums`]). `deferred` is scratch for what the crossing pairs set
    /// aside. `beside` is other work that touches none of these (the wall contacts' first
    /// pass); its result is returned.
    ///
    /// On one thread each shard's phase 2 runs right after its phase 1, while its particles
    /// are in cache (the crossing pairs ending in a shard all start in earlier shards), and
    /// `beside` runs last, not at all when a pair fails. On several, each thread claims the
    /// tasks of its own run of shards first ([`Claims`]): every phase 1, then `beside` (the
    /// first thread there takes it), then every phase 2, each waiting for the phase 1 of its
    /// shard and of the shards its arrivals come from. A thread done with its own tasks goes
    /// on with the others' left over. Either way every particle receives the same
    /// terms in the same order.
    #[allow(clippy::too_many_arguments)]
    pub fn run<const PERIODIC: bool, const TRACK: bool, R: Send>(
        &self,
        table: &mut ContactTable<L::State, D::Vector>,
        shards: &Shards,
        deferred: &mut Deferred<D>,
        out: &mut ForceBuffers<D>,
        zero: bool,
        energy: &mut StageEnergy,
        beside: impl FnOnce() -> R + Send,
    ) -> Result<R, StepError> {
        deferred.force.resize(shards.crossings(), D::Vector::ZERO);
        let moments = if self.rotation { shards.crossings() } else { 0 };
        deferred.moment.resize(moments, D::Angular::ZERO);
        let count = shards.count();
        let mut columns = Self::shard_columns(shards, table, deferred, out);
        let run = Evaluation {
            kernel: self,
            shards,
            zero,
            columns: std::array::from_fn(|_| Mutex::new(columns.next())),
            finished: std::array::from_fn(|_| OnceLock::new()),
            abandoned: AtomicBool::new(false),
        };
        #[cfg(feature = "parallel")]
        if count > 1 && rayon::current_num_threads() > 1 {
            let threads = rayon::current_num_threads();
            let claims = Claims::new(count, threads);
            let (beside, result) = (Mutex::new(Some(beside)), Mutex::new(None));
            let work = |worker| run.claim_tasks::<PERIODIC, TRACK, R>(worker, &claims, &beside, &result);
            rayon::scope(|s| {
                for worker in 1..threads {
                    s.spawn(move |_| work(worker));
                }
                work(0);
            });
            run.add_energy_to(energy)?;
            return Ok(lock(&result).take().expect("one thread ran `beside`"));
        }
        for b in 0..count {
            run.phase_1::<PERIODIC, TRACK>(b);
            if run.finished[b].get().is_some_and(|f| f.energy.is_err()) {
                break;
            }
            run.phase_2(b);
        }
        run.add_energy_to(energy)?;
        Ok(beside())
    }
}

/// The shards' tasks as the threads claim them: the shards cut into one run of consecutive
/// shards per thread, each thread claiming its own run's tasks first, in order, then the
/// other runs' left over. So a thread works on the same particles in both phases, and in the
/// integration pass, whose chunks rayon splits the same way (the first thread the first
/// half): their rows stay in its core's cache instead of moving between the cores.
#[cfg(feature = "parallel")]
struct Claims {
    runs: usize,
    count: usize,
    /// The next unclaimed shard of each run, for phase 1 and phase 2.
    next: [[AtomicUsize; Shards::MAX]; 2],
}

#[cfg(feature = "parallel")]
impl Claims {
    fn new(count: usize, threads: usize) -> Self {
        let runs = threads.clamp(1, count.max(1));
        let start = |r: usize| AtomicUsize::new(r * count / runs);
        Claims {
            runs,
            count,
            next: std::array::from_fn(|_| std::array::from_fn(start)),
        }
    }

    /// The next shard whose task `phase` (0 or 1) `worker` takes: from its own run first.
    fn claim(&self, phase: usize, worker: usize) -> Option<usize> {
        (0..self.runs).find_map(|k| {
            let r = (worker + k) % self.runs;
            let b = self.next[phase][r].fetch_add(1, Ordering::Relaxed);
            (b < (r + 1) * self.count / self.runs).then_some(b)
        })
    }
}

/// A shard's force and moment sums.
type Sums<'t, D> = (&'t mut [<D as Dim>::Vector], &'t mut [<D as Dim>::Angular]);

/// A shard's columns until its phase 1 takes them.
type Pending<'t, D, S> = Mutex<Option<ShardColumns<'t, D, S>>>;

/// What phase 1 of a shard leaves behind: its energy (or the error that stopped it), the
/// record of its crossing pairs, and its particles' sums for phase 2.
struct Finished<'t, D: Dim> {
    energy: Result<StageEnergy, StepError>,
    record: (&'t [D::Vector], &'t [D::Angular]),
    sums: Mutex<Sums<'t, D>>,
}

/// One evaluation's shards between their two phases: each shard's columns until its phase 1
/// takes them, then what that phase leaves for phase 2.
struct Evaluation<'k, 't, D: Dim, L: ContactLaw<D>> {
    kernel: &'k PairKernel<'k, D, L>,
    shards: &'t Shards,
    zero: bool,
    /// Held in arrays (shards beyond the count stay empty), so that a step allocates nothing.
    columns: [Pending<'t, D, L::State>; Shards::MAX],
    finished: [OnceLock<Finished<'t, D>>; Shards::MAX],
    /// Set when a phase 1 panics, so that no phase 2 waits for it for ever.
    abandoned: AtomicBool,
}

/// Sets its flag when dropped in a panic.
struct AbandonOnPanic<'a>(&'a AtomicBool);

impl Drop for AbandonOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.store(true, Ordering::Release);
        }
    }
}

/// Locks `m`; a lock poisoned by a panic elsewhere is taken as it is (the panic reaches the
/// caller through rayon anyway).
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl<'t, D: Dim, L: ContactLaw<D>> Evaluation<'_, 't, D, L> {
    /// Phase 1 of shard `b` (see [`PairKernel::run`]), once.
    fn phase_1<const PERIODIC: bool, const TRACK: bool>(&self, b: usize) {
        let _flag = AbandonOnPanic(&self.abandoned);
        let mut c = lock(&self.columns[b]).take().expect("a shard's phase 1 runs once");
        let energy = self.kernel.shard_pairs::<PERIODIC, TRACK>(&mut c, self.zero);
        let (rf, rm) = (
            std::mem::take(&mut c.sums.deferred_force),
            std::mem::take(&mut c.sums.deferred_moment),
        );
        let done = Finished {
            energy,
            record: (rf, rm),
            sums: Mutex::new((
                std::mem::take(&mut c.sums.out_force),
                std::mem::take(&mut c.sums.out_moment),
            )),
        };
        assert!(self.finished[b].set(done).is_ok(), "a shard finishes once");
    }

    /// Phase 2 of shard `d`: adds the crossing pairs that end there, run by run of source
    /// shards, from what their phase 1 set aside. Each particle's terms come in pair order.
    fn phase_2(&self, d: usize) {
        let Some(own) = self.wait_for(d) else { return };
        let mut sums = lock(&own.sums);
        let (force, moment) = &mut *sums;
        for (s, run) in self.shards.runs_into(d) {
            let Some(source) = self.wait_for(s) else { return };
            let (rf, rm) = source.record;
            for &(rank, l) in run {
                force[l as usize] += rf[rank as usize];
                if self.kernel.rotation {
                    moment[l as usize] += rm[rank as usize];
                }
            }
        }
    }

    /// What phase 1 of shard `b` left, once it is there (spinning meanwhile); none when a
    /// phase 1 panicked.
    fn wait_for(&self, b: usize) -> Option<&Finished<'t, D>> {
        let mut spin = BusyWait::default();
        loop {
            if let Some(f) = self.finished[b].get() {
                return Some(f);
            }
            if self.abandoned.load(Ordering::Acquire) {
                return None;
            }
            spin.round();
        }
    }

    /// Claims and runs tasks as `worker` until none is left: phase 1 of every shard,
    /// `beside` (its result put in `result`) unless another thread took it, phase 2 of every
    /// shard, each phase from the worker's own run of shards first.
    #[cfg(feature = "parallel")]
    fn claim_tasks<const PERIODIC: bool, const TRACK: bool, R>(
        &self,
        worker: usize,
        claims: &Claims,
        beside: &Mutex<Option<impl FnOnce() -> R>>,
        result: &Mutex<Option<R>>,
    ) {
        while let Some(b) = claims.claim(0, worker) {
            self.phase_1::<PERIODIC, TRACK>(b);
        }
        // Taken out first, so that the lock is not held while `beside` runs.
        let f = lock(beside).take();
        if let Some(f) = f {
            let r = f();
            *lock(result) = Some(r);
        }
        while let Some(b) = claims.claim(1, worker) {
            self.phase_2(b);
        }
    }

    /// Adds the shards' energy in shard order; the first shard's error, if any.
    fn add_energy_to(self, energy: &mut StageEnergy) -> Result<(), StepError> {
        let count = self.shards.count();
        for f in self.finished.into_iter().take(count) {
            let f = f.into_inner().expect("shards before a failed one have finished");
            add_energy(energy, &f.energy?);
        }
        Ok(())
    }
}

/// Adds a shard's stored energy and losses to the stage's account.
#[inline]
fn add_energy(energy: &mut StageEnergy, part: &StageEnergy) {
    book_terms(energy, part.strain, part.friction, part.viscous);
}

/// Adds one contact's stored energy and losses to an account.
#[inline]
pub(crate) fn book<D: Dim>(energy: &mut StageEnergy, out: &ContactOutput<D>) {
    book_terms(
        energy,
        out.strain_energy,
        out.friction_dissipated,
        out.viscous_dissipated,
    );
}

/// Adds a stored energy, a slip loss and a dashpot loss to an account.
#[inline(always)]
fn book_terms(energy: &mut StageEnergy, strain: f64, friction: f64, viscous: f64) {
    energy.strain += strain;
    energy.friction += friction;
    energy.viscous += viscous;
}

/// A pair that has come apart: no longer touching, a new contact's state, no force.
#[inline(always)]
pub(crate) fn separate<S: Default, V: Vector>(state: &mut S, touching: &mut bool, force: Option<&mut V>) {
    if *touching {
        *touching = false;
        *state = S::default();
        if let Some(f) = force {
            *f = V::ZERO;
        }
    }
}

/// The error for an overlap beyond the allowed fraction of `radius` between the particle of
/// id `particle` and `other`, with a time step that would have resolved the approach.
pub(crate) fn overlap_error(
    settings: &ContactSettings,
    step: u64,
    (particle, other): (usize, Body),
    overlap: f64,
    radius: f64,
    approach: f64,
    dt: f64,
) -> StepError {
    let frac = settings.max_overlap_fraction;
    let suggested_dt = if approach > 0.0 {
        (0.1 * frac * radius / approach).min(0.5 * dt)
    } else {
        0.5 * dt
    };
    StepError::ExcessiveOverlap {
        step,
        particle,
        other,
        overlap,
        radius,
        max_fraction: frac,
        suggested_dt,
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
