#![cfg(feature = "vtk")]
//! VTK output reads back (vtkio's own importer) with the numbers that were written.

use dem::contact::Wall3;
use dem::prelude::*;
use dem::vtk::{write_contacts, write_particles, write_walls};
use vtkio::model::{Attribute, DataSet, IOBuffer};

fn piece(path: &std::path::Path) -> vtkio::model::UnstructuredGridPiece {
    let vtk = vtkio::Vtk::import(path).expect("readable VTK");
    match vtk.data {
        DataSet::UnstructuredGrid { pieces, .. } => match pieces.into_iter().next().expect("one piece") {
            vtkio::model::Piece::Inline(p) => *p,
            other => panic!("{other:?}"),
        },
        other => panic!("{other:?}"),
    }
}

fn array(attrs: &[Attribute], name: &str) -> Vec<f64> {
    for a in attrs {
        if let Attribute::DataArray(d) = a {
            if d.name == name {
                return match &d.data {
                    IOBuffer::F64(v) => v.clone(),
                    IOBuffer::U32(v) => v.iter().map(|&x| x as f64).collect(),
                    other => panic!("{other:?}"),
                };
            }
        }
    }
    panic!("no array {name}");
}

#[test]
fn particles_contacts_and_walls_round_trip() {
    let dir = std::env::temp_dir().join(format!("dem-vtk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut sim = dem::scenes::lattice_pack::<D2>([4, 3, 1], true).unwrap();
    sim.world.set_velocity(5, DVec2::new(0.25, -0.5)).unwrap();
    sim.step().unwrap();
    write_particles(&dir.join("p.vtk"), &sim.world).unwrap();
    write_contacts(&dir.join("c.vtk"), &sim.world, &sim.stages).unwrap();
    write_walls(&dir.join("w.vtk"), &sim.stages, 10.0).unwrap();

    let p = piece(&dir.join("p.vtk"));
    assert_eq!(p.num_points(), 12);
    assert_eq!(array(&p.data.point, "radius"), vec![0.5; 12]);
    let v = array(&p.data.point, "velocity");
    let v5 = sim.world.particles().velocity()[5];
    assert_eq!((v[15], v[16], v[17]), (v5.x, v5.y, 0.0));

    let c = piece(&dir.join("c.vtk"));
    let contacts = sim.stages.particle_contacts().contact_count() + sim.stages.wall_contacts().contact_count();
    assert_eq!(c.cells.types.len(), contacts);
    let fmax = array(&c.data.cell, "normal_force").into_iter().fold(0.0, f64::max);
    assert!(fmax > 100.0, "lateral contacts carry ~200 N: {fmax}");

    let w = piece(&dir.join("w.vtk"));
    assert_eq!(w.cells.types.len(), 1, "the floor (the sides are periodic)");

    // 3D: a plane is written as two triangles.
    let mut stage =
        ContactStage::<D3, _>::new(LinearLaw, PairTable::uniform(LinearParams::new(1e5, 1e5, 0.5).unwrap()));
    stage.add_wall(Wall3::plane(DVec3::ZERO, DVec3::Z).unwrap(), 0).unwrap();
    write_walls(&dir.join("w3.vtk"), &stage, 2.0).unwrap();
    let w3 = piece(&dir.join("w3.vtk"));
    assert_eq!(w3.num_points(), 4);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A bond pulled apart until it breaks in tension: its break reads back from the VTK crack
/// file (one point, mode 0, the recorded energy) and from the CSV (a header and one line).
#[test]
fn the_crack_record_round_trips() {
    use dem::bonded::{BondStage, ParallelBond, ParallelBondParams};
    let dir = std::env::temp_dir().join(format!("dem-vtk-breaks-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let r = 1e-3;
    let mut world = World::new(WorldConfig::<D2> {
        time_step: TimeStep::FixedUnchecked(1e-9),
        ..WorldConfig::default()
    })
    .unwrap();
    let all = Fixity::all::<D2>();
    world
        .add_particles([
            ParticleDesc::<D2>::with_density(DVec2::new(-r, 0.0), r, 2650.0).fixity(all),
            ParticleDesc::<D2>::with_density(DVec2::new(r, 0.0), r, 2650.0)
                .fixity(all)
                .velocity(DVec2::new(1.0, 0.0)),
        ])
        .unwrap();
    let mut bonds = BondStage::new(ParallelBond);
    let p = ParallelBondParams::new(1.0, (1e14, 4e13), (1e8, 6e7)).unwrap();
    bonds.add_bond(world.particles(), 0, 1, p).unwrap();
    let mut sim = Simulation::new(world, bonds);
    while sim.stages.breaks().is_empty() {
        sim.step().unwrap();
    }
    let path = dir.join("breaks.vtk");
    dem::vtk::write_cracks(&path, sim.stages.breaks()).unwrap();
    let piece = piece(&path);
    assert_eq!(array(&piece.data.point, "mode"), [0.0]);
    assert_eq!(array(&piece.data.point, "site"), [0.0]);
    assert_eq!(array(&piece.data.point, "energy"), [sim.stages.breaks()[0].energy]);
    assert_eq!(dem::bonded::cracks_csv(sim.stages.breaks()).lines().count(), 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Blocks read back as polygons at their bodies' places, with their velocities; their
/// sub-contacts as points whose normal forces sum to the bricks' weight on the base.
#[test]
fn blocks_and_their_contacts_round_trip() {
    use dem::vtk::{write_block_contacts, write_blocks};
    let dir = std::env::temp_dir().join(format!("dem-vtk-blocks-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut sim = dem::scenes::brick_wall(4, 2).unwrap();
    sim.solve_ratio(1e-8, 100, 100_000).unwrap();
    write_blocks(&dir.join("b.vtk"), &sim.world, &sim.stages).unwrap();
    write_block_contacts(&dir.join("bc.vtk"), &sim.stages).unwrap();
    let b = piece(&dir.join("b.vtk"));
    let blocks = sim.stages.blocks();
    assert_eq!(b.cells.types.len(), blocks.len());
    assert_eq!(b.num_points(), 4 * blocks.len());
    let v = array(&b.data.cell, "velocity");
    let v1 = sim.world.particles().velocity()[blocks[1].body()];
    assert_eq!((v[3], v[4], v[5]), (v1.x, v1.y, 0.0));
    let c = piece(&dir.join("bc.vtk"));
    let contacts: Vec<_> = sim.stages.contacts().collect();
    assert_eq!(c.num_points(), contacts.len());
    let normal = array(&c.data.point, "normal_force");
    let p = sim.world.particles();
    let weight: f64 = blocks[1..].iter().map(|b| p.mass()[b.body()] * 9.81).sum();
    // On the base's top edge the normal points up into the bricks (those owned by bricks)
    // or down into the base (owned by the base): either way the normal force is compressive.
    let on_base: f64 = contacts
        .iter()
        .zip(&normal)
        .filter(|(k, _)| k.geometry.owner == 0 || k.geometry.other == 0)
        .map(|(_, f)| f)
        .sum();
    assert!((on_base / weight - 1.0).abs() < 1e-6, "{on_base} {weight}");
}
