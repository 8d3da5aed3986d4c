//! A contact law defined outside the library plugs into the contact stage unchanged: a
//! frictionless Hooke spring whose per-contact state records the contact's age and its peak
//! overlap. Two equal spheres collide head-on; the spring's analytic solution gives the exit
//! velocities (exchanged), the peak overlap v / omega and the duration pi / omega.

use dem::contact::{ContactInput, ContactLaw, ContactOutput, Stiffness};
use dem::prelude::*;

// The law derives none of serde's traits, and compiles and runs with the facade's `serde`
// feature on (a default) all the same: only saving a restart file needs them (derive
// `Serialize` and `Deserialize` on the law, its parameters and its state for that).

/// The user's law.
#[derive(Clone, Copy, Debug)]
struct RecordingSpring;

#[derive(Clone, Copy, Debug)]
struct SpringParams {
    k: f64,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Record {
    steps: u32,
    peak: f64,
}

impl<D: Dim> ContactLaw<D> for RecordingSpring {
    type Params = SpringParams;
    type State = Record;

    fn force(&self, p: &SpringParams, c: &ContactInput<D>, s: &mut Record) -> ContactOutput<D> {
        s.steps += 1;
        s.peak = s.peak.max(c.overlap);
        let f = p.k * c.overlap;
        ContactOutput {
            force: c.normal * f,
            moment: D::Angular::ZERO,
            normal_force: f,
            strain_energy: 0.5 * f * c.overlap,
            friction_dissipated: 0.0,
            viscous_dissipated: 0.0,
        }
    }

    fn stiffness(&self, p: &SpringParams, _: f64, _: f64) -> Stiffness {
        Stiffness {
            normal: p.k,
            shear: 0.0,
            rolling: 0.0,
        }
    }
}

#[test]
fn user_defined_law_runs_a_collision() {
    let (k, m, r, v) = (1.0e4, 2.0, 0.1, 0.5);
    let mut world = World::new(WorldConfig::<D3>::default()).unwrap();
    world
        .add_particles([
            ParticleDesc::new(DVec3::ZERO, r, m).velocity(DVec3::new(v, 0.0, 0.0)),
            ParticleDesc::new(DVec3::new(2.0 * r + 0.01, 0.0, 0.0), r, m),
        ])
        .unwrap();
    let stage = ContactStage::<D3, _>::new(RecordingSpring, PairTable::uniform(SpringParams { k }));
    let mut sim = Simulation::new(world, stage);
    let omega = (k / (0.5 * m)).sqrt();
    let dt = 1e-3 * std::f64::consts::PI / omega;
    sim.set_time_step(TimeStep::Fixed(dt)).unwrap();

    let mut longest = Record::default();
    let mut contact_seen_then_gone = false;
    for _ in 0..5000 {
        sim.step().unwrap();
        let table = sim.stages.particle_contacts();
        if let Some(&s) = table.states().first() {
            if s.steps > longest.steps {
                longest = s;
            } else if longest.steps > 0 && s == Record::default() {
                contact_seen_then_gone = true;
            }
        }
    }
    assert!(contact_seen_then_gone, "the state resets when the pair separates");
    let duration = longest.steps as f64 * dt;
    assert!(
        (duration - std::f64::consts::PI / omega).abs() <= 2.0 * dt,
        "duration {duration}"
    );
    assert!(
        (longest.peak - v / omega).abs() / (v / omega) < 1e-4,
        "peak {}",
        longest.peak
    );
    let vel = sim.world.particles().velocity();
    assert!(vel[0].x.abs() < 1e-4 * v && (vel[1].x - v).abs() < 1e-4 * v, "{vel:?}");
    assert!(sim.world.energy().relative_closure_error() < 1e-6);
}

#[test]
fn a_law_that_cannot_exchange_bodies_keeps_the_particles_unsorted() {
    let mut world = World::new(WorldConfig::<D3> {
        sort_every: 10,
        ..WorldConfig::default()
    })
    .unwrap();
    // Added in an order that sorting would change: the right one first.
    world
        .add_particles([
            ParticleDesc::new(DVec3::new(1.0, 0.0, 0.0), 0.1, 1.0),
            ParticleDesc::new(DVec3::ZERO, 0.1, 1.0),
        ])
        .unwrap();
    let stage = ContactStage::<D3, _>::new(RecordingSpring, PairTable::uniform(SpringParams { k: 1e4 }));
    let mut sim = Simulation::new(world, stage);
    let before = sim.world.particles().clone();
    assert_eq!(sim.sort_particles(), Err(InputError::CannotRenumber));
    assert_eq!(sim.step(), Err(StepError::Input(InputError::CannotRenumber)));
    assert_eq!(sim.world.particles(), &before);
    assert_eq!(sim.world.step_count(), 0);
    // With the linear law (which can) the same world sorts, and the particles swap.
    let law = LinearParams::new(1e4, 4e3, 0.5).unwrap();
    let mut sim = Simulation::new(sim.world, ContactStage::new(LinearLaw, PairTable::uniform(law)));
    sim.step().unwrap();
    let p = sim.world.particles();
    assert_eq!((p.id(0), p.id(1)), (1, 0));
    assert_eq!(p.position()[0], DVec3::ZERO);
}
