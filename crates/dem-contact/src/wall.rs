//! Walls: fixed boundaries that touch particles through the same contact laws.
//!
//! In 2D: infinite lines (half-planes, solid behind the normal), finite segments and polylines
//! (open chains or closed polygons). In 3D: infinite planes (half-spaces), triangles and
//! triangle meshes. A polyline or mesh is one wall with one contact per particle (its closest
//! point), so a particle crossing the joint of two edges feels no bump; separate segments or
//! triangles meeting at a joint would each push on it there.
//! Finite shapes use parry's point projections, with glam vectors passed straight through;
//! they are two-sided. Against a wall the effective radius and mass are the particle's (the
//! wall is rigid and immovable).

use dem_core::{finite_vector, positive, Dim, InputError, Vector, D2, D3};
use glam::{DVec2, DVec3};
use parry2d_f64::query::PointQuery as _;
use parry3d_f64::query::PointQuery as _;

/// Dimensions that have walls.
pub trait WallDim: Dim {
    /// The wall shapes of this dimension.
    type Wall: Clone + std::fmt::Debug + Send + Sync + crate::MaybeSerde;
    /// The point of `wall` nearest to `x` and the unit normal there pointing towards `x`
    /// (out of the solid for half-spaces). `None` when `x` lies on the wall's surface exactly
    /// and no normal is defined.
    fn nearest(wall: &Self::Wall, x: Self::Vector) -> Option<(Self::Vector, Self::Vector)>;
    /// The half-space wall (a line in 2D, a plane in 3D) through `point`, with `normal`
    /// pointing into the free side: the one wall shape both dimensions have.
    fn half_space(point: Self::Vector, normal: Self::Vector) -> Result<Self::Wall, InputError>;
    /// A curved jaw: the arc of the circle of radius `radius` about `centre` (2D), or that arc
    /// drawn out along z between `z` (3D; ignored in 2D), spanning `half_angle` (rad, in
    /// (0, pi/2]) either side of the unit direction `facing` from the centre, as `segments`
    /// straight pieces each touching the circle at its middle (a polyline; a mesh of
    /// 2 `segments` triangles). Its concave side
    /// holds a disc or cylinder of radius below `radius` about the same axis: the loading jaw
    /// of the ISRM Brazilian test.
    fn jaw(
        centre: Self::Vector,
        facing: Self::Vector,
        radius: f64,
        half_angle: f64,
        segments: usize,
        z: (f64, f64),
    ) -> Result<Self::Wall, InputError>;
    /// The wall's surface for drawing, in its creation-time coordinates: vertices (3D, z = 0
    /// in 2D) and cells, each a list of vertex indices (line chains in 2D, triangles in 3D).
    /// Infinite walls are cut to a patch of half-width `extent` around their point.
    fn outline(wall: &Self::Wall, extent: f64) -> (Vec<DVec3>, Vec<Vec<u32>>);
}

/// A 2D wall.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Wall2 {
    /// The half-plane behind an infinite line through `point`; `normal` (unit) points into the
    /// free side.
    Line {
        /// A point on the line.
        point: DVec2,
        /// Unit normal towards the particles.
        normal: DVec2,
    },
    /// A finite segment, touchable from both sides.
    Segment(parry2d_f64::shape::Segment),
    /// A chain of segments (parry's, with its bounding-volume tree), touchable from both sides.
    Polyline(Box<parry2d_f64::shape::Polyline>),
}

