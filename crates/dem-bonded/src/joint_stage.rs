//! The joint stage: the interactions across joint planes (smooth joints, Mas Ivars et al.
//! 2011), each between two particles on opposite sides of a joint ([`JointSides`]).
//!
//! An interaction is made for every pair across a joint when the joints are installed
//! ([`JointStage::install`], bonded or not), and whenever such a pair comes into contact later
//! (the seed's "command that detects new contacts lying on the joint"); a bonded one lives
//! until its cement breaks, an unbonded one until its particles part. The contact stage leaves
//! these pairs alone through its pair filter ([`JointStage::filter`]), and the bond stage
//! holds none of them ([`crate::BondStage::remove_bonds`]), so no pair is counted twice: the
//! classification is a property of the particles, fixed at installation, that every stage
//! reads the same way.
//!
//! The interaction acts at the point of the line of centres midway across the gap (as a
//! bond's), along the joint's normal, oriented from the first particle's side to the
//! second's; the relative velocity there includes the particles' rotation, and the force's
//! moment about each centre goes to the particles. New pairs are found over a candidate list
//! of pairs across joints within a skin, rebuilt when a particle has moved half the skin.

use crate::crack::{Crack, CrackSite};
use crate::geometry::pair_frame;
use crate::joint_law::{JointInput, JointLaw};
use crate::law::BreakMode;
use crate::pair_table::{check_pairs, force_magnitude_sum, list_pairs, ready_shards, renumbered};
use crate::sides::{AcrossJoints, JointSides};
use crate::stage::add_pair_stiffness;
use dem_core::shards::{Batch, Shards};
use dem_core::{
    BodyLoad, Dim, EnergyKind, EnergyTerm, ForceBuffers, ForceStage, InputError, Interaction, Particles, Renumbering,
    StageContext, StageEnergy, StepError, StiffnessSums, Vector,
};
use dem_joints::Joint;

/// Interactions across joints under the law `L`. See the module docs.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        serialize = "L: serde::Serialize, L::Params: serde::Serialize, L::State: serde::Serialize",
        deserialize = "L: serde::Deserialize<'de>, L::Params: serde::Deserialize<'de>, L::State: serde::Deserialize<'de>"
    ))
)]
pub struct JointStage<D: Dim, L: JointLaw<D>> {
    law: L,
    joints: Vec<Joint<D>>,
    /// The parameters of the interactions across each joint.
    joint_params: Vec<L::Params>,
    sides: JointSides,
    /// The interactions.
    table: Table<D, L>,
    breaks: Vec<Crack<D>>,
    /// Elastic energy held at the last evaluation (J), summed when the ledger is on.
    strain: f64,
    /// Energy dissipated by slip so far (J).
    friction: f64,
    /// Work the dilation of slip has put into the joints so far (J).
    dilation: f64,
    /// Energy let go by cement breaks so far (J).
    released: f64,
    /// Elastic energy that unbonded interactions held when their particles parted and they
    /// ended, so far (J).
    parted: f64,
    /// The detection's skin (m).
    skin: f64,
    /// Pairs across joints within the skin, surface to surface, when the list was built, and
    /// the positions then (empty: to build).
    #[cfg_attr(feature = "serde", serde(skip))]
    candidates: Vec<(u32, u32)>,
    #[cfg_attr(feature = "serde", serde(skip))]
    built_at: Vec<D::Vector>,
    #[cfg_attr(feature = "serde", serde(skip))]
    shards: Shards,
    #[cfg_attr(feature = "serde", serde(skip))]
    revision: u64,
    #[cfg_attr(feature = "serde", serde(skip))]
    records: Vec<BodyLoad<D>>,
    #[cfg_attr(feature = "serde", serde(skip))]
    loads: Vec<BodyLoad<D>>,
    #[cfg_attr(feature = "serde", serde(skip))]
    tallies: Vec<Tally>,
}

/// What a shard's interactions gave at an evaluation besides their forces.
#[derive(Clone, Debug, Default)]
struct Tally {
    strain: f64,
    friction: f64,
    dilation: f64,
    parted: f64,
    /// The interactions that ended (unbonded, their particles apart), in table order.
    ended: Vec<usize>,
    /// The interactions whose cement broke, in table order: index, mode, energy let go.
    breaks: Vec<(usize, BreakMode, f64)>,
}

