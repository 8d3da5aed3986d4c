//! The cell grid finds exactly the pairs the O(n^2) reference finds, on thousands of random
//! polydisperse configurations in 2D and 3D: size ratios up to 100, and centres snapped to a
//! lattice whose spacing divides the cell size, so that many lie exactly on cell boundaries;
//! with and without periodic axes (random subsets, periods down to the shortest allowed).

use dem::core::grid::{pairs_within_brute_force, CellGrid};
use dem::core::{Periodic, Vector};
use glam::{DVec2, DVec3};
use proptest::prelude::*;

mod common;

fn check<V: Vector>(points: &[V], radii: &[f64], margin: f64, periodic: &Periodic) -> Result<(), TestCaseError> {
    let rmax = radii.iter().copied().fold(0.0, f64::max);
    let points: Vec<V> = points.iter().map(|&x| periodic.wrap(x)).collect();
    let mut grid = CellGrid::new();
    grid.build(&points, 2.0 * rmax + margin, periodic).unwrap();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    grid.pairs_within(&points, radii, margin, &mut a);
    pairs_within_brute_force(&points, radii, margin, periodic, &mut b);
    prop_assert_eq!(a, b);
    Ok(())
}

/// Radii log-uniform over [r_min, 100 r_min] (ratio up to 100), centres either continuous or
/// snapped to multiples of the largest diameter / 4 (many exactly on cell faces).
fn config(dim: usize) -> impl Strategy<Value = (Vec<[f64; 3]>, Vec<f64>, f64, Periodic)> {
    let shape = (
        2usize..80,
        1.0f64..100.0,
        any::<bool>(),
        0.0f64..0.5,
        0u8..8,
        0.0f64..1.0,
    );
    shape.prop_flat_map(move |(n, ratio, snap, margin, axes, stretch)| {
        let coords = prop::collection::vec(prop::array::uniform3(0.0f64..1.0), n);
        let radii = prop::collection::vec(0.0f64..1.0, n);
        (coords, radii).prop_map(move |(c, u)| {
            let rmin = 0.01;
            let radii: Vec<f64> = u.iter().map(|u| rmin * ratio.powf(*u)).collect();
            let rmax = radii.iter().copied().fold(0.0, f64::max);
            let cell = 2.0 * rmax + margin * rmax;
            // A box a few cells wide, so pairs are common.
            let side = cell * (n as f64).powf(1.0 / dim as f64) * 0.7;
            let pts = c
                .iter()
                .map(|p| {
                    let mut q = [p[0] * side, p[1] * side, p[2] * side];
                    if snap {
                        for x in &mut q {
                            *x = (*x / (cell / 4.0)).round() * (cell / 4.0);
                        }
                    }
                    q
                })
                .collect();
            // Periods from three interaction ranges (the shortest allowed) up to the box and
            // beyond; the points are wrapped into them by `check`.
            let mut periodic = Periodic::NONE;
            for k in (0..dim).filter(|k| axes & (1 << k) != 0) {
                let length = (3.0 * cell).max(side * (0.5 + stretch));
                periodic = periodic.with_axis(k, 0.0, length).unwrap();
            }
            (pts, radii, margin * rmax, periodic)
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn grid_equals_brute_force_2d((pts, radii, margin, periodic) in config(2)) {
        let pts: Vec<DVec2> = pts.iter().map(|p| DVec2::new(p[0], p[1])).collect();
        check(&pts, &radii, margin, &periodic)?;
    }

    #[test]
    fn grid_equals_brute_force_3d((pts, radii, margin, periodic) in config(3)) {
        let pts: Vec<DVec3> = pts.iter().map(|p| DVec3::new(p[0], p[1], p[2])).collect();
        check(&pts, &radii, margin, &periodic)?;
    }
}

/// Heavy (release, `--ignored`): the contact stage's neighbour list, through a long dynamic
/// run of a polydisperse 3D pile (radius ratio 4) with many rebuilds, finds at every check
/// exactly the contacts that brute force finds at the same positions.
#[test]
#[ignore]
fn neighbour_list_matches_brute_force_through_a_long_run() {
    use dem::contact::Wall3;
    use dem::prelude::*;
    let mut world = World::new(WorldConfig::<D3> {
        gravity: DVec3::new(0.0, 0.0, -9.81),
        local_damping: 0.1,
        ..WorldConfig::default()
    })
    .unwrap();
    let mut descs = Vec::new();
    let mut seed = 7u64;
    let mut next = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..12 {
        for j in 0..12 {
            for k in 0..12 {
                let r = 0.0125 + 0.0375 * next().powi(3);
                let x = DVec3::new(0.1 * i as f64, 0.1 * j as f64, 0.1 + 0.1 * k as f64);
                descs.push(ParticleDesc::with_density(x, r, 2500.0).velocity(DVec3::new(
                    next() - 0.5,
                    next() - 0.5,
                    0.0,
                )));
            }
        }
    }
    world.add_particles(descs).unwrap();
    let mut stage = ContactStage::new(LinearLaw, PairTable::uniform(LinearParams::new(1e5, 5e4, 0.4).unwrap()));
    stage.add_wall(Wall3::plane(DVec3::ZERO, DVec3::Z).unwrap(), 0).unwrap();
    stage
        .add_wall(Wall3::plane(DVec3::new(-0.05, 0.0, 0.0), DVec3::X).unwrap(), 0)
        .unwrap();
    stage
        .add_wall(Wall3::plane(DVec3::new(1.15, 0.0, 0.0), -DVec3::X).unwrap(), 0)
        .unwrap();
    let mut sim = Simulation::new(world, stage);
    let mut checked = 0;
    for _ in 0..60 {
        sim.run(249).unwrap();
        checked += common::step_and_check_contacts(&mut sim);
    }
    assert!(sim.stages.rebuilds() > 20, "rebuilds: {}", sim.stages.rebuilds());
    assert!(checked > 10_000, "contacts checked: {checked}");
}
