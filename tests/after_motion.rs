//! A stage written outside the library follows the motion and keeps a field of its own:
//! after every step it records how far each disc moved (its hook sees the new positions, the
//! step and the time), and its heat-conduction field along a chain of discs is advanced alone,
//! the bodies frozen, to the steady linear profile between two fixed temperatures.

use dem::core::{ForceBuffers, ForceStage, MotionContext, Particles, StageContext, StepError};
use dem::prelude::*;

/// Path lengths of the discs, and a temperature on each disc conducting to its neighbours in
/// the chain (explicit finite differences, conductance `g` between neighbours, heat capacity
/// `c` per disc, the two ends held fixed).
struct Follower {
    last: Vec<DVec2>,
    travelled: Vec<f64>,
    steps_seen: Vec<(u64, f64)>,
    temperature: Vec<f64>,
    g: f64,
    c: f64,
}

impl ForceStage<D2> for Follower {
    fn accumulate(&mut self, ctx: &StageContext<'_, D2>, _: &mut ForceBuffers<D2>) -> Result<(), StepError> {
        if self.last.is_empty() {
            self.last = ctx.particles.position().to_vec();
            self.travelled = vec![0.0; self.last.len()];
        }
        Ok(())
    }

    fn after_motion(&mut self, ctx: &MotionContext<'_, D2>) -> Result<(), StepError> {
        for (i, &x) in ctx.particles.position().iter().enumerate() {
            self.travelled[i] += (x - self.last[i]).length();
            self.last[i] = x;
        }
        self.steps_seen.push((ctx.step, ctx.time));
        Ok(())
    }

    fn advance_field(&mut self, _: &Particles<D2>, dt: f64) -> Result<(), StepError> {
        let t = &self.temperature;
        let n = t.len();
        let next: Vec<f64> = (0..n)
            .map(|i| {
                if i == 0 || i == n - 1 {
                    t[i]
                } else {
                    t[i] + dt * self.g / self.c * (t[i - 1] - 2.0 * t[i] + t[i + 1])
                }
            })
            .collect();
        self.temperature = next;
        Ok(())
    }

    /// The explicit scheme is stable for dt <= c / (2 g).
    fn field_time_step(&self, _: &Particles<D2>) -> Option<f64> {
        Some(0.5 * self.c / self.g)
    }
}

fn scene() -> Simulation<D2, Follower> {
    let mut world = World::new(WorldConfig::<D2> {
        time_step: TimeStep::Fixed(0.01),
        ..WorldConfig::default()
    })
    .unwrap();
    world
        .add_particles((0..11).map(|k| {
            ParticleDesc::new(DVec2::new(k as f64, 0.0), 0.4, 1.0).velocity(DVec2::new(0.0, 0.5 + 0.1 * k as f64))
        }))
        .unwrap();
    let mut temperature = vec![0.0; 11];
    temperature[0] = 100.0;
    let follower = Follower {
        last: Vec::new(),
        travelled: Vec::new(),
        steps_seen: Vec::new(),
        temperature,
        g: 2.0,
        c: 1.0,
    };
    Simulation::new(world, follower)
}

#[test]
fn the_hook_after_the_motion_sees_every_step() {
    for integrator in [
        Integrator::Leapfrog,
        Integrator::VelocityVerlet,
        Integrator::PositionVerlet,
    ] {
        the_hook_sees_every_step_with(integrator);
    }
}

fn the_hook_sees_every_step_with(integrator: Integrator) {
    let mut sim = scene();
    sim.world.set_integrator(integrator);
    sim.run(100).unwrap();
    let f = &sim.stages;
    assert_eq!(f.steps_seen.len(), 100);
    assert_eq!(f.steps_seen[0].0, 1);
    assert_eq!(f.steps_seen[99].0, 100);
    assert!((f.steps_seen[99].1 - sim.world.time()).abs() < 1e-15);
    for (k, &d) in f.travelled.iter().enumerate() {
        let exact = (0.5 + 0.1 * k as f64) * 1.0;
        assert!(
            (d - exact).abs() < 1e-12,
            "{integrator:?}, disc {k}: {d} against {exact}"
        );
    }
}

#[test]
fn a_field_advanced_alone_reaches_its_steady_state_with_the_bodies_frozen() {
    let mut sim = scene();
    sim.run(10).unwrap();
    let before = sim.world.particles().clone();
    let (step, time) = (sim.world.step_count(), sim.world.time());
    // Above the field's stable step: refused, nothing changed.
    assert!(sim.advance_fields(10, 0.3).is_err());
    assert_eq!(sim.stages.temperature[1], 0.0);
    sim.advance_fields(20_000, 0.2).unwrap();
    for (i, &t) in sim.stages.temperature.iter().enumerate() {
        let steady = 100.0 * (1.0 - i as f64 / 10.0);
        assert!((t - steady).abs() < 1e-9, "disc {i}: {t} against {steady}");
    }
    assert_eq!(sim.world.particles(), &before, "the bodies did not move");
    assert_eq!((sim.world.step_count(), sim.world.time()), (step, time));
}
