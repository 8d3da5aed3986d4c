//! Dimension abstraction: one source for 2D (discs) and 3D (spheres).
//!
//! [`D2`] and [`D3`] are zero-sized markers. Each names its position vector (`DVec2`, `DVec3`),
//! its angular quantity (a scalar about the out-of-plane axis in 2D, a `DVec3` in 3D) and its
//! orientation (an angle in 2D, a unit quaternion in 3D), plus the few operations that differ.

use crate::lanes::{self, F64s, Simd, V2s, V3s};
use glam::{DQuat, DVec2, DVec3};
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// `serde::Serialize + DeserializeOwned` when the `serde` feature is on, nothing otherwise:
/// the bound that lets state types be saved in restart files only when asked for.
#[cfg(feature = "serde")]
pub trait MaybeSerde: serde::Serialize + serde::de::DeserializeOwned {}
#[cfg(feature = "serde")]
impl<T: serde::Serialize + serde::de::DeserializeOwned> MaybeSerde for T {}
/// `serde::Serialize + DeserializeOwned` when the `serde` feature is on, nothing otherwise.
#[cfg(not(feature = "serde"))]
pub trait MaybeSerde {}
#[cfg(not(feature = "serde"))]
impl<T> MaybeSerde for T {}

/// A small fixed-size real vector (a scalar counts as a vector of one component).
pub trait Vector:
    Copy
    + Debug
    + PartialEq
    + Default
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MaybeSerde
    + bytemuck::Pod
{
    /// Lanes of this quantity, for kernels that evaluate [`lanes::LANES`] contacts at once.
    type Lanes<T: Simd>: lanes::Lanes<T, Scalar = Self>;
    /// Number of components.
    const N: usize;
    /// The zero vector.
    const ZERO: Self;
    /// Sets every entry of `s` to [`Vector::ZERO`], as one byte fill (components are f64,
    /// whose zero is all-zero bits): a memset, which on large buffers writes whole cache
    /// lines without reading them first.
    fn fill_zero(s: &mut [Self]) {
        bytemuck::cast_slice_mut::<Self, u8>(s).fill(0);
    }
    /// Scalar product.
    fn dot(self, other: Self) -> f64;
    /// Component `i` (`i < N`).
    fn get(self, i: usize) -> f64;
    /// Sets component `i` (`i < N`).
    fn set(&mut self, i: usize, value: f64);
    /// Applies `f` to every component.
    fn map(self, f: impl Fn(f64) -> f64) -> Self;
    /// Component-wise minimum.
    fn min_elem(self, other: Self) -> Self;
    /// Component-wise maximum.
    fn max_elem(self, other: Self) -> Self;
    /// Squared Euclidean norm.
    #[inline]
    fn norm_squared(self) -> f64 {
        self.dot(self)
    }
    /// Euclidean norm.
    #[inline]
    fn norm(self) -> f64 {
        self.dot(self).sqrt()
    }
    /// True when every component is finite.
    fn all_finite(self) -> bool {
        (0..Self::N).all(|i| self.get(i).is_finite())
    }
    /// This vector turned into the plane normal to the unit `normal`, keeping its magnitude:
    /// its part along the normal removed, the rest scaled by sqrt(1 + x), x = s^2 / p^2 (s
    /// the part removed, p what is left). How a stored shear force or moment follows its
    /// contact plane as the plane turns. The plane turns little in a step, so x is usually
    /// tiny: below 1e-8, 1 + x/2 is exact to x^2/8 < 2e-17, well under an ulp, and needs no
    /// square root. A zero vector stays as it is; one along the normal becomes zero.
    #[inline(always)]
    fn turned_into_plane(self, normal: Self) -> Self {
        let old = self.norm_squared();
        if old > 0.0 {
            let off_plane = self.dot(normal);
            let projected = self - normal * off_plane;
            let (p2, s2) = (projected.norm_squared(), off_plane * off_plane);
            if p2 <= 0.0 {
                Self::ZERO
            } else if s2 < 1e-8 * p2 {
                projected * (1.0 + 0.5 * (s2 / p2))
            } else {
                projected * (old / p2).sqrt()
            }
        } else {
            self
        }
    }
}

