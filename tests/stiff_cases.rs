//! Stiff and extreme cases. Each either stays stable (energy balance within tolerance) or
//! stops with the guard's typed error; each test asserts which.

use dem::contact::{Wall3, WallDim};
use dem::prelude::*;
use dem::scenes::lattice_pack;

mod common;

type Linear<D> = Simulation<D, ContactStage<D, LinearLaw>>;

fn linear_stage<D: WallDim>(kn: f64, mu: f64) -> ContactStage<D, LinearLaw> {
    let p = LinearParams::new(kn, kn, mu).unwrap();
    ContactStage::new(LinearLaw, PairTable::uniform(p))
}

fn sim_with<D: WallDim>(
    config: WorldConfig<D>,
    particles: Vec<ParticleDesc<D>>,
    stage: ContactStage<D, LinearLaw>,
) -> Linear<D> {
    let mut world = World::new(config).unwrap();
    world.add_particles(particles).unwrap();
    Simulation::new(world, stage)
}

/// kn = 1e12 N/m on millimetre spheres: a sphere rattling between two walls, 200 impacts
/// with the automatic time step. Stable: the energy stays bounded, and the ledger's closure
/// error is exactly the energy change (the only error is that of resolving each impact in
/// about five steps, which a smaller safety factor shrinks as (omega dt)^2).
fn rattle(safety_factor: f64, impacts: f64) -> (f64, f64, f64) {
    let r = 1e-3;
    let p = ParticleDesc::<D3>::with_density(DVec3::ZERO, r, 2650.0).velocity(DVec3::new(1.0, 0.3, 0.0));
    let mut stage = linear_stage::<D3>(1e12, 0.0);
    let gap = 1e-6;
    stage
        .add_wall(Wall3::plane(DVec3::new(-r - gap, 0.0, 0.0), DVec3::X).unwrap(), 0)
        .unwrap();
    stage
        .add_wall(Wall3::plane(DVec3::new(r + gap, 0.0, 0.0), -DVec3::X).unwrap(), 0)
        .unwrap();
    let config = WorldConfig::<D3> {
        safety_factor,
        ..WorldConfig::default()
    };
    let mut sim = sim_with(config, vec![p], stage);
    let e0 = 0.5 * p.mass * p.velocity.length_squared();
    sim.run_until(impacts * 2.0 * gap / 1.0).unwrap();
    assert_eq!(
        sim.world.particles().velocity()[0].y,
        0.3,
        "tangential velocity untouched (no friction)"
    );
    let change = (sim.world.kinetic_energy() - e0) / e0;
    let closure = sim.world.energy().closure_error / e0;
    (change, closure, sim.world.dt())
}

#[test]
fn huge_stiffness_on_millimetre_spheres_is_stable() {
    let (change, closure, dt) = rattle(0.8, 200.0);
    assert!(dt > 1e-10 && dt < 3e-9, "automatic dt {dt}");
    assert!(change.abs() < 0.15, "energy change {change} over 200 impacts");
    assert!(
        (closure - change).abs() < 1e-9,
        "ledger closure {closure} vs change {change}"
    );
    let (fine, _, _) = rattle(0.1, 50.0);
    assert!(fine.abs() < 0.01, "energy change {fine} at safety 0.1");
}

/// A mass ratio of 1e6 in one contact: a heavy sphere hits a light one. The light one leaves
/// at 2V M/(M + m), the heavy one at V (M - m)/(M + m) (elastic, equal stiffness).
#[test]
fn mass_ratio_of_a_million() {
    let (big, small) = (1e6, 1.0);
    let v = 1.0;
    let a = ParticleDesc::<D2>::new(DVec2::ZERO, 0.5, big)
        .velocity(DVec2::new(v, 0.0))
        .inertia(1e6);
    let b = ParticleDesc::<D2>::new(DVec2::new(0.61, 0.0), 0.1, small);
    // Resolve the impact with about fifty steps (safety 0.1) so the exit speeds are accurate.
    let config = WorldConfig::<D2> {
        safety_factor: 0.1,
        ..WorldConfig::default()
    };
    let mut sim = sim_with(config, vec![a, b], linear_stage::<D2>(1e6, 0.5));
    sim.run_until(0.3).unwrap();
    let vel = sim.world.particles().velocity();
    let exact_small = 2.0 * v * big / (big + small);
    let exact_big = v * (big - small) / (big + small);
    assert!(
        (vel[1].x - exact_small).abs() / exact_small < 1e-3,
        "light {}",
        vel[1].x
    );
    assert!((vel[0].x - exact_big).abs() < 1e-6, "heavy {}", vel[0].x);
    assert!(sim.world.energy().relative_closure_error() < 1e-3);
}

