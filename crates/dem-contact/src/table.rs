//! The contact table: candidate pairs with their per-contact state, kept contiguous and sorted
//! by pair, so that states are carried over from one neighbour-list build to the next by a
//! linear merge.
//!
//! The same table serves particle-particle pairs (i < j) and particle-wall pairs (wall, i).
//! Interactions that persist without overlap (parallel bonds) or whose geometry is a joint
//! plane (smooth joints) keep their own tables in their own stages: their lifetime is not the
//! broad phase's, and mixing them here would make every contact pay for them.

/// The kept normal velocity of a pair that was apart at the last evaluation or is new.
pub const UNKNOWN_VELOCITY: f64 = f64::INFINITY;

/// Candidate pairs and their state. `state[k]` belongs to `pairs[k]`; `touching[k]` tells
/// whether the pair was in contact at the last force evaluation. When the table records forces
/// ([`ForceRecord`]), `force[k]` is the force the pair then put on its second body (zero when
/// not touching), of vector type `V`; otherwise the force column is empty. When it keeps
/// velocities (for laws that extrapolate the velocity at t), `normal_velocity[k]` is the
/// normal relative velocity of the pair at the last evaluation, or [`UNKNOWN_VELOCITY`] when
/// it was apart then or is new to the table; otherwise that column is empty.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactTable<S, V> {
    pub(crate) pairs: Vec<(u32, u32)>,
    pub(crate) state: Vec<S>,
    pub(crate) touching: Vec<bool>,
    pub(crate) force: Vec<V>,
    pub(crate) record: ForceRecord,
    pub(crate) normal_velocity: Vec<f64>,
    /// Whether `normal_velocity` is kept.
    pub(crate) keeps_velocity: bool,
    /// Buffers reused by the next merge, so a warm table does not allocate.
    #[cfg_attr(feature = "serde", serde(skip))]
    spare_state: Vec<S>,
    #[cfg_attr(feature = "serde", serde(skip))]
    spare_touching: Vec<bool>,
    #[cfg_attr(feature = "serde", serde(skip))]
    spare_force: Vec<V>,
    #[cfg_attr(feature = "serde", serde(skip))]
    spare_velocity: Vec<f64>,
}

/// Whether a contact table keeps each pair's force ([`crate::ContactSettings::record_forces`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ForceRecord {
    /// No force column: the kernel writes no per-pair force.
    Off,
    /// The column is kept, but no force evaluation has filled it yet.
    Pending,
    /// The column holds the forces of the last evaluation.
    On,
}

impl<S: Copy + Default, V: Copy + Default> Default for ContactTable<S, V> {
    fn default() -> Self {
        Self::new()
    }
}

impl<S: PartialEq, V: PartialEq> PartialEq for ContactTable<S, V> {
    /// Equal when the pairs, states, contact flags, forces, force records and kept velocities
    /// are (scratch buffers do not count).
    fn eq(&self, o: &Self) -> bool {
        (self.pairs == o.pairs && self.state == o.state && self.touching == o.touching)
            && (self.force == o.force && self.record == o.record)
            && (self.normal_velocity == o.normal_velocity && self.keeps_velocity == o.keeps_velocity)
    }
}

impl<S: Copy + Default, V: Copy + Default> ContactTable<S, V> {
    /// An empty table that records forces.
    pub fn new() -> Self {
        Self {
            pairs: Vec::new(),
            state: Vec::new(),
            touching: Vec::new(),
            force: Vec::new(),
            record: ForceRecord::Pending,
            normal_velocity: Vec::new(),
            keeps_velocity: false,
            spare_state: Vec::new(),
            spare_touching: Vec::new(),
            spare_force: Vec::new(),
            spare_velocity: Vec::new(),
        }
    }

    /// Starts (`on`, every pair's velocity unknown) or stops keeping each pair's normal
    /// velocity; kept already, nothing changes.
    pub(crate) fn keep_velocities(&mut self, on: bool) {
        if on == self.keeps_velocity {
            return;
        }
        let n = if on { self.pairs.len() } else { 0 };
        self.normal_velocity = vec![UNKNOWN_VELOCITY; n];
        self.spare_velocity = Vec::new();
        self.keeps_velocity = on;
    }