impl Vector for f64 {
    type Lanes<T: Simd> = F64s<T>;
    const N: usize = 1;
    const ZERO: Self = 0.0;
    #[inline]
    fn dot(self, other: Self) -> f64 {
        self * other
    }
    #[inline]
    fn get(self, _i: usize) -> f64 {
        self
    }
    #[inline]
    fn set(&mut self, _i: usize, value: f64) {
        *self = value;
    }
    #[inline]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        f(self)
    }
    #[inline]
    fn min_elem(self, other: Self) -> Self {
        self.min(other)
    }
    #[inline]
    fn max_elem(self, other: Self) -> Self {
        self.max(other)
    }
}

macro_rules! glam_vector {
    ($t:ty, $lanes:ident, $n:expr) => {
        impl Vector for $t {
            type Lanes<T: Simd> = $lanes<T>;
            const N: usize = $n;
            const ZERO: Self = <$t>::ZERO;
            #[inline]
            fn dot(self, other: Self) -> f64 {
                <$t>::dot(self, other)
            }
            #[inline]
            fn get(self, i: usize) -> f64 {
                self[i]
            }
            #[inline]
            fn set(&mut self, i: usize, value: f64) {
                self[i] = value;
            }
            #[inline]
            fn map(self, f: impl Fn(f64) -> f64) -> Self {
                <$t>::map(self, f)
            }
            #[inline]
            fn min_elem(self, other: Self) -> Self {
                self.min(other)
            }
            #[inline]
            fn max_elem(self, other: Self) -> Self {
                self.max(other)
            }
            #[inline]
            fn all_finite(self) -> bool {
                self.is_finite()
            }
        }
    };
}
glam_vector!(DVec2, V2s, 2);
glam_vector!(DVec3, V3s, 3);

/// The spatial dimension of a scene (saved as `2d` or `3d`, [`crate::FormatName`]).
pub trait Dim:
    Copy + Clone + Debug + Default + PartialEq + Send + Sync + 'static + MaybeSerde + crate::FormatName
{
    /// Positions, velocities and forces.
    type Vector: Vector;
    /// Angular velocities and moments: the out-of-plane component in 2D, a vector in 3D.
    type Angular: Vector;
    /// Orientation: an angle (rad, counter-clockwise) in 2D, a unit quaternion in 3D.
    type Rotation: Copy + Debug + Default + PartialEq + Send + Sync + 'static + MaybeSerde;
    /// "2D" or "3D".
    const NAME: &'static str;
    /// Number of translational degrees of freedom per particle.
    const DIM: usize;
    /// Number of rotational degrees of freedom per particle.
    const ANGULAR_DOF: usize;
    /// Moment of inertia of a solid particle of unit mass and unit radius:
    /// 1/2 for a disc, 2/5 for a sphere (I = factor * m * r^2).
    const SOLID_INERTIA_FACTOR: f64;

    /// The orientation of a particle that has not turned.
    fn identity_rotation() -> Self::Rotation;
    /// Moment of a force `f` applied at lever arm `r` from the centre: `r x f`.
    fn cross(r: Self::Vector, f: Self::Vector) -> Self::Angular;
    /// Velocity of a point at lever arm `r` on a body spinning at `w`: `w x r`.
    fn spin_velocity(w: Self::Angular, r: Self::Vector) -> Self::Vector;
    /// [`Dim::cross`] in every lane, with the same arithmetic.
    fn cross_lanes<T: Simd>(r: VectorLanes<Self, T>, f: VectorLanes<Self, T>) -> AngularLanes<Self, T>;
    /// [`Dim::spin_velocity`] in every lane, with the same arithmetic.
    fn spin_velocity_lanes<T: Simd>(w: AngularLanes<Self, T>, r: VectorLanes<Self, T>) -> VectorLanes<Self, T>;
    /// Orientation after turning at angular velocity `w` for `dt`.
    fn rotate(q: Self::Rotation, w: Self::Angular, dt: f64) -> Self::Rotation;
    /// True when every component of an orientation is finite.
    fn rotation_finite(q: Self::Rotation) -> bool;
    /// The vector `v` turned by the orientation `q`.
    fn rotate_vector(q: Self::Rotation, v: Self::Vector) -> Self::Vector;
    /// The vector `v` turned back by `q` (the inverse of [`Dim::rotate_vector`]).
    fn unrotate_vector(q: Self::Rotation, v: Self::Vector) -> Self::Vector;
    /// The angle (rad, >= 0) of the rotation that takes orientation `a` to `b`.
    fn angle_between(a: Self::Rotation, b: Self::Rotation) -> f64;
    /// Volume of a particle of radius `r`: a disc of unit thickness in 2D, a sphere in 3D.
    fn particle_volume(r: f64) -> f64;
    /// The vector embedded in 3D (z = 0 in 2D), for output.
    fn to_3d(v: Self::Vector) -> DVec3;
    /// The first `DIM` components of a 3D vector.
    fn from_3d(v: DVec3) -> Self::Vector;
    /// A unit vector along axis `axis` (`axis < DIM`).
    fn unit(axis: usize) -> Self::Vector {
        let mut v = Self::Vector::ZERO;
        v.set(axis, 1.0);
        v
    }
    /// The part of the angular quantity `w` perpendicular to the unit vector `n`:
    /// w - (w . n) n in 3D, w itself in 2D (n x (w x n), which is both): the bending part of a
    /// relative spin or a couple at a contact or bond of normal `n`.
    fn angular_across(w: Self::Angular, n: Self::Vector) -> Self::Angular {
        Self::cross(n, Self::spin_velocity(w, n))
    }
    /// A couple kept across the unit normal `n` as `n` turns ([`Vector::turned_into_plane`]
    /// in 3D); in 2D every couple is across the plane's normal already, and is returned as is.
    fn angular_turned_into_plane(w: Self::Angular, n: Self::Vector) -> Self::Angular;
}

