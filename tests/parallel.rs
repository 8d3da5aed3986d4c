//! Threads and vector lanes change nothing: a dynamic scene (spheres and discs thrown into a
//! periodic box with a floor, so that contacts form, slide and break) run on one thread and on
//! two, and with the pair kernel's vector lanes and without, gives the same state, bit for
//! bit, at every checkpoint: positions, velocities, spins, orientations, contact states and
//! forces, wall loads and the energy ledger (compared as restart bytes, which hold all of
//! them). The particles are sorted into cell order every 50 steps, so the renumbering is held
//! to the same rule. Two worlds stepped side by side in one pool keep their bits too.
#![cfg(all(feature = "parallel", feature = "serde"))]

#[path = "common/random.rs"]
mod random;

use dem::contact::{ContactInput, ContactOutput, Stiffness};
use dem::lab::packing::{random_placement, BoxRegion, UniformRadii};
use dem::parallel::with_threads;
use dem::prelude::*;

/// `count` particles at random in a periodic box with a floor, with seeded random velocities
/// and spins.
fn scene<D: WallDim>(count: usize, side: f64, way: Way) -> Simulation<D, ContactStage<D, LinearLaw>> {
    let up = D::DIM - 1;
    let mut gravity = D::Vector::ZERO;
    gravity.set(up, -9.81);
    let mut world = World::new(WorldConfig::<D> {
        gravity,
        vector_lanes: way.lanes,
        track_energy: way.ledger,
        keep_threads_awake: way.awake,
        sort_every: 50,
        ..WorldConfig::default()
    })
    .unwrap();
    let mut periodic = Periodic::NONE;
    let mut lo = D::Vector::ZERO;
    let mut hi = D::Vector::ZERO;
    for axis in 0..up {
        periodic = periodic.with_axis(axis, 0.0, side).unwrap();
        hi.set(axis, side);
    }
    lo.set(up, 0.3);
    hi.set(up, 0.5 * side);
    world.set_periodic(periodic).unwrap();
    let region = BoxRegion::<D>::new(lo, hi).unwrap();
    let radii = UniformRadii::new(0.2, 0.3).unwrap();
    let placed = random_placement::<D, _>(&region, radii, count, 0.0, 11, 1000).unwrap();
    let mut next = random::centred_uniform(0x9e3779b97f4a7c15);
    let descs: Vec<_> = placed
        .iter()
        .map(|&(x, r)| {
            let mut v = D::Vector::ZERO;
            for k in 0..D::DIM {
                v.set(k, 4.0 * next());
            }
            let mut w = D::Angular::ZERO;
            for k in 0..D::ANGULAR_DOF {
                w.set(k, 10.0 * next());
            }
            ParticleDesc::with_density(x, r, 2500.0).velocity(v).angular_velocity(w)
        })
        .collect();
    world.add_particles(descs).unwrap();
    let law = LinearParams::new(1e7, 4e6, 0.5)
        .unwrap()
        .with_normal_damping(Dashpot::CriticalRatio(0.2))
        .unwrap();
    // A wide skin gives many candidate pairs, and so many crossing between the kernel's
    // shards.
    let mut contacts = ContactStage::new(LinearLaw, PairTable::uniform(law))
        .with_settings(settings(way.record))
        .unwrap();
    contacts
        .add_wall(D::half_space(D::Vector::ZERO, D::unit(up)).unwrap(), 0)
        .unwrap();
    Simulation::new(world, contacts)
}

/// The scenes' contact settings: a wide skin gives many candidate pairs, and so many crossing
/// between the kernel's shards; `record`: whether the contact forces are kept.
fn settings(record: bool) -> ContactSettings {
    ContactSettings {
        skin_fraction: 1.0,
        record_forces: record,
        ..ContactSettings::default()
    }
}

/// How a run is made: threads, whether vector lanes are used, whether the energy ledger is
/// kept (without it, the integrator's plain path runs), whether the contact forces are, and
/// whether the pool's other threads are kept awake through a step.
#[derive(Copy, Clone)]
struct Way {
    threads: usize,
    lanes: bool,
    ledger: bool,
    record: bool,
    awake: bool,
}

