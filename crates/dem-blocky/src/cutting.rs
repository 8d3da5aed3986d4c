//! Block generation: a convex region cut into convex blocks by joints (dem-joints' `Joint`:
//! lines, segments of a trace length, a joint set's planes or a fracture network's, the one
//! description of fractures the crates share).
//!
//! A joint cuts a block where it crosses it from side to side: the block's outline is split
//! along the joint's line into its two sides. A joint that ends inside a block (a dead end)
//! cannot split it into two, as UDEC cannot either; it may cross the block later, once other
//! joints have cut the block smaller, so every joint is tried again against every block
//! until a whole pass cuts nothing. What is left of a joint inside a block is then a crack,
//! kept (listed with its block: a rigid block ignores it, a deformable block will split its
//! zones along it) or dropped, as the caller chooses.
//!
//! Two points closer than 1e-9 of the region's size are one, so a joint through a corner
//! splits there without a sliver; the blocks' edges are left as the joints make them (an edge
//! below twice a rounding length is refused when the block is made, naming it).

use crate::{BlockError, Polygon};
use dem_core::D2;
use dem_joints::Joint;
use glam::DVec2;

/// What to do with the parts of joints that end inside blocks.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum DeadEnds {
    /// Forget them.
    Drop,
    /// List them as cracks of their blocks.
    Keep,
}

/// A dead-end joint's part inside a block.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Crack {
    /// The block it lies in (index in [`Cut::blocks`]).
    pub block: usize,
    /// Its two ends (m).
    pub ends: (DVec2, DVec2),
}

/// A region cut into blocks.
#[derive(Clone, Debug, PartialEq)]
pub struct Cut {
    /// The blocks' outlines, convex, anticlockwise.
    pub blocks: Vec<Polygon>,
    /// The dead ends kept ([`DeadEnds::Keep`]), empty otherwise.
    pub cracks: Vec<Crack>,
}

/// Cuts the convex `region` by `joints` (see the module docs). Refused for a region that is
/// not convex.
pub fn cut(region: &Polygon, joints: &[Joint<D2>], dead_ends: DeadEnds) -> Result<Cut, BlockError> {
    if let Some(vertex) = reflex_or_straight(region) {
        return Err(BlockError::NotConvex { vertex });
    }
    let size = extent(region.vertices());
    let eps = 1e-9 * size;
    let mut blocks: Vec<Vec<DVec2>> = vec![region.vertices().to_vec()];
    loop {
        let mut split_any = false;
        for joint in joints {
            let mut k = 0;
            while k < blocks.len() {
                if let Chord::Through = chord(&blocks[k], joint, eps) {
                    let (left, right) = split(&blocks[k], joint, eps);
                    blocks[k] = left;
                    blocks.push(right);
                    split_any = true;
                }
                k += 1;
            }
        }
        if !split_any {
            break;
        }
    }
    let mut cracks = vec![];
    if dead_ends == DeadEnds::Keep {
        for (b, outline) in blocks.iter().enumerate() {
            for joint in joints {
                if let Chord::Partial(ends) = chord(outline, joint, eps) {
                    cracks.push(Crack { block: b, ends });
                }
            }
        }
    }
    let blocks = blocks.into_iter().map(Polygon::new).collect::<Result<Vec<_>, _>>()?;
    Ok(Cut { blocks, cracks })
}

/// The first corner of `p` that does not turn left.
fn reflex_or_straight(p: &Polygon) -> Option<usize> {
    let v = p.vertices();
    let n = v.len();
    (0..n).find(|&k| (v[k] - v[(k + n - 1) % n]).perp_dot(v[(k + 1) % n] - v[k]) <= 0.0)
}

