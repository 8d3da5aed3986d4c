//! The world: particle state, settings, time, the energy ledger and the integrator's own state,
//! with the edits that keep them consistent. The calculation cycle that steps it ([`cycle`]),
//! the renumbering of its particles ([`sorting`]), its settings ([`config`]) and the
//! simulation that holds it with its stages ([`simulation`]) have modules of their own.

mod config;
mod cycle;
mod simulation;
mod sorting;

use config::check_damping;
pub use config::WorldConfig;
pub use simulation::Simulation;

use crate::dim::{Dim, Vector};
use crate::energy::{EnergyLedger, EnergyReport, EnergyTerm};
use crate::error::{finite_vector, positive, InputError};
use crate::grid::CellGrid;
use crate::integrator::Integrator;
use crate::particles::{Fixity, ParticleDesc, Particles};
use crate::periodic::Periodic;
use crate::stage::{ForceBuffers, ForceStage};
use crate::timestep::StiffnessSums;
use std::ops::Range;

/// Particle state, settings, time and the integrator's own state.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(bound = ""))]
pub struct World<D: Dim> {
    config: WorldConfig<D>,
    particles: Particles<D>,
    applied_force: Vec<D::Vector>,
    applied_moment: Vec<D::Angular>,
    forces: ForceBuffers<D>,
    dt: f64,
    time: f64,
    step: u64,
    ledger: EnergyLedger,
    previous: Vec<D::Vector>,
    /// The time step `previous` was built for: position Verlet assumes a constant step, so a
    /// new step rebuilds it from the half-step velocities.
    previous_dt: f64,
    accel: Vec<D::Vector>,
    angular_accel: Vec<D::Angular>,
    /// Integrator state (previous positions, stored accelerations) matches the particles.
    integrator_ready: bool,
    poisoned: Option<u64>,
    /// Sum over position updates since the stages were last evaluated of the largest distance
    /// a particle moved in each (m): a bound on how far any particle has moved since then.
    moved: f64,
    /// The stages' stiffness and damping sums for the time-step estimate.
    #[cfg_attr(feature = "serde", serde(skip))]
    stiffness: StiffnessSums,
    /// The stages' named energy terms, gathered at each booking.
    #[cfg_attr(feature = "serde", serde(skip))]
    energy_terms: Vec<EnergyTerm>,
    /// The bodies the stages drove this step, with their velocities before
    /// ([`crate::Drive`]).
    #[cfg_attr(feature = "serde", serde(skip))]
    driven: Vec<(usize, D::Vector)>,
}