impl<D: Dim, L: JointLaw<D>> JointStage<D, L> {
    /// A stage for `joints`, each with the parameters of the interactions across it, with the
    /// sides of every particle of `particles` taken now ([`JointSides`]). It holds no
    /// interaction until [`Self::install`] or the first evaluation. Refused, with nothing
    /// made, for parameters out of range.
    pub fn new(law: L, particles: &Particles<D>, joints: Vec<(Joint<D>, L::Params)>) -> Result<Self, InputError> {
        joints.iter().try_for_each(|(_, p)| law.validate(p))?;
        let (joints, joint_params): (Vec<_>, Vec<_>) = joints.into_iter().unzip();
        Ok(Self {
            sides: JointSides::new(particles, &joints),
            law,
            joints,
            joint_params,
            table: Table::with_capacity(0),
            breaks: Vec::new(),
            strain: 0.0,
            friction: 0.0,
            dilation: 0.0,
            released: 0.0,
            parted: 0.0,
            skin: 0.1 * particles.max_radius(),
            candidates: Vec::new(),
            built_at: Vec::new(),
            shards: Shards::default(),
            revision: 0,
            records: Vec::new(),
            loads: Vec::new(),
            tallies: Vec::new(),
        })
    }

    /// The contact stage's pair filter that leaves this stage's pairs to it.
    pub fn filter(&self) -> AcrossJoints {
        AcrossJoints::new(self.sides.clone())
    }

    /// The sides of the joints the particles lie on.
    pub fn sides(&self) -> &JointSides {
        &self.sides
    }

    /// The joints.
    pub fn joints(&self) -> &[Joint<D>] {
        &self.joints
    }

    /// The summed patch area of the interactions across joint `joint`, bonded or not (m^2; m
    /// in 2D, per unit thickness): over the joint's own area it is the factor by which the
    /// smooth joints' stiffnesses per area become the plane's, k_n k and k_s k (the plane's
    /// force spread over these patches).
    pub fn patch_area(&self, particles: &Particles<D>, joint: usize) -> f64 {
        self.patch_area_where(particles, joint, |_| true)
    }

    /// The summed patch area of the bonded interactions across joint `joint` (m^2; m in 2D,
    /// per unit thickness): over the joint's own area it is the factor by which the cement's
    /// cohesion becomes the plane's, the plane's shear force spread over these patches.
    pub fn bonded_patch_area(&self, particles: &Particles<D>, joint: usize) -> f64 {
        self.patch_area_where(particles, joint, |state| self.law.is_bonded(state))
    }

    fn patch_area_where(&self, particles: &Particles<D>, joint: usize, keep: impl Fn(&L::State) -> bool) -> f64 {
        let (r, params) = (particles.radius(), &self.joint_params[joint]);
        (self.interactions_across())
            .filter(|&(_, k, state)| k == joint && keep(state))
            .map(|((i, j), _, _)| crate::Patch::new::<D>(self.law.patch_radius(params, (r[i], r[j]))).area)
            .sum()
    }

    /// The law.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// Makes an interaction for every pair across a joint at most `gap` apart (m, >= 0),
    /// surface to surface, that has none yet, its cement intact where `bonded(i, j)` says
    /// (indices); returns how many were made.
    pub fn install(
        &mut self,
        particles: &Particles<D>,
        gap: f64,
        bonded: impl Fn(usize, usize) -> bool,
    ) -> Result<usize, InputError> {
        dem_core::non_negative("joint installation gap", gap)?;
        let near = self.pairs_across(particles, gap + 1e-12 * particles.max_radius())?;
        let made: Vec<((u32, u32), bool)> = near
            .into_iter()
            .filter(|pair| self.table.pairs.binary_search(pair).is_err())
            .map(|(i, j)| ((i, j), bonded(i as usize, j as usize)))
            .collect();
        let count = made.len();
        self.insert(particles, made);
        Ok(count)
    }

    /// Number of interactions.
    pub fn len(&self) -> usize {
        self.table.pairs.len()
    }

