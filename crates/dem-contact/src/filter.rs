//! Pair filters: which pairs the contact stage leaves to another stage.
//!
//! A smooth joint replaces the contact of the pairs it crosses, a bond model may replace it
//! on the pairs it joins, a user may switch contacts off between groups: the contact stage
//! asks its filter, at every neighbour-list build, whether each candidate pair (and each
//! particle-wall candidate) is claimed, and a claimed pair is never evaluated, so no pair is
//! counted twice (rapier's `PhysicsHooks::filter_contact_pair`, decided once per build rather
//! than at each step). The default filter, [`AllPairs`], claims nothing and costs nothing: the
//! stage skips the filtering pass for it at compile time ([`PairFilter::ACTIVE`]).
//!
//! A claim is read only at builds: whoever changes what a filter claims goes through
//! [`crate::ContactStage::filter_mut`], which makes the next evaluation build the list anew.
//! A pair that becomes claimed loses its contact state; one released starts afresh.

use dem_core::{Dim, FormatName, Particles};

/// Decides which pairs the contact stage leaves to another stage. Indices are the particles'
/// indices of the moment (they change when the particles are sorted; [`Particles::id`] gives
/// the id that stays).
pub trait PairFilter<D: Dim>: Send + Sync {
    /// False for a filter that never claims anything, so that the stage skips asking it.
    const ACTIVE: bool = true;

    /// Whether the pair of particles `i < j` is claimed.
    fn claims(&self, particles: &Particles<D>, i: usize, j: usize) -> bool;

    /// Whether the contact of particle `i` with wall `wall` is claimed (default: never).
    fn claims_wall(&self, particles: &Particles<D>, wall: usize, i: usize) -> bool {
        let _ = (particles, wall, i);
        false
    }
}

/// The filter that claims no pair: every candidate is the contact stage's.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AllPairs;

impl<D: Dim> PairFilter<D> for AllPairs {
    const ACTIVE: bool = false;

    #[inline]
    fn claims(&self, _: &Particles<D>, _: usize, _: usize) -> bool {
        false
    }
}

impl FormatName for AllPairs {
    fn format_name() -> String {
        "all-pairs".into()
    }
}
