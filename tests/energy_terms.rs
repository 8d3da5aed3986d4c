//! A force stage written outside the library books an energy term of its own and the ledger
//! closes with it: a linear drag F = -c v on every particle (evaluated, as every stage force,
//! with the stored half-step velocity), whose dissipated energy the stage keeps under the name
//! "drag". The stage books the work of its force over each step in the ledger's half-step
//! form (the half of the step before t with v(t - dt/2), the half after it with
//! v(t + dt/2) once the next evaluation sees it), so the balance closes to round-off; the
//! same stage that leaves its term out leaves a closure error of the whole drag loss.

use dem::core::{EnergyKind, EnergyTerm, ForceBuffers, ForceStage, StageContext, StepError};
use dem::prelude::*;

/// Linear drag with coefficient `c` (N s/m), keeping the energy it dissipated.
struct Drag {
    c: f64,
    /// Whether the stage lists its term (the twin that does not shows what is at stake).
    lists_its_term: bool,
    dissipated: f64,
    /// Each particle's drag force at the last evaluation and that evaluation's time step,
    /// for the half of the step after it.
    last: Vec<DVec3>,
    last_dt: f64,
}

impl Drag {
    fn new(c: f64, lists_its_term: bool) -> Self {
        Self {
            c,
            lists_its_term,
            dissipated: 0.0,
            last: Vec::new(),
            last_dt: 0.0,
        }
    }
}

impl ForceStage<D3> for Drag {
    fn accumulate(&mut self, ctx: &StageContext<'_, D3>, out: &mut ForceBuffers<D3>) -> Result<(), StepError> {
        let v = ctx.particles.velocity();
        self.last.resize(v.len(), DVec3::ZERO);
        for (i, &vi) in v.iter().enumerate() {
            // The half of the last step after its evaluation, now that v(t + dt/2) is known,
            // and the half of this one before it.
            self.dissipated -= 0.5 * self.last_dt * self.last[i].dot(vi);
            let f = -self.c * vi;
            self.dissipated -= 0.5 * ctx.dt * f.dot(vi);
            self.last[i] = f;
            out.force[i] += f;
        }
        self.last_dt = ctx.dt;
        Ok(())
    }

    fn energy_terms(&self, out: &mut Vec<EnergyTerm>) {
        if self.lists_its_term {
            out.push(EnergyTerm {
                name: "drag",
                kind: EnergyKind::Dissipated,
                value: self.dissipated,
            });
        }
    }
}

/// Spheres thrown sideways under gravity, with drag and nothing else.
fn run(lists_its_term: bool) -> Simulation<D3, Drag> {
    let mut world = World::new(WorldConfig::<D3> {
        gravity: DVec3::new(0.0, 0.0, -9.81),
        time_step: TimeStep::Fixed(1e-3),
        ..WorldConfig::default()
    })
    .unwrap();
    for k in 0..5 {
        let x = DVec3::new(k as f64, 0.0, 10.0);
        let v = DVec3::new(3.0 + k as f64, -1.0, 2.0);
        world
            .add_particle(ParticleDesc::with_density(x, 0.1, 2000.0 + 300.0 * k as f64).velocity(v))
            .unwrap();
    }
    let mut sim = Simulation::new(world, Drag::new(3.0, lists_its_term));
    sim.run(3000).unwrap();
    sim
}

#[test]
fn a_stage_of_its_own_books_a_named_term_and_the_ledger_closes() {
    let sim = run(true);
    let e = sim.world.energy();
    let terms = sim.energy_terms();
    assert_eq!(terms.len(), 1);
    assert_eq!((terms[0].name, terms[0].kind), ("drag", EnergyKind::Dissipated));
    // The drag took a good part of the energy supplied.
    assert!(terms[0].value > 0.2 * e.work_gravity, "{terms:?} {e:?}");
    assert_eq!(e.named_dissipated, terms[0].value);
    assert_eq!((e.named_stored, e.named_work), (0.0, 0.0));
    assert!(
        e.relative_closure_error() < 1e-12,
        "closure {} of scale {}",
        e.closure_error,
        e.scale
    );
    assert!((e.budget() - (e.kinetic + e.strain)).abs() < 1e-12 * e.scale, "{e:?}");

    // Left out, the same loss is the closure error (less the loss booked before the ledger's
    // first balance, which its reference level took in: the first half step's).
    let twin = run(false);
    let t = twin.world.energy();
    assert!(twin.energy_terms().is_empty());
    let loss = terms[0].value;
    assert!(
        (t.closure_error + loss).abs() < 1e-4 * loss,
        "closure {} against the drag loss {loss}",
        t.closure_error
    );
}
