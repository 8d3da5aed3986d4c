//! The joint-law trait of block contacts, and the linear Coulomb slip joint (UDEC's
//! joint-area-contact Coulomb slip model, *Constitutive Models*, sec. 1.3).
//!
//! A block sub-contact (a corner on an edge, 2D) carries a normal and a shear stress on its
//! length L (per unit thickness), updated each step from the increments of the relative
//! displacement in its frame: du_n, closure positive, and du_s along the edge. The stage
//! multiplies the stresses by L for the forces, as UDEC does: F_n = sigma_n L, F_s = tau L.
//! Stresses, compression positive, in Pa; stiffnesses per area in Pa/m.
//!
//! Coulomb slip: sigma_n += k_n du_n; in tension beyond the tensile strength T (sigma_n <
//! -T) the joint fails and carries nothing while it stays open (the opening is kept, so
//! that it carries again from where its sides meet); tau += k_s du_s, capped at tau_max = c + sigma_n
//! tan(phi); when the cap is reached the joint fails (c and T lost, phi becomes the residual
//! phi_r) and slides on at the residual strength, and dilates: sigma_n += k_n tan(psi)
//! |du_s^p|. A sliding step dissipates the work of the step's mean shear stress less the
//! change of the elastic energy (see `slip`): tau du_s while it slides steadily, the whole
//! brittle drop from peak to residual when it fails; less what the dilation stores in the
//! normal spring, which the plastic work pays for (and which a held normal load takes back
//! as the sides part). That is the work the energy ledger
//! books for the step (the force at t over the mean of the displacements before and after),
//! so that it closes exactly.

use crate::BlockError;
use dem_core::{acute_angle, non_negative, positive};
use std::fmt::Debug;

/// What a joint law returns for one step of one sub-contact.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct JointStress {
    /// Normal stress sigma_n (Pa, compression positive).
    pub normal: f64,
    /// Shear stress tau (Pa, along the increments' shear axis).
    pub shear: f64,
    /// True when the joint slid this step.
    pub slipping: bool,
    /// Set the step the joint failed (lost its cohesion and tensile strength).
    pub failed: bool,
    /// Energy slip dissipated this step, per area (J/m^2).
    pub dissipated: f64,
}

/// A joint constitutive law of block contacts.
pub trait BlockJointLaw: Send + Sync {
    /// The parameters of a joint.
    type Params: Copy + Debug + PartialEq + Send + Sync;
    /// What one sub-contact carries from step to step.
    type State: Copy + Debug + PartialEq + Send + Sync;

    /// Checks the parameters, naming the offending value.
    fn validate(&self, params: &Self::Params) -> Result<(), BlockError>;

    /// The state of a new sub-contact: unloaded, intact.
    fn new_state(&self, params: &Self::Params) -> Self::State;

    /// Updates `state` by the increments `du_n` (m, closure positive) and `du_s` (m).
    fn stress(&self, params: &Self::Params, state: &mut Self::State, du_n: f64, du_s: f64) -> JointStress;

    /// The normal and shear stiffness now (Pa/m), for the time step.
    fn stiffness(&self, params: &Self::Params, state: &Self::State) -> (f64, f64);

    /// The elastic energy held per area (J/m^2).
    fn strain_energy(&self, params: &Self::Params, state: &Self::State) -> f64;
}

/// The return of the elastic trial shear stress `before + ks du` to the strength `limit`
/// (Pa) at the shear stiffness `ks` (Pa/m): the stress tau, the plastic slip |trial - tau| /
/// ks (m) and the energy dissipated, (before + tau) (trial - tau) / (2 ks) (J/m^2): the work
/// of the mean stress over the step, (before + tau) du / 2, less the change of the elastic
/// energy, (tau^2 - before^2) / (2 ks). That is tau du while the joint slides steadily, and
/// takes the released elastic energy with it when the strength drops. `None` within the
/// limit.
pub(crate) fn slip(before: f64, du: f64, limit: f64, ks: f64) -> Option<(f64, f64, f64)> {
    let trial = before + ks * du;
    (trial.abs() > limit).then(|| {
        let shear = limit.copysign(trial);
        (
            shear,
            (trial - shear).abs() / ks,
            (before + shear) * (trial - shear) / (2.0 * ks),
        )
    })
}

