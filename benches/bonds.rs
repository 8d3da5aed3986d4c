//! Bonds against contacts: one step of a square lattice of touching discs held by its
//! contacts only (linear law), and the same lattice held by parallel bonds only (one per
//! neighbour pair, as many as the touching contacts). Throughput is interactions per second
//! (criterion's elements/s: contact-steps or bond-steps), so that the two read side by side;
//! both include the same integration pass. One thread (the bond stage evaluates its table in
//! order).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dem::bonded::{BondStage, ParallelBond, ParallelBondParams};
use dem::prelude::*;

const R: f64 = 0.5e-3;

/// `side` x `side` discs overlapping their neighbours by 1e-4 of the diameter, held in place
/// (every pair keeps touching; forces are still evaluated and integrated every step).
fn lattice(side: usize) -> World<D2> {
    let mut world = World::new(WorldConfig::<D2>::default()).unwrap();
    let spacing = 2.0 * R * (1.0 - 1e-4);
    let discs = (0..side * side).map(|k| {
        let (i, j) = (k % side, k / side);
        ParticleDesc::<D2>::with_density(DVec2::new(i as f64 * spacing, j as f64 * spacing), R, 2650.0)
            .fixity(Fixity::all::<D2>())
    });
    world.add_particles(discs).unwrap();
    world
}

fn bonded_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("bonded_step");
    g.sample_size(10);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    for side in [100, 300] {
        let law = LinearParams::new(1e8, 1e8, 0.5).unwrap();
        let mut contacts = Simulation::new(lattice(side), ContactStage::new(LinearLaw, PairTable::uniform(law)));
        pool.install(|| contacts.run(5)).unwrap();
        let touching = side * (side - 1) * 2;
        g.throughput(Throughput::Elements(touching as u64));
        g.bench_function(BenchmarkId::new("contacts", touching), |b| {
            b.iter(|| pool.install(|| contacts.step()).unwrap())
        });

        let world = lattice(side);
        let p = ParallelBondParams::new(1.0, (1e14, 4e13), (1e12, 1e12)).unwrap();
        let mut bonds = BondStage::new(ParallelBond);
        let n = bonds.bond_all(world.particles(), |_, _| p).unwrap();
        assert_eq!(n, touching);
        let mut bonded = Simulation::new(world, bonds);
        pool.install(|| bonded.run(5)).unwrap();
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(BenchmarkId::new("bonds", n), |b| {
            b.iter(|| pool.install(|| bonded.step()).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bonded_step);
criterion_main!(benches);
