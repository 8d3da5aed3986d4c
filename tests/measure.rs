//! Measurement on configurations whose answers are exact: the pack scene's average stress
//! (lateral contacts all at the lattice overlap, vertical ones carrying the weight above),
//! the square lattice's fabric and porosity, and the fact that reading changes nothing.

use dem::contact::measure::{average_stress, coordination_number, fabric_tensor, porosity, Region};
use dem::prelude::*;
use dem::scenes::lattice_pack;

#[test]
fn pack_stress_fabric_and_coordination() {
    let (nx, ny) = (10usize, 6usize);
    let mut sim = lattice_pack::<D2>([nx, ny, 1], true).unwrap();
    sim.run(500).unwrap();
    let before = (sim.world.particles().clone(), sim.stages.particle_contacts().clone());
    let p = sim.world.particles();
    let volume = (nx * ny) as f64;
    let s = average_stress(&sim.stages, p, &Region::Whole { volume }).expect("forces recorded");
    // Lateral: every row has nx contacts (one across the periodic side) at overlap 0.001 with
    // k_n = 2e5, so force 200 N; the branch vectors add up to the period 0.999 nx.
    let sxx = -200.0 * 0.999 * (nx * ny) as f64 / volume;
    assert!(
        (s.x_axis.x - sxx).abs() < 1e-4 * sxx.abs(),
        "sxx {} vs {sxx}",
        s.x_axis.x
    );
    // Vertical: in each column the contact under layer k carries the weight of the ny - k
    // particles above it (m g = 1), over arms ~1 between centres, 0.5 at the floor.
    let per_column: f64 = (1..ny).map(|j| j as f64).sum::<f64>() + 0.5 * ny as f64;
    let syy = -(nx as f64) * per_column / volume;
    assert!(
        (s.y_axis.y - syy).abs() < 1e-3 * syy.abs(),
        "syy {} vs {syy}",
        s.y_axis.y
    );
    assert!(s.x_axis.y.abs() < 1e-9 && s.y_axis.x.abs() < 1e-9, "no shear: {s}");
    // Fabric: nx ny horizontal and nx (ny - 1) vertical particle contacts.
    let f = fabric_tensor(&sim.stages, p);
    let (h, v) = ((nx * ny) as f64, (nx * (ny - 1)) as f64);
    assert!(
        (f.x_axis.x - h / (h + v)).abs() < 1e-9 && (f.y_axis.y - v / (h + v)).abs() < 1e-9,
        "{f}"
    );
    assert!((coordination_number(&sim.stages, p) - (4.0 - 1.0 / ny as f64)).abs() < 1e-12);
    // Reading changed nothing.
    assert_eq!(sim.world.particles(), &before.0);
    assert_eq!(sim.stages.particle_contacts(), &before.1);
}

#[test]
fn porosity_of_a_square_lattice() {
    // Touching unit discs on a unit square lattice: solid fraction pi/4.
    let mut world = World::new(WorldConfig::<D2>::default()).unwrap();
    let n = 40;
    world
        .add_particles(
            (0..n * n).map(|k| ParticleDesc::new(DVec2::new((k % n) as f64 + 0.5, (k / n) as f64 + 0.5), 0.5, 1.0)),
        )
        .unwrap();
    let p = world.particles();
    let whole = porosity(p, &Region::Whole { volume: (n * n) as f64 });
    assert!((whole - (1.0 - std::f64::consts::PI / 4.0)).abs() < 1e-12);
    // A circle of radius 10 centred on a lattice node: within 1% of the lattice value.
    let ball = porosity(
        p,
        &Region::Ball {
            centre: DVec2::new(20.0, 20.0),
            radius: 10.0,
        },
    );
    assert!((ball - whole).abs() < 0.01, "{ball} vs {whole}");
    // One disc in a circle of the same radius and centre: no porosity.
    let one = porosity(
        p,
        &Region::Ball {
            centre: DVec2::new(0.5, 0.5),
            radius: 0.5,
        },
    );
    assert!(one.abs() < 1e-12, "{one}");
}
