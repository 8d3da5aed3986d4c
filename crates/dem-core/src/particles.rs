//! Particle state as columns (struct of arrays), one whole vector per particle per quantity.

use crate::dim::{Dim, Vector};
use crate::error::{finite_vector, non_negative, positive, InputError};
use crate::periodic::Periodic;

/// Which degrees of freedom of a particle are fixed. A fixed degree of freedom keeps the velocity
/// it had when it was fixed (zero, or the prescribed velocity set before fixing it), whatever
/// the forces on it (PFC's `ball fix velocity`).
///
/// Bit `k` is degree of freedom `k`: translations `0..DIM` (x, y, z) first, then rotations
/// (`DIM` in 2D; `DIM..DIM + 3` in 3D).
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Fixity(pub u8);

impl Fixity {
    /// Every degree of freedom free.
    pub const FREE: Fixity = Fixity(0);
    /// Every degree of freedom fixed (in either dimension: bits beyond a particle's degrees of
    /// freedom are ignored).
    pub const ALL: Fixity = Fixity(0x3f);

    /// Every degree of freedom of dimension `D` fixed, exactly.
    pub fn all<D: Dim>() -> Fixity {
        Fixity((1 << (D::DIM + D::ANGULAR_DOF)) - 1)
    }

    /// True when degree of freedom `dof` is fixed.
    #[inline]
    pub fn is_fixed(self, dof: usize) -> bool {
        self.0 & (1 << dof) != 0
    }
    /// True when no degree of freedom is fixed.
    #[inline]
    pub fn is_free(self) -> bool {
        self.0 == 0
    }
    /// This fixity with degree of freedom `dof` fixed as well.
    pub fn with(self, dof: usize) -> Fixity {
        Fixity(self.0 | (1 << dof))
    }
    /// All translations fixed, rotations free.
    pub fn translations<D: Dim>() -> Fixity {
        Fixity((1 << D::DIM) - 1)
    }
    /// All rotations fixed, translations free.
    pub fn rotations<D: Dim>() -> Fixity {
        Fixity(((1 << D::ANGULAR_DOF) - 1) << D::DIM)
    }
}

/// Description of one particle to be added. Radius in m, mass in kg, moment of inertia in kg m^2
/// (2D: per unit thickness, about the out-of-plane axis).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct ParticleDesc<D: Dim> {
    /// Centre position (m).
    pub position: D::Vector,
    /// Initial velocity (m/s), at t = 0: the leapfrog's first kick is a half kick,
    /// v(dt/2) = v(0) + a(0) dt/2, after which the stored velocities are at half steps.
    pub velocity: D::Vector,
    /// Initial angular velocity (rad/s, counter-clockwise positive).
    pub angular_velocity: D::Angular,
    /// Radius (m), > 0 for a disc or sphere; 0 for a body without a round shape (a point
    /// body: a block's centroid, a gridpoint), which the contact stage and the overlap check
    /// pass over and whose forces come from other stages.
    pub radius: f64,
    /// Mass (kg), > 0.
    pub mass: f64,
    /// Moment of inertia (kg m^2), > 0; 0 only when every rotational degree of freedom is
    /// fixed. Defaults to a solid disc (m r^2 / 2) or sphere (2 m r^2 / 5).
    pub inertia: f64,
    /// Material id, an index into the contact law's parameter table.
    pub material: u32,
    /// Fixed degrees of freedom.
    pub fixity: Fixity,
}

impl<D: Dim> ParticleDesc<D> {
    /// A solid particle at rest with the given centre, radius and mass, material 0.
    pub fn new(position: D::Vector, radius: f64, mass: f64) -> Self {
        Self {
            position,
            velocity: D::Vector::ZERO,
            angular_velocity: D::Angular::ZERO,
            radius,
            mass,
            inertia: D::SOLID_INERTIA_FACTOR * mass * radius * radius,
            material: 0,
            fixity: Fixity::FREE,
        }
    }
    /// A point body of mass `mass` at `position`: no round shape (radius 0), no inertia and
    /// its rotation fixed, as a deformable block's gridpoint. A rigid block is a point body
    /// given its polar moment of inertia and its rotation freed
    /// (`.inertia(i).fixity(Fixity::FREE)`).
    pub fn point(position: D::Vector, mass: f64) -> Self {
        Self {
            inertia: 0.0,
            fixity: Fixity::rotations::<D>(),
            ..Self::new(position, 0.0, mass)
        }
    }
    /// Whether it has a round shape (radius > 0) that contacts act on.
    pub fn is_round(&self) -> bool {
        self.radius > 0.0
    }
    /// A solid particle of density `density` (kg/m^3; 2D: per unit thickness).
    pub fn with_density(position: D::Vector, radius: f64, density: f64) -> Self {
        Self::new(position, radius, density * D::particle_volume(radius))
    }
    /// Sets the initial velocity.
    pub fn velocity(mut self, v: D::Vector) -> Self {
        self.velocity = v;
        self
    }
    /// Sets the initial angular velocity.
    pub fn angular_velocity(mut self, w: D::Angular) -> Self {
        self.angular_velocity = w;
        self
    }
    /// Sets the material id.
    pub fn material(mut self, id: u32) -> Self {
        self.material = id;
        self
    }
    /// Sets the fixed degrees of freedom.
    pub fn fixity(mut self, f: Fixity) -> Self {
        self.fixity = f;
        self
    }
    /// Sets the moment of inertia.
    pub fn inertia(mut self, i: f64) -> Self {
        self.inertia = i;
        self
    }

