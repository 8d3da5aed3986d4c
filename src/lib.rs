//! # dem: explicit discrete element method for rock engineering and granular mechanics
//!
//! A thin facade over the workspace crates:
//!
//! * [`core`] (dem-core): particle state, integrators, time step, damping, energy ledger and
//!   the calculation cycle, generic over 2D ([`D2`]) and 3D ([`D3`]);
//! * [`contact`] (dem-contact): broad phase, contact geometry, walls and contact laws;
//! * [`bonded`] (dem-bonded): bonds (the parallel bond), smooth joints, their laws and breaks;
//! * [`joints`] (dem-joints): joints and joint sets, and the analytic strength and modulus of
//!   jointed rock;
//! * [`lab`] (dem-lab): packings, material genesis and virtual laboratory tests;
//! * [`blocky`] (dem-blocky): UDEC-style rigid polygon blocks (rounded corners, corner-edge
//!   contacts, block generation by joints) and their joint laws (Coulomb slip,
//!   Barton-Bandis, continuously yielding).
//!
//! Units, sign conventions and the meaning of every parameter are stated in [`core`].
//!
//! A sphere settling on a floor (the README's example):
//!
//! ```
//! use dem::prelude::*;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut world = World::new(WorldConfig::<D3> { gravity: DVec3::new(0.0, 0.0, -9.81), ..Default::default() })?;
//! world.add_particle(ParticleDesc::with_density(DVec3::new(0.0, 0.0, 0.2), 0.05, 2650.0))?;
//! let law = LinearParams::new(1e6, 5e5, 0.5)?.with_normal_damping(Dashpot::CriticalRatio(0.1))?;
//! let mut contacts = ContactStage::new(LinearLaw, PairTable::uniform(law));
//! contacts.add_wall(Wall3::plane(DVec3::ZERO, DVec3::Z)?, 0)?;
//! let mut sim = Simulation::new(world, contacts);
//! sim.solve_ratio(1e-5, 100, 1_000_000)?; // like PFC's `model solve ratio 1e-5`
//! let z = sim.world.particles().position()[0].z;
//! let weight = 2650.0 * D3::particle_volume(0.05) * 9.81;
//! assert!((0.05 - z - weight / 1e6).abs() < 1e-3 * weight / 1e6); // resting at the static overlap
//! # Ok(())
//! # }
//! ```

/// The README's code, compiled and run as doc tests so that its examples stay true.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

pub mod bench;
pub mod parallel;
#[cfg(feature = "plot")]
pub mod plot;
#[cfg(feature = "progress")]
pub mod progress;
#[cfg(feature = "serde")]
pub mod restart;
pub mod scenes;
#[cfg(feature = "vtk")]
pub mod vtk;

pub use dem_blocky as blocky;
pub use dem_bonded as bonded;
pub use dem_contact as contact;
pub use dem_core as core;
pub use dem_core::{
    Dim, Fixity, ForceStage, InputError, Integrator, ParticleDesc, Simulation, StepError, TimeStep, World, WorldConfig,
    D2, D3,
};
pub use dem_joints as joints;
pub use dem_lab as lab;

/// The names most scenes use.
pub mod prelude {
    pub use dem_contact::{
        ContactLaw, ContactSettings, ContactStage, Dashpot, ElasticMaterial, HertzMindlin, HertzParams, LinearLaw,
        LinearParams, PairTable, Wall2, Wall3, WallDim,
    };
    pub use dem_core::glam::{DVec2, DVec3};
    pub use dem_core::{
        AnchorSpring, AnchorSprings, Body, Dim, Fixity, ForceStage, InputError, Integrator, ParticleDesc, Periodic,
        Servo, Simulation, StepError, TimeStep, Vector, World, WorldConfig, D2, D3,
    };
}
