//! Cell grid: the lecture's "cell mapping" (Cundall 1988) for finding neighbours in ~n work.
//!
//! Space is cut into cubic cells of side at least the largest interaction range; every particle
//! is put in the cell holding its centre (a counting sort, no per-cell allocation), and a pair
//! can only interact if its cells are equal or adjacent. With cells of side `h`, each particle
//! tests the particles of 3^DIM cells.

use crate::dim::Vector;
use crate::error::InputError;
use crate::periodic::Periodic;

/// A uniform grid over the bounding box of a set of points, or over the periodic box along
/// periodic axes (where neighbouring cells wrap around).
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    origin: [f64; 3],
    /// Side of a cell along each axis (equal except along periodic axes, whose period is cut
    /// into a whole number of cells).
    cell: [f64; 3],
    dims: [usize; 3],
    periodic: Periodic,
    /// `start[c]..start[c + 1]` indexes `entries` for cell `c`.
    start: Vec<u32>,
    /// Point indices sorted by cell.
    entries: Vec<u32>,
    /// Cell of each point.
    cell_of: Vec<u32>,
    /// Scratch: fill pointers of the counting sort, and one point's neighbours.
    fill: Vec<u32>,
    near: Vec<u32>,
}

impl CellGrid {
    /// An empty grid; call [`CellGrid::build`].
    pub fn new() -> Self {
        Self::default()
    }

    /// Smallest side of a cell.
    pub fn cell_size(&self) -> f64 {
        self.cell.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Number of cells along each axis (unused axes are 1).
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Sorts `points` into cells of side at least `min_cell` (> 0). The side grows when the
    /// bounding box would need more than about four cells per point, so memory stays ~n.
    /// Along a periodic axis the grid spans the period, which must hold at least three cells
    /// (so that the neighbours of a cell are distinct and the minimum image is the only one in
    /// range); a shorter period is refused.
    pub fn build<V: Vector>(&mut self, points: &[V], min_cell: f64, periodic: &Periodic) -> Result<(), InputError> {
        assert!(min_cell > 0.0 && min_cell.is_finite(), "cell size must be > 0");
        let n = points.len();
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        if let Some(first) = points.first() {
            let (mut l, mut h) = (*first, *first);
            for p in points {
                l = l.min_elem(*p);
                h = h.max_elem(*p);
            }
            for k in 0..V::N {
                lo[k] = l.get(k);
                hi[k] = h.get(k);
            }
        }
        for (k, lo_k) in lo.iter_mut().enumerate().take(V::N) {
            if let Some(p) = periodic.axis(k) {
                if p.length < 3.0 * min_cell {
                    return Err(InputError::InvalidShape {
                        what: "periodic box",
                        detail: format!(
                            "period {} along axis {k} is shorter than three interaction ranges (3 x {min_cell}); \
                             lengthen the period or use smaller particles",
                            p.length
                        ),
                    });
                }
                *lo_k = p.lo;
            }
        }
        let max_cells = 4 * n + 64;
        let mut side = min_cell;
        let (dims, cell) = loop {
            let mut dims = [1usize; 3];
            let mut cell = [side; 3];
            let mut total = 1usize;
            for k in 0..V::N {
                match periodic.axis(k) {
                    Some(p) => {
                        dims[k] = ((p.length / side).floor() as usize).max(3);
                        cell[k] = p.length / dims[k] as f64;
                    }
                    None => dims[k] = ((hi[k] - lo[k]) / side).floor() as usize + 1,
                }
                total = total.saturating_mul(dims[k]);
            }
            if total <= max_cells {
                break (dims, cell);
            }
            side *= 1.5;
        };
        self.origin = lo;
        self.cell = cell;
        self.dims = dims;
        self.periodic = *periodic;
        let ncells = dims[0] * dims[1] * dims[2];
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.clear();
        cell_of.extend(points.iter().map(|p| self.cell_index(*p) as u32));
        self.cell_of = cell_of;
        self.start.clear();
        self.start.resize(ncells + 1, 0);
        for &c in &self.cell_of {
            self.start[c as usize + 1] += 1;
        }
        for c in 0..ncells {
            self.start[c + 1] += self.start[c];
        }
        self.entries.clear();
        self.entries.resize(n, 0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.start);
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.entries[self.fill[c as usize] as usize] = i as u32;
            self.fill[c as usize] += 1;
        }
        Ok(())
    }

    #[inline]
    fn coords<V: Vector>(&self, p: V) -> [usize; 3] {
        let mut c = [0usize; 3];
        for (k, ck) in c.iter_mut().enumerate().take(V::N) {
            // `as` truncates, which is the floor for the offsets >= 0 inside the grid, and
            // saturates: below the origin (or NaN) gives cell 0.
            let x = (p.get(k) - self.origin[k]) / self.cell[k];
            *ck = (x as usize).min(self.dims[k] - 1);
        }
        c
    }

