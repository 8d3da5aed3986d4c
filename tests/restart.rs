#![cfg(feature = "serde")]
//! Restart files: running 2N steps equals running N, saving, loading and running N, bit for
//! bit; files of another version, truncated, altered or random bytes are refused, never
//! half-loaded, and the loader never panics.

use dem::contact::{Servo, Wall2};
use dem::prelude::*;
use dem::restart::{load, load_simulation, save, RestartError, FORMAT_VERSION};
use proptest::prelude::*;

type Scene = Simulation<D2, ContactStage<D2, LinearLaw>>;

/// Discs poured into a box with a servo lid: contacts with shear history, rotation, a moving
/// wall under servo control, local damping and the energy ledger all carry state.
fn scene() -> Scene {
    let config = WorldConfig::<D2> {
        gravity: DVec2::new(0.0, -9.81),
        local_damping: 0.1,
        ..WorldConfig::default()
    };
    let mut world = World::new(config).unwrap();
    world
        .add_particles((0..60).map(|k| {
            let x = DVec2::new(
                0.06 + 0.1 * (k % 9) as f64 + 0.01 * (k / 9 % 2) as f64,
                0.06 + 0.1 * (k / 9) as f64,
            );
            ParticleDesc::new(x, 0.04 + 0.002 * (k % 5) as f64, 1.0)
                .velocity(DVec2::new(0.1 * ((k % 3) as f64 - 1.0), 0.0))
        }))
        .unwrap();
    let params = LinearParams::new(1e5, 5e4, 0.5)
        .unwrap()
        .with_normal_damping(Dashpot::CriticalRatio(0.05))
        .unwrap();
    let mut stage = ContactStage::new(LinearLaw, PairTable::uniform(params));
    stage.add_wall(Wall2::line(DVec2::ZERO, DVec2::Y).unwrap(), 0).unwrap();
    stage.add_wall(Wall2::line(DVec2::ZERO, DVec2::X).unwrap(), 0).unwrap();
    stage
        .add_wall(Wall2::line(DVec2::new(0.95, 0.0), -DVec2::X).unwrap(), 0)
        .unwrap();
    let lid = stage
        .add_wall(Wall2::line(DVec2::new(0.0, 0.8), -DVec2::Y).unwrap(), 0)
        .unwrap();
    stage
        .set_wall_servo(
            lid,
            Some(Servo {
                direction: -DVec2::Y,
                area: 0.95,
                target_stress: 50.0,
                gain_fraction: 0.5,
                max_speed: 0.5,
            }),
        )
        .unwrap();
    Simulation::new(world, stage)
}

fn same(a: &Scene, b: &Scene) {
    assert_eq!(a.world.particles(), b.world.particles());
    assert_eq!(a.world.energy(), b.world.energy());
    assert_eq!(a.world.time().to_bits(), b.world.time().to_bits());
    assert_eq!(a.world.dt().to_bits(), b.world.dt().to_bits());
    assert_eq!(a.stages.particle_contacts(), b.stages.particle_contacts());
    assert_eq!(a.stages.wall_contacts(), b.stages.wall_contacts());
    for (wa, wb) in a.stages.walls().iter().zip(b.stages.walls()) {
        assert_eq!(wa.displacement(), wb.displacement());
        assert_eq!(wa.velocity(), wb.velocity());
        assert_eq!(wa.force(), wb.force());
    }
}

#[test]
fn save_load_continue_is_bit_identical() {
    for integrator in [
        Integrator::Leapfrog,
        Integrator::VelocityVerlet,
        Integrator::PositionVerlet,
    ] {
        let mut straight = scene();
        straight.world.set_integrator(integrator);
        let mut split = straight.clone();
        straight.run(1200).unwrap();
        split.run(600).unwrap();
        let bytes = save(&split).unwrap();
        let mut restored: Scene = load_simulation(&bytes).unwrap();
        restored.run(600).unwrap();
        same(&straight, &restored);
        assert!(
            straight.stages.particle_contacts().contact_count() > 30,
            "{integrator:?}: contacts formed"
        );
        assert!(straight.stages.walls()[3].displacement().y < 0.0, "the servo lid moved");
    }
}

#[test]
fn bad_files_are_refused() {
    let mut sim = scene();
    sim.run(50).unwrap();
    let bytes = save(&sim).unwrap();
    assert!(bytes.len() > 1000);
    // Every truncation.
    for k in 0..bytes.len() {
        assert!(
            load_simulation::<D2, ContactStage<D2, LinearLaw>>(&bytes[..k]).is_err(),
            "truncated at {k}"
        );
    }
    // Any single altered byte.
    for k in (0..bytes.len()).step_by(7) {
        let mut b = bytes.clone();
        b[k] ^= 0x5a;
        assert!(
            load_simulation::<D2, ContactStage<D2, LinearLaw>>(&b).is_err(),
            "altered byte {k}"
        );
    }
    // Another version.
    let mut b = bytes.clone();
    b[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    assert!(matches!(
        load::<Scene>(&b),
        Err(RestartError::Version { found, .. }) if found == FORMAT_VERSION + 1
    ));
    // Another type: a 2D file read as 3D, named by the declared format names.
    match load::<Simulation<D3, ContactStage<D3, LinearLaw>>>(&bytes) {
        Err(RestartError::WrongType { found, expected }) => assert_eq!(
            (found.as_str(), expected.as_str()),
            (
                "simulation<2d, contact<2d, linear>>",
                "simulation<3d, contact<3d, linear>>"
            )
        ),
        other => panic!("a 2D file read as 3D: {other:?}"),
    }
    // A well-formed file whose state is inconsistent: re-encoded with a pair out of range.
    let inconsistent = {
        let mut s = sim.clone();
        s.world = World::new(WorldConfig::default()).unwrap();
        save(&s).unwrap()
    };
    assert!(matches!(
        load_simulation::<D2, ContactStage<D2, LinearLaw>>(&inconsistent),
        Err(RestartError::Invalid(_))
    ));
}

/// A file written by the previous format (version 2, which named the saved type by the
/// compiler's `type_name`; `tests/data/restart_v2.bin`, two discs and a wall after ten steps)
/// is refused with an error that names both versions.
#[test]
fn a_file_of_the_previous_format_is_refused_clearly() {
    let bytes = include_bytes!("data/restart_v2.bin");
    assert_eq!(&bytes[..8], b"DEMRST\0\0");
    let err = load_simulation::<D2, ContactStage<D2, LinearLaw>>(bytes).unwrap_err();
    assert!(
        matches!(err, RestartError::Version { found: 2, expected } if expected == FORMAT_VERSION),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        format!(
            "restart file of format version 2; this build reads version {FORMAT_VERSION} only: load \
             it with the release that wrote it"
        )
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// Random bytes, with or without a valid header in front, never panic the loader.
    #[test]
    fn random_bytes_never_panic(body in prop::collection::vec(any::<u8>(), 0..4096), header in any::<bool>()) {
        let mut bytes = Vec::new();
        if header {
            bytes.extend_from_slice(b"DEMRST\0\0");
            bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
            bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
            bytes.extend_from_slice(&crc32fast::hash(&body).to_le_bytes());
        }
        bytes.extend_from_slice(&body);
        let _ = load_simulation::<D2, ContactStage<D2, LinearLaw>>(&bytes);
    }
}
