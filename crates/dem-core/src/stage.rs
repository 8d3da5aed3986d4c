//! Force stages: everything that produces forces on particles plugs into the cycle here.
//!
//! Particle contacts (dem-contact) are one stage; bonds, the zone forces of deformable blocks and
//! joint-fluid pressures will be others. Each stage adds its forces into shared buffers, reports
//! the stiffness it puts on each particle (for the time step), and keeps its own energy account.
//! Stages compose as tuples: `(contacts, springs)` is a stage, and `()` is the stage that does
//! nothing.

use crate::dim::{Dim, Vector};
use crate::error::StepError;
use crate::particles::Particles;
use crate::renumber::Renumbering;
use crate::timestep::StiffnessSums;

/// Force and moment accumulators, one entry per particle, zero before the stages add to them:
/// the cycle zeroes them, unless the first stage does it itself as it goes
/// ([`ForceStage::zeroes_forces`]). `moment` is empty when the scene has no rotation.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(bound = ""))]
pub struct ForceBuffers<D: Dim> {
    /// Force on each particle (N; 2D: per unit thickness).
    pub force: Vec<D::Vector>,
    /// Moment on each particle (N m), empty when rotation is off.
    pub moment: Vec<D::Angular>,
}

/// What an interaction puts on one of its bodies: a force and a moment (the term that
/// [`crate::shards`] sums per body).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct BodyLoad<D: Dim> {
    /// Force (N; 2D: per unit thickness).
    pub force: D::Vector,
    /// Moment (N m).
    pub moment: D::Angular,
}

impl<D: Dim> std::ops::AddAssign for BodyLoad<D> {
    fn add_assign(&mut self, o: Self) {
        self.force += o.force;
        self.moment += o.moment;
    }
}

impl<D: Dim> ForceBuffers<D> {
    /// Adds `loads` (one per particle) to the buffers, the moments only with `rotation`.
    pub fn add_loads(&mut self, loads: &[BodyLoad<D>], rotation: bool) {
        for (i, load) in loads.iter().enumerate() {
            self.force[i] += load.force;
            if rotation {
                self.moment[i] += load.moment;
            }
        }
    }

    /// Sizes the buffers for `n` particles and zeroes them, unless `zero` is false (the first
    /// stage then zeroes them itself).
    pub(crate) fn reset(&mut self, n: usize, rotation: bool, zero: bool) {
        self.force.resize(n, D::Vector::default());
        self.moment.resize(if rotation { n } else { 0 }, D::Angular::default());
        if !zero {
            return;
        }
        #[cfg(feature = "parallel")]
        if rayon::current_num_threads() > 1 && n >= 65536 {
            use rayon::prelude::*;
            self.force.par_chunks_mut(4096).for_each(D::Vector::fill_zero);
            self.moment.par_chunks_mut(4096).for_each(D::Angular::fill_zero);
            return;
        }
        D::Vector::fill_zero(&mut self.force);
        D::Angular::fill_zero(&mut self.moment);
    }
}

/// What a stage sees of the world during a step.
#[derive(Copy, Clone, Debug)]
pub struct StageContext<'a, D: Dim> {
    /// The particles at time t (velocities at t - dt/2 with leapfrog).
    pub particles: &'a Particles<D>,
    /// Time step (s).
    pub dt: f64,
    /// Number of steps already taken.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// False when the scene has no rotation: stages then write no moments.
    pub rotation: bool,
    /// True when the energy ledger is on: stages then keep their energy account.
    pub track_energy: bool,
    /// A bound on how far any particle has moved since the stages were last evaluated (m):
    /// the sum, over the position updates since, of the largest move in each. Infinite when
    /// unknown. A stage may skip checking its search structures while the bound stays small.
    pub moved: f64,
    /// The lane token when stages may use vector instructions
    /// ([`crate::WorldConfig::vector_lanes`] and a CPU that has them).
    pub lanes: Option<crate::lanes::Isa>,
    /// True when the force buffers still hold the last evaluation's values and this stage
    /// must overwrite them: set every entry (forces, and moments when `rotation`) to zero
    /// before adding to it. Only the first stage of a cycle can see true, and only when it
    /// says it zeroes ([`ForceStage::zeroes_forces`]).
    pub zero_forces: bool,
}

