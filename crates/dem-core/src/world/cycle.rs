//! The calculation cycle of a world: the time step, the force evaluation, the law of motion,
//! the guard and the ledger, then the hook after the motion.

use crate::dim::{Dim, Vector};
use crate::energy::{NamedSums, StepSums};
use crate::error::{InputError, StepError};
use crate::integrator::{integrate, verlet_drift, Integrator, Pass, PassColumns, PassParams};
use crate::lanes::Isa;
use crate::stage::{ForceStage, MotionContext, StageContext, StageEnergy};
use crate::timestep::{critical_time_step, TimeStep};

use super::World;

impl<D: Dim> World<D> {
    fn poison_on<T>(&mut self, r: Result<T, StepError>, estimate: Option<f64>) -> Result<T, StepError> {
        match r {
            // The integrator names the particle by index; the error names it by id.
            Err(StepError::NonFinite {
                step,
                particle,
                quantity,
                ..
            }) => {
                self.poisoned = Some(step);
                Err(StepError::NonFinite {
                    step,
                    particle: self.particles.id(particle),
                    quantity,
                    suggested_dt: estimate.unwrap_or(0.1 * self.dt),
                })
            }
            Err(
                e @ (StepError::EnergyGrowth { .. } | StepError::ExcessiveOverlap { .. } | StepError::Stage { .. }),
            ) => {
                self.poisoned = Some(self.step);
                Err(e)
            }
            other => other,
        }
    }

    /// The critical time step from the stiffness the stages report now, with the safety factor.
    pub fn estimate_time_step<S: ForceStage<D>>(&mut self, stages: &mut S) -> Option<f64> {
        self.stiffness.reset(self.particles.len());
        stages.add_stiffness(&self.particles, &mut self.stiffness);
        let p = &self.particles;
        critical_time_step(&p.mass, &p.inertia, &self.stiffness, self.config.rotation)
            .map(|dt| dt * self.config.safety_factor)
    }

    fn choose_time_step<S: ForceStage<D>>(&mut self, stages: &mut S) -> Result<Option<f64>, StepError> {
        match self.config.time_step {
            TimeStep::Auto => {
                let est = self.estimate_time_step(stages).ok_or(StepError::NoStiffness)?;
                self.dt = est;
                Ok(Some(est))
            }
            TimeStep::Fixed(dt) => {
                self.dt = dt;
                if self.step.is_multiple_of(self.config.time_step_check_interval) {
                    let est = self.estimate_time_step(stages);
                    if let Some(e) = est.filter(|&e| dt > e) {
                        return Err(StepError::TimeStepAboveEstimate {
                            step: self.step,
                            dt,
                            estimate: e,
                        });
                    }
                    return Ok(est);
                }
                Ok(None)
            }
            TimeStep::FixedUnchecked(dt) => {
                self.dt = dt;
                Ok(None)
            }
        }
    }

    /// Sets the time-step policy, refusing a fixed step above the current estimate.
    pub fn set_time_step<S: ForceStage<D>>(&mut self, ts: TimeStep, stages: &mut S) -> Result<(), InputError> {
        ts.validate()?;
        if let TimeStep::Fixed(dt) = ts {
            if let Some(e) = self.estimate_time_step(stages).filter(|&e| dt > e) {
                return Err(InputError::TimeStepAboveEstimate { dt, estimate: e });
            }
        }
        self.config.time_step = ts;
        if let Some(dt) = ts.fixed() {
            self.dt = dt;
        }
        self.integrator_ready = false;
        Ok(())
    }