impl<D: Dim> World<D> {
    /// An empty world with the given settings.
    pub fn new(config: WorldConfig<D>) -> Result<Self, InputError> {
        config.validate()?;
        Ok(Self {
            config,
            particles: Particles::default(),
            applied_force: Vec::new(),
            applied_moment: Vec::new(),
            forces: ForceBuffers::default(),
            dt: config.time_step.fixed().unwrap_or(0.0),
            time: 0.0,
            step: 0,
            ledger: EnergyLedger::default(),
            previous: Vec::new(),
            previous_dt: 0.0,
            accel: Vec::new(),
            angular_accel: Vec::new(),
            integrator_ready: false,
            poisoned: None,
            moved: f64::INFINITY,
            stiffness: StiffnessSums::default(),
            energy_terms: Vec::new(),
            driven: Vec::new(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &WorldConfig<D> {
        &self.config
    }
    /// The particles.
    pub fn particles(&self) -> &Particles<D> {
        &self.particles
    }
    /// Forces and moments from the stages at the last force evaluation (gravity, applied
    /// forces and damping not included).
    pub fn stage_forces(&self) -> &ForceBuffers<D> {
        &self.forces
    }
    /// The time step in use (s); 0 before the first automatic step.
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }
    /// The energy balance at the last evaluated step (see [`crate::energy`]): all zero when
    /// `track_energy` is off or before the first step.
    pub fn energy(&self) -> EnergyReport {
        self.ledger.report
    }

    /// Kinetic energy of the stored velocities, translational and rotational (J).
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.particles;
        let mut e = 0.0;
        for i in 0..p.len() {
            e += 0.5 * p.mass[i] * p.velocity[i].norm_squared();
            if self.config.rotation {
                e += 0.5 * p.inertia[i] * p.angular_velocity[i].norm_squared();
            }
        }
        e
    }

    /// Adds one particle; returns its index. Checked against every value and against overlap
    /// with the existing particles (O(n)); use [`World::add_particles`] for many.
    pub fn add_particle(&mut self, desc: ParticleDesc<D>) -> Result<usize, InputError> {
        self.add_particles([desc]).map(|r| r.start)
    }

    /// Adds many particles, all or none: if any is invalid or overlaps another (by more than
    /// `max_initial_overlap` of the smaller radius), none is added. Uses a cell grid, ~n work.
    pub fn add_particles(
        &mut self,
        descs: impl IntoIterator<Item = ParticleDesc<D>>,
    ) -> Result<Range<usize>, InputError> {
        let descs: Vec<ParticleDesc<D>> = descs.into_iter().collect();
        for d in &descs {
            d.validate()?;
        }
        let first = self.particles.len();
        let revision = self.particles.revision;
        for d in &descs {
            self.particles.push(d);
        }
        if let Err(e) = self.check_overlaps(first) {
            self.particles.truncate(first);
            self.particles.revision = revision;
            return Err(e);
        }
        let n = self.particles.len();
        if !self.applied_force.is_empty() {
            self.applied_force.resize(n, D::Vector::ZERO);
        }
        if !self.applied_moment.is_empty() {
            self.applied_moment.resize(n, D::Angular::ZERO);
        }
        self.integrator_ready = false;
        self.ledger.rebase();
        Ok(first..n)
    }

    /// Checks particles `first..` against all others for overlap.
    fn check_overlaps(&self, first: usize) -> Result<(), InputError> {
        let p = &self.particles;
        let n = p.len();
        if n == first || n < 2 {
            return Ok(());
        }
        let frac = self.config.max_initial_overlap;
        let rmax = p.max_radius();
        if rmax == 0.0 {
            return Ok(()); // point bodies only: nothing can overlap
        }
        let check = |i: usize, j: usize| -> Result<(), InputError> {
            if p.radius[i] == 0.0 || p.radius[j] == 0.0 {
                return Ok(()); // a point body has no shape to overlap
            }
            let d = p.separation(j, i).norm();
            let overlap = p.radius[i] + p.radius[j] - d;
            let r = p.radius[i].min(p.radius[j]);
            if overlap > frac * r {
                return Err(InputError::Overlapping {
                    new: p.id(i),
                    existing: p.id(j),
                    overlap,
                    radius: r,
                    max_fraction: frac,
                });
            }
            Ok(())
        };
        if n - first == 1 {
            let i = first;
            return (0..first).try_for_each(|j| check(i, j));
        }
        let mut grid = CellGrid::new();
        grid.build(&p.position, 2.0 * rmax, &p.periodic)?;
        for i in first..n {
            let mut result = Ok(());
            grid.for_each_near(p.position[i], |j| {
                if result.is_ok() && j < i {
                    result = check(i, j);
                }
            });
            result?;
        }
        Ok(())
    }

    /// Checks that a world read from outside (a restart file) is consistent: settings valid,
    /// every column as long as the positions, every particle valid.
    pub fn check_consistency(&self) -> Result<(), InputError> {
        self.config.validate()?;
        let p = &self.particles;
        let n = p.len();
        let lengths = [
            p.velocity.len(),
            p.rotation.len(),
            p.angular_velocity.len(),
            p.radius.len(),
            p.mass.len(),
            p.inertia.len(),
            p.fixity.len(),
            p.material.len(),
        ];
        if lengths.iter().any(|&l| l != n)
            || (!self.applied_force.is_empty() && self.applied_force.len() != n)
            || (!self.applied_moment.is_empty() && self.applied_moment.len() != n)
        {
            return Err(InputError::InvalidShape {
                what: "world",
                detail: format!("particle columns of unequal length ({n} positions, others {lengths:?})"),
            });
        }
        let ids_bad = if p.id.is_empty() {
            !p.index_of.is_empty()
        } else {
            p.id.len() != n
                || p.index_of.len() != n
                || p.id
                    .iter()
                    .enumerate()
                    .any(|(i, &id)| p.index_of.get(id as usize) != Some(&(i as u32)))
        };
        if ids_bad {
            return Err(InputError::InvalidShape {
                what: "world",
                detail: format!(
                    "particle ids ({}) and their indices ({}) are not inverse permutations of 0..{n}",
                    p.id.len(),
                    p.index_of.len()
                ),
            });
        }
        p.periodic.validate(D::DIM)?;
        if let Some(i) = (0..n).find(|&i| p.periodic.wrap(p.position[i]) != p.position[i]) {
            return Err(InputError::InvalidShape {
                what: "world",
                detail: format!("particle {i} at {:?} lies outside the periodic box", p.position[i]),
            });
        }
        for i in 0..n {
            ParticleDesc::<D> {
                position: p.position[i],
                velocity: p.velocity[i],
                angular_velocity: p.angular_velocity[i],
                radius: p.radius[i],
                mass: p.mass[i],
                inertia: p.inertia[i],
                material: p.material[i],
                fixity: p.fixity[i],
            }
            .validate()?;
        }
        Ok(())
    }

    /// Sets the velocity of particle `i` (m/s). On a fixed degree of freedom this is the
    /// prescribed velocity.
    pub fn set_velocity(&mut self, i: usize, v: D::Vector) -> Result<(), InputError> {
        self.particles.check_index(i)?;
        finite_vector("velocity", v)?;
        self.particles.velocity[i] = v;
        self.integrator_ready = false;
        self.ledger.rebase();
        Ok(())
    }

    /// Sets the angular velocity of particle `i` (rad/s).
    pub fn set_angular_velocity(&mut self, i: usize, w: D::Angular) -> Result<(), InputError> {
        self.particles.check_index(i)?;
        finite_vector("angular velocity", w)?;
        self.particles.angular_velocity[i] = w;
        self.integrator_ready = false;
        self.ledger.rebase();
        Ok(())
    }

    /// Moves particle `i` to `x` (m). No overlap check: this is a deliberate placement.
    pub fn set_position(&mut self, i: usize, x: D::Vector) -> Result<(), InputError> {
        self.particles.check_index(i)?;
        finite_vector("position", x)?;
        self.particles.position[i] = self.particles.periodic.wrap(x);
        self.particles.revision += 1;
        self.integrator_ready = false;
        self.ledger.rebase();
        Ok(())
    }

    /// Makes the space periodic along the axes of `periodic` (or not at all, with
    /// [`Periodic::NONE`]); positions are wrapped into the new box. Stages see the change as
    /// an edit (their search structures rebuild).
    pub fn set_periodic(&mut self, periodic: Periodic) -> Result<(), InputError> {
        periodic.validate(D::DIM)?;
        let p = &mut self.particles;
        p.periodic = periodic;
        p.revision += 1;
        for x in &mut p.position {
            *x = periodic.wrap(*x);
        }
        self.integrator_ready = false;
        self.ledger.rebase();
        Ok(())
    }

    /// Multiplies every radius by `factor` (> 0), keeping each particle's density: masses scale
    /// by factor^DIM (2D: per unit thickness) and moments of inertia by factor^(DIM + 2). This is
    /// PFC's radius expansion; it creates overlaps on purpose, so none is checked. Point bodies
    /// (radius 0) are left as they are.
    pub fn scale_radii(&mut self, factor: f64) -> Result<(), InputError> {
        positive("radius scale factor", factor)?;
        let p = &mut self.particles;
        p.revision += 1;
        let mass_factor = factor.powi(D::DIM as i32);
        for i in 0..p.len() {
            if p.radius[i] == 0.0 {
                continue;
            }
            p.radius[i] *= factor;
            p.mass[i] *= mass_factor;
            p.inertia[i] *= mass_factor * factor * factor;
        }
        self.integrator_ready = false;
        self.ledger.rebase();
        Ok(())
    }

    /// Sets which degrees of freedom of particle `i` are fixed.
    pub fn set_fixity(&mut self, i: usize, f: Fixity) -> Result<(), InputError> {
        self.particles.check_index(i)?;
        let dofs = D::DIM + D::ANGULAR_DOF;
        let f = if f == Fixity::ALL { Fixity::all::<D>() } else { f };
        if f.0 >> dofs != 0 {
            return Err(InputError::NoSuchDof {
                dof: 7 - f.0.leading_zeros() as usize,
                count: dofs,
            });
        }
        crate::particles::check_inertia::<D>(self.particles.inertia[i], f)?;
        self.particles.fixity[i] = f;
        self.integrator_ready = false;
        self.ledger.rebase();
        Ok(())
    }

    /// Sets the mass (kg, > 0) and moment of inertia (kg m^2, > 0, or 0 with every rotation
    /// fixed) of particle `i`, its shape unchanged: for density scaling, where quasi-static
    /// runs give every body the mass that lets them take a larger step (PFC's and UDEC's
    /// mass scaling; the critical step sqrt(m/k) grows as sqrt(m)), and for bodies whose mass
    /// another stage computes (blocks, gridpoints). The energy balance restarts.
    pub fn set_mass(&mut self, i: usize, mass: f64, inertia: f64) -> Result<(), InputError> {
        self.particles.check_index(i)?;
        positive("particle mass", mass)?;
        crate::particles::check_inertia::<D>(inertia, self.particles.fixity[i])?;
        self.particles.mass[i] = mass;
        self.particles.inertia[i] = inertia;
        self.integrator_ready = false;
        self.ledger.rebase();
        Ok(())
    }

    /// Sets a constant force (N) applied to particle `i`, in addition to gravity and contacts.
    pub fn set_applied_force(&mut self, i: usize, f: D::Vector) -> Result<(), InputError> {
        self.particles.check_index(i)?;
        finite_vector("applied force", f)?;
        if self.applied_force.is_empty() {
            self.applied_force.resize(self.particles.len(), D::Vector::ZERO);
        }
        self.applied_force[i] = f;
        self.integrator_ready = false;
        Ok(())
    }

    /// Sets a constant moment (N m) applied to particle `i`.
    pub fn set_applied_moment(&mut self, i: usize, m: D::Angular) -> Result<(), InputError> {
        self.particles.check_index(i)?;
        finite_vector("applied moment", m)?;
        if self.applied_moment.is_empty() {
            self.applied_moment.resize(self.particles.len(), D::Angular::ZERO);
        }
        self.applied_moment[i] = m;
        self.integrator_ready = false;
        Ok(())
    }

    /// Sets gravity (m/s^2).
    pub fn set_gravity(&mut self, g: D::Vector) -> Result<(), InputError> {
        finite_vector("gravity", g)?;
        self.config.gravity = g;
        self.integrator_ready = false;
        Ok(())
    }

    /// Sets the local damping coefficient, in [0, 1).
    pub fn set_local_damping(&mut self, alpha: f64) -> Result<(), InputError> {
        self.config.local_damping = check_damping(alpha)?;
        self.integrator_ready = false;
        Ok(())
    }

    /// Restarts the energy balance at the next step, as edits of the particles do: for a
    /// change the ledger cannot see as work (a stage's parameters changed, a claimed pair
    /// released to the contacts, a spring stiffened), which would otherwise count as energy
    /// growth and stop the run. The running totals of work and dissipation continue.
    pub fn rebase_energy(&mut self) {
        self.ledger.rebase();
    }

    /// Sorts the particles into cell order every `every` steps from now on (0: never; see
    /// [`WorldConfig::sort_every`]).
    pub fn set_sort_every(&mut self, every: u64) {
        self.config.sort_every = every;
    }

    /// Chooses the integrator. Takes effect at the next step.
    pub fn set_integrator(&mut self, integrator: Integrator) {
        self.config.integrator = integrator;
        self.integrator_ready = false;
    }

    /// Mean and maximum unbalanced-force ratio, as PFC defines them: the mean (and the
    /// largest) magnitude of the unbalanced force on the particles' free degrees of freedom,
    /// divided by the mean magnitude of the forces applied to a particle (contact and other
    /// stage forces, gravity, applied forces). Zero when no force acts at all. Uses the forces
    /// of the last evaluation; reads only. Fails when a stage does not keep its forces
    /// ([`ForceStage::force_magnitude_sum`]).
    pub fn unbalanced_force_ratio<S: ForceStage<D>>(&self, stages: &S) -> Result<UnbalancedForce, InputError> {
        let p = &self.particles;
        let n = p.len();
        if n == 0 || self.forces.force.len() != n {
            return Ok(UnbalancedForce::default());
        }
        let g = self.config.gravity;
        let mut applied = stages.force_magnitude_sum()?;
        let (mut sum, mut max) = (0.0f64, 0.0f64);
        for i in 0..n {
            let fa = self.applied_force.get(i).copied().unwrap_or(D::Vector::ZERO);
            let body = g * p.mass[i];
            applied += body.norm() + fa.norm();
            let mut f = self.forces.force[i] + body + fa;
            for k in 0..D::DIM {
                if p.fixity[i].is_fixed(k) {
                    f.set(k, 0.0);
                }
            }
            let m = f.norm();
            sum += m;
            max = max.max(m);
        }
        let mean_applied = applied / n as f64;
        if mean_applied == 0.0 {
            return Ok(UnbalancedForce::default());
        }
        Ok(UnbalancedForce {
            mean_ratio: sum / n as f64 / mean_applied,
            max_ratio: max / mean_applied,
            mean_applied,
        })
    }
}

/// The unbalanced-force monitor.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct UnbalancedForce {
    /// Mean unbalanced force / mean applied force.
    pub mean_ratio: f64,
    /// Largest unbalanced force / mean applied force.
    pub max_ratio: f64,
    /// Mean applied force magnitude per particle (N).
    pub mean_applied: f64,
}
