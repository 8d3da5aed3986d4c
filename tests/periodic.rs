//! Periodic boundaries: a collision across the corner of a periodic box is the same collision
//! as in the middle of a box without periodicity (shifted by half a period), particles that
//! leave come back in on the other side, and the neighbour list sees pairs across the boundary.

use dem::prelude::*;

mod common;

const L: f64 = 10.0;

/// Two frictional, spinning spheres approaching each other diagonally at `a` and `b`.
fn pair(periodic: Periodic, a: DVec3, b: DVec3) -> Simulation<D3, ContactStage<D3, LinearLaw>> {
    // A small safety factor resolves the contact in some fifty steps.
    let config = WorldConfig::<D3> {
        safety_factor: 0.1,
        ..WorldConfig::default()
    };
    let mut world = World::new(config).unwrap();
    world.set_periodic(periodic).unwrap();
    let v = DVec3::new(1.0, 0.7, 0.0);
    world
        .add_particles([
            ParticleDesc::new(a, 0.5, 1.0)
                .velocity(v)
                .angular_velocity(DVec3::new(0.0, 0.0, 3.0)),
            ParticleDesc::new(b, 0.4, 0.5).velocity(-v),
        ])
        .unwrap();
    let law = LinearParams::new(1e5, 4e4, 0.3)
        .unwrap()
        .with_normal_damping(Dashpot::CriticalRatio(0.1))
        .unwrap();
    Simulation::new(world, ContactStage::new(LinearLaw, PairTable::uniform(law)))
}

#[test]
fn a_collision_across_the_corner_equals_the_same_collision_inside() {
    let periodic = Periodic::NONE
        .with_axis(0, 0.0, L)
        .unwrap()
        .with_axis(1, 0.0, L)
        .unwrap();
    let (a, b) = (DVec3::new(9.1, 9.5, 0.0), DVec3::new(0.2, 0.05, 0.1));
    let shift = DVec3::new(-0.5 * L, -0.5 * L, 0.0);
    let wrap = |x: DVec3| periodic.wrap(x);
    let mut across = pair(periodic, a, b);
    let mut inside = pair(Periodic::NONE, wrap(a + shift), wrap(b + shift));
    let mut touched = 0;
    for _ in 0..4000 {
        touched += common::step_and_check_contacts(&mut across);
        inside.step().unwrap();
    }
    assert!(touched > 20, "the spheres never met ({touched} contact steps)");
    let (p, q) = (across.world.particles(), inside.world.particles());
    for i in 0..2 {
        let back = p.periodic().minimum_image(q.position()[i] - shift - p.position()[i]);
        assert!(back.length() < 1e-9, "particle {i} is off by {back}");
        assert!((p.velocity()[i] - q.velocity()[i]).length() < 1e-9);
        assert!((p.angular_velocity()[i] - q.angular_velocity()[i]).length() < 1e-9);
        // Inside the box along the periodic axes.
        let x = p.position()[i];
        assert!((0.0..L).contains(&x.x) && (0.0..L).contains(&x.y), "{x}");
    }
    // Momentum is conserved through the contact across the boundary.
    let momentum = p.velocity()[0] * 1.0 + p.velocity()[1] * 0.5;
    assert!((momentum - DVec3::new(0.5, 0.35, 0.0)).length() < 1e-12, "{momentum}");
    // The spheres bounced: they now separate.
    assert!(p.separation(0, 1).dot(p.velocity()[1] - p.velocity()[0]) > 0.0);
}

#[test]
fn particles_wrap_and_positions_outside_are_refused_on_reload_checks() {
    let periodic = Periodic::NONE.with_axis(0, -1.0, 4.0).unwrap();
    let mut world = World::new(WorldConfig::<D2>::default()).unwrap();
    world.set_periodic(periodic).unwrap();
    world
        .add_particle(ParticleDesc::new(DVec2::new(2.9, 0.0), 0.1, 1.0).velocity(DVec2::new(1.0, 0.0)))
        .unwrap();
    // Added outside: wrapped in.
    world
        .add_particle(ParticleDesc::new(DVec2::new(7.5, 5.0), 0.1, 1.0))
        .unwrap();
    assert_eq!(world.particles().position()[1], DVec2::new(-0.5, 5.0));
    let mut sim = Simulation::new(world, ());
    sim.set_time_step(TimeStep::Fixed(0.01)).unwrap();
    sim.run(20).unwrap(); // 0.2 m: crosses x = 3 and re-enters at x = -1
    let x = sim.world.particles().position()[0].x;
    assert!((x - (-0.9)).abs() < 1e-12, "{x}");
    assert!(sim.world.check_consistency().is_ok());
    assert!(Periodic::NONE.with_axis(0, 0.0, -1.0).is_err());
    let mut w3 = World::new(WorldConfig::<D2>::default()).unwrap();
    let z = Periodic::NONE.with_axis(2, 0.0, 1.0).unwrap();
    assert!(w3.set_periodic(z).is_err(), "a z period in 2D is refused");
}
