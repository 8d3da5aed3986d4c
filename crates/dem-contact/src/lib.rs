//! # dem-contact: contact detection and contact laws
//!
//! * Broad phase: a Verlet list over dem-core's cell grid with a skin, rebuilt only when a
//!   particle has moved more than half the skin ([`ContactStage`]); the O(n^2) reference is
//!   [`ContactStage::brute_force_contacts`].
//! * Geometry: disc-disc and sphere-sphere, particle-wall for lines, segments and polygons
//!   (2D), planes, triangles and meshes (3D) ([`Wall2`], [`Wall3`]).
//! * Laws: the [`ContactLaw`] trait with a per-contact `State`; [`LinearLaw`] (Cundall & Strack
//!   1979, PFC's linear model), [`RollingLinearLaw`] (PFC's rrlinear) and [`HertzMindlin`].
//!   Walls use the same law as particles.
//! * The contact table ([`ContactTable`]) keeps states contiguous and sorted by pair, and
//!   carries them over between neighbour-list builds.
//! * The kernel (`kernel` module) evaluates the pairs by shards of particles, on rayon's
//!   threads with the `parallel` feature, with the same bits on any number of threads; keep
//!   particles in spatial order (as a lattice is) so that few pairs cross between shards.
//!
//! Sign conventions and units are those of dem-core: the normal points from body 1 to body 2
//! and the law returns the force on body 2.

/// `serde::Serialize + DeserializeOwned` when this crate's `serde` feature is on (laws,
/// their parameters and states, walls), nothing otherwise. It mirrors `dem_core::MaybeSerde`
/// but follows this crate's feature: dem-core's can be on while this crate's is off (another
/// dependent asked for it), and then these types need not be serializable.
#[cfg(feature = "serde")]
pub trait MaybeSerde: serde::Serialize + serde::de::DeserializeOwned {}
#[cfg(feature = "serde")]
impl<T: serde::Serialize + serde::de::DeserializeOwned> MaybeSerde for T {}
/// `serde::Serialize + DeserializeOwned` when this crate's `serde` feature is on.
#[cfg(not(feature = "serde"))]
pub trait MaybeSerde {}
#[cfg(not(feature = "serde"))]
impl<T> MaybeSerde for T {}

pub mod analytic;
pub mod boundary;
mod dashpot;
pub mod filter;
mod hertz;
mod kernel;
mod law;
mod linear;
pub mod measure;
mod pairs;
mod rolling;
mod stage;
mod table;
mod wall;
mod wall_pairs;

pub use boundary::Boundary;
pub use dashpot::Dashpot;
pub use dem_core::Servo;
pub use filter::{AllPairs, PairFilter};
pub use hertz::{ElasticMaterial, HertzMindlin, HertzParams};
pub use law::{
    touch_window, touch_window_lanes, update_shear_force, update_shear_force_lanes, ContactInput, ContactLanes,
    ContactLaw, ContactOutput, OutputLanes, Stiffness,
};
pub use linear::{LinearLaw, LinearParams, ShearForce};
pub use pairs::PairTable;
pub use rolling::{RollingLinearLaw, RollingParams, RollingState};
pub use stage::{ContactSettings, ContactStage, TouchingPairs};
pub use table::{ContactTable, ForceRecord, UNKNOWN_VELOCITY};
pub use wall::{wall_distance, Wall2, Wall3, WallDim};
