//! The contact stage: broad phase, contact geometry and a contact law, as one force stage of
//! the calculation cycle.
//!
//! Broad phase (Verlet list over a cell grid): candidate pairs are those within
//! r_i + r_j + skin; the list is rebuilt only when some particle has moved more than half the
//! skin since the last build, so no pair can come into contact unseen. Walls are searched by
//! brute force over particles at the same rebuilds (a handful of walls; meshes use parry's
//! tree). Each step every candidate is tested for overlap, and touching pairs go through the
//! law with their state; a pair that separates loses its state.

use crate::boundary::Boundary;
use crate::filter::{AllPairs, PairFilter};
use crate::kernel::{extrapolation_factor, Deferred, PairKernel};
use crate::law::ContactLaw;
use crate::pairs::PairTable;
use crate::table::ContactTable;
use crate::wall::WallDim;
use crate::wall_pairs::{add_wall_terms, WallPass, WallTerm};
use dem_core::grid::CellGrid;
use dem_core::shards::Shards;
use dem_core::Servo;
use dem_core::{
    positive, ForceBuffers, ForceStage, InputError, Interaction, Particles, Periodic, Renumbering, StageContext,
    StageEnergy, StepError, StiffnessSums, Vector,
};

/// Settings of the contact stage.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactSettings {
    /// Neighbour-list skin as a fraction of the largest radius, > 0 (default 0.2).
    pub skin_fraction: f64,
    /// Largest overlap, as a fraction of the smaller radius, before the run is stopped as an
    /// impact too fast for the time step (default 0.5; must be > 0).
    pub max_overlap_fraction: f64,
    /// Rebuild the neighbour list at every step, moved or not (LAMMPS `neigh_modify check
    /// no`): for measuring the cost of a rebuild; results are the same (default false).
    pub rebuild_every_step: bool,
    /// Keep each contact's force of the last evaluation (default true), for what reads it:
    /// [`ContactTable::contact_forces`], [`crate::measure::average_stress`], the
    /// unbalanced-force ratio, plots and VTK output, which fail with
    /// [`InputError::NotRecorded`] without it. Off, the kernel writes no per-pair force
    /// (in 3D, 24 bytes a candidate pair a step that nothing else reads; see the README's
    /// benchmark section) and the tables hold no force column.
    pub record_forces: bool,
}

impl Default for ContactSettings {
    fn default() -> Self {
        Self {
            skin_fraction: 0.2,
            max_overlap_fraction: 0.5,
            rebuild_every_step: false,
            record_forces: true,
        }
    }
}

impl ContactSettings {
    /// Checks the values.
    pub fn validate(self) -> Result<Self, InputError> {
        positive("skin fraction", self.skin_fraction)?;
        positive("maximum overlap fraction", self.max_overlap_fraction)?;
        Ok(self)
    }
}

/// Touching pairs found by a search: particle pairs `(i, j)`, `i < j`, and `(wall, i)`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TouchingPairs {
    /// Particle-particle pairs.
    pub particles: Vec<(u32, u32)>,
    /// Particle-wall pairs.
    pub walls: Vec<(u32, u32)>,
}

/// Neighbour-list bookkeeping.
#[derive(Clone, Debug, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct NeighbourList<V> {
    #[cfg_attr(feature = "serde", serde(skip))]
    grid: CellGrid,
    reference: Vec<V>,
    /// The particles' revision at the last build.
    revision: u64,
    skin: f64,
    /// A bound on the largest move of a particle since the last build (m).
    drift: f64,
    rebuilds: u64,
    #[cfg_attr(feature = "serde", serde(skip))]
    scratch: Vec<(u32, u32)>,
}

