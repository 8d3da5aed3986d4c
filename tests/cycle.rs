//! The calculation cycle on dynamic scenes: integrators agree, a 3D run confined to a plane
//! equals the 2D run, monitors change nothing, the energy ledger closes, the unbalanced-force
//! ratio means what PFC says, and rejected input leaves the world as it was.

use dem::contact::{Wall2, Wall3};
use dem::prelude::*;

type Scene<D> = Simulation<D, ContactStage<D, LinearLaw>>;

/// Discs falling in a box onto each other and the floor, with friction, rotation and a
/// dashpot: contacts form, slide and break. The same numbers in 2D and in 3D (z = 0).
fn falling_discs<D: WallDim>(walls: Vec<D::Wall>, integrator: Integrator, alpha: f64) -> Scene<D> {
    let mut g = D::Vector::ZERO;
    g.set(1, -9.81);
    let config = WorldConfig::<D> {
        gravity: g,
        integrator,
        local_damping: alpha,
        time_step: TimeStep::Fixed(2e-4),
        ..WorldConfig::default()
    };
    let mut world = World::new(config).unwrap();
    let mut descs = Vec::new();
    for k in 0..40 {
        let (i, j) = (k % 8, k / 8);
        let mut x = D::Vector::ZERO;
        x.set(0, 0.1 + 0.105 * i as f64 + 0.01 * (j % 2) as f64);
        x.set(1, 0.1 + 0.11 * j as f64);
        let r = 0.03 + 0.005 * ((k * 7) % 5) as f64;
        let mut v = D::Vector::ZERO;
        v.set(0, 0.3 * (((k * 3) % 5) as f64 - 2.0));
        // The same inertia in 2D and 3D, so the planar 3D run can equal the 2D one.
        descs.push(
            ParticleDesc::<D>::new(x, r, 10.0 * r * r)
                .inertia(4.0 * r * r * r * r)
                .velocity(v),
        );
    }
    world.add_particles(descs).unwrap();
    let params = LinearParams::new(1e4, 5e3, 0.4)
        .unwrap()
        .with_normal_damping(Dashpot::CriticalRatio(0.1))
        .unwrap();
    let mut stage = ContactStage::new(LinearLaw, PairTable::uniform(params));
    for w in walls {
        stage.add_wall(w, 0).unwrap();
    }
    Simulation::new(world, stage)
}

fn box2() -> Vec<Wall2> {
    vec![
        Wall2::line(DVec2::ZERO, DVec2::Y).unwrap(),
        Wall2::line(DVec2::ZERO, DVec2::X).unwrap(),
        Wall2::line(DVec2::new(0.95, 0.0), -DVec2::X).unwrap(),
    ]
}

fn box3() -> Vec<Wall3> {
    vec![
        Wall3::plane(DVec3::ZERO, DVec3::Y).unwrap(),
        Wall3::plane(DVec3::ZERO, DVec3::X).unwrap(),
        Wall3::plane(DVec3::new(0.95, 0.0, 0.0), -DVec3::X).unwrap(),
    ]
}