    /// True when there is none.
    pub fn is_empty(&self) -> bool {
        self.table.pairs.is_empty()
    }

    /// The interactions: their particles (indices), joint and state.
    pub fn interactions_across(&self) -> impl Iterator<Item = ((usize, usize), usize, &L::State)> + '_ {
        (self
            .table
            .pairs
            .iter()
            .zip(&self.table.joint_of)
            .zip(&self.table.states))
        .map(|((&(i, j), &k), s)| ((i as usize, j as usize), k as usize, s))
    }

    /// Every cement break so far, in the order they happened (the normal is the joint's).
    pub fn breaks(&self) -> &[Crack<D>] {
        &self.breaks
    }

    /// The pairs across joints at most `gap` apart, surface to surface, sorted.
    fn pairs_across(&self, p: &Particles<D>, gap: f64) -> Result<Vec<(u32, u32)>, InputError> {
        let (x, r) = (p.position(), p.radius());
        let rmax = p.max_radius();
        if rmax == 0.0 {
            return Ok(Vec::new());
        }
        let mut grid = dem_core::grid::CellGrid::new();
        grid.build(x, 2.0 * rmax + gap, p.periodic())?;
        let mut near = Vec::new();
        grid.pairs_within(x, r, gap, &mut near);
        near.retain(|&(i, j)| self.sides.between(p.id(i as usize), p.id(j as usize)).is_some());
        near.sort_unstable();
        Ok(near)
    }

    /// Adds the interactions `made` (sorted pairs not in the table), each bonded or not.
    fn insert(&mut self, p: &Particles<D>, made: Vec<((u32, u32), bool)>) {
        if made.is_empty() {
            return;
        }
        let r = p.radius();
        let n = self.table.pairs.len() + made.len();
        let mut order = Vec::with_capacity(n);
        let mut new = made.into_iter().peekable();
        let mut old = (0..self.table.pairs.len()).peekable();
        loop {
            let take_new = match (old.peek(), new.peek()) {
                (Some(&k), Some(&(pair, _))) => pair < self.table.pairs[k],
                (None, Some(_)) => true,
                (_, None) => false,
            };
            if take_new {
                order.push(Err(new.next().expect("peeked")));
            } else if let Some(k) = old.next() {
                order.push(Ok(k));
            } else {
                break;
            }
        }
        let mut table = Table::<D, L>::with_capacity(n);
        for entry in order {
            match entry {
                Ok(k) => table.push_entry(&self.table, k),
                Err(((i, j), bonded)) => {
                    let (a, b) = (i as usize, j as usize);
                    let (joint, first_positive) = self.sides.between(p.id(a), p.id(b)).expect("a pair across a joint");
                    let n = self.joints[joint].normal();
                    let normal = if first_positive { n * -1.0 } else { n };
                    let state = self.law.new_state(&self.joint_params[joint], (r[a], r[b]), bonded);
                    let arms = pair_frame(p, (a, b)).2;
                    table.push((i, j), joint as u32, normal, state, D::Vector::ZERO, arms);
                }
            }
        }
        self.set_table(table);
    }

    /// Keeps the interactions `order[0], order[1], ...` in that order.
    fn select(&mut self, order: &[usize]) {
        let mut table = Table::<D, L>::with_capacity(order.len());
        for &k in order {
            table.push_entry(&self.table, k);
        }
        self.set_table(table);
    }

    fn set_table(&mut self, table: Table<D, L>) {
        self.table = table;
        self.revision += 1;
    }

    /// Makes the interactions of the pairs across joints that touch now and have none:
    /// candidates within the skin, rebuilt when a particle moved half the skin since.
    fn detect(&mut self, p: &Particles<D>) -> Result<(), StepError> {
        let x = p.position();
        let half = 0.5 * self.skin;
        let moved = self.built_at.len() != x.len()
            || x.iter()
                .zip(&self.built_at)
                .any(|(&a, &b)| p.periodic().minimum_image(a - b).norm_squared() > half * half);
        if moved {
            self.candidates = self.pairs_across(p, self.skin)?;
            self.built_at = x.to_vec();
        }
        let r = p.radius();
        let made: Vec<((u32, u32), bool)> = (self.candidates.iter())
            .filter(|&&(i, j)| {
                let (a, b) = (i as usize, j as usize);
                let reach = r[a] + r[b];
                p.separation(a, b).norm_squared() <= reach * reach && self.table.pairs.binary_search(&(i, j)).is_err()
            })
            .map(|&pair| (pair, false))
            .collect();
        self.insert(p, made);
        Ok(())
    }

    /// One interaction's step: its kinematics, the law, and the terms on its two particles.
    #[allow(clippy::too_many_arguments)]
    fn evaluate(
        &self,
        ctx: &StageContext<'_, D>,
        k: usize,
        state: &mut L::State,
        force: &mut D::Vector,
        tally: &mut Tally,
    ) -> [BodyLoad<D>; 2] {
        let p = ctx.particles;
        let (i, j) = (self.table.pairs[k].0 as usize, self.table.pairs[k].1 as usize);
        let (centres, gap, (li, lj)) = pair_frame(p, (i, j));
        let (v, w) = (p.velocity(), p.angular_velocity());
        let mut rel = v[j] - v[i];
        if ctx.rotation {
            rel -= D::spin_velocity(w[i] * li + w[j] * lj, centres);
        }
        let input = JointInput {
            normal: self.table.normals[k],
            relative_velocity: rel,
            dt: ctx.dt,
        };
        let params = &self.joint_params[self.table.joint_of[k] as usize];
        if gap > 0.0 && !self.law.is_bonded(state) {
            // Parted since the last evaluation: the interaction ends between the two, with
            // what it held halfway (as a break's release, second order in the step), and
            // puts no force now.
            let before = self.law.strain_energy(params, state);
            self.law.force(params, &input, state);
            tally.parted += 0.5 * (before + self.law.strain_energy(params, state));
            tally.ended.push(k);
            *force = D::Vector::ZERO;
            return [BodyLoad::default(); 2];
        }
        let out = self.law.force(params, &input, state);
        tally.friction += out.friction_dissipated;
        tally.dilation += out.dilation_work;
        if let Some(mode) = out.broken {
            tally.breaks.push((k, mode, out.released));
        }
        if gap > 0.0 && !self.law.is_bonded(state) {
            // Broken this step with its particles apart: it ends now (dropped below), what the
            // unbonded joint would keep going with it, and puts no force.
            tally.parted += self.law.strain_energy(params, state);
            tally.ended.push(k);
            *force = D::Vector::ZERO;
            return [BodyLoad::default(); 2];
        }
        if ctx.track_energy {
            tally.strain += self.law.strain_energy(params, state);
        }
        *force = out.force;
        // arm_i = l_i n, arm_j = -l_j n along the line of centres n: arm x F from n x F.
        let nf = D::cross(centres, out.force);
        [
            BodyLoad {
                force: -out.force,
                moment: nf * -li,
            },
            BodyLoad {
                force: out.force,
                moment: nf * -lj,
            },
        ]
    }
}