impl<V: Vector> NeighbourList<V> {
    /// True when some particle may have moved more than half the skin since the last build.
    /// `moved` bounds the motion since the last call (see [`StageContext::moved`]); while the
    /// bounds add up to less than half the skin no position is read.
    fn needs_rebuild(&mut self, position: &[V], revision: u64, periodic: &Periodic, moved: f64) -> bool {
        if self.reference.len() != position.len() || self.revision != revision {
            return true;
        }
        self.drift += moved;
        if self.drift <= 0.5 * self.skin {
            return false;
        }
        let wrapped = periodic.is_periodic();
        let moved2 = |(x, r): (&V, &V)| {
            let d = *x - *r;
            let d = if wrapped { periodic.minimum_image(d) } else { d };
            d.norm_squared()
        };
        let largest = largest_of(position, &self.reference, moved2);
        if largest > 0.25 * self.skin * self.skin {
            return true;
        }
        self.drift = largest.sqrt();
        false
    }
}

/// The largest `f(x, r)` over paired entries of `a` and `b` (0 when empty), on rayon's threads
/// for long columns.
fn largest_of<V: Vector>(a: &[V], b: &[V], f: impl Fn((&V, &V)) -> f64 + Sync + Send) -> f64 {
    #[cfg(feature = "parallel")]
    if rayon::current_num_threads() > 1 && a.len() >= 4096 {
        use rayon::prelude::*;
        return a.par_iter().zip(b).map(f).reduce(|| 0.0, f64::max);
    }
    a.iter().zip(b).map(f).fold(0.0, f64::max)
}

/// The particle-particle contacts of one force evaluation (see [`crate::kernel`]): on
/// rayon's threads when there are several (feature `parallel`), with the same bits, and
/// `beside` alongside ([`PairKernel::run`]); the periodicity and the energy account are
/// compile-time branches of the kernel.
#[allow(clippy::too_many_arguments)]
fn particle_pairs<D: dem_core::Dim, L: ContactLaw<D>, R: Send>(
    kernel: &PairKernel<'_, D, L>,
    table: &mut ContactTable<L::State, D::Vector>,
    shards: &Shards,
    deferred: &mut Deferred<D>,
    ctx: &StageContext<'_, D>,
    out: &mut ForceBuffers<D>,
    energy: &mut StageEnergy,
    beside: impl FnOnce() -> R + Send,
) -> Result<R, StepError> {
    let zero = ctx.zero_forces;
    match (kernel.periodic.is_periodic(), ctx.track_energy) {
        (false, false) => kernel.run::<false, false, R>(table, shards, deferred, out, zero, energy, beside),
        (false, true) => kernel.run::<false, true, R>(table, shards, deferred, out, zero, energy, beside),
        (true, false) => kernel.run::<true, false, R>(table, shards, deferred, out, zero, energy, beside),
        (true, true) => kernel.run::<true, true, R>(table, shards, deferred, out, zero, energy, beside),
    }
}

/// Particle-particle and particle-wall contacts under one law, on the pairs that the filter
/// `F` leaves to it (by default all of them, [`AllPairs`]; see [`crate::filter`]).
///
/// With the `serde` feature the stage is saved (restart files) when its law, the law's
/// parameters and state, and the filter are serializable; a law without serde's traits runs
/// all the same, unsaved.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        serialize = "L: serde::Serialize, L::Params: serde::Serialize, L::State: serde::Serialize, F: serde::Serialize",
        deserialize = "L: serde::Deserialize<'de>, L::Params: serde::Deserialize<'de>, \
                       L::State: serde::Deserialize<'de>, F: serde::Deserialize<'de>"
    ))
)]
pub struct ContactStage<D: WallDim, L: ContactLaw<D>, F: PairFilter<D> = AllPairs> {
    law: L,
    filter: F,
    params: PairTable<L::Params>,
    walls: Vec<Boundary<D>>,
    /// Each wall's pivot and orientation at the last rebuild, and the largest distance from its
    /// pivot to a particle's far side then (to bound how far a turn moves its surface).
    wall_reference: Vec<(D::Vector, D::Rotation, f64)>,
    /// Time the walls have been moved to (one step ahead of the last force evaluation), and
    /// the time of that evaluation.
    walls_time: Option<f64>,
    last_evaluation: Option<f64>,
    settings: ContactSettings,
    list: NeighbourList<D::Vector>,
    particle_contacts: ContactTable<L::State, D::Vector>,
    wall_contacts: ContactTable<L::State, D::Vector>,
    energy: StageEnergy,
    /// The kernel's shard index of the pairs, and what its crossing pairs set aside.
    #[cfg_attr(feature = "serde", serde(skip))]
    shards: Shards,
    #[cfg_attr(feature = "serde", serde(skip))]
    deferred: Deferred<D>,
    /// What each wall contact puts on its particle and wall, between the two wall passes.
    #[cfg_attr(feature = "serde", serde(skip))]
    wall_terms: Vec<Option<WallTerm<D>>>,
}

