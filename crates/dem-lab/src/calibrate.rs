//! Calibration, micro to macro, in one call: the bonded material whose UCS tests give target
//! values of Young's modulus, Poisson's ratio and the UCS (Potyondy & Cundall 2004, sec. 3.2:
//! the macro properties follow the micro-properties by known scalings).
//!
//! Each trial makes a sample of the material for every seed (genesis, [`crate::genesis`]) and
//! runs its UCS test ([`crate::ucs`]), the seeds on rayon's threads with the `parallel`
//! feature; its result is the mean over the seeds. Three micro-parameters are solved for, one
//! per macro property, as the 2004 paper's procedure pairs them:
//!
//! * both moduli E_c and E_c_bar by one factor, for E: every stiffness scales with them and
//!   E with it, so the update is E_c <- E_c E_target / E (a secant through the origin);
//! * both stiffness ratios k_n/k_s = kn_bar/ks_bar = r, for nu: the first step inverts the
//!   Voigt estimate of a random packing, nu = (r - 1) / ((DIM + 1) r + 1) (2D:
//!   (k_n - k_s) / (3 k_n + k_s); 3D: (k_n - k_s) / (4 k_n + k_s)), shifted by what it missed
//!   at the last trial; later steps are secants through the last two trials (the estimate's
//!   again when they do not rise);
//! * every bond strength (both spreads) by one factor, for the UCS: sigma_c, tau_c <-
//!   (sigma_c, tau_c) UCS_target / UCS.
//!
//! The three updates are made together after each trial, until E, nu and the UCS all lie
//! within their tolerances.

use crate::genesis::{BondedSample, GenesisSpec};
use crate::platens::Loading;
use crate::rock::BondedMaterial;
use crate::ucs::uniaxial;
use crate::LabError;
use dem_contact::WallDim;
use dem_core::{positive, InputError};
use std::time::Instant;

/// Macroscopic targets.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Targets {
    /// Young's modulus (Pa).
    pub young: f64,
    /// Poisson's ratio.
    pub poisson: f64,
    /// Uniaxial compressive strength (Pa).
    pub ucs: f64,
}

impl Targets {
    /// Lac du Bonnet granite in the laboratory (Martin & Chandler 1994, IJRMMS 31:643):
    /// E = 69 GPa, nu = 0.26, UCS = 200 MPa.
    pub fn lac_du_bonnet() -> Self {
        Self {
            young: 69e9,
            poisson: 0.26,
            ucs: 200e6,
        }
    }
}

/// How close a calibration must come.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Tolerances {
    /// On E, relative.
    pub young: f64,
    /// On nu, absolute.
    pub poisson: f64,
    /// On the UCS, relative.
    pub ucs: f64,
}

impl Default for Tolerances {
    /// E within 3%, nu within 0.02, the UCS within 5%.
    fn default() -> Self {
        Self {
            young: 0.03,
            poisson: 0.02,
            ucs: 0.05,
        }
    }
}

/// What to calibrate and how.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationSpec<D: WallDim> {
    /// The sample of every trial; its material is the starting point.
    pub sample: GenesisSpec<D>,
    /// The seeds each trial averages over (at least one).
    pub seeds: Vec<u64>,
    /// The UCS tests' loading.
    pub loading: Loading,
    /// The targets.
    pub targets: Targets,
    /// Their tolerances.
    pub tolerances: Tolerances,
    /// Most trials.
    pub max_trials: usize,
}

impl<D: WallDim> CalibrationSpec<D> {
    /// Calibration of `sample`'s material to `targets` at the default tolerances, over
    /// `seeds`, at most 8 trials, with the default loading.
    pub fn new(sample: GenesisSpec<D>, seeds: Vec<u64>, targets: Targets) -> Self {
        Self {
            sample,
            seeds,
            loading: Loading::default(),
            targets,
            tolerances: Tolerances::default(),
            max_trials: 8,
        }
    }