/// The largest extent of `v` along x or y.
fn extent(v: &[DVec2]) -> f64 {
    let (lo, hi) = v.iter().fold((v[0], v[0]), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    (hi - lo).max_element()
}

/// How a joint meets a convex outline.
enum Chord {
    /// It misses it (or only touches it).
    Misses,
    /// It crosses it from side to side.
    Through,
    /// It ends inside: its part inside.
    Partial((DVec2, DVec2)),
}

/// The joint's line's chord through the convex outline `v`, against the joint's own extent.
fn chord(v: &[DVec2], joint: &Joint<D2>, eps: f64) -> Chord {
    let (c, n) = (joint.centre(), joint.normal());
    let u = n.perp();
    let side = |p: DVec2| (p - c).dot(n);
    if v.iter().all(|&p| side(p) >= -eps) || v.iter().all(|&p| side(p) <= eps) {
        return Chord::Misses;
    }
    // The chord's ends along u: where the edges cross the line (or touch it at a vertex).
    let m = v.len();
    let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..m {
        let (a, b) = (v[k], v[(k + 1) % m]);
        let (sa, sb) = (side(a), side(b));
        let point = if sa.abs() <= eps {
            Some(a)
        } else if (sa > eps && sb < -eps) || (sa < -eps && sb > eps) {
            Some(a + (b - a) * (sa / (sa - sb)))
        } else {
            None
        };
        if let Some(p) = point {
            let t = (p - c).dot(u);
            t0 = t0.min(t);
            t1 = t1.max(t);
        }
    }
    let r = joint.radius();
    if t0 >= -r - eps && t1 <= r + eps {
        Chord::Through
    } else if t1 <= -r + eps || t0 >= r - eps {
        Chord::Misses
    } else {
        let (a, b) = (t0.max(-r), t1.min(r));
        Chord::Partial((c + u * a, c + u * b))
    }
}

/// The convex outline `v` split along the joint's line: the side the normal points to, then
/// the other; both anticlockwise, a vertex on the line in both.
fn split(v: &[DVec2], joint: &Joint<D2>, eps: f64) -> (Vec<DVec2>, Vec<DVec2>) {
    let (c, n) = (joint.centre(), joint.normal());
    let m = v.len();
    let (mut above, mut below) = (vec![], vec![]);
    for k in 0..m {
        let (p, q) = (v[k], v[(k + 1) % m]);
        let (sp, sq) = ((p - c).dot(n), (q - c).dot(n));
        if sp.abs() <= eps {
            above.push(p);
            below.push(p);
        } else if sp > 0.0 {
            above.push(p);
        } else {
            below.push(p);
        }
        if (sp > eps && sq < -eps) || (sp < -eps && sq > eps) {
            let x = p + (q - p) * (sp / (sp - sq));
            above.push(x);
            below.push(x);
        }
    }
    (above, below)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(side: f64) -> Polygon {
        Polygon::new(vec![
            DVec2::ZERO,
            DVec2::new(side, 0.0),
            DVec2::new(side, side),
            DVec2::new(0.0, side),
        ])
        .unwrap()
    }

    fn area(cut: &Cut) -> f64 {
        cut.blocks.iter().map(Polygon::area).sum()
    }

    /// Two through-going sets at right angles, 1 m apart, cut a 4 m square into 16 unit
    /// squares; one at 45 degrees through a corner makes no sliver.
    #[test]
    fn two_sets_cut_a_square_into_squares() {
        let region = square(4.0);
        let mut joints = vec![];
        for k in 1..4 {
            joints.push(Joint::plane(DVec2::new(k as f64, 0.0), DVec2::X).unwrap());
            joints.push(Joint::plane(DVec2::new(0.0, k as f64), DVec2::Y).unwrap());
        }
        let cut = cut(&region, &joints, DeadEnds::Drop).unwrap();
        assert_eq!(cut.blocks.len(), 16);
        assert!(cut
            .blocks
            .iter()
            .all(|b| b.vertices().len() == 4 && (b.area() - 1.0).abs() < 1e-12));
        let diagonal = [Joint::plane(DVec2::ZERO, DVec2::new(1.0, -1.0)).unwrap()];
        let halves = super::cut(&region, &diagonal, DeadEnds::Drop).unwrap();
        assert_eq!(halves.blocks.len(), 2);
        assert!(halves
            .blocks
            .iter()
            .all(|b| b.vertices().len() == 3 && (b.area() - 8.0).abs() < 1e-12));
    }

    /// A segment ending inside the square is a crack (kept or dropped); a second segment
    /// across its end's side completes it: the first then crosses the block the second cut
    /// off, and splits it, whatever the joints' order.
    #[test]
    fn dead_ends_stay_cracks_until_other_joints_complete_them() {
        let region = square(4.0);
        // From x = 0 to x = 3 along y = 2.
        let short = Joint::segment(DVec2::new(1.5, 2.0), 0.0, 3.0).unwrap();
        let kept = cut(&region, &[short], DeadEnds::Keep).unwrap();
        assert_eq!(kept.blocks.len(), 1);
        assert_eq!(kept.cracks.len(), 1);
        let (a, b) = kept.cracks[0].ends;
        let (a, b) = if a.x < b.x { (a, b) } else { (b, a) };
        assert!((a - DVec2::new(0.0, 2.0)).length() < 1e-12 && (b - DVec2::new(3.0, 2.0)).length() < 1e-12);
        assert!(cut(&region, &[short], DeadEnds::Drop).unwrap().cracks.is_empty());
        // A through joint at x = 2.5: the short one now crosses the left part.
        let across = Joint::plane(DVec2::new(2.5, 0.0), DVec2::X).unwrap();
        for order in [[short, across], [across, short]] {
            let cut = cut(&region, &order, DeadEnds::Keep).unwrap();
            assert_eq!(cut.blocks.len(), 3, "{order:?}");
            assert!((area(&cut) - 16.0).abs() < 1e-12);
            // What is left of the short joint ends inside the right part: a crack 0.5 m long.
            assert_eq!(cut.cracks.len(), 1);
            let (a, b) = cut.cracks[0].ends;
            assert!(((b - a).length() - 0.5).abs() < 1e-12, "{:?}", cut.cracks);
        }
    }

    /// A DFN read from CSV: a through-going joint along y = 2, a trace at x = 1 from y = 1.9
    /// through the top, and one at x = 3 from y = 0.5 to 1.5. The first two cut the square
    /// into a lower 4 m x 2 m block and upper ones of 1 m and 3 m width; left are the 0.1 m
    /// of the second trace below y = 2 and the whole third, 1 m, as cracks of the lower block.
    #[test]
    fn a_fracture_network_from_csv_cuts_blocks_and_leaves_its_dead_ends() {
        let csv = "x,y,angle_deg,length\n# two through, one inside\n2,2,0,inf\n1,3,90,2.2\n3,1,90,1\n";
        let joints = dem_joints::dfn::read_csv::<D2>(csv).unwrap();
        let kept = cut(&square(4.0), &joints, DeadEnds::Keep).unwrap();
        let mut areas: Vec<f64> = kept.blocks.iter().map(Polygon::area).collect();
        areas.sort_by(f64::total_cmp);
        assert_eq!(areas.len(), 3);
        for (a, expected) in areas.iter().zip([2.0, 6.0, 8.0]) {
            assert!((a - expected).abs() < 1e-12, "{areas:?}");
        }
        let lower = kept.blocks.iter().position(|b| (b.area() - 8.0).abs() < 1e-12).unwrap();
        let mut cracks: Vec<f64> = kept.cracks.iter().map(|c| (c.ends.1 - c.ends.0).length()).collect();
        cracks.sort_by(f64::total_cmp);
        assert!(kept.cracks.iter().all(|c| c.block == lower), "{:?}", kept.cracks);
        assert!(
            cracks.len() == 2 && (cracks[0] - 0.1).abs() < 1e-12 && (cracks[1] - 1.0).abs() < 1e-12,
            "{cracks:?}"
        );
        let dropped = cut(&square(4.0), &joints, DeadEnds::Drop).unwrap();
        assert!(dropped.cracks.is_empty() && dropped.blocks == kept.blocks);
    }

    /// A generated DFN (seeded: 0.3 traces per m^2 over 10 m x 10 m, normals about 30 degrees
    /// with kappa 5, lengths by a power law between 2 m and 20 m) cuts the square into convex
    /// blocks that fill it: their areas sum to 100 m^2.
    #[test]
    fn a_generated_fracture_network_cuts_convex_blocks_that_fill_the_region() {
        use dem_joints::{DfnSpec, Orientation, SizeDistribution};
        let spec = DfnSpec::<D2> {
            lo: DVec2::ZERO,
            hi: DVec2::splat(10.0),
            density: 0.3,
            orientation: Orientation::Fisher {
                mean: DVec2::from_angle(30f64.to_radians()),
                kappa: 5.0,
            },
            size: SizeDistribution::PowerLaw {
                min: 2.0,
                max: 20.0,
                exponent: 2.0,
            },
            seed: 7,
        };
        let joints = spec.generate().unwrap();
        let cut = cut(&square(10.0), &joints, DeadEnds::Keep).unwrap();
        assert!(cut.blocks.len() > 5, "{} blocks", cut.blocks.len());
        assert!((area(&cut) - 100.0).abs() < 1e-9, "{}", area(&cut));
        assert!(cut.blocks.iter().all(|b| reflex_or_straight(b).is_none()));
    }
}
