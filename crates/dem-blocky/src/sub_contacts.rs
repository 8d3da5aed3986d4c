//! The block stage's sub-contacts, carried from step to step: where they may be (found by a
//! search every half a skin of motion), which of them touch now, and whose joint state each
//! takes.
//!
//! A search (a sweep along x over the blocks' bounding circles, then every corner of each
//! pair against the other block's edges and corners) lists the features that may touch
//! before any block moves by half the skin, grouped into *slots*: one per corner of a block
//! near another block, in the order of the pair of blocks, then the corner's block and the
//! corner. A slot holds its sub-contact in place while the corner touches, so that between
//! searches the sub-contacts are found by testing each slot's features
//! ([`crate::corner_contact`]) and nothing is sorted or merged; a search hands each touching
//! sub-contact to the new slot of its corner. The slots are cut by the shards of their pairs'
//! first bodies (`dem_core::shards`): the pairs are updated, and the joint law evaluated and
//! its loads summed, shard by shard, on rayon's threads with dem-core's `parallel` feature,
//! with the same bits on any number of threads.
//!
//! - A sub-contact is known by its corner and the other block, so that its state goes with
//!   it as the corner slides from one edge onto the next, or onto the other block's corner;
//!   where a corner-to-corner contact turns into the other corner on this block's edge, the
//!   state passes to the new sub-contact of the two blocks nearest to it (within 2 d plus the
//!   tolerance);
//! - a new sub-contact where one goes on (within the tolerance: two corners meeting, as
//!   where blocks cut side by side meet, found by two tests) takes a copy of its state, so
//!   that the force goes on unchanged;
//! - a sub-contact that carried a force and is neither found again nor has left one of its
//!   blocks within 2 d plus the tolerance of its point is lost, and so is one that overlaps
//!   by more than half the rounding length: the stage stops with an error, nothing changed.

use crate::block::{Block, Placed};
use crate::corner_contact::{self, CornerContact, Feature};
use dem_core::shards::{for_each_part, scatter_batched, Shards};
use dem_core::{BodyLoad, InputError, D2};
use glam::DVec2;
use std::ops::Range;

/// One sub-contact as the stage keeps it.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SubContact<S> {
    /// Its geometry at the last evaluation.
    pub geometry: CornerContact,
    /// The closure -g at the last evaluation (m).
    pub closure: f64,
    /// The joint's state; `None` until the gap first closes.
    pub state: Option<S>,
    /// The force on the corner's block at the last evaluation (N/m).
    pub force: DVec2,
    /// Whether it slid at the last evaluation.
    pub slipping: bool,
}

/// A corner of one block near another block, until the next search: its features (the other
/// block's edges and corners it may touch) and its sub-contact.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Slot<S> {
    contact: SubContact<S>,
    /// Whether the corner touched (was within the tolerance) at the last evaluation.
    touching: bool,
    /// Its features in the search's list: none where the search no longer finds the corner
    /// near the other block, and none in a restart file, whose first evaluation searches anew.
    #[cfg_attr(feature = "serde", serde(skip))]
    features: Range<u32>,
}

/// A gap below this fraction of the tolerance is a touch (round-off in the gap of two blocks
/// cut from one region, which meet at zero gap, is some 1e-16 of their size).
pub(crate) const TOUCHING: f64 = 1e-9;

/// The skin of the features' search, as a fraction of the smallest rounding length.
const SKIN: f64 = 0.5;

/// No slot: a new sub-contact's state is made when its gap closes.
const NONE: u32 = u32::MAX;

/// What one pair of blocks' update works in, kept to spare allocations: the sub-contacts
/// found (geometry, the slot of each and the slot whose closure and state it takes, its own
/// where it goes on, [`NONE`] for a new one, both within the pair's run), the slots taken
/// (found again, or passed on) and the states passed or copied.
#[derive(Clone, Debug)]
struct Scratch<S> {
    geometry: Vec<CornerContact>,
    slots: Vec<(u32, u32)>,
    taken: Vec<bool>,
    inherited: Vec<(u32, f64, Option<S>)>,
}

impl<S> Default for Scratch<S> {
    fn default() -> Self {
        Self {
            geometry: vec![],
            slots: vec![],
            taken: vec![],
            inherited: vec![],
        }
    }
}