    /// Starts (`on`) or stops keeping each pair's force. Started, the forces are readable
    /// after the next force evaluation; stopped, the column is dropped.
    pub(crate) fn record_forces(&mut self, on: bool) {
        match (on, self.record) {
            (true, ForceRecord::Off) => {
                self.force = vec![V::default(); self.pairs.len()];
                self.record = ForceRecord::Pending;
            }
            (false, _) => {
                self.force = Vec::new();
                self.spare_force = Vec::new();
                self.record = ForceRecord::Off;
            }
            (true, _) => {}
        }
    }

    /// Whether the table keeps each pair's force, and whether it holds them yet.
    pub fn force_record(&self) -> ForceRecord {
        self.record
    }

    /// Marks the end of a force evaluation: a kept force column now holds its forces.
    pub(crate) fn evaluated(&mut self) {
        if self.record == ForceRecord::Pending {
            self.record = ForceRecord::On;
        }
    }

    /// Whether the kernel writes the force column.
    pub(crate) fn records(&self) -> bool {
        self.record != ForceRecord::Off
    }

    /// Replaces the candidate pairs by `new` (sorted, unique), keeping the state, contact
    /// flag and (when recorded) force of every pair present in both lists; new pairs start
    /// from `S::default()`, apart.
    pub fn replace_pairs(&mut self, new: &[(u32, u32)]) {
        let records = self.records();
        let mut state = std::mem::take(&mut self.spare_state);
        let mut touching = std::mem::take(&mut self.spare_touching);
        let mut force = std::mem::take(&mut self.spare_force);
        let mut velocity = std::mem::take(&mut self.spare_velocity);
        state.clear();
        touching.clear();
        force.clear();
        velocity.clear();
        let mut k = 0;
        for &p in new {
            while k < self.pairs.len() && self.pairs[k] < p {
                k += 1;
            }
            let kept = k < self.pairs.len() && self.pairs[k] == p;
            if kept {
                state.push(self.state[k]);
                touching.push(self.touching[k]);
            } else {
                state.push(S::default());
                touching.push(false);
            }
            if records {
                force.push(if kept { self.force[k] } else { V::default() });
            }
            if self.keeps_velocity {
                velocity.push(if kept {
                    self.normal_velocity[k]
                } else {
                    UNKNOWN_VELOCITY
                });
            }
        }
        self.pairs.clear();
        self.pairs.extend_from_slice(new);
        self.spare_state = std::mem::replace(&mut self.state, state);
        self.spare_touching = std::mem::replace(&mut self.touching, touching);
        self.spare_force = std::mem::replace(&mut self.force, force);
        self.spare_velocity = std::mem::replace(&mut self.normal_velocity, velocity);
    }

    /// Moves every pair to new indices: `pair` becomes `to(pair).0`, and when `to(pair).1` says
    /// its two bodies exchanged roles, `exchange` turns its state and force around (a normal
    /// velocity stays: the normal and the relative velocity both change sign). The table is
    /// sorted again; states, flags, forces and velocities go with their pairs.
    pub fn renumber(&mut self, to: impl Fn((u32, u32)) -> ((u32, u32), bool), exchange: impl Fn(&mut S, &mut V)) {
        let mut moved: Vec<((u32, u32), usize, bool)> = (self.pairs.iter().enumerate())
            .map(|(k, &p)| {
                let (q, reversed) = to(p);
                (q, k, reversed)
            })
            .collect();
        moved.sort_unstable_by_key(|m| m.0);
        let records = self.records();
        let (mut state, mut force) = (Vec::with_capacity(moved.len()), Vec::new());
        for &(_, k, reversed) in &moved {
            let (mut s, mut f) = (self.state[k], self.force.get(k).copied().unwrap_or_default());
            if reversed {
                exchange(&mut s, &mut f);
            }
            state.push(s);
            if records {
                force.push(f);
            }
        }
        if self.keeps_velocity {
            self.normal_velocity = moved.iter().map(|m| self.normal_velocity[m.1]).collect();
        }
        self.touching = moved.iter().map(|m| self.touching[m.1]).collect();
        self.pairs = moved.into_iter().map(|m| m.0).collect();
        self.state = state;
        self.force = force;
    }

