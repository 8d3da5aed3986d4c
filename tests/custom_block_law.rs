//! A joint law written outside the library (as a downstream crate would) runs a block scene
//! with nothing changed in dem-blocky: a glued joint, elastic in tension as in compression,
//! holds a block hanging under a fixed one.

use dem::blocky::{BlockError, BlockJointLaw, BlockStage, JointStress, Polygon};
use dem::prelude::*;

/// An elastic glue: sigma_n = k_n u_n (tension too), tau = k_s u_s, no strength limit.
#[derive(Copy, Clone, Debug, Default)]
struct Glue;

#[derive(Copy, Clone, Debug, PartialEq)]
struct GlueParams {
    normal: f64,
    shear: f64,
}

#[derive(Copy, Clone, Debug, Default, PartialEq)]
struct GlueState {
    normal: f64,
    shear: f64,
}

impl BlockJointLaw for Glue {
    type Params = GlueParams;
    type State = GlueState;

    fn validate(&self, p: &GlueParams) -> Result<(), BlockError> {
        dem::core::positive("glue normal stiffness", p.normal)?;
        dem::core::positive("glue shear stiffness", p.shear)?;
        Ok(())
    }

    fn new_state(&self, _: &GlueParams) -> GlueState {
        GlueState::default()
    }

    fn stress(&self, p: &GlueParams, s: &mut GlueState, du_n: f64, du_s: f64) -> JointStress {
        s.normal += p.normal * du_n;
        s.shear += p.shear * du_s;
        JointStress {
            normal: s.normal,
            shear: s.shear,
            ..JointStress::default()
        }
    }

    fn stiffness(&self, p: &GlueParams, _: &GlueState) -> (f64, f64) {
        (p.normal, p.shear)
    }

    fn strain_energy(&self, p: &GlueParams, s: &GlueState) -> f64 {
        0.5 * (s.normal * s.normal / p.normal + s.shear * s.shear / p.shear)
    }
}

fn rectangle(x: f64, y: f64, w: f64, h: f64) -> Polygon {
    Polygon::rectangle(DVec2::new(x, y), DVec2::new(x + w, y + h)).unwrap()
}

/// A 1 m x 0.5 m block glued under a fixed one hangs on the glue's tension: it comes to rest
/// m g / (k_n b) below where it started, to 1e-6, the joint in tension (sigma_n = -m g / b).
#[test]
fn a_custom_glue_holds_a_hanging_block_in_tension() {
    let mut world = World::new(WorldConfig::<D2> {
        gravity: DVec2::new(0.0, -9.81),
        local_damping: 0.7,
        ..WorldConfig::default()
    })
    .unwrap();
    let glue = GlueParams {
        normal: 1e9,
        shear: 1e9,
    };
    let mut stage = BlockStage::new(Glue, glue, 1e-3).unwrap();
    let roof = stage
        .add_block(&mut world, &rectangle(-1.0, 0.0, 2.0, 1.0), 2600.0, 0.01)
        .unwrap();
    stage.fix_block(&mut world, roof).unwrap();
    let hanging = stage
        .add_block(&mut world, &rectangle(-0.5, -0.5, 1.0, 0.5), 2600.0, 0.01)
        .unwrap();
    let body = stage.blocks()[hanging].body();
    let mut sim = Simulation::new(world, stage);
    let y0 = sim.world.particles().position()[body].y;
    sim.solve_ratio(1e-9, 100, 100_000).unwrap();
    let weight = sim.world.particles().mass()[body] * 9.81;
    let drop = y0 - sim.world.particles().position()[body].y;
    let exact = weight / (glue.normal * 1.0);
    assert!((drop / exact - 1.0).abs() < 1e-6, "{drop} {exact}");
    let tension: f64 = sim
        .stages
        .contacts()
        .map(|c| c.state.map_or(0.0, |s| s.normal * c.geometry.length))
        .sum();
    assert!((tension / weight + 1.0).abs() < 1e-6, "{tension} {weight}");
}
