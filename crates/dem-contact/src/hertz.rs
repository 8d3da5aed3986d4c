//! The Hertz-Mindlin contact law (Hertz 1882; Mindlin 1949, no-slip simplification as in
//! PFC's Hertz model, LIGGGHTS and Yade's `Law2_ScGeom_MindlinPhys_Mindlin`).
//!
//! * Normal: F_n = 4/3 E* sqrt(R*) delta^(3/2), tangent stiffness k_n = 2 E* sqrt(R* delta);
//!   optional dashpot c_n = 2 beta sqrt(m* k_n), beta given directly or from a coefficient
//!   of restitution by the law's own impact equation ([`HertzParams::with_restitution`]); no
//!   tension unless the dashpot may pull ([`HertzParams::with_dashpot_tension`]).
//! * Shear: tangent stiffness k_s = 8 G* sqrt(R* delta); the shear force is kept as a force,
//!   rotated into the current tangent plane and incremented by -k_s v_t dt, so a stiffness
//!   that changes with the overlap acts on increments only; Coulomb limit mu F_n.
//! * E* = 1 / ((1 - nu1^2)/E1 + (1 - nu2^2)/E2), G* = 1 / (2(2 - nu1)(1 + nu1)/E1 +
//!   2(2 - nu2)(1 + nu2)/E2); R* and m* are the effective radius and mass.
//! * Stored energy: 8/15 E* sqrt(R*) delta^(5/2) + |F_s|^2 / (2 k_s).
//!
//! In 2D the same sphere formulas are applied to discs, as PFC2D does; the impact solution
//! (contact time, peak overlap) is then the same function of m*, R*, E* and the speed.

use crate::law::{update_shear_force, ContactInput, ContactLaw, ContactOutput, Stiffness};
use crate::linear::ShearForce;
use dem_core::{finite, non_negative, positive, Dim, InputError, Vector};

/// Elastic properties of one material.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ElasticMaterial {
    /// Young's modulus E (Pa), > 0.
    pub young: f64,
    /// Poisson's ratio nu, in (-1, 0.5).
    pub poisson: f64,
    /// Friction coefficient, >= 0.
    pub friction: f64,
}

impl ElasticMaterial {
    /// Checks the values.
    pub fn new(young: f64, poisson: f64, friction: f64) -> Result<Self, InputError> {
        positive("Young's modulus", young)?;
        finite("Poisson's ratio", poisson)?;
        if !(poisson > -1.0 && poisson < 0.5) {
            return Err(InputError::OutOfRange {
                what: "Poisson's ratio",
                range: "(-1, 0.5)",
                value: poisson,
            });
        }
        non_negative("friction coefficient", friction)?;
        Ok(Self {
            young,
            poisson,
            friction,
        })
    }
}

/// Parameters of the Hertz-Mindlin law for one material pair.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HertzParams {
    /// Effective Young's modulus E* (Pa).
    pub effective_young: f64,
    /// Effective shear modulus G* (Pa).
    pub effective_shear: f64,
    /// Friction coefficient.
    pub friction: f64,
    /// Fraction of critical damping of the normal dashpot, in [0, 1).
    pub damping_ratio: f64,
    /// Let the normal dashpot pull (the total normal force may be negative while in contact).
    #[cfg_attr(feature = "serde", serde(default))]
    pub dashpot_tension: bool,
}

