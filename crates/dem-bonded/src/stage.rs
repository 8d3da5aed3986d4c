//! The bond stage: a table of bonds, each between two particles, evaluated every step beside
//! the contact stage, and the record of their breaks.
//!
//! A bond is installed (by genesis or by hand, [`BondStage::add_bond`]) and lives until it
//! breaks, whether its particles overlap or not: the neighbour list neither creates nor ends
//! it. The particles' ordinary contact goes on in the contact stage, so the force of a bonded
//! pair is contact plus bond (PFC's parallel bond). The bonds' terms are summed over the
//! particles' shards ([`dem_core::shards`]), on rayon's threads with dem-core's `parallel`
//! feature, with the same bits on any number of threads; breaks are then recorded in table
//! order.
//!
//! The table is kept in columns: particles, parameters, the law's store of states
//! ([`BondLaw::Store`]), the last forces and the lever arms. Where the CPU has AVX2 or
//! AVX-512, groups of [`LANES`] consecutive bonds are evaluated in vector lanes
//! ([`BondLaw::force_lanes`]: the parallel bond loads its columns eight bonds at a time), with
//! the bits of the one-by-one path ([`BondStage::with_lanes`]).

use crate::crack::{Crack, CrackSite};
use crate::geometry::{pair_frame, Frame};
use crate::law::{BondInput, BondLanes, BondLaw, BondStiffness, BreakMode, PartOf};
use crate::pair_table::{check_pairs, force_magnitude_sum, list_pairs, ready_shards, renumbered};
use crate::store::{BondStore, StatePart};
use dem_core::lanes::{F64s, Isa, LaneJob, Lanes, Simd, LANES};
use dem_core::shards::{Batch, Shards, BATCH};
use dem_core::{
    AngularLanes, BodyLoad, Dim, EnergyKind, EnergyTerm, ForceBuffers, ForceStage, InputError, Interaction, Particles,
    Renumbering, StageContext, StageEnergy, StepError, StiffnessSums, Vector, VectorLanes,
};

/// Bonds between particles under the law `L`. See the module docs.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        serialize = "L: serde::Serialize, L::Params: serde::Serialize, L::Store: serde::Serialize",
        deserialize = "L: serde::Deserialize<'de>, L::Params: serde::Deserialize<'de>, L::Store: serde::Deserialize<'de>"
    ))
)]
pub struct BondStage<D: Dim, L: BondLaw<D>> {
    law: L,
    /// A bond may join particles at most this far apart, surface to surface (m).
    gap_tolerance: f64,
    /// Groups of [`LANES`] bonds in vector lanes where the CPU has them (the same bits).
    #[cfg_attr(feature = "serde", serde(skip, default = "lanes_by_default"))]
    lanes: bool,
    /// The particles of each bond by index, first < second, sorted and unique.
    pairs: Vec<(u32, u32)>,
    params: Vec<L::Params>,
    /// The bonds' states, in the law's store.
    states: L::Store,
    /// The force each bond put on its second particle at its last evaluation.
    forces: Vec<D::Vector>,
    /// The lever arms from each bond's two centres to its bond point at installation (m), for
    /// the time-step estimate.
    arms: Vec<(f64, f64)>,
    breaks: Vec<Crack<D>>,
    /// Elastic energy in the bonds at the last evaluation (J), summed when the ledger is on.
    strain: f64,
    /// Energy lost with broken bonds so far (J).
    released: f64,
    /// The index of the bonds' terms that cross shards, for sums with the same bits on any
    /// number of threads; rebuilt when the table or the particle count changes.
    #[cfg_attr(feature = "serde", serde(skip))]
    shards: Shards,
    /// Counts the table's changes, for `shards`.
    #[cfg_attr(feature = "serde", serde(skip))]
    revision: u64,
    /// Scratch: the shards' crossing terms and each particle's sum.
    #[cfg_attr(feature = "serde", serde(skip))]
    records: Vec<BodyLoad<D>>,
    #[cfg_attr(feature = "serde", serde(skip))]
    loads: Vec<BodyLoad<D>>,
    /// The bonds' stiffness summed per particle, for a law whose stiffness is fixed.
    #[cfg_attr(feature = "serde", serde(skip))]
    stiffness: StiffnessCache,
    /// Scratch: each shard's tally of the evaluation.
    #[cfg_attr(feature = "serde", serde(skip))]
    tallies: Vec<Tally>,
}

