//! The particle-pair force kernel: overlap test, the law, and what each touching pair puts on
//! its two particles, on one thread or on many with the same bits.
//!
//! On one thread the kernel scatters: pair k = (i, j) adds its force F_k to particle j and
//! subtracts it from particle i as it goes, so each particle's total is summed in increasing k.
//! On many threads ([`PairKernel::parallel`]) the pairs are first evaluated in chunks, each
//! storing F_k and its two moments, and then every particle gathers its pairs in increasing k:
//! first those where it is the second particle (they come first in the sorted table), then
//! those where it is the first. That is the scatter's order, so the sums, and everything
//! after them, are bit-identical for any number of threads; nothing depends on which thread
//! finishes first. Energy sums are taken per chunk of [`CHUNK`] pairs and added in chunk
//! order on both paths.

use crate::law::{ContactInput, ContactLaw, ContactOutput};
use crate::pairs::PairTable;
use crate::stage::ContactSettings;
use crate::table::ContactTable;
use dem_core::{Dim, ForceBuffers, Particles, Periodic, StageEnergy, StepError, Vector};

/// Pairs per chunk of the energy partial sums (and of the parallel work).
pub(crate) const CHUNK: usize = 1024;

/// Everything a pair's evaluation reads.
pub(crate) struct PairKernel<'a, D: Dim, L: ContactLaw<D>> {
    pub law: &'a L,
    pub params: &'a PairTable<L::Params>,
    pub settings: &'a ContactSettings,
    pub particles: &'a Particles<D>,
    /// The particles' periodic box, copied so that the loop keeps it in registers.
    pub periodic: Periodic,
    pub rotation: bool,
    pub dt: f64,
    pub step: u64,
}

/// The moments of a pair's force about its two centres: arm_1 x F and arm_2 x F (the first
/// particle receives the first's opposite, the second the second).
pub(crate) type Moments<D> = (<D as Dim>::Angular, <D as Dim>::Angular);

#[cfg(feature = "parallel")]
/// Which pairs touch each particle: its pairs as first particle are a contiguous run of the
/// sorted table; its pairs as second particle are listed here in increasing order.
#[derive(Clone, Debug, Default)]
pub(crate) struct Incidence {
    /// Pairs `first[a]..first[a + 1]` have `a` as first particle.
    first: Vec<u32>,
    /// `second[second_start[a]..second_start[a + 1]]` are the pairs with `a` second.
    second_start: Vec<u32>,
    second: Vec<u32>,
    /// The neighbour-list build this index was made for.
    pub built_for: Option<u64>,
}

#[cfg(feature = "parallel")]
impl Incidence {
    /// Indexes `pairs` (sorted, `i < j < n`).
    pub fn build(&mut self, pairs: &[(u32, u32)], n: usize, build: u64) {
        self.first.clear();
        self.first.resize(n + 1, 0);
        self.second_start.clear();
        self.second_start.resize(n + 1, 0);
        for &(i, j) in pairs {
            self.first[i as usize + 1] += 1;
            self.second_start[j as usize + 1] += 1;
        }
        for a in 0..n {
            self.first[a + 1] += self.first[a];
            self.second_start[a + 1] += self.second_start[a];
        }
        self.second.clear();
        self.second.resize(pairs.len(), 0);
        // Fill from the back of each run, walking the pairs backwards: the runs end up in
        // increasing pair order and `second_start` is left as it was.
        for (k, &(_, j)) in pairs.iter().enumerate().rev() {
            let end = &mut self.second_start[j as usize + 1];
            *end -= 1;
            self.second[*end as usize] = k as u32;
        }
        // Each run's end moved down to its start: shift the starts back up by one slot.
        self.second_start.rotate_left(1);
        self.second_start[n] = pairs.len() as u32;
        self.built_for = Some(build);
    }
}