/// The interactions' columns, all of one length.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        serialize = "L::State: serde::Serialize",
        deserialize = "L::State: serde::Deserialize<'de>"
    ))
)]
struct Table<D: Dim, L: JointLaw<D>> {
    /// The particles of each interaction by index, first < second, sorted and unique.
    pairs: Vec<(u32, u32)>,
    /// The joint each interaction lies across.
    joint_of: Vec<u32>,
    /// Its normal: the joint's, from the first particle's side towards the second's.
    normals: Vec<D::Vector>,
    states: Vec<L::State>,
    /// The force each put on its second particle at its last evaluation.
    forces: Vec<D::Vector>,
    /// The lever arms from its two centres to its point when it was made (m), for the
    /// time-step estimate.
    arms: Vec<(f64, f64)>,
}

impl<D: Dim, L: JointLaw<D>> Table<D, L> {
    fn with_capacity(n: usize) -> Self {
        Self {
            pairs: Vec::with_capacity(n),
            joint_of: Vec::with_capacity(n),
            normals: Vec::with_capacity(n),
            states: Vec::with_capacity(n),
            forces: Vec::with_capacity(n),
            arms: Vec::with_capacity(n),
        }
    }

    fn push(
        &mut self,
        pair: (u32, u32),
        joint: u32,
        normal: D::Vector,
        state: L::State,
        force: D::Vector,
        arms: (f64, f64),
    ) {
        self.pairs.push(pair);
        self.joint_of.push(joint);
        self.normals.push(normal);
        self.states.push(state);
        self.forces.push(force);
        self.arms.push(arms);
    }