/// Why the sub-contacts cannot go on (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Failure<S> {
    /// A loaded sub-contact, as at the last evaluation, is lost.
    Lost(SubContact<S>),
    /// A sub-contact overlaps by more than half the rounding length `rounding` (m).
    Overlap { contact: CornerContact, rounding: f64 },
    /// The blocks' bodies do not follow their order (the sums by shard need them to).
    Bodies(InputError),
}

/// The sub-contacts of a block system and their search. See the module docs.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(serialize = "S: serde::Serialize", deserialize = "S: serde::Deserialize<'de>"))
)]
pub(crate) struct SubContacts<S> {
    /// In order of pair of blocks, owner and corner; in a restart file only those touching.
    #[cfg_attr(feature = "serde", serde(serialize_with = "touching_only"))]
    slots: Vec<Slot<S>>,
    // The search's: the features that may touch, by pair of blocks, owner and corner; each
    // pair's run of slots; the blocks' places when they were found and the skin.
    #[cfg_attr(feature = "serde", serde(skip))]
    features: Vec<Feature>,
    #[cfg_attr(feature = "serde", serde(skip))]
    runs: Vec<(u32, u32, Range<u32>)>,
    #[cfg_attr(feature = "serde", serde(skip))]
    reference: Vec<(DVec2, f64)>,
    #[cfg_attr(feature = "serde", serde(skip))]
    skin: f64,
    // The slots cut by the shards of their pairs' first bodies (dem-core's deterministic
    // sums, so that any number of threads gives the same bits), built for the grouping of
    // that revision.
    #[cfg_attr(feature = "serde", serde(skip))]
    shards: Shards,
    #[cfg_attr(feature = "serde", serde(skip))]
    ends: Vec<[u32; 2]>,
    #[cfg_attr(feature = "serde", serde(skip))]
    revision: u64,
    // Scratch, kept to spare allocations: one per shard, the shards' crossing loads and
    // their dissipation.
    #[cfg_attr(feature = "serde", serde(skip))]
    scratch: Vec<Scratch<S>>,
    #[cfg_attr(feature = "serde", serde(skip))]
    records: Vec<BodyLoad<D2>>,
    #[cfg_attr(feature = "serde", serde(skip))]
    tallies: Vec<f64>,
    #[cfg_attr(feature = "serde", serde(skip))]
    pairs: Vec<(u32, u32)>,
    #[cfg_attr(feature = "serde", serde(skip))]
    sweep: Vec<(f64, u32)>,
}

/// Writes the slots that touch (those that do not hold nothing a restart needs).
#[cfg(feature = "serde")]
fn touching_only<S: serde::Serialize, W: serde::Serializer>(slots: &[Slot<S>], out: W) -> Result<W::Ok, W::Error> {
    use serde::ser::SerializeSeq;
    let touching = slots.iter().filter(|s| s.touching);
    let mut seq = out.serialize_seq(Some(touching.clone().count()))?;
    for slot in touching {
        seq.serialize_element(slot)?;
    }
    seq.end()
}

impl<S> Default for SubContacts<S> {
    fn default() -> Self {
        Self {
            slots: vec![],
            features: vec![],
            runs: vec![],
            reference: vec![],
            skin: 0.0,
            shards: Shards::default(),
            ends: vec![],
            revision: 0,
            scratch: vec![],
            records: vec![],
            tallies: vec![],
            pairs: vec![],
            sweep: vec![],
        }
    }
}

/// The two blocks of a sub-contact, in order.
fn pair(c: &CornerContact) -> (u32, u32) {
    (c.owner.min(c.other), c.owner.max(c.other))
}

/// The order of slots: by the pair of blocks, then the corner's block and the corner.
fn key(owner: u32, other: u32, corner: u32) -> (u32, u32, u32, u32) {
    (owner.min(other), owner.max(other), owner, corner)
}

fn feature_key(f: &Feature) -> (u32, u32, u32, u32) {
    key(f.owner, f.other, f.corner)
}

fn contact_key(c: &CornerContact) -> (u32, u32, u32, u32) {
    key(c.owner, c.other, c.corner)
}