impl<D: Dim, L: ContactLaw<D>> PairKernel<'_, D, L> {
    /// Evaluates pair `(i, j)`: updates its state, contact flag and stored force (zero when
    /// apart), books its energy into `energy`, and returns its moments when it touches.
    #[inline(always)]
    fn contact<const PERIODIC: bool, const TRACK: bool>(
        &self,
        (i, j): (u32, u32),
        state: &mut L::State,
        touching: &mut bool,
        force: &mut D::Vector,
        energy: &mut StageEnergy,
    ) -> Result<Option<Moments<D>>, StepError> {
        let p = self.particles;
        let (x, r) = (p.position(), p.radius());
        let (i, j) = (i as usize, j as usize);
        let mut d = x[j] - x[i];
        if PERIODIC {
            d = self.periodic.minimum_image(d);
        }
        let reach = r[i] + r[j];
        let dist2 = d.norm_squared();
        if dist2 >= reach * reach {
            if *touching {
                *touching = false;
                *state = L::State::default();
                *force = D::Vector::ZERO;
            }
            return Ok(None);
        }
        let (v, w, m) = (p.velocity(), p.angular_velocity(), p.mass());
        let dist = dist2.sqrt();
        let overlap = reach - dist;
        let normal = if dist > 0.0 { d * (1.0 / dist) } else { D::unit(0) };
        // Lever arms from the centres to the contact point: arm_i = l_i n, arm_j = -l_j n.
        let lever_i = r[i] - 0.5 * overlap;
        let lever_j = r[j] - 0.5 * overlap;
        let mut rel = v[j] - v[i];
        if self.rotation {
            // w_j x arm_j - w_i x arm_i = -(l_i w_i + l_j w_j) x n: one cross product.
            rel -= D::spin_velocity(w[i] * lever_i + w[j] * lever_j, normal);
        }
        let smaller = r[i].min(r[j]);
        if overlap > self.settings.max_overlap_fraction * smaller {
            let approach = -rel.dot(normal);
            return Err(overlap_error(
                self.settings,
                self.step,
                (i, j),
                overlap,
                smaller,
                approach,
                self.dt,
            ));
        }
        let input = ContactInput {
            normal,
            overlap,
            relative_velocity: rel,
            effective_radius: r[i] * r[j] / reach,
            effective_mass: m[i] * m[j] / (m[i] + m[j]),
            dt: self.dt,
        };
        let mat = p.material();
        let res = self.law.force(self.params.get(mat[i], mat[j]), &input, state);
        *touching = true;
        *force = res.force;
        if TRACK {
            book(energy, &res);
        }
        Ok(Some(if self.rotation {
            // arm x F for both arms from the one product n x F.
            let nf = D::cross(normal, res.force);
            (nf * lever_i, nf * -lever_j)
        } else {
            (D::Angular::ZERO, D::Angular::ZERO)
        }))
    }

    /// One thread: evaluates every pair and scatters its force and moments.
    pub fn serial<const PERIODIC: bool, const TRACK: bool>(
        &self,
        table: &mut ContactTable<L::State, D::Vector>,
        out: &mut ForceBuffers<D>,
        energy: &mut StageEnergy,
    ) -> Result<(), StepError> {
        let t = table;
        for start in (0..t.pairs.len()).step_by(CHUNK) {
            let mut part = StageEnergy::default();
            for k in start..(start + CHUNK).min(t.pairs.len()) {
                let (i, j) = t.pairs[k];
                let touch = self.contact::<PERIODIC, TRACK>(
                    (i, j),
                    &mut t.state[k],
                    &mut t.touching[k],
                    &mut t.force[k],
                    &mut part,
                )?;
                if let Some((mi, mj)) = touch {
                    let (i, j) = (i as usize, j as usize);
                    let f = t.force[k];
                    out.force[j] += f;
                    out.force[i] -= f;
                    if self.rotation {
                        out.moment[i] -= mi;
                        out.moment[j] += mj;
                    }
                }
            }
            add_energy(energy, &part);
        }
        Ok(())
    }

    /// Many threads: evaluates the pairs in parallel chunks, storing each pair's moments in
    /// `moments`, then gathers per particle in the scatter's order (same bits as
    /// [`PairKernel::serial`]). `incidence` must index the table's pairs.
    #[cfg(feature = "parallel")]
    pub fn parallel<const PERIODIC: bool, const TRACK: bool>(
        &self,
        table: &mut ContactTable<L::State, D::Vector>,
        moments: &mut Vec<Moments<D>>,
        incidence: &Incidence,
        out: &mut ForceBuffers<D>,
        energy: &mut StageEnergy,
    ) -> Result<(), StepError> {
        use rayon::prelude::*;
        let t = table;
        moments.resize(t.pairs.len(), (D::Angular::ZERO, D::Angular::ZERO));
        let parts: Vec<Result<StageEnergy, StepError>> = t
            .pairs
            .par_chunks(CHUNK)
            .zip(t.state.par_chunks_mut(CHUNK))
            .zip(t.touching.par_chunks_mut(CHUNK))
            .zip(t.force.par_chunks_mut(CHUNK))
            .zip(moments.par_chunks_mut(CHUNK))
            .map(|((((pairs, state), touching), force), moments)| {
                let mut part = StageEnergy::default();
                for k in 0..pairs.len() {
                    let touch = self.contact::<PERIODIC, TRACK>(
                        pairs[k],
                        &mut state[k],
                        &mut touching[k],
                        &mut force[k],
                        &mut part,
                    )?;
                    if let Some(m) = touch {
                        moments[k] = m;
                    }
                }
                Ok(part)
            })
            .collect();
        for part in parts {
            add_energy(energy, &part?);
        }
        let (force, touching) = (&t.force, &t.touching);
        let gather = |a: usize, f: &mut D::Vector, m: Option<&mut D::Angular>| {
            let second = &incidence.second[incidence.second_start[a] as usize..incidence.second_start[a + 1] as usize];
            let first = incidence.first[a] as usize..incidence.first[a + 1] as usize;
            match m {
                None => {
                    for &k in second {
                        if touching[k as usize] {
                            *f += force[k as usize];
                        }
                    }
                    for k in first {
                        if touching[k] {
                            *f -= force[k];
                        }
                    }
                }
                Some(m) => {
                    for &k in second {
                        let k = k as usize;
                        if touching[k] {
                            *f += force[k];
                            *m += moments[k].1;
                        }
                    }
                    for k in first {
                        if touching[k] {
                            *f -= force[k];
                            *m -= moments[k].0;
                        }
                    }
                }
            }
        };
        const PARTICLES: usize = 2048;
        if self.rotation {
            out.force
                .par_chunks_mut(PARTICLES)
                .zip(out.moment.par_chunks_mut(PARTICLES))
                .enumerate()
                .for_each(|(c, (f, m))| {
                    for (l, (f, m)) in f.iter_mut().zip(m).enumerate() {
                        gather(c * PARTICLES + l, f, Some(m));
                    }
                });
        } else {
            out.force.par_chunks_mut(PARTICLES).enumerate().for_each(|(c, f)| {
                for (l, f) in f.iter_mut().enumerate() {
                    gather(c * PARTICLES + l, f, None);
                }
            });
        }
        Ok(())
    }
}