/// The bonds' translational and rotational stiffness summed per particle, for the table
/// revision and particle count it was summed at.
#[derive(Clone, Debug, Default)]
struct StiffnessCache {
    built_for: Option<(u64, usize)>,
    translational: Vec<f64>,
    rotational: Vec<f64>,
}

/// What a shard's bonds gave at an evaluation besides their forces.
#[derive(Clone, Debug, Default)]
struct Tally {
    /// The elastic energy of the bonds intact (J), summed when the ledger is on.
    strain: f64,
    /// The bonds that broke, in table order: index, mode, and the energy held.
    breaks: Vec<(usize, BreakMode, f64)>,
}

#[cfg(feature = "serde")]
fn lanes_by_default() -> bool {
    true
}

impl<D: Dim, L: BondLaw<D>> BondStage<D, L> {
    /// A stage with no bonds, installing bonds only between particles that touch or overlap.
    pub fn new(law: L) -> Self {
        Self {
            law,
            gap_tolerance: 0.0,
            lanes: true,
            pairs: Vec::new(),
            params: Vec::new(),
            states: L::Store::default(),
            forces: Vec::new(),
            arms: Vec::new(),
            breaks: Vec::new(),
            strain: 0.0,
            released: 0.0,
            shards: Shards::default(),
            revision: 0,
            records: Vec::new(),
            loads: Vec::new(),
            stiffness: StiffnessCache::default(),
            tallies: Vec::new(),
        }
    }

    /// With bonds allowed across gaps up to `gap` (m, >= 0).
    pub fn with_gap_tolerance(mut self, gap: f64) -> Result<Self, InputError> {
        dem_core::non_negative("bond gap tolerance", gap)?;
        self.gap_tolerance = gap;
        Ok(self)
    }

    /// The gap up to which particles are bonded (m).
    pub fn gap_tolerance(&self) -> f64 {
        self.gap_tolerance
    }

    /// With groups of [`LANES`] bonds evaluated in vector lanes where the CPU has them (the
    /// default), or every bond one by one: the results have the same bits either way.
    pub fn with_lanes(mut self, lanes: bool) -> Self {
        self.lanes = lanes;
        self
    }

    /// The law.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// Installs a bond between particles `i` and `j` (indices) with `params`, carrying
    /// nothing. Refused, with nothing changed, for a particle bonded to itself or missing, a
    /// pair bonded already, particles farther apart than the gap tolerance (plus 1e-12 of the
    /// smaller radius, for round-off), or parameters out of range.
    pub fn add_bond(
        &mut self,
        particles: &Particles<D>,
        i: usize,
        j: usize,
        params: L::Params,
    ) -> Result<(), InputError> {
        particles.check_index(i)?;
        particles.check_index(j)?;
        let refuse = |problem: String| InputError::Stage {
            stage: "bonds",
            item: format!("bond between particles {} and {}", particles.id(i), particles.id(j)),
            problem,
        };
        if i == j {
            return Err(refuse("a particle cannot be bonded to itself".into()));
        }
        self.law.validate(&params)?;
        let r = particles.radius();
        let gap = particles.separation(i, j).norm() - r[i] - r[j];
        // Touching particles placed by arithmetic may lie a few ulps apart.
        if gap > self.gap_tolerance + 1e-12 * r[i].min(r[j]) {
            return Err(refuse(format!(
                "the particles are {gap:e} m apart, beyond the gap tolerance of {:e} m",
                self.gap_tolerance
            )));
        }
        let pair = (i.min(j) as u32, i.max(j) as u32);
        let at = match self.pairs.binary_search(&pair) {
            Ok(_) => return Err(refuse("the pair is bonded already".into())),
            Err(at) => at,
        };
        let (a, b) = (pair.0 as usize, pair.1 as usize);
        self.pairs.insert(at, pair);
        self.params.insert(at, params);
        self.states.insert(at, self.law.new_state(&params, (r[a], r[b])));
        self.forces.insert(at, D::Vector::ZERO);
        self.arms.insert(at, pair_frame(particles, (a, b)).2);
        self.revision += 1;
        Ok(())
    }

