//! Renumbering a world's particles (into cell order, or by any permutation), with every
//! column, the integrator's state and the stages' per-particle data.

use crate::dim::Dim;
use crate::error::InputError;
use crate::renumber::Renumbering;
use crate::stage::ForceStage;

use super::World;

impl<D: Dim> World<D> {
    /// Renumbers the particles into cell order now (cells of side the largest diameter; see
    /// [`crate::Renumbering`]), moving every particle column, the integrator's state and the
    /// stages' per-particle data with them. Returns whether any index changed; particles
    /// already in order are left as they are. Refused, with nothing changed, when a stage
    /// cannot follow ([`ForceStage::can_renumber`]).
    pub fn sort_particles<S: ForceStage<D>>(&mut self, stages: &mut S) -> Result<bool, InputError> {
        if !stages.can_renumber() {
            return Err(InputError::CannotRenumber);
        }
        let p = &self.particles;
        let rmax = p.max_radius();
        if p.len() < 2 || rmax == 0.0 {
            return Ok(false); // nothing to sort, or point bodies only: no contacts to keep near
        }
        let map = Renumbering::by_cell(&p.position, 2.0 * rmax, &p.periodic)?;
        if map.is_identity() {
            return Ok(false);
        }
        self.move_particles(&map, stages);
        Ok(true)
    }

    /// Moves the particle at index `i` to `map.new_index(i)`, with every particle column, the
    /// integrator's state and the stages' per-particle data; ids go with their particles.
    /// Refused, with nothing changed, for a map of another number of particles or when a
    /// stage cannot follow ([`ForceStage::can_renumber`]).
    pub fn renumber<S: ForceStage<D>>(&mut self, map: &Renumbering, stages: &mut S) -> Result<(), InputError> {
        if !stages.can_renumber() {
            return Err(InputError::CannotRenumber);
        }
        if map.len() != self.particles.len() {
            return Err(InputError::InvalidShape {
                what: "renumbering",
                detail: format!("{} indices for {} particles", map.len(), self.particles.len()),
            });
        }
        self.move_particles(map, stages);
        Ok(())
    }

    /// [`World::renumber`] after its checks.
    fn move_particles<S: ForceStage<D>>(&mut self, map: &Renumbering, stages: &mut S) {
        self.particles.renumber(map);
        map.apply(&mut self.applied_force);
        map.apply(&mut self.applied_moment);
        map.apply(&mut self.forces.force);
        map.apply(&mut self.forces.moment);
        map.apply(&mut self.previous);
        map.apply(&mut self.accel);
        map.apply(&mut self.angular_accel);
        stages.renumber(map);
    }
}
