//! Rolling resistance (PFC's rrlinear, `RollingLinearLaw`): a ball rolling on a plane comes to
//! rest after the distance the model predicts, in 3D (a sphere) and 2D (a disc).
//!
//! Derivation. A ball of mass m, radius R and moment of inertia I rolls without slipping
//! (v = w R) on a horizontal plane; the contact carries the friction force f (along the
//! motion) and, with the rolling couple at its limit, M = mu_r R F_n = mu_r R m g against the
//! rolling (R_bar = R against a wall). Then
//!
//!   m dv/dt = f,   I dw/dt = -f R - M,   w = v / R,
//!
//! so (m + I / R^2) dv/dt = -M / R and the deceleration is a = mu_r g / (1 + I / (m R^2)):
//! 5/7 mu_r g for a solid sphere (I = 2/5 m R^2), 2/3 mu_r g for a disc (I = 1/2 m R^2). From
//! v0 it stops after d = v0^2 / (2 a): 7 v0^2 / (10 mu_r g) and 3 v0^2 / (4 mu_r g). The
//! couple's elastic wind-up (mu_r R F_n / k_r, k_r = k_s R^2) is a few micro-radians here,
//! and the contact point's lever R - delta/2 differs from R by m g / (2 k_n): both are far
//! below the 1% the test allows.

use dem::contact::{RollingLinearLaw, RollingParams};
use dem::prelude::*;

/// Rolls a ball of radius 1 cm from v0 = 0.5 m/s on the plane y = 0 (2D) or z = 0 (3D) and
/// returns the distance at which its velocity first reaches zero, with the exact distance.
fn stopping_distance<D: WallDim>() -> (f64, f64) {
    let (r, density, g, v0, mu_r) = (0.01, 2650.0, 9.81, 0.5, 0.05);
    let (kn, ks) = (1e6, 1e6);
    let up = D::DIM - 1;
    let mut gravity = D::Vector::ZERO;
    gravity.set(up, -g);
    let mut world = World::new(WorldConfig::<D> {
        gravity,
        ..WorldConfig::default()
    })
    .unwrap();
    let mass = density * D::particle_volume(r);
    // On the plane with its static overlap, rolling: the contact point at rest,
    // v + w x (-R up) = 0, so w = -v0 / R about z in 2D and +v0 / R about y in 3D.
    let mut x = D::Vector::ZERO;
    x.set(up, r - mass * g / kn);
    let mut v = D::Vector::ZERO;
    v.set(0, v0);
    let mut w = D::Angular::ZERO;
    let spin = if D::DIM == 2 { -v0 / r } else { v0 / r };
    w.set(D::ANGULAR_DOF / 2, spin);
    world
        .add_particle(ParticleDesc::new(x, r, mass).velocity(v).angular_velocity(w))
        .unwrap();
    let params = RollingParams::new(LinearParams::new(kn, ks, 0.5).unwrap(), mu_r).unwrap();
    let mut stage = ContactStage::new(RollingLinearLaw, PairTable::uniform(params));
    stage
        .add_wall(D::half_space(D::Vector::ZERO, D::unit(up)).unwrap(), 0)
        .unwrap();
    let mut sim = Simulation::new(world, stage);
    let mut last = 0.0;
    for _ in 0..1_000_000 {
        sim.step().unwrap();
        let p = sim.world.particles();
        let (vx, xx) = (p.velocity()[0].get(0), p.position()[0].get(0));
        if vx <= 0.0 {
            // Interpolated between the last two steps.
            let t = last / (last - vx);
            let dx = p.velocity()[0].get(0) * sim.world.dt();
            let travelled = xx - (1.0 - t) * dx;
            let inertia = sim.world.particles().inertia()[0];
            let a = mu_r * g / (1.0 + inertia / (mass * r * r));
            let energy = sim.world.energy();
            assert!(energy.relative_closure_error() < 1e-3, "{energy:?}");
            let exact = v0 * v0 / (2.0 * a);
            eprintln!("{}D: stopped after {travelled} m, exact {exact} m", D::DIM);
            return (travelled, exact);
        }
        last = vx;
    }
    panic!("the ball did not stop");
}

#[test]
fn a_sphere_stops_after_the_predicted_distance() {
    let (d, exact) = stopping_distance::<D3>();
    assert!((exact - 7.0 * 0.25 / (10.0 * 0.05 * 9.81)).abs() < 1e-12);
    assert!((d - exact).abs() < 0.01 * exact, "{d} against {exact}");
}

#[test]
fn a_disc_stops_after_the_predicted_distance() {
    let (d, exact) = stopping_distance::<D2>();
    assert!((exact - 3.0 * 0.25 / (4.0 * 0.05 * 9.81)).abs() < 1e-12);
    assert!((d - exact).abs() < 0.01 * exact, "{d} against {exact}");
}

/// A law with a couple runs pair by pair whether lanes are on or off, with the same bits:
/// spheres poured into a box, where pairs roll on each other.
#[test]
fn rolling_resistance_in_lanes_equals_pair_by_pair() {
    use dem::lab::packing::{random_placement, BoxRegion, UniformRadii};
    let run = |lanes: bool| {
        let mut world = World::new(WorldConfig::<D3> {
            gravity: DVec3::new(0.0, 0.0, -9.81),
            vector_lanes: lanes,
            ..WorldConfig::default()
        })
        .unwrap();
        let region = BoxRegion::<D3>::new(DVec3::new(0.0, 0.0, 0.0), DVec3::new(0.2, 0.2, 0.3)).unwrap();
        let radii = UniformRadii::new(0.008, 0.012).unwrap();
        let placed = random_placement::<D3, _>(&region, radii, 400, 0.0, 5, 1000).unwrap();
        world
            .add_particles(placed.iter().map(|&(x, r)| {
                ParticleDesc::with_density(x, r, 2650.0).angular_velocity(DVec3::new(x.y * 50.0, -x.x * 50.0, 3.0))
            }))
            .unwrap();
        let params = RollingParams::new(LinearParams::new(1e5, 5e4, 0.5).unwrap(), 0.1).unwrap();
        let mut stage = ContactStage::new(RollingLinearLaw, PairTable::uniform(params));
        let side = 0.2;
        for (point, normal) in [
            (DVec3::ZERO, DVec3::Z),
            (DVec3::ZERO, DVec3::X),
            (DVec3::ZERO, DVec3::Y),
            (DVec3::new(side, 0.0, 0.0), -DVec3::X),
            (DVec3::new(0.0, side, 0.0), -DVec3::Y),
        ] {
            stage.add_wall(Wall3::plane(point, normal).unwrap(), 0).unwrap();
        }
        let mut sim = Simulation::new(world, stage);
        sim.run(3000).unwrap();
        let touching = sim.stages.particle_contacts().contact_count();
        assert!(touching > 100, "the spheres touch: {touching}");
        let p = sim.world.particles();
        (p.position().to_vec(), p.angular_velocity().to_vec())
    };
    let (a, b) = (run(true), run(false));
    assert!(a == b, "lanes and pairs one by one differ");
}