impl<S: Copy + Send + Sync> SubContacts<S> {
    /// The sub-contacts within the tolerance at the last evaluation, by pair of blocks and
    /// corner.
    pub fn iter(&self) -> impl Iterator<Item = &SubContact<S>> + '_ {
        self.slots.iter().filter(|s| s.touching).map(|s| &s.contact)
    }

    /// Finds the sub-contacts of the blocks placed as `placed` (their bodies `bodies` of
    /// `particles` in the world), within `tolerance` (m), and the joint states they take,
    /// searching anew where a block may have moved by half the skin: the slots found touch,
    /// with their geometry, the others no longer touch and lose their states. Forces are left
    /// at zero, for the joint law to set. The pairs are updated shard by shard, on rayon's
    /// threads with dem-core's `parallel` feature; on a failure (the first in the slots'
    /// order) the world cannot go on, and some pairs may be updated.
    pub fn update(
        &mut self,
        blocks: &[Block],
        (bodies, particles): (&[usize], usize),
        placed: &[Placed],
        tolerance: f64,
    ) -> Result<(), Failure<S>> {
        self.refresh(blocks, placed, tolerance);
        let built_for = (self.revision, particles);
        if self.shards.built_for != Some(built_for) {
            self.ends.clear();
            self.ends.extend(self.slots.iter().map(|s| {
                let (a, b) = pair(&s.contact.geometry);
                let (a, b) = (bodies[a as usize] as u32, bodies[b as usize] as u32);
                [a.min(b), a.max(b)]
            }));
            let ends = &self.ends;
            self.shards
                .build(ends.len(), |k| ends[k], particles, built_for)
                .map_err(Failure::Bodies)?;
        }
        let count = self.shards.count();
        self.scratch.resize_with(count, Scratch::default);
        let mut parts = Vec::with_capacity(count);
        let (mut slots, mut runs) = (&mut self.slots[..], &self.runs[..]);
        for (b, scratch) in self.scratch.iter_mut().enumerate() {
            let (start, end) = (self.shards.item_start[b], self.shards.item_start[b + 1]);
            let (own, rest) = std::mem::take(&mut slots).split_at_mut(end - start);
            slots = rest;
            let (own_runs, rest) = runs.split_at(runs.partition_point(|r| (r.2.start as usize) < end));
            runs = rest;
            parts.push((own, own_runs, start as u32, scratch, Ok(())));
        }
        let features = &self.features;
        for_each_part(&mut parts, |(slots, runs, start, scratch, result)| {
            *result = runs.iter().try_for_each(|&(i, j, ref range)| {
                let slots = &mut slots[(range.start - *start) as usize..(range.end - *start) as usize];
                let pair = ((i, &placed[i as usize]), (j, &placed[j as usize]));
                update_pair(slots, features, pair, tolerance, scratch)
            });
        });
        parts.into_iter().try_for_each(|part| part.4)
    }

    /// Evaluates every touching sub-contact by `eval`, which updates it (its state and
    /// force) and gives its loads on the corner's block and on the other block and the
    /// energy it dissipated (J/m); adds the loads to `loads` (one per particle), by the
    /// bodies' shards (on rayon's threads with dem-core's `parallel` feature, the same bits
    /// on any number), and returns the energy dissipated, summed shard by shard.
    pub fn evaluate<E>(&mut self, bodies: &[usize], eval: E, loads: &mut [BodyLoad<D2>]) -> f64
    where
        E: Fn(&mut SubContact<S>) -> (BodyLoad<D2>, BodyLoad<D2>, f64) + Sync,
    {
        let first = |c: &CornerContact| bodies[c.owner as usize] < bodies[c.other as usize];
        let ends = &self.ends;
        let batch = |batch: dem_core::shards::Batch,
                     part: &mut &mut [Slot<S>],
                     dissipated: &mut f64,
                     terms: &mut [[BodyLoad<D2>; 2]]| {
            for (m, term) in terms.iter_mut().enumerate() {
                let slot = &mut part[batch.local + m];
                if !slot.touching {
                    *term = [BodyLoad::default(); 2];
                    continue;
                }
                let (owner, other, lost) = eval(&mut slot.contact);
                *dissipated += lost;
                *term = if first(&slot.contact.geometry) {
                    [owner, other]
                } else {
                    [other, owner]
                };
            }
        };
        let slots = &mut self.slots[..];
        let ends = |k: usize| ends[k];
        scatter_batched(
            &self.shards,
            ends,
            slots,
            batch,
            &mut self.records,
            loads,
            &mut self.tallies,
        );
        self.tallies.iter().sum()
    }

    /// Searches again (the pairs of blocks whose bounding circles come within the tolerance
    /// and the skin, and their corners' features within those) where a block may have moved
    /// by half the skin since the last search, or the blocks have changed: a block's vertices
    /// move by at most |dx| + |d theta| times its reach. Each touching sub-contact goes to
    /// the new slot of its corner, or to a slot of its own without features where its corner
    /// is no longer near the other block.
    fn refresh(&mut self, blocks: &[Block], placed: &[Placed], tolerance: f64) {
        let moved = blocks
            .iter()
            .zip(placed)
            .zip(&self.reference)
            .map(|((b, p), &(x, theta))| (p.centre - x).length() + (p.rotation - theta).abs() * b.reach())
            .fold(0.0, f64::max);
        if self.reference.len() == blocks.len() && 2.0 * moved < self.skin {
            return;
        }
        self.skin = SKIN * placed.iter().map(|p| p.rounding).fold(f64::INFINITY, f64::min);
        let reach = tolerance + self.skin;
        self.sweep.clear();
        self.sweep.extend(
            blocks
                .iter()
                .zip(placed)
                .enumerate()
                .map(|(k, (b, p))| (p.centre.x - b.reach(), k as u32)),
        );
        self.sweep.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        self.pairs.clear();
        for (s, &(_, i)) in self.sweep.iter().enumerate() {
            let (bi, pi) = (&blocks[i as usize], &placed[i as usize]);
            let right = pi.centre.x + bi.reach() + reach;
            for &(left, j) in &self.sweep[s + 1..] {
                if left > right {
                    break;
                }
                let (bj, pj) = (&blocks[j as usize], &placed[j as usize]);
                if (pi.centre - pj.centre).length() < bi.reach() + bj.reach() + reach {
                    self.pairs.push((i.min(j), i.max(j)));
                }
            }
        }
        self.pairs.sort_unstable();
        self.features.clear();
        for &(i, j) in &self.pairs {
            let (a, b) = (&placed[i as usize], &placed[j as usize]);
            corner_contact::candidates(i, a, j, b, reach, &mut self.features);
        }
        self.regroup();
        self.reference.clear();
        self.reference.extend(placed.iter().map(|p| (p.centre, p.rotation)));
    }

    /// Groups the search's features into slots (runs of one owner and corner), each touching
    /// sub-contact handed to its corner's new slot, and the slots into runs by pair.
    fn regroup(&mut self) {
        self.revision += 1;
        let mut old = std::mem::take(&mut self.slots)
            .into_iter()
            .filter(|s| s.touching)
            .peekable();
        let end = self.features.len() as u32;
        let mut start = 0;
        while start < end {
            let first = self.features[start as usize];
            let k = feature_key(&first);
            let stop = start + self.features[start as usize..].partition_point(|f| feature_key(f) == k) as u32;
            while let Some(mut gone) = old.next_if(|s| contact_key(&s.contact.geometry) < k) {
                gone.features = start..start;
                self.slots.push(gone);
            }
            let slot = match old.next_if(|s| contact_key(&s.contact.geometry) == k) {
                Some(mut slot) => {
                    slot.features = start..stop;
                    slot
                }
                None => Slot::vacant(first, start..stop),
            };
            self.slots.push(slot);
            start = stop;
        }
        self.slots.extend(old.map(|mut gone| {
            gone.features = end..end;
            gone
        }));
        self.runs.clear();
        let mut first = 0;
        while first < self.slots.len() {
            let blocks = pair(&self.slots[first].contact.geometry);
            let last = first + self.slots[first..].partition_point(|s| pair(&s.contact.geometry) == blocks);
            self.runs.push((blocks.0, blocks.1, first as u32..last as u32));
            first = last;
        }
    }
}