/// A disc thrown spinning onto a frictional floor: it bounces, slides, and rolls, with
/// contacts forming and breaking. One particle, so no chaos: the three integrators agree to
/// round-off.
#[test]
fn integrators_agree_on_a_bouncing_spinning_disc() {
    let run = |integrator| {
        let config = WorldConfig::<D2> {
            gravity: DVec2::new(0.0, -9.81),
            integrator,
            time_step: TimeStep::Fixed(1e-4),
            ..WorldConfig::default()
        };
        let mut world = World::new(config).unwrap();
        let disc = ParticleDesc::new(DVec2::new(0.0, 0.3), 0.05, 0.5)
            .velocity(DVec2::new(1.0, 0.0))
            .angular_velocity(20.0);
        world.add_particle(disc).unwrap();
        let params = LinearParams::new(1e5, 5e4, 0.3)
            .unwrap()
            .with_normal_damping(Dashpot::CriticalRatio(0.2))
            .unwrap();
        let mut stage = ContactStage::new(LinearLaw, PairTable::uniform(params));
        stage.add_wall(Wall2::line(DVec2::ZERO, DVec2::Y).unwrap(), 0).unwrap();
        let mut sim = Simulation::new(world, stage);
        let mut touches = 0;
        for _ in 0..20_000 {
            sim.step().unwrap();
            touches += sim.stages.wall_contacts().contact_count();
        }
        (sim, touches)
    };
    let (lf, touches) = run(Integrator::Leapfrog);
    let x = lf.world.particles().position()[0].x;
    let w = lf.world.particles().angular_velocity()[0];
    assert!(
        touches > 1000 && x.abs() > 0.05 && w.abs() > 0.1,
        "it bounced, slid and rolled: {touches} {x} {w}"
    );
    // Position Verlet's round-off grows as n^2 ulp even in free flight (2x - x_prev keeps the
    // velocity only to ulp(x) / dt), and each bounce passes it on: a looser bound.
    for (integrator, tol) in [(Integrator::VelocityVerlet, 1e-10), (Integrator::PositionVerlet, 1e-6)] {
        let (other, _) = run(integrator);
        let dx = (other.world.particles().position()[0] - lf.world.particles().position()[0]).length();
        let dw = (other.world.particles().rotation()[0] - lf.world.particles().rotation()[0]).abs();
        assert!(dx < tol && dw < 100.0 * tol, "{integrator:?}: dx {dx}, dtheta {dw}");
    }
}

/// The falling pile, with collisions that amplify round-off exponentially: velocity Verlet
/// stays within 100x of the divergence of the leapfrog run from itself with one position
/// nudged by 1e-15 m. Position Verlet rounds worse (it adds dt^2 a to a difference of two
/// positions) and so seeds a larger divergence; it stays within a micrometre.
#[test]
fn integrators_on_a_chaotic_pile() {
    let steps = 1500;
    let mut runs = Vec::new();
    for integ in [
        Integrator::Leapfrog,
        Integrator::VelocityVerlet,
        Integrator::PositionVerlet,
    ] {
        let mut sim = falling_discs::<D2>(box2(), integ, 0.2);
        sim.run(steps).unwrap();
        assert!(sim.stages.particle_contacts().contact_count() > 20, "contacts formed");
        runs.push(sim);
    }
    let mut nudged = falling_discs::<D2>(box2(), Integrator::Leapfrog, 0.2);
    let x0 = nudged.world.particles().position()[0];
    nudged.world.set_position(0, x0 + DVec2::new(1e-15, 0.0)).unwrap();
    nudged.run(steps).unwrap();
    let dist = |a: &[DVec2], b: &[DVec2]| a.iter().zip(b).map(|(p, q)| (*p - *q).length()).fold(0.0, f64::max);
    let x = |k: usize| runs[k].world.particles().position().to_vec();
    let chaos = dist(&x(0), nudged.world.particles().position());
    assert!(chaos > 0.0 && chaos < 1e-6, "round-off growth {chaos}");
    let vv = dist(&x(0), &x(1));
    assert!(
        vv < 100.0 * chaos,
        "velocity Verlet differs by {vv} m (round-off growth {chaos} m)"
    );
    let pv = dist(&x(0), &x(2));
    assert!(pv < 1e-6, "position Verlet differs by {pv} m");
    // Velocity Verlet stores v(t); the leapfrog stores v(t - dt/2): they differ by dt/2 a(t).
    let v_lf = runs[0].world.particles().velocity()[5];
    let v_vv = runs[1].world.particles().velocity()[5];
    assert!((v_lf - v_vv).length() > 1e-9 && (v_lf - v_vv).length() < 1e-2);
}

#[test]
fn planar_3d_run_equals_2d_run() {
    let mut s2 = falling_discs::<D2>(box2(), Integrator::Leapfrog, 0.2);
    let mut s3 = falling_discs::<D3>(box3(), Integrator::Leapfrog, 0.2);
    s2.run(1500).unwrap();
    s3.run(1500).unwrap();
    let p2 = s2.world.particles();
    let p3 = s3.world.particles();
    for i in 0..p2.len() {
        assert_eq!(p3.position()[i].z, 0.0);
        assert!(
            (p3.position()[i].truncate() - p2.position()[i]).length() < 1e-12,
            "particle {i}"
        );
        assert!(
            (p3.angular_velocity()[i].z - p2.angular_velocity()[i]).abs() < 1e-9,
            "spin {i}"
        );
        assert_eq!(p3.angular_velocity()[i].x, 0.0);
    }
    assert_eq!(
        s2.stages.particle_contacts().contact_count(),
        s3.stages.particle_contacts().contact_count()
    );
}

