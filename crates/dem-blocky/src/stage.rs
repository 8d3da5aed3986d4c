//! The block stage: rigid blocks in the calculation cycle (Cundall 1988; UDEC, *Theory and
//! Background*, sec. 1.2), a [`ForceStage`] beside dem-contact's, so that blocks move by
//! dem-core's integrator with its damping, automatic time step, guard and energy ledger.
//!
//! Each evaluation places every block where its body is, finds the sub-contacts and the
//! joint states they carry ([`crate::sub_contacts`]: the features searched every half a skin
//! of motion, tested exactly by [`crate::corner_contact`]), and updates each by the joint
//! law:
//!
//! - the increments passed to the law are the change of the closure -g since the last
//!   evaluation (the geometric overlap, so that the normal stress never drifts from it) and
//!   the relative shear displacement (v_o + w_o x r_o - v_b - w_b x r_b) . t dt at the
//!   contact point, t = n rotated by +90 degrees;
//! - a sub-contact takes a joint state when its gap first closes (to within round-off: blocks
//!   cut from one region start touching), and keeps it while the gap stays below the
//!   tolerance (the law sees it open and close again);
//! - the force on the corner's block is L (sigma_n n - tau t), the other block taking its
//!   opposite, with moments about each centroid (2D: per unit thickness).
//!
//! The stiffness each sub-contact puts on its two blocks, (k_n + k_s) L, and (k_n + k_s) L
//! |r|^2 in rotation, enters the time step; sub-contacts within the tolerance but not yet
//! closed are counted too (those of the last evaluation, or where the blocks start before
//! the first), and a block without any counts those it would have landing flat on its
//! longest edge, (k_n + k_s) l_max, times its reach squared in rotation. The strain energy
//! is the sum of L times the law's energy per area, the friction energy the sum of L times
//! what slip dissipated. An overlap beyond half the rounding length stops the run (the
//! corner might pass the edge unseen), and so does a loaded sub-contact that is lost (not
//! found again, no sub-contact of its blocks left near it).

use crate::block::{Block, Placed};
use crate::joint_law::BlockJointLaw;
use crate::sub_contacts::{Failure, SubContacts, TOUCHING};
use crate::{BlockError, Polygon};
use dem_core::{
    positive, BodyLoad, Drive, Fixity, ForceBuffers, ForceStage, InputError, Interaction, Particles, Servo,
    StageContext, StageEnergy, StepError, StiffnessSums, World, D2,
};
use glam::DVec2;

pub use crate::sub_contacts::SubContact;

/// The block stage with the joint law `L`, one joint for every contact. See the module docs.
/// In a restart file it keeps its blocks, sub-contacts and energy; its search is made anew
/// at the first evaluation after loading (and finds the same sub-contacts).
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        serialize = "L: serde::Serialize, L::Params: serde::Serialize, L::State: serde::Serialize",
        deserialize = "L: serde::Deserialize<'de>, L::Params: serde::Deserialize<'de>, L::State: serde::Deserialize<'de>"
    ))
)]
pub struct BlockStage<L: BlockJointLaw> {
    law: L,
    joint: L::Params,
    tolerance: f64,
    blocks: Vec<Block>,
    contacts: SubContacts<L::State>,
    friction: f64,
    tractions: Vec<Traction>,
    servos: Vec<(usize, Servo<D2>)>,
    /// Whether the contacts are an evaluation's (or only found where the blocks start).
    evaluated: bool,
    // Scratch, kept to spare allocations.
    #[cfg_attr(feature = "serde", serde(skip))]
    placed: Vec<Placed>,
    #[cfg_attr(feature = "serde", serde(skip))]
    bodies: Vec<usize>,
    #[cfg_attr(feature = "serde", serde(skip))]
    loads: Vec<BodyLoad<D2>>,
    #[cfg_attr(feature = "serde", serde(skip))]
    touching: Vec<bool>,
}

/// Blocks placed per task.
const PLACED_RUN: usize = 2048;

impl<L: BlockJointLaw + dem_core::FormatName> dem_core::FormatName for BlockStage<L> {
    /// `blocks<coulomb-slip>`.
    fn format_name() -> String {
        format!("blocks<{}>", L::format_name())
    }
}

/// A stress boundary on one face of a block: the stress on the face's edge, times the edge's
/// length, acting at its middle (2D: per unit thickness), applied to the block's body as the
/// world's applied force and moment ([`BlockStage::apply_tractions`]), whose work the energy
/// ledger books.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Traction {
    /// The block.
    pub block: usize,
    /// Its edge (from vertex `edge` to the next).
    pub edge: usize,
    /// The stress: `pressure` (Pa) against the face, along its inward normal, plus `fixed`
    /// (Pa), a stress of fixed direction in the world.
    pub pressure: f64,
    /// See `pressure`.
    pub fixed: DVec2,
}

