//! Once a scene is warm, a step on one thread allocates nothing: checked with a counting
//! global allocator around 200 steps of the dense pack (contacts, walls, energy ledger on) in
//! 2D and 3D, and across a forced neighbour-list rebuild. (On several threads rayon boxes
//! the tasks it hands to the other threads, and the integrator collects its chunks' sums.)

use dem::prelude::*;
use dem::scenes::lattice_pack;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
thread_local! { static COUNTING: Cell<bool> = const { Cell::new(false) }; }

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    (r, ALLOCATIONS.load(Ordering::Relaxed) - before)
}

/// Lifts the last (top-layer) particle by more than half the skin and puts it back, two steps apart, so the
/// neighbour list is rebuilt twice.
fn force_rebuilds<S: ForceStage<D3>>(sim: &mut Simulation<D3, S>) {
    let lift = DVec3::new(0.0, 0.0, 0.3);
    let top = sim.world.particles().len() - 1;
    let x = sim.world.particles().position()[top];
    sim.world.set_position(top, x + lift).unwrap();
    sim.run(2).unwrap();
    sim.world.set_position(top, x).unwrap();
    sim.run(2).unwrap();
}

#[test]
fn warm_steps_do_not_allocate() {
    dem::parallel::with_threads(1, warm_steps_on_one_thread).unwrap();
}

fn warm_steps_on_one_thread() {
    let mut sim3 = lattice_pack::<D3>([6, 6, 5], true).unwrap();
    let mut sim2 = lattice_pack::<D2>([12, 8, 1], true).unwrap();
    // Warm: the first steps size the buffers; two rebuilds give the double-buffered contact
    // table both of its buffers.
    sim3.run(20).unwrap();
    force_rebuilds(&mut sim3);
    sim2.run(400).unwrap();
    let (r, n) = count(|| sim3.run(400).and_then(|_| sim2.run(400)));
    r.unwrap();
    assert_eq!(n, 0, "allocations during 800 warm steps");
    assert!(sim3.stages.particle_contacts().contact_count() > 0);

    let rebuilds = sim3.stages.rebuilds();
    let (_, n) = count(|| force_rebuilds(&mut sim3));
    assert!(sim3.stages.rebuilds() >= rebuilds + 2, "rebuilds were forced");
    assert_eq!(n, 0, "allocations across warm rebuilds");
}
