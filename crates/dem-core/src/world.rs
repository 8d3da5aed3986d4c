//! The world (particle state and settings) and the simulation (world plus force stages) that
//! runs the calculation cycle.

use crate::dim::{Dim, Vector};
use crate::energy::{EnergyLedger, EnergyReport, EnergyTerm, NamedSums, StepSums};
use crate::error::{finite, finite_vector, non_negative, positive, InputError, StepError};
use crate::grid::CellGrid;
use crate::integrator::{integrate, verlet_drift, Integrator, Pass, PassColumns, PassParams};
use crate::lanes::Isa;
use crate::particles::{Fixity, ParticleDesc, Particles};
use crate::periodic::Periodic;
use crate::renumber::Renumbering;
use crate::stage::{ForceBuffers, ForceStage, MotionContext, StageContext, StageEnergy};
use crate::timestep::{critical_time_step, TimeStep, DEFAULT_SAFETY};
use std::ops::Range;

/// Settings of a world. Every field is checked by [`WorldConfig::validate`].
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(bound = ""))]
pub struct WorldConfig<D: Dim> {
    /// Gravitational acceleration (m/s^2), e.g. (0, -9.81).
    pub gravity: D::Vector,
    /// Local damping coefficient alpha in [0, 1); 0 turns damping off (no work is done for it).
    pub local_damping: f64,
    /// Time integrator.
    pub integrator: Integrator,
    /// Time step policy.
    pub time_step: TimeStep,
    /// Safety factor on the critical time-step estimate, in (0, 1].
    pub safety_factor: f64,
    /// A fixed, checked time step is compared with the estimate every this many steps (>= 1).
    pub time_step_check_interval: u64,
    /// False for a scene without rotation: no moments are computed and no rotations integrated.
    pub rotation: bool,
    /// Integrate the orientations of rotating particles (default true). A disc's or sphere's
    /// orientation never enters its forces, so a scene that does not read it can turn this
    /// off and save its cost, as LAMMPS's `nve/sphere` and PFC without orientation tracking
    /// do; angular velocities and moments are unaffected.
    pub track_orientation: bool,
    /// Keep the energy ledger (and with it the energy-growth guard).
    pub track_energy: bool,
    /// Energy-growth guard: the run stops when kinetic plus stored energy exceeds the energy
    /// supplied (initial + work - dissipation) by more than this fraction of the largest energy
    /// supplied so far. Must be > 0.
    pub energy_tolerance: f64,
    /// Largest overlap allowed between particles when they are created, as a fraction of the
    /// smaller radius, in [0, 1].
    pub max_initial_overlap: f64,
    /// Use the CPU's vector instructions (AVX-512 or AVX2, see [`crate::lanes`]) for the integration
    /// pass and for stages that have a lane form (dem-contact's pair kernel) when it has them
    /// (default true). Results are the same bits either way, so this is a choice of how to
    /// run, as the thread count is, and restart files do not keep it; off is for checking
    /// the sameness.
    #[cfg_attr(feature = "serde", serde(skip, default = "on_by_default"))]
    pub vector_lanes: bool,
    /// Keep the thread pool's other threads spinning through a step whose regions run in
    /// parallel (default true, feature `parallel`): waking a sleeping thread costs 20-100 us a
    /// region on the machines measured, more than most regions save. A program that shares
    /// its rayon pool with other work, or runs on a machine where idle cores matter, turns it
    /// off: the threads then sleep between regions, the results are the same bits, and each
    /// region pays the wake-up. A choice of how to run: restart files do not keep it.
    #[cfg_attr(feature = "serde", serde(skip, default = "on_by_default"))]
    pub keep_threads_awake: bool,
    /// Renumber the particles into cell order every this many steps (0: never, the default),
    /// as LAMMPS's `atom_modify sort` does, so that neighbours stay near in memory as the
    /// particles flow (see [`crate::Renumbering`]). Indices then change; a particle keeps its
    /// id ([`Particles::id`], [`Particles::index_of`]). Every stage must be able to follow
    /// ([`ForceStage::can_renumber`]), or the step is refused.
    #[cfg_attr(feature = "serde", serde(default))]
    pub sort_every: u64,
}