#[test]
fn monitors_change_no_state() {
    let mut a = falling_discs::<D2>(box2(), Integrator::Leapfrog, 0.0);
    a.run(500).unwrap();
    let mut b = a.clone();
    for _ in 0..5 {
        let _ = b.world.energy();
        let _ = b.unbalanced_force_ratio().expect("forces recorded");
        let _ = b.world.kinetic_energy();
        let _ = b.estimate_time_step();
        let _ = b.stages.brute_force_contacts(b.world.particles());
    }
    a.run(500).unwrap();
    b.run(500).unwrap();
    assert_eq!(a.world.particles(), b.world.particles());
    assert_eq!(a.stages.particle_contacts(), b.stages.particle_contacts());
    assert_eq!(a.world.energy(), b.world.energy());
}

#[test]
fn energy_ledger_closes_with_friction_damping_and_boundary_work() {
    // A disc pushed along a frictional floor by a velocity-prescribed disc, under gravity,
    // local damping and dashpots: boundary work goes into friction, dashpots and damping.
    let config = WorldConfig::<D2> {
        gravity: DVec2::new(0.0, -9.81),
        local_damping: 0.1,
        time_step: TimeStep::Fixed(2e-5),
        ..WorldConfig::default()
    };
    let mut world = World::new(config).unwrap();
    let m = 1.0;
    world
        .add_particles([
            ParticleDesc::new(DVec2::new(0.0, 0.1), 0.1, m)
                .velocity(DVec2::new(0.5, 0.0))
                .fixity(Fixity::ALL),
            ParticleDesc::new(DVec2::new(0.21, 0.1 - m * 9.81 / 1e5), 0.1, m),
        ])
        .unwrap();
    let params = LinearParams::new(1e5, 5e4, 0.5)
        .unwrap()
        .with_normal_damping(Dashpot::CriticalRatio(0.2))
        .unwrap()
        .with_shear_damping(Dashpot::CriticalRatio(0.1))
        .unwrap();
    let mut stage = ContactStage::new(LinearLaw, PairTable::uniform(params));
    stage.add_wall(Wall2::line(DVec2::ZERO, DVec2::Y).unwrap(), 0).unwrap();
    let mut sim = Simulation::new(world, stage);
    sim.run(50_000).unwrap();
    let e = sim.world.energy();
    assert!(e.work_boundary > 0.01, "the pusher does work: {e:?}");
    assert!(e.friction > 0.005, "sliding on the floor dissipates: {e:?}");
    assert!(e.viscous > 0.0 && e.local_damping > 0.0, "{e:?}");
    assert!(
        e.relative_closure_error() < 1e-3,
        "closure {}: {e:?}",
        e.relative_closure_error()
    );
}

#[test]
fn unbalanced_force_ratio_follows_pfc() {
    // Free fall: the unbalanced force is the weight, the only applied force: ratio 1.
    let config = WorldConfig::<D3> {
        gravity: DVec3::new(0.0, 0.0, -9.81),
        time_step: TimeStep::Fixed(1e-4),
        ..WorldConfig::default()
    };
    let mut world = World::new(config).unwrap();
    world
        .add_particle(ParticleDesc::new(DVec3::new(0.0, 0.0, 5.0), 0.1, 2.0))
        .unwrap();
    let stage = ContactStage::new(LinearLaw, PairTable::uniform(LinearParams::new(1e5, 1e5, 0.5).unwrap()));
    let mut sim = Simulation::new(world, stage);
    sim.step().unwrap();
    let r = sim.unbalanced_force_ratio().expect("forces recorded");
    assert!(
        (r.mean_ratio - 1.0).abs() < 1e-15 && (r.max_ratio - 1.0).abs() < 1e-15,
        "{r:?}"
    );
    assert!((r.mean_applied - 2.0 * 9.81).abs() < 1e-12);

    // A damped pile settles: solve to a ratio of 1e-4, as PFC's `model solve ratio 1e-4`.
    let mut pile = falling_discs::<D2>(box2(), Integrator::Leapfrog, 0.7);
    let steps = pile.solve_ratio(1e-4, 100, 200_000).unwrap();
    let r = pile.unbalanced_force_ratio().expect("forces recorded");
    assert!(r.mean_ratio <= 1e-4 && steps > 100, "{r:?} after {steps}");
    assert!(pile.world.kinetic_energy() < 1e-6);
}

