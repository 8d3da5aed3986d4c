//! UDEC-style blocks (Cundall 1988; Hart, Cundall & Lemos 1988; Itasca's UDEC manual): a
//! rock mass as polygonal blocks separated by joints, 2D.
//!
//! - [`polygon`]: a block's outline (a simple polygon, convex or not), its area, centroid and
//!   polar moment of inertia.
//! - [`rounding`]: UDEC's corner rounding at a constant distance d from each corner, and the
//!   shortest edge it allows (2 d).
//! - [`block`]: a rigid block, one body of the world at its centroid (convex outlines; a
//!   concave region is cut into convex blocks).
//! - [`corner_contact`]: the narrow phase, corner-to-edge and corner-to-corner sub-contacts of
//!   two rounded blocks with their normals, gaps and lengths.
//! - [`sub_contacts`]: the sub-contacts carried from step to step, their search (a broad
//!   phase every half a skin of motion) and whose joint state each takes.
//! - [`stage`]: the block stage in the calculation cycle (the joint law, forces, time step,
//!   energy).
//! - [`cutting`]: block generation, a convex region cut by joints (dem-joints' joints, joint
//!   sets and fracture networks), dead ends kept as cracks or dropped.
//! - [`joint_law`]: the joint-law trait of block sub-contacts (stresses on a sub-contact's
//!   length from its displacement increments) and the linear Coulomb slip joint.
//! - [`barton_bandis`]: the Barton-Bandis joint (Bandis et al. 1983; Barton et al. 1985):
//!   hyperbolic normal closure, peak shear strength from JRC and JCS, their scale
//!   corrections, the mobilised JRC after Barton (1982); and as a joint law.
//! - [`continuously_yielding`]: the continuously yielding joint of Cundall & Hart (1984):
//!   stress-dependent stiffnesses, the shear increment that approaches the bounding strength,
//!   the friction that decays with plastic shear.
//! - [`factor_of_safety`]: a block system's factor of safety by strength reduction.
//! - Verification scenes: [`incline`] (a block sliding, held, toppling on an incline),
//!   [`direct_shear`] (two blocks sheared at constant normal load), [`slope`] (a jointed
//!   rock slope; its plane failure against limit equilibrium) and [`toppling`] (a row of
//!   columns against Goodman & Bray's limit equilibrium).
//!
//! A scene pays for the block stage only if it holds one (stages are a generic tuple); the
//! stage's cost grows with the blocks and their sub-contacts, not with the particles of
//! other stages, which it never reads (a block is a body of radius 0: the contact stage
//! passes it over).
//!
//! Units are SI (m, Pa, rad), compression positive and closure positive, as dem-core's docs
//! state them. Where a published formula is empirical in other units (MPa and mm in the
//! Barton-Bandis relations), the function converts at its boundary and says so.

pub mod barton_bandis;
pub mod block;
pub mod continuously_yielding;
pub mod corner_contact;
pub mod cutting;
pub mod direct_shear;
pub mod factor_of_safety;
pub mod incline;
pub mod joint_law;
pub mod polygon;
pub mod rounding;
pub mod slope;
pub mod stage;
pub mod sub_contacts;
pub mod toppling;

mod error;

pub use barton_bandis::{BartonBandis, BartonBandisJoint, BartonBandisParams, BartonBandisState};
pub use block::Block;
pub use continuously_yielding::{ContinuouslyYielding, ContinuouslyYieldingJoint, YieldingState};
pub use corner_contact::{CornerContact, Touching};
pub use error::BlockError;
pub use joint_law::{BlockJointLaw, CoulombParams, CoulombSlip, CoulombState, JointStress};
pub use polygon::Polygon;
pub use rounding::RoundedPolygon;
pub use stage::{BlockStage, SubContact};