    /// Checks every value; the particle is not stored anywhere yet.
    pub fn validate(&self) -> Result<(), InputError> {
        finite_vector("particle position", self.position)?;
        finite_vector("particle velocity", self.velocity)?;
        finite_vector("particle angular velocity", self.angular_velocity)?;
        non_negative("particle radius", self.radius)?;
        positive("particle mass", self.mass)?;
        check_inertia::<D>(self.inertia, self.fixity)
    }
}

/// A moment of inertia (kg m^2): > 0, or 0 when every rotational degree of freedom is fixed.
pub(crate) fn check_inertia<D: Dim>(inertia: f64, fixity: Fixity) -> Result<(), InputError> {
    let rotations = Fixity::rotations::<D>().0;
    if inertia == 0.0 && fixity.0 & rotations == rotations {
        return Ok(());
    }
    positive("particle moment of inertia (0 only with every rotation fixed)", inertia)?;
    Ok(())
}

/// The particles of a scene as columns. Index `i` of every column belongs to particle `i`.
///
/// Columns are read through slices; they change only through [`crate::World`]'s validated
/// setters and the integrator, so a rejected call leaves them as they were.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(bound = ""))]
pub struct Particles<D: Dim> {
    pub(crate) position: Vec<D::Vector>,
    pub(crate) velocity: Vec<D::Vector>,
    pub(crate) rotation: Vec<D::Rotation>,
    pub(crate) angular_velocity: Vec<D::Angular>,
    pub(crate) radius: Vec<f64>,
    pub(crate) mass: Vec<f64>,
    pub(crate) inertia: Vec<f64>,
    pub(crate) fixity: Vec<Fixity>,
    pub(crate) material: Vec<u32>,
    /// The periodic axes of the space the positions live in.
    pub(crate) periodic: Periodic,
    /// Counts edits other than the integrator's motion (particles added, moved by hand,
    /// resized, renumbered), so that search structures know when to rebuild.
    pub(crate) revision: u64,
    /// `id[i]`: the id of the particle at index `i` (its index when it was added). Empty
    /// while the particles have never been renumbered, when ids and indices are equal.
    #[cfg_attr(feature = "serde", serde(default))]
    pub(crate) id: Vec<u32>,
    /// `index_of[id]`: the index of particle `id`; empty with `id`.
    #[cfg_attr(feature = "serde", serde(default))]
    pub(crate) index_of: Vec<u32>,
}

