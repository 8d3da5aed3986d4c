//! Viscous dashpots in parallel with contact springs.

use dem_core::lanes::{F64s, Simd};
use dem_core::{finite, non_negative, InputError};

/// A dashpot's coefficient rule: the force is -c v, with v the relative velocity component.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Dashpot {
    /// No dashpot.
    #[default]
    None,
    /// c = 2 beta sqrt(m_eff k), beta the fraction of critical damping in [0, 1)
    /// (PFC's linear model). A linear spring-dashpot contact then has the restitution
    /// coefficient e = exp(-pi beta / sqrt(1 - beta^2)).
    CriticalRatio(f64),
    /// c = m_eff gamma, gamma in 1/s (LAMMPS `gran/hooke`).
    MassProportional(f64),
}

impl Dashpot {
    /// The coefficient c (N s/m) for effective mass `m_eff` and stiffness `k`.
    #[inline]
    pub fn coefficient(self, m_eff: f64, k: f64) -> f64 {
        match self {
            Dashpot::None => 0.0,
            Dashpot::CriticalRatio(beta) => 2.0 * beta * (m_eff * k).sqrt(),
            Dashpot::MassProportional(gamma) => m_eff * gamma,
        }
    }

    /// [`Dashpot::coefficient`] in every lane, with the same arithmetic.
    #[inline(always)]
    pub fn coefficient_lanes<T: Simd>(self, t: T, m_eff: F64s<T>, k: F64s<T>) -> F64s<T> {
        match self {
            Dashpot::None => t.splat(0.0),
            Dashpot::CriticalRatio(beta) => t.splat(2.0 * beta) * (m_eff * k).sqrt(),
            Dashpot::MassProportional(gamma) => m_eff * t.splat(gamma),
        }
    }

    /// Checks the parameter.
    pub fn validate(self) -> Result<Self, InputError> {
        match self {
            Dashpot::None => {}
            Dashpot::CriticalRatio(beta) => {
                finite("critical damping ratio", beta)?;
                if !(0.0..1.0).contains(&beta) {
                    return Err(InputError::OutOfRange {
                        what: "critical damping ratio",
                        range: "[0, 1)",
                        value: beta,
                    });
                }
            }
            Dashpot::MassProportional(gamma) => {
                non_negative("dashpot gamma", gamma)?;
            }
        }
        Ok(self)
    }
}
