//! Figures: the contact-force network as a PNG (plotters' bitmap backend, no text), drawn as
//! Cundall & Strack (1979) drew theirs: a line between the centres of every pair in contact,
//! and from a centre to the contact point on a wall, with a thickness proportional to the
//! force.

use dem_contact::{Boundary, Wall2};
use dem_core::{ForceStage, Particles, Vector, D2};
use plotters::prelude::*;
use std::path::Path;

/// Errors from drawing or writing a figure.
#[derive(Debug, thiserror::Error)]
#[error("could not draw {path}: {detail}")]
pub struct PlotError {
    /// The file.
    pub path: String,
    /// What went wrong.
    pub detail: String,
}

/// The error of a figure drawn into `path`.
fn failed(path: &Path) -> impl Fn(&dyn std::fmt::Display) -> PlotError + '_ {
    move |e| PlotError {
        path: path.display().to_string(),
        detail: e.to_string(),
    }
}

/// The region from `lo` to `hi` (m) on an image `height` pixels high, its larger side
/// `size` pixels: pixel (0, 0) at the top left.
#[derive(Copy, Clone, Debug)]
struct Frame {
    lo: dem_core::glam::DVec2,
    scale: f64,
    height: f64,
}

impl Frame {
    fn new(lo: dem_core::glam::DVec2, hi: dem_core::glam::DVec2, size: u32, height: u32) -> Self {
        Frame {
            lo,
            scale: f64::from(size) / (hi - lo).max_element(),
            height: f64::from(height),
        }
    }

    /// The pixel of point `p` (m).
    fn px(&self, p: dem_core::glam::DVec2) -> (i32, i32) {
        let q = (p - self.lo) * self.scale;
        (q.x.round() as i32, (self.height - q.y).round() as i32)
    }
}

/// Draws particles (outlines), line and segment walls and the force network of every
/// interaction the stages list (contacts, bonds, ...; [`ForceStage::interactions`]) of a 2D
/// scene into a `size` x `size` PNG covering `[lo, hi]` (m). The thickest line, `max_width`
/// pixels, is the largest force.
pub fn force_network_png<S: ForceStage<D2>>(
    path: &Path,
    particles: &Particles<D2>,
    walls: &[Boundary<D2>],
    stages: &S,
    (lo, hi): (dem_core::glam::DVec2, dem_core::glam::DVec2),
    size: u32,
    max_width: f64,
) -> Result<(), PlotError> {
    let err = failed(path);
    // The forces first: without them no file is begun. Each line runs between the two
    // particles' centres, or from a particle's centre to the point on a wall.
    let x = particles.position();
    let mut network = Vec::new();
    stages
        .interactions(particles, &mut |c| {
            let from = c.first.map_or(c.point, |i| x[i]);
            network.push((from, x[c.second], c.force.norm()));
        })
        .map_err(|e| err(&e))?;
    let root = BitMapBackend::new(path, (size, size)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let frame = Frame::new(lo, hi, size, size);
    let (scale, px) = (frame.scale, |p| frame.px(p));
    for (i, &r) in particles.radius().iter().enumerate() {
        let c = px(x[i]);
        root.draw(&Circle::new(c, (r * scale).round() as i32, BLACK.stroke_width(1)))
            .map_err(|e| err(&e))?;
    }
    for wall in walls {
        let ends = match wall.shape() {
            Wall2::Segment(s) => Some((s.a, s.b)),
            Wall2::Line { point, normal } => {
                let t = normal.perp() * (hi - lo).length() * 2.0;
                Some((*point - t, *point + t))
            }
            Wall2::Polyline(_) => None,
        };
        if let Some((a, b)) = ends {
            let shift = wall.displacement();
            root.draw(&PathElement::new(
                vec![px(a + shift), px(b + shift)],
                BLACK.stroke_width(2),
            ))
            .map_err(|e| err(&e))?;
        }
    }
    let fmax = network.iter().map(|&(_, _, f)| f).fold(0.0, f64::max);
    if fmax == 0.0 {
        return root.present().map_err(|e| err(&e));
    }
    let width = |f: f64| ((f / fmax * max_width).round() as u32).max(1);
    for (a, b, f) in network {
        let line = PathElement::new(vec![px(a), px(b)], RED.stroke_width(width(f)));
        root.draw(&line).map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))
}