/// Updates the `slots` of one pair of blocks `i < j` (placed as `a` and `b`; their
/// `features` in the search's list): finds the sub-contacts, the states they take (read
/// before any slot changes), and checks that none is lost and none overlaps too far.
fn update_pair<S: Copy>(
    slots: &mut [Slot<S>],
    features: &[Feature],
    ((i, a), (j, b)): ((u32, &Placed), (u32, &Placed)),
    tolerance: f64,
    scratch: &mut Scratch<S>,
) -> Result<(), Failure<S>> {
    let span = slots[0].features.start as usize..slots[slots.len() - 1].features.end as usize;
    scratch.geometry.clear();
    corner_contact::contacts(&features[span], (i, a), (j, b), tolerance, &mut scratch.geometry);
    scratch.taken.clear();
    scratch.taken.resize(slots.len(), false);
    scratch.slots.clear();
    let mut k = 0;
    for g in &scratch.geometry {
        // The sub-contacts come in the slots' order, one per corner.
        while (slots[k].contact.geometry.owner, slots[k].contact.geometry.corner) != (g.owner, g.corner) {
            k += 1;
        }
        let known = slots[k].touching;
        scratch.taken[k] |= known;
        scratch.slots.push((k as u32, if known { k as u32 } else { NONE }));
    }
    let reach = |owner: u32| 2.0 * if owner == i { a.rounding } else { b.rounding } + tolerance;
    let held = |source: u32| source != NONE && slots[source as usize].contact.state.is_some();
    // A corner-to-corner contact that became the other corner on this block's edge: its
    // state passes to the nearest new sub-contact of the same two blocks; a new one where
    // one goes on takes a copy.
    for (g, (_, source)) in scratch.geometry.iter().zip(&mut scratch.slots) {
        if held(*source) {
            continue;
        }
        let taken = &scratch.taken;
        let nearest = |free: bool, within: f64| {
            (0..slots.len())
                .filter(|&q| slots[q].touching && taken[q] != free && slots[q].contact.state.is_some())
                .map(|q| (q, (slots[q].contact.geometry.point - g.point).length()))
                .filter(|&(_, d)| d < within)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(q, _)| q)
        };
        let (passed, copied) = (nearest(true, reach(g.owner)), nearest(false, tolerance));
        if let Some(q) = passed.or(copied) {
            *source = q as u32;
            if passed.is_some() {
                scratch.taken[q] = true;
            }
        }
    }
    for (q, slot) in slots.iter().enumerate() {
        let c = &slot.contact;
        if !slot.touching || scratch.taken[q] || c.force == DVec2::ZERO {
            continue;
        }
        let within = reach(c.geometry.owner);
        if !scratch
            .geometry
            .iter()
            .any(|g| (g.point - c.geometry.point).length() < within)
        {
            return Err(Failure::Lost(c.clone()));
        }
    }
    let rounding = a.rounding.min(b.rounding);
    for (g, &(_, source)) in scratch.geometry.iter().zip(&scratch.slots) {
        if (held(source) || g.gap <= TOUCHING * tolerance) && -g.gap > 0.5 * rounding {
            return Err(Failure::Overlap { contact: *g, rounding });
        }
    }
    scratch.inherited.clear();
    scratch.inherited.extend(
        scratch
            .slots
            .iter()
            .filter(|&&(k, source)| source != NONE && source != k)
            .map(|&(k, source)| {
                let c = &slots[source as usize].contact;
                (k, c.closure, c.state)
            }),
    );
    let mut found = scratch.geometry.iter().zip(&scratch.slots).peekable();
    for (k, slot) in slots.iter_mut().enumerate() {
        let c = &mut slot.contact;
        c.force = DVec2::ZERO;
        c.slipping = false;
        match found.next_if(|(_, &(q, _))| q as usize == k) {
            Some((g, &(_, source))) => {
                if source == NONE {
                    c.closure = -g.gap;
                    c.state = None;
                }
                c.geometry = *g;
                slot.touching = true;
            }
            None => {
                slot.touching = false;
                c.state = None;
            }
        }
    }
    for &(k, closure, state) in &scratch.inherited {
        let c = &mut slots[k as usize].contact;
        c.closure = closure;
        c.state = state;
    }
    Ok(())
}

impl<S> Slot<S> {
    /// The slot of `feature`'s corner, not touching.
    fn vacant(feature: Feature, features: Range<u32>) -> Self {
        Slot {
            contact: SubContact {
                geometry: CornerContact {
                    owner: feature.owner,
                    corner: feature.corner,
                    other: feature.other,
                    touching: feature.touching,
                    point: DVec2::ZERO,
                    normal: DVec2::ZERO,
                    gap: 0.0,
                    length: 0.0,
                },
                closure: 0.0,
                state: None,
                force: DVec2::ZERO,
                slipping: false,
            },
            touching: false,
            features,
        }
    }
}
