//! Time step policy and the critical time-step estimate.
//!
//! For a mass m on a spring k the central-difference scheme is stable for dt < 2 sqrt(m/k)
//! (Cundall & Strack 1979). A particle with several contacts is bounded by the sum of their
//! stiffnesses; PFC's estimate, used here, is dt_crit = min over particles of sqrt(m / k_t) and
//! sqrt(I / k_r), where k_t sums the translational stiffnesses (normal + shear) of its
//! interactions and k_r the rotational ones (k_s r^2 per contact), times a safety factor
//! (default 0.8). This is half the single-spring limit, which leaves room for chains of
//! particles moving against each other (highest mode of a chain: omega = 2 sqrt(k/m)).
//! Dashpots shorten it ([`damped_step`]): the stages report their coefficients beside their
//! stiffnesses, and with none the estimate is PFC's.

use crate::error::{positive, InputError};

/// Default safety factor on the critical time-step estimate.
pub const DEFAULT_SAFETY: f64 = 0.8;

/// How the time step is chosen.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum TimeStep {
    /// The estimate times the safety factor, recomputed every step (PFC's automatic mode).
    Auto,
    /// A fixed step, checked against the estimate when set and every
    /// [`crate::WorldConfig::time_step_check_interval`] steps; a step above the estimate is an
    /// error.
    Fixed(f64),
    /// A fixed step that is never checked: for experts who know the stiffness to come. The
    /// stability guard still stops a run that blows up.
    FixedUnchecked(f64),
}

impl TimeStep {
    /// The fixed step, if any.
    pub fn fixed(self) -> Option<f64> {
        match self {
            TimeStep::Auto => None,
            TimeStep::Fixed(dt) | TimeStep::FixedUnchecked(dt) => Some(dt),
        }
    }

    pub(crate) fn validate(self) -> Result<(), InputError> {
        if let Some(dt) = self.fixed() {
            positive("time step", dt)?;
        }
        Ok(())
    }
}

/// The per-particle sums the stages add to for the critical time step
/// ([`crate::ForceStage::add_stiffness`]); index `i` of each column is particle `i`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StiffnessSums {
    /// Translational stiffness k_t (N/m): normal plus shear stiffness of each interaction.
    pub translational: Vec<f64>,
    /// Rotational stiffness k_r (N m/rad).
    pub rotational: Vec<f64>,
    /// Translational dashpot coefficient c_t (N s/m): normal plus shear coefficient of each
    /// interaction.
    pub damping: Vec<f64>,
    /// Rotational dashpot coefficient c_r (N m s/rad).
    pub rotational_damping: Vec<f64>,
}

impl StiffnessSums {
    /// Every column of `n` zeros, reusing the storage.
    pub fn reset(&mut self, n: usize) {
        for c in [
            &mut self.translational,
            &mut self.rotational,
            &mut self.damping,
            &mut self.rotational_damping,
        ] {
            c.clear();
            c.resize(n, 0.0);
        }
    }
}

/// The critical step of one degree of freedom of inertia `m` on a spring `k` and a dashpot
/// `c`, at half the stability limit of the cycle: m / (sqrt(k m + c^2) + c), which is
/// sqrt(m/k) without a dashpot and m / (2 c) without a spring.
///
/// With the dashpot fed the velocity at t extrapolated from the last two half-step ones,
/// v(t) = v(t - dt/2) + dt/2 a(t - dt) (as dem-contact's laws do), the cycle is stable for omega dt < 2 (sqrt(1 + 4 zeta^2) - 2 zeta), omega^2 = k/m,
/// zeta = c / (2 sqrt(k m)) (the characteristic polynomial of the step at eigenvalue -1); half
/// of that bound is the expression above. Damping shrinks the bound: zeta = 0.5 leaves 41% of
/// the undamped step, zeta = 0.9 leaves 26%.
#[inline]
pub fn damped_step(m: f64, k: f64, c: f64) -> f64 {
    if c == 0.0 {
        // PFC's estimate, in its own arithmetic (a scene without dashpots keeps its bits).
        return (m / k).sqrt();
    }
    m / ((k * m + c * c).sqrt() + c)
}

/// The critical time step of each particle from its stiffness and damping sums ([`damped_step`]
/// for translation and, with `rotation`, for rotation), minimised; `None` when no stiffness or
/// damping is present.
pub fn critical_time_step(mass: &[f64], inertia: &[f64], sums: &StiffnessSums, rotation: bool) -> Option<f64> {
    let mut dt = f64::INFINITY;
    for i in 0..mass.len() {
        let (k, c) = (sums.translational[i], sums.damping[i]);
        if k > 0.0 || c > 0.0 {
            dt = dt.min(damped_step(mass[i], k, c));
        }
        let (k, c) = (sums.rotational[i], sums.rotational_damping[i]);
        if rotation && (k > 0.0 || c > 0.0) {
            dt = dt.min(damped_step(inertia[i], k, c));
        }
    }
    dt.is_finite().then_some(dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sums(kt: &[f64], kr: &[f64], ct: &[f64]) -> StiffnessSums {
        StiffnessSums {
            translational: kt.to_vec(),
            rotational: kr.to_vec(),
            damping: ct.to_vec(),
            rotational_damping: vec![0.0; kt.len()],
        }
    }

    #[test]
    fn estimate_is_min_over_particles_and_rotation() {
        let s = sums(&[1.0, 1.0], &[1.0, 0.0], &[0.0, 0.0]);
        assert_eq!(critical_time_step(&[1.0, 4.0], &[0.1, 1.0], &s, false), Some(1.0));
        let dt = critical_time_step(&[1.0, 4.0], &[0.1, 1.0], &s, true);
        assert!((dt.unwrap() - 0.1f64.sqrt()).abs() < 1e-15);
        assert_eq!(
            critical_time_step(&[1.0], &[1.0], &sums(&[0.0], &[0.0], &[0.0]), true),
            None
        );
    }

    /// The damped step is half the stability bound 2 (sqrt(1 + 4 zeta^2) - 2 zeta) / omega
    /// (checked at zeta = 0.5: 2 (sqrt 2 - 1)), and a pure dashpot gives m / (2 c).
    #[test]
    fn damping_shortens_the_step() {
        let (m, k) = (2.0f64, 8.0f64); // omega = 2
        let c = 2.0 * 0.5 * (k * m).sqrt(); // zeta = 0.5
        let dt = critical_time_step(&[m], &[1.0], &sums(&[k], &[0.0], &[c]), false).unwrap();
        let bound = 2.0 * (2f64.sqrt() - 1.0) / 2.0;
        assert!((dt - 0.5 * bound).abs() < 1e-15, "{dt} against {bound}");
        let dt = critical_time_step(&[m], &[1.0], &sums(&[0.0], &[0.0], &[4.0]), false);
        assert_eq!(dt, Some(0.25));
    }
}