impl<D: WallDim, L: ContactLaw<D> + Clone, F: PairFilter<D> + Clone> Clone for ContactStage<D, L, F>
where
    L::State: Clone,
{
    fn clone(&self) -> Self {
        Self {
            law: self.law.clone(),
            filter: self.filter.clone(),
            params: self.params.clone(),
            walls: self.walls.clone(),
            wall_reference: self.wall_reference.clone(),
            walls_time: self.walls_time,
            last_evaluation: self.last_evaluation,
            settings: self.settings,
            list: self.list.clone(),
            particle_contacts: self.particle_contacts.clone(),
            wall_contacts: self.wall_contacts.clone(),
            energy: self.energy,
            shards: self.shards.clone(),
            deferred: self.deferred.clone(),
            wall_terms: self.wall_terms.clone(),
        }
    }
}

impl<D: WallDim, L: ContactLaw<D>, F: PairFilter<D>> std::fmt::Debug for ContactStage<D, L, F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ContactStage")
            .field("walls", &self.walls.len())
            .field("candidates", &self.particle_contacts.pairs.len())
            .field("rebuilds", &self.list.rebuilds)
            .finish()
    }
}

impl<D: WallDim, L: ContactLaw<D>> ContactStage<D, L> {
    /// A stage with `law` and the parameters of every material pair, on every pair.
    pub fn new(law: L, params: PairTable<L::Params>) -> Self {
        Self::with_filter(law, params, AllPairs)
    }
}

impl<D: WallDim, L: ContactLaw<D>, F: PairFilter<D>> ContactStage<D, L, F> {
    /// A stage with `law` and the parameters of every material pair, on the pairs `filter`
    /// leaves to it.
    pub fn with_filter(law: L, params: PairTable<L::Params>, filter: F) -> Self {
        Self {
            law,
            filter,
            params,
            walls: Vec::new(),
            wall_reference: Vec::new(),
            walls_time: None,
            last_evaluation: None,
            settings: ContactSettings::default(),
            list: NeighbourList::default(),
            particle_contacts: ContactTable::new(),
            wall_contacts: ContactTable::new(),
            energy: StageEnergy::default(),
            shards: Shards::default(),
            deferred: Deferred::default(),
            wall_terms: Vec::new(),
        }
    }

    /// Replaces the settings.
    pub fn with_settings(mut self, s: ContactSettings) -> Result<Self, InputError> {
        self.set_settings(s)?;
        Ok(self)
    }

    /// Replaces the settings of a stage in use (the next step rebuilds the neighbour list;
    /// forces whose record starts are readable after it).
    pub fn set_settings(&mut self, s: ContactSettings) -> Result<(), InputError> {
        self.settings = s.validate()?;
        self.particle_contacts.record_forces(s.record_forces);
        self.wall_contacts.record_forces(s.record_forces);
        self.list.reference.clear();
        Ok(())
    }

    /// Adds a fixed wall of material `material`, turning (if set moving) about the origin;
    /// returns its index.
    pub fn add_wall(&mut self, wall: D::Wall, material: u32) -> Result<usize, InputError> {
        self.add_wall_with_pivot(wall, material, D::Vector::ZERO)
    }

