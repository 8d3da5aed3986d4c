//! # dem-core: state, integrators, time step, damping and the calculation cycle
//!
//! The explicit DEM cycle of PFC and UDEC (Cundall & Strack 1979), written once for 2D discs
//! and 3D spheres ([`D2`], [`D3`]). A [`Simulation`] owns a [`World`] (particle columns,
//! settings, time, energy ledger) and a set of force stages ([`ForceStage`]); each step:
//!
//! 1. time step: the automatic estimate, or a fixed step checked against it ([`TimeStep`]);
//! 2. forces: every stage adds its forces and moments (contacts, bonds, springs, ...);
//! 3. law of motion: gravity, applied forces and local damping are added and the
//!    [`Integrator`] moves the particles;
//! 4. guard: a non-finite state or energy growth beyond the ledger's tolerance stops the run
//!    with a [`StepError`] that names the step, the particle and a time step to use;
//! 5. monitors: the energy ledger is booked (with the stages' named terms,
//!    [`ForceStage::energy_terms`]); the unbalanced-force ratio is read on demand;
//! 6. after the motion: every stage's hook ([`ForceStage::after_motion`]) sees the bodies at
//!    t + dt. A stage's own field can also be advanced alone, the bodies frozen
//!    ([`Simulation::advance_fields`]).
//!
//! Bodies are discs or spheres, or point bodies without a round shape (radius 0: a block's
//! centroid, a gridpoint) that the contact stage passes over. Stages whose interactions join
//! several bodies sum their terms with the same bits on any thread count through
//! [`shards`].
//!
//! ## Units and sign conventions (stated once, for the whole workspace)
//!
//! * SI units: m, kg, s, N, Pa, J. In 2D every particle is a disc of unit thickness (1 m), so
//!   masses, forces, stiffnesses and energies are per metre of thickness; a disc's mass is
//!   density * pi r^2 and its moment of inertia m r^2 / 2. A sphere's is 2 m r^2 / 5.
//! * Angles and angular velocities are counter-clockwise positive (right-hand rule about +z
//!   in 2D). Moments follow the right-hand rule.
//! * Contact normal n points from the first body to the second; overlap
//!   delta = r_1 + r_2 - |x_2 - x_1| is positive when the bodies interpenetrate. Normal contact
//!   force is compressive-positive in the contact laws (`F_n = k_n delta`) and acts on the
//!   second body as +F_n n (pushing it away), on the first as -F_n n.
//! * The contact point lies on the line of centres at r_1 - delta/2 from the first centre
//!   (r_2 - delta/2 from the second): the lever arms of a contact's moments and of the spin
//!   velocity at the contact are R - delta/2, not R; against a wall, the arm is r - delta/2
//!   along the wall's normal.
//! * Gravity is a vector acceleration, e.g. (0, -9.81) in 2D or (0, 0, -9.81) in 3D.
//! * Stress (used by later measurement tools) is tension-positive, as in continuum mechanics.
//! * Joints between blocks (dem-blocky) follow rock mechanics instead: normal stress sigma_n
//!   compression-positive (Pa), the normal displacement a closure, positive as the sides
//!   approach, stiffnesses per area (Pa/m); a sub-contact's normal points from the other
//!   block to the corner's block, its shear axis is that normal turned +90 degrees, and its
//!   force is its stresses times its length (per unit thickness in 2D).
//! * With the leapfrog integrator, stored velocities are half a step behind the positions
//!   (t - dt/2); at the first step they are taken to be at t and the first kick is a half kick.
//!   Forces that depend on the velocity now (dashpots) should take it extrapolated,
//!   v(t) = v(t - dt/2) + dt/2 a(t - dt), as dem-contact's laws do (each contact from its
//!   last two relative velocities), and the springs the half-step velocity (the motion of
//!   the step): both are then second order.
//!
//! ## Parameters
//!
//! * `local_damping` alpha in [0, 1): F_d = -alpha |F| sign(v) per degree of freedom (PFC);
//!   0.7 is PFC's default for quasi-static work, 0 for dynamics.
//! * `safety_factor` in (0, 1] on the critical time step sqrt(m/k), shortened by dashpots to
//!   m / (sqrt(k m + c^2) + c) ([`damped_step`]) (default 0.8).
//! * `energy_tolerance` > 0: the growth guard's allowance, a fraction of the energy supplied.
//! * `max_initial_overlap` in [0, 1]: allowed overlap of new particles, a fraction of the
//!   smaller radius.
//! * Periodic axes ([`Periodic`]): a lower bound and a period (m) per axis; positions stay in
//!   [lo, lo + L) and separations are minimum images.
//! * `sort_every` N >= 0: renumber the particles into cell order every N steps (0: never).
//!   Indices then change; ids ([`Particles::id`]) do not ([`Renumbering`]).
//!
//! ## Paying only for what is used
//!
//! Work is skipped by data layout and by flags tested once per step or per stage, never per
//! particle pair: a scene without rotation (`rotation: false`) has an empty moment buffer and
//! no rotational integration; `track_orientation: false` skips the orientations (which never
//! enter a disc's or sphere's forces); `local_damping = 0` and no applied forces select the
//! integrator's plain vector path; applied-force columns exist only once a force is applied;
//! the energy ledger (`track_energy`) and periodicity ([`Periodic`]) are compile-time branches
//! of the integrator and of the contact kernel; particle ids are columns only once the
//! particles have been renumbered ([`Renumbering`]); stages a scene does not hold (walls, bonds)
//! cost nothing because the stage set is a generic tuple resolved at build time.
//!
//! ## Threads and vector lanes
//!
//! With the `parallel` feature the integration pass runs in chunks of particles on rayon's
//! threads (as does dem-contact's kernel). Every sum over particles (the ledger's) is taken
//! per chunk of fixed size and the chunks are added in order, so results do not depend on
//! the number of threads, bit for bit. Without the feature the same chunks run in turn.
//! Through a step with parallel regions the pool's other threads are kept awake, spinning
//! between regions rather than sleeping (waking a thread costs more than most regions save).
//!
//! Where the CPU has AVX-512 or AVX2, the integration pass (its plain leapfrog path) and
//! dem-contact's pair kernel work on eight particles or pairs at once ([`lanes`]: one
//! AVX-512 instruction, or two AVX2 ones, per operation); every lane is computed with the
//! scalar operations in the scalar order, so the results are the same bits as one by one,
//! with either instruction set. [`WorldConfig::vector_lanes`] turns the lanes off, to check that.