/// Runs `checkpoints` x `every` steps the `way` given; returns the restart bytes at each
/// checkpoint and how many pairs changed from touching to apart or back along the way.
fn run<D: WallDim>(way: Way, count: usize, side: f64, checkpoints: usize, every: u64) -> (Vec<Vec<u8>>, usize) {
    with_threads(way.threads, || {
        let mut sim = scene::<D>(count, side, way);
        let mut states = Vec::new();
        let mut changes = 0;
        let mut before = std::collections::BTreeSet::new();
        for _ in 0..checkpoints {
            for _ in 0..every {
                sim.step().unwrap();
                let id = |i: u32| sim.world.particles().id(i as usize);
                let now: std::collections::BTreeSet<(usize, usize)> = (sim.stages.particle_contacts().contacts())
                    .map(|((i, j), _)| (id(i).min(id(j)), id(i).max(id(j))))
                    .collect();
                changes += now.symmetric_difference(&before).count();
                before = now;
                assert!(
                    sim.stages.particle_contacts().pairs().len() >= 2048,
                    "too few pairs to go parallel"
                );
            }
            states.push(dem::restart::save(&sim).unwrap());
        }
        let p = sim.world.particles();
        assert!((0..p.len()).any(|i| p.id(i) != i), "the particles were renumbered");
        if way.ledger {
            let e = sim.world.energy();
            assert!(e.friction > 0.0, "contacts slid: {e:?}");
        }
        (states, changes)
    })
    .unwrap()
}

/// The kernel cuts the particles into shards of at least 2500 that run in parallel: the scenes
/// have more than 5000 particles, so that at least two shards share the work.
fn same_bits<D: WallDim>(count: usize, side: f64, a: Way, b: Way) {
    assert!(count > 5000);
    let (first, changes) = run::<D>(a, count, side, 3, 100);
    let (second, _) = run::<D>(b, count, side, 3, 100);
    assert!(changes > 500, "contacts formed and broke: {changes}");
    for (k, (x, y)) in first.iter().zip(&second).enumerate() {
        assert!(x == y, "{}D state differs after {} steps", D::DIM, (k + 1) * 100);
    }
}

const ONE: Way = Way {
    threads: 1,
    lanes: true,
    ledger: true,
    record: true,
    awake: true,
};
const TWO: Way = Way { threads: 2, ..ONE };
const TWO_ASLEEP: Way = Way { awake: false, ..TWO };
const PAIR_BY_PAIR: Way = Way { lanes: false, ..ONE };
const NO_LEDGER: Way = Way { ledger: false, ..ONE };

#[test]
fn one_and_two_threads_give_the_same_bits_3d() {
    same_bits::<D3>(6000, 16.0, ONE, TWO);
}

#[test]
fn one_and_two_threads_give_the_same_bits_2d() {
    same_bits::<D2>(6000, 100.0, ONE, TWO);
}

/// Threads left to sleep between a step's regions (`keep_threads_awake: false`) change no bit.
#[test]
fn two_threads_left_asleep_give_the_same_bits_2d() {
    same_bits::<D2>(6000, 100.0, ONE, TWO_ASLEEP);
}

/// Where the CPU has no vector lanes both runs go one by one; say so (and fail where lanes
/// are required, [`dem::core::lanes::REQUIRE_LANES`]).
fn lanes_here() {
    match dem::core::lanes::Isa::detect() {
        Some(isa) => eprintln!("lanes in {}", isa.name()),
        None => {
            dem::core::lanes::require_lanes_if_asked(0);
            eprintln!("both runs evaluate pairs one by one");
        }
    }
}

#[test]
fn vector_lanes_and_one_by_one_give_the_same_bits_3d() {
    lanes_here();
    same_bits::<D3>(6000, 16.0, ONE, PAIR_BY_PAIR);
    same_bits::<D3>(
        6000,
        16.0,
        NO_LEDGER,
        Way {
            lanes: false,
            ..NO_LEDGER
        },
    );
}

#[test]
fn vector_lanes_and_one_by_one_give_the_same_bits_2d() {
    lanes_here();
    same_bits::<D2>(6000, 100.0, ONE, PAIR_BY_PAIR);
    same_bits::<D2>(
        6000,
        100.0,
        NO_LEDGER,
        Way {
            lanes: false,
            ..NO_LEDGER
        },
    );
}

