//! Energy ledger: kinetic, stored and dissipated energy and the work of external forces, with
//! the closure error of the balance.
//!
//! The leapfrog keeps velocities at half steps, so the kinetic energy that belongs with the
//! positions x(t) is the "shadow" form K(t) = 1/2 m v(t - dt/2) . v(t + dt/2). With it the
//! work of every force f over a step is counted as dt f(t) . (v(t - dt/2) + v(t + dt/2)) / 2,
//! split in two halves, and K(t_n) - K(t_0) equals the counted work exactly (to round-off). For a
//! linear spring the balance K + U then closes exactly; for non-linear laws, friction and
//! dashpots the remaining closure error is O(dt^2) and is what [`EnergyReport::closure_error`]
//! reports.

/// How a stage's named energy term ([`EnergyTerm`]) enters the balance.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum EnergyKind {
    /// Energy stored now (elastic energy of bonds or zones): part of the mechanical energy, as
    /// the contacts' strain energy is.
    Stored,
    /// Energy lost so far (released by breaking bonds, plastic work in zones, drag): added to
    /// the balance as friction is.
    Dissipated,
    /// Work done on the bodies so far by a source the stage represents (a fluid's pressure):
    /// supplied energy, as the work of gravity is.
    Work,
}

/// A named energy term of a stage, beside the four every stage has ([`crate::StageEnergy`]):
/// the running total the stage keeps (J; 2D: per unit thickness). A stage lists its terms in
/// [`crate::ForceStage::energy_terms`]; the ledger adds them to the balance by kind, so its
/// closure error stays the check that nothing is lost.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct EnergyTerm {
    /// The term's name, e.g. "bond breakage".
    pub name: &'static str,
    /// How it enters the balance.
    pub kind: EnergyKind,
    /// Its value now (J).
    pub value: f64,
}

/// The stages' named terms summed by kind.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub(crate) struct NamedSums {
    pub stored: f64,
    pub dissipated: f64,
    pub work: f64,
}

impl NamedSums {
    pub(crate) fn of(terms: &[EnergyTerm]) -> Self {
        let mut s = Self::default();
        for t in terms {
            *match t.kind {
                EnergyKind::Stored => &mut s.stored,
                EnergyKind::Dissipated => &mut s.dissipated,
                EnergyKind::Work => &mut s.work,
            } += t.value;
        }
        s
    }
}

/// One energy figure and the half-step bookkeeping behind it.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct WorkAccount {
    /// Sum of dt f . v_bar over all steps so far.
    total: f64,
    /// The half of the last step's term that belongs to the next interval: dt/2 f . v(t + dt/2).
    last_plus: f64,
}

impl WorkAccount {
    #[inline]
    pub(crate) fn add(&mut self, minus: f64, plus: f64) {
        self.total += minus + plus;
        self.last_plus = plus;
    }
    #[inline]
    pub(crate) fn value(&self) -> f64 {
        self.total - self.last_plus
    }
    /// Work up to t + dt/2, the time level of the stored (half-step) velocities.
    #[inline]
    pub(crate) fn value_half_step(&self) -> f64 {
        self.total
    }
}

/// Per-step sums gathered by the integrator, over all degrees of freedom.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub(crate) struct StepSums {
    /// 1/2 m v- . v+ summed (shadow kinetic energy at t).
    pub kinetic_shadow: f64,
    /// 1/2 m v+ . v+ summed (kinetic energy at t + dt/2).
    pub kinetic_half: f64,
    /// (minus, plus) half-step work of gravity on free degrees of freedom.
    pub gravity: (f64, f64),
    /// The same for applied forces and moments.
    pub applied: (f64, f64),
    /// The same for local damping forces.
    pub damping: (f64, f64),
    /// Work of the stages' forces on fixed degrees of freedom (the supports' work is minus it).
    pub stages_on_fixed: (f64, f64),
    /// Largest squared distance a particle moved in the pass (m^2), kept with or without the
    /// ledger.
    pub max_move2: f64,
}

impl StepSums {
    /// Adds the sums of another part of the particles.
    pub(crate) fn combine(&mut self, o: &StepSums) {
        self.kinetic_shadow += o.kinetic_shadow;
        self.kinetic_half += o.kinetic_half;
        self.max_move2 = self.max_move2.max(o.max_move2);
        for (a, b) in [
            (&mut self.gravity, o.gravity),
            (&mut self.applied, o.applied),
            (&mut self.damping, o.damping),
            (&mut self.stages_on_fixed, o.stages_on_fixed),
        ] {
            a.0 += b.0;
            a.1 += b.1;
        }
    }

    #[inline]
    pub(crate) fn add(a: &mut (f64, f64), f: f64, v_minus: f64, v_plus: f64, half_dt: f64) {
        a.0 += half_dt * f * v_minus;
        a.1 += half_dt * f * v_plus;
    }
}