/// The work of dilation over a step (J/m^2): the opening `opening` (m) it pressed into the
/// joint at the step's mean normal stress, from `before` to `after` (Pa). With it taken from
/// the plastic work, the work of the stresses over the step in the ledger's trapezoid form is
/// stored or dissipated exactly.
pub(crate) fn dilation_work(before: f64, after: f64, opening: f64) -> f64 {
    0.5 * (before + after) * opening
}

/// The Coulomb slip joint's parameters.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CoulombParams {
    /// Normal stiffness k_n (Pa/m).
    pub normal_stiffness: f64,
    /// Shear stiffness k_s (Pa/m).
    pub shear_stiffness: f64,
    /// Friction angle phi (rad) while intact.
    pub friction: f64,
    /// Residual friction angle phi_r (rad) after failure.
    pub residual_friction: f64,
    /// Cohesion c (Pa).
    pub cohesion: f64,
    /// Tensile strength T (Pa).
    pub tensile_strength: f64,
    /// Dilation angle psi (rad).
    pub dilation: f64,
}

impl CoulombParams {
    /// A frictional joint (no cohesion, tension or dilation; phi_r = phi), checked.
    pub fn frictional(normal_stiffness: f64, shear_stiffness: f64, friction: f64) -> Result<Self, BlockError> {
        let p = Self {
            normal_stiffness,
            shear_stiffness,
            friction,
            residual_friction: friction,
            cohesion: 0.0,
            tensile_strength: 0.0,
            dilation: 0.0,
        };
        CoulombSlip.validate(&p)?;
        Ok(p)
    }
}

/// The Coulomb slip joint's state.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CoulombState {
    /// k_n times the closure and the dilation (Pa): the normal stress while the joint is
    /// closed; negative once it has failed and opened, by k_n times the opening.
    pub normal: f64,
    /// tau (Pa).
    pub shear: f64,
    /// True once the joint has failed.
    pub failed: bool,
}

/// The normal stress a Coulomb joint carries: none once failed and open.
fn carried(s: &CoulombState) -> f64 {
    if s.failed {
        s.normal.max(0.0)
    } else {
        s.normal
    }
}

/// The linear Coulomb slip joint. See the module docs.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CoulombSlip;

impl dem_core::FormatName for CoulombSlip {
    fn format_name() -> String {
        "coulomb-slip".into()
    }
}

impl BlockJointLaw for CoulombSlip {
    type Params = CoulombParams;
    type State = CoulombState;

    fn validate(&self, p: &CoulombParams) -> Result<(), BlockError> {
        positive("joint normal stiffness (Pa/m)", p.normal_stiffness)?;
        positive("joint shear stiffness (Pa/m)", p.shear_stiffness)?;
        acute_angle("joint friction angle (rad)", p.friction)?;
        acute_angle("joint residual friction angle (rad)", p.residual_friction)?;
        acute_angle("joint dilation angle (rad)", p.dilation)?;
        non_negative("joint cohesion (Pa)", p.cohesion)?;
        non_negative("joint tensile strength (Pa)", p.tensile_strength)?;
        Ok(())
    }

    fn new_state(&self, _: &CoulombParams) -> CoulombState {
        CoulombState::default()
    }

    fn stress(&self, p: &CoulombParams, s: &mut CoulombState, du_n: f64, du_s: f64) -> JointStress {
        let mut out = JointStress::default();
        let carried_before = carried(s);
        let tension = if s.failed { 0.0 } else { p.tensile_strength };
        s.normal += p.normal_stiffness * du_n;
        if s.normal < -tension {
            // Open (or torn apart): nothing carried. The normal stress stays k_n times the
            // (negative) closure, so that the joint closes again where its sides meet.
            out.failed = !s.failed;
            s.failed = true;
            s.shear = 0.0;
            return out;
        }
        let (cohesion, friction) = if s.failed {
            (0.0, p.residual_friction)
        } else {
            (p.cohesion, p.friction)
        };
        // tan(phi) >= phi: in compression a trial within c + sigma_n phi is within the
        // strength, and the tangent is needed only beyond it.
        let trial = s.shear + p.shear_stiffness * du_s;
        let sure = s.normal >= 0.0 && trial.abs() <= cohesion + s.normal * friction;
        let limit = if sure {
            f64::INFINITY
        } else {
            (cohesion + s.normal * friction.tan()).max(0.0)
        };
        if let Some((shear, plastic, dissipated)) = slip(s.shear, du_s, limit, p.shear_stiffness) {
            out.slipping = true;
            out.failed = !s.failed;
            s.failed = true;
            s.shear = shear;
            // The dilation presses the normal spring: the work of the step's mean normal
            // stress over it came out of the plastic work, which it does not dissipate.
            let opening = p.dilation.tan() * plastic;
            s.normal += p.normal_stiffness * opening;
            out.dissipated = dissipated - dilation_work(carried_before, s.normal, opening);
        } else {
            s.shear = trial;
        }
        out.normal = s.normal;
        out.shear = s.shear;
        out
    }