impl HertzParams {
    /// The pair of two materials: E*, G* as above, mu = min(mu1, mu2), no damping.
    pub fn pair(a: &ElasticMaterial, b: &ElasticMaterial) -> Self {
        let e = 1.0 / ((1.0 - a.poisson * a.poisson) / a.young + (1.0 - b.poisson * b.poisson) / b.young);
        let g = 1.0
            / (2.0 * (2.0 - a.poisson) * (1.0 + a.poisson) / a.young
                + 2.0 * (2.0 - b.poisson) * (1.0 + b.poisson) / b.young);
        Self {
            effective_young: e,
            effective_shear: g,
            friction: a.friction.min(b.friction),
            damping_ratio: 0.0,
            dashpot_tension: false,
        }
    }
    /// A particle of material `m` against a rigid wall (infinite modulus): E* = E / (1 - nu^2),
    /// G* = E / (2 (2 - nu)(1 + nu)), the particle's friction, no damping.
    pub fn rigid_wall(m: &ElasticMaterial) -> Self {
        Self {
            effective_young: m.young / (1.0 - m.poisson * m.poisson),
            effective_shear: m.young / (2.0 * (2.0 - m.poisson) * (1.0 + m.poisson)),
            friction: m.friction,
            damping_ratio: 0.0,
            dashpot_tension: false,
        }
    }
    /// Lets the normal dashpot pull (call before [`HertzParams::with_restitution`], whose
    /// mapping depends on it).
    pub fn with_dashpot_tension(mut self, on: bool) -> Self {
        self.dashpot_tension = on;
        self
    }
    /// With the normal dashpot that gives the coefficient of restitution `e` in a head-on
    /// impact, exactly for this law: beta from the law's own impact equation
    /// ([`crate::analytic::hertz_damping_for_restitution`]), which for Hertz contacts depends
    /// on e alone. (The linear spring's rule beta = -ln e / sqrt(pi^2 + ln^2 e), applied to
    /// this dashpot, gives e = 0.52 for 0.5.) `e` must lie in (e(beta = 0.999), 1]: down to
    /// 0.12 without dashpot tension, any e > 0 with it.
    pub fn with_restitution(self, e: f64) -> Result<Self, InputError> {
        finite("coefficient of restitution", e)?;
        match crate::analytic::hertz_damping_for_restitution(e, self.dashpot_tension) {
            Some(beta) => self.with_damping(beta),
            None => Err(InputError::OutOfRange {
                what: "coefficient of restitution (Hertz dashpot, beta < 1)",
                range: "(e(0.999), 1]",
                value: e,
            }),
        }
    }
    /// With a normal dashpot of critical ratio `beta` in [0, 1).
    pub fn with_damping(mut self, beta: f64) -> Result<Self, InputError> {
        finite("critical damping ratio", beta)?;
        if !(0.0..1.0).contains(&beta) {
            return Err(InputError::OutOfRange {
                what: "critical damping ratio",
                range: "[0, 1)",
                value: beta,
            });
        }
        self.damping_ratio = beta;
        Ok(self)
    }
}

/// The Hertz-Mindlin law.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HertzMindlin {
    /// Overlap, as a fraction of the effective radius, at which the tangent stiffness is taken
    /// for particles not yet in contact (the conservative time-step estimate). 0 means 0.01.
    pub reference_overlap: f64,
}

impl dem_core::FormatName for HertzMindlin {
    fn format_name() -> String {
        "hertz-mindlin".into()
    }
}

impl<D: Dim> ContactLaw<D> for HertzMindlin {
    type Params = HertzParams;
    type State = ShearForce<D::Vector>;

    fn can_exchange_bodies(&self) -> bool {
        true
    }

    fn exchange_bodies(&self, state: &mut Self::State) {
        state.exchange();
    }

    #[inline]
    fn force(&self, p: &HertzParams, c: &ContactInput<D>, state: &mut Self::State) -> ContactOutput<D> {
        let a = (c.effective_radius * c.overlap).sqrt(); // contact radius
        let kn = 2.0 * p.effective_young * a;
        let ks = 8.0 * p.effective_shear * a;
        let spring = 2.0 / 3.0 * kn * c.overlap; // 4/3 E* sqrt(R*) delta^(3/2)
                                                 // The dashpot takes the normal velocity at t (no touch weighting: its force grows
                                                 // from zero as delta^(1/4) where the contact begins, it does not jump), the shear
                                                 // spring the motion of the step.
        let vn_now = c.normal_velocity_at_t;
        let cn = 2.0 * p.damping_ratio * (c.effective_mass * kn).sqrt();
        let pushed = spring - cn * vn_now;
        let fn_total = if p.dashpot_tension { pushed } else { pushed.max(0.0) };
        let vt = c.relative_velocity - c.normal * c.relative_velocity.dot(c.normal);
        let friction_dissipated = if ks > 0.0 {
            update_shear_force::<D>(&mut state.force, c.normal, vt, ks, p.friction, fn_total.max(0.0), c.dt)
        } else {
            state.force = D::Vector::ZERO;
            0.0
        };
        let shear_energy = if ks > 0.0 {
            0.5 * state.force.norm_squared() / ks
        } else {
            0.0
        };
        ContactOutput {
            force: c.normal * fn_total + state.force,
            moment: D::Angular::ZERO,
            normal_force: fn_total,
            strain_energy: 0.4 * spring * c.overlap + shear_energy,
            friction_dissipated,
            viscous_dissipated: -(fn_total - spring) * vn_now * c.dt,
        }
    }

    fn normal_damping(&self, p: &HertzParams, m: f64, overlap: f64, r: f64) -> f64 {
        2.0 * p.damping_ratio * (m * 2.0 * p.effective_young * (r * overlap).sqrt()).sqrt()
    }

    fn uses_velocity_at_t(&self, p: &HertzParams) -> bool {
        p.damping_ratio > 0.0
    }

    fn stiffness(&self, p: &HertzParams, overlap: f64, r: f64) -> Stiffness {
        let frac = if self.reference_overlap > 0.0 {
            self.reference_overlap
        } else {
            0.01
        };
        let a = (r * overlap.max(frac * r)).sqrt();
        Stiffness {
            normal: 2.0 * p.effective_young * a,
            shear: 8.0 * p.effective_shear * a,
            rolling: 0.0,
        }
    }
}