/// An impact so fast that the particles would pass more than their radius into each other in
/// one step: the stage stops the run with ExcessiveOverlap and a smaller time step, and the
/// world refuses to continue.
#[test]
fn impact_through_the_radius_in_one_step_is_stopped() {
    let r = 1e-3;
    let a = ParticleDesc::<D3>::with_density(DVec3::ZERO, r, 2650.0).velocity(DVec3::new(1000.0, 0.0, 0.0));
    let b = ParticleDesc::<D3>::with_density(DVec3::new(2.5 * r, 0.0, 0.0), r, 2650.0);
    let config = WorldConfig::<D3> {
        time_step: TimeStep::FixedUnchecked(2e-6),
        ..WorldConfig::default()
    };
    let mut sim = sim_with(config, vec![a, b], linear_stage::<D3>(1e6, 0.5));
    // The two exchange indices: the error names them by id, which they keep.
    let swap = dem::core::Renumbering::from_order(vec![1, 0]).unwrap();
    sim.world.renumber(&swap, &mut sim.stages).unwrap();
    assert_eq!((sim.world.particles().id(0), sim.world.particles().id(1)), (1, 0));
    let err = sim.run(10).unwrap_err();
    match err {
        StepError::ExcessiveOverlap {
            particle,
            other,
            overlap,
            radius,
            suggested_dt,
            ..
        } => {
            assert_eq!(
                (particle, other),
                (1, Body::Particle(0)),
                "the pair by ids, as (index 0, index 1)"
            );
            assert!(overlap > 0.5 * radius);
            assert!(suggested_dt < 2e-6 && suggested_dt * 1000.0 < 0.1 * r, "{suggested_dt}");
        }
        other => panic!("expected ExcessiveOverlap, got {other:?}"),
    }
    assert!(
        format!("{err}").contains("the contact of particle 1 with particle 0"),
        "{err}"
    );
    assert!(format!("{err}").contains("use at most"));
    assert!(matches!(sim.step(), Err(StepError::Poisoned { .. })));
}

/// The same against a wall: the error says that the other body is a wall, and which.
#[test]
fn impact_through_the_radius_into_a_wall_names_the_wall() {
    let r = 1e-3;
    let a = ParticleDesc::<D3>::with_density(DVec3::new(0.0, 0.0, 1.2 * r), r, 2650.0)
        .velocity(DVec3::new(0.0, 0.0, -1000.0));
    let config = WorldConfig::<D3> {
        time_step: TimeStep::FixedUnchecked(2e-6),
        ..WorldConfig::default()
    };
    let mut stage = linear_stage::<D3>(1e6, 0.5);
    stage
        .add_wall(Wall3::plane(DVec3::new(0.0, 0.0, 9.0), -DVec3::Z).unwrap(), 0)
        .unwrap();
    stage.add_wall(Wall3::plane(DVec3::ZERO, DVec3::Z).unwrap(), 0).unwrap();
    let mut sim = sim_with(config, vec![a], stage);
    let err = sim.run(10).unwrap_err();
    assert!(
        matches!(
            err,
            StepError::ExcessiveOverlap {
                particle: 0,
                other: Body::Wall(1),
                ..
            }
        ),
        "{err:?}"
    );
    assert!(
        format!("{err}").contains("the contact of particle 0 with wall 1"),
        "{err}"
    );
}