    /// Adds a fixed wall that turns about `pivot` when given an angular velocity.
    pub fn add_wall_with_pivot(&mut self, wall: D::Wall, material: u32, pivot: D::Vector) -> Result<usize, InputError> {
        self.params.check(material)?;
        dem_core::finite_vector("wall pivot", pivot)?;
        self.walls.push(Boundary::new(wall, material, pivot));
        self.list.reference.clear(); // force a rebuild
        Ok(self.walls.len() - 1)
    }

    /// The walls, with their pose, motion and the load on them.
    pub fn walls(&self) -> &[Boundary<D>] {
        &self.walls
    }

    /// Wall `index`.
    pub fn wall(&self, index: usize) -> Result<&Boundary<D>, InputError> {
        self.walls.get(index).ok_or(InputError::InvalidShape {
            what: "wall index",
            detail: format!("{index} out of range ({} walls)", self.walls.len()),
        })
    }

    fn wall_mut(&mut self, index: usize) -> Result<&mut Boundary<D>, InputError> {
        let n = self.walls.len();
        self.walls.get_mut(index).ok_or(InputError::InvalidShape {
            what: "wall index",
            detail: format!("{index} out of range ({n} walls)"),
        })
    }

    /// Moves wall `index` with linear velocity `v` (m/s) and angular velocity `w` (rad/s)
    /// about its pivot from the next step on. A servo on it is removed.
    pub fn set_wall_velocity(&mut self, index: usize, v: D::Vector, w: D::Angular) -> Result<(), InputError> {
        let wall = self.wall_mut(index)?;
        let mut moved = wall.clone();
        moved.set_motion(v, w)?;
        moved.set_servo(None)?;
        *wall = moved;
        Ok(())
    }

    /// Puts wall `index` under servo control (see [`crate::boundary`]), or releases it with
    /// `None` (it then keeps its last velocity).
    pub fn set_wall_servo(&mut self, index: usize, servo: Option<Servo<D>>) -> Result<(), InputError> {
        let wall = self.wall_mut(index)?;
        let mut moved = wall.clone();
        moved.set_servo(servo)?;
        moved.set_motion(moved.velocity(), D::Angular::ZERO)?;
        *wall = moved;
        Ok(())
    }

    /// Removes wall `index` (a hopper's gate opening): its contacts end, and walls after it
    /// move down one index.
    pub fn remove_wall(&mut self, index: usize) -> Result<(), InputError> {
        self.wall(index)?;
        self.walls.remove(index);
        if index < self.wall_reference.len() {
            self.wall_reference.remove(index);
        }
        let w = index as u32;
        self.wall_contacts
            .retain_map(|(wall, p)| (wall != w).then_some((if wall > w { wall - 1 } else { wall }, p)));
        Ok(())
    }

    /// True when a wall moved more than half the skin since the last rebuild.
    fn walls_need_rebuild(&self) -> bool {
        let limit = 0.5 * self.list.skin;
        self.walls
            .iter()
            .zip(&self.wall_reference)
            .any(|(w, &(pivot, rot, reach))| {
                w.is_moving() && (w.pivot() - pivot).norm() + D::angle_between(rot, w.rotation()) * reach > limit
            })
    }
    /// Particle-particle candidates and states.
    pub fn particle_contacts(&self) -> &ContactTable<L::State, D::Vector> {
        &self.particle_contacts
    }
    /// Particle-wall candidates (wall, particle) and states.
    pub fn wall_contacts(&self) -> &ContactTable<L::State, D::Vector> {
        &self.wall_contacts
    }
    /// Number of neighbour-list builds so far.
    pub fn rebuilds(&self) -> u64 {
        self.list.rebuilds
    }
    /// The law.
    pub fn law(&self) -> &L {
        &self.law
    }
    /// The pair filter.
    pub fn filter(&self) -> &F {
        &self.filter
    }
    /// The pair filter, to change what it claims: the next evaluation builds the neighbour
    /// list anew, asking it again (claimed pairs lose their contact state). A released pair
    /// that overlaps stores energy no work supplied: rebase the ledger
    /// ([`dem_core::World::rebase_energy`]) or the growth guard may stop the run.
    pub fn filter_mut(&mut self) -> &mut F {
        self.list.reference.clear();
        &mut self.filter
    }
    /// The parameter table.
    pub fn params(&self) -> &PairTable<L::Params> {
        &self.params
    }