    /// Checks the values.
    pub fn validate(&self) -> Result<(), LabError> {
        self.sample.validate()?;
        self.loading.validate()?;
        positive("target Young's modulus", self.targets.young)?;
        positive("target UCS", self.targets.ucs)?;
        // The Voigt estimate's bound, beyond which no stiffness ratio reaches nu.
        let bound = 1.0 / (D::DIM as f64 + 1.0);
        if !(self.targets.poisson > -1.0 && self.targets.poisson < bound) {
            return Err(InputError::OutOfRange {
                what: "target Poisson's ratio (a bonded packing's: below 1 / (DIM + 1))",
                range: "(-1, 1 / (DIM + 1))",
                value: self.targets.poisson,
            }
            .into());
        }
        positive("tolerance on E", self.tolerances.young)?;
        positive("tolerance on nu", self.tolerances.poisson)?;
        positive("tolerance on the UCS", self.tolerances.ucs)?;
        if self.seeds.is_empty() || self.max_trials == 0 {
            return Err(InputError::InvalidShape {
                what: "calibration",
                detail: format!(
                    "{} seeds and {} trials: at least one of each",
                    self.seeds.len(),
                    self.max_trials
                ),
            }
            .into());
        }
        Ok(())
    }
}

/// One trial: a material and what its samples gave, the means over the seeds.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Trial {
    /// The material tried.
    pub material: BondedMaterial,
    /// Mean Young's modulus (Pa).
    pub young: f64,
    /// Mean Poisson's ratio.
    pub poisson: f64,
    /// Mean UCS (Pa).
    pub ucs: f64,
    /// Wall time of the trial (s).
    pub wall_s: f64,
}

impl Trial {
    /// The errors in units of their tolerances, E, nu, UCS: all within 1 is calibrated.
    pub fn scaled_errors(&self, targets: &Targets, tolerances: &Tolerances) -> [f64; 3] {
        [
            (self.young / targets.young - 1.0).abs() / tolerances.young,
            (self.poisson - targets.poisson).abs() / tolerances.poisson,
            (self.ucs / targets.ucs - 1.0).abs() / tolerances.ucs,
        ]
    }

    /// True when every property is within its tolerance.
    pub fn meets(&self, targets: &Targets, tolerances: &Tolerances) -> bool {
        self.scaled_errors(targets, tolerances).iter().all(|&e| e <= 1.0)
    }
}

/// A calibration: every trial in order, the last the calibrated material.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The trials.
    pub trials: Vec<Trial>,
    /// Wall time of the whole calibration (s).
    pub wall_s: f64,
}

impl Calibration {
    /// The calibrated material: the last trial's.
    pub fn material(&self) -> BondedMaterial {
        self.trials.last().expect("a calibration has trials").material
    }
}

/// The Voigt estimate of Poisson's ratio of a packing of stiffness ratio `r`,
/// (r - 1) / ((DIM + 1) r + 1), and its inverse.
fn voigt_poisson(dim: usize, r: f64) -> f64 {
    (r - 1.0) / ((dim as f64 + 1.0) * r + 1.0)
}

fn voigt_ratio(dim: usize, nu: f64) -> f64 {
    (1.0 + nu) / (1.0 - (dim as f64 + 1.0) * nu)
}

/// The stiffness ratio for the next trial (see the module docs).
fn next_ratio(dim: usize, target: f64, last: &Trial, before: Option<&Trial>) -> f64 {
    let r = last.material.contact_stiffness_ratio;
    if let Some(b) = before {
        let (dr, dnu) = (r - b.material.contact_stiffness_ratio, last.poisson - b.poisson);
        if dr != 0.0 && dnu / dr > 0.0 {
            // A secant, its step at most doubling or halving the ratio.
            return (r + (target - last.poisson) * dr / dnu).clamp(0.5 * r, 2.0 * r);
        }
    }
    let bound = 1.0 / (dim as f64 + 1.0);
    let aim = (target - (last.poisson - voigt_poisson(dim, r))).clamp(-0.5, 0.9 * bound);
    voigt_ratio(dim, aim)
}