    /// Keeps the pairs for which `to` gives a new pair, with their columns, in order; `to`
    /// must keep the kept pairs sorted and unique.
    pub(crate) fn retain_map(&mut self, mut to: impl FnMut((u32, u32)) -> Option<(u32, u32)>) {
        let records = self.records();
        let mut k = 0;
        for j in 0..self.pairs.len() {
            let Some(p) = to(self.pairs[j]) else { continue };
            self.pairs[k] = p;
            self.state[k] = self.state[j];
            self.touching[k] = self.touching[j];
            if records {
                self.force[k] = self.force[j];
            }
            if self.keeps_velocity {
                self.normal_velocity[k] = self.normal_velocity[j];
            }
            k += 1;
        }
        self.pairs.truncate(k);
        self.state.truncate(k);
        self.touching.truncate(k);
        self.force.truncate(k);
        self.normal_velocity.truncate(k);
    }

    /// Checks that the columns have one entry per pair (the force column none when forces
    /// are not recorded), the pairs are sorted and unique, and their two indices lie below
    /// `first` and `second`.
    pub fn check_consistency(&self, first: usize, second: usize) -> Result<(), dem_core::InputError> {
        let n = self.pairs.len();
        let bad = |detail: String| dem_core::InputError::InvalidShape {
            what: "contact table",
            detail,
        };
        let forces = if self.records() { n } else { 0 };
        let velocities = if self.keeps_velocity { n } else { 0 };
        let lengths = [
            self.state.len(),
            self.touching.len(),
            self.force.len(),
            self.normal_velocity.len(),
        ];
        if lengths != [n, n, forces, velocities] {
            return Err(bad(format!("{n} pairs but columns of other lengths")));
        }
        if let Some(w) = self.pairs.windows(2).find(|w| w[0] >= w[1]) {
            return Err(bad(format!("pairs not sorted: {:?} before {:?}", w[0], w[1])));
        }
        if let Some(p) = self
            .pairs
            .iter()
            .find(|p| p.0 as usize >= first || p.1 as usize >= second)
        {
            return Err(bad(format!("pair {p:?} out of range ({first}, {second})")));
        }
        Ok(())
    }

    /// Candidate pairs.
    pub fn pairs(&self) -> &[(u32, u32)] {
        &self.pairs
    }
    /// Per-contact states.
    pub fn states(&self) -> &[S] {
        &self.state
    }
    /// Which candidates were touching at the last force evaluation.
    pub fn touching(&self) -> &[bool] {
        &self.touching
    }
    /// Force each candidate put on its second body at the last force evaluation, or
    /// [`InputError::NotRecorded`](dem_core::InputError::NotRecorded) when the table keeps
    /// none ([`ForceRecord`]).
    pub fn forces(&self) -> Result<&[V], dem_core::InputError> {
        match self.record {
            ForceRecord::On => Ok(&self.force),
            ForceRecord::Pending => Err(not_recorded("no force evaluation since the record began")),
            ForceRecord::Off => Err(not_recorded("ContactSettings::record_forces is false")),
        }
    }
    /// Number of touching pairs.
    pub fn contact_count(&self) -> usize {
        self.touching.iter().filter(|&&t| t).count()
    }
    /// The pairs in contact with their states.
    pub fn contacts(&self) -> impl Iterator<Item = ((u32, u32), &S)> {
        self.pairs
            .iter()
            .zip(&self.state)
            .zip(&self.touching)
            .filter(|(_, &t)| t)
            .map(|((&p, s), _)| (p, s))
    }
    /// The pairs in contact with the force on their second body, or the error of
    /// [`Self::forces`].
    pub fn contact_forces(&self) -> Result<impl Iterator<Item = ((u32, u32), V)> + '_, dem_core::InputError> {
        let force = self.forces()?;
        Ok((self.pairs.iter().zip(force).zip(&self.touching))
            .filter(|(_, &t)| t)
            .map(|((&p, &f), _)| (p, f)))
    }
}

