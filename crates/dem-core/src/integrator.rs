//! Law of motion: explicit integrators, with local damping and the energy ledger's step sums.
//!
//! All three integrators are second order and produce the same trajectory to round-off (they
//! are algebraically equivalent for forces that depend on positions and half-step velocities);
//! they differ in which velocity they store and in round-off behaviour:
//!
//! * [`Integrator::Leapfrog`] (default): the central-difference scheme of PFC and UDEC (Cundall
//!   & Strack 1979; Itasca UDEC manual), velocities at half steps:
//!   v(t + dt/2) = v(t - dt/2) + dt (F(t)/m + g),  x(t + dt) = x(t) + dt v(t + dt/2).
//!   One force evaluation per step; incremental springs and friction see the velocity that
//!   moved the particle (a dashpot needs the velocity at t, which dem-contact's laws
//!   extrapolate per contact). It is the default because it is the scheme PFC
//!   and UDEC users' results are compared against, and because it is symplectic and needs no
//!   extra storage.
//! * [`Integrator::VelocityVerlet`]: half kick, drift, force, half kick (Swope et al. 1982);
//!   stores the velocity at t, synchronous with the positions, at the cost of one more
//!   acceleration column.
//! * [`Integrator::PositionVerlet`]: the lecture's form (Verlet 1967),
//!   x(t + dt) = 2 x(t) - x(t - dt) + dt^2 F(t)/m, with the velocity recovered from positions; it
//!   keeps the previous positions. Rotations use the leapfrog form (orientations do not add).
//!
//! Local damping (Cundall 1987; PFC, UDEC and FLAC manuals) adds to each free degree of freedom
//! the force F_d = -alpha |F| sign(v), where F is the unbalanced force on that degree of freedom
//! and v its current velocity.

use crate::dim::{AngularLanes, Dim, Vector, VectorLanes};
use crate::energy::StepSums;
use crate::error::StepError;
#[cfg(target_arch = "x86_64")]
use crate::lanes::{Avx2, Avx512};
use crate::lanes::{F64s, Isa, Lanes, Simd, LANES};
use crate::particles::Fixity;
use crate::periodic::Periodic;

/// Choice of time integrator. See the module docs.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Integrator {
    /// Central difference with half-step velocities (PFC, UDEC). The default.
    #[default]
    Leapfrog,
    /// Velocity Verlet, velocities at full steps.
    VelocityVerlet,
    /// Position (Stoermer) Verlet from the two last positions.
    PositionVerlet,
}

/// What one pass over the particles does with the accelerations it computes.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) enum Pass {
    /// v += dt a; x += dt v.
    Leapfrog,
    /// x_new = 2 x - x_prev + dt^2 a.
    PositionVerlet,
    /// Velocities are at t: store a; nothing moves (the first velocity-Verlet step).
    VerletStart,
    /// Velocities at t - dt/2: v += dt/2 a; store a.
    VerletFinish,
}

/// Inputs of a pass that are the same for every particle.
pub(crate) struct PassParams<D: Dim> {
    pub dt: f64,
    pub gravity: D::Vector,
    pub alpha: f64,
    pub rotation: bool,
    /// Integrate orientations (off: they stay as they are; angular velocities still evolve).
    pub orientation: bool,
    /// Positions are wrapped into this box after they move.
    pub periodic: Periodic,
    pub pass: Pass,
    pub step: u64,
    /// The first step of a run: the stored velocities are at t (not t - dt/2), so the
    /// leapfrog's first kick is a half kick, v(dt/2) = v(0) + dt/2 a(0), which keeps the start
    /// second-order accurate.
    pub first: bool,
    /// The lane token when the pass may use vector instructions.
    pub lanes: Option<Isa>,
}