/// One trial of `material`: the mean E, nu and UCS over the seeds' samples.
fn trial<D: WallDim>(spec: &CalibrationSpec<D>, material: BondedMaterial) -> Result<Trial, LabError> {
    let started = Instant::now();
    let runs = crate::map_items(&spec.seeds, |&seed| {
        let mut genesis = spec.sample;
        genesis.material = material;
        genesis.seed = seed;
        let mut sample = BondedSample::generate(genesis)?;
        uniaxial(&mut sample, &spec.loading)
    });
    let runs = runs.into_iter().collect::<Result<Vec<_>, _>>()?;
    let n = runs.len() as f64;
    let mean = |f: fn(&crate::ucs::UcsResult) -> f64| runs.iter().map(f).sum::<f64>() / n;
    Ok(Trial {
        material,
        young: mean(|r| r.young),
        poisson: mean(|r| r.poisson),
        ucs: mean(|r| r.peak),
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// Calibrates the material of `spec.sample` to `spec.targets` (see the module docs). The
/// first trial takes the sample's material with the stiffness ratio the Voigt estimate gives
/// for the target nu. Fails with [`LabError::NotCalibrated`], carrying every trial, when
/// `spec.max_trials` are not enough.
pub fn calibrate<D: WallDim>(spec: &CalibrationSpec<D>) -> Result<Calibration, LabError> {
    spec.validate()?;
    let started = Instant::now();
    let (targets, tolerances) = (spec.targets, spec.tolerances);
    let first = spec
        .sample
        .material
        .with_stiffness_ratio(voigt_ratio(D::DIM, targets.poisson));
    let mut trials = vec![trial(spec, first)?];
    loop {
        let last = *trials.last().expect("one trial at least");
        if last.meets(&targets, &tolerances) {
            return Ok(Calibration {
                trials,
                wall_s: started.elapsed().as_secs_f64(),
            });
        }
        if trials.len() >= spec.max_trials {
            return Err(LabError::NotCalibrated(Box::new(Calibration {
                trials,
                wall_s: started.elapsed().as_secs_f64(),
            })));
        }
        let before = trials.len().checked_sub(2).map(|k| &trials[k]);
        let ratio = next_ratio(D::DIM, targets.poisson, &last, before);
        let material = last
            .material
            .with_moduli_scaled(targets.young / last.young)
            .with_stiffness_ratio(ratio)
            .with_strengths_scaled(targets.ucs / last.ucs);
        material.validate()?;
        trials.push(trial(spec, material)?);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_voigt_estimate_inverts() {
        for dim in [2, 3] {
            for r in [1.0, 2.5, 7.0] {
                let nu = voigt_poisson(dim, r);
                assert!((voigt_ratio(dim, nu) - r).abs() < 1e-12 * r, "{dim} {r}");
            }
        }
        // 2D, k_n = 2.5 k_s: (2.5 - 1) / (7.5 + 1).
        assert!((voigt_poisson(2, 2.5) - 1.5 / 8.5).abs() < 1e-15);
    }

    /// A secant on two trials of a linear nu(r) lands on the target.
    #[test]
    fn the_ratio_secant_lands_on_a_linear_response() {
        let trial = |r: f64| Trial {
            material: BondedMaterial::granite_2004().with_stiffness_ratio(r),
            young: 1.0,
            poisson: 0.05 + 0.04 * r,
            ucs: 1.0,
            wall_s: 0.0,
        };
        let (a, b) = (trial(2.0), trial(3.0));
        let r = next_ratio(2, 0.25, &b, Some(&a));
        assert!((r - 5.0).abs() < 1e-12, "{r}");
        // Without a rising pair: the estimate shifted by the miss, which for an exact
        // estimate is the estimate's inverse.
        let exact = Trial {
            poisson: voigt_poisson(2, 3.0),
            ..trial(3.0)
        };
        assert!((next_ratio(2, 0.2, &exact, None) - voigt_ratio(2, 0.2)).abs() < 1e-12);
    }
}
