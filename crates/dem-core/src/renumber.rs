//! Renumbering particles into cell order, so that particles near in space are near in memory.
//!
//! A contact kernel reads both particles of every pair. When the particles of a neighbourhood
//! lie far apart in the columns, every pair touches cache lines of its own; sorted by cell, a
//! pair's second particle is usually in a line a recent pair already loaded. LAMMPS does the
//! same (`atom_modify sort`, every 1000 steps by default), as do most particle codes: particles
//! that flow (a hopper, a shear band) drift out of order, and measured on our benchmark pack
//! particles in random order cost 46% more time than in cell order.
//!
//! The order is a function of the positions only (a stable counting sort over a cell grid,
//! [`CellGrid::sorted_indices`]), never of the thread count. Sorting an ordered set again
//! changes nothing, so a pack at rest keeps its numbering.
//!
//! A renumbering moves every particle column of the world, and every stage that keeps
//! per-particle data follows it ([`crate::ForceStage::renumber`]). The particles keep an
//! identity: [`crate::World::id`] and [`crate::World::index_of`] translate between a particle's
//! id (its index when it was added) and its index now.

use crate::dim::Vector;
use crate::error::InputError;
use crate::grid::CellGrid;
use crate::periodic::Periodic;

/// A permutation of particle indices: the particle at index `old` moves to `new_index(old)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Renumbering {
    /// `old_of_new[new]`: where the particle now at `new` was.
    old_of_new: Vec<u32>,
    /// `new_of_old[old]`: where the particle at `old` goes.
    new_of_old: Vec<u32>,
}

impl Renumbering {
    /// The order of the cells of side at least `cell` (> 0) that hold `points`, cell by cell
    /// (x fastest), and within a cell by present index.
    pub fn by_cell<V: Vector>(points: &[V], cell: f64, periodic: &Periodic) -> Result<Self, InputError> {
        let mut grid = CellGrid::new();
        grid.build(points, cell, periodic)?;
        Self::from_order(grid.sorted_indices().to_vec())
    }

    /// The renumbering that puts the particle now at `old_of_new[k]` at `k`; refused unless
    /// `old_of_new` is a permutation of `0..len`.
    pub fn from_order(old_of_new: Vec<u32>) -> Result<Self, InputError> {
        let n = old_of_new.len();
        let mut new_of_old = vec![u32::MAX; n];
        for (new, &old) in old_of_new.iter().enumerate() {
            match new_of_old.get_mut(old as usize) {
                Some(slot) if *slot == u32::MAX => *slot = new as u32,
                _ => {
                    return Err(InputError::InvalidShape {
                        what: "renumbering",
                        detail: format!("index {old} at {new} is repeated or not below {n}"),
                    })
                }
            }
        }
        Ok(Self { old_of_new, new_of_old })
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.old_of_new.len()
    }

    /// True for a renumbering of no particles.
    pub fn is_empty(&self) -> bool {
        self.old_of_new.is_empty()
    }

    /// True when every particle keeps its index.
    pub fn is_identity(&self) -> bool {
        self.old_of_new.iter().enumerate().all(|(k, &o)| o as usize == k)
    }

    /// The new index of the particle at `old`.
    #[inline]
    pub fn new_index(&self, old: u32) -> u32 {
        self.new_of_old[old as usize]
    }

    /// The old index of the particle now at `new`.
    #[inline]
    pub fn old_index(&self, new: u32) -> u32 {
        self.old_of_new[new as usize]
    }

    /// Moves the entries of a per-particle column to their new indices. A column of another
    /// length (an empty optional column) is left as it is.
    pub fn apply<T: Copy>(&self, column: &mut Vec<T>) {
        if column.len() == self.len() {
            *column = self.old_of_new.iter().map(|&o| column[o as usize]).collect();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    #[test]
    fn cell_order_groups_neighbours_and_is_stable() {
        // Four points in two unit cells along x, given out of order.
        let x = [
            DVec2::new(1.5, 0.5),
            DVec2::new(0.2, 0.5),
            DVec2::new(1.2, 0.4),
            DVec2::new(0.7, 0.1),
        ];
        let r = Renumbering::by_cell(&x, 1.0, &Periodic::default()).unwrap();
        // Cell 0 holds points 1 and 3, cell 1 holds 0 and 2, each in index order.
        assert_eq!(r.old_of_new, vec![1, 3, 0, 2]);
        assert_eq!(
            (r.new_index(1), r.new_index(3), r.new_index(0), r.new_index(2)),
            (0, 1, 2, 3)
        );
        let mut col = x.to_vec();
        r.apply(&mut col);
        assert_eq!(col, vec![x[1], x[3], x[0], x[2]]);
        // Sorted points sort to themselves.
        assert!(Renumbering::by_cell(&col, 1.0, &Periodic::default())
            .unwrap()
            .is_identity());
        assert!(!r.is_identity());
        let mut empty: Vec<f64> = Vec::new();
        r.apply(&mut empty);
        assert!(empty.is_empty());
    }

    #[test]
    fn only_a_permutation_is_a_renumbering() {
        for bad in [vec![0, 2, 2], vec![0, 3, 1]] {
            let e = Renumbering::from_order(bad).unwrap_err();
            assert!(e.to_string().contains("index"), "{e}");
        }
        let r = Renumbering::from_order(vec![2, 0, 1]).unwrap();
        assert_eq!((r.new_index(2), r.old_index(2)), (0, 1));
    }
}