    fn cell_index<V: Vector>(&self, p: V) -> usize {
        let c = self.coords(p);
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Point indices in the cells of a sorted build, cell by cell (for reordering particles).
    pub fn sorted_indices(&self) -> &[u32] {
        &self.entries
    }

    /// The cells next to coordinate `c` along `axis` (itself included): a range clipped at the
    /// grid's ends, or three wrapped cells along a periodic axis.
    #[inline]
    fn neighbour_cells(&self, axis: usize, c: usize) -> ([usize; 3], usize) {
        let d = self.dims[axis];
        if self.periodic.axis(axis).is_some() {
            ([(c + d - 1) % d, c, (c + 1) % d], 3)
        } else {
            let lo = c.saturating_sub(1);
            let hi = (c + 1).min(d - 1);
            ([lo, lo + 1, lo + 2], hi - lo + 1)
        }
    }

    /// Calls `f(j)` for every point `j` in the cell of `p` and its neighbours (3^DIM cells).
    pub fn for_each_near<V: Vector>(&self, p: V, mut f: impl FnMut(usize)) {
        let c = self.coords(p);
        let (zs, nz) = self.neighbour_cells(2, c[2]);
        let (ys, ny) = self.neighbour_cells(1, c[1]);
        let (xs, nx) = self.neighbour_cells(0, c[0]);
        // The three x cells are contiguous in memory unless they wrap around a periodic end.
        let x_wraps = self.periodic.axis(0).is_some() && (c[0] == 0 || c[0] + 1 >= self.dims[0]);
        for &z in &zs[..nz] {
            for &y in &ys[..ny] {
                let row = (z * self.dims[1] + y) * self.dims[0];
                if x_wraps {
                    for &x in &xs[..nx] {
                        let (a, b) = (self.start[row + x] as usize, self.start[row + x + 1] as usize);
                        self.entries[a..b].iter().for_each(|&j| f(j as usize));
                    }
                } else {
                    let a = self.start[row + xs[0]] as usize;
                    let b = self.start[row + xs[nx - 1] + 1] as usize;
                    self.entries[a..b].iter().for_each(|&j| f(j as usize));
                }
            }
        }
    }

    /// Every pair `(i, j)`, `i < j`, whose spheres of radii `radius` grown by `margin` in total
    /// overlap or touch: `|xi - xj| <= ri + rj + margin` (minimum image across periodic axes).
    /// Sorted by `(i, j)`. The grid must have been built over `points` with a cell at least
    /// `2 max(r) + margin`.
    pub fn pairs_within<V: Vector>(&mut self, points: &[V], radius: &[f64], margin: f64, out: &mut Vec<(u32, u32)>) {
        out.clear();
        let mut near = std::mem::take(&mut self.near);
        let periodic = self.periodic;
        for (i, &p) in points.iter().enumerate() {
            near.clear();
            self.for_each_near(p, |j| {
                if j > i {
                    let reach = radius[i] + radius[j] + margin;
                    if periodic.minimum_image(points[j] - p).norm_squared() <= reach * reach {
                        near.push(j as u32);
                    }
                }
            });
            near.sort_unstable();
            out.extend(near.iter().map(|&j| (i as u32, j)));
        }
        self.near = near;
    }
}

/// The reference O(n^2) search: the same pairs as [`CellGrid::pairs_within`], by testing all.
pub fn pairs_within_brute_force<V: Vector>(
    points: &[V],
    radius: &[f64],
    margin: f64,
    periodic: &Periodic,
    out: &mut Vec<(u32, u32)>,
) {
    out.clear();
    for i in 0..points.len() {
        for j in i + 1..points.len() {
            let reach = radius[i] + radius[j] + margin;
            if periodic.minimum_image(points[j] - points[i]).norm_squared() <= reach * reach {
                out.push((i as u32, j as u32));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    #[test]
    fn grid_finds_touching_pairs_on_cell_boundaries() {
        // Points exactly on cell boundaries, spacing equal to the cell size.
        let pts: Vec<DVec2> = (0..5)
            .flat_map(|i| (0..5).map(move |j| DVec2::new(i as f64, j as f64)))
            .collect();
        let r = vec![0.5; pts.len()];
        let mut grid = CellGrid::new();
        grid.build(&pts, 1.0, &Periodic::NONE).unwrap();
        let mut a = Vec::new();
        let mut b = Vec::new();
        grid.pairs_within(&pts, &r, 0.0, &mut a);
        pairs_within_brute_force(&pts, &r, 0.0, &Periodic::NONE, &mut b);
        assert_eq!(a, b);
        // 5x5 lattice: 2 * 5 * 4 nearest-neighbour pairs, diagonals are sqrt(2) apart.
        assert_eq!(a.len(), 40);
    }

    #[test]
    fn sparse_points_do_not_allocate_a_huge_grid() {
        let pts = vec![DVec2::new(0.0, 0.0), DVec2::new(1e9, 1e9)];
        let mut grid = CellGrid::new();
        grid.build(&pts, 1.0, &Periodic::NONE).unwrap();
        let d = grid.dims();
        assert!(d[0] * d[1] <= 4 * 2 + 64);
    }
}
