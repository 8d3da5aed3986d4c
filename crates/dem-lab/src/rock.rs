//! The micro-properties of a bonded-particle rock (Potyondy & Cundall 2004, IJRMMS 41:1329,
//! sec. 2 and table 1): grains joined by the linear contact and by parallel bonds, each set
//! by a modulus and a stiffness ratio rather than by stiffnesses, so that the macro
//! properties do not depend on the grain size.
//!
//! * Grain contact (the 2004 paper's ball stiffnesses in series): in 2D, discs of unit
//!   thickness t = 1 m, k_n = 2 t E_c for each ball and so k_n = t E_c for the contact, the same
//!   for every size; in 3D, k_n = 4 R E_c for each ball, k_n = 2 R E_c for a contact of two
//!   balls of radius R, with R the mean grain radius here (one stiffness for every pair, as
//!   dem-contact's pair table holds). k_s = k_n / (k_n / k_s).
//! * Cement: kn_bar = E_c_bar / (R_A + R_B) per bond, ks_bar = kn_bar / (kn_bar / ks_bar),
//!   radius lambda_bar min(R_A, R_B); strengths sigma_c and tau_c drawn per bond.

use dem_bonded::{ParallelBondParams, Spread, StrengthSpread};
use dem_contact::LinearParams;
use dem_core::{non_negative, positive, Dim, InputError};
use rand::Rng;

/// Micro-properties of a bonded-particle material (SI units). See the module docs.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct BondedMaterial {
    /// Grain density (kg/m^3).
    pub density: f64,
    /// Contact modulus E_c (Pa).
    pub contact_modulus: f64,
    /// Contact stiffness ratio k_n / k_s.
    pub contact_stiffness_ratio: f64,
    /// Grain friction coefficient mu (after genesis; genesis itself packs without friction).
    pub friction: f64,
    /// Bond radius multiplier lambda_bar.
    pub radius_multiplier: f64,
    /// Cement modulus E_c_bar (Pa).
    pub cement_modulus: f64,
    /// Cement stiffness ratio kn_bar / ks_bar.
    pub cement_stiffness_ratio: f64,
    /// Bond strengths sigma_c and tau_c (Pa), drawn per bond.
    pub strengths: StrengthSpread,
}

impl BondedMaterial {
    /// The 2004 paper's PFC2D granite (its table 1, the Lac du Bonnet calibration):
    /// E_c = E_c_bar = 62 GPa, k_n/k_s = kn_bar/ks_bar = 2.5, mu = 0.5, lambda_bar = 1,
    /// sigma_c = tau_c = 157 +- 36 MPa (normal), density 2630 kg/m^3; a starting point for
    /// calibration.
    pub fn granite_2004() -> Self {
        let strength = Spread::Normal {
            mean: 157e6,
            std_dev: 36e6,
        };
        Self {
            density: 2630.0,
            contact_modulus: 62e9,
            contact_stiffness_ratio: 2.5,
            friction: 0.5,
            radius_multiplier: 1.0,
            cement_modulus: 62e9,
            cement_stiffness_ratio: 2.5,
            strengths: StrengthSpread {
                tensile: strength,
                shear: strength,
            },
        }
    }

    /// This material with both moduli E_c and E_c_bar times `factor`: every stiffness scales
    /// with it, and so do the macroscopic moduli.
    pub fn with_moduli_scaled(mut self, factor: f64) -> Self {
        self.contact_modulus *= factor;
        self.cement_modulus *= factor;
        self
    }

    /// This material with both stiffness ratios k_n / k_s and kn_bar / ks_bar set to `ratio`,
    /// as the 2004 paper keeps them: the ratio sets Poisson's ratio.
    pub fn with_stiffness_ratio(mut self, ratio: f64) -> Self {
        self.contact_stiffness_ratio = ratio;
        self.cement_stiffness_ratio = ratio;
        self
    }

