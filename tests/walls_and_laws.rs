//! Walls use the same laws as particles, finite wall shapes behave like the infinite ones
//! where they should, and the laws' per-contact state behaves as documented.

use dem::contact::{Wall2, Wall3};
use dem::prelude::*;

fn drop_sphere_on(wall: Wall3, start: DVec3, velocity: DVec3) -> Vec<DVec3> {
    let config = WorldConfig::<D3> {
        time_step: TimeStep::Fixed(2e-5),
        ..WorldConfig::default()
    };
    let mut world = World::new(config).unwrap();
    world
        .add_particle(ParticleDesc::with_density(start, 0.05, 2500.0).velocity(velocity))
        .unwrap();
    let params = LinearParams::new(1e5, 5e4, 0.3).unwrap();
    let mut stage = ContactStage::new(LinearLaw, PairTable::uniform(params));
    stage.add_wall(wall, 0).unwrap();
    let mut sim = Simulation::new(world, stage);
    (0..3000)
        .map(|_| {
            sim.step().unwrap();
            sim.world.particles().position()[0]
        })
        .collect()
}

/// An oblique impact with friction on a plane, on one triangle and on a two-triangle mesh
/// covering the impact point: the same trajectory.
#[test]
fn plane_triangle_and_mesh_give_the_same_impact() {
    let start = DVec3::new(0.1, 0.2, 0.06);
    let v = DVec3::new(0.4, -0.2, -0.5);
    let plane = drop_sphere_on(Wall3::plane(DVec3::ZERO, DVec3::Z).unwrap(), start, v);
    let tri = drop_sphere_on(
        Wall3::triangle(
            DVec3::new(-5.0, -5.0, 0.0),
            DVec3::new(5.0, -5.0, 0.0),
            DVec3::new(0.0, 5.0, 0.0),
        )
        .unwrap(),
        start,
        v,
    );
    let mesh = drop_sphere_on(
        Wall3::mesh(
            vec![
                DVec3::new(-5.0, -5.0, 0.0),
                DVec3::new(5.0, -5.0, 0.0),
                DVec3::new(5.0, 5.0, 0.0),
                DVec3::new(-5.0, 5.0, 0.0),
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap(),
        start,
        v,
    );
    let rebound = plane.last().unwrap().z - plane[1000].z;
    assert!(rebound > 0.0, "it bounced back up");
    for k in 0..plane.len() {
        assert!((plane[k] - tri[k]).length() < 1e-12, "triangle, step {k}");
        assert!((plane[k] - mesh[k]).length() < 1e-12, "mesh, step {k}");
    }
}

/// A disc sliding along a polyline floor of two collinear edges passes the joint without a
/// bump (one wall, one contact), and keeps its energy (frictionless, no damping). The same
/// floor as two separate segments double-counts at the joint and throws the disc up.
fn slide_over(walls: Vec<Wall2>) -> (f64, f64, Simulation<D2, ContactStage<D2, LinearLaw>>) {
    let config = WorldConfig::<D2> {
        gravity: DVec2::new(0.0, -9.81),
        time_step: TimeStep::Fixed(1e-5),
        ..WorldConfig::default()
    };
    let mut world = World::new(config).unwrap();
    let (r, m, kn) = (0.05, 1.0, 1e6);
    world
        .add_particle(ParticleDesc::new(DVec2::new(-0.2, r - m * 9.81 / kn), r, m).velocity(DVec2::new(1.0, 0.0)))
        .unwrap();
    let params = LinearParams::new(kn, kn, 0.0).unwrap();
    let mut stage = ContactStage::new(LinearLaw, PairTable::uniform(params));
    for w in walls {
        stage.add_wall(w, 0).unwrap();
    }
    let mut sim = Simulation::new(world, stage);
    let (mut ymin, mut ymax) = (f64::INFINITY, f64::NEG_INFINITY);
    for _ in 0..40_000 {
        sim.step().unwrap();
        let y = sim.world.particles().position()[0].y;
        ymin = ymin.min(y);
        ymax = ymax.max(y);
    }
    (r - ymax, r - ymin, sim)
}

#[test]
fn disc_crosses_a_joint_without_a_bump() {
    let static_overlap = 9.81 / 1e6;
    let floor = Wall2::polyline(&[DVec2::new(-1.0, 0.0), DVec2::ZERO, DVec2::new(1.0, 0.0)]).unwrap();
    let (least, most, sim) = slide_over(vec![floor]);
    let p = sim.world.particles();
    assert!(p.position()[0].x > 0.15, "crossed the joint: {:?}", p.position()[0]);
    assert!((least - static_overlap).abs() < 1e-3 * static_overlap, "{least}");
    assert!((most - static_overlap).abs() < 1e-3 * static_overlap, "{most}");
    assert!((p.velocity()[0].x - 1.0).abs() < 1e-9);
    assert!(sim.world.energy().relative_closure_error() < 1e-6);

    let (least, _, _) = slide_over(vec![
        Wall2::segment(DVec2::new(-1.0, 0.0), DVec2::ZERO).unwrap(),
        Wall2::segment(DVec2::ZERO, DVec2::new(1.0, 0.0)).unwrap(),
    ]);
    assert!(
        least < 0.6 * static_overlap,
        "two segments push twice at the joint: {least}"
    );
}

/// Two spheres pressed together and sheared, then turned rigidly as a pair: the stored shear
/// force turns with the contact plane and keeps its magnitude (it is rotated into the new
/// tangent plane, not left behind), for the linear and the Hertz-Mindlin laws.
#[test]
fn shear_force_turns_with_the_contact() {
    fn check<L: ContactLaw<D3, State = dem::contact::ShearForce<DVec3>>>(law: L, params: L::Params) {
        // The test moves the spheres by hand (set_position), outside the energy balance.
        let mut world = World::new(WorldConfig::<D3> {
            time_step: TimeStep::FixedUnchecked(1e-6),
            track_energy: false,
            ..WorldConfig::default()
        })
        .unwrap();
        let r = 0.01;
        let overlap = 1e-5;
        world
            .add_particles([
                ParticleDesc::new(DVec3::ZERO, r, 1e-3).fixity(Fixity::ALL),
                ParticleDesc::new(DVec3::new(2.0 * r - overlap, 0.0, 0.0), r, 1e-3).fixity(Fixity::ALL),
            ])
            .unwrap();
        let mut sim = Simulation::new(world, ContactStage::new(law, PairTable::uniform(params)));
        // Shear: move sphere 1 along y at 1e-3 m/s for 100 steps (0.1 um).
        sim.world.set_velocity(1, DVec3::new(0.0, 1e-3, 0.0)).unwrap();
        sim.run(100).unwrap();
        sim.world.set_velocity(1, DVec3::ZERO).unwrap();
        sim.step().unwrap();
        let fs0 = sim.stages.particle_contacts().states()[0].force;
        let p = sim.world.particles().position();
        let n0 = (p[1] - p[0]).normalize();
        assert!(
            fs0.length() > 0.0 && fs0.dot(n0).abs() < 1e-12 * fs0.length(),
            "tangential: {fs0}"
        );
        // Turn the pair rigidly about z by 90 degrees in small steps: positions and velocities
        // of a rigid rotation, so no relative tangential motion.
        let c = DVec3::new(r - 0.5 * overlap, 0.0, 0.0);
        let steps = 2000;
        let omega = std::f64::consts::FRAC_PI_2 / (steps as f64 * 1e-6);
        for k in 1..=steps {
            let angle = std::f64::consts::FRAC_PI_2 * k as f64 / steps as f64;
            let q = DQuat::from_rotation_z(angle);
            for (i, x0) in [(0usize, DVec3::ZERO), (1, DVec3::new(2.0 * r - overlap, 0.0, 0.0))] {
                let x = c + q * (x0 - c);
                sim.world.set_position(i, x).unwrap();
                sim.world.set_velocity(i, DVec3::Z.cross(x - c) * omega).unwrap();
                sim.world.set_angular_velocity(i, DVec3::Z * omega).unwrap();
            }
            sim.step().unwrap();
        }
        let fs = sim.stages.particle_contacts().states()[0].force;
        assert!(
            (fs.length() - fs0.length()).abs() < 1e-6 * fs0.length(),
            "{} vs {}",
            fs.length(),
            fs0.length()
        );
        // Turned by 90 degrees: what pointed along +y now points along -x.
        assert!(
            (fs.normalize() - DVec3::new(-fs0.y.signum(), 0.0, 0.0)).length() < 1e-2,
            "direction {fs}"
        );
    }
    use dem::core::glam::DQuat;
    check(LinearLaw, LinearParams::new(1e5, 5e4, 0.5).unwrap());
    let steel = ElasticMaterial::new(200e9, 0.3, 0.5).unwrap();
    check(HertzMindlin::default(), HertzParams::pair(&steel, &steel));
}

/// Energy tracking off: nothing stops the energy growth of an unstable run but the
/// non-finite guard, which names the particle and suggests a step.
#[test]
fn non_finite_guard_without_the_ledger() {
    let config = WorldConfig::<D2> {
        track_energy: false,
        time_step: TimeStep::FixedUnchecked(2.5),
        ..WorldConfig::default()
    };
    let mut sim = dem::scenes::ball_on_spring(config, DVec2::new(0.5, 0.0), 1.0, 1.0).unwrap();
    let err = sim.run(100_000).unwrap_err();
    match err {
        StepError::NonFinite {
            particle, suggested_dt, ..
        } => {
            assert_eq!(particle, 0);
            assert!((suggested_dt - 0.8).abs() < 1e-12);
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    assert!(matches!(sim.step(), Err(StepError::Poisoned { .. })));
}

/// A scene without rotation computes no moments and turns nothing, even with friction.
#[test]
fn rotation_off_does_no_rotational_work() {
    let config = WorldConfig::<D2> {
        rotation: false,
        gravity: DVec2::new(0.0, -9.81),
        time_step: TimeStep::Fixed(1e-4),
        ..WorldConfig::default()
    };
    let mut world = World::new(config).unwrap();
    world
        .add_particle(ParticleDesc::new(DVec2::new(0.0, 0.05), 0.05, 1.0).velocity(DVec2::new(1.0, 0.0)))
        .unwrap();
    let mut stage = ContactStage::new(LinearLaw, PairTable::uniform(LinearParams::new(1e5, 5e4, 0.5).unwrap()));
    stage.add_wall(Wall2::line(DVec2::ZERO, DVec2::Y).unwrap(), 0).unwrap();
    let mut sim = Simulation::new(world, stage);
    sim.run(4000).unwrap();
    assert!(sim.world.stage_forces().moment.is_empty());
    assert_eq!(sim.world.particles().angular_velocity()[0], 0.0);
    assert_eq!(sim.world.particles().rotation()[0], 0.0);
    // Without rolling, friction stops the sliding disc: mu g decelerates it from 1 m/s in ~0.2 s.
    assert!(sim.world.particles().velocity()[0].x.abs() < 1e-3);
}

/// A stage that puts a non-finite force or moment on one particle from a given step on.
struct Poison {
    particle: usize,
    from_step: u64,
    moment: bool,
}

impl ForceStage<D3> for Poison {
    fn accumulate(
        &mut self,
        ctx: &dem::core::StageContext<'_, D3>,
        out: &mut dem::core::ForceBuffers<D3>,
    ) -> Result<(), StepError> {
        if ctx.step >= self.from_step {
            if self.moment {
                out.moment[self.particle] = DVec3::new(0.0, f64::NAN, 0.0);
            } else {
                out.force[self.particle] = DVec3::new(0.0, 0.0, f64::INFINITY);
            }
        }
        Ok(())
    }
}

/// Among thousands of particles (several chunks of the integration pass, on any number of
/// threads), the guard names the particle whose force or moment went non-finite, and what.
#[test]
fn non_finite_guard_names_the_particle_among_many() {
    for (particle, moment, what) in [(4321, false, "force"), (17, true, "moment")] {
        let config = WorldConfig::<D3> {
            time_step: TimeStep::Fixed(1e-3),
            track_energy: false,
            ..WorldConfig::default()
        };
        let mut world = World::new(config).unwrap();
        world
            .add_particles((0..6000).map(|k| ParticleDesc::new(DVec3::new(3.0 * k as f64, 0.0, 0.0), 1.0, 1.0)))
            .unwrap();
        let poison = Poison {
            particle,
            from_step: 3,
            moment,
        };
        let mut sim = Simulation::new(world, poison);
        match sim.run(10).unwrap_err() {
            StepError::NonFinite {
                step,
                particle: p,
                quantity,
                ..
            } => assert_eq!((step, p, quantity), (3, particle, what)),
            other => panic!("expected NonFinite, got {other:?}"),
        }
    }
}