/// What a stage sees after the law of motion has moved the bodies
/// ([`ForceStage::after_motion`]).
#[derive(Copy, Clone, Debug)]
pub struct MotionContext<'a, D: Dim> {
    /// The particles at t + dt (velocities at t + dt/2 with leapfrog).
    pub particles: &'a Particles<D>,
    /// The step just taken (s).
    pub dt: f64,
    /// Steps taken, this one included.
    pub step: u64,
    /// Time (s) after the step.
    pub time: f64,
}

/// The velocities a stage drives ([`ForceStage::drive`]): a driven body moves over the step
/// at the velocity set along its fixed translational degrees of freedom (its free ones
/// follow the forces). The ledger books what the drive supplies as a boundary's work: the
/// kinetic energy it gives the body, and the stages' work on the fixed degrees of freedom
/// over the half-step before the change at the velocity before it.
pub struct Drive<'a, D: Dim> {
    pub(crate) velocity: &'a mut [D::Vector],
    pub(crate) fixity: &'a [crate::Fixity],
    /// The bodies driven this step, with their velocities before.
    pub(crate) changes: &'a mut Vec<(usize, D::Vector)>,
}

impl<D: Dim> Drive<'_, D> {
    /// Sets body `i`'s velocity along its fixed translational degrees of freedom to those
    /// components of `v` (m/s). Refused for a body the world does not have or a velocity
    /// that is not finite.
    pub fn set_velocity(&mut self, i: usize, v: D::Vector) -> Result<(), crate::InputError> {
        crate::finite_vector("driven velocity", v)?;
        let (Some(&old), Some(&fixity)) = (self.velocity.get(i), self.fixity.get(i)) else {
            return Err(crate::InputError::NoSuchParticle {
                index: i,
                count: self.velocity.len(),
            });
        };
        let mut new = old;
        for k in (0..D::DIM).filter(|&k| fixity.is_fixed(k)) {
            new.set(k, v.get(k));
        }
        if !self.changes.iter().any(|c| c.0 == i) {
            self.changes.push((i, old));
        }
        self.velocity[i] = new;
        Ok(())
    }
}

/// The energy account of a stage (J; 2D: per unit thickness).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StageEnergy {
    /// Elastic energy stored now (contact springs, bonds).
    pub strain: f64,
    /// Energy dissipated by friction (slip) so far.
    pub friction: f64,
    /// Energy dissipated by viscous dashpots so far.
    pub viscous: f64,
    /// Work done on the particles so far by boundaries the stage moves itself (moving walls).
    pub boundary_work: f64,
}

impl std::ops::Add for StageEnergy {
    type Output = StageEnergy;
    fn add(self, o: StageEnergy) -> StageEnergy {
        StageEnergy {
            strain: self.strain + o.strain,
            friction: self.friction + o.friction,
            viscous: self.viscous + o.viscous,
            boundary_work: self.boundary_work + o.boundary_work,
        }
    }
}

