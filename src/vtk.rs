//! VTK files that ParaView opens (legacy binary `.vtk`, written by vtkio): particles as points
//! with their radius, mass, velocity, angular velocity, force and id; the contact-force network
//! as lines with the force on each (bonds too); walls as lines (2D) or triangles (3D), in
//! their current pose; bond breaks as points; rigid blocks as polygons and their sub-contacts
//! as points. 2D data are written in the z = 0 plane.

use dem_contact::{ContactLaw, ContactStage, PairFilter, WallDim};
use dem_core::glam::DVec3;
use dem_core::{Dim, ForceStage, Vector, World};
use std::path::Path;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, UnstructuredGridPiece, Version, VertexNumbers,
};
use vtkio::Vtk;

/// Errors from writing a VTK file.
#[derive(Debug, thiserror::Error)]
#[error("could not write {path}: {detail}")]
pub struct VtkError {
    /// The file.
    pub path: String,
    /// What went wrong.
    pub detail: String,
}

fn flat(points: &[DVec3]) -> Vec<f64> {
    points.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

fn write(
    path: &Path,
    title: &str,
    points: &[DVec3],
    cells: Vec<Vec<u32>>,
    types: Vec<CellType>,
    data: Attributes,
) -> Result<(), VtkError> {
    let num_cells = cells.len() as u32;
    let vertices = cells
        .into_iter()
        .flat_map(|c| std::iter::once(c.len() as u32).chain(c))
        .collect();
    let vtk = Vtk {
        version: Version::new_legacy(4, 2),
        title: title.to_string(),
        byte_order: ByteOrder::BigEndian,
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: flat(points).into(),
            cells: Cells {
                cell_verts: VertexNumbers::Legacy { num_cells, vertices },
                types,
            },
            data,
        }),
    };
    vtk.export_be(path).map_err(|e| VtkError::at(path, format!("{e:?}")))
}

impl VtkError {
    /// The error for file `path`.
    fn at(path: &Path, detail: String) -> Self {
        VtkError {
            path: path.display().to_string(),
            detail,
        }
    }
}

fn vectors<V: Vector>(name: &str, v: impl Iterator<Item = V>, to3: impl Fn(V) -> DVec3) -> Attribute {
    let data: Vec<f64> = v.flat_map(|x| to3(x).to_array()).collect();
    Attribute::vectors(name).with_data(data)
}

fn angular_3d<D: Dim>(w: D::Angular) -> DVec3 {
    match D::ANGULAR_DOF {
        1 => DVec3::new(0.0, 0.0, w.get(0)),
        _ => DVec3::new(w.get(0), w.get(1), w.get(2)),
    }
}

/// The particles of `world`: one point each, with `id`, `radius`, `mass`, `velocity`,
/// `angular_velocity` and `force` (the stages' force at the last evaluation).
pub fn write_particles<D: Dim>(path: &Path, world: &World<D>) -> Result<(), VtkError> {
    let p = world.particles();
    let points: Vec<DVec3> = p.position().iter().map(|&x| D::to_3d(x)).collect();
    let n = points.len();
    let forces = world.stage_forces();
    let force = (0..n).map(|i| forces.force.get(i).copied().unwrap_or(D::Vector::ZERO));
    let data = Attributes {
        point: vec![
            Attribute::scalars("id", 1).with_data((0..n as u32).collect::<Vec<u32>>()),
            Attribute::scalars("radius", 1).with_data(p.radius().to_vec()),
            Attribute::scalars("mass", 1).with_data(p.mass().to_vec()),
            vectors("velocity", p.velocity().iter().copied(), D::to_3d),
            vectors(
                "angular_velocity",
                p.angular_velocity().iter().copied(),
                angular_3d::<D>,
            ),
            vectors("force", force, D::to_3d),
        ],
        cell: Vec::new(),
    };
    let cells = (0..n as u32).map(|i| vec![i]).collect();
    write(path, "dem particles", &points, cells, vec![CellType::Vertex; n], data)
}