impl Wall2 {
    /// A line wall; `normal` need not be unit length but must be non-zero.
    pub fn line(point: DVec2, normal: DVec2) -> Result<Self, InputError> {
        finite_vector("wall point", point)?;
        finite_vector("wall normal", normal)?;
        positive("wall normal length", normal.length())?;
        Ok(Wall2::Line {
            point,
            normal: normal.normalize(),
        })
    }
    /// A segment wall from `a` to `b` (distinct points).
    pub fn segment(a: DVec2, b: DVec2) -> Result<Self, InputError> {
        finite_vector("wall point", a)?;
        finite_vector("wall point", b)?;
        positive("wall segment length", (b - a).length())?;
        Ok(Wall2::Segment(parry2d_f64::shape::Segment::new(a, b)))
    }
    /// The open chain of segments through `vertices` (at least two, consecutive ones distinct).
    pub fn polyline(vertices: &[DVec2]) -> Result<Self, InputError> {
        Self::chain(vertices, false)
    }
    /// The closed polygon through `vertices` (at least three, consecutive ones distinct).
    pub fn polygon(vertices: &[DVec2]) -> Result<Self, InputError> {
        Self::chain(vertices, true)
    }
    fn chain(vertices: &[DVec2], closed: bool) -> Result<Self, InputError> {
        let need = if closed { 3 } else { 2 };
        if vertices.len() < need {
            return Err(InputError::InvalidShape {
                what: "wall polyline",
                detail: format!("{} vertices, at least {need} needed", vertices.len()),
            });
        }
        let n = vertices.len() as u32;
        let edges = if closed { n } else { n - 1 };
        for k in 0..edges {
            let (a, b) = (vertices[k as usize], vertices[((k + 1) % n) as usize]);
            finite_vector("wall point", a)?;
            positive("wall segment length", (b - a).length())?;
        }
        let indices = (0..edges).map(|k| [k, (k + 1) % n]).collect();
        Ok(Wall2::Polyline(Box::new(parry2d_f64::shape::Polyline::new(
            vertices.to_vec(),
            Some(indices),
        ))))
    }
}

/// A 3D wall.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Wall3 {
    /// The half-space behind an infinite plane; `normal` (unit) points into the free side.
    Plane {
        /// A point on the plane.
        point: DVec3,
        /// Unit normal towards the particles.
        normal: DVec3,
    },
    /// A triangle, touchable from both sides.
    Triangle(parry3d_f64::shape::Triangle),
    /// A triangle mesh (parry's, with its bounding-volume tree), touchable from both sides.
    Mesh(Box<parry3d_f64::shape::TriMesh>),
}

