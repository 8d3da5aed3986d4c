//! Walls as bodies: a shape with a pose that moves with a prescribed velocity (translation and
//! rotation) or under a servo, and the force and moment the particles exert on it.
//!
//! The pose maps the shape's creation-time coordinates y to the world: x = c + q (y - c0),
//! with c the wall's pivot (c0 at creation, moving with the wall's translation) and q its
//! orientation; the wall's material velocity at x is v + w x (x - c).
//!
//! Servo (PFC's wall servo, Itasca PFC manual "servo-controlled walls"): each step the wall's
//! speed along its loading direction d is set to v = G (sigma_target - sigma), with
//! sigma = -F . d / A the compressive stress the particles put on it and
//! G = alpha A / (k_n dt + c_n), k_n the summed normal stiffness of its contacts and c_n their
//! summed normal dashpot coefficients. Then one step changes the stress by at most
//! (k_n dt + c_n) v / A = alpha (sigma_target - sigma): the error shrinks by the factor
//! (1 - alpha) per step whatever the number of contacts, stable for 0 < alpha < 1. (Without
//! the c_n term a stiff dashpot turns the servo into an oscillator.)
//! Without contacts the wall approaches at the maximum speed (it stays where it is when its
//! target is zero).

use crate::wall::{wall_distance, WallDim};
use dem_core::{finite_vector, non_negative, open_fraction, positive, Dim, InputError, Vector};

/// Servo settings of a wall.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(bound = ""))]
pub struct Servo<D: Dim> {
    /// Unit loading direction: the way the wall moves to compress the sample.
    pub direction: D::Vector,
    /// Area over which the stress is measured (m^2; 2D: length x unit thickness).
    pub area: f64,
    /// Target compressive stress (Pa), >= 0.
    pub target_stress: f64,
    /// Fraction alpha of the stress error corrected per step, in (0, 1); PFC uses 0.5.
    pub gain_fraction: f64,
    /// Largest wall speed (m/s), > 0.
    pub max_speed: f64,
}

impl<D: Dim> Servo<D> {
    /// Checks the values; the direction is normalised.
    pub fn validate(mut self) -> Result<Self, InputError> {
        finite_vector("servo direction", self.direction)?;
        let len = positive("servo direction length", self.direction.norm())?;
        self.direction = self.direction * (1.0 / len);
        positive("servo area", self.area)?;
        non_negative("servo target stress", self.target_stress)?;
        positive("servo max speed", self.max_speed)?;
        open_fraction("servo gain fraction", self.gain_fraction)?;
        Ok(self)
    }
}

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
        let error = s.target_stress - self.stress(s.direction, s.area);
        let speed = if self.normal_stiffness > 0.0 {
            s.gain_fraction * s.area / (self.normal_stiffness * dt + self.normal_damping) * error
        } else if error != 0.0 {
            s.max_speed * error.signum()
        } else {
            // Nothing to correct (a zero target and no contact): the wall stays.
            0.0
        };
        self.velocity = s.direction * speed.clamp(-s.max_speed, s.max_speed);
    }
}