/// The columns a pass reads and writes.
pub(crate) struct PassColumns<'a, D: Dim> {
    pub position: &'a mut [D::Vector],
    pub velocity: &'a mut [D::Vector],
    pub rotation: &'a mut [D::Rotation],
    pub angular_velocity: &'a mut [D::Angular],
    pub mass: &'a [f64],
    pub inertia: &'a [f64],
    pub fixity: &'a [Fixity],
    pub force: &'a [D::Vector],
    pub moment: &'a [D::Angular],
    pub applied_force: &'a [D::Vector],
    pub applied_moment: &'a [D::Angular],
    /// Previous positions (position Verlet only, else empty).
    pub previous: &'a mut [D::Vector],
    /// Stored accelerations (velocity Verlet only, else empty).
    pub accel: &'a mut [D::Vector],
    pub angular_accel: &'a mut [D::Angular],
}

/// Acceleration of one degree of freedom, with the damping force and the ledger's terms.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn dof<const TRACK: bool>(
    f_stage: f64,
    f_gravity: f64,
    f_applied: f64,
    inv_m: f64,
    v: f64,
    fixed: bool,
    p: (f64, f64, bool),
    sums: &mut StepSums,
    m: f64,
) -> f64 {
    let (dt, alpha, synchronous) = p;
    if fixed {
        if TRACK {
            let h = 0.5 * dt;
            StepSums::add(&mut sums.stages_on_fixed, f_stage, v, v, h);
            sums.kinetic_shadow += 0.5 * m * v * v;
            sums.kinetic_half += 0.5 * m * v * v;
        }
        return 0.0;
    }
    let f = f_stage + f_gravity + f_applied;
    let f_damp = if alpha > 0.0 && v != 0.0 {
        -alpha * f.abs() * v.signum()
    } else {
        0.0
    };
    let a = (f + f_damp) * inv_m;
    if TRACK {
        let (vm, vp) = if synchronous {
            (v - 0.5 * dt * a, v + 0.5 * dt * a)
        } else {
            (v, v + dt * a)
        };
        let h = 0.5 * dt;
        StepSums::add(&mut sums.gravity, f_gravity, vm, vp, h);
        StepSums::add(&mut sums.applied, f_applied, vm, vp, h);
        StepSums::add(&mut sums.damping, f_damp, vm, vp, h);
        sums.kinetic_shadow += 0.5 * m * vm * vp;
        sums.kinetic_half += 0.5 * m * vp * vp;
    }
    a
}

/// Particles per chunk of an integration pass: the ledger's sums are taken per chunk and added
/// in chunk order, whatever the number of threads. Small enough that two threads share a pass
/// over 1e4 particles evenly (ten chunks, where five of 2048 split 3 to 2): the benchmark pack
/// of 1e4 particles ran 5-11% faster on two threads with 1024 than with 2048; on one thread,
/// and at 1e5 and 1e6, the two were within the noise (2026-12-14, 6 and 4 alternated runs).
const CHUNK: usize = 1024;

/// Fewest particles for which a pass runs its chunks on several threads.
#[cfg(feature = "parallel")]
const PARALLEL_FROM: usize = 4096;

/// Whether a pass over `n` particles runs its chunks on several threads (when there are).
#[cfg(feature = "parallel")]
pub(crate) fn runs_in_parallel(n: usize) -> bool {
    n >= PARALLEL_FROM
}

impl<'a, D: Dim> PassColumns<'a, D> {
    fn len(&self) -> usize {
        self.position.len()
    }

