//! Interactions as stages list them for measurement and output.
//!
//! Every stage that puts forces between bodies (contacts, bonds, joints) can list them one by
//! one ([`crate::ForceStage::interactions`]), so that what reads forces (the average stress
//! of a sample, the force network in VTK files and plots) sees all of them, whichever stage
//! produced them: a bonded sample's stress includes its bonds.

use crate::dim::Dim;

/// One interaction between two bodies, at the last force evaluation.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Interaction<D: Dim> {
    /// The first body: a particle's index, or `None` when it is not a particle (a wall, a
    /// boundary).
    pub first: Option<usize>,
    /// The second body: a particle's index.
    pub second: usize,
    /// The point where the force acts (m).
    pub point: D::Vector,
    /// Unit normal, from the first body towards the second.
    pub normal: D::Vector,
    /// Force on the second body (N); the first receives its opposite.
    pub force: D::Vector,
}
