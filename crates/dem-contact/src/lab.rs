//! Virtual laboratory for granular samples: the biaxial (2D confined compression) test.
//!
//! The PFC workflow (Itasca PFC2D manual, biaxial test; Potyondy & Cundall 2004, sec. 3):
//!
//! 1. place discs at random in a box of four frictionless walls (loose, seeded);
//! 2. expand the radii in small increments to the target porosity, relaxing with local damping
//!    and no friction in between (a dense, isotropic packing);
//! 3. consolidate: all four walls under servo control to the confining stress sigma_0;
//! 4. switch friction on and shear: the platens (bottom and top walls) approach at a constant
//!    speed while the side walls' servos hold sigma_0.
//!
//! Measured from the walls: axial and lateral stress (compression positive) and strain,
//! volumetric strain, and the mobilised friction angle phi = asin((s1 - s3) / (s1 + s3)); from
//! the contacts: the average stress tensor of the sample ([`crate::measure`]), which in
//! quasi-static equilibrium equals the wall stresses (tension positive, so with the opposite
//! sign).

use crate::boundary::Servo;
use crate::measure::{average_stress, Region};
use crate::packing::{expansion_factor, placement_porosity, random_placement, BoxRegion, PackingError, UniformRadii};
use crate::{ContactStage, LinearLaw, LinearParams, PairTable, Wall2};
use dem_core::glam::DVec2;
use dem_core::{InputError, ParticleDesc, Simulation, StepError, World, WorldConfig, D2};
use thiserror::Error;

/// Why a lab test failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LabError {
    /// A parameter was refused.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The packing could not be made.
    #[error(transparent)]
    Packing(#[from] PackingError),
    /// A run stopped.
    #[error(transparent)]
    Step(#[from] StepError),
    /// Consolidation did not reach the confining stress.
    #[error("consolidation reached {reached} Pa of {target} Pa after {steps} steps")]
    NotConsolidated {
        /// Worst wall stress reached.
        reached: f64,
        /// Target.
        target: f64,
        /// Steps taken.
        steps: u64,
    },
}

/// A world of discs of density `density` at the placed centres and radii.
fn world_of(config: WorldConfig<D2>, placed: &[(DVec2, f64)], density: f64) -> Result<World<D2>, InputError> {
    let mut world = World::new(config)?;
    world.add_particles(placed.iter().map(|&(x, r)| ParticleDesc::with_density(x, r, density)))?;
    Ok(world)
}

/// Parameters of a biaxial test (SI units, 2D: per unit thickness).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct BiaxialSpec {
    /// Width of the box the discs are placed in (m).
    pub width: f64,
    /// Its height (m).
    pub height: f64,
    /// Disc radii after expansion.
    pub radii: UniformRadii,
    /// Disc density (kg/m^3).
    pub density: f64,
    /// Contact normal stiffness (N/m), also against the walls.
    pub normal_stiffness: f64,
    /// Contact shear stiffness (N/m).
    pub shear_stiffness: f64,
    /// Disc-disc friction during shearing (the walls stay frictionless).
    pub friction: f64,
    /// Confining stress sigma_0 (Pa).
    pub confining_stress: f64,
    /// Porosity of the packing after expansion.
    pub porosity: f64,
    /// Local damping coefficient (PFC: 0.7).
    pub damping: f64,
    /// Seed of the random placement.
    pub seed: u64,
}

/// The walls of the biaxial box, in order: left, right, bottom, top.
pub const BIAXIAL_WALLS: [usize; 4] = [0, 1, 2, 3];
const INWARD: [DVec2; 4] = [DVec2::X, DVec2::NEG_X, DVec2::Y, DVec2::NEG_Y];

/// What the walls and contacts say about the sample.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct BiaxialState {
    /// Axial strain (compression positive), from the platens.
    pub axial_strain: f64,
    /// Lateral strain (compression positive), from the side walls.
    pub lateral_strain: f64,
    /// Volumetric (area) strain 1 - A / A0 (compression positive).
    pub volumetric_strain: f64,
    /// Axial stress from the platens (Pa, compression positive).
    pub axial_stress: f64,
    /// Lateral stress from the side walls (Pa, compression positive).
    pub lateral_stress: f64,
    /// Axial and lateral stress from the contacts (tension positive, so normally negative).
    pub contact_stress: (f64, f64),
    /// Mobilised friction angle asin((s1 - s3) / (s1 + s3)) (degrees).
    pub friction_angle: f64,
    /// Porosity of the sample between the walls.
    pub porosity: f64,
}

/// A biaxial test in progress.
pub struct Biaxial {
    /// The simulation: discs, contacts, walls.
    pub sim: Simulation<D2, ContactStage<D2, LinearLaw>>,
    spec: BiaxialSpec,
    /// Sample width and height when shearing began.
    reference: (f64, f64),
    /// Servo speed limit: a fifth of a percent of the largest radius per (initial) step.
    max_speed: f64,
}