impl<D: Dim> Particles<D> {
    /// Number of particles.
    #[inline]
    pub fn len(&self) -> usize {
        self.position.len()
    }
    /// True when there are no particles.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
    /// Centre positions (m).
    #[inline]
    pub fn position(&self) -> &[D::Vector] {
        &self.position
    }
    /// Velocities (m/s). With the leapfrog and position-Verlet integrators these are the
    /// velocities half a step behind the positions (t - dt/2); with velocity Verlet, at t.
    #[inline]
    pub fn velocity(&self) -> &[D::Vector] {
        &self.velocity
    }
    /// Orientations.
    #[inline]
    pub fn rotation(&self) -> &[D::Rotation] {
        &self.rotation
    }
    /// Angular velocities (rad/s), at the same time level as [`Self::velocity`].
    #[inline]
    pub fn angular_velocity(&self) -> &[D::Angular] {
        &self.angular_velocity
    }
    /// Radii (m).
    #[inline]
    pub fn radius(&self) -> &[f64] {
        &self.radius
    }
    /// Masses (kg).
    #[inline]
    pub fn mass(&self) -> &[f64] {
        &self.mass
    }
    /// Moments of inertia (kg m^2).
    #[inline]
    pub fn inertia(&self) -> &[f64] {
        &self.inertia
    }
    /// Fixed degrees of freedom.
    #[inline]
    pub fn fixity(&self) -> &[Fixity] {
        &self.fixity
    }
    /// Material ids.
    #[inline]
    pub fn material(&self) -> &[u32] {
        &self.material
    }
    /// A number that changes whenever particles are added, moved by hand or resized (not when
    /// the integrator moves them): a neighbour list built at another revision is stale.
    #[inline]
    pub fn revision(&self) -> u64 {
        self.revision
    }
    /// The periodic axes (see [`crate::periodic`]); positions lie inside their box.
    #[inline]
    pub fn periodic(&self) -> &Periodic {
        &self.periodic
    }
    /// Separation `x_j - x_i` of particles `i` and `j`, the minimum image across periodic axes.
    #[inline]
    pub fn separation(&self, i: usize, j: usize) -> D::Vector {
        self.periodic.minimum_image(self.position[j] - self.position[i])
    }
    /// Largest radius, 0 when empty.
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().copied().fold(0.0, f64::max)
    }

    /// The id of the particle at index `i`: its index when it was added, which it keeps when
    /// the particles are renumbered ([`crate::Renumbering`]).
    #[inline]
    pub fn id(&self, i: usize) -> usize {
        self.id.get(i).map_or(i, |&id| id as usize)
    }

    /// The index now of the particle with id `id`, if there is one.
    pub fn index_of(&self, id: usize) -> Option<usize> {
        if self.index_of.is_empty() {
            (id < self.len()).then_some(id)
        } else {
            self.index_of.get(id).map(|&i| i as usize)
        }
    }

    /// Moves every column to the new indices of `map` (of as many particles).
    pub(crate) fn renumber(&mut self, map: &crate::Renumbering) {
        assert_eq!(map.len(), self.len(), "a renumbering of another number of particles");
        self.revision += 1;
        map.apply(&mut self.position);
        map.apply(&mut self.velocity);
        map.apply(&mut self.rotation);
        map.apply(&mut self.angular_velocity);
        map.apply(&mut self.radius);
        map.apply(&mut self.mass);
        map.apply(&mut self.inertia);
        map.apply(&mut self.fixity);
        map.apply(&mut self.material);
        let n = self.len() as u32;
        self.id = (0..n).map(|i| self.id(map.old_index(i) as usize) as u32).collect();
        self.index_of = vec![0; self.len()];
        for (i, &id) in self.id.iter().enumerate() {
            self.index_of[id as usize] = i as u32;
        }
    }

    pub(crate) fn push(&mut self, p: &ParticleDesc<D>) {
        self.revision += 1;
        if !self.id.is_empty() {
            // Ids are the indices of addition, 0.. without gaps: the next is the count.
            self.id.push(self.len() as u32);
            self.index_of.push(self.len() as u32);
        }
        self.position.push(self.periodic.wrap(p.position));
        self.velocity.push(p.velocity);
        self.rotation.push(D::identity_rotation());
        self.angular_velocity.push(p.angular_velocity);
        self.radius.push(p.radius);
        self.mass.push(p.mass);
        self.inertia.push(p.inertia);
        self.fixity.push(p.fixity);
        self.material.push(p.material);
    }

    pub(crate) fn truncate(&mut self, n: usize) {
        self.position.truncate(n);
        self.velocity.truncate(n);
        self.rotation.truncate(n);
        self.angular_velocity.truncate(n);
        self.radius.truncate(n);
        self.mass.truncate(n);
        self.inertia.truncate(n);
        self.fixity.truncate(n);
        self.material.truncate(n);
        if !self.id.is_empty() {
            // Only the particles just pushed (ids n.., at indices n..) are dropped.
            self.id.truncate(n);
            self.index_of.truncate(n);
        }
    }

    /// Checks that `index` names a particle: [`InputError::NoSuchParticle`] otherwise.
    pub fn check_index(&self, index: usize) -> Result<(), InputError> {
        if index < self.len() {
            Ok(())
        } else {
            Err(InputError::NoSuchParticle {
                index,
                count: self.len(),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{D2, D3};
    use glam::{DVec2, DVec3};

    #[test]
    fn solid_inertia_defaults() {
        let d = ParticleDesc::<D2>::new(DVec2::ZERO, 0.5, 2.0);
        assert!((d.inertia - 0.25).abs() < 1e-15);
        let s = ParticleDesc::<D3>::new(DVec3::ZERO, 0.5, 2.0);
        assert!((s.inertia - 0.2).abs() < 1e-15);
        let rho = ParticleDesc::<D3>::with_density(DVec3::ZERO, 1.0, 3.0);
        assert!((rho.mass - 4.0 * std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn fixity_bits() {
        let f = Fixity::translations::<D3>();
        assert!(f.is_fixed(0) && f.is_fixed(2) && !f.is_fixed(3));
        let r = Fixity::rotations::<D2>();
        assert!(!r.is_fixed(0) && !r.is_fixed(1) && r.is_fixed(2));
        assert!(Fixity::FREE.with(1).is_fixed(1));
    }

    #[test]
    fn validation_names_the_value() {
        let d = ParticleDesc::<D2>::new(DVec2::new(f64::NAN, 0.0), 1.0, 1.0);
        assert!(matches!(
            d.validate(),
            Err(InputError::NotFinite {
                what: "particle position",
                ..
            })
        ));
        let d = ParticleDesc::<D2>::new(DVec2::ZERO, -1.0, 1.0);
        assert_eq!(
            d.validate(),
            Err(InputError::Negative {
                what: "particle radius",
                value: -1.0
            })
        );
        // Radius 0 is a point body, which needs its rotations fixed when it has no inertia.
        let point = ParticleDesc::<D2>::new(DVec2::ZERO, 0.0, 1.0);
        assert_eq!(point.inertia, 0.0);
        assert!(matches!(point.validate(), Err(InputError::NotPositive { .. })));
        assert_eq!(point.fixity(Fixity::rotations::<D2>()).validate(), Ok(()));
    }
}