/// Lanes of a dimension's vectors.
pub type VectorLanes<D, T> = <<D as Dim>::Vector as Vector>::Lanes<T>;
/// Lanes of a dimension's angular quantities.
pub type AngularLanes<D, T> = <<D as Dim>::Angular as Vector>::Lanes<T>;

/// Two dimensions: discs of unit thickness in the x-y plane (plane stress on rigid cylinders).
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct D2;

/// Three dimensions: spheres.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct D3;

impl Dim for D2 {
    type Vector = DVec2;
    type Angular = f64;
    type Rotation = f64;
    const NAME: &'static str = "2D";
    const DIM: usize = 2;
    const ANGULAR_DOF: usize = 1;
    const SOLID_INERTIA_FACTOR: f64 = 0.5;

    #[inline]
    fn identity_rotation() -> f64 {
        0.0
    }
    #[inline]
    fn cross(r: DVec2, f: DVec2) -> f64 {
        r.x * f.y - r.y * f.x
    }
    #[inline]
    fn angular_turned_into_plane(w: f64, _: DVec2) -> f64 {
        w
    }
    #[inline]
    fn spin_velocity(w: f64, r: DVec2) -> DVec2 {
        DVec2::new(-w * r.y, w * r.x)
    }
    #[inline(always)]
    fn cross_lanes<T: Simd>(r: V2s<T>, f: V2s<T>) -> F64s<T> {
        r.cross(f)
    }
    #[inline(always)]
    fn spin_velocity_lanes<T: Simd>(w: F64s<T>, r: V2s<T>) -> V2s<T> {
        V2s {
            x: -w * r.y,
            y: w * r.x,
        }
    }
    #[inline]
    fn rotate(q: f64, w: f64, dt: f64) -> f64 {
        q + w * dt
    }
    fn rotation_finite(q: f64) -> bool {
        q.is_finite()
    }
    #[inline]
    fn rotate_vector(q: f64, v: DVec2) -> DVec2 {
        DVec2::from_angle(q).rotate(v)
    }
    #[inline]
    fn unrotate_vector(q: f64, v: DVec2) -> DVec2 {
        DVec2::from_angle(-q).rotate(v)
    }
    fn angle_between(a: f64, b: f64) -> f64 {
        (b - a).abs()
    }
    #[inline]
    fn particle_volume(r: f64) -> f64 {
        std::f64::consts::PI * r * r
    }
    #[inline]
    fn to_3d(v: DVec2) -> DVec3 {
        v.extend(0.0)
    }
    #[inline]
    fn from_3d(v: DVec3) -> DVec2 {
        v.truncate()
    }
}