    /// Installs a bond between every pair of round particles at most the gap tolerance apart,
    /// surface to surface, and not bonded yet, each with the parameters `params(i, j)` gives,
    /// called in pair order (so that a seeded draw inside it is reproducible). Returns how
    /// many were installed. Refused, with nothing installed, when any parameters are out of
    /// range.
    pub fn bond_all(
        &mut self,
        particles: &Particles<D>,
        mut params: impl FnMut(usize, usize) -> L::Params,
    ) -> Result<usize, InputError> {
        let (x, r) = (particles.position(), particles.radius());
        let rmax = particles.max_radius();
        if rmax == 0.0 {
            return Ok(0);
        }
        let slack = 1e-12 * rmax;
        let mut grid = dem_core::grid::CellGrid::new();
        grid.build(x, 2.0 * rmax + self.gap_tolerance + slack, particles.periodic())?;
        let mut near = Vec::new();
        grid.pairs_within(x, r, self.gap_tolerance + slack, &mut near);
        let new: Vec<((u32, u32), L::Params)> = near
            .into_iter()
            .filter(|&(i, j)| r[i as usize] > 0.0 && r[j as usize] > 0.0 && self.pairs.binary_search(&(i, j)).is_err())
            .map(|(i, j)| ((i, j), params(i as usize, j as usize)))
            .collect();
        new.iter().try_for_each(|(_, p)| self.law.validate(p))?;
        let count = new.len();
        // The merged table: each entry either kept (its old index) or new.
        let old = std::mem::take(&mut self.pairs);
        let (old_params, old_states) = (std::mem::take(&mut self.params), std::mem::take(&mut self.states));
        let (old_forces, old_arms) = (std::mem::take(&mut self.forces), std::mem::take(&mut self.arms));
        let mut added = new.into_iter().peekable();
        let mut kept = old.into_iter().enumerate().peekable();
        loop {
            let take_new = match (kept.peek(), added.peek()) {
                (Some((_, a)), Some((b, _))) => b < a,
                (None, Some(_)) => true,
                (_, None) => false,
            };
            if take_new {
                let ((i, j), p) = added.next().expect("peeked");
                let radii = (r[i as usize], r[j as usize]);
                self.pairs.push((i, j));
                self.states.push(self.law.new_state(&p, radii));
                self.forces.push(D::Vector::ZERO);
                self.arms.push(pair_frame(particles, (i as usize, j as usize)).2);
                self.params.push(p);
            } else if let Some((k, pair)) = kept.next() {
                self.pairs.push(pair);
                self.params.push(old_params[k]);
                self.states.push(old_states.get(k));
                self.forces.push(old_forces[k]);
                self.arms.push(old_arms[k]);
            } else {
                break;
            }
        }
        self.revision += 1;
        Ok(count)
    }

    /// Removes the bonds between particles `i < j` (indices) where `claimed(i, j)` (say, the
    /// pairs across a joint, which the joint stage takes over: [`crate::JointSides::between`])
    /// and returns their pairs, sorted. Nothing is booked as broken.
    pub fn remove_bonds(&mut self, claimed: impl Fn(usize, usize) -> bool) -> Vec<(usize, usize)> {
        let bond = |k: usize| (self.pairs[k].0 as usize, self.pairs[k].1 as usize);
        let gone: Vec<usize> = (0..self.pairs.len())
            .filter(|&k| claimed(bond(k).0, bond(k).1))
            .collect();
        let pairs = gone.iter().map(|&k| bond(k)).collect();
        if !gone.is_empty() {
            self.remove(&gone);
        }
        pairs
    }

    /// Number of bonds intact.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// True when no bond is intact.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// The bonds intact: their particles (indices), parameters and states.
    pub fn bonds(&self) -> impl Iterator<Item = ((usize, usize), &L::Params, L::State)> + '_ {
        (self.pairs.iter().zip(&self.params).enumerate())
            .map(|(k, (&(i, j), p))| ((i as usize, j as usize), p, self.states.get(k)))
    }

    /// Every break so far, in the order they happened.
    pub fn breaks(&self) -> &[Crack<D>] {
        &self.breaks
    }

    /// Energy lost with the bonds broken so far (J).
    pub fn released_energy(&self) -> f64 {
        self.released
    }
}

