//! The biaxial (2D confined compression) test of a granular sample.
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
//! the contacts: the average stress tensor of the sample ([`dem_contact::measure`]), which in
//! quasi-static equilibrium equals the wall stresses (tension positive, so with the opposite
//! sign).

use crate::packing::{expansion_factor, placement_porosity, random_placement, BoxRegion, UniformRadii};
use crate::{world_of, LabError};
use dem_contact::measure::{average_stress, Region};
use dem_contact::{ContactStage, LinearLaw, LinearParams, PairTable, Servo, Wall2};
use dem_core::glam::DVec2;
use dem_core::{InputError, Simulation, StepError, WorldConfig, D2};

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
