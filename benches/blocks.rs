//! One step of a block mass at rest (dem-blocky): `dem::scenes::brick_wall`, 100 m x 50 m of
//! 1 m x 0.5 m bricks (about 1e4 blocks, 7e4 sub-contacts) on a fixed base, let settle 200
//! steps first, on one and two threads; beside it, in the same run, one step of the 2D pack
//! of `dem::scenes::lattice_pack` (1e4 discs) for the cost of a particle contact. Throughput
//! is contact-steps per second (criterion's elements/s): the block stage's sub-contacts
//! carrying a joint, the pack's touching pairs and floor contacts. The target: a
//! sub-contact at most 3 times a particle contact's cost.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dem::prelude::*;
use dem::scenes::{brick_wall, lattice_pack};

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

fn blocks(c: &mut Criterion) {
    let mut g = c.benchmark_group("contact_step");
    g.sample_size(10);
    for threads in [1, 2] {
        let pool = pool(threads);
        let mut sim = brick_wall(100, 100).unwrap();
        pool.install(|| sim.run(200)).unwrap();
        let n = sim.stages.contacts().filter(|c| c.state.is_some()).count();
        g.throughput(Throughput::Elements(n as u64));
        let id = BenchmarkId::new(format!("blocks/{threads}t"), sim.stages.blocks().len());
        g.bench_function(id, |b| b.iter(|| pool.install(|| sim.step()).unwrap()));

        let mut pack = lattice_pack::<D2>([100, 100, 1], false).unwrap();
        pool.install(|| pack.run(10)).unwrap();
        let n = pack.stages.particle_contacts().contact_count() + pack.stages.wall_contacts().contact_count();
        g.throughput(Throughput::Elements(n as u64));
        let id = BenchmarkId::new(format!("discs/{threads}t"), pack.world.particles().len());
        g.bench_function(id, |b| b.iter(|| pool.install(|| pack.step()).unwrap()));
    }
    g.finish();
}

criterion_group!(benches, blocks);
criterion_main!(benches);
