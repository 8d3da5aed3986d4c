//! Rolling resistance: the linear law with PFC's rolling-resistance couple (Itasca's
//! `rrlinear` model; Ai, Chen, Rotter & Ooi 2011, Powder Technology 206:269, their type C, an
//! elastic-perfectly-plastic spring, without its optional dashpot).
//!
//! The normal and shear parts are [`crate::LinearLaw`]'s. Beside them the contact carries a
//! couple M_r on body 2 (body 1 receiving -M_r), updated each step from the relative rotation:
//!
//! * dtheta_b = w_b dt, w_b = w_rel - (w_rel . n) n the bending part of the relative angular
//!   velocity w_rel = w_2 - w_1 (all of it in 2D);
//! * the stored couple is kept in the tangent plane as the normal turns (its normal part
//!   removed, its magnitude kept), then M_r <- M_r - k_r dtheta_b, with the rolling stiffness
//!   k_r = k_s R_bar^2 (PFC's rrlinear; R_bar the effective radius, the particle's radius
//!   against a wall);
//! * |M_r| <= mu_r R_bar F_n (F_n the normal force, >= 0): past it the couple is scaled back
//!   and the rolling slip dissipates mu_r R_bar F_n (|M_trial| - mu_r R_bar F_n) / k_r;
//! * stored energy |M_r|^2 / (2 k_r), added to the linear part's.
//!
//! A ball rolling on a plane with the couple at its limit decelerates at
//! a = -mu_r g / (1 + I / (m R^2)): 5/7 mu_r g for a sphere, 2/3 mu_r g for a disc
//! (`tests/rolling_resistance.rs` derives and checks the stopping distance).

use crate::law::{ContactInput, ContactLaw, ContactOutput, Stiffness};
use crate::linear::{LinearLaw, LinearParams, ShearForce};
use dem_core::{non_negative, Dim, FormatName, InputError, Vector};

/// Parameters of the rolling-resistance linear law for one material pair.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RollingParams {
    /// The linear part (normal and shear springs, friction, dashpots).
    pub linear: LinearParams,
    /// Rolling-resistance coefficient mu_r, >= 0 (dimensionless; the couple's limit is
    /// mu_r R_bar F_n).
    pub rolling_friction: f64,
}

impl RollingParams {
    /// The linear part and the rolling-resistance coefficient, checked.
    pub fn new(linear: LinearParams, rolling_friction: f64) -> Result<Self, InputError> {
        non_negative("rolling-resistance coefficient", rolling_friction)?;
        Ok(Self {
            linear: linear.validate()?,
            rolling_friction,
        })
    }
}

/// Per-contact state: the linear part's shear force and the rolling couple on body 2.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RollingState<V, A> {
    /// The shear force of the linear part.
    pub shear: ShearForce<V>,
    /// The rolling-resistance couple on body 2 (N m).
    pub couple: A,
}

/// The rolling-resistance linear law (PFC's `rrlinear`).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RollingLinearLaw;

impl FormatName for RollingLinearLaw {
    fn format_name() -> String {
        "rolling-linear".into()
    }
}

impl<D: Dim> ContactLaw<D> for RollingLinearLaw {
    type Params = RollingParams;
    type State = RollingState<D::Vector, D::Angular>;
    const ROLLING: bool = true;

    fn can_exchange_bodies(&self) -> bool {
        true
    }

    /// The shear force and the couple are on the other body, of opposite sign.
    fn exchange_bodies(&self, state: &mut Self::State) {
        state.shear.exchange();
        state.couple = state.couple * -1.0;
    }

    fn force(&self, p: &RollingParams, c: &ContactInput<D>, state: &mut Self::State) -> ContactOutput<D> {
        let mut out = <LinearLaw as ContactLaw<D>>::force(&LinearLaw, &p.linear, c, &mut state.shear);
        let r = c.effective_radius;
        let kr = p.linear.shear_stiffness * r * r;
        let mut couple = D::angular_turned_into_plane(state.couple, c.normal);
        couple -= D::angular_across(c.relative_spin, c.normal) * (kr * c.dt);
        let limit = p.rolling_friction * r * out.normal_force.max(0.0);
        let trial2 = couple.norm_squared();
        if trial2 > limit * limit {
            let trial = trial2.sqrt();
            out.friction_dissipated += limit * (trial - limit) / kr;
            couple = couple * (limit / trial);
        }
        state.couple = couple;
        out.moment = couple;
        out.strain_energy += 0.5 * couple.norm_squared() / kr;
        out
    }

    fn stiffness(&self, p: &RollingParams, overlap: f64, r: f64) -> Stiffness {
        Stiffness {
            rolling: p.linear.shear_stiffness * r * r,
            ..<LinearLaw as ContactLaw<D>>::stiffness(&LinearLaw, &p.linear, overlap, r)
        }
    }

    fn normal_damping(&self, p: &RollingParams, m: f64, overlap: f64, r: f64) -> f64 {
        <LinearLaw as ContactLaw<D>>::normal_damping(&LinearLaw, &p.linear, m, overlap, r)
    }

    fn shear_damping(&self, p: &RollingParams, m: f64, overlap: f64, r: f64) -> f64 {
        <LinearLaw as ContactLaw<D>>::shear_damping(&LinearLaw, &p.linear, m, overlap, r)
    }

    fn uses_velocity_at_t(&self, p: &RollingParams) -> bool {
        <LinearLaw as ContactLaw<D>>::uses_velocity_at_t(&LinearLaw, &p.linear)
    }
}
