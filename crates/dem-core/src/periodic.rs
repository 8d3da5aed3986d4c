//! Periodic boundaries: axes along which space repeats with a fixed period, as LAMMPS's
//! `boundary p` and PFC's periodic domain.
//!
//! Along a periodic axis k with lower bound lo_k and period L_k, every position is kept in
//! [lo_k, lo_k + L_k) (the world wraps a particle that leaves), and the vector between two
//! particles is the minimum image: d_k -> d_k - L_k round(d_k / L_k). With both positions in
//! the box |d_k| < L_k, so one correction by +-L_k suffices. A particle then interacts with
//! the nearest image of each other particle only, which is exact when the period is longer than
//! twice the interaction range; the broad phase demands three cells of at least that range per
//! period (see [`crate::grid::CellGrid::build`]).
//!
//! Velocities are not shifted across the boundary (no Lees-Edwards shear).

use crate::dim::Vector;
use crate::error::{finite, positive, InputError};
use crate::lanes::{Lanes, Simd};

/// One periodic axis: positions lie in [`lo`, `lo + length`).
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Period {
    /// Lower bound of the box along the axis (m).
    pub lo: f64,
    /// The period (m), > 0.
    pub length: f64,
}

/// Which axes are periodic, and their periods. The default has none.
///
/// A non-periodic axis is stored with an infinite period (and lower bound), so that the
/// minimum image and the wrap need no test of which axes are periodic: the comparisons with
/// an infinite bound are always false.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Periodic {
    lo: [f64; 3],
    length: [f64; 3],
}

impl Default for Periodic {
    fn default() -> Self {
        Self::NONE
    }
}

impl Periodic {
    /// No periodic axis.
    pub const NONE: Periodic = Periodic {
        lo: [f64::NEG_INFINITY; 3],
        length: [f64::INFINITY; 3],
    };

    /// Makes `axis` periodic over [`lo`, `lo + length`).
    pub fn with_axis(mut self, axis: usize, lo: f64, length: f64) -> Result<Self, InputError> {
        if axis >= 3 {
            return Err(InputError::InvalidShape {
                what: "periodic axis",
                detail: format!("axis {axis} does not exist (0, 1 or 2)"),
            });
        }
        check_axis(lo, length)?;
        self.lo[axis] = lo;
        self.length[axis] = length;
        Ok(self)
    }

    /// True when some axis is periodic.
    #[inline]
    pub fn is_periodic(&self) -> bool {
        self.length.iter().any(|l| l.is_finite())
    }

    /// The period of `axis`, if it is periodic.
    pub fn axis(&self, axis: usize) -> Option<Period> {
        let length = *self.length.get(axis)?;
        length.is_finite().then(|| Period {
            lo: self.lo[axis],
            length,
        })
    }

    /// Checks that the periodic axes exist in a space of `dims` dimensions and that their
    /// values are valid (for states read from outside).
    pub fn validate(&self, dims: usize) -> Result<(), InputError> {
        for k in 0..3 {
            let (lo, length) = (self.lo[k], self.length[k]);
            if lo == f64::NEG_INFINITY && length == f64::INFINITY {
                continue;
            }
            if k >= dims {
                return Err(InputError::InvalidShape {
                    what: "periodic axis",
                    detail: format!("axis {k} in a {dims}D space"),
                });
            }
            check_axis(lo, length)?;
        }
        Ok(())
    }

    /// The minimum image of a separation `d` between two positions inside the box.
    #[inline(always)]
    pub fn minimum_image<V: Vector>(&self, mut d: V) -> V {
        for k in 0..V::N {
            let (c, length) = (d.get(k), self.length[k]);
            let half = 0.5 * length;
            if c > half {
                d.set(k, c - length);
            } else if c < -half {
                d.set(k, c + length);
            }
        }
        d
    }