/// A source of forces in the calculation cycle.
pub trait ForceStage<D: Dim> {
    /// Adds this stage's forces (and moments, when `ctx.rotation`) at the current state; when
    /// `ctx.zero_forces`, zeroes the buffers first.
    fn accumulate(&mut self, ctx: &StageContext<'_, D>, out: &mut ForceBuffers<D>) -> Result<(), StepError>;

    /// Adds the stiffness this stage puts on each particle, translational (N/m) and rotational
    /// (N m/rad), and its dashpots' coefficients, summed over its interactions, for the
    /// critical time step ([`crate::critical_time_step`]). A stage that may create
    /// interactions later should count them too, so that the estimate is conservative. It may
    /// refresh its own search structures first (hence `&mut`), but must not change the forces
    /// it will produce.
    fn add_stiffness(&mut self, particles: &Particles<D>, sums: &mut StiffnessSums) {
        let _ = (particles, sums);
    }

    /// Sets the velocities of the bodies the stage drives (a servo-controlled block), once a
    /// step after its evaluation and before the law of motion ([`Drive`]); `dt` is the step
    /// under way (s). The default drives none.
    fn drive(&mut self, drive: &mut Drive<'_, D>, dt: f64) -> Result<(), StepError> {
        let _ = (drive, dt);
        Ok(())
    }

    /// Called once a step, after the bodies have moved, before the next evaluation: for what
    /// follows the motion (a field whose domains changed with it, a record of the bodies'
    /// paths). The default does nothing.
    fn after_motion(&mut self, ctx: &MotionContext<'_, D>) -> Result<(), StepError> {
        let _ = ctx;
        Ok(())
    }

    /// Advances the stage's own field (fluid pressures, temperatures) by `dt` with the bodies
    /// held where they are ([`crate::Simulation::advance_fields`]: steady flow on a frozen
    /// geometry). The default, for a stage without a field, does nothing.
    fn advance_field(&mut self, particles: &Particles<D>, dt: f64) -> Result<(), StepError> {
        let _ = (particles, dt);
        Ok(())
    }

    /// The largest stable time step of the stage's field (s), or `None` without a field (the
    /// default).
    fn field_time_step(&self, particles: &Particles<D>) -> Option<f64> {
        let _ = particles;
        None
    }

    /// The stage's energy account.
    fn energy(&self) -> StageEnergy {
        StageEnergy::default()
    }

    /// Adds to `out` the stage's named energy terms beyond [`StageEnergy`]'s four (energy
    /// released by breaking bonds, plastic work, fluid work; see
    /// [`crate::energy::EnergyTerm`]), each the running total the stage keeps. The ledger
    /// books them by kind at every step when it is on.
    fn energy_terms(&self, out: &mut Vec<crate::energy::EnergyTerm>) {
        let _ = out;
    }

    /// Sum over the stage's interactions of the force magnitude, counted once on each body it
    /// acts on (for the unbalanced-force ratio), or [`crate::InputError::NotRecorded`] when the
    /// stage is set not to keep its forces.
    fn force_magnitude_sum(&self) -> Result<f64, crate::InputError> {
        Ok(0.0)
    }

    /// Calls `each` with every interaction the stage put forces through at the last
    /// evaluation (its bodies, point, normal and force, at the particles' current positions),
    /// for measurement and output ([`crate::Interaction`]); the default lists none. Fails with
    /// [`crate::InputError::NotRecorded`] when the stage is set not to keep its forces.
    fn interactions(
        &self,
        particles: &Particles<D>,
        each: &mut dyn FnMut(crate::Interaction<D>),
    ) -> Result<(), crate::InputError> {
        let _ = (particles, each);
        Ok(())
    }

    /// Checks that a stage read from outside (a restart file) fits `particles`: every index in
    /// range, every table consistent.
    fn check_consistency(&self, particles: &Particles<D>) -> Result<(), crate::InputError> {
        let _ = particles;
        Ok(())
    }

    /// Whether the stage, when it comes first, zeroes the force buffers itself
    /// ([`StageContext::zero_forces`]): a stage that writes every particle's entries anyway
    /// can zero each just before, while it is in cache, and spare the cycle a pass over the
    /// buffers (and, on several threads, a parallel region). The default says no: the cycle
    /// zeroes them.
    fn zeroes_forces(&self) -> bool {
        false
    }

    /// Whether the stage follows a renumbering of the particles ([`ForceStage::renumber`]).
    /// The default says no, so a stage written before sorting existed is never handed
    /// indices it does not expect: the world refuses to sort with it.
    fn can_renumber(&self) -> bool {
        false
    }

    /// Moves every per-particle index the stage keeps (contact pairs, sprung particles, ...) to
    /// the particles' new indices, keeping every state. Called only when
    /// [`ForceStage::can_renumber`] says yes, before the next evaluation.
    fn renumber(&mut self, map: &Renumbering) {
        let _ = map;
    }
}

impl<D: Dim> ForceStage<D> for () {
    fn accumulate(&mut self, _: &StageContext<'_, D>, _: &mut ForceBuffers<D>) -> Result<(), StepError> {
        Ok(())
    }
    fn can_renumber(&self) -> bool {
        true
    }
}

macro_rules! tuple_stage {
    ($($name:ident),+) => {
        impl<D: Dim, $($name: ForceStage<D>),+> ForceStage<D> for ($($name,)+) {
            /// The members in order; only the first may be asked to zero the buffers.
            #[allow(non_snake_case, unused_assignments)]
            fn accumulate(&mut self, ctx: &StageContext<'_, D>, out: &mut ForceBuffers<D>) -> Result<(), StepError> {
                let ($($name,)+) = self;
                let mut ctx = *ctx;
                $(
                    $name.accumulate(&ctx, out)?;
                    ctx.zero_forces = false;
                )+
                Ok(())
            }
            fn zeroes_forces(&self) -> bool {
                self.0.zeroes_forces()
            }
            #[allow(non_snake_case)]
            fn drive(&mut self, drive: &mut Drive<'_, D>, dt: f64) -> Result<(), StepError> {
                let ($($name,)+) = self;
                $($name.drive(drive, dt)?;)+
                Ok(())
            }
            #[allow(non_snake_case)]
            fn after_motion(&mut self, ctx: &MotionContext<'_, D>) -> Result<(), StepError> {
                let ($($name,)+) = self;
                $($name.after_motion(ctx)?;)+
                Ok(())
            }
            #[allow(non_snake_case)]
            fn advance_field(&mut self, p: &Particles<D>, dt: f64) -> Result<(), StepError> {
                let ($($name,)+) = self;
                $($name.advance_field(p, dt)?;)+
                Ok(())
            }
            #[allow(non_snake_case)]
            fn field_time_step(&self, p: &Particles<D>) -> Option<f64> {
                let ($($name,)+) = self;
                [$($name.field_time_step(p)),+].into_iter().flatten().reduce(f64::min)
            }
            #[allow(non_snake_case)]
            fn add_stiffness(&mut self, p: &Particles<D>, sums: &mut StiffnessSums) {
                let ($($name,)+) = self;
                $($name.add_stiffness(p, sums);)+
            }
            #[allow(non_snake_case)]
            fn energy(&self) -> StageEnergy {
                let ($($name,)+) = self;
                StageEnergy::default() $(+ $name.energy())+
            }
            #[allow(non_snake_case)]
            fn energy_terms(&self, out: &mut Vec<crate::energy::EnergyTerm>) {
                let ($($name,)+) = self;
                $($name.energy_terms(out);)+
            }
            #[allow(non_snake_case)]
            fn force_magnitude_sum(&self) -> Result<f64, crate::InputError> {
                let ($($name,)+) = self;
                Ok(0.0 $(+ $name.force_magnitude_sum()?)+)
            }
            #[allow(non_snake_case)]
            fn interactions(
                &self,
                p: &Particles<D>,
                each: &mut dyn FnMut(crate::Interaction<D>),
            ) -> Result<(), crate::InputError> {
                let ($($name,)+) = self;
                $($name.interactions(p, each)?;)+
                Ok(())
            }
            #[allow(non_snake_case)]
            fn check_consistency(&self, p: &Particles<D>) -> Result<(), crate::InputError> {
                let ($($name,)+) = self;
                $($name.check_consistency(p)?;)+
                Ok(())
            }
            #[allow(non_snake_case)]
            fn can_renumber(&self) -> bool {
                let ($($name,)+) = self;
                true $(&& $name.can_renumber())+
            }
            #[allow(non_snake_case)]
            fn renumber(&mut self, map: &Renumbering) {
                let ($($name,)+) = self;
                $($name.renumber(map);)+
            }
        }
    };
}
tuple_stage!(A);
tuple_stage!(A, B);
tuple_stage!(A, B, C);
tuple_stage!(A, B, C, E);

impl<D: Dim, S: ForceStage<D> + ?Sized> ForceStage<D> for Box<S> {
    fn accumulate(&mut self, ctx: &StageContext<'_, D>, out: &mut ForceBuffers<D>) -> Result<(), StepError> {
        (**self).accumulate(ctx, out)
    }
    fn add_stiffness(&mut self, p: &Particles<D>, sums: &mut StiffnessSums) {
        (**self).add_stiffness(p, sums)
    }
    fn after_motion(&mut self, ctx: &MotionContext<'_, D>) -> Result<(), StepError> {
        (**self).after_motion(ctx)
    }
    fn advance_field(&mut self, p: &Particles<D>, dt: f64) -> Result<(), StepError> {
        (**self).advance_field(p, dt)
    }
    fn field_time_step(&self, p: &Particles<D>) -> Option<f64> {
        (**self).field_time_step(p)
    }
    fn energy(&self) -> StageEnergy {
        (**self).energy()
    }
    fn energy_terms(&self, out: &mut Vec<crate::energy::EnergyTerm>) {
        (**self).energy_terms(out)
    }
    fn force_magnitude_sum(&self) -> Result<f64, crate::InputError> {
        (**self).force_magnitude_sum()
    }
    fn interactions(
        &self,
        p: &Particles<D>,
        each: &mut dyn FnMut(crate::Interaction<D>),
    ) -> Result<(), crate::InputError> {
        (**self).interactions(p, each)
    }
    fn check_consistency(&self, p: &Particles<D>) -> Result<(), crate::InputError> {
        (**self).check_consistency(p)
    }
    fn zeroes_forces(&self) -> bool {
        (**self).zeroes_forces()
    }
    fn can_renumber(&self) -> bool {
        (**self).can_renumber()
    }
    fn renumber(&mut self, map: &Renumbering) {
        (**self).renumber(map)
    }
}