    fn compute_forces<S: ForceStage<D>>(&mut self, stages: &mut S) -> Result<(), StepError> {
        let own = stages.zeroes_forces();
        self.forces.reset(self.particles.len(), self.config.rotation, !own);
        let ctx = StageContext {
            particles: &self.particles,
            dt: self.dt,
            step: self.step,
            time: self.time,
            rotation: self.config.rotation,
            track_energy: self.config.track_energy,
            moved: self.moved,
            lanes: self.lanes(),
            zero_forces: own,
        };
        let r = stages.accumulate(&ctx, &mut self.forces);
        self.moved = 0.0;
        r?;
        self.driven.clear();
        let mut drive = crate::Drive {
            velocity: &mut self.particles.velocity,
            fixity: &self.particles.fixity,
            changes: &mut self.driven,
        };
        stages.drive(&mut drive, self.dt)
    }

    fn pass_params(&self, pass: Pass) -> PassParams<D> {
        PassParams::<D> {
            dt: self.dt,
            gravity: self.config.gravity,
            alpha: self.config.local_damping,
            rotation: self.config.rotation,
            orientation: self.config.track_orientation,
            periodic: self.particles.periodic,
            pass,
            step: self.step,
            first: self.step == 0,
            lanes: self.lanes(),
        }
    }

    /// The lane token when the configuration asks for lanes and the CPU has them.
    fn lanes(&self) -> Option<Isa> {
        if self.config.vector_lanes {
            Isa::detect()
        } else {
            None
        }
    }