fn hanging_ball(ts: TimeStep) -> Simulation<D2, AnchorSprings<D2>> {
    let config = WorldConfig::<D2> {
        gravity: DVec2::new(0.0, -10.0),
        time_step: ts,
        ..WorldConfig::default()
    };
    dem::scenes::ball_on_spring(config, DVec2::ZERO, 1.0, 1.0).unwrap()
}

/// A fixed time step 1.5x the estimate is refused with the estimate in the error; opting out
/// runs it, stable for a single spring (omega dt = 1.2 < 2) with an exact energy balance. At
/// 3x (omega dt = 2.4) the run blows up and the energy guard stops it.
#[test]
fn time_steps_above_the_estimate() {
    let mut sim = hanging_ball(TimeStep::Auto);
    let estimate = sim.estimate_time_step().unwrap();
    assert!((estimate - 0.8).abs() < 1e-12);
    let refused = sim.set_time_step(TimeStep::Fixed(1.5 * estimate)).unwrap_err();
    assert_eq!(
        refused,
        InputError::TimeStepAboveEstimate {
            dt: 1.5 * estimate,
            estimate
        }
    );
    assert_eq!(
        sim.world.config().time_step,
        TimeStep::Auto,
        "refused setting left no trace"
    );

    sim.set_time_step(TimeStep::FixedUnchecked(1.5 * estimate)).unwrap();
    sim.run(2000).unwrap();
    let y = sim.world.particles().position()[0].y;
    assert!(y > -20.5 && y < 0.5, "bounded oscillation, y = {y}");
    assert!(sim.world.energy().relative_closure_error() < 1e-9);

    let mut sim = hanging_ball(TimeStep::FixedUnchecked(3.0 * estimate));
    let err = sim.run(2000).unwrap_err();
    match err {
        StepError::EnergyGrowth { step, suggested_dt, .. } => {
            assert!(step < 50, "caught early, at step {step}");
            assert!((suggested_dt - estimate).abs() < 1e-12);
        }
        other => panic!("expected EnergyGrowth, got {other:?}"),
    }
    assert!(sim.world.particles().position()[0].is_finite());
}

/// A column of ten spheres on the floor (the pack scene's law) at 1.5x and 3x its estimate
/// (opt-out). The estimate is 0.8 m / (sqrt(k m + c^2) + c) at the bottom sphere, whose sums
/// are k = 2 (k_n + k_s) = 2 (9/7) k_n and c = 100 m (the floor's dashpot, m_eff = m) + 50 m
/// (its neighbour's, m_eff = m/2): 0.41 sqrt(m / k_n), where without the dashpots it was 0.50.
/// The chain's highest mode is stable below about sqrt(m / k_n). At 1.5x it stays at rest; at
/// 3x the guard stops the run before any NaN.
#[test]
fn column_above_the_estimate() {
    let mut sim = lattice_pack::<D3>([1, 1, 10], true).unwrap();
    let estimate = sim.estimate_time_step().unwrap();
    let kn = 2e5;
    let expected = 0.8 * dem::core::damped_step(1.0, 2.0 * (1.0 + 2.0 / 7.0) * kn, 150.0);
    assert!(
        (estimate / expected - 1.0).abs() < 1e-12,
        "{estimate} against {expected}"
    );
    assert!((estimate * kn.sqrt() - 0.405).abs() < 5e-4, "{}", estimate * kn.sqrt());
    sim.set_time_step(TimeStep::FixedUnchecked(1.5 * estimate)).unwrap();
    sim.run(5000).unwrap();
    assert!(
        sim.world.kinetic_energy() < 1e-9,
        "column at rest: {}",
        sim.world.kinetic_energy()
    );

    let mut sim = lattice_pack::<D3>([1, 1, 10], true).unwrap();
    sim.set_time_step(TimeStep::FixedUnchecked(3.0 * estimate)).unwrap();
    let err = sim.run(5000).unwrap_err();
    assert!(matches!(err, StepError::EnergyGrowth { .. }), "{err:?}");
    assert!(sim.world.particles().position().iter().all(|x| x.is_finite()));
}

