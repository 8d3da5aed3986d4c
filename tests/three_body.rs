//! A stage written outside the library with interactions of three bodies sums their forces
//! through dem-core's deterministic scatter (`dem::core::shards`), and gives the same bits on
//! one thread and on two: a sheet of 7200 discs joined by triangles that resist a change of
//! their area (a 3-body "zone"), shaken by random initial velocities.
#![cfg(feature = "parallel")]

#[path = "common/random.rs"]
mod random;

use dem::core::shards::{scatter, Shards};
use dem::core::{ForceBuffers, ForceStage, StageContext, StepError};
use dem::parallel::with_threads;
use dem::prelude::*;

/// Triangles of three particles, each pulling its area back to its rest area with stiffness
/// `k`: the force on a vertex is -k (A - A0) dA/dx.
struct AreaSprings {
    triangles: Vec<[u32; 3]>,
    rest: Vec<f64>,
    k: f64,
    shards: Shards,
    records: Vec<DVec2>,
}

fn area(x: [DVec2; 3]) -> f64 {
    0.5 * (x[1] - x[0]).perp_dot(x[2] - x[0])
}

impl ForceStage<D2> for AreaSprings {
    fn accumulate(&mut self, ctx: &StageContext<'_, D2>, out: &mut ForceBuffers<D2>) -> Result<(), StepError> {
        let p = ctx.particles.position();
        let tri = &self.triangles;
        if self.shards.built_for.is_none() {
            self.shards.build(tri.len(), |t| tri[t], p.len(), (0, p.len()))?;
        }
        let k = self.k;
        let eval = |t: usize, rest: &mut f64| {
            let x = tri[t].map(|i| p[i as usize]);
            let s = -k * (area(x) - *rest) * 0.5;
            // dA/dx of each vertex: half the opposite edge turned by -90 degrees.
            [0, 1, 2].map(|v| {
                let (b, c) = (x[(v + 1) % 3], x[(v + 2) % 3]);
                s * DVec2::new(b.y - c.y, c.x - b.x)
            })
        };
        scatter(
            &self.shards,
            |t| tri[t],
            &mut self.rest,
            eval,
            &mut self.records,
            &mut out.force,
        );
        Ok(())
    }
}

/// A 120 x 60 sheet of discs, two triangles per cell (each listed from its smallest vertex,
/// sorted), with seeded random velocities.
fn sheet() -> Simulation<D2, AreaSprings> {
    let (nx, ny) = (120u32, 60u32);
    let mut world = World::new(WorldConfig::<D2> {
        time_step: TimeStep::FixedUnchecked(1e-3),
        track_energy: false,
        rotation: false,
        ..WorldConfig::default()
    })
    .unwrap();
    let mut next = random::centred_uniform(0x2545f4914f6cdd1d);
    world
        .add_particles((0..nx * ny).map(|k| {
            let x = DVec2::new((k % nx) as f64, (k / nx) as f64);
            ParticleDesc::new(x, 0.3, 1.0).velocity(DVec2::new(next(), next()))
        }))
        .unwrap();
    let id = |i: u32, j: u32| j * nx + i;
    let mut triangles = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    triangles.sort();
    let x = world.particles().position();
    let rest = triangles.iter().map(|t| area(t.map(|i| x[i as usize]))).collect();
    let springs = AreaSprings {
        triangles,
        rest,
        k: 50.0,
        shards: Shards::default(),
        records: Vec::new(),
    };
    Simulation::new(world, springs)
}

fn positions_after(threads: usize, steps: u64) -> Vec<DVec2> {
    with_threads(threads, || {
        let mut sim = sheet();
        sim.run(steps).unwrap();
        assert!(sim.stages.shards.count() >= 2 && sim.stages.shards.crossings() > 100);
        sim.world.particles().position().to_vec()
    })
    .unwrap()
}

#[test]
fn three_body_sums_are_the_same_bits_on_one_and_two_threads() {
    let one = positions_after(1, 300);
    let two = positions_after(2, 300);
    let start = sheet();
    let moved = one
        .iter()
        .zip(start.world.particles().position())
        .filter(|(a, b)| (**a - **b).length() > 1e-3)
        .count();
    assert!(moved > 7000, "the sheet moved: {moved}");
    assert!(one
        .iter()
        .zip(&two)
        .all(|(a, b)| a.x.to_bits() == b.x.to_bits() && a.y.to_bits() == b.y.to_bits()));
}