    /// The same columns, borrowed for a shorter time.
    fn reborrow(&mut self) -> PassColumns<'_, D> {
        PassColumns {
            position: self.position,
            velocity: self.velocity,
            rotation: self.rotation,
            angular_velocity: self.angular_velocity,
            mass: self.mass,
            inertia: self.inertia,
            fixity: self.fixity,
            force: self.force,
            moment: self.moment,
            applied_force: self.applied_force,
            applied_moment: self.applied_moment,
            previous: self.previous,
            accel: self.accel,
            angular_accel: self.angular_accel,
        }
    }

    /// The first `mid` particles and the rest; empty columns stay empty on both sides.
    fn split_at(self, mid: usize) -> (Self, Self) {
        fn cut<T>(s: &mut [T], mid: usize) -> (&mut [T], &mut [T]) {
            if s.is_empty() {
                (Default::default(), Default::default())
            } else {
                s.split_at_mut(mid)
            }
        }
        fn cut_ref<T>(s: &[T], mid: usize) -> (&[T], &[T]) {
            if s.is_empty() {
                (s, s)
            } else {
                s.split_at(mid)
            }
        }
        let (position, position_b) = cut(self.position, mid);
        let (velocity, velocity_b) = cut(self.velocity, mid);
        let (rotation, rotation_b) = cut(self.rotation, mid);
        let (angular_velocity, angular_velocity_b) = cut(self.angular_velocity, mid);
        let (mass, mass_b) = cut_ref(self.mass, mid);
        let (inertia, inertia_b) = cut_ref(self.inertia, mid);
        let (fixity, fixity_b) = cut_ref(self.fixity, mid);
        let (force, force_b) = cut_ref(self.force, mid);
        let (moment, moment_b) = cut_ref(self.moment, mid);
        let (applied_force, applied_force_b) = cut_ref(self.applied_force, mid);
        let (applied_moment, applied_moment_b) = cut_ref(self.applied_moment, mid);
        let (previous, previous_b) = cut(self.previous, mid);
        let (accel, accel_b) = cut(self.accel, mid);
        let (angular_accel, angular_accel_b) = cut(self.angular_accel, mid);
        (
            Self {
                position,
                velocity,
                rotation,
                angular_velocity,
                mass,
                inertia,
                fixity,
                force,
                moment,
                applied_force,
                applied_moment,
                previous,
                accel,
                angular_accel,
            },
            Self {
                position: position_b,
                velocity: velocity_b,
                rotation: rotation_b,
                angular_velocity: angular_velocity_b,
                mass: mass_b,
                inertia: inertia_b,
                fixity: fixity_b,
                force: force_b,
                moment: moment_b,
                applied_force: applied_force_b,
                applied_moment: applied_moment_b,
                previous: previous_b,
                accel: accel_b,
                angular_accel: angular_accel_b,
            },
        )
    }

    /// The columns cut into chunks of [`CHUNK`] particles, each with the index of its first.
    fn chunks(self) -> impl Iterator<Item = (usize, Self)> {
        let mut rest = Some(self);
        let mut offset = 0;
        std::iter::from_fn(move || {
            let r = rest.take().filter(|r| r.len() > 0)?;
            let take = CHUNK.min(r.len());
            let (head, tail) = r.split_at(take);
            let first = offset;
            offset += take;
            rest = Some(tail);
            Some((first, head))
        })
    }
}