#[test]
fn rejected_input_leaves_the_world_unchanged() {
    let mut world = World::new(WorldConfig::<D2>::default()).unwrap();
    world.add_particle(ParticleDesc::new(DVec2::ZERO, 1.0, 1.0)).unwrap();
    let before = world.particles().clone();

    // One bad particle in a batch: none is added.
    let err = world
        .add_particles([
            ParticleDesc::new(DVec2::new(5.0, 0.0), 1.0, 1.0),
            ParticleDesc::new(DVec2::new(9.0, 0.0), 1.0, -2.0),
        ])
        .unwrap_err();
    assert_eq!(
        err,
        InputError::NotPositive {
            what: "particle mass",
            value: -2.0
        }
    );
    assert_eq!(world.particles(), &before);

    // Overlapping more than 1% of the radius: refused, naming both particles.
    let err = world
        .add_particles([
            ParticleDesc::new(DVec2::new(5.0, 0.0), 1.0, 1.0),
            ParticleDesc::new(DVec2::new(1.5, 0.0), 1.0, 1.0),
        ])
        .unwrap_err();
    match err {
        InputError::Overlapping {
            new, existing, overlap, ..
        } => {
            assert_eq!((new, existing), (2, 0));
            assert!((overlap - 0.5).abs() < 1e-12);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(world.particles(), &before);
    // Touching within the allowed fraction is accepted.
    world
        .add_particle(ParticleDesc::new(DVec2::new(1.995, 0.0), 1.0, 1.0))
        .unwrap();

    let snapshot = world.particles().clone();
    assert!(world.set_velocity(0, DVec2::new(f64::NAN, 0.0)).is_err());
    assert!(world.set_velocity(7, DVec2::ZERO).is_err());
    assert!(world.set_local_damping(1.0).is_err());
    assert!(world.set_local_damping(-0.1).is_err());
    assert!(world.set_gravity(DVec2::new(0.0, f64::INFINITY)).is_err());
    assert!(world.set_fixity(0, Fixity(0b1000)).is_err());
    assert_eq!(world.particles(), &snapshot);
    assert_eq!(world.config().local_damping, 0.0);

    let bad = WorldConfig::<D2> {
        local_damping: 1.0,
        ..WorldConfig::default()
    };
    assert!(matches!(
        World::new(bad),
        Err(InputError::OutOfRange {
            what: "local damping",
            ..
        })
    ));
    assert!(matches!(
        LinearParams::new(1e5, 1e5, -0.1),
        Err(InputError::Negative {
            what: "friction coefficient",
            ..
        })
    ));
    assert!(LinearParams::new(0.0, 1e5, 0.1).is_err());
    assert!(Dashpot::CriticalRatio(1.0).validate().is_err());
}

#[test]
fn unknown_material_stops_the_first_step() {
    let mut world = World::new(WorldConfig::<D2>::default()).unwrap();
    world
        .add_particles([
            ParticleDesc::new(DVec2::ZERO, 1.0, 1.0),
            ParticleDesc::new(DVec2::new(3.0, 0.0), 1.0, 1.0).material(3),
        ])
        .unwrap();
    let stage = ContactStage::new(LinearLaw, PairTable::uniform(LinearParams::new(1e5, 1e5, 0.5).unwrap()));
    let mut sim = Simulation::new(world, stage);
    sim.set_time_step(TimeStep::Fixed(1e-4)).unwrap();
    let before = sim.world.particles().clone();
    let err = sim.step().unwrap_err();
    assert_eq!(err, StepError::Input(InputError::UnknownMaterial { id: 3, count: 1 }));
    assert_eq!(sim.world.particles(), &before, "nothing moved");
}
