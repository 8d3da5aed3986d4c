//! A pair filter written outside the library claims pairs, and the contact stage leaves them
//! alone: a disc passes straight through the disc it is not to touch and strikes the next; a
//! claim released through `filter_mut` makes the contact act from the next step.

use dem::contact::PairFilter;
use dem::core::Particles;
use dem::prelude::*;
use std::collections::BTreeSet;

/// Claims the pairs of particle ids it lists (as another stage would claim the pairs it
/// joins).
#[derive(Clone, Debug, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Claimed {
    pairs: BTreeSet<(usize, usize)>,
}

impl PairFilter<D2> for Claimed {
    fn claims(&self, p: &Particles<D2>, i: usize, j: usize) -> bool {
        let (a, b) = (p.id(i), p.id(j));
        self.pairs.contains(&(a.min(b), a.max(b)))
    }
}

fn stage(claimed: &[(usize, usize)]) -> ContactStage<D2, LinearLaw, Claimed> {
    let law = LinearParams::new(1e4, 5e3, 0.0).unwrap();
    let filter = Claimed {
        pairs: claimed.iter().copied().collect(),
    };
    ContactStage::with_filter(LinearLaw, PairTable::uniform(law), filter)
}

fn world(descs: Vec<ParticleDesc<D2>>) -> World<D2> {
    let mut world = World::new(WorldConfig::<D2> {
        max_initial_overlap: 1.0,
        ..WorldConfig::default()
    })
    .unwrap();
    world.add_particles(descs).unwrap();
    world
}

#[test]
fn a_claimed_pair_is_left_alone_and_the_others_act() {
    // Disc 0 moves right through disc 1 (claimed) and into disc 2 (not claimed).
    let r = 0.1;
    let descs = vec![
        ParticleDesc::new(DVec2::new(0.0, 0.0), r, 1.0).velocity(DVec2::new(1.0, 0.0)),
        ParticleDesc::new(DVec2::new(0.3, 0.0), r, 1.0),
        ParticleDesc::new(DVec2::new(0.9, 0.0), r, 1.0),
    ];
    let mut sim = Simulation::new(world(descs), stage(&[(0, 1)]));
    sim.set_time_step(TimeStep::Fixed(1e-4)).unwrap();
    let mut overlapped_1 = false;
    while sim.world.time() < 1.0 {
        sim.step().unwrap();
        let p = sim.world.particles();
        overlapped_1 |= (p.position()[1] - p.position()[0]).length() < 1.5 * r;
        assert_eq!(p.velocity()[1], DVec2::ZERO, "the claimed disc is never touched");
    }
    assert!(overlapped_1, "disc 0 went through disc 1");
    let v = sim.world.particles().velocity();
    // Equal masses, head on, no damping: disc 2 takes disc 0's velocity.
    assert!((v[2].x - 1.0).abs() < 1e-4 && v[0].x.abs() < 1e-4, "{v:?}");
    let found = sim.stages.brute_force_contacts(sim.world.particles());
    assert!(found.particles.iter().all(|&(i, j)| (i, j) != (0, 1)));
}

#[test]
fn a_released_claim_acts_from_the_next_step() {
    let r = 0.1;
    let descs = vec![
        ParticleDesc::new(DVec2::new(0.0, 0.0), r, 1.0),
        ParticleDesc::new(DVec2::new(0.17, 0.0), r, 1.0),
    ];
    let mut sim = Simulation::new(world(descs), stage(&[(0, 1)]));
    sim.set_time_step(TimeStep::Fixed(1e-3)).unwrap();
    sim.run(5).unwrap();
    assert_eq!(sim.world.particles().velocity()[1], DVec2::ZERO);
    assert_eq!(sim.stages.particle_contacts().pairs().len(), 0);
    sim.stages.filter_mut().pairs.clear();
    // The released pair's spring stores energy that no work supplied: without a new
    // reference the growth guard stops the run.
    let mut unrebased = sim.clone();
    assert!(matches!(unrebased.step(), Err(StepError::EnergyGrowth { .. })));
    sim.world.rebase_energy();
    sim.step().unwrap();
    // k delta dt / m after one step: 1e4 x 0.03 x 1e-3 / 1 (a whole kick: the run began
    // five steps before).
    let v = sim.world.particles().velocity()[1].x;
    assert!((v - 0.3).abs() < 1e-12, "{v}");
}