    /// Replaces the parameter table (e.g. friction switched on after compaction); it must
    /// cover the materials of the walls (particles are checked at the next rebuild). Contact
    /// states are kept.
    pub fn set_params(&mut self, params: PairTable<L::Params>) -> Result<(), InputError> {
        for w in &self.walls {
            params.check(w.material())?;
        }
        self.params = params;
        self.list.reference.clear(); // rebuild, which checks the particles' materials
        Ok(())
    }

    fn rebuild(&mut self, p: &Particles<D>) -> Result<(), StepError> {
        for &m in p.material() {
            self.params.check(m)?;
        }
        let rmax = p.max_radius();
        let skin = self.settings.skin_fraction * rmax;
        self.list.skin = skin;
        let x = p.position();
        if !x.is_empty() && rmax > 0.0 {
            self.list.grid.build(x, 2.0 * rmax + skin, p.periodic())?;
        }
        let mut scratch = std::mem::take(&mut self.list.scratch);
        let r = p.radius();
        if rmax > 0.0 {
            self.list.grid.pairs_within(x, r, skin, &mut scratch);
        } else {
            scratch.clear(); // point bodies only
        }
        // Point bodies (radius 0) have no shape to touch: a scan at each build.
        if r.contains(&0.0) {
            scratch.retain(|&(i, j)| r[i as usize] > 0.0 && r[j as usize] > 0.0);
        }
        if F::ACTIVE {
            scratch.retain(|&(i, j)| !self.filter.claims(p, i as usize, j as usize));
        }
        self.particle_contacts.replace_pairs(&scratch);
        scratch.clear();
        self.wall_reference.clear();
        for (w, wall) in self.walls.iter().enumerate() {
            let mut reach: f64 = 0.0;
            for (i, (&xi, &ri)) in x.iter().zip(p.radius()).enumerate() {
                if let Some((d, _, _)) = wall.nearest(xi) {
                    if ri > 0.0 && d <= ri + skin && !(F::ACTIVE && self.filter.claims_wall(p, w, i)) {
                        scratch.push((w as u32, i as u32));
                    }
                }
                reach = reach.max((xi - wall.pivot()).norm() + ri);
            }
            self.wall_reference.push((wall.pivot(), wall.rotation(), reach));
        }
        self.wall_contacts.replace_pairs(&scratch);
        self.list.scratch = scratch;
        self.list.reference.clear();
        self.list.reference.extend_from_slice(x);
        self.list.revision = p.revision();
        self.list.drift = 0.0;
        self.list.rebuilds += 1;
        Ok(())
    }

    /// Contacts found by testing every pair and every wall against every particle: the
    /// reference for the neighbour list (touching pairs `(i, j)` and `(wall, i)` that the
    /// filter leaves to the stage).
    pub fn brute_force_contacts(&self, p: &Particles<D>) -> TouchingPairs {
        let mut pp = Vec::new();
        dem_core::grid::pairs_within_brute_force(p.position(), p.radius(), 0.0, p.periodic(), &mut pp);
        pp.retain(|&(i, j)| {
            let (i, j) = (i as usize, j as usize);
            let r = p.radius()[i] + p.radius()[j];
            p.radius()[i].min(p.radius()[j]) > 0.0
                && p.separation(i, j).norm_squared() < r * r
                && !self.filter.claims(p, i, j)
        });
        let mut pw = Vec::new();
        for (w, wall) in self.walls.iter().enumerate() {
            for i in 0..p.len() {
                if let Some((d, _, _)) = wall.nearest(p.position()[i]) {
                    if d < p.radius()[i] && !self.filter.claims_wall(p, w, i) {
                        pw.push((w as u32, i as u32));
                    }
                }
            }
        }
        TouchingPairs {
            particles: pp,
            walls: pw,
        }
    }
}