impl<L: BlockJointLaw> BlockStage<L> {
    /// A stage with no blocks yet, its contacts by `law` with the joint `joint`, found within
    /// the contact `tolerance` (m, > 0: gaps below it are tracked). A dilatant joint parts
    /// its sides while it carries load (its state holds the closure): the tolerance must
    /// exceed the largest dilation to come, or the run stops where a loaded sub-contact is
    /// lost. Refused for a joint the law refuses or a tolerance that is not positive.
    pub fn new(law: L, joint: L::Params, tolerance: f64) -> Result<Self, BlockError> {
        law.validate(&joint)?;
        positive("block contact tolerance (m)", tolerance)?;
        Ok(Self {
            law,
            joint,
            tolerance,
            blocks: vec![],
            contacts: SubContacts::default(),
            friction: 0.0,
            tractions: vec![],
            servos: vec![],
            evaluated: false,
            placed: vec![],
            bodies: vec![],
            loads: vec![],
            touching: vec![],
        })
    }

    /// Adds a rigid block of `outline` (convex, world coordinates) and `density` (kg/m^3),
    /// its corners rounded at `rounding` (m), as a new body of `world` ([`Block::add`]);
    /// returns the block's index in the stage.
    pub fn add_block(
        &mut self,
        world: &mut World<D2>,
        outline: &Polygon,
        density: f64,
        rounding: f64,
    ) -> Result<usize, BlockError> {
        self.blocks.push(Block::add(world, outline, density, rounding)?);
        Ok(self.blocks.len() - 1)
    }