/// The default of [`WorldConfig::vector_lanes`] and [`WorldConfig::keep_threads_awake`], for a
/// configuration read from a restart file.
#[cfg(feature = "serde")]
fn on_by_default() -> bool {
    true
}

impl<D: Dim> Default for WorldConfig<D> {
    fn default() -> Self {
        Self {
            gravity: D::Vector::ZERO,
            local_damping: 0.0,
            integrator: Integrator::Leapfrog,
            time_step: TimeStep::Auto,
            safety_factor: DEFAULT_SAFETY,
            time_step_check_interval: 10,
            rotation: true,
            track_orientation: true,
            track_energy: true,
            energy_tolerance: 1.0,
            max_initial_overlap: 0.01,
            vector_lanes: true,
            keep_threads_awake: true,
            sort_every: 0,
        }
    }
}

impl<D: Dim> WorldConfig<D> {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), InputError> {
        finite_vector("gravity", self.gravity)?;
        check_damping(self.local_damping)?;
        self.time_step.validate()?;
        positive("safety factor", self.safety_factor)?;
        if self.safety_factor > 1.0 {
            return Err(InputError::OutOfRange {
                what: "safety factor",
                range: "(0, 1]",
                value: self.safety_factor,
            });
        }
        if self.time_step_check_interval == 0 {
            return Err(InputError::NotPositive {
                what: "time step check interval",
                value: 0.0,
            });
        }
        positive("energy tolerance", self.energy_tolerance)?;
        non_negative("maximum initial overlap", self.max_initial_overlap)?;
        if self.max_initial_overlap > 1.0 {
            return Err(InputError::OutOfRange {
                what: "maximum initial overlap",
                range: "[0, 1]",
                value: self.max_initial_overlap,
            });
        }
        Ok(())
    }
}

