//! A rigid block: one body of the world at the outline's centroid (translation and rotation,
//! mass and polar moment of inertia from the outline and the density), and its rounded
//! outline in the body's frame, placed where the body is at each step.
//!
//! A vertex at r in the body's frame is at x + R(theta) r in the world, x the body's
//! position and theta its rotation (2D: an angle, anticlockwise; the body is made at theta
//! = 0). Kept as an outline of vertices, so that a deformable block's gridpoints can later
//! take the vertices' place.

use crate::rounding::Arc;
use crate::{BlockError, Polygon, RoundedPolygon};
use dem_core::{Fixity, ParticleDesc, World, D2};
use glam::DVec2;

/// A rigid block: its body and its outline about the centroid.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Block {
    body: usize,
    outline: RoundedPolygon,
    reach: f64,
    longest_edge: f64,
}

impl Block {
    /// Adds a body for `outline` (world coordinates, convex) of `density` (kg/m^3) to
    /// `world`, free to translate and rotate, its corners rounded at `rounding` (m), and
    /// returns the block. Refused, with the world untouched, for a concave outline, a
    /// density that is not positive or a rounding the edges cannot take.
    pub fn add(world: &mut World<D2>, outline: &Polygon, density: f64, rounding: f64) -> Result<Block, BlockError> {
        let (mut block, body) = Self::prepare(outline, density, rounding)?;
        block.body = world.add_particle(body)?;
        Ok(block)
    }

    /// The block of `outline` and its body's description, checked, the body not yet in a
    /// world (its index 0 until it is).
    pub(crate) fn prepare(
        outline: &Polygon,
        density: f64,
        rounding: f64,
    ) -> Result<(Block, ParticleDesc<D2>), BlockError> {
        let mass = outline.mass_properties(density)?;
        let local = Polygon::new(outline.vertices().iter().map(|&v| v - mass.centroid).collect())?;
        let outline = RoundedPolygon::new(local, rounding)?;
        if let Some(vertex) = (0..outline.polygon().vertices().len()).find(|&k| outline.arc(k).is_none()) {
            return Err(BlockError::NotConvex { vertex });
        }
        let body = ParticleDesc::point(mass.centroid, mass.mass)
            .inertia(mass.inertia)
            .fixity(Fixity::FREE);
        body.validate()?;
        let vertices = outline.polygon().vertices();
        let reach = vertices.iter().map(|v| v.length()).fold(0.0, f64::max);
        let longest_edge = (0..vertices.len())
            .map(|k| {
                let (a, b) = outline.polygon().edge(k);
                (b - a).length()
            })
            .fold(0.0, f64::max);
        let block = Block {
            body: 0,
            outline,
            reach,
            longest_edge,
        };
        Ok((block, body))
    }

    /// Sets the block's body (once the body is in the world).
    pub(crate) fn set_body(&mut self, body: usize) {
        self.body = body;
    }

    /// The block's body in the world.
    pub fn body(&self) -> usize {
        self.body
    }

    /// The rounded outline in the body's frame (centroid at the origin, theta = 0).
    pub fn outline(&self) -> &RoundedPolygon {
        &self.outline
    }

    /// The radius of the circle about the centroid that holds the block (m).
    pub fn reach(&self) -> f64 {
        self.reach
    }

    /// The length of its longest edge (m).
    pub fn longest_edge(&self) -> f64 {
        self.longest_edge
    }

    /// The outline's vertices in the world, the body at `position` turned by `rotation`.
    pub fn vertices_at(&self, position: DVec2, rotation: f64) -> impl Iterator<Item = DVec2> + '_ {
        let turn = DVec2::from_angle(rotation);
        self.outline
            .polygon()
            .vertices()
            .iter()
            .map(move |&v| position + turn.rotate(v))
    }
}

/// A block's outline where its body is now: vertices, edges and arcs in the world.
#[derive(Clone, Debug, Default)]
pub(crate) struct Placed {
    /// Vertices, anticlockwise.
    pub vertices: Vec<DVec2>,
    /// Unit direction of edge k (from vertex k to k + 1).
    pub direction: Vec<DVec2>,
    /// Outward unit normal of edge k.
    pub normal: Vec<DVec2>,
    /// Length of edge k.
    pub length: Vec<f64>,
    /// Corner k's rounding arc.
    pub arcs: Vec<Arc>,
    /// The centroid.
    pub centre: DVec2,
    /// The body's rotation (rad).
    pub rotation: f64,
    /// The rounding length d.
    pub rounding: f64,
}

impl Placed {
    /// Places `block` at `position`, turned by `rotation`, reusing the storage.
    pub fn place(&mut self, block: &Block, position: DVec2, rotation: f64) {
        let turn = DVec2::from_angle(rotation);
        let outline = &block.outline;
        let n = outline.polygon().vertices().len();
        self.vertices.clear();
        self.vertices.extend(block.vertices_at(position, rotation));
        self.direction.clear();
        self.normal.clear();
        self.length.clear();
        for k in 0..n {
            let edge = self.vertices[self.next(k)] - self.vertices[k];
            let length = edge.length();
            let direction = edge / length;
            self.direction.push(direction);
            self.normal.push(DVec2::new(direction.y, -direction.x));
            self.length.push(length);
        }
        self.arcs.clear();
        self.arcs.extend((0..n).map(|k| {
            let arc = outline.arc(k).expect("a block's outline is convex");
            Arc {
                centre: position + turn.rotate(arc.centre),
                radius: arc.radius,
            }
        }));
        self.centre = position;
        self.rotation = rotation;
        self.rounding = outline.rounding();
    }

    /// The number of corners.
    pub fn corners(&self) -> usize {
        self.vertices.len()
    }

    /// The corner after corner k (where edge k ends), without a division.
    #[inline]
    pub fn next(&self, k: usize) -> usize {
        if k + 1 == self.corners() {
            0
        } else {
            k + 1
        }
    }

    /// The corner before corner k (where edge k - 1 starts), without a division.
    #[inline]
    pub fn previous(&self, k: usize) -> usize {
        if k == 0 {
            self.corners() - 1
        } else {
            k - 1
        }
    }

    /// The midpoint of edge k.
    pub fn midpoint(&self, k: usize) -> DVec2 {
        0.5 * (self.vertices[k] + self.vertices[self.next(k)])
    }
}