impl<D: Dim, L: BondLaw<D> + dem_core::FormatName> dem_core::FormatName for BondStage<D, L> {
    /// `bonds<2d, parallel-bond>`: the dimension's and the law's names.
    fn format_name() -> String {
        format!("bonds<{}, {}>", D::format_name(), L::format_name())
    }
}

impl<D: Dim, L: BondLaw<D>> ForceStage<D> for BondStage<D, L> {
    /// Each bond: its kinematics, the law, and its force and couple on both particles (the
    /// moment of the force about each centre through the lever arms), summed over the
    /// particles' shards ([`dem_core::shards::scatter`]: on rayon's threads, the same bits on
    /// any number); then, in table order, broken bonds are recorded and removed, their force
    /// not applied.
    fn accumulate(&mut self, ctx: &StageContext<'_, D>, out: &mut ForceBuffers<D>) -> Result<(), StepError> {
        let p = ctx.particles;
        ready_shards(&mut self.shards, &self.pairs, self.revision, p.len())?;
        self.loads.clear();
        self.loads.resize(p.len(), BodyLoad::default());
        let simd = if self.lanes { Isa::detect() } else { None };
        let (law, params, pairs) = (&self.law, &self.params[..], &self.pairs[..]);
        let columns = Columns { params, pairs };
        let eval = |batch: Batch, part: &mut ShardPart<'_, D, L>, tally: &mut Tally, terms: &mut [[BodyLoad<D>; 2]]| {
            Self::evaluate_batch(simd, law, columns, ctx, batch, part, tally, terms)
        };
        let bodies = |k: usize| [pairs[k].0, pairs[k].1];
        dem_core::shards::scatter_batched(
            &self.shards,
            bodies,
            (self.states.part(), &mut self.forces[..]),
            eval,
            &mut self.records,
            &mut self.loads,
            &mut self.tallies,
        );
        out.add_loads(&self.loads, ctx.rotation);
        let strain = self.tallies.iter().map(|t| t.strain).sum();
        let mut gone = Vec::new();
        for &(k, mode, held) in self.tallies.iter().flat_map(|t| &t.breaks) {
            let (i, j) = (self.pairs[k].0 as usize, self.pairs[k].1 as usize);
            let (normal, _, (li, _)) = pair_frame(p, (i, j));
            self.breaks.push(Crack {
                site: CrackSite::Bond,
                time: ctx.time,
                step: ctx.step,
                point: p.position()[i] + normal * li,
                normal,
                mode,
                particles: (p.id(i), p.id(j)),
                radius: self.law.radius(&self.states.get(k)),
                energy: held,
            });
            self.released += held;
            gone.push(k);
        }
        self.strain = strain;
        if !gone.is_empty() {
            self.remove(&gone);
        }
        Ok(())
    }

    /// Each bond's stiffness on its two particles, the shear's rotational term k_s l^2 through
    /// the bond's lever arms l at installation: its strain changes them by less than its
    /// strength allows in tension, and compression only shortens them, to the estimate's
    /// safe side. With a law whose stiffness is fixed ([`BondLaw::stiffness_is_fixed`]) the
    /// estimate then depends on the table alone: the sums per particle are kept and summed
    /// again only when the table changes.
    fn add_stiffness(&mut self, p: &Particles<D>, sums: &mut StiffnessSums) {
        if !self.law.stiffness_is_fixed() {
            self.sum_stiffness(&mut sums.translational, &mut sums.rotational);
            return;
        }
        let built_for = Some((self.revision, p.len()));
        let mut cache = std::mem::take(&mut self.stiffness);
        if cache.built_for != built_for {
            for column in [&mut cache.translational, &mut cache.rotational] {
                column.clear();
                column.resize(p.len(), 0.0);
            }
            self.sum_stiffness(&mut cache.translational, &mut cache.rotational);
            cache.built_for = built_for;
        }
        for (sum, k) in sums.translational.iter_mut().zip(&cache.translational) {
            *sum += k;
        }
        for (sum, k) in sums.rotational.iter_mut().zip(&cache.rotational) {
            *sum += k;
        }
        self.stiffness = cache;
    }

    fn energy(&self) -> StageEnergy {
        StageEnergy {
            strain: self.strain,
            ..StageEnergy::default()
        }
    }

    fn energy_terms(&self, out: &mut Vec<EnergyTerm>) {
        out.push(EnergyTerm {
            name: "bond breakage",
            kind: EnergyKind::Dissipated,
            value: self.released,
        });
    }

    fn force_magnitude_sum(&self) -> Result<f64, InputError> {
        Ok(force_magnitude_sum(&self.forces))
    }

    /// Every intact bond, at its bond point, with the force it put on its second particle at
    /// the last evaluation.
    fn interactions(&self, p: &Particles<D>, each: &mut dyn FnMut(Interaction<D>)) -> Result<(), InputError> {
        list_pairs(p, &self.pairs, &self.forces, |_, centres| centres, each);
        Ok(())
    }

    fn check_consistency(&self, p: &Particles<D>) -> Result<(), InputError> {
        let columns = [self.params.len(), self.states.len(), self.forces.len(), self.arms.len()];
        check_pairs("bond table", &self.pairs, &columns, p.len())?;
        self.params.iter().try_for_each(|q| self.law.validate(q))
    }

    fn can_renumber(&self) -> bool {
        true
    }

    /// Moves every bond to its particles' new indices, turning the state of a bond whose
    /// order reversed ([`BondLaw::exchange_bodies`]), and sorts the table again.
    fn renumber(&mut self, map: &Renumbering) {
        let moved = renumbered(&self.pairs, map);
        self.select(&moved.order);
        let mut part = self.states.part();
        for (k, _) in moved.reversed.iter().enumerate().filter(|r| *r.1) {
            let mut state = part.get(k);
            self.law.exchange_bodies(&mut state);
            part.set(k, state);
            self.forces[k] = -self.forces[k];
            self.arms[k] = (self.arms[k].1, self.arms[k].0);
        }
        self.pairs = moved.pairs;
        self.revision += 1;
    }
}

