//! The force buffers start each evaluation at zero whoever zeroes them: a contact stage
//! zeroes them itself when it comes first (`ForceStage::zeroes_forces`), the cycle does when
//! another stage comes first. Two contact stages then springs, the reverse order, and the sum
//! of each alone agree; a stage that zeroed out of turn (erasing the forces of those before
//! it) or a buffer left unzeroed (adding the last step's forces again) would part them.

use dem::prelude::*;

/// Four touching discs on a floor, overlapping, with springs pulling two of them.
fn world() -> World<D2> {
    let mut world = World::new(WorldConfig::<D2> {
        gravity: DVec2::new(0.0, -9.81),
        // Fixed, so that each stage alone runs with the combined scene's step.
        time_step: TimeStep::Fixed(1e-4),
        ..WorldConfig::default()
    })
    .unwrap();
    let discs = (0..4).map(|k| {
        let x = DVec2::new(0.1995 * k as f64, 0.0995 + 0.0001 * k as f64);
        ParticleDesc::with_density(x, 0.1, 2500.0).velocity(DVec2::new(0.1 * k as f64 - 0.15, 0.0))
    });
    world.add_particles(discs).unwrap();
    world
}

/// The discs' contacts with each other and with a floor (`side`: with a wall on the left).
fn contacts(side: bool) -> ContactStage<D2, LinearLaw> {
    let law = LinearParams::new(1e6, 4e5, 0.5).unwrap();
    let mut contacts = ContactStage::new(LinearLaw, PairTable::uniform(law));
    let wall = if side {
        Wall2::line(DVec2::new(-0.0995, 0.0), DVec2::X)
    } else {
        Wall2::line(DVec2::ZERO, DVec2::Y)
    };
    contacts.add_wall(wall.unwrap(), 0).unwrap();
    contacts
}

fn springs(world: &World<D2>) -> AnchorSprings<D2> {
    let mut springs = AnchorSprings::new();
    for (particle, anchor) in [(1, DVec2::new(0.2, 0.6)), (3, DVec2::new(1.0, 0.1))] {
        let spring = AnchorSpring {
            particle,
            anchor,
            stiffness: 2e4,
        };
        springs.add(spring, world.particles()).unwrap();
    }
    springs
}

fn close(a: DVec2, b: DVec2) -> bool {
    (a - b).length() <= 1e-12 * (1.0 + a.length().max(b.length()))
}

#[test]
fn contacts_first_or_last_give_the_same_forces() {
    assert!(
        contacts(false).zeroes_forces(),
        "a contact stage zeroes the buffers itself"
    );
    assert!(!springs(&world()).zeroes_forces());
    // First evaluation: the combined forces are the sum of each stage's alone.
    let mut alone_c = Simulation::new(world(), contacts(false));
    let mut alone_w = Simulation::new(world(), contacts(true));
    let mut alone_s = Simulation::new(world(), springs(&world()));
    let mut first = Simulation::new(world(), (contacts(false), contacts(true), springs(&world())));
    let mut last = Simulation::new(world(), (springs(&world()), contacts(true), contacts(false)));
    assert!(first.stages.zeroes_forces() && !last.stages.zeroes_forces());
    for sim in [
        &mut alone_c as &mut dyn Step,
        &mut alone_w,
        &mut alone_s,
        &mut first,
        &mut last,
    ] {
        sim.one();
    }
    let parts = [&alone_c, &alone_w].map(|s| &s.world.stage_forces().force);
    let sum: Vec<DVec2> = (0..4)
        .map(|i| parts[0][i] + parts[1][i] + alone_s.world.stage_forces().force[i])
        .collect();
    assert!(parts[0].iter().all(|f| f.length() > 1.0));
    assert!(
        (parts[1][0] - parts[0][0]).x > 100.0,
        "the side wall pushes the first disc"
    );
    for sim in [&first.world, &last.world] {
        let f = &sim.stage_forces().force;
        assert!(f.iter().zip(&sum).all(|(&a, &b)| close(a, b)), "{f:?} against {sum:?}");
    }
    // Then the two orders stay together step after step: each evaluation starts from zero.
    for _ in 0..200 {
        first.run(1).unwrap();
        last.run(1).unwrap();
        let (f, l) = (&first.world.stage_forces().force, &last.world.stage_forces().force);
        assert!(f.iter().zip(l).all(|(&a, &b)| close(a, b)), "{f:?} against {l:?}");
    }
    let (f, l) = (first.world.particles(), last.world.particles());
    assert!(f.position().iter().zip(l.position()).all(|(&a, &b)| close(a, b)));
    assert!(f.velocity().iter().any(|v| v.length() > 1e-3), "the discs moved");
}

/// One step of a simulation whatever its stages.
trait Step {
    fn one(&mut self);
}

impl<S: ForceStage<D2>> Step for Simulation<D2, S> {
    fn one(&mut self) {
        self.run(1).unwrap();
    }
}
