//! Rigid blocks in the cycle (dem-blocky's block stage) against exact solutions: a block on
//! an incline (sliding, held, toppling), a stack at rest, a frictionless bounce, direct shear
//! on a Barton-Bandis joint; and the input the stage refuses.

use dem::blocky::cutting::{cut, DeadEnds};
use dem::blocky::direct_shear::{DirectShear, ShearPoint};
use dem::blocky::incline::{Incline, Regime};
use dem::blocky::{
    BartonBandis, BartonBandisJoint, BartonBandisParams, BlockError, BlockStage, CoulombParams, CoulombSlip, Polygon,
    Touching,
};
use dem::prelude::*;

/// From rest down a 30-degree incline at phi = 20 deg (and 45 at 30): the middle of the
/// block's base follows a t^2 / 2 (0.906407 m in 1 s, 3.62563 m in 2 s; 1.465901 m) within
/// 0.15%, and the model's own slide with its elastic start on the joint within 1e-4.
#[test]
fn a_block_slides_down_an_incline_as_the_exact_solution() {
    for (slope, friction, times) in [(30.0, 20.0, &[1.0, 2.0][..]), (45.0, 30.0, &[1.0][..])] {
        let case = Incline::new(f64::to_radians(slope), f64::to_radians(friction));
        let mut sim = case.build().unwrap();
        let start = case.base_middle(&sim);
        for &t in times {
            sim.run_until(t).unwrap();
            let time = sim.world.time();
            let slide = (case.base_middle(&sim) - start).dot(case.down_slope());
            let (rigid, model) = (case.exact_slide(time), case.exact_slide_on_the_joint(time));
            assert!(
                (slide / rigid - 1.0).abs() < 1.5e-3,
                "{slope}/{friction} at {time}: {slide} {rigid}"
            );
            assert!(
                (slide / model - 1.0).abs() < 1e-4,
                "{slope}/{friction} at {time}: {slide} {model}"
            );
        }
        // At 45 deg the square block is at its toppling limit (b / h = tan(theta)): set
        // rocking by the friction's moment, its rear corner chatters on the base, and each
        // impact, a few steps long at the automatic step, costs the ledger its round-off.
        let ledger = if slope == 30.0 { 1e-6 } else { 1e-2 };
        let e = sim.world.energy();
        assert!(e.relative_closure_error().abs() < ledger, "{e:?}");
    }
    let case = Incline::new(30f64.to_radians(), 20f64.to_radians());
    assert!((case.exact_slide(1.0) - 0.906407).abs() < 5e-7);
    assert!((case.exact_slide(2.0) - 3.62563).abs() < 5e-6);
    let steep = Incline::new(45f64.to_radians(), 30f64.to_radians());
    assert!((steep.exact_slide(1.0) - 1.465901).abs() < 5e-7);
}

/// At phi = 35 deg on 30 the (low) block stays, its joint sheared by m g sin(theta) /
/// (k_s b) to 1e-5.
#[test]
fn a_block_held_by_friction_shears_its_joint_elastically() {
    let case = Incline {
        local_damping: 0.7,
        block: (1.0, 0.2),
        ..Incline::new(30f64.to_radians(), 35f64.to_radians())
    };
    let mut sim = case.build().unwrap();
    let start = case.base_middle(&sim);
    case.settle(&mut sim, 2000, 1e-8, 100_000).unwrap();
    let shear = (case.base_middle(&sim) - start).dot(case.down_slope());
    let exact = case.exact_elastic_shear();
    assert!((shear / exact - 1.0).abs() < 1e-5, "{shear} {exact}");
    assert!(sim.stages.contacts().all(|c| !c.slipping));
}

fn rectangle(x: f64, y: f64, w: f64, h: f64) -> Polygon {
    Polygon::rectangle(DVec2::new(x, y), DVec2::new(x + w, y + h)).unwrap()
}

/// A world under g = 9.81 m/s^2 with `damping`, and a block stage on `joint` holding a fixed
/// 4 m x 1 m base (block 0) whose top is at y = 0.
fn on_a_base(joint: CoulombParams, damping: f64) -> (World<D2>, BlockStage<CoulombSlip>) {
    let mut world = World::new(WorldConfig::<D2> {
        gravity: DVec2::new(0.0, -9.81),
        local_damping: damping,
        ..WorldConfig::default()
    })
    .unwrap();
    let mut stage = BlockStage::new(CoulombSlip, joint, 1e-3).unwrap();
    let base = stage
        .add_block(&mut world, &rectangle(-2.0, -1.0, 4.0, 1.0), 2600.0, 0.01)
        .unwrap();
    stage.fix_block(&mut world, base).unwrap();
    (world, stage)
}