pub mod analytic;
#[cfg(feature = "parallel")]
mod awake;
mod busy_wait;
mod dim;
pub mod energy;
mod error;
mod format_name;
pub mod grid;
mod history;
mod integrator;
mod interaction;
pub mod lanes;
mod particles;
pub mod periodic;
mod renumber;
mod servo;
pub mod shards;
mod spring;
mod stage;
mod timestep;
pub mod verify;
mod world;

pub use busy_wait::BusyWait;
pub use dim::{AngularLanes, Dim, MaybeSerde, Vector, VectorLanes, D2, D3};
pub use energy::{EnergyKind, EnergyReport, EnergyTerm};
pub use error::{
    acute_angle, finite, finite_vector, non_negative, open_fraction, positive, Body, InputError, StepError,
};
pub use format_name::FormatName;
pub use history::History;
pub use integrator::Integrator;
pub use interaction::Interaction;
pub use particles::{Fixity, ParticleDesc, Particles};
pub use periodic::{Period, Periodic};
pub use renumber::Renumbering;
pub use servo::Servo;
pub use spring::{AnchorSpring, AnchorSprings};
pub use stage::{BodyLoad, Drive, ForceBuffers, ForceStage, MotionContext, StageContext, StageEnergy};
pub use timestep::{critical_time_step, damped_step, StiffnessSums, TimeStep, DEFAULT_SAFETY};
pub use world::{Simulation, UnbalancedForce, World, WorldConfig};

pub use glam;
