//! Per-bond properties drawn from a seeded distribution: the scatter of cement strength that
//! makes a bonded sample crack progressively (Potyondy & Cundall 2004 give strengths as mean
//! and standard deviation).

use dem_core::{finite, positive, InputError};
use rand::{Rng, RngExt};

/// The distribution of one per-bond property (a strength, a stiffness), in its own unit.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Spread {
    /// The same value for every bond.
    Constant(f64),
    /// Normal with mean `mean` > 0 and standard deviation `std_dev` >= 0, truncated above zero
    /// (a draw <= 0 is drawn again, which keeps at least half of the draws).
    Normal {
        /// Mean of the untruncated normal.
        mean: f64,
        /// Its standard deviation.
        std_dev: f64,
    },
    /// Weibull, P(X <= x) = 1 - exp(-(x / scale)^shape), scale > 0, shape > 0: drawn by
    /// inverting it, x = scale (-ln(1 - u))^(1 / shape).
    Weibull {
        /// Scale lambda (the 63rd percentile).
        scale: f64,
        /// Shape k (Weibull's modulus).
        shape: f64,
    },
}

impl Spread {
    /// Checks the parameters, naming `what` and the offending value.
    pub fn validate(&self, what: &'static str) -> Result<(), InputError> {
        match *self {
            Spread::Constant(v) => {
                positive(what, v)?;
            }
            Spread::Normal { mean, std_dev } => {
                positive(what, mean)?;
                finite(what, std_dev)?;
                dem_core::non_negative(what, std_dev)?;
            }
            Spread::Weibull { scale, shape } => {
                positive(what, scale)?;
                positive(what, shape)?;
            }
        }
        Ok(())
    }

    /// The same distribution with every draw times `factor` (> 0): a constant, a normal's
    /// mean and deviation, a Weibull's scale.
    pub fn scaled(self, factor: f64) -> Self {
        match self {
            Spread::Constant(v) => Spread::Constant(v * factor),
            Spread::Normal { mean, std_dev } => Spread::Normal {
                mean: mean * factor,
                std_dev: std_dev * factor,
            },
            Spread::Weibull { scale, shape } => Spread::Weibull {
                scale: scale * factor,
                shape,
            },
        }
    }

    /// One draw.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match *self {
            Spread::Constant(v) => v,
            Spread::Normal { mean, std_dev } => loop {
                let x = mean + std_dev * standard_normal(rng);
                if x > 0.0 {
                    return x;
                }
            },
            Spread::Weibull { scale, shape } => {
                let u: f64 = rng.random();
                scale * (-(1.0 - u).ln()).powf(1.0 / shape)
            }
        }
    }
}

/// A standard normal draw by the Box-Muller transform (of two uniforms, the first in (0, 1]).
fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let u1 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn moments(s: Spread, n: usize) -> (f64, f64) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let x: Vec<f64> = (0..n).map(|_| s.sample(&mut rng)).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64;
        (mean, var.sqrt())
    }

    /// 1e5 draws: mean and standard deviation within 1% of the distribution's (normal far
    /// from zero: 100 and 20; Weibull k = 1, the exponential: mean = sd = scale; k = 2: mean
    /// scale sqrt(pi)/2, sd scale sqrt(1 - pi/4)).
    #[test]
    fn draws_have_the_distributions_moments() {
        let (m, s) = moments(
            Spread::Normal {
                mean: 100.0,
                std_dev: 20.0,
            },
            100_000,
        );
        assert!(
            (m / 100.0 - 1.0).abs() < 1e-2 && (s / 20.0 - 1.0).abs() < 1e-2,
            "{m} {s}"
        );
        let (m, s) = moments(Spread::Weibull { scale: 5.0, shape: 1.0 }, 100_000);
        assert!((m / 5.0 - 1.0).abs() < 1e-2 && (s / 5.0 - 1.0).abs() < 1e-2, "{m} {s}");
        let (m, s) = moments(Spread::Weibull { scale: 5.0, shape: 2.0 }, 100_000);
        let (em, es) = (
            5.0 * std::f64::consts::PI.sqrt() / 2.0,
            5.0 * (1.0 - std::f64::consts::PI / 4.0).sqrt(),
        );
        assert!((m / em - 1.0).abs() < 1e-2 && (s / es - 1.0).abs() < 1e-2, "{m} {s}");
        assert_eq!(moments(Spread::Constant(3.0), 10), (3.0, 0.0));
        // Scaled, every draw is the same draw times the factor.
        let w = Spread::Weibull { scale: 5.0, shape: 2.0 };
        let (a, b) = (moments(w, 1000), moments(w.scaled(3.0), 1000));
        assert!((b.0 - 3.0 * a.0).abs() < 1e-12 * b.0 && (b.1 - 3.0 * a.1).abs() < 1e-12 * b.1);
    }

    /// A normal of mean 1 and deviation 2 keeps only its positive draws.
    #[test]
    fn the_truncated_normal_draws_above_zero() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
        let s = Spread::Normal {
            mean: 1.0,
            std_dev: 2.0,
        };
        assert!((0..10_000).all(|_| s.sample(&mut rng) > 0.0));
    }

    #[test]
    fn bad_spreads_are_refused_with_their_value() {
        let e = Spread::Normal {
            mean: -5.0,
            std_dev: 1.0,
        }
        .validate("bond tensile strength");
        assert!(
            matches!(e, Err(InputError::NotPositive { value, .. }) if value == -5.0),
            "{e:?}"
        );
        assert!(Spread::Normal {
            mean: 5.0,
            std_dev: -1.0
        }
        .validate("x")
        .is_err());
        assert!(Spread::Weibull { scale: 1.0, shape: 0.0 }.validate("x").is_err());
        assert!(Spread::Constant(f64::NAN).validate("x").is_err());
    }
}