    /// This material with every bond strength (both spreads) times `factor`: the strength of
    /// the rock follows.
    pub fn with_strengths_scaled(mut self, factor: f64) -> Self {
        self.strengths.tensile = self.strengths.tensile.scaled(factor);
        self.strengths.shear = self.strengths.shear.scaled(factor);
        self
    }

    /// Checks every value, naming the first out of range.
    pub fn validate(&self) -> Result<(), InputError> {
        positive("grain density", self.density)?;
        positive("contact modulus", self.contact_modulus)?;
        positive("contact stiffness ratio", self.contact_stiffness_ratio)?;
        non_negative("grain friction", self.friction)?;
        positive("cement modulus", self.cement_modulus)?;
        positive("cement stiffness ratio", self.cement_stiffness_ratio)?;
        StrengthSpread::new(self.strengths.tensile, self.strengths.shear)?;
        // The bond's own checks on lambda_bar, with any valid stiffness and strength.
        self.bond_mean(1.0, 1.0).map(|_| ())
    }

    /// The grain contact for grains of mean radius `mean_radius` (used in 3D only), with
    /// friction `friction`.
    pub fn contact<D: Dim>(&self, mean_radius: f64, friction: f64) -> Result<LinearParams, InputError> {
        let kn = match D::DIM {
            2 => self.contact_modulus,
            _ => 2.0 * positive("mean grain radius", mean_radius)? * self.contact_modulus,
        };
        LinearParams::new(kn, kn / self.contact_stiffness_ratio, friction)
    }

    /// A bond between grains of radii `ra` and `rb` with the spreads' central strengths (a
    /// normal's mean, a Weibull's scale), which [`Self::bond`] replaces by draws.
    pub fn bond_mean(&self, ra: f64, rb: f64) -> Result<ParallelBondParams, InputError> {
        let kn = self.cement_modulus / (ra + rb);
        let mean = |s: Spread| match s {
            Spread::Constant(v) => v,
            Spread::Normal { mean, .. } => mean,
            Spread::Weibull { scale, .. } => scale,
        };
        ParallelBondParams::new(
            self.radius_multiplier,
            (kn, kn / self.cement_stiffness_ratio),
            (mean(self.strengths.tensile), mean(self.strengths.shear)),
        )
    }

    /// A bond between grains of radii `ra` and `rb`, its strengths drawn from `rng` (tensile,
    /// then shear).
    pub fn bond<R: Rng + ?Sized>(&self, ra: f64, rb: f64, rng: &mut R) -> Result<ParallelBondParams, InputError> {
        Ok(self.bond_mean(ra, rb)?.drawn(&self.strengths, rng))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem_core::{D2, D3};

    #[test]
    fn stiffnesses_follow_the_moduli() {
        let m = BondedMaterial::granite_2004();
        let c2 = m.contact::<D2>(0.0, 0.5).unwrap();
        assert_eq!((c2.normal_stiffness, c2.shear_stiffness), (62e9, 62e9 / 2.5));
        let c3 = m.contact::<D3>(1e-3, 0.5).unwrap();
        assert_eq!(c3.normal_stiffness, 2.0 * 1e-3 * 62e9);
        let b = m.bond_mean(1e-3, 3e-3).unwrap();
        assert_eq!(b.normal_stiffness, 62e9 / 4e-3);
        assert_eq!(b.shear_stiffness, 62e9 / 4e-3 / 2.5);
        assert_eq!(b.tensile_strength, 157e6);
    }

    #[test]
    fn bad_micro_properties_are_named() {
        let mut m = BondedMaterial::granite_2004();
        m.cement_modulus = -1.0;
        let e = m.validate().unwrap_err();
        assert!(e.to_string().contains("cement modulus"), "{e}");
        let mut m = BondedMaterial::granite_2004();
        m.radius_multiplier = 0.0;
        assert!(m.validate().unwrap_err().to_string().contains("radius multiplier"));
    }
}