fn check_damping(alpha: f64) -> Result<f64, InputError> {
    finite("local damping", alpha)?;
    if (0.0..1.0).contains(&alpha) {
        Ok(alpha)
    } else {
        Err(InputError::OutOfRange {
            what: "local damping",
            range: "[0, 1)",
            value: alpha,
        })
    }
}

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
    #[cfg_attr(feature = "serde", serde(skip))]
    stiffness_t: Vec<f64>,
    #[cfg_attr(feature = "serde", serde(skip))]
    stiffness_r: Vec<f64>,
    /// The stages' named energy terms, gathered at each booking.
    #[cfg_attr(feature = "serde", serde(skip))]
    energy_terms: Vec<EnergyTerm>,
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
            stiffness_t: Vec::new(),
            stiffness_r: Vec::new(),
            energy_terms: Vec::new(),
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

    fn poison_on<T>(&mut self, r: Result<T, StepError>, estimate: Option<f64>) -> Result<T, StepError> {
        match r {
            // The integrator names the particle by index; the error names it by id.
            Err(StepError::NonFinite {
                step,
                particle,
                quantity,
                ..
            }) => {
                self.poisoned = Some(step);
                Err(StepError::NonFinite {
                    step,
                    particle: self.particles.id(particle),
                    quantity,
                    suggested_dt: estimate.unwrap_or(0.1 * self.dt),
                })
            }
            Err(
                e @ (StepError::EnergyGrowth { .. } | StepError::ExcessiveOverlap { .. } | StepError::Stage { .. }),
            ) => {
                self.poisoned = Some(self.step);
                Err(e)
            }
            other => other,
        }
    }

    /// The critical time step from the stiffness the stages report now, with the safety factor.
    pub fn estimate_time_step<S: ForceStage<D>>(&mut self, stages: &mut S) -> Option<f64> {
        let n = self.particles.len();
        self.stiffness_t.clear();
        self.stiffness_t.resize(n, 0.0);
        self.stiffness_r.clear();
        self.stiffness_r.resize(n, 0.0);
        stages.add_stiffness(&self.particles, &mut self.stiffness_t, &mut self.stiffness_r);
        critical_time_step(
            &self.particles.mass,
            &self.particles.inertia,
            &self.stiffness_t,
            &self.stiffness_r,
            self.config.rotation,
        )
        .map(|dt| dt * self.config.safety_factor)
    }

    fn choose_time_step<S: ForceStage<D>>(&mut self, stages: &mut S) -> Result<Option<f64>, StepError> {
        match self.config.time_step {
            TimeStep::Auto => {
                let est = self.estimate_time_step(stages).ok_or(StepError::NoStiffness)?;
                self.dt = est;
                Ok(Some(est))
            }
            TimeStep::Fixed(dt) => {
                self.dt = dt;
                if self.step.is_multiple_of(self.config.time_step_check_interval) {
                    let est = self.estimate_time_step(stages);
                    if let Some(e) = est.filter(|&e| dt > e) {
                        return Err(StepError::TimeStepAboveEstimate {
                            step: self.step,
                            dt,
                            estimate: e,
                        });
                    }
                    return Ok(est);
                }
                Ok(None)
            }
            TimeStep::FixedUnchecked(dt) => {
                self.dt = dt;
                Ok(None)
            }
        }
    }

    /// Sets the time-step policy, refusing a fixed step above the current estimate.
    pub fn set_time_step<S: ForceStage<D>>(&mut self, ts: TimeStep, stages: &mut S) -> Result<(), InputError> {
        ts.validate()?;
        if let TimeStep::Fixed(dt) = ts {
            if let Some(e) = self.estimate_time_step(stages).filter(|&e| dt > e) {
                return Err(InputError::TimeStepAboveEstimate { dt, estimate: e });
            }
        }
        self.config.time_step = ts;
        if let Some(dt) = ts.fixed() {
            self.dt = dt;
        }
        self.integrator_ready = false;
        Ok(())
    }

    fn compute_forces<S: ForceStage<D>>(&mut self, stages: &mut S) -> Result<(), StepError> {
        let own = stages.zeroes_forces();
        self.forces.reset(self.particles.len(), self.config.rotation, !own);
        let ctx = StageContext {
            particles: &self.particles,
            dt: self.dt,
            step: self.step,
            time: self.time,
            rotation: self.config.rotation,
            track_energy: self.config.track_energy,
            moved: self.moved,
            lanes: self.lanes(),
            zero_forces: own,
        };
        let r = stages.accumulate(&ctx, &mut self.forces);
        self.moved = 0.0;
        r
    }

    fn pass_params(&self, pass: Pass) -> PassParams<D> {
        PassParams::<D> {
            dt: self.dt,
            gravity: self.config.gravity,
            alpha: self.config.local_damping,
            rotation: self.config.rotation,
            orientation: self.config.track_orientation,
            periodic: self.particles.periodic,
            pass,
            step: self.step,
            first: self.step == 0,
            lanes: self.lanes(),
        }
    }

    /// The lane token when the configuration asks for lanes and the CPU has them.
    fn lanes(&self) -> Option<Isa> {
        if self.config.vector_lanes {
            Isa::detect()
        } else {
            None
        }
    }

    /// The columns an integration pass reads and writes.
    fn columns(&mut self) -> PassColumns<'_, D> {
        let p = &mut self.particles;
        PassColumns::<D> {
            position: &mut p.position,
            velocity: &mut p.velocity,
            rotation: &mut p.rotation,
            angular_velocity: &mut p.angular_velocity,
            mass: &p.mass,
            inertia: &p.inertia,
            fixity: &p.fixity,
            force: &self.forces.force,
            moment: &self.forces.moment,
            applied_force: &self.applied_force,
            applied_moment: &self.applied_moment,
            previous: &mut self.previous,
            accel: &mut self.accel,
            angular_accel: &mut self.angular_accel,
        }
    }

    fn pass(&mut self, pass: Pass) -> Result<StepSums, StepError> {
        let prm = self.pass_params(pass);
        let track = self.config.track_energy;
        let cols = self.columns();
        let sums = if track {
            integrate::<D, true>(cols, &prm)
        } else {
            integrate::<D, false>(cols, &prm)
        }?;
        self.moved += sums.max_move2.sqrt();
        Ok(sums)
    }

    fn book<S: ForceStage<D>>(&mut self, sums: &StepSums, stages: &mut S) -> Result<(), StepError> {
        if !self.config.track_energy {
            return Ok(());
        }
        let stage: StageEnergy = stages.energy();
        self.energy_terms.clear();
        stages.energy_terms(&mut self.energy_terms);
        let r = self.ledger.book(sums, stage, NamedSums::of(&self.energy_terms));
        let energy = r.kinetic_half_step + r.strain + r.named_stored;
        let budget = self.ledger.budget_half_step;
        let scale = self
            .ledger
            .budget_high_water
            .max(r.initial.abs())
            .max(f64::MIN_POSITIVE);
        let tol = self.config.energy_tolerance;
        if energy - budget > tol * scale {
            let suggested_dt = self.estimate_time_step(stages).unwrap_or(0.1 * self.dt);
            return Err(StepError::EnergyGrowth {
                step: self.step,
                energy,
                budget,
                tolerance: tol,
                suggested_dt,
            });
        }
        Ok(())
    }

    fn prepare_integrator<S: ForceStage<D>>(&mut self, stages: &mut S) -> Result<(), StepError> {
        let n = self.particles.len();
        match self.config.integrator {
            Integrator::Leapfrog => {}
            Integrator::PositionVerlet => {
                let dt = self.dt;
                self.previous_dt = dt;
                self.previous.clear();
                self.previous.extend(
                    self.particles
                        .position
                        .iter()
                        .zip(&self.particles.velocity)
                        .map(|(&x, &v)| x - v * dt),
                );
            }
            Integrator::VelocityVerlet => {
                self.accel.resize(n, D::Vector::ZERO);
                self.angular_accel.resize(n, D::Angular::ZERO);
                self.compute_forces(stages)?;
                let sums = self.pass(Pass::VerletStart)?;
                self.book(&sums, stages)?;
            }
        }
        self.integrator_ready = true;
        Ok(())
    }

    fn step_inner<S: ForceStage<D>>(&mut self, stages: &mut S) -> Result<(), StepError> {
        if !self.integrator_ready || self.previous_len_mismatch() {
            self.prepare_integrator(stages)?;
        }
        let sums = match self.config.integrator {
            Integrator::Leapfrog => {
                self.compute_forces(stages)?;
                self.pass(Pass::Leapfrog)?
            }
            Integrator::PositionVerlet => {
                self.compute_forces(stages)?;
                self.pass(Pass::PositionVerlet)?
            }

            Integrator::VelocityVerlet => {
                let prm = self.pass_params(Pass::VerletFinish);
                let moved = verlet_drift::<D>(self.columns(), &prm).sqrt();
                self.moved += moved;
                self.time += self.dt;
                self.step += 1;
                self.compute_forces(stages)?;
                let sums = self.pass(Pass::VerletFinish)?;
                self.book(&sums, stages)?;
                return self.after_motion(stages, self.step, self.time);
            }
        };
        self.book(&sums, stages)?;
        self.after_motion(stages, self.step + 1, self.time + self.dt)?;
        self.time += self.dt;
        self.step += 1;
        Ok(())
    }

    /// The stages' hook after the motion, with the step count and time of the state once this
    /// step is counted.
    fn after_motion<S: ForceStage<D>>(&mut self, stages: &mut S, step: u64, time: f64) -> Result<(), StepError> {
        let ctx = MotionContext {
            particles: &self.particles,
            dt: self.dt,
            step,
            time,
        };
        stages.after_motion(&ctx)
    }

    fn previous_len_mismatch(&self) -> bool {
        match self.config.integrator {
            Integrator::Leapfrog => false,
            Integrator::PositionVerlet => self.previous.len() != self.particles.len() || self.previous_dt != self.dt,
            Integrator::VelocityVerlet => self.accel.len() != self.particles.len(),
        }
    }

    /// One cycle with the given stages: time step, forces, law of motion, guard, ledger.
    pub fn step_with<S: ForceStage<D>>(&mut self, stages: &mut S) -> Result<(), StepError> {
        if let Some(step) = self.poisoned {
            return Err(StepError::Poisoned { step });
        }
        #[cfg(feature = "parallel")]
        let _awake = crate::awake::Awake::start(
            self.config.keep_threads_awake && crate::integrator::runs_in_parallel(self.particles.len()),
        );
        let every = self.config.sort_every;
        if every > 0 && self.step.is_multiple_of(every) {
            self.sort_particles(stages)?;
        }
        let estimate = self.choose_time_step(stages)?;
        let r = self.step_inner(stages);
        let estimate = if r.is_err() {
            self.estimate_time_step(stages)
        } else {
            estimate
        };
        self.poison_on(r, estimate)
    }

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

