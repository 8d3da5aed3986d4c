//! The narrow phase of block contacts: which corners of two rounded blocks touch what, after
//! Cundall (1988) and UDEC (*Theory and Background*, sec. 1.2): a contact is made at each
//! corner that meets an edge or a corner of the other block, and an edge-to-edge contact is
//! the two corner-to-edge sub-contacts at its ends.
//!
//! With corners rounded at the length d (see [`crate::rounding`]), a corner is its arc, of
//! centre p and radius r:
//!
//! - corner to edge: p's foot on the edge's line falls on the edge's straight part (between
//!   the tangent points of the arcs at its ends); the normal is the edge's outward normal n,
//!   the gap g = (p - v_k) . n - r;
//! - corner to corner: the normal is along the line of the arcs' centres, n = (p_a - p_b) /
//!   |p_a - p_b|, within both corners' spans of normals; g = |p_a - p_b| - r_a - r_b.
//!
//! The normal points from the other block towards the corner's block. A sub-contact is
//! listed while g is below the contact tolerance and above minus the rounding length (deeper,
//! the foot would no longer tell which edge the corner came through; the stage stops well
//! before).
//!
//! The length L that a sub-contact's stresses act on (per unit thickness, UDEC's contact
//! length) is the part of the interface it stands for: the half of each of its corner's
//! edges that faces the other block (outward normal against n), projected on the contact's
//! tangent, within what the other block presents there (the edge, or the facing halves of
//! the other corner's edges), and cut half-way to any other sub-contact of the two blocks on
//! the same face. A block resting on its base thus has two sub-contacts of half its width
//! each; one tilted on a corner keeps the half of its base edge, cos(tilt) times, so that L
//! changes smoothly as a corner lifts; one overhanging an edge has the overlap shared
//! between the two corners that bound it. L is at least d.

use crate::block::Placed;
use glam::DVec2;

/// What a corner touches on the other block.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Touching {
    /// Edge k (from vertex k to k + 1).
    Edge(u32),
    /// Corner k.
    Corner(u32),
}

/// One sub-contact's geometry: a corner of the `owner` block against the `other` block.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CornerContact {
    /// The block whose corner it is.
    pub owner: u32,
    /// The corner.
    pub corner: u32,
    /// The other block.
    pub other: u32,
    /// What the corner touches.
    pub touching: Touching,
    /// The contact point, half-way across the gap (m).
    pub point: DVec2,
    /// Unit normal, from the other block towards the owner.
    pub normal: DVec2,
    /// The gap (m): negative where the blocks overlap.
    pub gap: f64,
    /// The length the sub-contact stands for (m).
    pub length: f64,
}

/// The features' bounds are closed to within this much (of the rounding length, or of a
/// unit normal's turn), so that a corner exactly where an edge's straight part meets an arc,
/// as where two blocks cut from one region meet side by side, is found by one test or both
/// and never slips between them by round-off.
const EDGE_SLACK: f64 = 1e-9;

/// Same-face test for the length's cut: normals within 45 degrees.
const SAME_FACE: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// A corner of `owner` against an edge or a corner of `other`: what the narrow phase tests.
#[derive(Copy, Clone, Debug, PartialEq)]
pub(crate) struct Feature {
    /// The block whose corner it is.
    pub owner: u32,
    /// The corner.
    pub corner: u32,
    /// The other block.
    pub other: u32,
    /// The other block's edge or corner.
    pub touching: Touching,
}

/// How loosely a test passes: gaps below `gap`, feet up to `along` beyond an edge's straight
/// part, normals up to `span` (a perp-dot) outside a corner's span.
#[derive(Copy, Clone, Debug)]
struct Bounds {
    gap: f64,
    along: f64,
    span: f64,
}