    /// Pushes a copy of entry `k` of `other`.
    fn push_entry(&mut self, other: &Self, k: usize) {
        let o = other;
        self.push(
            o.pairs[k],
            o.joint_of[k],
            o.normals[k],
            o.states[k],
            o.forces[k],
            o.arms[k],
        );
    }
}

impl<D: Dim, L: JointLaw<D> + dem_core::FormatName> dem_core::FormatName for JointStage<D, L> {
    /// `joints<2d, smooth-joint>`.
    fn format_name() -> String {
        format!("joints<{}, {}>", D::format_name(), L::format_name())
    }
}

impl<D: Dim, L: JointLaw<D>> ForceStage<D> for JointStage<D, L> {
    /// Nothing without joints. New pairs across joints that touch get an interaction; then each interaction's
    /// kinematics, law, force and moments, summed over the particles' shards (the same bits
    /// on any number of threads); breaks recorded in table order; unbonded interactions whose
    /// particles have parted removed, what they held booked as "joint parting".
    fn accumulate(&mut self, ctx: &StageContext<'_, D>, out: &mut ForceBuffers<D>) -> Result<(), StepError> {
        if self.joints.is_empty() {
            return Ok(());
        }
        let p = ctx.particles;
        self.detect(p)?;
        ready_shards(&mut self.shards, &self.table.pairs, self.revision, p.len())?;
        self.loads.clear();
        self.loads.resize(p.len(), BodyLoad::default());
        let mut states = std::mem::take(&mut self.table.states);
        let mut forces = std::mem::take(&mut self.table.forces);
        let (mut records, mut loads, mut tallies) = (
            std::mem::take(&mut self.records),
            std::mem::take(&mut self.loads),
            std::mem::take(&mut self.tallies),
        );
        let this = &*self;
        let eval = |b: Batch,
                    part: &mut (&mut [L::State], &mut [D::Vector]),
                    tally: &mut Tally,
                    terms: &mut [[BodyLoad<D>; 2]]| {
            for (m, term) in terms.iter_mut().enumerate() {
                let local = b.local + m;
                *term = this.evaluate(ctx, b.at + m, &mut part.0[local], &mut part.1[local], tally);
            }
        };
        let pairs = &self.table.pairs;
        let bodies = |k: usize| [pairs[k].0, pairs[k].1];
        dem_core::shards::scatter_batched(
            &self.shards,
            bodies,
            (&mut states[..], &mut forces[..]),
            eval,
            &mut records,
            &mut loads,
            &mut tallies,
        );
        (self.table.states, self.table.forces, self.records) = (states, forces, records);
        out.add_loads(&loads, ctx.rotation);
        self.loads = loads;
        self.strain = tallies.iter().map(|t| t.strain).sum();
        for t in &tallies {
            self.friction += t.friction;
            self.dilation += t.dilation;
            self.parted += t.parted;
        }
        for &(k, mode, released) in tallies.iter().flat_map(|t| &t.breaks) {
            let (i, j) = (self.table.pairs[k].0 as usize, self.table.pairs[k].1 as usize);
            let (centres, _, (li, _)) = pair_frame(p, (i, j));
            let params = &self.joint_params[self.table.joint_of[k] as usize];
            self.breaks.push(Crack {
                site: CrackSite::Joint,
                time: ctx.time,
                step: ctx.step,
                point: p.position()[i] + centres * li,
                normal: self.table.normals[k],
                mode,
                particles: (p.id(i), p.id(j)),
                radius: self.law.patch_radius(params, (p.radius()[i], p.radius()[j])),
                energy: released,
            });
            self.released += released;
        }
        // The interactions that ended in their evaluation go (unbonded, their particles apart).
        let mut ended: Vec<usize> = tallies.iter().flat_map(|t| t.ended.iter().copied()).collect();
        self.tallies = tallies;
        if !ended.is_empty() {
            ended.sort_unstable();
            let kept: Vec<usize> = (0..self.table.pairs.len())
                .filter(|k| ended.binary_search(k).is_err())
                .collect();
            self.select(&kept);
        }
        Ok(())
    }

