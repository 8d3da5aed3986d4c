//! A direct-shear test of two blocks at constant normal load: the lower block fixed, the
//! upper one pressed onto it by a force sigma_n b (b its length along the joint, per unit
//! thickness), free to rise or sink, held from turning, and moved along the joint at a
//! constant velocity. Its curve is the shear stress tau = -F_x / b (F_x the joint's force on
//! the upper block along the motion), the normal stress F_y / b and the upper block's rise
//! (the joint's dilation) against the shear displacement, for any joint law.
//!
//! The upper block's motion along the joint is prescribed, so that the curve is the joint
//! law's under the stage's kinematics whatever the rate; the normal load is raised
//! gradually and brought to rest under local damping before the shear starts. Gravity is
//! off.

use crate::joint_law::BlockJointLaw;
use crate::{BlockError, BlockStage, Polygon};
use dem_core::{positive, Fixity, Simulation, TimeStep, World, WorldConfig, D2};
use glam::DVec2;

/// Steps over which the normal load is raised.
const LOADING: u64 = 2000;

/// The test's set-up (SI).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct DirectShear {
    /// The normal stress sigma_n held on the joint (Pa).
    pub normal_stress: f64,
    /// The upper block's length b along the joint and its height (m); the lower block is
    /// twice as long, as high.
    pub block: (f64, f64),
    /// Both blocks' density (kg/m^3).
    pub density: f64,
    /// The corners' rounding length (m).
    pub rounding: f64,
    /// The shear velocity (m/s).
    pub velocity: f64,
    /// The shear displacement to reach (m), below half the block's length.
    pub travel: f64,
    /// Points of the curve to record, evenly in the travel.
    pub points: usize,
}

/// One point of the curve.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct ShearPoint {
    /// The shear displacement (m).
    pub displacement: f64,
    /// The shear stress tau (Pa).
    pub shear_stress: f64,
    /// The normal stress sigma_n on the joint (Pa).
    pub normal_stress: f64,
    /// The upper block's rise since the shear began (m; dilation positive).
    pub dilation: f64,
}

impl DirectShear {
    /// A 0.1 m long, 0.05 m high sample of 2600 kg/m^3 at `normal_stress`, corners rounded at
    /// 1 mm, sheared 10 mm at 0.02 m/s, 1000 points.
    pub fn new(normal_stress: f64) -> Self {
        Self {
            normal_stress,
            block: (0.1, 0.05),
            density: 2600.0,
            rounding: 1e-3,
            velocity: 0.02,
            travel: 1e-2,
            points: 1000,
        }
    }

    /// Runs the test on the joint `joint` of `law`: the curve, its first point at the start
    /// of the shear. Refused for a set-up out of range or a joint the law refuses; a run that
    /// stops returns its error.
    pub fn run<L: BlockJointLaw>(&self, law: L, joint: L::Params) -> Result<Vec<ShearPoint>, BlockError> {
        Ok(self.simulate(law, joint)?.0)
    }

    /// [`Self::run`], with the simulation as it ends (its sub-contacts' joint states).
    #[allow(clippy::type_complexity)]
    pub fn simulate<L: BlockJointLaw>(
        &self,
        law: L,
        joint: L::Params,
    ) -> Result<(Vec<ShearPoint>, Simulation<D2, BlockStage<L>>), BlockError> {
        let (b, h) = self.block;
        positive("direct-shear normal stress (Pa)", self.normal_stress)?;
        positive("direct-shear velocity (m/s)", self.velocity)?;
        positive("direct-shear travel (m)", self.travel)?;
        if self.travel >= 0.5 * b || self.points == 0 {
            return Err(BlockError::Input(dem_core::InputError::Stage {
                stage: "direct shear",
                item: format!("travel {} m, {} points", self.travel, self.points),
                problem: format!("the travel must stay below half the block's length {b} m, with a point or more"),
            }));
        }
        let mut world = World::new(WorldConfig::<D2> {
            gravity: DVec2::ZERO,
            local_damping: 0.7,
            ..WorldConfig::default()
        })?;
        // The joint dilates by up to tan(d) times the travel, d below 45 degrees.
        let mut stage = BlockStage::new(law, joint, self.travel.max(0.1 * self.rounding))?;
        let lower = Polygon::rectangle(DVec2::new(-b, -h), DVec2::new(b, 0.0))?;
        let lower = stage.add_block(&mut world, &lower, self.density, self.rounding)?;
        stage.fix_block(&mut world, lower)?;
        let upper = Polygon::rectangle(DVec2::new(-0.5 * b, 0.0), DVec2::new(0.5 * b, h))?;
        let upper = stage.add_block(&mut world, &upper, self.density, self.rounding)?;
        let body = stage.blocks()[upper].body();
        world.set_fixity(body, Fixity::FREE.with(0).with(2))?;
        let mut sim = Simulation::new(world, stage);
        // The normal load raised over LOADING steps (a joint that stiffens as it closes, as
        // Barton-Bandis's, must not close in a step at its open stiffness) and brought to
        // rest; then the shear, at a step that stays below the estimate.
        for k in 1..=LOADING {
            let load = self.normal_stress * b * k as f64 / LOADING as f64;
            sim.world.set_applied_force(body, DVec2::new(0.0, -load))?;
            sim.step()?;
        }
        sim.solve_ratio(1e-6, 100, 1_000_000)?;
        let dt = 0.5 * sim.estimate_time_step().unwrap_or(f64::INFINITY);
        sim.set_time_step(TimeStep::Fixed(dt))?;
        sim.world.set_fixity(body, Fixity::FREE)?;
        sim.world.set_velocity(body, DVec2::new(self.velocity, 0.0))?;
        sim.world.set_fixity(body, Fixity::FREE.with(0).with(2))?;
        let (x0, y0) = (
            sim.world.particles().position()[body].x,
            sim.world.particles().position()[body].y,
        );
        let point = |sim: &Simulation<D2, BlockStage<L>>| {
            let p = sim.world.particles();
            let force = sim
                .stages
                .contacts()
                .map(|c| {
                    if c.geometry.owner as usize == upper {
                        c.force
                    } else {
                        -c.force
                    }
                })
                .fold(DVec2::ZERO, |a, f| a + f);
            ShearPoint {
                displacement: p.position()[body].x - x0,
                shear_stress: -force.x / b,
                normal_stress: force.y / b,
                dilation: p.position()[body].y - y0,
            }
        };
        let mut curve = vec![point(&sim)];
        let t0 = sim.world.time();
        for k in 1..=self.points {
            let at = self.travel * k as f64 / self.points as f64;
            sim.run_until(t0 + at / self.velocity)?;
            curve.push(point(&sim));
        }
        Ok((curve, sim))
    }
}