/// A radius ratio of 100 in one packing: small spheres rain onto a large fixed one and a
/// floor. At every check the contacts found through the neighbour list are exactly those that
/// brute force finds at the same positions, and the run stays stable.
#[test]
fn radius_ratio_of_one_hundred() {
    let (big_r, small_r) = (0.5, 0.005);
    let big = ParticleDesc::<D3>::with_density(DVec3::ZERO, big_r, 2000.0).fixity(Fixity::ALL);
    let mut ps = vec![big];
    // A loose lattice of small spheres just above the big one, alternate rows offset.
    for i in 0..12 {
        for j in 0..12 {
            for k in 0..3 {
                let off = if k % 2 == 1 { 0.006 } else { 0.0 };
                let x = DVec3::new(
                    -0.15 + 0.025 * i as f64 + off,
                    -0.15 + 0.025 * j as f64 + off,
                    big_r + 0.02 + 0.025 * k as f64,
                );
                ps.push(ParticleDesc::with_density(x, small_r, 2000.0));
            }
        }
    }
    let mut stage = linear_stage::<D3>(1e4, 0.3);
    stage
        .add_wall(Wall3::plane(DVec3::new(0.0, 0.0, -big_r), DVec3::Z).unwrap(), 0)
        .unwrap();
    let config = WorldConfig::<D3> {
        gravity: DVec3::new(0.0, 0.0, -9.81),
        local_damping: 0.3,
        ..WorldConfig::default()
    };
    let mut sim = sim_with(config, ps, stage);
    let mut max_contacts = 0;
    for _ in 0..20 {
        sim.run(99).unwrap();
        max_contacts = max_contacts.max(common::step_and_check_contacts(&mut sim));
    }
    assert!(max_contacts > 50, "contacts formed: {max_contacts}");
    assert!(
        sim.stages.particle_contacts().contacts().any(|((i, _), _)| i == 0),
        "small ones on the big one"
    );
    let report = sim.world.energy();
    assert!(report.relative_closure_error() < 0.02, "{report:?}");
}

/// Coordinates of 1e6 m with micrometre overlaps: the overlap, hence the force, is resolved
/// to better than 1e-3 and a sphere resting on a floor at that height stays at rest.
#[test]
fn far_coordinates_with_micrometre_overlaps() {
    let x0 = DVec3::new(1e6, -1e6, 1e6);
    let (r, kn) = (0.01, 1e8);
    let overlap = 1e-6;
    let a = ParticleDesc::<D3>::with_density(x0, r, 2650.0).fixity(Fixity::ALL);
    let b =
        ParticleDesc::<D3>::with_density(x0 + DVec3::new(2.0 * r - overlap, 0.0, 0.0), r, 2650.0).fixity(Fixity::ALL);
    let mut sim = sim_with(WorldConfig::default(), vec![a, b], linear_stage::<D3>(kn, 0.5));
    sim.step().unwrap();
    let f = sim.world.stage_forces().force[1].x;
    assert!((f - kn * overlap).abs() / (kn * overlap) < 1e-3, "force {f}");

    // Resting on a floor at z = 1e6 at its exact static overlap m g / kn (~1e-6 m).
    let g = 9.81;
    let mut stage = linear_stage::<D3>(kn, 0.5);
    stage.add_wall(Wall3::plane(x0, DVec3::Z).unwrap(), 0).unwrap();
    let m = 2650.0 * D3::particle_volume(r);
    let rest = ParticleDesc::<D3>::with_density(x0 + DVec3::new(0.0, 0.0, r - m * g / kn), r, 2650.0);
    let config = WorldConfig::<D3> {
        gravity: DVec3::new(0.0, 0.0, -g),
        ..WorldConfig::default()
    };
    let mut sim = sim_with(config, vec![rest], stage);
    let mut vmax: f64 = 0.0;
    for _ in 0..5000 {
        sim.step().unwrap();
        vmax = vmax.max(sim.world.particles().velocity()[0].length());
    }
    // The position is resolved to its ulp (1.2e-10 m at 1e6 m, a tenth of a percent of the
    // overlap); the sphere then jitters at speeds of order ulp * omega, and no more.
    let ulp = x0.z * f64::EPSILON;
    let omega = (kn / m).sqrt();
    let static_overlap = m * g / kn;
    let z = sim.world.particles().position()[0].z - x0.z;
    assert!(
        (r - z - static_overlap).abs() < 4.0 * ulp,
        "overlap {} vs {static_overlap}",
        r - z
    );
    assert!(
        vmax < 4.0 * ulp * omega,
        "max speed {vmax}, bound {}",
        4.0 * ulp * omega
    );
}

