//! Bodies without a round shape (radius 0: a block's centroid, a gridpoint) live in the same
//! world as discs, moved by the same cycle, and the contact stage and the overlap check pass
//! them over; zero inertia is allowed where the rotations are fixed; masses can be set (density
//! scaling).

use dem::core::{AnchorSpring, AnchorSprings};
use dem::prelude::*;

fn linear() -> ContactStage<D2, LinearLaw> {
    ContactStage::new(LinearLaw, PairTable::uniform(LinearParams::new(1e5, 5e4, 0.5).unwrap()))
}

/// A gridpoint on an anchor spring sits where a disc falls onto a floor: the disc lands on the
/// floor, not on the gridpoint, which never feels it; the floor does not hold the gridpoint
/// (it hangs below it on its spring).
#[test]
fn the_contact_stage_passes_point_bodies_over() {
    let mut world = World::new(WorldConfig::<D2> {
        gravity: DVec2::new(0.0, -10.0),
        local_damping: 0.7,
        ..WorldConfig::default()
    })
    .unwrap();
    let disc = world
        .add_particle(ParticleDesc::new(DVec2::new(0.0, 0.3), 0.1, 1.0))
        .unwrap();
    // Inside the disc's path and on the floor's line: no overlap is reported.
    let point = world
        .add_particle(ParticleDesc::point(DVec2::new(0.0, 0.05), 2.0))
        .unwrap();
    assert_eq!(world.particles().radius()[point], 0.0);
    let mut floor = linear();
    floor.add_wall(Wall2::line(DVec2::ZERO, DVec2::Y).unwrap(), 0).unwrap();
    let mut springs = AnchorSprings::new();
    let spring = AnchorSpring {
        particle: point,
        anchor: DVec2::new(0.0, 0.05),
        stiffness: 2e3,
    };
    springs.add(spring, world.particles()).unwrap();
    let mut sim = Simulation::new(world, (floor, springs));
    sim.solve_ratio(1e-6, 100, 200_000).unwrap();
    let p = sim.world.particles();
    // The disc rests on the floor with the linear spring's overlap m g / kn.
    let rest = 0.1 - 1.0 * 10.0 / 1e5;
    assert!((p.position()[disc].y - rest).abs() < 1e-7, "{:?}", p.position()[disc]);
    // The gridpoint hangs on its spring alone: 0.05 - m g / k.
    let hang = 0.05 - 2.0 * 10.0 / 2e3;
    assert!((p.position()[point].y - hang).abs() < 1e-7, "{:?}", p.position()[point]);
    assert_eq!(sim.stages.0.particle_contacts().pairs().len(), 0);
    assert_eq!(sim.stages.0.wall_contacts().contact_count(), 1);
    // The point body is not on the rotation's books: its angular velocity stays zero.
    assert_eq!(p.angular_velocity()[point], 0.0);
}

/// Zero inertia only with every rotation fixed, at creation, when freed and when set.
#[test]
fn zero_inertia_only_with_the_rotations_fixed() {
    let x = DVec2::ZERO;
    assert!(ParticleDesc::<D2>::point(x, 1.0).validate().is_ok());
    let free = ParticleDesc::<D2>::point(x, 1.0).fixity(Fixity::FREE);
    assert!(matches!(free.validate(), Err(InputError::NotPositive { value, .. }) if value == 0.0));
    // A rigid block's centroid: inertia given, rotation free.
    assert!(free.inertia(0.5).validate().is_ok());
    let mut world = World::new(WorldConfig::<D2>::default()).unwrap();
    let i = world.add_particle(ParticleDesc::point(x, 1.0)).unwrap();
    let before = world.particles().clone();
    assert!(
        world.set_fixity(i, Fixity::FREE).is_err(),
        "freeing a body with no inertia"
    );
    assert!(world.set_mass(i, 2.0, 0.0).is_ok());
    let j = world
        .add_particle(ParticleDesc::new(DVec2::new(1.0, 0.0), 0.1, 1.0))
        .unwrap();
    let kept = world.particles().clone();
    assert!(world.set_mass(j, 2.0, 0.0).is_err(), "zero inertia with rotation free");
    assert!(world.set_mass(j, -1.0, 1.0).is_err());
    assert!(world.set_mass(j, f64::NAN, 1.0).is_err());
    assert_eq!(world.particles(), &kept, "refused edits change nothing");
    assert_eq!(before.mass()[i], 1.0);
    assert_eq!(world.particles().mass()[i], 2.0);
}

/// Density scaling: four times the masses doubles the critical time step, sqrt(m / k); a
/// point body's mass is untouched by the radius expansion.
#[test]
fn set_mass_scales_the_time_step_and_radius_expansion_skips_points() {
    let mut world = World::new(WorldConfig::<D2>::default()).unwrap();
    world
        .add_particles([
            ParticleDesc::new(DVec2::ZERO, 0.1, 1.0),
            ParticleDesc::new(DVec2::new(0.1995, 0.0), 0.1, 1.0),
        ])
        .unwrap();
    let point = world
        .add_particle(ParticleDesc::point(DVec2::new(5.0, 0.0), 3.0))
        .unwrap();
    let mut sim = Simulation::new(world, linear());
    let dt = sim.estimate_time_step().unwrap();
    for i in 0..2 {
        let inertia = 4.0 * sim.world.particles().inertia()[i];
        sim.world.set_mass(i, 4.0, inertia).unwrap();
    }
    let scaled = sim.estimate_time_step().unwrap();
    assert!((scaled / dt - 2.0).abs() < 1e-12, "{scaled} / {dt}");
    sim.world.scale_radii(1.5).unwrap();
    let p = sim.world.particles();
    assert_eq!((p.radius()[point], p.mass()[point]), (0.0, 3.0));
    assert_eq!(p.mass()[0], 4.0 * 2.25);
}
