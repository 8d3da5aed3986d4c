//! Silos and hoppers: a bin of discs over a converging (or flat) bottom, loaded through a
//! servo lid and discharged through its outlet (the lecture's hopper), and Beverloo's law for
//! the discharge rate.

use crate::packing::{random_placement, BoxRegion, UniformRadii};
use crate::{world_of, LabError};
use dem_contact::measure::Region;
use dem_contact::{ContactSettings, ContactStage, LinearLaw, LinearParams, PairTable, Servo, Wall2};
use dem_core::glam::DVec2;
use dem_core::{InputError, Simulation, StepError, WorldConfig, D2};

/// A 2D silo or hopper: a bin of vertical walls over a bottom that converges to a central
/// outlet at y = 0 (a flat bottom when `funnel_height` is 0), closed by a gate until opened.
/// Discharged discs are collected ([`Silo::collect`]) once clear of the outlet. Walls share the
/// discs' law.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct SiloSpec {
    /// Bin width (m).
    pub width: f64,
    /// Height of the vertical bin walls above the funnel (m): the lid starts there.
    pub bin_height: f64,
    /// Height above the funnel of the box the discs are placed in (m); the bin walls reach
    /// above it, and the discs settle below the bin top if it is not too small.
    pub fill_height: f64,
    /// Height of the converging section (0: flat bottom) (m).
    pub funnel_height: f64,
    /// Outlet width (m).
    pub outlet: f64,
    /// Disc radii.
    pub radii: UniformRadii,
    /// Number of discs (placed at random in the bin, above the funnel).
    pub count: usize,
    /// Disc density (kg/m^3).
    pub density: f64,
    /// Contact normal and shear stiffness (N/m).
    pub stiffness: (f64, f64),
    /// Friction coefficient (discs and walls).
    pub friction: f64,
    /// Seed of the placement.
    pub seed: u64,
    /// Largest overlap tolerated before the run stops, as a fraction of the smaller radius
    /// (the contact stage's guard; 0.5 is its default).
    pub max_overlap: f64,
}

/// Wall indices of a [`Silo`]: left and right bin walls, left and right bottom, gate.
pub const SILO_GATE: usize = 4;

/// A silo being filled, loaded and discharged.
pub struct Silo {
    /// The simulation.
    pub sim: Simulation<D2, ContactStage<D2, LinearLaw>>,
    spec: SiloSpec,
    lid: Option<usize>,
    open: bool,
}

impl Silo {
    /// Places the discs and lets them settle on the closed gate under gravity with local
    /// damping 0.7, first without friction (so that the surface levels, as a poured and
    /// struck-off fill), then with it (each until the mean unbalanced-force ratio is below
    /// 1e-2).
    pub fn fill(spec: SiloSpec) -> Result<Self, LabError> {
        let (hw, ho, fh) = (0.5 * spec.width, 0.5 * spec.outlet, spec.funnel_height);
        let region = BoxRegion::<D2>::new(DVec2::new(-hw, fh), DVec2::new(hw, fh + spec.fill_height))?;
        let placed = random_placement::<D2, _>(&region, spec.radii, spec.count, 0.0, spec.seed, 20_000)?;
        let config = WorldConfig::<D2> {
            gravity: DVec2::new(0.0, -9.81),
            local_damping: 0.7,
            // The discs are placed at random and flow: keep neighbours near in memory.
            sort_every: 1000,
            ..WorldConfig::default()
        };
        let world = world_of(config, &placed, spec.density)?;
        let frictionless = LinearParams::new(spec.stiffness.0, spec.stiffness.1, 0.0)?;
        let settings = ContactSettings {
            max_overlap_fraction: spec.max_overlap,
            ..ContactSettings::default()
        };
        let mut stage = ContactStage::new(LinearLaw, PairTable::uniform(frictionless)).with_settings(settings)?;
        for w in [
            Wall2::segment(
                DVec2::new(-hw, fh),
                DVec2::new(-hw, fh + spec.fill_height.max(spec.bin_height) + 1.0),
            )?,
            Wall2::segment(
                DVec2::new(hw, fh),
                DVec2::new(hw, fh + spec.fill_height.max(spec.bin_height) + 1.0),
            )?,
            Wall2::segment(DVec2::new(-hw, fh), DVec2::new(-ho, 0.0))?,
            Wall2::segment(DVec2::new(hw, fh), DVec2::new(ho, 0.0))?,
            Wall2::segment(DVec2::new(-ho, 0.0), DVec2::new(ho, 0.0))?,
        ] {
            stage.add_wall(w, 0)?;
        }
        let mut silo = Self {
            sim: Simulation::new(world, stage),
            spec,
            lid: None,
            open: false,
        };
        silo.sim.solve_ratio(1e-2, 100, 2_000_000)?;
        let params = LinearParams::new(spec.stiffness.0, spec.stiffness.1, spec.friction)?;
        silo.sim.stages.set_params(PairTable::uniform(params))?;
        silo.sim.solve_ratio(1e-2, 100, 2_000_000)?;
        Ok(silo)
    }