impl<D: Dim, L: BondLaw<D>> BondStage<D, L> {
    /// Adds each bond's translational and rotational stiffness to its two particles' entries
    /// of `translational` and `rotational`.
    fn sum_stiffness(&self, translational: &mut [f64], rotational: &mut [f64]) {
        for k in 0..self.pairs.len() {
            let (i, j) = (self.pairs[k].0 as usize, self.pairs[k].1 as usize);
            let s = self.law.stiffness(&self.params[k], &self.states.get(k));
            add_pair_stiffness((translational, rotational), (i, j), self.arms[k], s);
        }
    }

    /// Drops the bonds at table positions `gone` (increasing) from every column.
    fn remove(&mut self, gone: &[usize]) {
        let mut next = gone.iter().peekable();
        let kept: Vec<usize> = (0..self.pairs.len())
            .filter(|&k| next.next_if_eq(&&k).is_none())
            .collect();
        self.select(&kept);
        self.pairs = kept.iter().map(|&k| self.pairs[k]).collect();
        self.revision += 1;
    }

    /// Keeps the bonds `order[0], order[1], ...` in that order in every column but the
    /// pairs.
    fn select(&mut self, order: &[usize]) {
        self.params = order.iter().map(|&k| self.params[k]).collect();
        self.forces = order.iter().map(|&k| self.forces[k]).collect();
        self.arms = order.iter().map(|&k| self.arms[k]).collect();
        self.states.select(order);
    }