/// A world together with the force stages that act on it.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(serialize = "S: serde::Serialize", deserialize = "S: serde::Deserialize<'de>"))
)]
pub struct Simulation<D: Dim, S: ForceStage<D>> {
    /// Particle state and settings.
    pub world: World<D>,
    /// The force stages (contacts, springs, ...).
    pub stages: S,
}

impl<D: Dim, S: ForceStage<D>> Simulation<D, S> {
    /// Puts a world and its stages together.
    pub fn new(world: World<D>, stages: S) -> Self {
        Self { world, stages }
    }

    /// One step.
    pub fn step(&mut self) -> Result<(), StepError> {
        self.world.step_with(&mut self.stages)
    }

    /// Renumbers the particles into cell order now ([`World::sort_particles`]).
    pub fn sort_particles(&mut self) -> Result<bool, InputError> {
        self.world.sort_particles(&mut self.stages)
    }

    /// `n` steps.
    pub fn run(&mut self, n: u64) -> Result<(), StepError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Steps until the time reaches `t_end` within half a step; returns the steps taken.
    pub fn run_until(&mut self, t_end: f64) -> Result<u64, StepError> {
        finite("end time", t_end)?;
        let start = self.world.step;
        while self.world.time + 0.5 * self.world.dt.max(0.0) < t_end {
            self.step()?;
        }
        Ok(self.world.step - start)
    }