/// The sub-contact of feature `f` (its owner placed as `a`, the other block as `b`), where
/// it passes the test within `bounds`; gaps down to minus the rounding length.
#[inline(always)]
fn test(f: Feature, a: &Placed, b: &Placed, bounds: Bounds) -> Option<CornerContact> {
    let window = a.rounding.min(b.rounding);
    let arc = a.arcs[f.corner as usize];
    let (point, normal, gap) = match f.touching {
        Touching::Edge(k) => {
            let k = k as usize;
            let n = b.normal[k];
            let offset = arc.centre - b.vertices[k];
            let gap = offset.dot(n) - arc.radius;
            let along = offset.dot(b.direction[k]);
            let inside = along >= b.rounding - bounds.along && along <= b.length[k] - b.rounding + bounds.along;
            if gap >= bounds.gap || gap <= -window || !inside {
                return None;
            }
            (arc.centre - (arc.radius + 0.5 * gap) * n, n, gap)
        }
        Touching::Corner(kb) => {
            let pb = b.arcs[kb as usize];
            let between = arc.centre - pb.centre;
            let distance = between.length();
            let gap = distance - arc.radius - pb.radius;
            if gap >= bounds.gap || gap <= -window || distance == 0.0 {
                return None;
            }
            let n = between / distance;
            if !within_span(b, kb as usize, n, bounds.span) || !within_span(a, f.corner as usize, -n, bounds.span) {
                return None;
            }
            (pb.centre + (pb.radius + 0.5 * gap) * n, n, gap)
        }
    };
    Some(CornerContact {
        owner: f.owner,
        corner: f.corner,
        other: f.other,
        touching: f.touching,
        point,
        normal,
        gap,
        length: 0.0,
    })
}

/// Appends the features of blocks `i` and `j` (placed as `a` and `b`, `i < j`) that may
/// touch once the two have come `reach` (m) nearer: every corner on an edge with a gap below
/// `reach` and a foot within `reach` of the edge's straight part, every corner on a corner
/// (owned by `i`) with a gap below `reach`; ordered by owner and corner.
pub(crate) fn candidates(i: u32, a: &Placed, j: u32, b: &Placed, reach: f64, out: &mut Vec<Feature>) {
    let bounds = Bounds {
        gap: reach,
        along: reach,
        span: f64::INFINITY,
    };
    let start = out.len();
    for ((owner, p), (other, q)) in [((i, a), (j, b)), ((j, b), (i, a))] {
        for corner in 0..p.corners() {
            for k in 0..q.corners() {
                let f = Feature {
                    owner,
                    corner: corner as u32,
                    other,
                    touching: Touching::Edge(k as u32),
                };
                if test(f, p, q, bounds).is_some() {
                    out.push(f);
                }
                let f = Feature {
                    touching: Touching::Corner(k as u32),
                    ..f
                };
                if owner == i && test(f, p, q, bounds).is_some() {
                    out.push(f);
                }
            }
        }
    }
    out[start..].sort_by_key(|f| (f.owner, f.corner));
}

/// Appends the sub-contacts of one pair of blocks `i < j` (placed as `a` and `b`) among its
/// `features` with a gap below `tolerance`, one per corner (the nearer feature where a
/// corner finds two), ordered by owner and corner, with their lengths.
pub(crate) fn contacts(
    features: &[Feature],
    (i, a): (u32, &Placed),
    (j, b): (u32, &Placed),
    tolerance: f64,
    out: &mut Vec<CornerContact>,
) {
    let bounds = Bounds {
        gap: tolerance,
        along: EDGE_SLACK * a.rounding.min(b.rounding),
        span: EDGE_SLACK,
    };
    // The features come by owner and corner ([`candidates`]): one sub-contact per corner,
    // the nearest (the first of equals).
    let start = out.len();
    for &f in features {
        let (p, q) = if f.owner == i { (a, b) } else { (b, a) };
        let Some(c) = test(f, p, q, bounds) else { continue };
        match out[start..].last_mut() {
            Some(last) if (last.owner, last.corner) == (c.owner, c.corner) => {
                if c.gap < last.gap {
                    *last = c;
                }
            }
            _ => out.push(c),
        }
    }
    let kept = out.len();
    // A length reads the others' points and normals, never their lengths.
    for k in start..kept {
        out[k].length = length(&out[start..kept], k - start, (i, a), (j, b));
    }
}