/// Applies one integration pass to every particle, wrapping positions into the periodic box.
/// Returns the ledger's sums (zero unless `TRACK`), or an error naming the first particle
/// whose new state is not finite (the world is then poisoned, so the later particles, which
/// were moved too, are never used). With the `parallel` feature and several threads, chunks run on rayon's
/// threads; the result is the same bits either way.
pub(crate) fn integrate<D: Dim, const TRACK: bool>(
    c: PassColumns<'_, D>,
    prm: &PassParams<D>,
) -> Result<StepSums, StepError> {
    let mut total = StepSums::default();
    #[cfg(feature = "parallel")]
    if rayon::current_num_threads() > 1 && runs_in_parallel(c.len()) {
        use rayon::prelude::*;
        let chunks: Vec<(usize, PassColumns<'_, D>)> = c.chunks().collect();
        let parts: Vec<Result<StepSums, StepError>> = chunks
            .into_par_iter()
            .map(|(first, chunk)| integrate_chunk::<D, TRACK>(chunk, prm, first))
            .collect();
        for part in parts {
            total.combine(&part?);
        }
        return Ok(total);
    }
    for (first, chunk) in c.chunks() {
        total.combine(&integrate_chunk::<D, TRACK>(chunk, prm, first)?);
    }
    Ok(total)
}

/// [`integrate`] on one chunk whose first particle has index `first`.
fn integrate_chunk<D: Dim, const TRACK: bool>(
    mut c: PassColumns<'_, D>,
    prm: &PassParams<D>,
    first: usize,
) -> Result<StepSums, StepError> {
    let mut sums = StepSums::default();
    let wrap = prm.periodic.is_periodic();
    let dt = prm.dt;
    let n = c.position.len();
    let has_applied = !c.applied_force.is_empty();
    let has_applied_moment = !c.applied_moment.is_empty();
    let synchronous = prm.first || prm.pass == Pass::VerletStart;
    let p = (dt, prm.alpha, synchronous);
    let kick = if prm.first { 0.5 * dt } else { dt };
    let fast = !TRACK && prm.alpha == 0.0 && !has_applied && prm.pass == Pass::Leapfrog;
    // Sums of every new value: finite exactly when all of them are (barring overflow, which
    // the search below then clears).
    let mut guard = D::Vector::ZERO;
    let mut angular_guard = D::Angular::ZERO;
    let mut orientations_finite = true;
    // The plain leapfrog of free particles goes in vector lanes where the CPU has them, the
    // rest of the chunk (its last few particles, or all of it) one by one below.
    let mut start = 0;
    if fast && !(prm.rotation && has_applied_moment) && c.fixity.iter().all(|f| f.is_free()) {
        if let Some(t) = prm.lanes {
            start = n / LANES * LANES;
            let (head, _) = c.reborrow().split_at(start);
            let g = leapfrog_lanes(t, head, prm, kick);
            sums.max_move2 = g.max_move2;
            guard = g.guard;
            angular_guard = g.angular_guard;
            orientations_finite = g.orientations_finite;
        }
    }
    for i in start..n {
        let inv_m = 1.0 / c.mass[i];
        let fix = c.fixity[i];
        // Translations.
        let a = if fast && fix.is_free() {
            c.force[i] * inv_m + prm.gravity
        } else {
            let mut a = D::Vector::ZERO;
            let fa = if has_applied {
                c.applied_force[i]
            } else {
                D::Vector::ZERO
            };
            let v = c.velocity[i];
            for k in 0..D::DIM {
                let ak = dof::<TRACK>(
                    c.force[i].get(k),
                    c.mass[i] * prm.gravity.get(k),
                    fa.get(k),
                    inv_m,
                    v.get(k),
                    fix.is_fixed(k),
                    p,
                    &mut sums,
                    c.mass[i],
                );
                a.set(k, ak);
            }
            a
        };
        let step = match prm.pass {
            Pass::Leapfrog => {
                c.velocity[i] += a * kick;
                let dx = c.velocity[i] * dt;
                c.position[i] += dx;
                dx
            }
            Pass::PositionVerlet if prm.first => {
                c.previous[i] = c.position[i];
                c.velocity[i] += a * kick;
                let dx = c.velocity[i] * dt;
                c.position[i] += dx;
                dx
            }
            Pass::PositionVerlet => {
                let x = c.position[i];
                let next = x * 2.0 - c.previous[i] + a * (dt * dt);
                c.previous[i] = x;
                c.position[i] = next;
                c.velocity[i] = (next - x) * (1.0 / dt);
                next - x
            }
            Pass::VerletStart => {
                c.accel[i] = a;
                D::Vector::ZERO
            }
            Pass::VerletFinish => {
                c.velocity[i] += a * (0.5 * dt);
                c.accel[i] = a;
                D::Vector::ZERO
            }
        };
        sums.max_move2 = sums.max_move2.max(step.norm_squared());
        if wrap {
            wrap_one(&prm.periodic, &mut c.position[i], c.previous.get_mut(i));
        }
        guard = guard + a + c.velocity[i] + c.position[i];
        if !prm.rotation {
            continue;
        }
        // Rotations.
        let inv_i = 1.0 / c.inertia[i];
        let al = if fast && fix.is_free() && !has_applied_moment {
            c.moment[i] * inv_i
        } else {
            let mut al = D::Angular::ZERO;
            let ma = if has_applied_moment {
                c.applied_moment[i]
            } else {
                D::Angular::ZERO
            };
            let w = c.angular_velocity[i];
            for k in 0..D::ANGULAR_DOF {
                let ak = dof::<TRACK>(
                    c.moment[i].get(k),
                    0.0,
                    ma.get(k),
                    inv_i,
                    w.get(k),
                    fix.is_fixed(D::DIM + k),
                    p,
                    &mut sums,
                    c.inertia[i],
                );
                al.set(k, ak);
            }
            al
        };
        match prm.pass {
            Pass::Leapfrog | Pass::PositionVerlet => {
                c.angular_velocity[i] += al * kick;
                if prm.orientation {
                    c.rotation[i] = D::rotate(c.rotation[i], c.angular_velocity[i], dt);
                }
            }
            Pass::VerletStart => c.angular_accel[i] = al,
            Pass::VerletFinish => {
                c.angular_velocity[i] += al * (0.5 * dt);
                c.angular_accel[i] = al;
            }
        }
        angular_guard = angular_guard + al + c.angular_velocity[i];
        if prm.orientation {
            orientations_finite &= D::rotation_finite(c.rotation[i]);
        }
    }
    // A non-finite value anywhere makes the guards' sums non-finite; only then is the chunk
    // searched for the first particle at fault.
    if !(guard.all_finite() && angular_guard.all_finite() && orientations_finite) {
        if let Some(e) = first_non_finite(&c, prm.step, first) {
            return Err(e);
        }
    }
    Ok(sums)
}

/// What the lanes' pass reports: the largest squared move and the finiteness guards.
struct LaneGuards<D: Dim> {
    max_move2: f64,
    guard: D::Vector,
    angular_guard: D::Angular,
    orientations_finite: bool,
}

/// The leapfrog of free particles without damping or applied loads, [`LANES`] at a time:
/// a = F / m + g, v += kick a, x += dt v (and the same for spins and moments), with the
/// arithmetic of [`integrate_chunk`]'s one-by-one path, so the same bits. Positions that leave
/// a periodic box are wrapped one by one, as there.
fn leapfrog_lanes<D: Dim>(isa: Isa, c: PassColumns<'_, D>, prm: &PassParams<D>, kick: f64) -> LaneGuards<D> {
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512(t) => {
            /// Compiled for AVX-512.
            #[target_feature(enable = "avx512f,avx512vl")]
            fn wide<D: Dim>(t: Avx512, c: PassColumns<'_, D>, prm: &PassParams<D>, kick: f64) -> LaneGuards<D> {
                leapfrog_lanes_body(t, c, prm, kick)
            }
            // SAFETY: the token exists only when the CPU has AVX-512F and VL.
            unsafe { wide(t, c, prm, kick) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2(t) => {
            /// Compiled for AVX2.
            #[target_feature(enable = "avx2")]
            fn wide<D: Dim>(t: Avx2, c: PassColumns<'_, D>, prm: &PassParams<D>, kick: f64) -> LaneGuards<D> {
                leapfrog_lanes_body(t, c, prm, kick)
            }
            // SAFETY: the token exists only when the CPU has AVX2.
            unsafe { wide(t, c, prm, kick) }
        }
    }
}

#[inline(always)]
fn leapfrog_lanes_body<D: Dim, T: Simd>(t: T, c: PassColumns<'_, D>, prm: &PassParams<D>, kick: f64) -> LaneGuards<D> {
    type V<D, T> = VectorLanes<D, T>;
    type W<D, T> = AngularLanes<D, T>;
    let (dt, one) = (t.splat(prm.dt), t.splat(1.0));
    let (kick, gravity) = (t.splat(kick), V::<D, T>::splat(t, prm.gravity));
    let mut max_move2 = t.splat(0.0);
    let mut guard = V::<D, T>::splat(t, D::Vector::ZERO);
    let mut angular_guard = W::<D, T>::splat(t, D::Angular::ZERO);
    let mut orientations_finite = true;
    let (lo, hi) = prm.periodic.bounds();
    let n = c.position.len();
    for at in (0..n).step_by(LANES) {
        let inv_m = one / F64s::load(t, c.mass, at);
        let a = V::<D, T>::load(t, c.force, at) * inv_m + gravity;
        let v = V::<D, T>::load(t, c.velocity, at) + a * kick;
        let dx = v * dt;
        let x = V::<D, T>::load(t, c.position, at) + dx;
        max_move2 = dx.norm_squared().max(max_move2);
        v.store_at(c.velocity, at);
        x.store_at(c.position, at);
        // No closure here (it would be compiled without the lanes' instruction set).
        let mut outside = x.component(0).lt(t.splat(lo[0])) | x.component(0).ge(t.splat(hi[0]));
        for k in 1..D::DIM {
            let xk = x.component(k);
            outside = outside | xk.lt(t.splat(lo[k])) | xk.ge(t.splat(hi[k]));
        }
        let x = if outside.any() {
            for i in at..at + LANES {
                wrap_one(&prm.periodic, &mut c.position[i], None);
            }
            V::<D, T>::load(t, c.position, at)
        } else {
            x
        };
        guard = guard + a + v + x;
        if !prm.rotation {
            continue;
        }
        let al = W::<D, T>::load(t, c.moment, at) * (one / F64s::load(t, c.inertia, at));
        let w = W::<D, T>::load(t, c.angular_velocity, at) + al * kick;
        w.store_at(c.angular_velocity, at);
        angular_guard = angular_guard + al + w;
        if prm.orientation {
            for i in at..at + LANES {
                c.rotation[i] = D::rotate(c.rotation[i], c.angular_velocity[i], prm.dt);
                orientations_finite &= D::rotation_finite(c.rotation[i]);
            }
        }
    }
    LaneGuards {
        max_move2: max_move2.to_array().into_iter().fold(0.0, f64::max),
        guard: guard.sum(),
        angular_guard: angular_guard.sum(),
        orientations_finite,
    }
}

/// The first particle of a chunk with a non-finite force, velocity, position, moment,
/// angular velocity or orientation, as an error.
fn first_non_finite<D: Dim>(c: &PassColumns<'_, D>, step: u64, first: usize) -> Option<StepError> {
    (0..c.len()).find_map(|i| {
        let accel = c.accel.get(i).is_some_and(|a| !a.all_finite());
        let what = if !c.force[i].all_finite() || accel {
            "force"
        } else if !c.velocity[i].all_finite() {
            "velocity"
        } else if !c.position[i].all_finite() {
            "position"
        } else if c.moment.get(i).is_some_and(|m| !m.all_finite()) {
            "moment"
        } else if !c.angular_velocity[i].all_finite() {
            "angular velocity"
        } else if !D::rotation_finite(c.rotation[i]) {
            "orientation"
        } else {
            return None;
        };
        Some(non_finite(step, first + i, what))
    })
}

/// The first half of a velocity-Verlet step: v += dt/2 a; x += dt v (and the same for rotation).
/// Positions are wrapped into the periodic box. Returns the largest squared move.
pub(crate) fn verlet_drift<D: Dim>(c: PassColumns<'_, D>, prm: &PassParams<D>) -> f64 {
    let (dt, rotation, orientation) = (prm.dt, prm.rotation, prm.orientation);
    let mut max_move2: f64 = 0.0;
    for i in 0..c.position.len() {
        c.velocity[i] += c.accel[i] * (0.5 * dt);
        let dx = c.velocity[i] * dt;
        c.position[i] += dx;
        max_move2 = max_move2.max(dx.norm_squared());
        wrap_one(&prm.periodic, &mut c.position[i], None);
        if rotation {
            c.angular_velocity[i] += c.angular_accel[i] * (0.5 * dt);
            if orientation {
                c.rotation[i] = D::rotate(c.rotation[i], c.angular_velocity[i], dt);
            }
        }
    }
    max_move2
}

/// Moves `x` into the periodic box, and `previous` (position Verlet's last position) with it.
#[inline(always)]
fn wrap_one<V: Vector>(periodic: &Periodic, x: &mut V, previous: Option<&mut V>) {
    let w = periodic.wrap(*x);
    if w != *x {
        if let Some(p) = previous {
            *p += w - *x;
        }
        *x = w;
    }
}

fn non_finite(step: u64, particle: usize, quantity: &'static str) -> StepError {
    StepError::NonFinite {
        step,
        particle,
        quantity,
        suggested_dt: f64::NAN,
    }
}