/// Not recording the contact forces changes no other bit, in lanes and pair by pair: two
/// runs, one without the force column, whose force reads fail meanwhile, are set to record
/// after 200 steps (with two renumberings), and one step later their whole states, the
/// forces included, are the same bits.
fn recording_changes_nothing_else<D: WallDim>(count: usize, side: f64, way: Way) {
    let mut runs = [true, false].map(|record| scene::<D>(count, side, Way { record, ..way }));
    for sim in &mut runs {
        sim.run(200).unwrap();
    }
    let unrecorded = &runs[1].stages;
    for err in [
        unrecorded.particle_contacts().forces().err(),
        unrecorded.wall_contacts().forces().err(),
        runs[1].unbalanced_force_ratio().err(),
    ] {
        assert!(matches!(err, Some(InputError::NotRecorded { .. })), "{err:?}");
    }
    assert!(runs[0].unbalanced_force_ratio().is_ok());
    for sim in &mut runs {
        sim.stages.set_settings(settings(true)).unwrap();
    }
    let pending = runs[1].stages.particle_contacts().forces().err();
    assert!(matches!(pending, Some(InputError::NotRecorded { .. })), "{pending:?}");
    let [a, b] = runs.map(|mut sim| {
        sim.step().unwrap();
        dem::restart::save(&sim).unwrap()
    });
    assert!(a == b, "{}D state differs", D::DIM);
}

#[test]
fn not_recording_forces_changes_nothing_else_3d() {
    recording_changes_nothing_else::<D3>(6000, 16.0, ONE);
    recording_changes_nothing_else::<D3>(6000, 16.0, PAIR_BY_PAIR);
}

#[test]
fn not_recording_forces_changes_nothing_else_2d() {
    recording_changes_nothing_else::<D2>(6000, 100.0, ONE);
}

/// Worlds stepped side by side in one pool (a parameter sweep) each give the bits they give
/// alone: steps nested in the pool's jobs, each keeping the other thread awake through its
/// own regions, neither hold each other up nor change a result.
#[test]
fn worlds_stepped_side_by_side_in_one_pool_give_their_own_bits() {
    let steps = |sim: &mut Simulation<_, _>| {
        for _ in 0..60 {
            sim.step().unwrap();
        }
        dem::restart::save(&*sim).unwrap()
    };
    let alone = with_threads(2, || {
        let a = steps(&mut scene::<D3>(6000, 16.0, TWO));
        let b = steps(&mut scene::<D3>(5200, 15.0, TWO));
        (a, b)
    })
    .unwrap();
    let together = with_threads(2, || {
        let (mut a, mut b) = (scene::<D3>(6000, 16.0, TWO), scene::<D3>(5200, 15.0, TWO));
        rayon::join(|| steps(&mut a), || steps(&mut b))
    })
    .unwrap();
    assert!(alone.0 == together.0 && alone.1 == together.1);
    assert!(alone.0 != alone.1, "two different scenes");
}

