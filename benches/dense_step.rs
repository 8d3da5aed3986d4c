//! One full step (neighbour-list check, contact forces, integration) on the pack benchmark scene
//! of `dem::scenes::lattice_pack` (the LAMMPS scene of shared/peers: periodic sides, about 6
//! contacts per sphere in 3D and 4 per disc in 2D), on one and two threads, and the same with
//! the neighbour list rebuilt at every step; as in `examples/bench_pack`, the contact forces
//! are not kept (`ContactSettings::record_forces`). Throughput is particle-steps per second
//! (criterion's elements/s). For the side-by-side comparison with LAMMPS see
//! `scripts/compare_lammps.py`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dem::prelude::*;
use dem::scenes::lattice_pack;

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

fn bench_scene<D: WallDim>(c: &mut Criterion, group: &str, name: &str, counts: [usize; 3], rebuild: bool) {
    let mut g = c.benchmark_group(group);
    g.sample_size(10);
    for threads in [1, 2] {
        let pool = pool(threads);
        let mut sim = lattice_pack::<D>(counts, false).unwrap();
        let s = ContactSettings {
            rebuild_every_step: rebuild,
            record_forces: false,
            ..ContactSettings::default()
        };
        sim.stages.set_settings(s).unwrap();
        pool.install(|| sim.run(10)).unwrap();
        let n = sim.world.particles().len();
        g.throughput(Throughput::Elements(n as u64));
        let id = BenchmarkId::new(format!("{name}/{threads}t"), n);
        g.bench_function(id, |b| b.iter(|| pool.install(|| sim.step()).unwrap()));
    }
    g.finish();
}

fn dense_step(c: &mut Criterion) {
    bench_scene::<D3>(c, "dense_step", "3d", [25, 25, 16], false);
    bench_scene::<D3>(c, "dense_step", "3d", [50, 50, 40], false);
    bench_scene::<D2>(c, "dense_step", "2d", [100, 100, 1], false);
    bench_scene::<D2>(c, "dense_step", "2d", [400, 250, 1], false);
}

fn rebuild_every_step(c: &mut Criterion) {
    bench_scene::<D3>(c, "rebuild_every_step", "3d", [50, 50, 40], true);
    bench_scene::<D2>(c, "rebuild_every_step", "2d", [400, 250, 1], true);
}

criterion_group!(benches, dense_step, rebuild_every_step);
criterion_main!(benches);