/// Adds a chunk's stored energy and losses to the stage's account.
#[inline]
fn add_energy(energy: &mut StageEnergy, part: &StageEnergy) {
    energy.strain += part.strain;
    energy.friction += part.friction;
    energy.viscous += part.viscous;
}

/// Adds one contact's stored energy and losses to an account.
#[inline]
pub(crate) fn book<D: Dim>(energy: &mut StageEnergy, out: &ContactOutput<D>) {
    energy.strain += out.strain_energy;
    energy.friction += out.friction_dissipated;
    energy.viscous += out.viscous_dissipated;
}

/// The error for an overlap beyond the allowed fraction of `radius`, with a time step that
/// would have resolved the approach.
pub(crate) fn overlap_error(
    settings: &ContactSettings,
    step: u64,
    (a, b): (usize, usize),
    overlap: f64,
    radius: f64,
    approach: f64,
    dt: f64,
) -> StepError {
    let frac = settings.max_overlap_fraction;
    let suggested_dt = if approach > 0.0 {
        (0.1 * frac * radius / approach).min(0.5 * dt)
    } else {
        0.5 * dt
    };
    StepError::ExcessiveOverlap {
        step,
        a,
        b,
        overlap,
        radius,
        max_fraction: frac,
        suggested_dt,
    }
}

#[cfg(all(test, feature = "parallel"))]
mod tests {
    use super::Incidence;

    #[test]
    fn incidence_lists_each_particles_pairs_in_pair_order() {
        let pairs = [(0, 2), (0, 3), (1, 2), (1, 3), (2, 3), (3, 4)];
        let mut inc = Incidence::default();
        inc.build(&pairs, 5, 7);
        assert_eq!(inc.first, vec![0, 2, 4, 5, 6, 6]);
        assert_eq!(inc.second_start, vec![0, 0, 0, 2, 5, 6]);
        assert_eq!(inc.second, vec![0, 2, 1, 3, 4, 5]);
        assert_eq!(inc.built_for, Some(7));
    }
}
