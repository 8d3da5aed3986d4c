//! Sorting particles into cell order moves every state with its particle: after a sort, each
//! particle (found by its id) has the bits it had, every contact keeps its shear force (turned
//! around where the pair's order reversed), and the run goes on as the unsorted twin's, to
//! rounding. Anchor springs follow too, and a renumbering of the wrong length is refused.

use dem::lab::packing::{random_placement, BoxRegion, UniformRadii};
use dem::prelude::*;

type Sim = Simulation<D3, ContactStage<D3, LinearLaw>>;

/// Spheres placed at random (so in no spatial order) in a box with a floor, thrown about
/// for 600 steps so that contacts slide and carry shear forces; sorted every `sort_every`
/// steps (0: never).
fn scene(sort_every: u64) -> Sim {
    let mut world = World::new(WorldConfig::<D3> {
        gravity: DVec3::new(0.0, 0.0, -9.81),
        sort_every,
        ..WorldConfig::default()
    })
    .unwrap();
    let region = BoxRegion::<D3>::new(DVec3::new(0.0, 0.0, 0.3), DVec3::new(8.0, 8.0, 3.3)).unwrap();
    let placed = random_placement::<D3, _>(&region, UniformRadii::new(0.2, 0.3).unwrap(), 600, 0.0, 5, 1000).unwrap();
    let descs = placed.iter().enumerate().map(|(k, &(x, r))| {
        let swirl = DVec3::new((k % 7) as f64 - 3.0, (k % 5) as f64 - 2.0, -1.0) * 0.5;
        ParticleDesc::with_density(x, r, 2500.0).velocity(swirl)
    });
    world.add_particles(descs).unwrap();
    let law = LinearParams::new(1e6, 4e5, 0.5).unwrap();
    let mut contacts = ContactStage::new(LinearLaw, PairTable::uniform(law));
    contacts
        .add_wall(Wall3::plane(DVec3::ZERO, DVec3::Z).unwrap(), 0)
        .unwrap();
    let mut sim = Simulation::new(world, contacts);
    sim.run(600).unwrap();
    sim
}

/// A contact keyed by the ids of its two particles (first id smaller), with its shear force,
/// force and touching flag as seen from that order.
type ContactById = ((usize, usize), (DVec3, DVec3, bool));

/// The particle contacts by id, sorted.
fn contacts_by_id(sim: &Sim) -> Vec<ContactById> {
    let (p, t) = (sim.world.particles(), sim.stages.particle_contacts());
    let mut out: Vec<_> = (t
        .pairs()
        .iter()
        .zip(t.states())
        .zip(t.forces().expect("forces recorded").iter().zip(t.touching())))
    .map(|((&(i, j), s), (&f, &touching))| {
        let (a, b) = (p.id(i as usize), p.id(j as usize));
        let turn = if a < b { 1.0 } else { -1.0 };
        ((a.min(b), a.max(b)), (s.force * turn, f * turn, touching))
    })
    .collect();
    out.sort_by_key(|c| c.0);
    out
}