/// The force network of every interaction the stages list ([`ForceStage::interactions`]:
/// contacts, bonds, ...): a line between the centres of two particles, and from a particle's
/// centre to the point of an interaction with a body that is not a particle (a wall), with
/// `force` (the vector on the second body) and `normal_force` (its magnitude) on each line. A
/// pair across a periodic boundary is drawn from the first centre to the image of the second.
pub fn write_contacts<D: WallDim, S: ForceStage<D>>(path: &Path, world: &World<D>, stages: &S) -> Result<(), VtkError> {
    let p = world.particles();
    let x = p.position();
    let mut points: Vec<DVec3> = x.iter().map(|&v| D::to_3d(v)).collect();
    let mut cells = Vec::new();
    let mut force = Vec::new();
    stages
        .interactions(p, &mut |c| {
            let j = c.second as u32;
            match c.first {
                Some(a) => {
                    let d = p.separation(a, c.second);
                    if d == x[c.second] - x[a] {
                        cells.push(vec![a as u32, j]);
                    } else {
                        points.push(D::to_3d(x[a] + d));
                        cells.push(vec![a as u32, points.len() as u32 - 1]);
                    }
                }
                None => {
                    points.push(D::to_3d(c.point));
                    cells.push(vec![j, points.len() as u32 - 1]);
                }
            }
            force.push(c.force);
        })
        .map_err(|e| VtkError::at(path, e.to_string()))?;
    let data = Attributes {
        point: Vec::new(),
        cell: vec![
            vectors("force", force.iter().copied(), D::to_3d),
            Attribute::scalars("normal_force", 1).with_data(force.iter().map(|f| f.norm()).collect::<Vec<f64>>()),
        ],
    };
    let types = vec![CellType::Line; cells.len()];
    write(path, "dem contact forces", &points, cells, types, data)
}

/// A crack record ([`dem_bonded::Crack`]: a bond stage's, a joint stage's, or both
/// [`dem_bonded::merged`]): one point per crack at its point, with `site` (0 bond, 1 joint),
/// `mode` (0 tension, 1 shear), `time`, `step`, `energy`, `radius` and the interaction's
/// `normal`. The intact bonds go with the contacts ([`write_contacts`] lists every
/// stage's interactions).
pub fn write_cracks<D: Dim>(path: &Path, breaks: &[dem_bonded::Crack<D>]) -> Result<(), VtkError> {
    let points: Vec<DVec3> = breaks.iter().map(|b| D::to_3d(b.point)).collect();
    let n = points.len();
    let mode = |b: &dem_bonded::Crack<D>| match b.mode {
        dem_bonded::BreakMode::Tension => 0u32,
        dem_bonded::BreakMode::Shear => 1,
    };
    let site = |b: &dem_bonded::Crack<D>| match b.site {
        dem_bonded::CrackSite::Bond => 0u32,
        dem_bonded::CrackSite::Joint => 1,
    };
    let data = Attributes {
        point: vec![
            Attribute::scalars("site", 1).with_data(breaks.iter().map(site).collect::<Vec<u32>>()),
            Attribute::scalars("mode", 1).with_data(breaks.iter().map(mode).collect::<Vec<u32>>()),
            Attribute::scalars("time", 1).with_data(breaks.iter().map(|b| b.time).collect::<Vec<f64>>()),
            Attribute::scalars("step", 1).with_data(breaks.iter().map(|b| b.step as f64).collect::<Vec<f64>>()),
            Attribute::scalars("energy", 1).with_data(breaks.iter().map(|b| b.energy).collect::<Vec<f64>>()),
            Attribute::scalars("radius", 1).with_data(breaks.iter().map(|b| b.radius).collect::<Vec<f64>>()),
            vectors("normal", breaks.iter().map(|b| b.normal), D::to_3d),
        ],
        cell: Vec::new(),
    };
    let cells = (0..n as u32).map(|i| vec![i]).collect();
    write(path, "dem cracks", &points, cells, vec![CellType::Vertex; n], data)
}