    /// Steps until the mean unbalanced-force ratio is at most `ratio` (checked every
    /// `check_every` steps), like PFC's `model solve ratio`. Returns the steps taken, or
    /// [`StepError::NotConverged`] after `max_steps`.
    pub fn solve_ratio(&mut self, ratio: f64, check_every: u64, max_steps: u64) -> Result<u64, StepError> {
        positive("target ratio", ratio)?;
        let check_every = check_every.max(1);
        let mut taken = 0;
        let mut last = f64::INFINITY;
        while taken < max_steps {
            self.step()?;
            taken += 1;
            if taken.is_multiple_of(check_every) {
                last = self.world.unbalanced_force_ratio(&self.stages)?.mean_ratio;
                if last <= ratio {
                    return Ok(taken);
                }
            }
        }
        Err(StepError::NotConverged {
            what: "unbalanced-force ratio",
            steps: taken,
            last,
        })
    }

    /// Sets the time-step policy (a fixed step above the current estimate is refused).
    pub fn set_time_step(&mut self, ts: TimeStep) -> Result<(), InputError> {
        self.world.set_time_step(ts, &mut self.stages)
    }

    /// The critical time-step estimate (safety factor included) from the stiffness present.
    pub fn estimate_time_step(&mut self) -> Option<f64> {
        self.world.estimate_time_step(&mut self.stages)
    }

    /// The unbalanced-force monitor ([`World::unbalanced_force_ratio`]).
    pub fn unbalanced_force_ratio(&self) -> Result<UnbalancedForce, InputError> {
        self.world.unbalanced_force_ratio(&self.stages)
    }

    /// Advances the stages' fields ([`ForceStage::advance_field`]) by `steps` steps of `dt`
    /// with the bodies held where they are, as for steady flow on a frozen geometry; the
    /// mechanical state, time and step count are left as they are. Refused when `dt` is not
    /// positive or exceeds a stage's stable field step ([`ForceStage::field_time_step`]).
    pub fn advance_fields(&mut self, steps: u64, dt: f64) -> Result<(), StepError> {
        positive("field time step", dt)?;
        if let Some(limit) = self.stages.field_time_step(&self.world.particles).filter(|&l| dt > l) {
            return Err(InputError::TimeStepAboveEstimate { dt, estimate: limit }.into());
        }
        for _ in 0..steps {
            self.stages.advance_field(&self.world.particles, dt)?;
        }
        Ok(())
    }

    /// The stages' named energy terms now ([`ForceStage::energy_terms`]), whose sums by kind
    /// the energy report holds.
    pub fn energy_terms(&self) -> Vec<EnergyTerm> {
        let mut terms = Vec::new();
        self.stages.energy_terms(&mut terms);
        terms
    }
}
