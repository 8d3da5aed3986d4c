//! A stage written outside the library reports failures of its own interactions through the
//! error types (`StepError::Stage`, `InputError::Stage`), naming the stage, the interaction
//! and its bodies by id; the run stops with it and refuses to go on.

use dem::core::{ForceBuffers, ForceStage, StageContext};
use dem::prelude::*;

/// A stage whose one "zone" turns inside out at step 3.
struct Zones;

impl ForceStage<D2> for Zones {
    fn accumulate(&mut self, ctx: &StageContext<'_, D2>, _: &mut ForceBuffers<D2>) -> Result<(), StepError> {
        if ctx.step < 3 {
            return Ok(());
        }
        let ids: Vec<usize> = (0..3).map(|i| ctx.particles.id(i)).collect();
        Err(StepError::Stage {
            step: ctx.step,
            stage: "zones",
            item: format!("zone 4 (gridpoints {}, {}, {})", ids[0], ids[1], ids[2]),
            problem: "its area became negative (-2e-6 m^2)".into(),
            fix: "reduce the time step or the loading rate".into(),
        })
    }
}

/// The stage's check of a zone it is given.
fn add_zone(corners: [usize; 3]) -> Result<(), InputError> {
    if corners[0] == corners[1] || corners[1] == corners[2] || corners[0] == corners[2] {
        return Err(InputError::Stage {
            stage: "zones",
            item: format!("zone {corners:?}"),
            problem: "two corners are the same gridpoint".into(),
        });
    }
    Ok(())
}

#[test]
fn a_stage_of_its_own_stops_the_run_with_its_error() {
    let mut world = World::new(WorldConfig::<D2> {
        time_step: TimeStep::Fixed(1e-3),
        ..WorldConfig::default()
    })
    .unwrap();
    for k in 0..3 {
        world
            .add_particle(ParticleDesc::new(DVec2::new(k as f64, 0.0), 0.1, 1.0))
            .unwrap();
    }
    let mut sim = Simulation::new(world, Zones);
    let err = sim.run(10).unwrap_err();
    assert!(
        matches!(
            err,
            StepError::Stage {
                step: 3,
                stage: "zones",
                ..
            }
        ),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        "step 3: zones: zone 4 (gridpoints 0, 1, 2): its area became negative (-2e-6 m^2); reduce the \
         time step or the loading rate"
    );
    assert_eq!(sim.world.step_count(), 3, "the failing step was not taken");
    assert!(matches!(sim.step(), Err(StepError::Poisoned { step: 3 })));
    let refused = add_zone([1, 2, 1]).unwrap_err();
    assert_eq!(
        refused.to_string(),
        "zones: zone [1, 2, 1]: two corners are the same gridpoint"
    );
}