/// Whether `n` lies between the outward normals of the two edges at corner `k` of `p`, to
/// within `slack`.
fn within_span(p: &Placed, k: usize, n: DVec2, slack: f64) -> bool {
    p.normal[p.previous(k)].perp_dot(n) >= -slack && n.perp_dot(p.normal[k]) >= -slack
}

/// The interval, along `t` from `origin`, covered by corner `k` of `p` and the halves of its
/// edges whose outward normal has a positive component along `facing`.
fn corner_reach(p: &Placed, k: usize, facing: DVec2, origin: DVec2, t: DVec2) -> (f64, f64) {
    let at = (p.vertices[k] - origin).dot(t);
    let mut reach = (at, at);
    for edge in [p.previous(k), k] {
        if p.normal[edge].dot(facing) > 0.0 {
            let s = (p.midpoint(edge) - origin).dot(t);
            reach = (reach.0.min(s), reach.1.max(s));
        }
    }
    reach
}

/// The length of sub-contact `k` of `found` (the two blocks' sub-contacts; see the module
/// docs).
fn length(found: &[CornerContact], k: usize, (i, a): (u32, &Placed), (_, b): (u32, &Placed)) -> f64 {
    let c = &found[k];
    let (owner, other) = if c.owner == i { (a, b) } else { (b, a) };
    let t = c.normal.perp();
    let own = corner_reach(owner, c.corner as usize, -c.normal, c.point, t);
    let presented = match c.touching {
        Touching::Edge(e) => {
            let e = e as usize;
            let (s0, s1) = (
                (other.vertices[e] - c.point).dot(t),
                (other.vertices[other.next(e)] - c.point).dot(t),
            );
            (s0.min(s1), s0.max(s1))
        }
        Touching::Corner(q) => corner_reach(other, q as usize, c.normal, c.point, t),
    };
    let (mut lo, mut hi) = (own.0.max(presented.0), own.1.min(presented.1));
    for (q, d) in found.iter().enumerate() {
        // Normals point towards each sub-contact's owner: turn the other's towards c's.
        let normal = if d.owner == c.owner { d.normal } else { -d.normal };
        if q == k || normal.dot(c.normal) < SAME_FACE {
            continue;
        }
        let s = (d.point - c.point).dot(t);
        if s > lo && s < hi {
            if s > 0.0 || (s == 0.0 && q > k) {
                hi = hi.min(0.5 * s);
            } else {
                lo = lo.max(0.5 * s);
            }
        }
    }
    (hi - lo).max(a.rounding.min(b.rounding))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Block, Polygon};
    use dem_core::{World, WorldConfig, D2};

    fn placed(vertices: &[(f64, f64)], rounding: f64, shift: DVec2, rotation: f64) -> Placed {
        let mut world = World::new(WorldConfig::<D2>::default()).unwrap();
        let outline = Polygon::new(vertices.iter().map(|&(x, y)| DVec2::new(x, y)).collect()).unwrap();
        let centroid = outline.mass_properties(1.0).unwrap().centroid;
        let block = Block::add(&mut world, &outline, 1.0, rounding).unwrap();
        let mut p = Placed::default();
        p.place(&block, centroid + shift, rotation);
        p
    }

    fn rect(x0: f64, y0: f64, w: f64, h: f64) -> Vec<(f64, f64)> {
        vec![(x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h)]
    }

    fn contacts(a: &Placed, b: &Placed) -> Vec<CornerContact> {
        let mut features = vec![];
        candidates(0, a, 1, b, 1e-3, &mut features);
        let mut out = vec![];
        super::contacts(&features, (0, a), (1, b), 1e-3, &mut out);
        out
    }

    /// A 1 m block pressed 1 mm into a wide base: its two lower corners on the base's top
    /// edge, normal up, gap -1 mm, each standing for half the width.
    #[test]
    fn a_block_on_a_base_has_two_corner_edge_contacts_of_half_its_width() {
        let base = placed(&rect(-5.0, -1.0, 10.0, 1.0), 0.01, DVec2::ZERO, 0.0);
        let block = placed(&rect(0.0, -1e-3, 1.0, 1.0), 0.01, DVec2::ZERO, 0.0);
        let found = contacts(&base, &block);
        assert_eq!(found.len(), 2, "{found:#?}");
        for (c, corner) in found.iter().zip([0, 1]) {
            assert_eq!(
                (c.owner, c.corner, c.other, c.touching),
                (1, corner, 0, Touching::Edge(2))
            );
            assert!(
                (c.normal - DVec2::Y).length() < 1e-15 && (c.gap + 1e-3).abs() < 1e-12,
                "{c:?}"
            );
            assert!((c.length - 0.5).abs() < 1e-12, "{c:?}");
            assert!((c.point.y + 0.5e-3).abs() < 1e-12, "{c:?}");
        }
    }

    /// Overhanging the base's end by 0.7 m, the block touches with its left corner on the
    /// base's edge and the base's corner on its bottom edge: two sub-contacts sharing the
    /// 0.3 m overlap, 0.15 m each.
    #[test]
    fn an_overhang_shares_the_overlap_between_its_two_ends() {
        let base = placed(&rect(-5.0, -1.0, 5.3, 1.0), 0.01, DVec2::ZERO, 0.0);
        let block = placed(&rect(0.0, -1e-3, 1.0, 1.0), 0.01, DVec2::ZERO, 0.0);
        let found = contacts(&base, &block);
        assert_eq!(found.len(), 2, "{found:#?}");
        assert_eq!((found[0].owner, found[0].touching), (0, Touching::Edge(0)));
        assert_eq!((found[1].owner, found[1].touching), (1, Touching::Edge(2)));
        assert!((found[0].normal + DVec2::Y).length() < 1e-15);
        for c in &found {
            assert!((c.length - 0.15).abs() < 1e-12, "{c:?}");
        }
    }

    /// Tilted by 5 degrees on its left corner the block keeps one sub-contact of cos(5 deg)
    /// times half its width; two squares meeting corner to corner along a diagonal touch by
    /// their arcs, the normal along the line of their centres.
    #[test]
    fn a_tilted_block_and_a_corner_to_corner_contact() {
        let tilt = 5f64.to_radians();
        let base = placed(&rect(-5.0, -1.0, 10.0, 1.0), 0.01, DVec2::ZERO, 0.0);
        // Turned about its centroid, then lowered so that its lowest corner's arc is 0.1 mm in.
        let mut block = placed(&rect(0.0, 0.0, 1.0, 1.0), 0.01, DVec2::ZERO, tilt);
        let lowest = block.arcs[0].centre.y - block.arcs[0].radius;
        block = placed(&rect(0.0, 0.0, 1.0, 1.0), 0.01, DVec2::new(0.0, -lowest - 1e-4), tilt);
        let found = contacts(&base, &block);
        assert_eq!(found.len(), 1, "{found:#?}");
        let c = found[0];
        assert_eq!((c.owner, c.corner, c.touching), (1, 0, Touching::Edge(2)));
        assert!((c.gap + 1e-4).abs() < 1e-12, "{c:?}");
        let expected = 0.5 * tilt.cos() + 0.5 * tilt.sin();
        assert!((c.length - expected).abs() < 1e-12, "{c:?} {expected}");
        let d = 0.01;
        let lower = placed(&rect(0.0, 0.0, 1.0, 1.0), d, DVec2::ZERO, 0.0);
        // The arcs' centres (1 - d, 1 - d) and (1 + s + d, 1 + s + d), sqrt(2) (2 d + s)
        // apart: 0.1 mm less than their radii's sum 2 d.
        let s = (2.0 * d - 1e-4) / 2f64.sqrt() - 2.0 * d;
        let upper = placed(&rect(1.0 + s, 1.0 + s, 1.0, 1.0), d, DVec2::ZERO, 0.0);
        let found = contacts(&lower, &upper);
        assert_eq!(found.len(), 1, "{found:#?}");
        let c = found[0];
        assert_eq!((c.owner, c.corner, c.touching), (0, 2, Touching::Corner(0)));
        let diagonal = -DVec2::ONE.normalize();
        assert!(
            (c.normal - diagonal).length() < 1e-12 && (c.gap + 1e-4).abs() < 1e-12,
            "{c:?}"
        );
    }
}
