//! Broad phase: the cell grid against the O(n^2) reference on random polydisperse discs and
//! spheres at a packing-like density. Throughput is particles per second: the grid's stays
//! roughly flat with n (~n work) while brute force falls as 1/n (~n^2 work).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dem::core::grid::{pairs_within_brute_force, CellGrid};
use dem::core::{Periodic, Vector};
use glam::{DVec2, DVec3};

/// Deterministic pseudo-random numbers in [0, 1) (SplitMix64).
fn uniform(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *seed;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

fn cloud<V: Vector>(n: usize, make: impl Fn(&mut u64) -> V) -> (Vec<V>, Vec<f64>) {
    let mut seed = n as u64;
    let pts = (0..n).map(|_| make(&mut seed)).collect();
    let radii = (0..n).map(|_| 0.4 + 0.2 * uniform(&mut seed)).collect();
    (pts, radii)
}

fn bench_dim<V: Vector>(c: &mut Criterion, name: &str, make: impl Fn(usize) -> (Vec<V>, Vec<f64>)) {
    let mut group = c.benchmark_group(format!("broad_phase_{name}"));
    group.sample_size(10);
    for &n in &[100usize, 1_000, 10_000, 100_000] {
        let (pts, radii) = make(n);
        group.throughput(Throughput::Elements(n as u64));
        let mut out = Vec::new();
        group.bench_with_input(BenchmarkId::new("cell_grid", n), &n, |b, _| {
            let mut grid = CellGrid::new();
            b.iter(|| {
                grid.build(&pts, 2.0 * 0.6 + 0.1, &Periodic::NONE).unwrap();
                grid.pairs_within(&pts, &radii, 0.1, &mut out);
                out.len()
            })
        });
        if n <= 10_000 {
            group.bench_with_input(BenchmarkId::new("brute_force", n), &n, |b, _| {
                b.iter(|| {
                    pairs_within_brute_force(&pts, &radii, 0.1, &Periodic::NONE, &mut out);
                    out.len()
                })
            });
        }
    }
    group.finish();
}

fn broad_phase(c: &mut Criterion) {
    bench_dim(c, "2d", |n| {
        let side = (n as f64).sqrt();
        cloud(n, |s| DVec2::new(uniform(s), uniform(s)) * side)
    });
    bench_dim(c, "3d", |n| {
        let side = (n as f64).cbrt();
        cloud(n, |s| DVec3::new(uniform(s), uniform(s), uniform(s)) * side)
    });
}

criterion_group!(benches, broad_phase);
criterion_main!(benches);
