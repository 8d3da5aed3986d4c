//! # dem-lab: material genesis and virtual laboratory tests
//!
//! The laboratory of the workspace, apart from detection and laws (dem-contact) and from the
//! cycle (dem-core): seeded packings ([`packing`]), the biaxial test of a granular sample
//! ([`biaxial`]), silos and hoppers with Beverloo's law ([`silo`]). Bonded-rock genesis and
//! tests (UCS, Brazilian, triaxial) will join them here.

pub mod biaxial;
pub mod packing;
pub mod silo;

pub use biaxial::{Biaxial, BiaxialSpec, BiaxialState};
pub use silo::{beverloo_fit, Silo, SiloSpec};

use dem_core::glam::DVec2;
use dem_core::{InputError, ParticleDesc, StepError, World, WorldConfig, D2};
use packing::PackingError;
use thiserror::Error;

/// Why a lab test failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LabError {
    /// A parameter was refused.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The packing could not be made.
    #[error(transparent)]
    Packing(#[from] PackingError),
    /// A run stopped.
    #[error(transparent)]
    Step(#[from] StepError),
    /// Consolidation did not reach the confining stress.
    #[error("consolidation reached {reached} Pa of {target} Pa after {steps} steps")]
    NotConsolidated {
        /// Worst wall stress reached.
        reached: f64,
        /// Target.
        target: f64,
        /// Steps taken.
        steps: u64,
    },
}

/// A world of discs of density `density` at the placed centres and radii.
pub(crate) fn world_of(
    config: WorldConfig<D2>,
    placed: &[(DVec2, f64)],
    density: f64,
) -> Result<World<D2>, InputError> {
    let mut world = World::new(config)?;
    world.add_particles(placed.iter().map(|&(x, r)| ParticleDesc::with_density(x, r, density)))?;
    Ok(world)
}