    /// Adds a rigid block for each of `outlines` ([`Self::add_block`]), all checked before
    /// any is added: refused, with the world and the stage untouched, naming the first
    /// outline that is refused and why. Returns the new blocks' indices.
    pub fn add_blocks(
        &mut self,
        world: &mut World<D2>,
        outlines: &[Polygon],
        density: f64,
        rounding: f64,
    ) -> Result<std::ops::Range<usize>, BlockError> {
        let prepared = outlines
            .iter()
            .enumerate()
            .map(|(k, o)| {
                Block::prepare(o, density, rounding).map_err(|e| BlockError::Outline {
                    outline: k,
                    source: Box::new(e),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let first = self.blocks.len();
        let bodies = world.add_particles(prepared.iter().map(|p| p.1))?;
        for ((mut block, _), body) in prepared.into_iter().zip(bodies) {
            block.set_body(body);
            self.blocks.push(block);
        }
        Ok(first..self.blocks.len())
    }

    /// Puts a stress boundary on edge `edge` of block `block`: `pressure` (Pa, pushing on
    /// the face along its inward normal) and `fixed` (Pa, of fixed direction), applied by
    /// [`Self::apply_tractions`]. Refused for a block or an edge the stage does not have, or a
    /// stress that is not finite.
    pub fn add_traction(&mut self, block: usize, edge: usize, pressure: f64, fixed: DVec2) -> Result<(), BlockError> {
        if !self.has_edge(block, edge) {
            return Err(BlockError::Input(InputError::Stage {
                stage: "blocks",
                item: format!("traction on edge {edge} of block {block}"),
                problem: format!("there are {} blocks, or the block has fewer edges", self.blocks.len()),
            }));
        }
        dem_core::finite("traction pressure (Pa)", pressure)?;
        dem_core::finite_vector("traction stress (Pa)", fixed)?;
        self.tractions.push(Traction {
            block,
            edge,
            pressure,
            fixed,
        });
        Ok(())
    }

    /// Whether the stage has block `block` and it has edge `edge`.
    fn has_edge(&self, block: usize, edge: usize) -> bool {
        self.blocks
            .get(block)
            .is_some_and(|b| edge < b.outline().polygon().vertices().len())
    }

    /// The stress boundaries.
    pub fn tractions(&self) -> &[Traction] {
        &self.tractions
    }

    /// Sets the applied force and moment of every block under a stress boundary to the sum of
    /// its tractions at the face where the block is now (the force of each at its edge's
    /// middle): the world's integrator then applies them, and the ledger books their work, as
    /// for any applied load. They stay as set while the block turns: call again to follow a
    /// face that turns far (a pressure then stays normal to it).
    pub fn apply_tractions(&self, world: &mut World<D2>) -> Result<(), BlockError> {
        let p = world.particles();
        let mut loads: Vec<(usize, DVec2, f64)> = vec![];
        for t in &self.tractions {
            let block = &self.blocks[t.block];
            let b = block.body();
            let (x, turn) = (p.position()[b], p.rotation()[b]);
            let vertices: Vec<DVec2> = block.vertices_at(x, turn).collect();
            let (a, c) = (vertices[t.edge], vertices[(t.edge + 1) % vertices.len()]);
            let along = c - a;
            let inward = -DVec2::new(along.y, -along.x) / along.length();
            let force = (t.fixed + t.pressure * inward) * along.length();
            let moment = (0.5 * (a + c) - x).perp_dot(force);
            match loads.iter_mut().find(|l| l.0 == b) {
                Some(l) => {
                    l.1 += force;
                    l.2 += moment;
                }
                None => loads.push((b, force, moment)),
            }
        }
        for (b, force, moment) in loads {
            world.set_applied_force(b, force)?;
            world.set_applied_moment(b, moment)?;
        }
        Ok(())
    }

    /// Fixes block `block`'s body (a base, a boundary block). Refused for a block the
    /// stage does not hold.
    pub fn fix_block(&self, world: &mut World<D2>, block: usize) -> Result<(), BlockError> {
        let b = self.blocks.get(block).ok_or_else(|| {
            BlockError::Input(InputError::Stage {
                stage: "blocks",
                item: format!("block {block}"),
                problem: format!("there are {} blocks", self.blocks.len()),
            })
        })?;
        Ok(world.set_fixity(b.body(), Fixity::all::<D2>())?)
    }

    /// Moves block `block` under `servo` ([`dem_core::Servo`], PFC's wall servo): its body is
    /// fixed (it neither turns nor moves but by the servo), and from the next step on its
    /// velocity along the servo's direction follows the error of the compressive stress the
    /// other blocks put on it, -F . d / A, k_n the summed k_n L of its closed sub-contacts.
    /// Refused, with nothing changed, for a block the stage does not hold or a servo out of
    /// range.
    pub fn add_servo(&mut self, world: &mut World<D2>, block: usize, servo: Servo<D2>) -> Result<(), BlockError> {
        let servo = servo.validate()?;
        self.fix_block(world, block)?;
        self.servos.push((block, servo));
        Ok(())
    }

    /// The servo-controlled blocks, with their servos.
    pub fn servos(&self) -> &[(usize, Servo<D2>)] {
        &self.servos
    }

    /// The compressive stress the other blocks put on servo `servo` at the last evaluation
    /// (Pa), -F . d / A.
    pub fn servo_stress(&self, servo: usize) -> Option<f64> {
        let &(block, s) = self.servos.get(servo)?;
        let force = self
            .loads
            .get(self.blocks[block].body())
            .map_or(DVec2::ZERO, |l| l.force);
        Some(s.stress(force))
    }

    /// The blocks.
    pub fn blocks(&self) -> &[Block] {
        &self.blocks
    }

    /// The sub-contacts within the tolerance at the last evaluation, by pair of blocks and
    /// corner (the corner's block, then the corner).
    pub fn contacts(&self) -> impl Iterator<Item = &SubContact<L::State>> + '_ {
        self.contacts.iter()
    }

    /// The joint's parameters.
    pub fn joint(&self) -> &L::Params {
        &self.joint
    }

    /// Changes the joint's parameters for every sub-contact from the next step on (their
    /// states kept), as a strength reduction does. Refused, the joint unchanged, for
    /// parameters the law refuses. A change of stiffness changes the energy the joints hold
    /// without work: rebase the ledger after it ([`dem_core::World::rebase_energy`]).
    pub fn set_joint(&mut self, joint: L::Params) -> Result<(), BlockError> {
        self.law.validate(&joint)?;
        self.joint = joint;
        Ok(())
    }

    /// Places every block where its body is in `particles`, in runs of blocks on rayon's
    /// threads with dem-core's `parallel` feature.
    fn place(&mut self, particles: &Particles<D2>) {
        self.list_bodies();
        self.placed.resize_with(self.blocks.len(), Placed::default);
        let mut runs: Vec<_> = self
            .blocks
            .chunks(PLACED_RUN)
            .zip(self.placed.chunks_mut(PLACED_RUN))
            .collect();
        dem_core::shards::for_each_part(&mut runs, |(blocks, placed)| {
            for (block, placed) in blocks.iter().zip(placed.iter_mut()) {
                let b = block.body();
                placed.place(block, particles.position()[b], particles.rotation()[b]);
            }
        });
    }

    /// Lists the bodies of blocks added since the last listing (a block keeps its body).
    fn list_bodies(&mut self) {
        let listed = self.bodies.len();
        self.bodies.extend(self.blocks[listed..].iter().map(Block::body));
    }

    /// Places the blocks and finds their sub-contacts ([`SubContacts::update`]).
    fn find(&mut self, particles: &Particles<D2>) -> Result<(), Failure<L::State>> {
        self.place(particles);
        let bodies = (&self.bodies[..], particles.len());
        self.contacts.update(&self.blocks, bodies, &self.placed, self.tolerance)
    }

    /// The error of a step at which the sub-contacts cannot go on.
    fn failed(&self, step: u64, p: &Particles<D2>, failure: Failure<L::State>) -> StepError {
        match failure {
            Failure::Bodies(e) => StepError::Input(e),
            Failure::Lost(lost) => {
                let g = lost.geometry;
                StepError::Stage {
                    step,
                    stage: "blocks",
                    item: format!("corner {} of block {} on block {}", g.corner, g.owner, g.other),
                    problem: format!(
                        "the sub-contact carried {:e} N/m at its last evaluation and is no longer within the \
                         contact tolerance {} m (its gap was {:e} m)",
                        lost.force.length(),
                        self.tolerance,
                        g.gap
                    ),
                    fix: "raise the contact tolerance above the joints' dilation, or lower the time step".into(),
                }
            }
            Failure::Overlap { contact: g, rounding } => {
                let (a, b) = (
                    self.blocks[g.owner as usize].body(),
                    self.blocks[g.other as usize].body(),
                );
                StepError::Stage {
                    step,
                    stage: "blocks",
                    item: format!(
                        "corner {} of block {} (body {}) on block {} (body {})",
                        g.corner,
                        g.owner,
                        p.id(a),
                        g.other,
                        p.id(b)
                    ),
                    problem: format!(
                        "the blocks overlap by {} m, beyond half the rounding length {rounding} m, where the \
                         corner may pass the edge unseen",
                        -g.gap
                    ),
                    fix: "raise the joint normal stiffness, lower the loading rate or the time step, or round \
                          the corners at a larger length"
                        .into(),
                }
            }
        }
    }
}

impl<L: BlockJointLaw> ForceStage<D2> for BlockStage<L> {
    fn accumulate(&mut self, ctx: &StageContext<'_, D2>, out: &mut ForceBuffers<D2>) -> Result<(), StepError> {
        let p = ctx.particles;
        if let Err(failure) = self.find(p) {
            return Err(self.failed(ctx.step, p, failure));
        }
        let (law, joint, bodies) = (&self.law, &self.joint, &self.bodies);
        let touching = TOUCHING * self.tolerance;
        let eval = |c: &mut SubContact<L::State>| {
            let g = c.geometry;
            let closure = -g.gap;
            if c.state.is_none() {
                if g.gap > touching {
                    c.closure = closure;
                    return (BodyLoad::default(), BodyLoad::default(), 0.0);
                }
                c.closure = 0.0;
            }
            let state = c.state.get_or_insert_with(|| law.new_state(joint));
            let (a, b) = (bodies[g.owner as usize], bodies[g.other as usize]);
            let (ra, rb) = (g.point - p.position()[a], g.point - p.position()[b]);
            let (wa, wb) = (p.angular_velocity()[a], p.angular_velocity()[b]);
            let relative = p.velocity()[a] + wa * ra.perp() - p.velocity()[b] - wb * rb.perp();
            let t = g.normal.perp();
            let stress = law.stress(joint, state, closure - c.closure, relative.dot(t) * ctx.dt);
            c.closure = closure;
            c.slipping = stress.slipping;
            c.force = g.length * (stress.normal * g.normal - stress.shear * t);
            let on = |arm: DVec2, force: DVec2| BodyLoad {
                force,
                moment: arm.perp_dot(force),
            };
            (on(ra, c.force), on(rb, -c.force), g.length * stress.dissipated)
        };
        self.loads.clear();
        self.loads.resize(p.len(), BodyLoad::default());
        self.friction += self.contacts.evaluate(bodies, eval, &mut self.loads);
        out.add_loads(&self.loads, ctx.rotation);
        self.evaluated = true;
        Ok(())
    }

    /// Each servo-controlled block's velocity for the step under way, from the load of the
    /// evaluation just made ([`BlockStage::add_servo`]).
    fn drive(&mut self, drive: &mut Drive<'_, D2>, dt: f64) -> Result<(), StepError> {
        for (k, &(block, servo)) in self.servos.iter().enumerate() {
            let stiffness: f64 = self
                .contacts
                .iter()
                .filter(|c| c.geometry.owner as usize == block || c.geometry.other as usize == block)
                .filter_map(|c| {
                    c.state
                        .as_ref()
                        .map(|s| self.law.stiffness(&self.joint, s).0 * c.geometry.length)
                })
                .sum();
            let stress = self.servo_stress(k).unwrap_or(0.0);
            let velocity = servo.direction * servo.speed(stress, stiffness, 0.0, dt);
            drive.set_velocity(self.blocks[block].body(), velocity)?;
        }
        Ok(())
    }

    fn add_stiffness(&mut self, particles: &Particles<D2>, sums: &mut StiffnessSums) {
        // Before the first evaluation: the sub-contacts where the blocks start (where they
        // cannot go on, the first evaluation says why).
        if !self.evaluated {
            let _ = self.find(particles);
        }
        let fresh = self.law.new_state(&self.joint);
        let (kn, ks) = self.law.stiffness(&self.joint, &fresh);
        // A block without sub-contacts counts those it would have landing flat on its
        // longest edge, so that a scene of falling blocks has a step before they touch.
        self.touching.clear();
        self.touching.resize(self.blocks.len(), false);
        for c in self.contacts.iter() {
            self.touching[c.geometry.owner as usize] = true;
            self.touching[c.geometry.other as usize] = true;
        }
        for (block, _) in self.blocks.iter().zip(&self.touching).filter(|(_, &t)| !t) {
            let k = (kn + ks) * block.longest_edge();
            sums.translational[block.body()] += k;
            sums.rotational[block.body()] += k * block.reach() * block.reach();
        }
        self.list_bodies();
        for c in self.contacts.iter() {
            let (kn, ks) = self.law.stiffness(&self.joint, c.state.as_ref().unwrap_or(&fresh));
            let k = (kn + ks) * c.geometry.length;
            for block in [c.geometry.owner, c.geometry.other] {
                let body = self.bodies[block as usize];
                let arm = c.geometry.point - particles.position()[body];
                sums.translational[body] += k;
                sums.rotational[body] += k * arm.length_squared();
            }
        }
    }

    fn energy(&self) -> StageEnergy {
        let strain = self
            .contacts
            .iter()
            .filter_map(|c| {
                c.state
                    .as_ref()
                    .map(|s| c.geometry.length * self.law.strain_energy(&self.joint, s))
            })
            .sum();
        StageEnergy {
            strain,
            friction: self.friction,
            ..StageEnergy::default()
        }
    }

    fn force_magnitude_sum(&self) -> Result<f64, InputError> {
        Ok(self.contacts.iter().map(|c| 2.0 * c.force.length()).sum())
    }

    fn interactions(&self, _: &Particles<D2>, each: &mut dyn FnMut(Interaction<D2>)) -> Result<(), InputError> {
        for c in self.contacts.iter().filter(|c| c.state.is_some()) {
            each(Interaction {
                first: Some(self.blocks[c.geometry.other as usize].body()),
                second: self.blocks[c.geometry.owner as usize].body(),
                point: c.geometry.point,
                normal: c.geometry.normal,
                force: c.force,
            });
        }
        Ok(())
    }

    fn check_consistency(&self, particles: &Particles<D2>) -> Result<(), InputError> {
        let n = self.blocks.len() as u32;
        if let Some(&(block, _)) = self.servos.iter().find(|s| s.0 >= self.blocks.len()) {
            return Err(InputError::Stage {
                stage: "blocks",
                item: format!("servo of block {block}"),
                problem: format!("there are {n} blocks"),
            });
        }
        if let Some(t) = self.tractions.iter().find(|t| !self.has_edge(t.block, t.edge)) {
            return Err(InputError::Stage {
                stage: "blocks",
                item: format!("traction on edge {} of block {}", t.edge, t.block),
                problem: format!("there are {n} blocks, or the block has fewer edges"),
            });
        }
        if let Some(c) = self
            .contacts
            .iter()
            .find(|c| c.geometry.owner >= n || c.geometry.other >= n)
        {
            return Err(InputError::Stage {
                stage: "blocks",
                item: format!("sub-contact of blocks {} and {}", c.geometry.owner, c.geometry.other),
                problem: format!("there are {n} blocks"),
            });
        }
        for (k, block) in self.blocks.iter().enumerate() {
            particles.check_index(block.body())?;
            if particles.radius()[block.body()] != 0.0 {
                return Err(InputError::Stage {
                    stage: "blocks",
                    item: format!("block {k} (body {})", block.body()),
                    problem: "its body is a disc, not a point body".into(),
                });
            }
        }
        Ok(())
    }
}
