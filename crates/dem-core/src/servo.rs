//! A servo-controlled boundary (Itasca PFC manual, "servo-controlled walls"): each step the
//! boundary's speed along its loading direction d is set to v = G (sigma_target - sigma),
//! sigma = -F . d / A the compressive stress the bodies put on it (F their force on it, A
//! its area) and G = alpha A / (k_n dt + c_n), k_n the summed normal stiffness of its
//! contacts and c_n their summed normal dashpot coefficients. One step then changes the
//! stress by at most (k_n dt + c_n) v / A = alpha (sigma_target - sigma): the error shrinks by
//! the factor (1 - alpha) a step whatever the number of contacts, stable for 0 < alpha < 1
//! (without the c_n term a stiff dashpot turns the servo into an oscillator). Without
//! contacts the boundary approaches at the largest speed (it stays where it is when its
//! target is zero). dem-contact's walls and dem-blocky's blocks move by it.

use crate::{finite_vector, non_negative, open_fraction, positive, Dim, InputError, Vector};

/// A servo's settings.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(bound = ""))]
pub struct Servo<D: Dim> {
    /// Unit loading direction: the way the boundary moves to compress the sample.
    pub direction: D::Vector,
    /// Area over which the stress is measured (m^2; 2D: length x unit thickness).
    pub area: f64,
    /// Target compressive stress (Pa), >= 0.
    pub target_stress: f64,
    /// Fraction alpha of the stress error corrected per step, in (0, 1); PFC uses 0.5.
    pub gain_fraction: f64,
    /// Largest speed (m/s), > 0.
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

    /// The compressive stress (Pa) of the force `force` the bodies put on the boundary:
    /// -F . d / A.
    pub fn stress(&self, force: D::Vector) -> f64 {
        -force.dot(self.direction) / self.area
    }

    /// The speed along the direction for the next step (m/s, within the largest speed) at the
    /// compressive `stress` (Pa) the bodies put on the boundary now, its contacts' summed
    /// normal `stiffness` (N/m) and `damping` (N s/m), and the step `dt` (s).
    pub fn speed(&self, stress: f64, stiffness: f64, damping: f64, dt: f64) -> f64 {
        let error = self.target_stress - stress;
        let speed = if stiffness > 0.0 {
            self.gain_fraction * self.area / (stiffness * dt + damping) * error
        } else if error != 0.0 {
            self.max_speed * error.signum()
        } else {
            0.0
        };
        speed.clamp(-self.max_speed, self.max_speed)
    }
}