/// The error for reading contact forces that were not recorded, with why.
fn not_recorded(why: &'static str) -> dem_core::InputError {
    dem_core::InputError::NotRecorded {
        what: "contact forces",
        why,
        fix: "set ContactSettings::record_forces to true and evaluate the forces (step) once",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn states_survive_a_rebuild_and_new_pairs_start_fresh() {
        let mut t = ContactTable::<u32, f64>::new();
        t.replace_pairs(&[(0, 1), (0, 2), (1, 2)]);
        t.state[0] = 7;
        t.state[2] = 9;
        t.touching[2] = true;
        t.replace_pairs(&[(0, 2), (1, 2), (1, 3)]);
        assert_eq!(t.pairs(), &[(0, 2), (1, 2), (1, 3)]);
        assert_eq!(t.states(), &[0, 9, 0]);
        assert_eq!(t.touching(), &[false, true, false]);
    }

    #[test]
    fn renumbered_pairs_keep_their_states_and_turn_when_reversed() {
        let mut t = ContactTable::<i32, f64>::new();
        t.replace_pairs(&[(0, 1), (0, 2), (1, 2)]);
        t.state.copy_from_slice(&[1, 2, 3]);
        t.force.copy_from_slice(&[10.0, 20.0, 30.0]);
        t.touching.copy_from_slice(&[true, false, true]);
        // 0 -> 2, 1 -> 0, 2 -> 1: (0, 1) -> (0, 2) reversed, (0, 2) -> (1, 2) reversed,
        // (1, 2) -> (0, 1).
        let new = [2u32, 0, 1];
        t.renumber(
            |(a, b)| {
                let (a, b) = (new[a as usize], new[b as usize]);
                ((a.min(b), a.max(b)), a > b)
            },
            |s, f| {
                *s = -*s;
                *f = -*f;
            },
        );
        assert_eq!(t.pairs(), &[(0, 1), (0, 2), (1, 2)]);
        assert_eq!(t.states(), &[3, -1, -2]);
        assert_eq!(t.force, [30.0, -10.0, -20.0]);
        assert_eq!(t.touching(), &[true, true, false]);
    }

    #[test]
    fn kept_normal_velocities_follow_their_pairs_and_start_unknown() {
        let mut t = ContactTable::<i32, f64>::new();
        t.replace_pairs(&[(0, 1), (0, 2)]);
        assert!(t.normal_velocity.is_empty());
        t.keep_velocities(true);
        assert_eq!(t.normal_velocity, [UNKNOWN_VELOCITY; 2]);
        t.normal_velocity.copy_from_slice(&[-1.5, 2.5]);
        t.keep_velocities(true); // kept already: unchanged
        t.replace_pairs(&[(0, 2), (1, 2)]);
        assert_eq!(t.normal_velocity, [2.5, UNKNOWN_VELOCITY]);
        // A reversed pair keeps its normal velocity (normal and relative velocity both turn).
        t.renumber(|(a, b)| ((2 - b, 2 - a), true), |_, f| *f = -*f);
        assert_eq!(
            (t.pairs(), &t.normal_velocity[..]),
            (&[(0, 1), (0, 2)][..], &[UNKNOWN_VELOCITY, 2.5][..])
        );
        t.retain_map(|p| (p != (0, 1)).then_some(p));
        assert_eq!(t.normal_velocity, [2.5]);
        assert!(t.check_consistency(3, 3).is_ok());
        t.normal_velocity.push(0.0);
        assert!(t.check_consistency(3, 3).is_err(), "a column of another length");
        t.keep_velocities(false);
        assert!(t.normal_velocity.is_empty() && t.check_consistency(3, 3).is_ok());
    }

    #[test]
    fn an_unrecorded_force_column_stays_empty_and_reads_fail() {
        let mut t = ContactTable::<i32, f64>::new();
        t.replace_pairs(&[(0, 1), (0, 2)]);
        assert_eq!(t.force_record(), ForceRecord::Pending);
        assert!(matches!(t.forces(), Err(dem_core::InputError::NotRecorded { .. })));
        t.evaluated();
        assert_eq!(t.forces().expect("recorded"), &[0.0, 0.0]);
        t.record_forces(false);
        t.replace_pairs(&[(0, 1), (1, 2), (2, 3)]);
        t.renumber(|p| (p, false), |_, _| {});
        t.retain_map(|p| (p != (1, 2)).then_some(p));
        t.evaluated();
        assert_eq!(t.pairs(), &[(0, 1), (2, 3)]);
        assert!(t.force.is_empty());
        assert!(t.check_consistency(4, 4).is_ok());
        let err = t.contact_forces().err().expect("not recorded").to_string();
        assert!(err.contains("record_forces"), "{err}");
        // Started again: pending until an evaluation fills the column.
        t.record_forces(true);
        assert_eq!((t.force.len(), t.force_record()), (2, ForceRecord::Pending));
        t.evaluated();
        assert_eq!(t.force_record(), ForceRecord::On);
    }
}
