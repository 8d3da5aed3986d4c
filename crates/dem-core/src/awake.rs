//! Keeping rayon's other threads awake through a step (feature `parallel`).
//!
//! A step has several short parallel regions (the contact kernel, the integration) with
//! serial work between them. A rayon thread that finds no work sleeps within microseconds,
//! and waking it costs far more: on the virtual machines measured here, 20 to 100 us a
//! region, against about 7 us when it is kept awake (OpenMP runtimes spin between regions
//! for the same reason, `OMP_WAIT_POLICY=active`). So for the length of a step each other
//! thread runs a task that keeps taking the pool's jobs ([`rayon::yield_now`]) and, when
//! there are none, spins (yielding its core now and then to any other runnable thread, and
//! coming back), until the step ends. The threads then keep their cores busy
//! through the step's serial parts: that is the price, paid only in steps whose regions are
//! parallel. Scheduling only: no result depends on it.

use crate::BusyWait;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// While alive, the pool's other threads stay awake; dropping it lets them rest.
pub(crate) struct Awake {
    stop: Arc<AtomicBool>,
}

impl Awake {
    /// Starts one waking task per other thread of the current pool, when it has more than
    /// one and `worth` says the step has parallel regions.
    pub fn start(worth: bool) -> Option<Awake> {
        let threads = rayon::current_num_threads();
        if !worth || threads < 2 {
            return None;
        }
        let stop = Arc::new(AtomicBool::new(false));
        let stepping = rayon::current_thread_index();
        for _ in 1..threads {
            let stop = Arc::clone(&stop);
            rayon::spawn(move || {
                // The stepping thread itself may pick a task up while it waits in a region:
                // it must not stay, or its step (which ends the task) could never go on.
                if stepping.is_some() && rayon::current_thread_index() == stepping {
                    return;
                }
                // With no job, spin: the core never goes idle.
                let mut idle = BusyWait::default();
                while !stop.load(Ordering::Acquire) {
                    if rayon::yield_now() != Some(rayon::Yield::Executed) {
                        idle.round();
                    }
                }
            });
        }
        Some(Awake { stop })
    }
}

impl Drop for Awake {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    /// Regions with serial work between them, as in a step, while the other threads are
    /// kept awake: each must finish with its result.
    fn step_like(want: u64) {
        let awake = Awake::start(true);
        assert!(awake.is_some());
        for _ in 0..3 {
            let s: u64 = (0..20_000u64).into_par_iter().map(|x| x * x).sum();
            assert_eq!(s, want);
            std::hint::black_box((0..2_000u64).sum::<u64>());
        }
    }

    /// A liveness test (it hangs rather than fails if a waking task holds up a step): awake
    /// threads take the regions' work, when the stepping thread is a worker (also while the
    /// other thread is busy with a job of its own) and when it is not. It cannot force the
    /// interleaving in which the stepping thread picks up its own waking task, which the
    /// check in `start` guards against.
    #[test]
    fn awake_threads_never_hold_up_the_step() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let want: u64 = (0..20_000u64).map(|x| x * x).sum();
        pool.install(|| {
            assert!(Awake::start(false).is_none(), "not worth it: no task");
            for _ in 0..300 {
                step_like(want);
            }
            // Steps while the other thread is busy with a long job of its own.
            let busy = || std::thread::sleep(std::time::Duration::from_millis(20));
            rayon::join(|| (0..50).for_each(|_| step_like(want)), busy);
        });
        // Outside any pool: the global pool's threads.
        step_like(want);
    }
}