/// Three blocks stacked off-centre on a fixed base come to rest under local damping: the
/// unbalanced-force ratio falls below 1e-5 and the normal forces across each interface
/// carry the weight above it to 1e-6.
#[test]
fn a_stack_of_blocks_comes_to_rest_carrying_its_weight() {
    let (mut world, mut stage) = on_a_base(CoulombParams::frictional(1e10, 5e9, 0.6).unwrap(), 0.7);
    let widths = [1.2, 1.0, 0.6];
    let mut y = 0.0;
    for (k, &w) in widths.iter().enumerate() {
        stage
            .add_block(&mut world, &rectangle(-0.5 + 0.1 * k as f64, y, w, 0.5), 2600.0, 0.01)
            .unwrap();
        y += 0.5;
    }
    let mut sim = Simulation::new(world, stage);
    sim.solve_ratio(1e-8, 100, 200_000).unwrap();
    let r = sim.unbalanced_force_ratio().unwrap();
    assert!(r.max_ratio < 1e-5, "{r:?}");
    let p = sim.world.particles();
    for k in 1..=3 {
        let above: f64 = (k..=3).map(|b| p.mass()[sim.stages.blocks()[b].body()] * 9.81).sum();
        // Upward forces on block k from the block below it.
        let carried: f64 = sim
            .stages
            .contacts()
            .map(|c| {
                let (o, q) = (c.geometry.owner as usize, c.geometry.other as usize);
                if (o, q) == (k, k - 1) {
                    c.force.y
                } else if (o, q) == (k - 1, k) {
                    -c.force.y
                } else {
                    0.0
                }
            })
            .sum();
        assert!((carried / above - 1.0).abs() < 1e-6, "interface {k}: {carried} {above}");
    }
}

/// A frictionless block dropped 0.1 m flat onto a fixed base bounces back to its height, at
/// a quarter of the automatic step (which resolves the impact in about 40 steps): the top of
/// the rebound within 1e-3 of the drop and the energy ledger closed to 1e-3. (At the
/// automatic step, 10 steps an impact, both are off by 2%; at half of it, 0.1%.)
#[test]
fn a_frictionless_block_bounces_back_to_its_height() {
    let (mut world, mut stage) = on_a_base(CoulombParams::frictional(1e9, 1e9, 0.0).unwrap(), 0.0);
    stage
        .add_block(&mut world, &rectangle(-0.5, 0.1, 1.0, 0.5), 2600.0, 0.01)
        .unwrap();
    let body = stage.blocks()[1].body();
    let mut sim = Simulation::new(world, stage);
    let dt = 0.25 * sim.estimate_time_step().unwrap();
    sim.set_time_step(TimeStep::Fixed(dt)).unwrap();
    let y0 = sim.world.particles().position()[body].y;
    let mut touched = false;
    let mut top = f64::MIN;
    while sim.world.time() < 0.5 {
        sim.step().unwrap();
        let p = sim.world.particles();
        touched |= !sim.stages.contacts().all(|c| c.state.is_none());
        if touched && p.velocity()[body].y > 0.0 {
            top = top.max(p.position()[body].y);
        }
    }
    assert!(touched);
    assert!((top - y0).abs() < 1e-3 * 0.1, "{top} {y0}");
    let e = sim.world.energy();
    assert!(e.relative_closure_error().abs() < 1e-3, "{e:?}");
}