    /// The bonds of `batch`: whole groups of [`LANES`] in vector lanes when `simd` is given,
    /// the rest one by one, their frames (a root and a division each) all computed before
    /// their laws so that they overlap.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn evaluate_batch(
        simd: Option<Isa>,
        law: &L,
        columns: Columns<'_, L::Params>,
        ctx: &StageContext<'_, D>,
        batch: Batch,
        part: &mut ShardPart<'_, D, L>,
        tally: &mut Tally,
        terms: &mut [[BodyLoad<D>; 2]],
    ) {
        let whole = if simd.is_some() { batch.len / LANES * LANES } else { 0 };
        if let Some(isa) = simd {
            let batch = Batch { len: whole, ..batch };
            isa.run(Groups {
                law,
                columns,
                ctx,
                batch,
                part: &mut *part,
                tally: &mut *tally,
                terms: &mut *terms,
            });
        }
        let bond = |k: usize| (columns.pairs[k].0 as usize, columns.pairs[k].1 as usize);
        let mut frames = [Frame::<D>::default(); BATCH];
        for (m, frame) in frames.iter_mut().enumerate().take(batch.len).skip(whole) {
            *frame = pair_frame(ctx.particles, bond(batch.at + m));
        }
        for m in whole..batch.len {
            let k = batch.at + m;
            let at = (k, batch.local + m);
            terms[m] = Self::evaluate(law, &columns.params[k], ctx, bond(k), frames[m], at, part, tally);
        }
    }

    /// The bonds of `batch` ([`LANES`] at a time, its length a multiple of it) in vector
    /// lanes: what [`pair_frame`] and [`Self::evaluate`] compute for one bond, with the same
    /// arithmetic in every lane, and the law's [`BondLaw::force_lanes`].
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn lanes<T: Simd>(
        t: T,
        law: &L,
        Columns { params, pairs }: Columns<'_, L::Params>,
        ctx: &StageContext<'_, D>,
        batch: Batch,
        (states, forces): &mut ShardPart<'_, D, L>,
        tally: &mut Tally,
        terms: &mut [[BodyLoad<D>; 2]],
    ) {
        let p = ctx.particles;
        let (x, r, v) = (p.position(), p.radius(), p.velocity());
        let (zero, half) = (t.splat(0.0), t.splat(0.5));
        let no_force = VectorLanes::<D, T>::splat(t, D::Vector::ZERO);
        for (g, out) in terms[..batch.len].chunks_exact_mut(LANES).enumerate() {
            let (first, local) = (batch.at + g * LANES, batch.local + g * LANES);
            let group: &[(u32, u32); LANES] = pairs[first..first + LANES].try_into().expect("LANES bonds");
            let idx = t.pair_indices(group, x.len());
            let (i, j) = (idx.first, idx.second);
            let d = VectorLanes::<D, T>::gather(x, j) - VectorLanes::<D, T>::gather(x, i);
            let d = p.periodic().minimum_image_lanes(t, d);
            let dist = d.norm_squared().sqrt();
            let unit = VectorLanes::<D, T>::splat(t, D::unit(0));
            let normal = dist.gt(zero).select(d * (t.splat(1.0) / dist), unit);
            let (ri, rj) = (F64s::gather(r, i), F64s::gather(r, j));
            let gap = dist - ri - rj;
            let (li, lj) = (ri + half * gap, rj + half * gap);
            let mut rel = VectorLanes::<D, T>::gather(v, j) - VectorLanes::<D, T>::gather(v, i);
            let mut spin = AngularLanes::<D, T>::splat(t, D::Angular::ZERO);
            if ctx.rotation {
                let w = p.angular_velocity();
                let (wi, wj) = (AngularLanes::<D, T>::gather(w, i), AngularLanes::<D, T>::gather(w, j));
                rel = rel - D::spin_velocity_lanes(wi * li + wj * lj, normal);
                spin = wj - wi;
            }
            let input = BondLanes {
                normal,
                gap,
                relative_velocity: rel,
                relative_spin: spin,
                radii: (ri, rj),
                dt: ctx.dt,
                simd: t,
            };
            let prm: [&L::Params; LANES] = std::array::from_fn(|l| &params[first + l]);
            let res = law.force_lanes(&prm, &input, states, local, ctx.track_energy);
            let broken = res.tension | res.shear;
            broken.select(no_force, res.force).store_at(forces, local);
            // arm_i = l_i n, arm_j = -l_j n: arm x F from the one product n x F.
            let nf = D::cross_lanes(normal, res.force);
            let (on_i, on_j) = ((nf * -li - res.moment).to_lanes(), (nf * -lj + res.moment).to_lanes());
            let (force, strain, held) = (res.force.to_lanes(), res.strain.to_array(), res.held.to_array());
            for (l, out) in out.iter_mut().enumerate() {
                if let Some(mode) = res.broken(l) {
                    tally.breaks.push((first + l, mode, held[l]));
                    *out = [BodyLoad::default(); 2];
                    continue;
                }
                if ctx.track_energy {
                    tally.strain += strain[l];
                }
                *out = [
                    BodyLoad {
                        force: -force[l],
                        moment: on_i[l],
                    },
                    BodyLoad {
                        force: force[l],
                        moment: on_j[l],
                    },
                ];
            }
        }
    }

    /// One bond's step: its kinematics at the state of `ctx`, the law, and the terms it puts
    /// on its two particles (none once broken: the tally then records how, and the energy it
    /// held). `(k, local)` is the bond's index in the table and in `part`.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn evaluate(
        law: &L,
        params: &L::Params,
        ctx: &StageContext<'_, D>,
        (i, j): (usize, usize),
        (normal, gap, (li, lj)): Frame<D>,
        (k, local): (usize, usize),
        (states, forces): &mut ShardPart<'_, D, L>,
        tally: &mut Tally,
    ) -> [BodyLoad<D>; 2] {
        let p = ctx.particles;
        let (v, w) = (p.velocity(), p.angular_velocity());
        let mut rel = v[j] - v[i];
        let mut spin = D::Angular::ZERO;
        if ctx.rotation {
            rel -= D::spin_velocity(w[i] * li + w[j] * lj, normal);
            spin = w[j] - w[i];
        }
        let input = BondInput {
            normal,
            gap,
            relative_velocity: rel,
            relative_spin: spin,
            radii: (p.radius()[i], p.radius()[j]),
            dt: ctx.dt,
        };
        let before = states.get(local);
        let mut state = before;
        let res = law.force(params, &input, &mut state);
        states.set(local, state);
        if let Some(mode) = res.broken {
            // It broke between the last evaluation and this one: in the ledger's half-step
            // accounting, with the energy halfway between the two.
            let held = 0.5 * (law.strain_energy(params, &before) + law.strain_energy(params, &state));
            tally.breaks.push((k, mode, held));
            forces[local] = D::Vector::ZERO;
            return [BodyLoad::default(); 2];
        }
        if ctx.track_energy {
            tally.strain += law.strain_energy(params, &state);
        }
        forces[local] = res.force;
        // arm_i = l_i n, arm_j = -l_j n: arm x F from the one product n x F.
        let nf = D::cross(normal, res.force);
        [
            BodyLoad {
                force: -res.force,
                moment: nf * -li - res.moment,
            },
            BodyLoad {
                force: res.force,
                moment: nf * -lj + res.moment,
            },
        ]
    }
}

