//! A stage written outside the library drives a body ([`ForceStage::drive`]): a fixed body
//! moved at v(t) = V sin(w t) pulls a free one through a linear spring. The free body follows
//! the exact forced response of the spring and mass, and the energy ledger closes with the
//! drive's work (the driven body's kinetic energy and the spring's work on it) booked as the
//! supports'.

use dem::core::{Drive, ForceBuffers, ForceStage, Particles, StageContext, StageEnergy, StepError, StiffnessSums};
use dem::prelude::*;

/// A spring of stiffness `k` (N/m) and rest length `rest` (m) between bodies 0 and 1, body 0
/// driven along x at `speed` sin(`omega` t) (m/s).
struct DrivenSpring {
    k: f64,
    rest: f64,
    speed: f64,
    omega: f64,
    stretch: f64,
    time: f64,
}

impl ForceStage<D2> for DrivenSpring {
    fn accumulate(&mut self, ctx: &StageContext<'_, D2>, out: &mut ForceBuffers<D2>) -> Result<(), StepError> {
        let x = ctx.particles.position();
        self.stretch = x[1].x - x[0].x - self.rest;
        self.time = ctx.time;
        let f = DVec2::new(self.k * self.stretch, 0.0);
        out.force[0] += f;
        out.force[1] -= f;
        Ok(())
    }

    /// The velocity over the step under way, at its middle.
    fn drive(&mut self, drive: &mut Drive<'_, D2>, dt: f64) -> Result<(), StepError> {
        let v = self.speed * (self.omega * (self.time + 0.5 * dt)).sin();
        drive.set_velocity(0, DVec2::new(v, 0.0))?;
        Ok(())
    }

    fn add_stiffness(&mut self, _: &Particles<D2>, sums: &mut StiffnessSums) {
        sums.translational[0] += self.k;
        sums.translational[1] += self.k;
    }

    fn energy(&self) -> StageEnergy {
        StageEnergy {
            strain: 0.5 * self.k * self.stretch * self.stretch,
            ..StageEnergy::default()
        }
    }
}

/// m = 1 kg on k = 100 N/m (w0 = 10 rad/s), the other end driven at V = 0.1 m/s, w = 3 rad/s
/// from rest: with a = V / w the driver is at a (1 - cos w t) and the free body's
/// displacement is y = a + B cos(w t) - (a + B) cos(w0 t), B = -a w0^2 / (w0^2 - w^2); after
/// 2 s at dt = 1e-4 s within 1e-4 of its amplitude, the ledger closed to 1e-6 (without the
/// drive's booking the growth guard stops the run at its first step). Out of range, the
/// drive is refused.
#[test]
fn a_driven_body_pulls_a_spring_as_the_exact_solution_and_the_ledger_closes() {
    let (k, m, speed, omega, dt) = (100.0, 1.0, 0.1, 3.0, 1e-4);
    let mut world = World::new(WorldConfig::<D2> {
        time_step: TimeStep::Fixed(dt),
        ..WorldConfig::default()
    })
    .unwrap();
    world
        .add_particle(ParticleDesc::point(DVec2::ZERO, m).fixity(Fixity::ALL))
        .unwrap();
    world
        .add_particle(ParticleDesc::point(DVec2::new(1.0, 0.0), m))
        .unwrap();
    let stage = DrivenSpring {
        k,
        rest: 1.0,
        speed,
        omega,
        stretch: 0.0,
        time: 0.0,
    };
    let mut sim = Simulation::new(world, stage);
    let steps = 20_000;
    sim.run(steps).unwrap();
    let t = steps as f64 * dt;
    let (w0, a) = ((k / m).sqrt(), speed / omega);
    let b = -a * w0 * w0 / (w0 * w0 - omega * omega);
    let exact = a + b * (omega * t).cos() - (a + b) * (w0 * t).cos();
    let y = sim.world.particles().position()[1].x - 1.0;
    assert!((y - exact).abs() < 1e-4 * b.abs(), "{y} {exact}");
    let e = sim.world.energy();
    assert!(e.relative_closure_error().abs() < 1e-6, "{e:?}");

    struct Astray;
    impl ForceStage<D2> for Astray {
        fn accumulate(&mut self, _: &StageContext<'_, D2>, _: &mut ForceBuffers<D2>) -> Result<(), StepError> {
            Ok(())
        }
        fn drive(&mut self, drive: &mut Drive<'_, D2>, _: f64) -> Result<(), StepError> {
            assert!(drive.set_velocity(0, DVec2::new(f64::NAN, 0.0)).is_err());
            drive.set_velocity(2, DVec2::ZERO)?;
            Ok(())
        }
    }
    let mut world = World::new(WorldConfig::<D2>::default()).unwrap();
    world
        .add_particle(ParticleDesc::point(DVec2::ZERO, m).fixity(Fixity::ALL))
        .unwrap();
    let mut sim = Simulation::new(world, Astray);
    sim.set_time_step(TimeStep::Fixed(dt)).unwrap();
    let e = sim.step().unwrap_err();
    assert!(e.to_string().contains('2'), "{e}");
}