impl Biaxial {
    /// Places, expands and consolidates the sample (steps 1-3), ready to shear with friction on.
    pub fn prepare(spec: BiaxialSpec) -> Result<Self, LabError> {
        let region = BoxRegion::<D2>::new(DVec2::ZERO, DVec2::new(spec.width, spec.height))?;
        // Loose placement at radii shrunk so that expansion has room to work.
        let loose = 0.6;
        let shrink = expansion_factor::<D2>(spec.porosity, loose)?;
        let small = UniformRadii::new(spec.radii.min * shrink, spec.radii.max * shrink)?;
        let placed = random_placement::<D2, _>(&region, small, usize::MAX, loose, spec.seed, 5000)?;
        let config = WorldConfig::<D2> {
            local_damping: spec.damping,
            ..WorldConfig::default()
        };
        let world = world_of(config, &placed, spec.density)?;
        let frictionless = LinearParams::new(spec.normal_stiffness, spec.shear_stiffness, 0.0)?;
        let mut stage = ContactStage::new(LinearLaw, PairTable::filled(2, frictionless));
        let (w, h) = (spec.width, spec.height);
        for (k, point) in [DVec2::ZERO, DVec2::new(w, 0.0), DVec2::ZERO, DVec2::new(0.0, h)]
            .into_iter()
            .enumerate()
        {
            stage.add_wall(Wall2::line(point, INWARD[k])?, 1)?;
        }
        let mut sim = Simulation::new(world, stage);
        let dt = sim.estimate_time_step().ok_or(StepError::NoStiffness)?;
        // Expansion in increments of at most 3% in radius, relaxing in between.
        let now = placement_porosity::<D2, _>(&region, &placed);
        let total = expansion_factor::<D2>(now, spec.porosity)?;
        let increments = (total.ln() / 1.03f64.ln()).ceil().max(1.0) as i32;
        for _ in 0..increments {
            sim.world.scale_radii(total.powf(1.0 / increments as f64))?;
            sim.run(200)?;
        }
        let mut test = Self {
            sim,
            spec,
            reference: (w, h),
            max_speed: 0.002 * spec.radii.max / dt,
        };
        test.consolidate()?;
        let mut params = PairTable::filled(
            2,
            LinearParams::new(spec.normal_stiffness, spec.shear_stiffness, spec.friction)?,
        );
        params.set(0, 1, frictionless)?;
        params.set(1, 1, frictionless)?;
        test.sim.stages.set_params(params)?;
        test.consolidate()?;
        test.reference = test.size();
        Ok(test)
    }

    /// Current width and height between the walls.
    pub fn size(&self) -> (f64, f64) {
        let d = |k: usize| self.sim.stages.walls()[k].displacement();
        (self.spec.width + d(1).x - d(0).x, self.spec.height + d(3).y - d(2).y)
    }

    fn servo(&mut self, wall: usize, area: f64) -> Result<(), InputError> {
        let servo = Servo::<D2> {
            direction: INWARD[wall],
            area,
            target_stress: self.spec.confining_stress,
            gain_fraction: 0.5,
            max_speed: self.max_speed,
        };
        self.sim.stages.set_wall_servo(wall, Some(servo))
    }

    fn wall_stress(&self, wall: usize) -> f64 {
        let (w, h) = self.size();
        let area = if wall < 2 { h } else { w };
        self.sim.stages.walls()[wall].stress(INWARD[wall], area)
    }

    /// Brings all four walls to the confining stress under servo control (within 0.5%) with the
    /// assembly at rest (unbalanced-force ratio below 1e-4).
    fn consolidate(&mut self) -> Result<(), LabError> {
        let target = self.spec.confining_stress;
        let mut steps = 0u64;
        let mut worst = 0.0;
        while steps < 400_000 {
            let (w, h) = self.size();
            for wall in BIAXIAL_WALLS {
                self.servo(wall, if wall < 2 { h } else { w })?;
            }
            self.sim.run(100)?;
            steps += 100;
            worst = BIAXIAL_WALLS
                .iter()
                .map(|&k| (self.wall_stress(k) - target).abs() / target)
                .fold(0.0, f64::max);
            if worst < 5e-3 && self.sim.unbalanced_force_ratio()?.mean_ratio < 1e-4 {
                return Ok(());
            }
        }
        Err(LabError::NotConsolidated {
            reached: target * (1.0 - worst),
            target,
            steps,
        })
    }

    /// Shears for `steps` steps: the platens approach each other at `speed` (m/s, the sum of
    /// both) while the side walls hold the confining stress.
    pub fn shear(&mut self, speed: f64, steps: u64) -> Result<(), LabError> {
        let [left, right, bottom, top] = BIAXIAL_WALLS;
        self.sim
            .stages
            .set_wall_velocity(bottom, DVec2::new(0.0, 0.5 * speed), 0.0)?;
        self.sim
            .stages
            .set_wall_velocity(top, DVec2::new(0.0, -0.5 * speed), 0.0)?;
        let mut done = 0;
        while done < steps {
            let (_, h) = self.size();
            self.servo(left, h)?;
            self.servo(right, h)?;
            let chunk = (steps - done).min(50);
            self.sim.run(chunk)?;
            done += chunk;
        }
        Ok(())
    }

    /// The sample's state now (its contact stress needs the contact forces recorded).
    pub fn state(&self) -> Result<BiaxialState, InputError> {
        let (w, h) = self.size();
        let (w0, h0) = self.reference;
        let axial = 0.5 * (self.wall_stress(2) + self.wall_stress(3));
        let lateral = 0.5 * (self.wall_stress(0) + self.wall_stress(1));
        let p = self.sim.world.particles();
        let s = average_stress(&self.sim.stages, p, &Region::Whole { volume: w * h })?;
        let solid: f64 = p.radius().iter().map(|&r| std::f64::consts::PI * r * r).sum();
        Ok(BiaxialState {
            axial_strain: 1.0 - h / h0,
            lateral_strain: 1.0 - w / w0,
            volumetric_strain: 1.0 - w * h / (w0 * h0),
            axial_stress: axial,
            lateral_stress: lateral,
            contact_stress: (s.y_axis.y, s.x_axis.x),
            friction_angle: ((axial - lateral) / (axial + lateral)).asin().to_degrees(),
            porosity: 1.0 - solid / (w * h),
        })
    }
}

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
        let settings = crate::ContactSettings {
            max_overlap_fraction: spec.max_overlap,
            ..crate::ContactSettings::default()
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
        let n = crate::measure::porosity(p, &Region::Ball { centre, radius });
        (1.0 - n) * self.spec.density
    }
}