/// `contact<2d, linear>`, and `contact<2d, linear, name>` with a filter other than
/// [`AllPairs`].
impl<D: WallDim, L: ContactLaw<D> + dem_core::FormatName, F: PairFilter<D> + dem_core::FormatName> dem_core::FormatName
    for ContactStage<D, L, F>
{
    fn format_name() -> String {
        let (d, l) = (D::format_name(), L::format_name());
        if F::ACTIVE {
            format!("contact<{d}, {l}, {}>", F::format_name())
        } else {
            format!("contact<{d}, {l}>")
        }
    }
}

impl<D: WallDim, L: ContactLaw<D>, F: PairFilter<D>> ContactStage<D, L, F> {
    /// Whether any material pair's law reads the velocity at t (a dashpot).
    fn uses_velocity_at_t(&self) -> bool {
        self.params.entries().iter().any(|q| self.law.uses_velocity_at_t(q))
    }

    /// Adds to body `a` (of radius `arm`) the stiffness and dashpots of one contact at
    /// (overlap, effective radius, effective mass): k_n + k_s and c_n + c_s on translation,
    /// (k_s + c_s) arm^2 and the law's own rolling stiffness on rotation.
    fn add_contact_stiffness(
        &self,
        sums: &mut StiffnessSums,
        params: &L::Params,
        (overlap, radius, mass): (f64, f64, f64),
        (a, arm): (usize, f64),
    ) {
        let k = self.law.stiffness(params, overlap, radius);
        let cn = self.law.normal_damping(params, mass, overlap, radius);
        let cs = self.law.shear_damping(params, mass, overlap, radius);
        sums.translational[a] += k.normal + k.shear;
        sums.rotational[a] += k.shear * arm * arm + k.rolling;
        sums.damping[a] += cn + cs;
        sums.rotational_damping[a] += cs * arm * arm;
    }
}

impl<D: WallDim, L: ContactLaw<D>, F: PairFilter<D>> ForceStage<D> for ContactStage<D, L, F> {
    fn accumulate(&mut self, ctx: &StageContext<'_, D>, out: &mut ForceBuffers<D>) -> Result<(), StepError> {
        let p = ctx.particles;
        // The walls were moved to this time at the end of the last evaluation; an evaluation at
        // another time (a repeated one, after the integrator restarts) moves them there.
        if let Some(tw) = self.walls_time.filter(|&tw| tw != ctx.time) {
            for wall in &mut self.walls {
                wall.advance(ctx.time - tw);
            }
        }
        if self.settings.rebuild_every_step
            || self
                .list
                .needs_rebuild(p.position(), p.revision(), p.periodic(), ctx.moved)
            || self.walls_need_rebuild()
        {
            self.rebuild(p)?;
        }
        for wall in &mut self.walls {
            wall.force = D::Vector::ZERO;
            wall.moment = D::Angular::ZERO;
            wall.normal_stiffness = 0.0;
            wall.normal_damping = 0.0;
        }
        self.energy.strain = 0.0;
        let build = (self.list.rebuilds, p.len());
        if self.shards.built_for != Some(build) {
            let pairs = &self.particle_contacts.pairs;
            self.shards
                .build(pairs.len(), |k| [pairs[k].0, pairs[k].1], p.len(), build)?;
        }
        // Laws that read the velocity at t extrapolate it from each pair's last one.
        let predict = self.uses_velocity_at_t();
        self.particle_contacts.keep_velocities(predict);
        self.wall_contacts.keep_velocities(predict);
        let kernel = PairKernel {
            law: &self.law,
            params: &self.params,
            settings: &self.settings,
            particles: p,
            periodic: *p.periodic(),
            rotation: ctx.rotation,
            dt: ctx.dt,
            step: ctx.step,
            simd: ctx.lanes,
            extrapolation: predict.then(|| extrapolation_factor(ctx.step)),
        };
        let walls = WallPass {
            law: &self.law,
            params: &self.params,
            settings: &self.settings,
            extrapolation: kernel.extrapolation,
        };
        // The wall contacts' first pass touches nothing the kernel does: it runs alongside.
        let walls_first_pass = || walls.evaluate(ctx, &self.walls, &mut self.wall_contacts, &mut self.wall_terms);
        let (table, shards, deferred) = (&mut self.particle_contacts, &self.shards, &mut self.deferred);
        particle_pairs(
            &kernel,
            table,
            shards,
            deferred,
            ctx,
            out,
            &mut self.energy,
            walls_first_pass,
        )??;
        let (rotation, track, dt) = (ctx.rotation, ctx.track_energy, ctx.dt);
        add_wall_terms(
            &self.wall_contacts.pairs,
            &self.wall_terms,
            p.position(),
            &mut self.walls,
            (rotation, track),
            out,
            &mut self.energy,
        );
        // Book the walls' work over the step that led here, set the servos, and move the walls
        // to the end of the coming step, where the particles will be.
        let since = self.last_evaluation.map(|t| ctx.time - t);
        for wall in &mut self.walls {
            if let (true, Some(interval)) = (track, since) {
                self.energy.boundary_work += wall.step_work(interval);
            }
            wall.update_servo(dt);
            wall.begin_step();
            wall.advance(dt);
        }
        self.particle_contacts.evaluated();
        self.wall_contacts.evaluated();
        self.last_evaluation = Some(ctx.time);
        self.walls_time = Some(ctx.time + dt);
        Ok(())
    }