    /// Lowers a lid onto the material under servo control until it presses with `force`
    /// (N per unit thickness) within 1%; the lid keeps pressing afterwards. It starts at the
    /// bin top, or just above the material if that stands higher.
    pub fn load(&mut self, force: f64) -> Result<(), LabError> {
        let hw = 0.5 * self.spec.width;
        let p = self.sim.world.particles();
        let surface = p
            .position()
            .iter()
            .zip(p.radius())
            .map(|(x, r)| x.y + r)
            .fold(f64::NEG_INFINITY, f64::max);
        let top = (self.spec.funnel_height + self.spec.bin_height).max(surface + 0.1 * self.spec.radii.max);
        let lid = self
            .sim
            .stages
            .add_wall(Wall2::segment(DVec2::new(-hw, top), DVec2::new(hw, top))?, 0)?;
        let dt = self.sim.estimate_time_step().ok_or(StepError::NoStiffness)?;
        self.lid = Some(lid);
        // The load is raised in twenty steps, each held until the lid reaches it, so that the
        // material compacts and shares it among many contacts instead of the first disc the
        // lid meets taking it all.
        let mut steps = 0u64;
        for stage in 1..=20 {
            let target = force * stage as f64 / 20.0;
            let servo = Servo::<D2> {
                direction: DVec2::NEG_Y,
                area: self.spec.width,
                target_stress: target / self.spec.width,
                gain_fraction: 0.5,
                max_speed: 0.002 * self.spec.radii.max / dt,
            };
            self.sim.stages.set_wall_servo(lid, Some(servo))?;
            loop {
                self.sim.run(100)?;
                steps += 100;
                let f = self.sim.stages.walls()[lid].force().y;
                if (f - target).abs() < 0.01 * target && self.sim.unbalanced_force_ratio()?.mean_ratio < 1e-2 {
                    break;
                }
                if steps > 2_000_000 {
                    return Err(LabError::NotConsolidated {
                        reached: f / self.spec.width,
                        target: target / self.spec.width,
                        steps,
                    });
                }
            }
        }
        Ok(())
    }

    /// The force the lid presses with (N): the material pushes it up by as much.
    pub fn lid_force(&self) -> Option<f64> {
        self.lid.map(|l| self.sim.stages.walls()[l].force().y)
    }

    /// Opens the gate and switches local damping off for the flow.
    pub fn open(&mut self) -> Result<(), LabError> {
        if !self.open {
            self.sim.stages.remove_wall(SILO_GATE)?;
            self.lid = self.lid.map(|l| l - 1);
            self.sim.world.set_local_damping(0.0)?;
            self.open = true;
        }
        Ok(())
    }