    fn stiffness(&self, p: &CoulombParams, _: &CoulombState) -> (f64, f64) {
        (p.normal_stiffness, p.shear_stiffness)
    }

    fn strain_energy(&self, p: &CoulombParams, s: &CoulombState) -> f64 {
        let carried = carried(s);
        0.5 * (carried * carried / p.normal_stiffness + s.shear * s.shear / p.shear_stiffness)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint() -> CoulombParams {
        CoulombParams {
            normal_stiffness: 1e10,
            shear_stiffness: 5e9,
            friction: 35f64.to_radians(),
            residual_friction: 25f64.to_radians(),
            cohesion: 1e6,
            tensile_strength: 0.5e6,
            dilation: 0.0,
        }
    }

    /// Direct shear at sigma_n = 2 MPa: tau rises with slope k_s to c + sigma_n tan(35 deg) =
    /// 2.40042 MPa, where the joint fails, and from the next step slides on at sigma_n
    /// tan(25 deg) = 0.93262 MPa, dissipating tau du a step; exact to round-off.
    #[test]
    fn direct_shear_rises_to_the_peak_then_slides_at_the_residual() {
        let (law, p) = (CoulombSlip, joint());
        let mut s = law.new_state(&p);
        law.stress(&p, &mut s, 2e6 / p.normal_stiffness, 0.0);
        let peak = 1e6 + 2e6 * 35f64.to_radians().tan();
        let residual = 2e6 * 25f64.to_radians().tan();
        let du = 1e-6;
        let mut failed_at = None;
        for k in 1..=1000 {
            let out = law.stress(&p, &mut s, 0.0, du);
            let elastic = p.shear_stiffness * du * k as f64;
            if elastic <= peak {
                assert!(
                    (out.shear - elastic).abs() < 1e-9 * elastic && !out.slipping,
                    "{k}: {out:?}"
                );
            } else if failed_at.is_none() {
                failed_at = Some(k);
                assert!((out.shear - peak).abs() < 1e-9 * peak && out.failed, "{k}: {out:?}");
            } else {
                assert!((out.shear - residual).abs() < 1e-9 * residual, "{k}: {out:?}");
                if k > failed_at.unwrap() + 1 {
                    let steady = residual * du;
                    assert!((out.dissipated - steady).abs() < 1e-9 * steady, "{k}: {out:?}");
                }
            }
            assert_eq!(out.normal, 2e6);
        }
        assert_eq!(failed_at, Some((peak / (p.shear_stiffness * du)).floor() as usize + 1));
        assert!(s.failed);
    }

    /// Pulled apart beyond its tensile strength the joint fails and carries nothing; pressed
    /// again it takes compression only (no tension left); sliding with dilation raises
    /// sigma_n by k_n tan(psi) times the slip.
    #[test]
    fn tension_fails_the_joint_and_slip_dilates_it() {
        let law = CoulombSlip;
        let p = joint();
        let mut s = law.new_state(&p);
        let out = law.stress(&p, &mut s, -0.4e6 / p.normal_stiffness, 0.0);
        assert!((out.normal + 0.4e6).abs() < 1e-6 && !out.failed);
        let out = law.stress(&p, &mut s, -0.2e6 / p.normal_stiffness, 0.0);
        assert!(out.failed && out.normal == 0.0 && s.failed);
        let out = law.stress(&p, &mut s, -1e-9, 0.0);
        assert!(!out.failed && out.normal == 0.0);
        // Open by 0.6 MPa / k_n + 1 nm: closing by 1 nm less carries nothing yet, by 1 um
        // more carries k_n times that 1 um (compression only, once failed).
        let open = 0.6e6 / p.normal_stiffness + 1e-9;
        let out = law.stress(&p, &mut s, open - 1e-9, 0.0);
        assert!(out.normal == 0.0 && law.strain_energy(&p, &s) == 0.0, "{out:?}");
        let out = law.stress(&p, &mut s, 1e-9 + 1e-6, 0.0);
        assert!((out.normal - p.normal_stiffness * 1e-6).abs() < 1e-3, "{out:?}");
        let psi = 10f64.to_radians();
        let dilating = CoulombParams {
            dilation: psi,
            cohesion: 0.0,
            ..joint()
        };
        let mut s = law.new_state(&dilating);
        law.stress(&dilating, &mut s, 1e6 / p.normal_stiffness, 0.0);
        let mut slip = 0.0;
        let mut last = 0.0;
        for _ in 0..400 {
            let before = s.shear;
            let out = law.stress(&dilating, &mut s, 0.0, 1e-6);
            if out.slipping {
                slip += 1e-6 - (out.shear - before) / p.shear_stiffness;
            }
            last = out.normal;
        }
        let expected = 1e6 + p.normal_stiffness * psi.tan() * slip;
        assert!(
            slip > 0.0 && (last - expected).abs() < 1e-6 * expected,
            "{last} {expected}"
        );
    }

    /// The energy the law books closes with the work of its stresses over each increment
    /// (the trapezoid of the stresses before and after, the ledger's form) to round-off,
    /// through loading, failure, dilating slip, a reversal and unloading: W = the
    /// elastic energy's change + what slip dissipated.
    #[test]
    fn the_work_of_the_stresses_is_stored_or_dissipated() {
        let law = CoulombSlip;
        let p = CoulombParams {
            dilation: 10f64.to_radians(),
            ..joint()
        };
        let mut s = law.new_state(&p);
        let (mut work, mut dissipated) = (0.0, 0.0);
        let (mut normal, mut shear) = (0.0, 0.0);
        let path = [
            (2e-4, 0.0, 10),
            (0.0, 1e-3, 200),
            (-1e-6, -1e-3, 100),
            (-5e-5, 2e-4, 20),
        ];
        for (du_n, du_s, steps) in path {
            for _ in 0..steps {
                let (dn, ds) = (du_n / steps as f64, du_s / steps as f64);
                let out = law.stress(&p, &mut s, dn, ds);
                work += 0.5 * (normal + out.normal) * dn + 0.5 * (shear + out.shear) * ds;
                dissipated += out.dissipated;
                (normal, shear) = (out.normal, out.shear);
            }
        }
        let stored = law.strain_energy(&p, &s);
        assert!(s.failed && dissipated > 0.0);
        assert!(
            (work - stored - dissipated).abs() < 1e-9 * work.abs().max(dissipated),
            "{work} {stored} {dissipated}"
        );
    }

    /// In tension (sigma_n = -0.3 MPa, within T) the strength c + sigma_n tan(35 deg) =
    /// 0.78994 MPa lies below c + sigma_n phi: a trial between the two slips back to it. In
    /// compression a trial between c + sigma_n phi and the strength holds.
    #[test]
    fn the_strength_is_c_plus_sigma_n_tan_phi_in_tension_and_compression() {
        let (law, p) = (CoulombSlip, joint());
        let (phi, c) = (p.friction, p.cohesion);
        let mut s = law.new_state(&p);
        law.stress(&p, &mut s, -0.3e6 / p.normal_stiffness, 0.0);
        let strength = c - 0.3e6 * phi.tan();
        let between = 0.5 * (strength + c - 0.3e6 * phi);
        let out = law.stress(&p, &mut s, 0.0, between / p.shear_stiffness);
        assert!(
            out.slipping && (out.shear - strength).abs() < 1e-9 * strength,
            "{out:?} {strength}"
        );
        let mut s = law.new_state(&p);
        law.stress(&p, &mut s, 2e6 / p.normal_stiffness, 0.0);
        let between = 0.5 * (c + 2e6 * phi + c + 2e6 * phi.tan());
        let out = law.stress(&p, &mut s, 0.0, between / p.shear_stiffness);
        assert!(!out.slipping && (out.shear - between).abs() < 1e-9 * between, "{out:?}");
    }

    #[test]
    fn bad_parameters_are_refused_naming_the_value() {
        let mut p = joint();
        p.cohesion = -1.0;
        let e = CoulombSlip.validate(&p).unwrap_err();
        assert!(
            e.to_string().contains("joint cohesion") && e.to_string().contains("-1"),
            "{e}"
        );
        let e = CoulombParams::frictional(1e10, 0.0, 0.5).unwrap_err();
        assert!(e.to_string().contains("shear stiffness"), "{e}");
        let e = CoulombParams::frictional(1e10, 1e10, 2.0).unwrap_err();
        assert!(
            e.to_string().contains("friction angle") && e.to_string().contains('2'),
            "{e}"
        );
    }
}