    fn add_stiffness(&mut self, p: &Particles<D>, sums: &mut StiffnessSums) {
        // A rebuild fails only on an unknown material id: the next `accumulate` reports it,
        // and no stiffness can be looked up for it here.
        let stale = self
            .list
            .needs_rebuild(p.position(), p.revision(), p.periodic(), f64::INFINITY);
        if stale && self.rebuild(p).is_err() {
            return;
        }
        let (x, r, m, mat) = (p.position(), p.radius(), p.mass(), p.material());
        let n = p.len();
        for &(i, j) in &self.particle_contacts.pairs {
            let (i, j) = (i as usize, j as usize);
            if i >= n || j >= n {
                continue;
            }
            let reach = r[i] + r[j];
            let overlap = reach - p.separation(i, j).norm();
            if overlap <= 0.0 {
                continue;
            }
            let contact = (overlap, r[i] * r[j] / reach, m[i] * m[j] / (m[i] + m[j]));
            let params = self.params.get(mat[i], mat[j]);
            self.add_contact_stiffness(sums, params, contact, (i, r[i]));
            self.add_contact_stiffness(sums, params, contact, (j, r[j]));
        }
        for &(w, i) in &self.wall_contacts.pairs {
            let (w, i) = (w as usize, i as usize);
            if i >= n {
                continue;
            }
            if let Some((d, _, _)) = self.walls[w].nearest(x[i]) {
                if d < r[i] {
                    let params = self.params.get(self.walls[w].material(), mat[i]);
                    self.add_contact_stiffness(sums, params, (r[i] - d, r[i], m[i]), (i, r[i]));
                }
            }
        }
        // A particle with no stiffness yet may touch something within the next steps: count one
        // prospective contact with its own material, so that an estimate exists.
        for i in 0..n {
            if sums.translational[i] == 0.0 && r[i] > 0.0 {
                let params = self.params.get(mat[i], mat[i]);
                self.add_contact_stiffness(sums, params, (0.0, 0.5 * r[i], 0.5 * m[i]), (i, r[i]));
            }
        }
    }

    fn energy(&self) -> StageEnergy {
        self.energy
    }