    /// Takes every disc that has fallen more than three largest radii below the outlet (clear
    /// of an arch in its mouth) out of the flow: it is parked, fixed, in a compact lattice 2 m
    /// below, where it neither piles up under the outlet nor spreads the search grid. Returns
    /// the mass collected so far (kg per unit thickness).
    pub fn collect(&mut self) -> Result<f64, InputError> {
        let below = -3.0 * self.spec.radii.max;
        let fixed = dem_core::Fixity::all::<D2>();
        let (out, mut parked): (Vec<usize>, usize) = {
            let p = self.sim.world.particles();
            let out = (0..p.len())
                .filter(|&i| p.position()[i].y < below && p.fixity()[i] != fixed)
                .collect();
            (out, p.fixity().iter().filter(|&&f| f == fixed).count())
        };
        let pitch = 2.2 * self.spec.radii.max;
        let columns = ((self.spec.width / pitch) as usize).max(1);
        for i in out {
            let slot = DVec2::new(
                -0.5 * self.spec.width + pitch * (parked % columns) as f64,
                -2.0 - pitch * (parked / columns) as f64,
            );
            parked += 1;
            self.sim.world.set_position(i, slot)?;
            self.sim.world.set_velocity(i, DVec2::ZERO)?;
            self.sim.world.set_angular_velocity(i, 0.0)?;
            self.sim.world.set_fixity(i, dem_core::Fixity::all::<D2>())?;
        }
        Ok(self.discharged_mass())
    }

    /// Mass (kg per unit thickness) collected below the outlet.
    pub fn discharged_mass(&self) -> f64 {
        let p = self.sim.world.particles();
        let held = p.fixity().iter().zip(p.mass());
        held.filter(|(f, _)| **f == dem_core::Fixity::all::<D2>())
            .map(|(_, m)| m)
            .sum()
    }

    /// Total mass of the discs.
    pub fn total_mass(&self) -> f64 {
        self.sim.world.particles().mass().iter().sum()
    }

    /// Bulk density of the settled material (kg/m^3): solid fraction in a circle of radius
    /// a quarter of the bin width, centred a third of the way up the material above the funnel,
    /// times the disc density.
    pub fn bulk_density(&self) -> f64 {
        let p = self.sim.world.particles();
        let top = p.position().iter().map(|x| x.y).fold(f64::NEG_INFINITY, f64::max);
        let base = self.spec.funnel_height;
        let centre = DVec2::new(0.0, base + (top - base) / 3.0);
        let radius = (0.25 * self.spec.width).min((top - base) / 3.0);
        let n = dem_contact::measure::porosity(p, &Region::Ball { centre, radius });
        (1.0 - n) * self.spec.density
    }
}

/// Beverloo's law for the discharge rate of a 2D silo (Beverloo et al. 1961; for discs, Janda
/// et al. 2012): W = C rho_b sqrt(g) (D - k d)^(3/2), mass per unit time and thickness, with
/// outlet width D, grain diameter d and bulk density rho_b. Fits C and k to measured rates by
/// linear least squares on W^(2/3) = (C rho_b sqrt(g))^(2/3) (D - k d). Returns (C, k), or
/// None with fewer than two distinct outlets.
pub fn beverloo_fit(outlets: &[f64], rates: &[f64], d: f64, bulk_density: f64, g: f64) -> Option<(f64, f64)> {
    let points: Vec<(f64, f64)> = outlets
        .iter()
        .zip(rates)
        .map(|(&o, &w)| (o, w.powf(2.0 / 3.0)))
        .collect();
    let (slope, intercept) = dem_core::verify::linear_fit(&points)?;
    let c = slope.powf(1.5) / (bulk_density * g.sqrt());
    Some((c, -intercept / (slope * d)))
}

#[cfg(test)]
mod tests {
    use super::beverloo_fit;

    #[test]
    fn beverloo_fit_recovers_its_constants() {
        let (c, k, d, rho, g): (f64, f64, f64, f64, f64) = (0.9, 1.4, 0.01, 2000.0, 9.81);
        let outlets = [0.05, 0.07, 0.09, 0.12];
        let rates: Vec<f64> = outlets
            .iter()
            .map(|&o: &f64| c * rho * g.sqrt() * (o - k * d).powf(1.5))
            .collect();
        let (cf, kf) = beverloo_fit(&outlets, &rates, d, rho, g).unwrap();
        assert!((cf - c).abs() < 1e-12 && (kf - k).abs() < 1e-12, "{cf} {kf}");
        assert_eq!(beverloo_fit(&[0.1], &[1.0], d, rho, g), None);
    }
}