/// Draws curves into a `width` x `height` PNG (no text: axes are the frame, each series
/// scaled to the common bounds of all series). Colours cycle through red, blue, green, black.
pub fn curves_png(path: &Path, series: &[&[(f64, f64)]], (width, height): (u32, u32)) -> Result<(), PlotError> {
    let err = failed(path);
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let pts = series.iter().flat_map(|s| s.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !(x1 > x0 && y1 > y0) {
        return root.present().map_err(|e| err(&e));
    }
    let margin = 20.0;
    let (w, h) = (f64::from(width) - 2.0 * margin, f64::from(height) - 2.0 * margin);
    let px = |(x, y): (f64, f64)| {
        (
            (margin + (x - x0) / (x1 - x0) * w).round() as i32,
            (margin + (1.0 - (y - y0) / (y1 - y0)) * h).round() as i32,
        )
    };
    let frame = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)].map(px).to_vec();
    root.draw(&PathElement::new(frame, BLACK.stroke_width(1)))
        .map_err(|e| err(&e))?;
    if y0 < 0.0 && y1 > 0.0 {
        root.draw(&PathElement::new(
            vec![px((x0, 0.0)), px((x1, 0.0))],
            BLACK.mix(0.3).stroke_width(1),
        ))
        .map_err(|e| err(&e))?;
    }
    let colours = [RED, BLUE, GREEN, BLACK];
    for (k, s) in series.iter().enumerate() {
        let line = PathElement::new(
            s.iter().map(|&p| px(p)).collect::<Vec<_>>(),
            colours[k % 4].stroke_width(2),
        );
        root.draw(&line).map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))
}

/// Draws a 2D crack map into a PNG of `size` pixels on its longer side covering `[lo, hi]`
/// (m): the grains as grey outlines and every crack as a segment across its point,
/// perpendicular to its normal and as long as its cement's diameter (as PFC draws cracks),
/// in the seed's colours: red tension and blue shear on bonds, magenta tension and black
/// shear on joints; and `joints` in green (a plane without end drawn across the map).
pub fn crack_map_png(
    path: &Path,
    particles: &Particles<D2>,
    cracks: &[dem_bonded::Crack<D2>],
    joints: &[dem_joints::Joint<D2>],
    (lo, hi): (dem_core::glam::DVec2, dem_core::glam::DVec2),
    size: u32,
) -> Result<(), PlotError> {
    let err = failed(path);
    let extent = hi - lo;
    let scale = f64::from(size) / extent.max_element();
    let (w, h) = ((extent.x * scale).ceil() as u32, (extent.y * scale).ceil() as u32);
    let root = BitMapBackend::new(path, (w.max(1), h.max(1))).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let frame = Frame::new(lo, hi, size, h);
    let px = |p| frame.px(p);
    let grey = RGBColor(170, 170, 170);
    for (&x, &r) in particles.position().iter().zip(particles.radius()) {
        root.draw(&Circle::new(px(x), (r * scale).round() as i32, grey.stroke_width(1)))
            .map_err(|e| err(&e))?;
    }
    let green = RGBColor(0, 160, 0);
    // Clipped to the map here: the backend mangles lines whose ends lie far outside it.
    for (a, b) in joints.iter().filter_map(|j| j.clipped_to_box(lo, hi)) {
        root.draw(&PathElement::new(vec![px(a), px(b)], green.stroke_width(2)))
            .map_err(|e| err(&e))?;
    }
    for b in cracks {
        let across = b.normal.perp() * b.radius;
        let colour = match (b.site, b.mode) {
            (dem_bonded::CrackSite::Bond, dem_bonded::BreakMode::Tension) => RED,
            (dem_bonded::CrackSite::Bond, dem_bonded::BreakMode::Shear) => BLUE,
            (dem_bonded::CrackSite::Joint, dem_bonded::BreakMode::Tension) => MAGENTA,
            (dem_bonded::CrackSite::Joint, dem_bonded::BreakMode::Shear) => BLACK,
        };
        root.draw(&PathElement::new(
            vec![px(b.point - across), px(b.point + across)],
            colour.stroke_width(2),
        ))
        .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))
}

/// Draws the rigid blocks of `stage` (dem-blocky) where their bodies are, and the force of
/// each sub-contact as a red segment through its point along the force, the longest
/// `max_length` pixels for the largest force, into a `size` x `size` PNG covering `[lo, hi]`
/// (m).
pub fn blocks_png<L: dem_blocky::BlockJointLaw>(
    path: &Path,
    particles: &Particles<D2>,
    stage: &dem_blocky::BlockStage<L>,
    (lo, hi): (dem_core::glam::DVec2, dem_core::glam::DVec2),
    size: u32,
    max_length: f64,
) -> Result<(), PlotError> {
    let err = failed(path);
    let root = BitMapBackend::new(path, (size, size)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let frame = Frame::new(lo, hi, size, size);
    let (scale, px) = (frame.scale, |p| frame.px(p));
    for block in stage.blocks() {
        let b = block.body();
        let mut outline: Vec<(i32, i32)> = block
            .vertices_at(particles.position()[b], particles.rotation()[b])
            .map(px)
            .collect();
        outline.push(outline[0]);
        root.draw(&PathElement::new(outline, BLACK.stroke_width(1)))
            .map_err(|e| err(&e))?;
    }
    let fmax = stage.contacts().map(|c| c.force.length()).fold(0.0, f64::max);
    if fmax > 0.0 {
        for c in stage.contacts() {
            let half = c.force / fmax * (0.5 * max_length / scale);
            let line = PathElement::new(
                vec![px(c.geometry.point - half), px(c.geometry.point + half)],
                RED.stroke_width(2),
            );
            root.draw(&line).map_err(|e| err(&e))?;
        }
    }
    root.present().map_err(|e| err(&e))
}