/// The whole groups of [`LANES`] bonds of a batch, for [`BondStage::lanes`].
struct Groups<'a, 'p, D: Dim, L: BondLaw<D>> {
    law: &'a L,
    columns: Columns<'a, L::Params>,
    ctx: &'a StageContext<'a, D>,
    batch: Batch,
    part: &'a mut ShardPart<'p, D, L>,
    tally: &'a mut Tally,
    terms: &'a mut [[BodyLoad<D>; 2]],
}

impl<D: Dim, L: BondLaw<D>> LaneJob for Groups<'_, '_, D, L> {
    type Output = ();

    #[inline(always)]
    fn run<T: Simd>(self, t: T) {
        let Groups {
            law,
            columns,
            ctx,
            batch,
            part,
            tally,
            terms,
        } = self;
        BondStage::lanes(t, law, columns, ctx, batch, part, tally, terms)
    }
}

/// Adds each particle's load to the stage buffers (its moment only with `rotation`).
/// Adds a pair's stiffness `s` to its particles `(i, j)`: translational, and rotational with
/// the shear's term k_s l^2 through the lever arms `(l_i, l_j)`.
pub(crate) fn add_pair_stiffness(
    (translational, rotational): (&mut [f64], &mut [f64]),
    (i, j): (usize, usize),
    (li, lj): (f64, f64),
    s: BondStiffness,
) {
    for (a, arm) in [(i, li), (j, lj)] {
        translational[a] += s.translational;
        rotational[a] += s.rotational + s.shear * arm * arm;
    }
}

/// The table's columns a bond's evaluation reads: its parameters and its particles.
struct Columns<'a, P> {
    params: &'a [P],
    pairs: &'a [(u32, u32)],
}

impl<P> Clone for Columns<'_, P> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<P> Copy for Columns<'_, P> {}

/// A shard's share of the columns a bond's evaluation writes: the states and the forces.
type ShardPart<'a, D, L> = (PartOf<'a, D, L>, &'a mut [<D as Dim>::Vector]);