#[test]
fn a_sort_moves_every_state_with_its_particle() {
    let mut sorted = scene(0);
    let twin = sorted.clone();
    assert!(
        sorted.sort_particles().unwrap(),
        "random placement is not in cell order"
    );
    assert!(!sorted.sort_particles().unwrap(), "a sorted set sorts to itself");
    sorted.world.check_consistency().unwrap();

    let (p, q) = (sorted.world.particles(), twin.world.particles());
    let n = p.len();
    let moved = (0..n).filter(|&i| p.id(i) != i).count();
    assert!(moved > n / 2, "most particles changed index: {moved} of {n}");
    for i in 0..n {
        let id = p.id(i);
        assert_eq!(p.index_of(id), Some(i));
        assert_eq!(p.position()[i], q.position()[id]);
        assert_eq!(p.velocity()[i], q.velocity()[id]);
        assert_eq!(p.angular_velocity()[i], q.angular_velocity()[id]);
        assert_eq!(p.rotation()[i], q.rotation()[id]);
        assert_eq!((p.radius()[i], p.mass()[i]), (q.radius()[id], q.mass()[id]));
    }

    let (mine, theirs) = (contacts_by_id(&sorted), contacts_by_id(&twin));
    assert_eq!(mine.len(), theirs.len());
    if let Some((a, b)) = mine.iter().zip(&theirs).find(|(a, b)| a != b) {
        panic!("contact {a:?} was {b:?} before the sort");
    }
    let sliding = mine.iter().filter(|c| c.1 .2 && c.1 .0.length() > 0.0).count();
    assert!(sliding > 50, "contacts carry shear forces: {sliding}");
    let walls = |s: &Sim| {
        let p = s.world.particles();
        let mut w: Vec<_> = (s.stages.wall_contacts().contacts())
            .map(|((w, i), st)| ((w, p.id(i as usize)), st.force))
            .collect();
        w.sort_by_key(|c| c.0);
        w
    };
    assert_eq!(walls(&sorted), walls(&twin));
    assert!(!walls(&sorted).is_empty());

    // Ten steps later both runs agree to rounding (only the order of the force sums
    // differs). A lost or unturned shear force would differ by about the force itself.
    let mut twin = twin;
    sorted.run(10).unwrap();
    twin.run(10).unwrap();
    let (p, q) = (sorted.world.particles(), twin.world.particles());
    let vmax = q.velocity().iter().map(|v| v.length()).fold(0.0, f64::max);
    let worst = (0..n)
        .map(|i| (p.velocity()[i] - q.velocity()[p.id(i)]).length())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9 * vmax, "velocities differ by {worst} (largest {vmax})");
    // The sort made the sorted run search its candidates again: compare touching pairs.
    let touching = |s: &Sim| {
        let mut c = contacts_by_id(s);
        c.retain(|c| c.1 .2);
        c
    };
    let (mine, theirs) = (touching(&sorted), touching(&twin));
    assert_eq!(mine.len(), theirs.len());
    let fmax = theirs.iter().map(|c| c.1 .0.length()).fold(0.0, f64::max);
    for (a, b) in mine.iter().zip(&theirs) {
        assert_eq!(a.0, b.0);
        assert!((a.1 .0 - b.1 .0).length() < 1e-9 * fmax, "{a:?} against {b:?}");
    }
}

#[test]
fn sorting_every_few_steps_keeps_the_ids_and_new_particles_get_the_next() {
    let mut sim = scene(25);
    let p = sim.world.particles();
    let n = p.len();
    assert!((0..n).any(|i| p.id(i) != i), "the first step sorted");
    let mut ids: Vec<usize> = (0..n).map(|i| p.id(i)).collect();
    ids.sort_unstable();
    assert_eq!(ids, (0..n).collect::<Vec<_>>());
    sim.world.check_consistency().unwrap();
    let added = sim
        .world
        .add_particle(ParticleDesc::new(DVec3::new(5.0, 5.0, 9.0), 0.25, 1.0))
        .unwrap();
    let p = sim.world.particles();
    assert_eq!((added, p.id(added), p.index_of(n)), (n, n, Some(n)));
    assert_eq!(p.index_of(n + 1), None);
    sim.world.check_consistency().unwrap();
    sim.run(30).unwrap();
}

#[test]
fn springs_follow_a_renumbering_and_a_wrong_map_is_refused() {
    let mut world = World::new(WorldConfig::<D2>::default()).unwrap();
    world
        .add_particles((0..3).map(|k| ParticleDesc::new(DVec2::new(k as f64, 0.0), 0.1, 1.0)))
        .unwrap();
    let mut springs = AnchorSprings::new();
    let spring = AnchorSpring {
        particle: 2,
        anchor: DVec2::new(2.0, 0.5),
        stiffness: 100.0,
    };
    springs.add(spring, world.particles()).unwrap();
    let mut sim = Simulation::new(world, springs);
    let mut twin = sim.clone();
    let before = sim.world.particles().clone();
    let wrong = dem::core::Renumbering::from_order(vec![1, 0]).unwrap();
    assert!(matches!(
        sim.world.renumber(&wrong, &mut sim.stages),
        Err(InputError::InvalidShape { .. })
    ));
    assert_eq!(sim.world.particles(), &before);
    // Reverse the order: the sprung particle (id 2) moves to index 0, and so does its spring.
    let reverse = dem::core::Renumbering::from_order(vec![2, 1, 0]).unwrap();
    sim.world.renumber(&reverse, &mut sim.stages).unwrap();
    assert_eq!(sim.stages.springs()[0].particle, 0);
    sim.run(20).unwrap();
    twin.run(20).unwrap();
    let (p, q) = (sim.world.particles(), twin.world.particles());
    for i in 0..3 {
        assert_eq!(p.position()[i], q.position()[p.id(i)]);
    }
    assert!(q.position()[2].y > 0.0, "the spring pulled its particle up");
}
