//! The Hertz-Mindlin law's dashpot set from a coefficient of restitution gives that
//! restitution in a simulated impact, at any speed (the Hertz dashpot's restitution depends on
//! the damping ratio alone), with the dashpot allowed to pull or not; the rigid-wall
//! parameters need no struct literal.

use dem::contact::analytic::hertz_impact;
use dem::prelude::*;

/// A steel sphere (R = 5 mm) thrown at `speed` onto a rigid wall; returns the rebound speed
/// over the approach speed, with the time step a hundredth of the undamped contact time.
fn rebound(e: f64, tension: bool, speed: f64) -> f64 {
    let steel = ElasticMaterial::new(2.1e11, 0.3, 0.0).unwrap();
    let params = HertzParams::rigid_wall(&steel)
        .with_dashpot_tension(tension)
        .with_restitution(e)
        .unwrap();
    let r = 5e-3;
    let desc = ParticleDesc::<D3>::with_density(DVec3::new(0.0, 0.0, r + 1e-5), r, 7800.0)
        .velocity(DVec3::new(0.0, 0.0, -speed));
    let (contact_time, _) = hertz_impact(desc.mass, r, params.effective_young, speed);
    let mut world = World::new(WorldConfig::<D3> {
        time_step: TimeStep::FixedUnchecked(contact_time / 100.0),
        ..WorldConfig::default()
    })
    .unwrap();
    world.add_particle(desc).unwrap();
    let mut stage = ContactStage::new(HertzMindlin::default(), PairTable::uniform(params));
    stage.add_wall(Wall3::plane(DVec3::ZERO, DVec3::Z).unwrap(), 0).unwrap();
    let mut sim = Simulation::new(world, stage);
    let gap_time = 1e-5 / speed;
    sim.run_until(gap_time + 2.0 * contact_time).unwrap();
    let v = sim.world.particles().velocity()[0].z;
    assert!(v > 0.0, "it rebounded: {v}");
    v / speed
}

#[test]
fn hertz_dashpot_from_restitution_gives_it_at_any_speed() {
    for (e, tension) in [(0.5, false), (0.8, false), (0.5, true), (0.9, true)] {
        for speed in [0.1, 5.0] {
            let got = rebound(e, tension, speed);
            assert!(
                // Measured at most 9.9e-4 relative (e = 0.5, no tension, 5 m/s); with the
                // dashpot fed the half-step velocity it was 2.8e-3 at this step.
                (got - e).abs() < 1.5e-3 * e,
                "e = {e}, tension {tension}, {speed} m/s: {got}"
            );
        }
    }
}

#[test]
fn unreachable_restitutions_are_refused() {
    let steel = ElasticMaterial::new(2.1e11, 0.3, 0.0).unwrap();
    let p = HertzParams::rigid_wall(&steel);
    assert!((p.effective_young - 2.1e11 / 0.91).abs() < 1.0);
    assert!((p.effective_shear - 2.1e11 / (2.0 * 1.7 * 1.3)).abs() < 1.0);
    for bad in [0.0, -0.5, 1.5, f64::NAN, 1e-6] {
        assert!(p.with_restitution(bad).is_err(), "{bad}");
    }
    assert_eq!(p.with_restitution(1.0).unwrap().damping_ratio, 0.0);
}