/// Every particle's contact force is the sum of what its contacts in the table put on it, when
/// the kernel cuts the particles into shards: pairs crossing into a later shard arrive in
/// phase 2, from what phase 1 set aside (candidates apart among them). Checked against a plain
/// sum over the contact table, taken in another order, so to round-off.
fn forces_are_the_sums_of_the_contacts<D: WallDim>(count: usize, side: f64, way: Way) {
    with_threads(way.threads, || {
        let mut sim = scene::<D>(count, side, way);
        let n = sim.world.particles().len();
        // The kernel's shards: one per 2500 particles (at most 16), of equal size.
        let bound = n.div_ceil((n / 2500).clamp(1, 16));
        let crossing = |&(i, j): &(u32, u32)| (i as usize) < bound && j as usize >= bound;
        let touching_crosses = |sim: &Simulation<D, ContactStage<D, LinearLaw>>| {
            let table = sim.stages.particle_contacts();
            (0..table.pairs().len()).any(|k| crossing(&table.pairs()[k]) && table.touching()[k])
        };
        // At least 120 steps, and on until some touching pair crosses the shards' bound.
        for step in 0.. {
            if step >= 120 && touching_crosses(&sim) {
                break;
            }
            assert!(step < 2000, "no touching pair crossed in 2000 steps");
            sim.step().unwrap();
        }
        let table = sim.stages.particle_contacts();
        let touching = |k: usize| table.touching()[k];
        let pairs = table.pairs();
        assert!(
            (0..pairs.len()).any(|k| crossing(&pairs[k]) && !touching(k)),
            "pairs apart cross"
        );
        let mut sum = vec![D::Vector::ZERO; n];
        let mut scale = vec![0.0; n];
        for ((i, j), f) in table.contact_forces().expect("forces recorded") {
            let (i, j) = (i as usize, j as usize);
            sum[i] -= f;
            sum[j] += f;
            scale[i] += f.norm();
            scale[j] += f.norm();
        }
        for ((_, i), f) in sim.stages.wall_contacts().contact_forces().expect("forces recorded") {
            sum[i as usize] += f;
            scale[i as usize] += f.norm();
        }
        let forces = &sim.world.stage_forces().force;
        for p in 0..n {
            let miss = (forces[p] - sum[p]).norm();
            assert!(
                miss <= 1e-12 * scale[p],
                "particle {p}: {:?} against {:?}",
                forces[p],
                sum[p]
            );
        }
    })
    .unwrap();
}

#[test]
fn forces_are_the_sums_of_the_contacts_across_shards_3d() {
    forces_are_the_sums_of_the_contacts::<D3>(6000, 16.0, ONE);
    forces_are_the_sums_of_the_contacts::<D3>(6000, 16.0, PAIR_BY_PAIR);
}

#[test]
fn forces_are_the_sums_of_the_contacts_across_shards_2d() {
    forces_are_the_sums_of_the_contacts::<D2>(6000, 80.0, ONE);
}

/// A linear law that panics at the 3000th pair it evaluates: in one shard's phase 1 only,
/// while the other thread goes on with the rest.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct PanicsOnce;

static EVALUATIONS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

impl ContactLaw<D3> for PanicsOnce {
    type Params = LinearParams;
    type State = <LinearLaw as ContactLaw<D3>>::State;

    fn force(&self, params: &LinearParams, input: &ContactInput<D3>, state: &mut Self::State) -> ContactOutput<D3> {
        if EVALUATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed) == 3000 {
            panic!("the law fails");
        }
        LinearLaw.force(params, input, state)
    }

    fn stiffness(&self, params: &LinearParams, overlap: f64, effective_radius: f64) -> Stiffness {
        ContactLaw::<D3>::stiffness(&LinearLaw, params, overlap, effective_radius)
    }

    fn can_exchange_bodies(&self) -> bool {
        true
    }

    fn exchange_bodies(&self, state: &mut Self::State) {
        ContactLaw::<D3>::exchange_bodies(&LinearLaw, state)
    }
}

/// A panic in one shard on two threads reaches the caller: the thread that goes on to
/// that shard's phase 2 stops waiting for it (else the step would never end; a watchdog
/// turns that into a failure).
#[test]
fn a_panicking_law_on_two_threads_ends_the_step_with_the_panic() {
    let sim = scene::<D3>(6000, 16.0, TWO);
    let law = LinearParams::new(1e7, 4e6, 0.5).unwrap();
    let settings = ContactSettings {
        skin_fraction: 1.0,
        ..ContactSettings::default()
    };
    let stage = ContactStage::new(PanicsOnce, PairTable::uniform(law))
        .with_settings(settings)
        .unwrap();
    let mut sim = Simulation::new(sim.world, stage);
    let (done, outcome) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            with_threads(2, || sim.run(200).map(|_| ())).unwrap()
        }));
        done.send(r.map_err(|e| e.downcast_ref::<&str>().map(|s| s.to_string())))
            .unwrap();
    });
    let r = outcome
        .recv_timeout(std::time::Duration::from_secs(120))
        .expect("the step hung after a panic in one shard");
    assert_eq!(r.err(), Some(Some("the law fails".to_string())));
}
