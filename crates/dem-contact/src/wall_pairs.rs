//! The particle-wall contacts of one force evaluation, in two passes.
//!
//! 1. [`WallPass::evaluate`] reads the particles and the walls, and updates each contact's
//!    state, flag and stored force, keeping aside what a touching contact puts on its particle
//!    and its wall ([`WallTerm`]). It writes nothing that the particle-pair kernel reads or
//!    writes, so the two run side by side on rayon's threads (feature `parallel`).
//! 2. [`WallPass::add`] then adds the terms, in contact order, to the particles' sums, to the
//!    walls' loads and to the energy account. It runs after the kernel, so each particle's sum
//!    is its pair terms, then its wall terms in wall order, whatever the thread count.

use crate::boundary::Boundary;
use crate::kernel::{book, extrapolate, overlap_error, separate};
use crate::law::{touch_window, ContactInput, ContactLaw, ContactOutput};
use crate::pairs::PairTable;
use crate::stage::ContactSettings;
use crate::table::ContactTable;
use crate::table::UNKNOWN_VELOCITY;
use crate::wall::WallDim;
use dem_core::{ForceBuffers, StageContext, StageEnergy, StepError, Vector};

/// What one touching wall contact puts on its particle and its wall.
#[derive(Copy, Clone, Debug)]
pub(crate) struct WallTerm<D: WallDim> {
    /// The law's result; its force acts on the particle, its opposite on the wall.
    output: ContactOutput<D>,
    /// From the particle's centre to the contact point.
    arm: D::Vector,
    /// Normal stiffness and damping coefficient of the contact, for a servo-controlled wall
    /// (zero otherwise).
    servo: (f64, f64),
}

/// Everything the wall contacts of an evaluation read.
pub(crate) struct WallPass<'a, D: WallDim, L: ContactLaw<D>> {
    pub law: &'a L,
    pub params: &'a PairTable<L::Params>,
    pub settings: &'a ContactSettings,
    /// The factor of the velocity extrapolation when the law reads the velocity at t
    /// ([`crate::kernel::extrapolation_factor`]).
    pub extrapolation: Option<f64>,
}

impl<D: WallDim, L: ContactLaw<D>> WallPass<'_, D, L> {
    /// Pass 1: every contact `(wall, particle)` of `table` against `walls` at the state of
    /// `ctx`; `terms[k]` is contact `k`'s term, none when it is apart.
    pub fn evaluate(
        &self,
        ctx: &StageContext<'_, D>,
        walls: &[Boundary<D>],
        table: &mut ContactTable<L::State, D::Vector>,
        terms: &mut Vec<Option<WallTerm<D>>>,
    ) -> Result<(), StepError> {
        let p = ctx.particles;
        let (x, v, w) = (p.position(), p.velocity(), p.angular_velocity());
        let (r, m, mat) = (p.radius(), p.mass(), p.material());
        let frac = self.settings.max_overlap_fraction;
        terms.clear();
        for k in 0..table.pairs.len() {
            let (wi, i) = table.pairs[k];
            let (wall, i) = (&walls[wi as usize], i as usize);
            let touching = wall.nearest(x[i]).filter(|&(dist, _, _)| dist < r[i]);
            let Some((dist, _, normal)) = touching else {
                separate(&mut table.state[k], &mut table.touching[k], table.force.get_mut(k));
                if let Some(last) = table.normal_velocity.get_mut(k) {
                    *last = UNKNOWN_VELOCITY;
                }
                terms.push(None);
                continue;
            };
            let overlap = r[i] - dist;
            let arm = normal * -(r[i] - 0.5 * overlap);
            let wall_velocity = if wall.is_moving() {
                wall.velocity_at(x[i] + arm)
            } else {
                D::Vector::ZERO
            };
            let mut rel = v[i] - wall_velocity;
            let mut relative_spin = D::Angular::ZERO;
            if ctx.rotation {
                rel += D::spin_velocity(w[i], arm);
                if L::ROLLING {
                    relative_spin = w[i] - wall.angular_velocity();
                }
            }
            if overlap > frac * r[i] {
                let approach = -rel.dot(normal);
                let pair = (ctx.particles.id(i), dem_core::Body::Wall(wi as usize));
                return Err(overlap_error(
                    self.settings,
                    ctx.step,
                    pair,
                    overlap,
                    r[i],
                    approach,
                    ctx.dt,
                ));
            }
            let mut vn_now = rel.dot(normal);
            let mut window = (1.0, 1.0);
            if let (Some(f), Some(last)) = (self.extrapolation, table.normal_velocity.get_mut(k)) {
                let vn = vn_now;
                vn_now = extrapolate(vn, *last, f);
                window = touch_window(overlap, vn_now, *last == UNKNOWN_VELOCITY, ctx.dt);
                *last = vn;
            }
            let input = ContactInput {
                normal,
                overlap,
                relative_velocity: rel,
                normal_velocity_at_t: vn_now,
                touch_before: window.0,
                touch_after: window.1,
                relative_spin,
                effective_radius: r[i],
                effective_mass: m[i],
                dt: ctx.dt,
            };
            let params = self.params.get(wall.material(), mat[i]);
            let output = self.law.force(params, &input, &mut table.state[k]);
            table.touching[k] = true;
            if let Some(f) = table.force.get_mut(k) {
                *f = output.force;
            }
            let servo = if wall.servo().is_some() {
                (
                    self.law.stiffness(params, overlap, r[i]).normal,
                    self.law.normal_damping(params, m[i], overlap, r[i]),
                )
            } else {
                (0.0, 0.0)
            };
            terms.push(Some(WallTerm { output, arm, servo }));
        }
        Ok(())
    }
}

/// Pass 2: adds `terms` (of the contacts `pairs`, at positions `x`) in contact order to `out`
/// (moments when `rotation`), to the walls' force, moment (about their pivots) and servo sums,
/// and, when `track`, to `energy`.
pub(crate) fn add_wall_terms<D: WallDim>(
    pairs: &[(u32, u32)],
    terms: &[Option<WallTerm<D>>],
    x: &[D::Vector],
    walls: &mut [Boundary<D>],
    (rotation, track): (bool, bool),
    out: &mut ForceBuffers<D>,
    energy: &mut StageEnergy,
) {
    for (&(wi, i), term) in pairs.iter().zip(terms) {
        let Some(WallTerm { output, arm, servo }) = term else {
            continue;
        };
        let (wall, i, f) = (&mut walls[wi as usize], i as usize, output.force);
        out.force[i] += f;
        // The law's own couple (rolling resistance), from laws that have one.
        let couple = (output.moment != D::Angular::ZERO).then_some(output.moment);
        if rotation {
            out.moment[i] += D::cross(*arm, f);
            if let Some(c) = couple {
                out.moment[i] += c;
            }
        }
        let pivot = wall.pivot();
        wall.force -= f;
        wall.moment -= D::cross(x[i] + *arm - pivot, f);
        if let Some(c) = couple {
            wall.moment -= c;
        }
        wall.normal_stiffness += servo.0;
        wall.normal_damping += servo.1;
        if track {
            book(energy, output);
        }
    }
}