/// A column of ten spheres with dashpots at 0.95 of critical damping (allowed to pull) dropped
/// onto the floor. The dashpots shorten the automatic step (0.8 m / (sqrt(k m + c^2) + c) per
/// sphere), and with it the column settles, stable. The ledger's closure error is second order
/// in the step: measured 6.5% of the energy the dashpots took at the automatic step (its
/// estimate at rest), then 3.3e-2, 7.1e-3, 1.7e-3, 4.3e-4 at 0.8, 0.4, 0.2, 0.1 times it
/// (the dashpot's first contact step sees the velocity before its own pull). At the step the
/// estimate gives without the dashpots the run blows up and the guard stops it before any NaN.
#[test]
fn heavy_dashpots_shorten_the_automatic_step() {
    let column = |beta: f64, time_step: TimeStep| {
        let kn = 2e5;
        let mut p = LinearParams::new(kn, 2.0 / 7.0 * kn, 0.5).unwrap();
        if beta > 0.0 {
            p = p
                .with_normal_damping(Dashpot::CriticalRatio(beta))
                .unwrap()
                .with_dashpot_tension(true);
        }
        let mut stage = ContactStage::new(LinearLaw, PairTable::uniform(p));
        stage.add_wall(Wall3::plane(DVec3::ZERO, DVec3::Z).unwrap(), 0).unwrap();
        let spheres = (0..10)
            .map(|k| ParticleDesc::<D3>::new(DVec3::new(0.0, 0.0, 0.51 + 0.999 * k as f64), 0.5, 1.0))
            .collect();
        let config = WorldConfig::<D3> {
            gravity: DVec3::new(0.0, 0.0, -10.0),
            time_step,
            ..WorldConfig::default()
        };
        sim_with(config, spheres, stage)
    };
    let undamped = column(0.0, TimeStep::Auto).estimate_time_step().unwrap();
    let mut sim = column(0.95, TimeStep::Auto);
    let damped = sim.estimate_time_step().unwrap();
    assert!(damped < 0.5 * undamped, "{damped} against {undamped}");
    sim.run(20_000).unwrap();
    assert!(
        sim.world.kinetic_energy() < 1e-20,
        "settled: {}",
        sim.world.kinetic_energy()
    );
    let closure = |sim: &Linear<D3>| {
        let r = sim.world.energy();
        (r.closure_error / r.viscous).abs()
    };
    assert!(closure(&sim) < 0.07, "{:?}", sim.world.energy());
    // Second order: 0.4 and 0.2 times the estimate at rest.
    let at = |fraction: f64| {
        let mut sim = column(0.95, TimeStep::FixedUnchecked(fraction * damped));
        sim.run((8000.0 / fraction) as u64).unwrap();
        closure(&sim)
    };
    let (coarse, fine) = (at(0.4), at(0.2));
    let order = (coarse / fine).log2();
    assert!(
        fine < 2e-3 && order > 1.9,
        "closure {coarse:.3e}, {fine:.3e}: order {order:.2}"
    );

    let mut sim = column(0.95, TimeStep::FixedUnchecked(undamped));
    let err = sim.run(20_000).unwrap_err();
    assert!(matches!(err, StepError::EnergyGrowth { .. }), "{err:?}");
    assert!(sim.world.particles().position().iter().all(|x| x.is_finite()));
}