/// Refused, naming the value, with the world and the stage untouched: a concave outline (to
/// a block or to cutting), an edge below twice the rounding length, a density that is not
/// positive, one bad outline among several; a tolerance that is not positive and a joint the
/// law refuses.
#[test]
fn bad_blocks_and_stages_are_refused() {
    let mut world = World::new(WorldConfig::<D2>::default()).unwrap();
    let joint = CoulombParams::frictional(1e10, 1e10, 0.5).unwrap();
    let mut stage = BlockStage::new(CoulombSlip, joint, 1e-3).unwrap();
    let l = Polygon::new(
        [(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]
            .iter()
            .map(|&(x, y)| DVec2::new(x, y))
            .collect(),
    )
    .unwrap();
    let e = stage.add_block(&mut world, &l, 2600.0, 0.01).unwrap_err();
    assert_eq!(e, BlockError::NotConvex { vertex: 3 });
    let e = cut(&l, &[], DeadEnds::Drop).unwrap_err();
    assert_eq!(e, BlockError::NotConvex { vertex: 3 });
    // Several outlines: checked before any is added, the refused one named.
    let outlines = [rectangle(0.0, 0.0, 1.0, 1.0), l.clone()];
    let e = stage.add_blocks(&mut world, &outlines, 2600.0, 0.01).unwrap_err();
    assert!(matches!(e, BlockError::Outline { outline: 1, .. }), "{e}");
    let e = stage
        .add_block(&mut world, &rectangle(0.0, 0.0, 1.0, 0.01), 2600.0, 0.01)
        .unwrap_err();
    assert!(matches!(e, BlockError::EdgeTooShort { edge: 1, .. }), "{e}");
    let e = stage
        .add_block(&mut world, &rectangle(0.0, 0.0, 1.0, 1.0), -1.0, 0.01)
        .unwrap_err();
    assert!(e.to_string().contains("density") && e.to_string().contains("-1"), "{e}");
    assert!(world.particles().is_empty() && stage.blocks().is_empty());
    let e = BlockStage::new(CoulombSlip, joint, 0.0).unwrap_err();
    assert!(e.to_string().contains("tolerance"), "{e}");
    let bad = CoulombParams {
        friction: -0.1,
        ..joint
    };
    assert!(BlockStage::new(CoulombSlip, bad, 1e-3).is_err());
}

/// Goodman & Bray's regimes at phi = 30 deg, h = 1 m, tilted on and held 1.5 s: stable and
/// toppling at psi = 20 deg on either side of b = tan(psi) h + 2 d; sliding, and sliding and
/// toppling at 35 deg on either side of tan(phi) h + 2 d (a sliding block's limit).
#[test]
fn a_block_on_an_incline_stays_slides_or_topples_as_its_regime() {
    for (slope, friction, width, slides, topples) in [
        (20.0, 30.0, 0.40, false, false),
        (20.0, 30.0, 0.33, false, true),
        (35.0, 30.0, 0.63, true, false),
        (35.0, 30.0, 0.55, true, true),
    ] {
        let case = Incline {
            local_damping: 0.7,
            block: (width, 1.0),
            ..Incline::new(f64::to_radians(slope), f64::to_radians(friction))
        };
        let expected = Regime { slides, topples };
        assert_eq!(case.regime(), expected, "{slope} {friction} {width}");
        let mut sim = case.build().unwrap();
        let (regime, slide, turn) = case.observe(&mut sim, 2000, 1.5).unwrap();
        assert_eq!(regime, expected, "{slope} {friction} {width}: {slide} {turn}");
    }
}

/// Direct shear of two blocks on a Barton-Bandis joint (JRC 10, JCS 100 MPa, phi_r 25 deg,
/// L 0.1 m) at sigma_n = 5 MPa: the peak 3.9079 MPa within 0.5% at delta_p = 0.914 mm
/// within 3%, softening after it to below 90% of the peak by 10 mm, the joint dilating.
#[test]
fn two_blocks_on_a_barton_bandis_joint_shear_to_the_peak_and_soften() {
    let joint = BartonBandis::new(10.0, 100e6, 0.1, 150e6, 25f64.to_radians()).unwrap();
    let params = BartonBandisParams {
        joint,
        shear_stiffness: 1e11,
    };
    let curve = DirectShear::new(5e6).run(BartonBandisJoint, params).unwrap();
    let peak = curve.iter().copied().fold(ShearPoint::default(), |a, q| {
        if q.shear_stress > a.shear_stress {
            q
        } else {
            a
        }
    });
    assert!((peak.shear_stress / 3.9079e6 - 1.0).abs() < 5e-3, "{peak:?}");
    assert!(
        (peak.displacement / joint.peak_shear_displacement() - 1.0).abs() < 0.03,
        "{peak:?}"
    );
    let last = curve[curve.len() - 1];
    assert!(
        last.shear_stress < 0.9 * peak.shear_stress && last.dilation > 0.0,
        "{last:?}"
    );
    assert!((last.normal_stress / 5e6 - 1.0).abs() < 1e-2, "{last:?}");
}

/// A brick wall cut from one rectangle by two joint sets (horizontal courses, staggered
/// heads one course long: 27 blocks with the base) comes to rest under its weight: the ratio
/// below 1e-6 and the base carrying the bricks' weight to 1e-6.
#[test]
fn a_brick_wall_cut_by_two_joint_sets_stands_on_its_base() {
    let mut sim = dem::scenes::brick_wall(6, 4).unwrap();
    assert_eq!(sim.stages.blocks().len(), 1 + 4 * 6 + 2);
    sim.solve_ratio(1e-6, 100, 100_000).unwrap();
    let p = sim.world.particles();
    let weight: f64 = sim.stages.blocks()[1..].iter().map(|b| p.mass()[b.body()] * 9.81).sum();
    let carried: f64 = sim
        .stages
        .contacts()
        .map(|c| match (c.geometry.owner, c.geometry.other) {
            (0, _) => c.force.y,
            (_, 0) => -c.force.y,
            _ => 0.0,
        })
        .sum();
    // The base pushes the bricks up by their weight.
    assert!((-carried / weight - 1.0).abs() < 1e-6, "{carried} {weight}");
}

/// A brick wall of `columns` x `rows` run `steps` on one thread, saved, and the same run on
/// two threads and, saved half-way on one thread, loaded and run on two: the same restart
/// bytes (the block stage's search made anew after loading finds the same sub-contacts).
#[cfg(feature = "serde")]
fn runs_the_same_on_threads_and_across_a_restart(columns: usize, rows: usize, steps: u64) {
    use dem::restart::{load_simulation, save};
    let run = |threads: usize, steps: u64| {
        dem::parallel::with_threads(threads, || {
            let mut sim = dem::scenes::brick_wall(columns, rows).unwrap();
            sim.run(steps).unwrap();
            sim
        })
        .unwrap()
    };
    let whole = save(&run(1, steps)).unwrap();
    assert!(save(&run(2, steps)).unwrap() == whole, "two threads changed the run");
    let half = save(&run(1, steps / 2)).unwrap();
    let mut half = load_simulation::<D2, BlockStage<CoulombSlip>>(&half).unwrap();
    dem::parallel::with_threads(2, || half.run(steps - steps / 2))
        .unwrap()
        .unwrap();
    assert!(save(&half).unwrap() == whole, "restart changed the run");
}

/// Restart and threads: a 6 x 4 brick wall, 600 steps (its bodies one shard).
#[cfg(feature = "serde")]
#[test]
fn a_block_scene_restarts_and_runs_the_same_on_any_thread_count() {
    runs_the_same_on_threads_and_across_a_restart(6, 4, 600);
}

/// Threads across shards: a brick wall of about 5100 blocks, two shards of bodies, so that
/// the pairs cross from one to the other and two threads take a shard each, 50 steps.
#[cfg(feature = "serde")]
#[test]
#[ignore = "heavy: 5100 blocks (CI runs it in release)"]
fn a_block_mass_of_two_shards_runs_the_same_on_any_thread_count() {
    assert!(dem::scenes::brick_wall(100, 51).unwrap().world.particles().len() >= 5000);
    runs_the_same_on_threads_and_across_a_restart(100, 51, 50);
}

/// A plane failure by friction reduction: a wedge on one joint through the toe of a 60-degree
/// slope, dipping 35 degrees, friction 40 degrees: its factor of safety within 2e-3 of the
/// limit equilibrium's tan(40) / tan(35) = 1.19836.
#[test]
fn a_plane_failure_has_the_limit_equilibrium_factor_of_safety() {
    use dem::blocky::factor_of_safety::{factor_of_safety, Search};
    use dem::blocky::slope::{plane_failure_factor, Slope};
    let (friction, dip) = (40f64.to_radians(), 35f64.to_radians());
    let slope = Slope::new(friction).unwrap();
    let mut sim = slope.build(&[slope.toe_plane(dip).unwrap()]).unwrap();
    assert_eq!(sim.stages.blocks().len(), 2);
    sim.solve_ratio(1e-6, 100, 100_000).unwrap();
    let search = Search {
        bracket: (0.8, 2.0),
        halvings: 10,
        steps: 2000,
        ratio: 1e-5,
    };
    let (fos, trials) = factor_of_safety(&sim, search).unwrap();
    let exact = plane_failure_factor(friction, dip);
    assert!((fos / exact - 1.0).abs() < 2e-3, "{fos} {exact} {trials:?}");
    // A bracket that does not fail at its upper end is refused.
    let short = Search {
        bracket: (0.8, 1.1),
        ..search
    };
    assert!(factor_of_safety(&sim, short).is_err());
}

/// Goodman & Bray's multi-block toppling: ten columns on a 20-degree base stop standing at a
/// friction within 0.3 degrees of their limit equilibrium's (35.29 deg with the rounded
/// corners' contacts); a row too low to topple has the limit of sliding, phi = psi.
#[test]
fn a_row_of_columns_topples_at_the_limit_equilibrium_friction() {
    use dem::blocky::factor_of_safety::{factor_of_safety, Search};
    use dem::blocky::toppling::Toppling;
    let heights = vec![1.0, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 5.0, 4.0];
    let row = Toppling::new(20f64.to_radians(), 1.0, heights).unwrap();
    let exact = row.limit_friction();
    // The limit equilibrium itself: a row of columns too low to topple needs what one block
    // needs to slide on the base, phi = psi.
    let low = Toppling::new(20f64.to_radians(), 1.0, vec![0.5; 6]).unwrap();
    assert!(
        (low.limit_friction() - 20f64.to_radians()).abs() < 1e-9,
        "{}",
        low.limit_friction()
    );
    let start = 45f64.to_radians();
    let mut sim = row.build(start).unwrap();
    sim.solve_ratio(1e-6, 100, 100_000).unwrap();
    let search = Search {
        bracket: (1.0, 3.0),
        halvings: 10,
        steps: 4000,
        ratio: 1e-5,
    };
    let (factor, _) = factor_of_safety(&sim, search).unwrap();
    let found = (start.tan() / factor).atan();
    assert!(
        (found - exact).to_degrees().abs() < 0.3,
        "{} {}",
        found.to_degrees(),
        exact.to_degrees()
    );
    assert!(Toppling::new(0.3, 1.0, vec![]).is_err() && Toppling::new(0.3, 0.0, vec![1.0]).is_err());
}

/// A continuously yielding joint (Cundall & Hart 1984) sheared between two blocks at 1 MPa:
/// its plastic shear is the blocks' shear displacement less the elastic tau / k_s to 1e-3,
/// and by that plastic shear u_p its friction has worn from 40 towards 30 degrees, phi_m -
/// phi = (phi_m0 - phi) exp(-u_p / R) within 0.5% (the law alone: its unit tests).
#[test]
fn a_continuously_yielding_joint_wears_between_two_blocks() {
    use dem::blocky::{ContinuouslyYielding, ContinuouslyYieldingJoint};
    let (phi, phi0, roughness) = (30f64.to_radians(), 40f64.to_radians(), 1e-3);
    let joint = ContinuouslyYielding::new((1e10, 0.0), (1e10, 0.0), (phi, phi0), roughness).unwrap();
    let test = DirectShear {
        travel: 3e-3,
        ..DirectShear::new(1e6)
    };
    let (curve, sim) = test.simulate(ContinuouslyYieldingJoint, joint).unwrap();
    let last = curve[curve.len() - 1];
    for c in sim.stages.contacts() {
        let s = c.state.unwrap();
        // The plastic shear from the blocks' motion, and the friction it wears the joint to.
        let plastic = last.displacement - s.shear_stress.abs() / 1e10;
        assert!((s.plastic_shear / plastic - 1.0).abs() < 1e-3, "{s:?} {plastic}");
        assert!(plastic > 1e-3, "{s:?}");
        let worn = phi + (phi0 - phi) * (-plastic / roughness).exp();
        assert!(
            ((s.mobilised_friction - phi) / (worn - phi) - 1.0).abs() < 5e-3,
            "{s:?} {}",
            worn.to_degrees()
        );
    }
}

/// Stress boundaries on block faces: a 1 m x 0.5 m block pressed on its top by 1 MPa rests
/// on the base at the closure (m g + p b) / (k_n b) to 1e-6; pushed on its left face by a
/// fixed 0.1 MPa over a frictionless base it slides at a = t h / m (the leapfrog's exact
/// answer at a constant force and step to 1e-9), the ledger closing to 1e-9 with the
/// tractions' work booked as applied.
#[test]
fn tractions_on_block_faces_press_and_push() {
    let (mut world, mut stage) = on_a_base(CoulombParams::frictional(1e10, 5e9, 0.5).unwrap(), 0.7);
    let block = stage
        .add_block(&mut world, &rectangle(-0.5, 0.0, 1.0, 0.5), 2600.0, 0.01)
        .unwrap();
    // Edge 2 runs along the top (from (0.5, 0.5) to (-0.5, 0.5)).
    stage.add_traction(block, 2, 1e6, DVec2::ZERO).unwrap();
    assert!(stage.add_traction(block, 4, 1e6, DVec2::ZERO).is_err());
    assert!(stage.add_traction(7, 0, 1e6, DVec2::ZERO).is_err());
    assert!(stage.add_traction(block, 0, f64::NAN, DVec2::ZERO).is_err());
    let body = stage.blocks()[block].body();
    stage.apply_tractions(&mut world).unwrap();
    let mut sim = Simulation::new(world, stage);
    let y0 = sim.world.particles().position()[body].y;
    sim.solve_ratio(1e-9, 100, 200_000).unwrap();
    let weight = sim.world.particles().mass()[body] * 9.81;
    let sunk = y0 - sim.world.particles().position()[body].y;
    let exact = (weight + 1e6 * 1.0) / 1e10;
    assert!((sunk / exact - 1.0).abs() < 1e-6, "{sunk} {exact}");

    let (mut world, mut stage) = on_a_base(CoulombParams::frictional(1e10, 5e9, 0.0).unwrap(), 0.0);
    let mass = 2600.0 * 0.5;
    let sunk = mass * 9.81 / 1e10;
    let block = stage
        .add_block(&mut world, &rectangle(-0.5, -sunk, 1.0, 0.5), 2600.0, 0.01)
        .unwrap();
    // Edge 3 is the left face; a fixed stress along +x.
    stage.add_traction(block, 3, 0.0, DVec2::new(1e5, 0.0)).unwrap();
    let body = stage.blocks()[block].body();
    stage.apply_tractions(&mut world).unwrap();
    let mut sim = Simulation::new(world, stage);
    let dt = 0.5 * sim.estimate_time_step().unwrap();
    sim.set_time_step(TimeStep::Fixed(dt)).unwrap();
    let x0 = sim.world.particles().position()[body].x;
    let steps = 2000;
    sim.run(steps).unwrap();
    let a = 1e5 * 0.5 / mass;
    let slid = sim.world.particles().position()[body].x - x0;
    // The leapfrog from rest (its first half-kick from v(0) = 0) at a constant force: x_n =
    // a (n dt)^2 / 2.
    let exact = 0.5 * a * (steps as f64 * dt).powi(2);
    assert!((slid / exact - 1.0).abs() < 1e-9, "{slid} {exact}");
    let e = sim.world.energy();
    assert!(e.relative_closure_error().abs() < 1e-9 && e.work_applied > 0.0, "{e:?}");
}

/// A servo-controlled platen (PFC's wall servo on a block) pressing a column of two 1 m x
/// 0.5 m blocks on the base to 1 MPa: the stress on it reaches the target to 1e-9, and it
/// has come down by the three joints' closures, (3 sigma b + 3 W) / (k_n b), W a block's
/// weight, to 1e-6; the ledger closes to 1e-4 (7e-5) with the drive's work booked as the
/// supports' (the platen's kinetic energy and its contacts' work over the half-step before
/// each change of its velocity; without them 1%). A servo out of range is refused.
#[test]
fn a_servo_controlled_block_presses_a_column_to_its_target_stress() {
    let (mut world, mut stage) = on_a_base(CoulombParams::frictional(1e10, 5e9, 0.5).unwrap(), 0.7);
    for y in [0.0, 0.5] {
        stage
            .add_block(&mut world, &rectangle(-0.5, y, 1.0, 0.5), 2600.0, 0.01)
            .unwrap();
    }
    let platen = stage
        .add_block(&mut world, &rectangle(-0.5, 1.0, 1.0, 0.2), 2600.0, 0.01)
        .unwrap();
    let servo = Servo::<D2> {
        direction: DVec2::new(0.0, -2.0),
        area: 1.0,
        target_stress: 1e6,
        gain_fraction: 0.5,
        max_speed: 0.05,
    };
    let bad = Servo::<D2> {
        gain_fraction: 1.5,
        ..servo
    };
    assert!(stage.add_servo(&mut world, platen, bad).is_err());
    assert!(stage.add_servo(&mut world, 9, servo).is_err());
    assert!(stage.servos().is_empty());
    stage.add_servo(&mut world, platen, servo).unwrap();
    let body = stage.blocks()[platen].body();
    let mut sim = Simulation::new(world, stage);
    let y0 = sim.world.particles().position()[body].y;
    sim.run(20_000).unwrap();
    let stress = sim.stages.servo_stress(0).unwrap();
    assert!((stress / 1e6 - 1.0).abs() < 1e-9, "{stress}");
    let weight = 2600.0 * 0.5 * 9.81;
    let exact = (3.0 * 1e6 + 3.0 * weight) / 1e10;
    let down = y0 - sim.world.particles().position()[body].y;
    assert!((down / exact - 1.0).abs() < 1e-6, "{down} {exact}");
    let e = sim.world.energy();
    assert!(
        e.relative_closure_error().abs() < 1e-4 && e.work_boundary > 0.0,
        "{e:?}"
    );
}

/// A sub-contact's joint state goes with its corner from edge to edge: a wedge pressed tip
/// down onto a base whose top bends down by 3 degrees at x = 0, dragged along it at constant
/// speed (held from turning), keeps one sub-contact at its tip from the first edge, over the
/// bend's corner, onto the second edge, its shear stress near its strength all the way,
/// never starting again from the elastic (where the corner-to-corner sub-contact changes
/// owner, its state passes to the nearest).
#[test]
fn a_corner_carries_its_joint_state_across_edges() {
    let bend = 3f64.to_radians();
    let mut world = World::new(WorldConfig::<D2> {
        local_damping: 0.7,
        ..WorldConfig::default()
    })
    .unwrap();
    let joint = CoulombParams::frictional(1e10, 5e9, 0.3).unwrap();
    let mut stage = BlockStage::new(CoulombSlip, joint, 1e-3).unwrap();
    let drop = 4.0 * bend.tan();
    let base = Polygon::new(vec![
        DVec2::new(-4.0, -1.0),
        DVec2::new(4.0, -1.0 - drop),
        DVec2::new(4.0, -drop),
        DVec2::new(0.0, 0.0),
        DVec2::new(-4.0, 0.0),
    ])
    .unwrap();
    let b = stage.add_block(&mut world, &base, 2600.0, 0.01).unwrap();
    stage.fix_block(&mut world, b).unwrap();
    let tip = [DVec2::new(-0.5, 0.0), DVec2::new(0.0, 0.5), DVec2::new(-1.0, 0.5)];
    let wedge = stage
        .add_block(&mut world, &Polygon::new(tip.to_vec()).unwrap(), 2600.0, 0.01)
        .unwrap();
    let body = stage.blocks()[wedge].body();
    // Pressed down by 1 MN/m (its strength some five steps of shear away), dragged along x
    // at 0.1 m/s, free to follow the base down.
    world.set_applied_force(body, DVec2::new(0.0, -1e6)).unwrap();
    world.set_velocity(body, DVec2::new(0.1, 0.0)).unwrap();
    world.set_fixity(body, Fixity::FREE.with(0).with(2)).unwrap();
    let mut sim = Simulation::new(world, stage);
    let mut features = vec![];
    while sim.world.time() < 10.0 {
        sim.step().unwrap();
        let contacts: Vec<_> = sim.stages.contacts().collect();
        // The tip's arc starts 4 mm above the base: it lands first.
        if sim.world.time() < 0.5 {
            continue;
        }
        assert_eq!(contacts.len(), 1, "{contacts:?}");
        let c = contacts[0];
        // At its strength, or within half of it where the load rises around the bend's corner
        // faster than the shear follows: a fresh state would start at k_s du, a tenth of it.
        let s = c.state.expect("closed");
        let limit = s.normal * 0.3f64.tan();
        assert!(s.normal > 0.0 && s.shear.abs() > 0.5 * limit, "{c:?}");
        let feature = (c.geometry.owner as usize, c.geometry.corner, c.geometry.touching);
        if features.last() != Some(&feature) {
            features.push(feature);
        }
    }
    // The tip on edge 3 (from (0, 0) back to (-4, 0)); the bend's corner 3 on the tip's
    // corner 0 (a corner-to-corner sub-contact, its blocks' first its owner); the tip on edge
    // 2 (from (4, -drop) to (0, 0)).
    let expected = vec![
        (wedge, 0, Touching::Edge(3)),
        (b, 3, Touching::Corner(0)),
        (wedge, 0, Touching::Edge(2)),
    ];
    assert_eq!(features, expected);
}
