//! A world together with the force stages that act on it, and the runs it offers.

use crate::dim::Dim;
use crate::energy::EnergyTerm;
use crate::error::{finite, positive, InputError, StepError};
use crate::stage::ForceStage;
use crate::timestep::TimeStep;

use super::{UnbalancedForce, World};

/// A world together with the force stages that act on it.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(serialize = "S: serde::Serialize", deserialize = "S: serde::Deserialize<'de>"))
)]
pub struct Simulation<D: Dim, S: ForceStage<D>> {
    /// Particle state and settings.
    pub world: World<D>,
    /// The force stages (contacts, springs, ...).
    pub stages: S,
}

impl<D: Dim, S: ForceStage<D>> Simulation<D, S> {
    /// Puts a world and its stages together.
    pub fn new(world: World<D>, stages: S) -> Self {
        Self { world, stages }
    }

    /// One step.
    pub fn step(&mut self) -> Result<(), StepError> {
        self.world.step_with(&mut self.stages)
    }

    /// Renumbers the particles into cell order now ([`World::sort_particles`]).
    pub fn sort_particles(&mut self) -> Result<bool, InputError> {
        self.world.sort_particles(&mut self.stages)
    }

    /// `n` steps.
    pub fn run(&mut self, n: u64) -> Result<(), StepError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Steps until the time reaches `t_end` within half a step; returns the steps taken.
    pub fn run_until(&mut self, t_end: f64) -> Result<u64, StepError> {
        finite("end time", t_end)?;
        let start = self.world.step;
        while self.world.time + 0.5 * self.world.dt.max(0.0) < t_end {
            self.step()?;
        }
        Ok(self.world.step - start)
    }

    /// Steps until the mean unbalanced-force ratio is at most `ratio` (checked every
    /// `check_every` steps), like PFC's `model solve ratio`. Returns the steps taken, or
    /// [`StepError::NotConverged`] after `max_steps`.
    pub fn solve_ratio(&mut self, ratio: f64, check_every: u64, max_steps: u64) -> Result<u64, StepError> {
        positive("target ratio", ratio)?;
        let check_every = check_every.max(1);
        let mut taken = 0;
        let mut last = f64::INFINITY;
        while taken < max_steps {
            self.step()?;
            taken += 1;
            if taken.is_multiple_of(check_every) {
                last = self.world.unbalanced_force_ratio(&self.stages)?.mean_ratio;
                if last <= ratio {
                    return Ok(taken);
                }
            }
        }
        Err(StepError::NotConverged {
            what: "unbalanced-force ratio",
            steps: taken,
            last,
        })
    }

    /// Sets the time-step policy (a fixed step above the current estimate is refused).
    pub fn set_time_step(&mut self, ts: TimeStep) -> Result<(), InputError> {
        self.world.set_time_step(ts, &mut self.stages)
    }

    /// The critical time-step estimate (safety factor included) from the stiffness present.
    pub fn estimate_time_step(&mut self) -> Option<f64> {
        self.world.estimate_time_step(&mut self.stages)
    }

    /// The unbalanced-force monitor ([`World::unbalanced_force_ratio`]).
    pub fn unbalanced_force_ratio(&self) -> Result<UnbalancedForce, InputError> {
        self.world.unbalanced_force_ratio(&self.stages)
    }

    /// Advances the stages' fields ([`ForceStage::advance_field`]) by `steps` steps of `dt`
    /// with the bodies held where they are, as for steady flow on a frozen geometry; the
    /// mechanical state, time and step count are left as they are. Refused when `dt` is not
    /// positive or exceeds a stage's stable field step ([`ForceStage::field_time_step`]).
    pub fn advance_fields(&mut self, steps: u64, dt: f64) -> Result<(), StepError> {
        positive("field time step", dt)?;
        if let Some(limit) = self.stages.field_time_step(&self.world.particles).filter(|&l| dt > l) {
            return Err(InputError::TimeStepAboveEstimate { dt, estimate: limit }.into());
        }
        for _ in 0..steps {
            self.stages.advance_field(&self.world.particles, dt)?;
        }
        Ok(())
    }

    /// The stages' named energy terms now ([`ForceStage::energy_terms`]), whose sums by kind
    /// the energy report holds.
    pub fn energy_terms(&self) -> Vec<EnergyTerm> {
        let mut terms = Vec::new();
        self.stages.energy_terms(&mut terms);
        terms
    }
}
