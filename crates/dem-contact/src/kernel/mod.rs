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

mod schedule;
mod sums;

pub(crate) use sums::Deferred;
use sums::{PairLoads, ShardColumns, ShardSums};

use crate::law::{touch_window, touch_window_lanes, ContactInput, ContactLanes, ContactLaw, ContactOutput};
use crate::pairs::PairTable;
use crate::stage::ContactSettings;
use crate::table::UNKNOWN_VELOCITY;
#[cfg(target_arch = "x86_64")]
use dem_core::lanes::{Avx2, Avx512};
use dem_core::lanes::{F64s, Isa, Lanes, Mask, Simd, LANES};
use dem_core::{AngularLanes, Body, Dim, Particles, Periodic, StageEnergy, StepError, Vector, VectorLanes};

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
    /// When the law reads the velocity at t: the factor f of its extrapolation from the
    /// normal velocities of this evaluation and the last, v_n + f (v_n - v_n,last)
    /// ([`extrapolation_factor`]); the table then keeps each pair's last normal velocity.
    pub extrapolation: Option<f64>,
}

/// The factor f in v(t) = v(t - dt/2) + f (v(t - dt/2) - v(t - 3 dt/2)) at evaluation `step`:
/// 1/2 for equal steps (the last relative acceleration times dt/2: the modified velocity
/// Verlet's predictor with lambda = 1/2, Groot & Warren 1997, J. Chem. Phys. 107:4423); 1 at
/// step 1, whose last velocities (step 0's) were at t, half a step back; 0 at step 0, whose
/// velocities are at t already.
pub(crate) fn extrapolation_factor(step: u64) -> f64 {
    match step {
        0 => 0.0,
        1 => 1.0,
        _ => 0.5,
    }
}

/// The normal velocity at t from the half-step one `vn` and the kept last one `last`
/// ([`UNKNOWN_VELOCITY`]: `vn` itself), with factor `f`.
#[inline(always)]
pub(crate) fn extrapolate(vn: f64, last: f64, f: f64) -> f64 {
    if last == UNKNOWN_VELOCITY {
        vn
    } else {
        vn + (vn - last) * f
    }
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
        (force, last): (Option<&mut D::Vector>, Option<&mut f64>),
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
            if let Some(last) = last {
                *last = UNKNOWN_VELOCITY;
            }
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
        let mut vn_now = rel.dot(normal);
        let mut window = (1.0, 1.0);
        if let (Some(f), Some(last)) = (self.extrapolation, last) {
            let vn = vn_now;
            vn_now = extrapolate(vn, *last, f);
            window = touch_window(overlap, vn_now, *last == UNKNOWN_VELOCITY, self.dt);
            *last = vn;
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
            normal_velocity_at_t: vn_now,
            touch_before: window.0,
            touch_after: window.1,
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
                (c.force.get_mut(k), c.velocity.get_mut(k)),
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
    fn geometry<const PERIODIC: bool, T: Simd>(
        &self,
        t: T,
        pairs: &[(u32, u32); LANES],
        last: Option<F64s<T>>,
    ) -> PairGeometry<D, T> {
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
        if self.rotation {
            let w = p.angular_velocity();
            let (wi, wj) = (AngularLanes::<D, T>::gather(w, i), AngularLanes::<D, T>::gather(w, j));
            rel = rel - D::spin_velocity_lanes(wi * lever.0 + wj * lever.1, normal);
        }
        let vn = rel.dot(normal);
        let mut vn_now = vn;
        let (mut before, mut after) = (t.splat(1.0), t.splat(1.0));
        if let (Some(f), Some(last)) = (self.extrapolation, last) {
            // extrapolate() in every lane; a pair whose last velocity is unknown was apart.
            let new = last.eq(t.splat(UNKNOWN_VELOCITY));
            vn_now = new.select(vn, vn + (vn - last) * t.splat(f));
            (before, after) = touch_window_lanes(t, overlap, vn_now, new, self.dt);
        }
        let (mi, mj) = (F64s::gather(m, i), F64s::gather(m, j));
        PairGeometry {
            touch: !dist2.ge(reach * reach),
            input: ContactLanes {
                normal,
                overlap,
                relative_velocity: rel,
                normal_velocity_at_t: vn_now,
                touch_before: before,
                touch_after: after,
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
            let last = self.extrapolation.map(|_| {
                if len == LANES {
                    F64s::load(t, c.velocity, start)
                } else {
                    t.from_fn(|l| c.velocity[start + lane(l)])
                }
            });
            let g = self.geometry::<PERIODIC, T>(t, &pairs, last);
            let vn = g.input.relative_velocity.dot(g.input.normal);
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
            // The moments arm x F on both particles from the one product n x F.
            let (on_i, on_j) = if self.rotation {
                let nf = D::cross_lanes(g.input.normal, out.force);
                ((nf * g.lever.0).to_lanes(), (nf * -g.lever.1).to_lanes())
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
                if !c.velocity.is_empty() {
                    vn.store_at(c.velocity, start);
                }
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
            let vn = vn.to_array();
            for (l, &(i, j)) in batch.iter().enumerate() {
                let (k, i, j) = (start + l, i as usize, j as usize);
                let touches = g.touch.test(l);
                if let Some(kept) = c.velocity.get_mut(k) {
                    *kept = if touches { vn[l] } else { UNKNOWN_VELOCITY };
                }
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
    /// kernel has the token and the law has no couple of its own, else pair by pair.
    fn shard_pairs<const PERIODIC: bool, const TRACK: bool>(
        &self,
        c: &mut ShardColumns<'_, D, L::State>,
        zero: bool,
    ) -> Result<StageEnergy, StepError> {
        // A law with a couple of its own has no lane form ([`ContactLaw::ROLLING`]).
        let simd = if L::ROLLING { None } else { self.simd };
        match simd {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the token exists only when the CPU has AVX-512F and VL.
            Some(Isa::Avx512(t)) => unsafe { self.shard_lanes_avx512::<PERIODIC, TRACK>(t, c, zero) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the token exists only when the CPU has AVX2.
            Some(Isa::Avx2(t)) => unsafe { self.shard_lanes_avx2::<PERIODIC, TRACK>(t, c, zero) },
            None => self.shard_scalar::<PERIODIC, TRACK>(c, zero),
        }
    }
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
