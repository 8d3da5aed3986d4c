//! The linear contact law of Cundall & Strack (1979) and PFC's linear model.
//!
//! * Normal: F_n = k_n delta - c_n v_n, no tension: the total is clipped at zero unless
//!   `dashpot_tension` lets the dashpot pull (the classic spring-dashpot oscillator, whose
//!   restitution is exp(-pi beta / sqrt(1 - beta^2))).
//! * Shear: incremental, F_s <- F_s - k_s v_t dt (kept as a force, rotated with the contact
//!   plane), limited by Coulomb slip |F_s| <= mu F_n (Cundall & Strack 1979, eqs. 4-6);
//!   a shear dashpot -c_s v_t acts in parallel when the contact does not slip.
//! * Stored energy: F_n^2 / (2 k_n) + |F_s|^2 / (2 k_s).

use crate::dashpot::Dashpot;
use crate::law::{update_shear_force, ContactInput, ContactLaw, ContactOutput, Stiffness};
use dem_core::{non_negative, positive, Dim, InputError, Vector};

/// Parameters of the linear law for one material pair.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LinearParams {
    /// Normal stiffness k_n (N/m), > 0.
    pub normal_stiffness: f64,
    /// Shear stiffness k_s (N/m), > 0.
    pub shear_stiffness: f64,
    /// Friction coefficient mu, >= 0.
    pub friction: f64,
    /// Normal dashpot.
    pub normal_damping: Dashpot,
    /// Shear dashpot.
    pub shear_damping: Dashpot,
    /// Let the normal dashpot pull (total normal force may be negative while in contact).
    pub dashpot_tension: bool,
}

impl LinearParams {
    /// Spring stiffnesses and friction, without dashpots.
    pub fn new(normal_stiffness: f64, shear_stiffness: f64, friction: f64) -> Result<Self, InputError> {
        Self {
            normal_stiffness,
            shear_stiffness,
            friction,
            normal_damping: Dashpot::None,
            shear_damping: Dashpot::None,
            dashpot_tension: false,
        }
        .validate()
    }
    /// With a normal dashpot.
    pub fn with_normal_damping(mut self, d: Dashpot) -> Result<Self, InputError> {
        self.normal_damping = d.validate()?;
        Ok(self)
    }
    /// With a shear dashpot.
    pub fn with_shear_damping(mut self, d: Dashpot) -> Result<Self, InputError> {
        self.shear_damping = d.validate()?;
        Ok(self)
    }
    /// Lets the normal dashpot pull.
    pub fn with_dashpot_tension(mut self, on: bool) -> Self {
        self.dashpot_tension = on;
        self
    }
    /// Checks every field.
    pub fn validate(self) -> Result<Self, InputError> {
        positive("normal stiffness", self.normal_stiffness)?;
        positive("shear stiffness", self.shear_stiffness)?;
        non_negative("friction coefficient", self.friction)?;
        self.normal_damping.validate()?;
        self.shear_damping.validate()?;
        Ok(self)
    }
}

/// Per-contact state of the linear law: the shear force on body 2.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ShearForce<V> {
    /// Shear spring force (N).
    pub force: V,
}

/// The linear spring law with Coulomb slip and optional dashpots.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LinearLaw;

impl<D: Dim> ContactLaw<D> for LinearLaw {
    type Params = LinearParams;
    type State = ShearForce<D::Vector>;

    #[inline(always)]
    fn force(&self, p: &LinearParams, c: &ContactInput<D>, state: &mut Self::State) -> ContactOutput<D> {
        let vn = c.relative_velocity.dot(c.normal);
        let cn = p.normal_damping.coefficient(c.effective_mass, p.normal_stiffness);
        let spring = p.normal_stiffness * c.overlap;
        let mut fn_total = spring - cn * vn;
        if !p.dashpot_tension {
            fn_total = fn_total.max(0.0);
        }
        let fn_dashpot = fn_total - spring;
        let vt = c.relative_velocity - c.normal * vn;
        let friction_dissipated = update_shear_force::<D>(
            &mut state.force,
            c.normal,
            vt,
            p.shear_stiffness,
            p.friction,
            fn_total.max(0.0),
            c.dt,
        );
        let mut shear = state.force;
        let mut viscous = -fn_dashpot * vn * c.dt;
        if friction_dissipated == 0.0 {
            let cs = p.shear_damping.coefficient(c.effective_mass, p.shear_stiffness);
            if cs > 0.0 {
                shear -= vt * cs;
                viscous += cs * vt.norm_squared() * c.dt;
            }
        }
        ContactOutput {
            force: c.normal * fn_total + shear,
            normal_force: fn_total,
            strain_energy: 0.5 * spring * c.overlap + 0.5 * state.force.norm_squared() / p.shear_stiffness,
            friction_dissipated,
            viscous_dissipated: viscous,
        }
    }

    fn stiffness(&self, p: &LinearParams, _overlap: f64, _r: f64) -> Stiffness {
        Stiffness {
            normal: p.normal_stiffness,
            shear: p.shear_stiffness,
        }
    }

    fn normal_damping(&self, p: &LinearParams, m: f64, _overlap: f64, _r: f64) -> f64 {
        p.normal_damping.coefficient(m, p.normal_stiffness)
    }
}