    /// Particle pairs in contact (point on the line of centres at r_i - delta/2 from the
    /// first), then particle-wall contacts (the wall first, point r - delta/2 from the
    /// particle's centre along the wall's normal).
    fn interactions(&self, p: &Particles<D>, each: &mut dyn FnMut(Interaction<D>)) -> Result<(), InputError> {
        let (x, r) = (p.position(), p.radius());
        for ((i, j), force) in self.particle_contacts.contact_forces()? {
            let (i, j) = (i as usize, j as usize);
            let d = p.separation(i, j);
            let dist = d.norm();
            if dist == 0.0 {
                continue;
            }
            let normal = d * (1.0 / dist);
            let overlap = r[i] + r[j] - dist;
            each(Interaction {
                first: Some(i),
                second: j,
                point: x[i] + normal * (r[i] - 0.5 * overlap),
                normal,
                force,
            });
        }
        for ((w, i), force) in self.wall_contacts.contact_forces()? {
            let i = i as usize;
            if let Some((dist, _, normal)) = self.walls[w as usize].nearest(x[i]) {
                each(Interaction {
                    first: None,
                    second: i,
                    point: x[i] - normal * (r[i] - 0.5 * (r[i] - dist)),
                    normal,
                    force,
                });
            }
        }
        Ok(())
    }

    fn force_magnitude_sum(&self) -> Result<f64, InputError> {
        let pairs = self.particle_contacts.contact_forces()?.map(|(_, f)| 2.0 * f.norm());
        let walls = self.wall_contacts.contact_forces()?.map(|(_, f)| f.norm());
        Ok(pairs.chain(walls).sum())
    }

    /// Yes: the kernel's shards cover every particle, and each zeroes its particles' sums a
    /// stretch at a time just before its pairs first add to them (the rest at its end).
    fn zeroes_forces(&self) -> bool {
        true
    }

    fn can_renumber(&self) -> bool {
        self.law.can_exchange_bodies()
    }

    /// Moves the contact tables to the new indices (a pair whose order reverses has its
    /// state turned by [`ContactLaw::exchange_bodies`]). The renumbered particles carry a new
    /// revision, so the candidates are searched again at the next evaluation, the states
    /// carried over as at any rebuild.
    fn renumber(&mut self, map: &Renumbering) {
        let law = &self.law;
        self.particle_contacts.renumber(
            |(i, j)| {
                let (a, b) = (map.new_index(i), map.new_index(j));
                ((a.min(b), a.max(b)), a > b)
            },
            |state, force| {
                law.exchange_bodies(state);
                // 0 - f, not -1 f: a pair apart keeps +0, as a record begun afresh has it.
                *force = D::Vector::ZERO - *force;
            },
        );
        self.wall_contacts
            .renumber(|(w, i)| ((w, map.new_index(i)), false), |_, _| {});
    }

    fn check_consistency(&self, p: &Particles<D>) -> Result<(), InputError> {
        let n = p.len();
        self.particle_contacts.check_consistency(n, n)?;
        self.wall_contacts.check_consistency(self.walls.len(), n)?;
        for w in &self.walls {
            self.params.check(w.material())?;
        }
        if self.params.entries().len() != self.params.materials() * self.params.materials() {
            return Err(InputError::InvalidShape {
                what: "parameter table",
                detail: format!(
                    "{} entries for {} materials",
                    self.params.entries().len(),
                    self.params.materials()
                ),
            });
        }
        if !self.wall_reference.is_empty() && self.wall_reference.len() != self.walls.len() {
            return Err(InputError::InvalidShape {
                what: "contact stage",
                detail: format!(
                    "{} wall references for {} walls",
                    self.wall_reference.len(),
                    self.walls.len()
                ),
            });
        }
        self.settings.validate()?;
        for table in [&self.particle_contacts, &self.wall_contacts] {
            if table.records() != self.settings.record_forces {
                return Err(InputError::InvalidShape {
                    what: "contact stage",
                    detail: format!(
                        "record_forces is {} but a contact table has {}",
                        self.settings.record_forces,
                        if table.records() { "a force column" } else { "none" }
                    ),
                });
            }
        }
        Ok(())
    }
}