    /// Each interaction's stiffness on its two particles, the rotational term k l^2 through
    /// the lever arms when it was made.
    fn add_stiffness(&mut self, _: &Particles<D>, sums: &mut StiffnessSums) {
        for k in 0..self.table.pairs.len() {
            let (i, j) = (self.table.pairs[k].0 as usize, self.table.pairs[k].1 as usize);
            let params = &self.joint_params[self.table.joint_of[k] as usize];
            let s = self.law.stiffness(params, &self.table.states[k]);
            let columns = (&mut sums.translational[..], &mut sums.rotational[..]);
            add_pair_stiffness(columns, (i, j), self.table.arms[k], s);
        }
    }

    fn energy(&self) -> StageEnergy {
        StageEnergy {
            strain: self.strain,
            friction: self.friction,
            ..StageEnergy::default()
        }
    }

    fn energy_terms(&self, out: &mut Vec<EnergyTerm>) {
        out.push(EnergyTerm {
            name: "joint breakage",
            kind: EnergyKind::Dissipated,
            value: self.released,
        });
        out.push(EnergyTerm {
            name: "joint parting",
            kind: EnergyKind::Dissipated,
            value: self.parted,
        });
        out.push(EnergyTerm {
            name: "joint dilation",
            kind: EnergyKind::Work,
            value: self.dilation,
        });
    }

    fn force_magnitude_sum(&self) -> Result<f64, InputError> {
        Ok(force_magnitude_sum(&self.table.forces))
    }

    /// Every interaction, at its point, along its joint's normal, with the force it put on
    /// its second particle at the last evaluation.
    fn interactions(&self, p: &Particles<D>, each: &mut dyn FnMut(Interaction<D>)) -> Result<(), InputError> {
        list_pairs(
            p,
            &self.table.pairs,
            &self.table.forces,
            |k, _| self.table.normals[k],
            each,
        );
        Ok(())
    }

    fn check_consistency(&self, p: &Particles<D>) -> Result<(), InputError> {
        let columns = [
            self.table.joint_of.len(),
            self.table.normals.len(),
            self.table.states.len(),
            self.table.forces.len(),
            self.table.arms.len(),
        ];
        check_pairs("joint table", &self.table.pairs, &columns, p.len())?;
        let bad = |detail: String| InputError::InvalidShape {
            what: "joint table",
            detail,
        };
        if self.joint_params.len() != self.joints.len() {
            let (n, m) = (self.joints.len(), self.joint_params.len());
            return Err(bad(format!("{n} joints but {m} parameter sets")));
        }
        if let Some(&k) = self.table.joint_of.iter().find(|&&k| k as usize >= self.joints.len()) {
            return Err(bad(format!("joint {k} of {}", self.joints.len())));
        }
        self.joint_params.iter().try_for_each(|q| self.law.validate(q))
    }

    fn can_renumber(&self) -> bool {
        true
    }

    /// Moves every interaction to its particles' new indices (one whose order reversed gets
    /// the opposite normal and [`JointLaw::exchange_bodies`]), sorts the table again and
    /// drops the detection's candidates, to be built anew.
    fn renumber(&mut self, map: &Renumbering) {
        let moved = renumbered(&self.table.pairs, map);
        self.select(&moved.order);
        self.table.pairs = moved.pairs;
        for (k, _) in moved.reversed.iter().enumerate().filter(|r| *r.1) {
            self.law.exchange_bodies(&mut self.table.states[k]);
            self.table.normals[k] = self.table.normals[k] * -1.0;
            self.table.forces[k] = -self.table.forces[k];
            self.table.arms[k] = (self.table.arms[k].1, self.table.arms[k].0);
        }
        self.candidates.clear();
        self.built_at.clear();
    }
}
