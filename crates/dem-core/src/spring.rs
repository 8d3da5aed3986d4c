//! Anchor springs: linear springs tying particles to fixed points, F = -k (x - x_anchor).
//!
//! The lecture's falling ball hangs on one. Each spring is a force stage term with stiffness k
//! on its particle's translation (no moment: it acts through the centre).

use crate::dim::{Dim, Vector};
use crate::error::{finite_vector, positive, InputError, StepError};
use crate::particles::Particles;
use crate::renumber::Renumbering;
use crate::stage::{ForceBuffers, ForceStage, StageContext, StageEnergy};
use crate::timestep::StiffnessSums;

/// One spring from a particle's centre to a fixed anchor point.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(bound = ""))]
pub struct AnchorSpring<D: Dim> {
    /// The particle.
    pub particle: usize,
    /// Anchor point (m): the particle's position at which the spring is unstretched.
    pub anchor: D::Vector,
    /// Stiffness (N/m), > 0.
    pub stiffness: f64,
}

/// A set of anchor springs: a force stage.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(bound = ""))]
pub struct AnchorSprings<D: Dim> {
    springs: Vec<AnchorSpring<D>>,
    strain: f64,
    magnitude: f64,
}

impl<D: Dim> AnchorSprings<D> {
    /// No springs.
    pub fn new() -> Self {
        Self {
            springs: Vec::new(),
            strain: 0.0,
            magnitude: 0.0,
        }
    }

    /// Adds a spring; `particles` is the set it will act on (for the index check).
    pub fn add(&mut self, spring: AnchorSpring<D>, particles: &Particles<D>) -> Result<(), InputError> {
        if spring.particle >= particles.len() {
            return Err(InputError::NoSuchParticle {
                index: spring.particle,
                count: particles.len(),
            });
        }
        finite_vector("spring anchor", spring.anchor)?;
        positive("spring stiffness", spring.stiffness)?;
        self.springs.push(spring);
        Ok(())
    }

    /// The springs.
    pub fn springs(&self) -> &[AnchorSpring<D>] {
        &self.springs
    }
}

impl<D: Dim> ForceStage<D> for AnchorSprings<D> {
    fn accumulate(&mut self, ctx: &StageContext<'_, D>, out: &mut ForceBuffers<D>) -> Result<(), StepError> {
        let x = ctx.particles.position();
        let (mut strain, mut magnitude) = (0.0, 0.0);
        for s in &self.springs {
            let stretch = x[s.particle] - s.anchor;
            out.force[s.particle] -= stretch * s.stiffness;
            strain += 0.5 * s.stiffness * stretch.norm_squared();
            magnitude += s.stiffness * stretch.norm();
        }
        self.strain = strain;
        self.magnitude = magnitude;
        Ok(())
    }

    fn add_stiffness(&mut self, _: &Particles<D>, sums: &mut StiffnessSums) {
        for s in &self.springs {
            sums.translational[s.particle] += s.stiffness;
        }
    }

    fn energy(&self) -> StageEnergy {
        StageEnergy {
            strain: self.strain,
            ..StageEnergy::default()
        }
    }

    fn force_magnitude_sum(&self) -> Result<f64, InputError> {
        Ok(self.magnitude)
    }

    fn check_consistency(&self, particles: &Particles<D>) -> Result<(), InputError> {
        for s in &self.springs {
            particles.check_index(s.particle)?;
            positive("spring stiffness", s.stiffness)?;
        }
        Ok(())
    }

    fn can_renumber(&self) -> bool {
        true
    }

    fn renumber(&mut self, map: &Renumbering) {
        for s in &mut self.springs {
            s.particle = map.new_index(s.particle as u32) as usize;
        }
    }
}