/// Energies at the last evaluated step (J; 2D: per unit thickness).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct EnergyReport {
    /// Kinetic energy at t (shadow form, see the module docs), translational and rotational.
    pub kinetic: f64,
    /// Kinetic energy at t + dt/2 (the plain 1/2 m v^2 of the stored velocities).
    pub kinetic_half_step: f64,
    /// Elastic energy stored in the stages (contact springs, ...).
    pub strain: f64,
    /// Energy dissipated by contact friction so far.
    pub friction: f64,
    /// Energy dissipated by contact dashpots so far.
    pub viscous: f64,
    /// Energy dissipated by local damping so far.
    pub local_damping: f64,
    /// Work done by gravity so far.
    pub work_gravity: f64,
    /// Work done by applied forces and moments so far.
    pub work_applied: f64,
    /// Work done by boundaries (fixed and velocity-prescribed degrees of freedom, moving walls)
    /// so far.
    pub work_boundary: f64,
    /// The stages' named terms of kind [`EnergyKind::Stored`], summed (the breakdown:
    /// [`crate::Simulation::energy_terms`]).
    pub named_stored: f64,
    /// Their terms of kind [`EnergyKind::Dissipated`], summed.
    pub named_dissipated: f64,
    /// Their terms of kind [`EnergyKind::Work`], summed.
    pub named_work: f64,
    /// Energy at the first evaluated step, the reference of the balance.
    pub initial: f64,
    /// kinetic + stored + dissipated - work - initial (named terms included): zero for an
    /// exact balance.
    pub closure_error: f64,
    /// The largest of |each term| seen, the scale against which the closure error is judged.
    pub scale: f64,
}

impl EnergyReport {
    /// Closure error relative to the energy scale (0 when nothing has happened).
    pub fn relative_closure_error(&self) -> f64 {
        if self.scale > 0.0 {
            self.closure_error.abs() / self.scale
        } else {
            0.0
        }
    }
    /// Energy that the work supplied: initial + work - dissipated.
    pub fn budget(&self) -> f64 {
        self.initial + self.work_gravity + self.work_applied + self.work_boundary + self.named_work
            - self.friction
            - self.viscous
            - self.local_damping
            - self.named_dissipated
    }
}

/// Running energy accounts of a world.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct EnergyLedger {
    pub gravity: WorkAccount,
    pub applied: WorkAccount,
    pub damping: WorkAccount,
    pub boundary: WorkAccount,
    pub initial: Option<f64>,
    /// The energy supplied up to t + dt/2: initial + work - dissipated, all counted to the
    /// time level of the half-step kinetic energy (for the growth guard).
    pub budget_half_step: f64,
    /// High-water mark of `budget_half_step`.
    pub budget_high_water: f64,
    pub scale: f64,
    pub report: EnergyReport,
}

impl EnergyLedger {
    /// Restarts the balance at the next step: for edits from outside the dynamics (particles
    /// moved, resized, added or given new velocities), which change the energy without work.
    /// The running totals of work and dissipation continue.
    pub(crate) fn rebase(&mut self) {
        self.initial = None;
        self.budget_high_water = 0.0;
        self.scale = 0.0;
    }

    /// Books one step's sums and the stages' account; returns the new report.
    pub(crate) fn book(&mut self, s: &StepSums, stage: crate::StageEnergy, named: NamedSums) -> EnergyReport {
        self.gravity.add(s.gravity.0, s.gravity.1);
        self.applied.add(s.applied.0, s.applied.1);
        self.damping.add(s.damping.0, s.damping.1);
        self.boundary.add(-s.stages_on_fixed.0, -s.stages_on_fixed.1);
        let mut r = EnergyReport {
            kinetic: s.kinetic_shadow,
            kinetic_half_step: s.kinetic_half,
            strain: stage.strain,
            friction: stage.friction,
            viscous: stage.viscous,
            local_damping: -self.damping.value(),
            work_gravity: self.gravity.value(),
            work_applied: self.applied.value(),
            work_boundary: self.boundary.value() + stage.boundary_work,
            named_stored: named.stored,
            named_dissipated: named.dissipated,
            named_work: named.work,
            ..EnergyReport::default()
        };
        let level =
            r.kinetic + r.strain + r.named_stored + r.friction + r.viscous + r.local_damping + r.named_dissipated
                - r.work_gravity
                - r.work_applied
                - r.work_boundary
                - r.named_work;
        let initial = *self.initial.get_or_insert(level);
        r.initial = initial;
        r.closure_error = level - initial;
        let terms = [
            r.kinetic_half_step,
            r.strain,
            r.friction,
            r.viscous,
            r.local_damping,
            r.work_gravity,
            r.work_applied,
            r.work_boundary,
            r.named_stored,
            r.named_dissipated,
            r.named_work,
            initial,
        ];
        for t in terms {
            self.scale = self.scale.max(t.abs());
        }
        r.scale = self.scale;
        self.budget_half_step = initial
            + self.gravity.value_half_step()
            + self.applied.value_half_step()
            + self.boundary.value_half_step()
            + stage.boundary_work
            + named.work
            + self.damping.value_half_step()
            - r.friction
            - r.viscous
            - named.dissipated;
        self.budget_high_water = self.budget_high_water.max(self.budget_half_step);
        self.report = r;
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn work_account_excludes_pending_half() {
        let mut w = WorkAccount::default();
        w.add(1.0, 2.0);
        assert_eq!(w.value(), 1.0);
        w.add(3.0, 4.0);
        assert_eq!(w.value(), 6.0);
    }
}
