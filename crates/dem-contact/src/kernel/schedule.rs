//! The pair kernel's two phases over the shards, on one thread or on many: each thread claims
//! the tasks of its own run of shards first, phase 2 of a shard waits for the phase 1 of its
//! sources, and a panic in one shard ends the others' waits.

use super::sums::{cut, Deferred, ShardColumns, SumColumns};
use super::{book_terms, PairKernel};
use crate::law::ContactLaw;
use crate::table::ContactTable;
use dem_core::shards::Shards;
use dem_core::{BusyWait, Dim, ForceBuffers, StageEnergy, StepError, Vector};
#[cfg(feature = "parallel")]
use std::sync::atomic::AtomicUsize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, OnceLock};

impl<D: Dim, L: ContactLaw<D>> PairKernel<'_, D, L> {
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
        let mut velocity = &mut table.normal_velocity[..];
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
            // So is the velocity column unless the law extrapolates velocities.
            let (v, rest) = cut(std::mem::take(&mut velocity), np);
            velocity = rest;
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
                velocity: v,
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