/// The walls in their current pose, infinite ones cut to a patch of half-width `extent`, with
/// `wall` (the index) on each cell.
pub fn write_walls<D: WallDim, L: ContactLaw<D>, F: PairFilter<D>>(
    path: &Path,
    stage: &ContactStage<D, L, F>,
    extent: f64,
) -> Result<(), VtkError> {
    let mut points = Vec::new();
    let mut cells = Vec::new();
    let mut types = Vec::new();
    let mut index = Vec::new();
    for (w, wall) in stage.walls().iter().enumerate() {
        let (v, c) = D::outline(wall.shape(), extent);
        let base = points.len() as u32;
        points.extend(v.into_iter().map(|p| D::to_3d(wall.to_world(D::from_3d(p)))));
        for cell in c {
            types.push(if cell.len() == 3 && D::DIM == 3 {
                CellType::Triangle
            } else {
                CellType::PolyLine
            });
            cells.push(cell.into_iter().map(|k| k + base).collect());
            index.push(w as u32);
        }
    }
    let data = Attributes {
        point: Vec::new(),
        cell: vec![Attribute::scalars("wall", 1).with_data(index)],
    };
    write(path, "dem walls", &points, cells, types, data)
}

/// The rigid blocks of `stage` (dem-blocky) where their bodies are in `world`: one polygon
/// each, with cell data `body` (the body's id), `velocity`, `angular_velocity` and
/// `rotation` (rad).
pub fn write_blocks<L: dem_blocky::BlockJointLaw>(
    path: &Path,
    world: &World<dem_core::D2>,
    stage: &dem_blocky::BlockStage<L>,
) -> Result<(), VtkError> {
    let p = world.particles();
    let mut points = Vec::new();
    let mut cells = Vec::new();
    for block in stage.blocks() {
        let b = block.body();
        let first = points.len() as u32;
        points.extend(
            block
                .vertices_at(p.position()[b], p.rotation()[b])
                .map(|v| v.extend(0.0)),
        );
        cells.push((first..points.len() as u32).collect());
    }
    let bodies: Vec<usize> = stage.blocks().iter().map(|b| b.body()).collect();
    let data = Attributes {
        point: Vec::new(),
        cell: vec![
            Attribute::scalars("body", 1).with_data(bodies.iter().map(|&b| p.id(b) as u32).collect::<Vec<u32>>()),
            vectors("velocity", bodies.iter().map(|&b| p.velocity()[b]), |v| v.extend(0.0)),
            Attribute::scalars("angular_velocity", 1)
                .with_data(bodies.iter().map(|&b| p.angular_velocity()[b]).collect::<Vec<f64>>()),
            Attribute::scalars("rotation", 1).with_data(bodies.iter().map(|&b| p.rotation()[b]).collect::<Vec<f64>>()),
        ],
    };
    let types = vec![CellType::Polygon; cells.len()];
    write(path, "dem blocks", &points, cells, types, data)
}

/// The sub-contacts of `stage` (dem-blocky) at its last evaluation: one point each at the
/// contact point, with `normal` (towards the corner's block), `normal_force` and
/// `shear_force` (the force on the corner's block along the normal and along the normal
/// turned +90 degrees, N/m), `length` (m), `gap` (m), `closed` (1 once the joint has a
/// state) and `slipping` (1 where it slid at the last evaluation).
pub fn write_block_contacts<L: dem_blocky::BlockJointLaw>(
    path: &Path,
    stage: &dem_blocky::BlockStage<L>,
) -> Result<(), VtkError> {
    let contacts: Vec<_> = stage.contacts().collect();
    let points: Vec<DVec3> = contacts.iter().map(|c| c.geometry.point.extend(0.0)).collect();
    let n = points.len();
    let scalar = |name: &str, f: &dyn Fn(&dem_blocky::SubContact<L::State>) -> f64| {
        Attribute::scalars(name, 1).with_data(contacts.iter().map(|c| f(c)).collect::<Vec<f64>>())
    };
    let data = Attributes {
        point: vec![
            vectors("normal", contacts.iter().map(|c| c.geometry.normal), |v| v.extend(0.0)),
            scalar("normal_force", &|c| c.force.dot(c.geometry.normal)),
            scalar("shear_force", &|c| c.force.dot(c.geometry.normal.perp())),
            scalar("length", &|c| c.geometry.length),
            scalar("gap", &|c| c.geometry.gap),
            scalar("closed", &|c| f64::from(u8::from(c.state.is_some()))),
            scalar("slipping", &|c| f64::from(u8::from(c.slipping))),
        ],
        cell: Vec::new(),
    };
    let cells = (0..n as u32).map(|i| vec![i]).collect();
    write(
        path,
        "dem block contacts",
        &points,
        cells,
        vec![CellType::Vertex; n],
        data,
    )
}