impl Wall3 {
    /// A plane wall; `normal` must be non-zero.
    pub fn plane(point: DVec3, normal: DVec3) -> Result<Self, InputError> {
        finite_vector("wall point", point)?;
        finite_vector("wall normal", normal)?;
        positive("wall normal length", normal.length())?;
        Ok(Wall3::Plane {
            point,
            normal: normal.normalize(),
        })
    }
    /// A triangle wall (non-degenerate).
    pub fn triangle(a: DVec3, b: DVec3, c: DVec3) -> Result<Self, InputError> {
        for p in [a, b, c] {
            finite_vector("wall point", p)?;
        }
        positive("wall triangle area", (b - a).cross(c - a).length())?;
        Ok(Wall3::Triangle(parry3d_f64::shape::Triangle::new(a, b, c)))
    }
    /// A triangle-mesh wall.
    pub fn mesh(vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Result<Self, InputError> {
        for p in &vertices {
            finite_vector("wall mesh vertex", *p)?;
        }
        let n = vertices.len();
        if let Some(bad) = triangles.iter().flatten().find(|&&k| k as usize >= n) {
            return Err(InputError::InvalidShape {
                what: "wall mesh",
                detail: format!("vertex index {bad} out of range ({n} vertices)"),
            });
        }
        let mesh = parry3d_f64::shape::TriMesh::new(vertices, triangles).map_err(|e| InputError::InvalidShape {
            what: "wall mesh",
            detail: format!("{e:?}"),
        })?;
        Ok(Wall3::Mesh(Box::new(mesh)))
    }
}

/// The `segments + 1` vertices of the arc of radius `radius` about `centre` spanning
/// `half_angle` either side of the unit direction `facing` (normalised here).
fn arc(centre: DVec2, facing: DVec2, radius: f64, half_angle: f64, segments: usize) -> Result<Vec<DVec2>, InputError> {
    positive("jaw radius", radius)?;
    let facing = facing.try_normalize().ok_or(InputError::InvalidShape {
        what: "jaw",
        detail: format!("its facing direction {facing} has no length"),
    })?;
    if !(half_angle > 0.0 && half_angle <= std::f64::consts::FRAC_PI_2) {
        return Err(InputError::OutOfRange {
            what: "jaw half angle (rad)",
            range: "(0, pi/2]",
            value: half_angle,
        });
    }
    if segments == 0 {
        return Err(InputError::InvalidShape {
            what: "jaw",
            detail: "it needs one segment at least".into(),
        });
    }
    let middle = facing.y.atan2(facing.x);
    let step = 2.0 * half_angle / segments as f64;
    // Vertices at radius / cos(step / 2): each piece touches the circle at its middle, so
    // that the chain lies on or outside it and nothing inside the circle overlaps it.
    let reach = radius / (0.5 * step).cos();
    Ok((0..=segments)
        .map(|k| {
            let a = middle - half_angle + step * k as f64;
            centre + DVec2::new(a.cos(), a.sin()) * reach
        })
        .collect())
}

fn towards<V: Vector>(x: V, p: V) -> Option<(V, V)> {
    let d = x - p;
    let len = d.norm();
    (len > 0.0).then(|| (p, d * (1.0 / len)))
}

impl WallDim for D2 {
    type Wall = Wall2;
    fn nearest(wall: &Wall2, x: DVec2) -> Option<(DVec2, DVec2)> {
        match wall {
            Wall2::Line { point, normal } => Some((x - *normal * (x - *point).dot(*normal), *normal)),
            Wall2::Segment(s) => towards(x, s.project_local_point(x, false).point),
            Wall2::Polyline(p) => towards(x, p.project_local_point(x, false).point),
        }
    }
    fn half_space(point: DVec2, normal: DVec2) -> Result<Wall2, InputError> {
        Wall2::line(point, normal)
    }
    fn jaw(
        centre: DVec2,
        facing: DVec2,
        radius: f64,
        half_angle: f64,
        segments: usize,
        _: (f64, f64),
    ) -> Result<Wall2, InputError> {
        Wall2::polyline(&arc(centre, facing, radius, half_angle, segments)?)
    }
    fn outline(wall: &Wall2, extent: f64) -> (Vec<DVec3>, Vec<Vec<u32>>) {
        match wall {
            Wall2::Line { point, normal } => {
                let t = normal.perp() * extent;
                (
                    vec![(*point - t).extend(0.0), (*point + t).extend(0.0)],
                    vec![vec![0, 1]],
                )
            }
            Wall2::Segment(s) => (vec![s.a.extend(0.0), s.b.extend(0.0)], vec![vec![0, 1]]),
            Wall2::Polyline(p) => {
                let v = p.vertices().iter().map(|v| v.extend(0.0)).collect();
                (v, p.indices().iter().map(|e| e.to_vec()).collect())
            }
        }
    }
}

impl WallDim for D3 {
    type Wall = Wall3;
    fn nearest(wall: &Wall3, x: DVec3) -> Option<(DVec3, DVec3)> {
        match wall {
            Wall3::Plane { point, normal } => Some((x - *normal * (x - *point).dot(*normal), *normal)),
            Wall3::Triangle(t) => towards(x, t.project_local_point(x, false).point),
            Wall3::Mesh(m) => towards(x, m.project_local_point(x, false).point),
        }
    }
    fn half_space(point: DVec3, normal: DVec3) -> Result<Wall3, InputError> {
        Wall3::plane(point, normal)
    }
    fn jaw(
        centre: DVec3,
        facing: DVec3,
        radius: f64,
        half_angle: f64,
        segments: usize,
        (z0, z1): (f64, f64),
    ) -> Result<Wall3, InputError> {
        if z0.is_nan() || z1.is_nan() || z1 <= z0 {
            return Err(InputError::InvalidShape {
                what: "jaw",
                detail: format!("its length along z runs from {z0} to {z1}"),
            });
        }
        let ring = arc(centre.truncate(), facing.truncate(), radius, half_angle, segments)?;
        let vertices: Vec<DVec3> = [z0, z1]
            .iter()
            .flat_map(|&z| ring.iter().map(move |p| p.extend(z)))
            .collect();
        let n = ring.len() as u32;
        let triangles = (0..n - 1)
            .flat_map(|k| [[k, k + 1, n + k], [k + 1, n + k + 1, n + k]])
            .collect();
        Wall3::mesh(vertices, triangles)
    }
    fn outline(wall: &Wall3, extent: f64) -> (Vec<DVec3>, Vec<Vec<u32>>) {
        match wall {
            Wall3::Plane { point, normal } => {
                let (u, v) = normal.any_orthonormal_pair();
                let (u, v) = (u * extent, v * extent);
                let corners = vec![*point - u - v, *point + u - v, *point + u + v, *point - u + v];
                (corners, vec![vec![0, 1, 2], vec![0, 2, 3]])
            }
            Wall3::Triangle(t) => (vec![t.a, t.b, t.c], vec![vec![0, 1, 2]]),
            Wall3::Mesh(m) => (m.vertices().to_vec(), m.indices().iter().map(|t| t.to_vec()).collect()),
        }
    }
}

/// Signed distance from `x` to the wall surface along the returned normal, with the nearest
/// point and normal: for half-spaces it is negative behind the wall.
pub fn wall_distance<D: WallDim>(wall: &D::Wall, x: D::Vector) -> Option<(f64, D::Vector, D::Vector)> {
    let (p, n) = D::nearest(wall, x)?;
    Some(((x - p).dot(n), p, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_plane_distance_is_signed() {
        let w = Wall2::line(DVec2::ZERO, DVec2::new(0.0, 2.0)).unwrap();
        let (d, p, n) = wall_distance::<D2>(&w, DVec2::new(3.0, -0.25)).unwrap();
        assert_eq!(d, -0.25);
        assert_eq!(p, DVec2::new(3.0, 0.0));
        assert_eq!(n, DVec2::Y);
    }

    #[test]
    fn segment_end_and_mesh_face() {
        let s = Wall2::segment(DVec2::ZERO, DVec2::X).unwrap();
        let (d, p, _) = wall_distance::<D2>(&s, DVec2::new(2.0, 0.0)).unwrap();
        assert!((d - 1.0).abs() < 1e-14 && (p - DVec2::X).length() < 1e-14);
        let m = Wall3::mesh(
            vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 0.0)],
            vec![[0, 1, 2], [1, 3, 2]],
        )
        .unwrap();
        let (d, p, n) = wall_distance::<D3>(&m, DVec3::new(0.7, 0.7, -0.3)).unwrap();
        assert!((d - 0.3).abs() < 1e-12);
        assert!((p - DVec3::new(0.7, 0.7, 0.0)).length() < 1e-12);
        assert!((n + DVec3::Z).length() < 1e-12);
    }

    #[test]
    fn polygon_nearest_point() {
        let sq = Wall2::polygon(&[DVec2::ZERO, DVec2::X, DVec2::ONE, DVec2::Y]).unwrap();
        let (d, p, n) = wall_distance::<D2>(&sq, DVec2::new(1.5, 0.5)).unwrap();
        assert!((d - 0.5).abs() < 1e-14 && (p - DVec2::new(1.0, 0.5)).length() < 1e-14);
        assert!((n - DVec2::X).length() < 1e-14);
        // Inside the square, the nearest edge is found too (walls are hollow outlines).
        let (d, _, n) = wall_distance::<D2>(&sq, DVec2::new(0.5, 0.9)).unwrap();
        assert!((d - 0.1).abs() < 1e-14 && (n + DVec2::Y).length() < 1e-14);
        assert!(Wall2::polygon(&[DVec2::ZERO, DVec2::X]).is_err());
        assert!(Wall2::polyline(&[DVec2::ZERO, DVec2::ZERO]).is_err());
    }

    #[test]
    fn degenerate_walls_are_refused() {
        assert!(Wall2::segment(DVec2::X, DVec2::X).is_err());
        assert!(Wall3::triangle(DVec3::ZERO, DVec3::X, DVec3::X * 2.0).is_err());
        assert!(Wall3::plane(DVec3::ZERO, DVec3::ZERO).is_err());
    }
}
