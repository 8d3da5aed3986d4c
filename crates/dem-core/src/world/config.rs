//! The settings of a world, each checked.

use crate::dim::{Dim, Vector};
use crate::error::{finite, finite_vector, non_negative, positive, InputError};
use crate::integrator::Integrator;
use crate::timestep::{TimeStep, DEFAULT_SAFETY};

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
    /// id ([`crate::Particles::id`], [`crate::Particles::index_of`]). Every stage must be able to follow
    /// ([`crate::ForceStage::can_renumber`]), or the step is refused.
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

pub(super) fn check_damping(alpha: f64) -> Result<f64, InputError> {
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
