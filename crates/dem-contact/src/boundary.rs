//! Walls as bodies: a shape with a pose that moves with a prescribed velocity (translation and
//! rotation) or under a servo, and the force and moment the particles exert on it.
//!
//! The pose maps the shape's creation-time coordinates y to the world: x = c + q (y - c0),
//! with c the wall's pivot (c0 at creation, moving with the wall's translation) and q its
//! orientation; the wall's material velocity at x is v + w x (x - c).
//!
//! A wall may move under a servo ([`dem_core::Servo`], PFC's wall servo): each step its
//! speed along the loading direction follows the error of the compressive stress the
//! particles put on it, k_n and c_n the summed normal stiffness and dashpot coefficients of
//! its contacts.

use crate::wall::{wall_distance, WallDim};
use dem_core::{finite_vector, InputError, Servo, Vector};

/// A wall: shape, material, pose, motion and the load on it.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(bound = ""))]
pub struct Boundary<D: WallDim> {
    shape: D::Wall,
    material: u32,
    pivot0: D::Vector,
    pivot: D::Vector,
    rotation: D::Rotation,
    velocity: D::Vector,
    angular_velocity: D::Angular,
    servo: Option<Servo<D>>,
    moved: bool,
    /// The velocities that carry the wall over the step under way, fixed when the step's forces
    /// were computed: a velocity set between steps acts from the next step on.
    step_velocity: D::Vector,
    step_angular_velocity: D::Angular,
    /// Load at the previous evaluation, for the work over the step (trapezoidal rule).
    previous_force: D::Vector,
    previous_moment: D::Angular,
    pub(crate) force: D::Vector,
    pub(crate) moment: D::Angular,
    pub(crate) normal_stiffness: f64,
    pub(crate) normal_damping: f64,
}

impl<D: WallDim> Boundary<D> {
    /// A wall at rest with its pivot at `pivot`.
    pub(crate) fn new(shape: D::Wall, material: u32, pivot: D::Vector) -> Self {
        Self {
            shape,
            material,
            pivot0: pivot,
            pivot,
            rotation: D::identity_rotation(),
            velocity: D::Vector::ZERO,
            angular_velocity: D::Angular::ZERO,
            servo: None,
            moved: false,
            step_velocity: D::Vector::ZERO,
            step_angular_velocity: D::Angular::ZERO,
            previous_force: D::Vector::ZERO,
            previous_moment: D::Angular::ZERO,
            force: D::Vector::ZERO,
            moment: D::Angular::ZERO,
            normal_stiffness: 0.0,
            normal_damping: 0.0,
        }
    }

    /// The shape, in creation-time coordinates.
    pub fn shape(&self) -> &D::Wall {
        &self.shape
    }
    /// Material id.
    pub fn material(&self) -> u32 {
        self.material
    }
    /// Current pivot (m).
    pub fn pivot(&self) -> D::Vector {
        self.pivot
    }
    /// Translation since creation (m).
    pub fn displacement(&self) -> D::Vector {
        self.pivot - self.pivot0
    }
    /// Orientation relative to creation.
    pub fn rotation(&self) -> D::Rotation {
        self.rotation
    }
    /// Linear velocity (m/s): the wall moves with it from the next step on.
    pub fn velocity(&self) -> D::Vector {
        self.velocity
    }
    /// Angular velocity about the pivot (rad/s).
    pub fn angular_velocity(&self) -> D::Angular {
        self.angular_velocity
    }
    /// The servo, if any.
    pub fn servo(&self) -> Option<&Servo<D>> {
        self.servo.as_ref()
    }
    /// Force the particles exert on the wall at the last evaluation (N).
    pub fn force(&self) -> D::Vector {
        self.force
    }
    /// Moment of that force about the pivot (N m).
    pub fn moment(&self) -> D::Angular {
        self.moment
    }
    /// Summed normal stiffness of the wall's contacts at the last evaluation (N/m).
    pub fn contact_stiffness(&self) -> f64 {
        self.normal_stiffness
    }
    /// Compressive stress on the wall along `direction` (unit, pointing into the sample) over
    /// `area`: -F . d / A (Pa).
    pub fn stress(&self, direction: D::Vector, area: f64) -> f64 {
        -self.force.dot(direction) / area
    }

    pub(crate) fn set_motion(&mut self, v: D::Vector, w: D::Angular) -> Result<(), InputError> {
        finite_vector("wall velocity", v)?;
        finite_vector("wall angular velocity", w)?;
        self.velocity = v;
        self.angular_velocity = w;
        Ok(())
    }

    pub(crate) fn set_servo(&mut self, servo: Option<Servo<D>>) -> Result<(), InputError> {
        self.servo = servo.map(Servo::validate).transpose()?;
        Ok(())
    }

    /// True when the wall moves or has moved.
    pub(crate) fn is_moving(&self) -> bool {
        self.moved
            || self.servo.is_some()
            || self.velocity != D::Vector::ZERO
            || self.angular_velocity != D::Angular::ZERO
    }

    /// Moves the wall over `dt` with the velocities of the step under way.
    pub(crate) fn advance(&mut self, dt: f64) {
        if self.step_velocity == D::Vector::ZERO && self.step_angular_velocity == D::Angular::ZERO {
            return;
        }
        self.pivot += self.step_velocity * dt;
        self.rotation = D::rotate(self.rotation, self.step_angular_velocity, dt);
        self.moved = true;
    }

    /// Fixes the velocities for the step that starts now and keeps the load for the next
    /// work increment.
    pub(crate) fn begin_step(&mut self) {
        self.step_velocity = self.velocity;
        self.step_angular_velocity = self.angular_velocity;
        self.previous_force = self.force;
        self.previous_moment = self.moment;
    }

    /// Work the wall did on the particles over the step of length `dt` that just ended, by the
    /// trapezoidal rule on its rigid motion: -(F0 + F1)/2 . v dt - (M0 + M1)/2 . w dt (the
    /// particles feel minus the load on the wall).
    pub(crate) fn step_work(&self, dt: f64) -> f64 {
        -0.5 * (self.previous_force + self.force).dot(self.step_velocity) * dt
            - 0.5 * (self.previous_moment + self.moment).dot(self.step_angular_velocity) * dt
    }

    /// Signed distance, nearest point and normal (towards `x`) in world coordinates.
    #[inline]
    pub fn nearest(&self, x: D::Vector) -> Option<(f64, D::Vector, D::Vector)> {
        if !self.moved {
            return wall_distance::<D>(&self.shape, x);
        }
        let local = self.pivot0 + D::unrotate_vector(self.rotation, x - self.pivot);
        let (d, p, n) = wall_distance::<D>(&self.shape, local)?;
        Some((
            d,
            self.pivot + D::rotate_vector(self.rotation, p - self.pivot0),
            D::rotate_vector(self.rotation, n),
        ))
    }

    /// The world position now of the point that was at `y` when the wall was created.
    pub fn to_world(&self, y: D::Vector) -> D::Vector {
        self.pivot + D::rotate_vector(self.rotation, y - self.pivot0)
    }

    /// Velocity of the wall's material at world point `x`.
    #[inline]
    pub fn velocity_at(&self, x: D::Vector) -> D::Vector {
        self.velocity + D::spin_velocity(self.angular_velocity, x - self.pivot)
    }

    /// Sets the servo's velocity for the next step from the load just computed.
    pub(crate) fn update_servo(&mut self, dt: f64) {
        let Some(s) = self.servo else { return };
        let stress = s.stress(self.force);
        self.velocity = s.direction * s.speed(stress, self.normal_stiffness, self.normal_damping, dt);
    }
}