impl Dim for D3 {
    type Vector = DVec3;
    type Angular = DVec3;
    type Rotation = DQuat;
    const NAME: &'static str = "3D";
    const DIM: usize = 3;
    const ANGULAR_DOF: usize = 3;
    const SOLID_INERTIA_FACTOR: f64 = 0.4;

    #[inline]
    fn identity_rotation() -> DQuat {
        DQuat::IDENTITY
    }
    #[inline]
    fn cross(r: DVec3, f: DVec3) -> DVec3 {
        r.cross(f)
    }
    #[inline]
    fn angular_turned_into_plane(w: DVec3, n: DVec3) -> DVec3 {
        w.turned_into_plane(n)
    }
    #[inline]
    fn spin_velocity(w: DVec3, r: DVec3) -> DVec3 {
        w.cross(r)
    }
    #[inline(always)]
    fn cross_lanes<T: Simd>(r: V3s<T>, f: V3s<T>) -> V3s<T> {
        r.cross(f)
    }
    #[inline(always)]
    fn spin_velocity_lanes<T: Simd>(w: V3s<T>, r: V3s<T>) -> V3s<T> {
        w.cross(r)
    }
    /// q <- exp(w dt / 2) q, renormalised: exact for a constant spin over the step.
    fn rotate(q: DQuat, w: DVec3, dt: f64) -> DQuat {
        let angle = w.length() * dt;
        if angle == 0.0 {
            return q;
        }
        (DQuat::from_axis_angle(w / w.length(), angle) * q).normalize()
    }
    fn rotation_finite(q: DQuat) -> bool {
        q.is_finite()
    }
    #[inline]
    fn rotate_vector(q: DQuat, v: DVec3) -> DVec3 {
        q * v
    }
    #[inline]
    fn unrotate_vector(q: DQuat, v: DVec3) -> DVec3 {
        q.inverse() * v
    }
    fn angle_between(a: DQuat, b: DQuat) -> f64 {
        a.angle_between(b)
    }
    #[inline]
    fn particle_volume(r: f64) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * r * r * r
    }
    #[inline]
    fn to_3d(v: DVec3) -> DVec3 {
        v
    }
    #[inline]
    fn from_3d(v: DVec3) -> DVec3 {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planar_3d_cross_matches_2d() {
        let r = DVec2::new(0.3, -1.2);
        let f = DVec2::new(2.0, 0.7);
        let m2 = D2::cross(r, f);
        let m3 = D3::cross(r.extend(0.0), f.extend(0.0));
        assert_eq!(m3.x, 0.0);
        assert_eq!(m3.y, 0.0);
        assert!((m3.z - m2).abs() < 1e-15);
        let w = 1.7;
        let v2 = D2::spin_velocity(w, r);
        let v3 = D3::spin_velocity(DVec3::new(0.0, 0.0, w), r.extend(0.0));
        assert!((v3.truncate() - v2).length() < 1e-15);
    }

    #[test]
    fn rotate_and_unrotate_are_inverse_and_agree_in_the_plane() {
        let v = DVec2::new(0.3, -1.1);
        let r2 = D2::rotate_vector(0.7, v);
        assert!((D2::unrotate_vector(0.7, r2) - v).length() < 1e-15);
        let q = D3::rotate(DQuat::IDENTITY, DVec3::new(0.0, 0.0, 0.7), 1.0);
        assert!((D3::rotate_vector(q, v.extend(0.0)).truncate() - r2).length() < 1e-15);
        assert!((D3::angle_between(DQuat::IDENTITY, q) - 0.7).abs() < 1e-12);
        assert!((D2::angle_between(0.2, 0.9) - 0.7).abs() < 1e-15);
    }

    #[test]
    fn quaternion_rotation_turns_by_w_dt() {
        let q = D3::rotate(DQuat::IDENTITY, DVec3::new(0.0, 0.0, 2.0), 0.25);
        let x = q * DVec3::X;
        assert!((x - DVec3::new(0.5f64.cos(), 0.5f64.sin(), 0.0)).length() < 1e-14);
    }
}