    /// The lower and upper bounds of the box per axis (-inf and +inf along non-periodic
    /// axes).
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let hi = |k: usize| {
            if self.length[k].is_finite() {
                self.lo[k] + self.length[k]
            } else {
                f64::INFINITY
            }
        };
        (self.lo, std::array::from_fn(hi))
    }

    /// [`Periodic::minimum_image`] in every lane, with the same comparisons and arithmetic.
    #[inline(always)]
    pub fn minimum_image_lanes<T: Simd, L: Lanes<T>>(&self, t: T, mut d: L) -> L {
        for k in 0..L::Scalar::N {
            let (c, length) = (d.component(k), self.length[k]);
            if length == f64::INFINITY {
                // Not periodic: the scalar comparisons are false, the component stays.
                continue;
            }
            let half = t.splat(0.5 * length);
            let length = t.splat(length);
            let image = c.gt(half).select(c - length, c.lt(-half).select(c + length, c));
            d.set_component(k, image);
        }
        d
    }

    /// `x` moved by whole periods into the box; unchanged along non-periodic axes, and
    /// unchanged (bit for bit) when already inside.
    #[inline(always)]
    pub fn wrap<V: Vector>(&self, mut x: V) -> V {
        for k in 0..V::N {
            let (c, lo, length) = (x.get(k), self.lo[k], self.length[k]);
            let hi = lo + length;
            if c < lo || c >= hi {
                let mut w = lo + (c - lo).rem_euclid(length);
                // Rounding can land exactly on the upper bound.
                if w >= hi {
                    w = lo;
                }
                x.set(k, w);
            }
        }
        x
    }
}

/// A periodic axis needs a finite lower bound and a finite, positive period.
fn check_axis(lo: f64, length: f64) -> Result<(), InputError> {
    finite("periodic lower bound", lo)?;
    positive("period", length)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn wrap_and_minimum_image() {
        let p = Periodic::NONE.with_axis(0, -1.0, 4.0).unwrap();
        let x = p.wrap(DVec3::new(3.5, 10.0, -7.0));
        assert_eq!(x, DVec3::new(-0.5, 10.0, -7.0));
        assert_eq!(p.wrap(DVec3::new(-1.0 - 9.0, 0.0, 0.0)).x, -1.0 + 3.0);
        // Inside stays bit-identical.
        let y = DVec3::new(0.1234567, 1.0, 2.0);
        assert_eq!(p.wrap(y), y);
        // A tiny negative excursion wraps below the upper bound.
        let z = p.wrap(DVec3::new(-1.0 - 1e-18, 0.0, 0.0));
        assert!(z.x >= -1.0 && z.x < 3.0, "{}", z.x);
        let d = p.minimum_image(DVec3::new(3.5, 3.5, -3.5));
        assert_eq!(d, DVec3::new(-0.5, 3.5, -3.5));
        assert_eq!(p.minimum_image(DVec3::new(-2.5, 0.0, 0.0)).x, 1.5);
        assert!(!Periodic::NONE.is_periodic() && p.is_periodic());
    }

    fn lane_minimum_image<T: crate::lanes::Simd>(t: T) {
        use crate::lanes::{Lanes, V3s, LANES};
        let p = Periodic::NONE
            .with_axis(0, -1.0, 4.0)
            .unwrap()
            .with_axis(2, 0.0, 3.0)
            .unwrap();
        let d: [DVec3; LANES] =
            std::array::from_fn(|l| DVec3::new(l as f64 - 3.6, 2.5 * l as f64, 1.5 - 0.41 * l as f64));
        let lanes = p.minimum_image_lanes(t, V3s::from_lanes(t, &d)).to_lanes();
        let mut moved = 0;
        for l in 0..LANES {
            assert_eq!(lanes[l], p.minimum_image(d[l]));
            moved += usize::from(lanes[l] != d[l]);
        }
        assert!(moved >= 3, "the sample must cross half a period: {moved}");
    }

    #[test]
    fn lane_minimum_image_equals_the_scalar_one() {
        crate::for_each_simd!(lane_minimum_image);
    }

    #[test]
    fn bad_axes_are_refused() {
        assert!(Periodic::NONE.with_axis(3, 0.0, 1.0).is_err());
        assert!(Periodic::NONE.with_axis(0, 0.0, 0.0).is_err());
        assert!(Periodic::NONE.with_axis(0, 0.0, f64::INFINITY).is_err());
        assert!(Periodic::NONE.with_axis(0, f64::NAN, 1.0).is_err());
        let p = Periodic::NONE.with_axis(2, 0.0, 1.0).unwrap();
        assert!(p.validate(2).is_err());
        assert!(p.validate(3).is_ok());
    }
}