    /// The columns an integration pass reads and writes.
    fn columns(&mut self) -> PassColumns<'_, D> {
        let p = &mut self.particles;
        PassColumns::<D> {
            position: &mut p.position,
            velocity: &mut p.velocity,
            rotation: &mut p.rotation,
            angular_velocity: &mut p.angular_velocity,
            mass: &p.mass,
            inertia: &p.inertia,
            fixity: &p.fixity,
            force: &self.forces.force,
            moment: &self.forces.moment,
            applied_force: &self.applied_force,
            applied_moment: &self.applied_moment,
            previous: &mut self.previous,
            accel: &mut self.accel,
            angular_accel: &mut self.angular_accel,
        }
    }

    fn pass(&mut self, pass: Pass) -> Result<StepSums, StepError> {
        let prm = self.pass_params(pass);
        let track = self.config.track_energy;
        let cols = self.columns();
        let sums = if track {
            integrate::<D, true>(cols, &prm)
        } else {
            integrate::<D, false>(cols, &prm)
        }?;
        self.moved += sums.max_move2.sqrt();
        Ok(sums)
    }

    /// The step's sums with what the stages' drive supplied ([`crate::Drive`]): the pass
    /// booked the stages' force f on a driven body's fixed degrees of freedom at the new
    /// velocity v over both half-steps, the first of which it crossed at the old one, u (a
    /// term dt/2 f . (u - v)); and the drive gave it m (v^2 - u^2) / 2 of kinetic energy.
    /// Both are the supports' work, minus the stages' work on the fixed degrees of freedom.
    fn with_drive(&self, sums: &StepSums) -> StepSums {
        let mut sums = *sums;
        let p = &self.particles;
        for &(i, old) in &self.driven {
            let (new, m, f) = (p.velocity[i], p.mass[i], self.forces.force[i]);
            sums.stages_on_fixed.0 += 0.5 * self.dt * f.dot(old - new) - 0.5 * m * (new.dot(new) - old.dot(old));
        }
        sums
    }

    fn book<S: ForceStage<D>>(&mut self, sums: &StepSums, stages: &mut S) -> Result<(), StepError> {
        if !self.config.track_energy {
            return Ok(());
        }
        let stage: StageEnergy = stages.energy();
        self.energy_terms.clear();
        stages.energy_terms(&mut self.energy_terms);
        let sums = self.with_drive(sums);
        let r = self.ledger.book(&sums, stage, NamedSums::of(&self.energy_terms));
        let energy = r.kinetic_half_step + r.strain + r.named_stored;
        let budget = self.ledger.budget_half_step;
        let scale = self
            .ledger
            .budget_high_water
            .max(r.initial.abs())
            .max(f64::MIN_POSITIVE);
        let tol = self.config.energy_tolerance;
        if energy - budget > tol * scale {
            let suggested_dt = self.estimate_time_step(stages).unwrap_or(0.1 * self.dt);
            return Err(StepError::EnergyGrowth {
                step: self.step,
                energy,
                budget,
                tolerance: tol,
                suggested_dt,
            });
        }
        Ok(())
    }

    fn prepare_integrator<S: ForceStage<D>>(&mut self, stages: &mut S) -> Result<(), StepError> {
        let n = self.particles.len();
        match self.config.integrator {
            Integrator::Leapfrog => {}
            Integrator::PositionVerlet => {
                let dt = self.dt;
                self.previous_dt = dt;
                self.previous.clear();
                self.previous.extend(
                    self.particles
                        .position
                        .iter()
                        .zip(&self.particles.velocity)
                        .map(|(&x, &v)| x - v * dt),
                );
            }
            Integrator::VelocityVerlet => {
                self.accel.resize(n, D::Vector::ZERO);
                self.angular_accel.resize(n, D::Angular::ZERO);
                self.compute_forces(stages)?;
                let sums = self.pass(Pass::VerletStart)?;
                self.book(&sums, stages)?;
            }
        }
        self.integrator_ready = true;
        Ok(())
    }

    fn step_inner<S: ForceStage<D>>(&mut self, stages: &mut S) -> Result<(), StepError> {
        if !self.integrator_ready || self.previous_len_mismatch() {
            self.prepare_integrator(stages)?;
        }
        let sums = match self.config.integrator {
            Integrator::Leapfrog => {
                self.compute_forces(stages)?;
                self.pass(Pass::Leapfrog)?
            }
            Integrator::PositionVerlet => {
                self.compute_forces(stages)?;
                self.pass(Pass::PositionVerlet)?
            }

            Integrator::VelocityVerlet => {
                let prm = self.pass_params(Pass::VerletFinish);
                let moved = verlet_drift::<D>(self.columns(), &prm).sqrt();
                self.moved += moved;
                self.time += self.dt;
                self.step += 1;
                self.compute_forces(stages)?;
                let sums = self.pass(Pass::VerletFinish)?;
                self.book(&sums, stages)?;
                return self.after_motion(stages, self.step, self.time);
            }
        };
        self.book(&sums, stages)?;
        self.after_motion(stages, self.step + 1, self.time + self.dt)?;
        self.time += self.dt;
        self.step += 1;
        Ok(())
    }

    /// The stages' hook after the motion, with the step count and time of the state once this
    /// step is counted.
    fn after_motion<S: ForceStage<D>>(&mut self, stages: &mut S, step: u64, time: f64) -> Result<(), StepError> {
        let ctx = MotionContext {
            particles: &self.particles,
            dt: self.dt,
            step,
            time,
        };
        stages.after_motion(&ctx)
    }

    fn previous_len_mismatch(&self) -> bool {
        match self.config.integrator {
            Integrator::Leapfrog => false,
            Integrator::PositionVerlet => self.previous.len() != self.particles.len() || self.previous_dt != self.dt,
            Integrator::VelocityVerlet => self.accel.len() != self.particles.len(),
        }
    }

    /// One cycle with the given stages: time step, forces, law of motion, guard, ledger.
    pub fn step_with<S: ForceStage<D>>(&mut self, stages: &mut S) -> Result<(), StepError> {
        if let Some(step) = self.poisoned {
            return Err(StepError::Poisoned { step });
        }
        #[cfg(feature = "parallel")]
        let _awake = crate::awake::Awake::start(
            self.config.keep_threads_awake && crate::integrator::runs_in_parallel(self.particles.len()),
        );
        let every = self.config.sort_every;
        if every > 0 && self.step.is_multiple_of(every) {
            self.sort_particles(stages)?;
        }
        let estimate = self.choose_time_step(stages)?;
        let r = self.step_inner(stages);
        let estimate = if r.is_err() {
            self.estimate_time_step(stages)
        } else {
            estimate
        };
        self.poison_on(r, estimate)
    }
}
