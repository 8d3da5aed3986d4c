//! The parallel bond (Potyondy & Cundall 2004, IJRMMS 41:1329): a patch of elastic cement
//! between two grains, beside their contact, that carries force and moment and breaks.

use crate::geometry::Patch;
use crate::law::{BondInput, BondLaw, BondOutput, BondStiffness, BreakMode};
use crate::spread::Spread;
use dem_core::{finite, positive, Dim, InputError, Vector};
use rand::Rng;

/// The shear strength of the cement.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ShearStrength {
    /// tau_c (Pa), whatever the normal stress: the 2004 model, tau_c = c.
    Constant(f64),
    /// tau_c = c + sigma tan(phi), sigma = F_n / A the compressive normal stress on the patch
    /// (tension negative), never below zero: PFC's later form, c - sigma tan(phi) with its
    /// tension-positive sigma.
    MohrCoulomb {
        /// Cohesion c (Pa).
        cohesion: f64,
        /// Friction angle phi (rad), in [0, pi/2).
        friction_angle: f64,
    },
}

impl ShearStrength {
    /// The strength (Pa) under the compressive normal stress `sigma` (Pa).
    #[inline]
    pub fn at(self, sigma: f64) -> f64 {
        match self {
            ShearStrength::Constant(tau) => tau,
            ShearStrength::MohrCoulomb {
                cohesion,
                friction_angle,
            } => (cohesion + sigma * friction_angle.tan()).max(0.0),
        }
    }
}

/// The parameters of one parallel bond.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ParallelBondParams {
    /// Radius multiplier lambda > 0: the patch radius is lambda min(R_1, R_2).
    pub radius_multiplier: f64,
    /// Normal stiffness per unit area kn_bar (Pa/m), > 0.
    pub normal_stiffness: f64,
    /// Shear stiffness per unit area ks_bar (Pa/m), > 0.
    pub shear_stiffness: f64,
    /// Tensile strength sigma_c (Pa), > 0.
    pub tensile_strength: f64,
    /// Shear strength.
    pub shear_strength: ShearStrength,
    /// Moment-contribution factor beta in [0, 1] of the strength criteria (1 in the 2004
    /// model).
    pub moment_factor: f64,
}

impl ParallelBondParams {
    /// The 2004 model: lambda, kn_bar, ks_bar, sigma_c, tau_c, beta = 1. Checked.
    pub fn new(
        radius_multiplier: f64,
        (normal_stiffness, shear_stiffness): (f64, f64),
        (tensile_strength, shear_strength): (f64, f64),
    ) -> Result<Self, InputError> {
        let p = Self {
            radius_multiplier,
            normal_stiffness,
            shear_stiffness,
            tensile_strength,
            shear_strength: ShearStrength::Constant(shear_strength),
            moment_factor: 1.0,
        };
        p.validate()?;
        Ok(p)
    }

    /// With the shear strength c + sigma tan(phi) (`friction_angle` in rad).
    pub fn with_mohr_coulomb(mut self, cohesion: f64, friction_angle: f64) -> Result<Self, InputError> {
        self.shear_strength = ShearStrength::MohrCoulomb {
            cohesion,
            friction_angle,
        };
        self.validate()?;
        Ok(self)
    }

    /// With the moment-contribution factor beta.
    pub fn with_moment_factor(mut self, beta: f64) -> Result<Self, InputError> {
        self.moment_factor = beta;
        self.validate()?;
        Ok(self)
    }

    /// Checks every field, naming the first that is out of range.
    pub fn validate(&self) -> Result<(), InputError> {
        positive("bond radius multiplier", self.radius_multiplier)?;
        positive("bond normal stiffness", self.normal_stiffness)?;
        positive("bond shear stiffness", self.shear_stiffness)?;
        positive("bond tensile strength", self.tensile_strength)?;
        match self.shear_strength {
            ShearStrength::Constant(tau) => {
                positive("bond shear strength", tau)?;
            }
            ShearStrength::MohrCoulomb {
                cohesion,
                friction_angle,
            } => {
                positive("bond cohesion", cohesion)?;
                finite("bond friction angle", friction_angle)?;
                if !(0.0..std::f64::consts::FRAC_PI_2).contains(&friction_angle) {
                    return Err(InputError::OutOfRange {
                        what: "bond friction angle (rad)",
                        range: "[0, pi/2)",
                        value: friction_angle,
                    });
                }
            }
        }
        finite("bond moment factor", self.moment_factor)?;
        if !(0.0..=1.0).contains(&self.moment_factor) {
            return Err(InputError::OutOfRange {
                what: "bond moment factor",
                range: "[0, 1]",
                value: self.moment_factor,
            });
        }
        Ok(())
    }
}

/// The scatter of the strengths of parallel bonds: each bond draws its tensile strength, and
/// its shear strength (its cohesion under Mohr-Coulomb), from these.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StrengthSpread {
    /// Tensile strength sigma_c (Pa).
    pub tensile: Spread,
    /// Shear strength tau_c, or cohesion c under Mohr-Coulomb (Pa).
    pub shear: Spread,
}

impl StrengthSpread {
    /// Checked spreads.
    pub fn new(tensile: Spread, shear: Spread) -> Result<Self, InputError> {
        tensile.validate("bond tensile strength")?;
        shear.validate("bond shear strength")?;
        Ok(Self { tensile, shear })
    }
}

impl ParallelBondParams {
    /// These parameters with strengths drawn from `spread`: tensile strength, then shear
    /// strength (or cohesion), in that order from `rng`.
    pub fn drawn<R: Rng + ?Sized>(&self, spread: &StrengthSpread, rng: &mut R) -> Self {
        let mut p = *self;
        p.tensile_strength = spread.tensile.sample(rng);
        let shear = spread.shear.sample(rng);
        p.shear_strength = match p.shear_strength {
            ShearStrength::Constant(_) => ShearStrength::Constant(shear),
            ShearStrength::MohrCoulomb { friction_angle, .. } => ShearStrength::MohrCoulomb {
                cohesion: shear,
                friction_angle,
            },
        };
        p
    }
}

/// What a parallel bond carries: the patch radius fixed at installation, the normal force
/// F_n (compression positive, N), the shear force on body 2 F_s (N), the bending moment on
/// body 2 M_s (N m, perpendicular to the normal; the only moment in 2D) and the twisting
/// moment on body 2 about the normal M_n (N m, 3D).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ParallelBondState<V, A> {
    /// Patch radius R (m).
    pub radius: f64,
    /// Normal force F_n (N), compression positive.
    pub normal_force: f64,
    /// Shear force on body 2 (N).
    pub shear_force: V,
    /// Bending moment on body 2 (N m).
    pub bending: A,
    /// Twisting moment on body 2 about the normal (N m); 0 in 2D.
    pub twist: f64,
}

/// Potyondy & Cundall's parallel bond, updated incrementally each step (their eqs. 7-10):
///
/// 1. the stored shear force and bending moment turn with the bond's plane (each keeps its
///    magnitude and loses its part along the new normal);
/// 2. F_n += kn_bar A dU_n, with dU_n = -v_n dt the approach of the step;
///    F_s -= ks_bar A v_s dt; M_s -= kn_bar I w_s dt; M_n -= ks_bar J w_n dt, where v_s is the
///    tangential relative velocity at the bond point and w_s, w_n the bending and twisting
///    parts of the relative spin;
/// 3. the largest tensile and shear stresses at the patch's rim (eq. 11),
///    sigma = -F_n / A + beta |M_s| R / I and tau = |F_s| / A + beta |M_n| R / J, are checked
///    against sigma_c and tau_c (tension first): the bond breaks when either reaches its
///    strength.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ParallelBond;

impl dem_core::FormatName for ParallelBond {
    fn format_name() -> String {
        "parallel-bond".into()
    }
}

/// `v` turned into the plane normal to `n`, keeping its magnitude.
#[inline]
fn turned<V: Vector>(v: V, in_plane: V) -> V {
    let (old, new) = (v.norm_squared(), in_plane.norm_squared());
    if old > 0.0 && new > 0.0 {
        in_plane * (old / new).sqrt()
    } else {
        V::ZERO
    }
}

impl<D: Dim> BondLaw<D> for ParallelBond {
    type Params = ParallelBondParams;
    type State = ParallelBondState<D::Vector, D::Angular>;

    fn validate(&self, p: &ParallelBondParams) -> Result<(), InputError> {
        p.validate()
    }

    fn new_state(&self, p: &ParallelBondParams, (r1, r2): (f64, f64)) -> Self::State {
        ParallelBondState {
            radius: p.radius_multiplier * r1.min(r2),
            normal_force: 0.0,
            shear_force: D::Vector::ZERO,
            bending: D::Angular::ZERO,
            twist: 0.0,
        }
    }

    fn force(&self, p: &ParallelBondParams, c: &BondInput<D>, s: &mut Self::State) -> BondOutput<D> {
        let patch = Patch::new::<D>(s.radius);
        let n = c.normal;
        let vn = c.relative_velocity.dot(n);
        let vs = c.relative_velocity - n * vn;
        // 1. The carried shear force and bending moment turn with the plane.
        let shear = turned(s.shear_force, s.shear_force - n * s.shear_force.dot(n));
        let bending = if D::DIM == 3 {
            turned(s.bending, D::angular_across(s.bending, n))
        } else {
            s.bending
        };
        // 2. The increments of the step.
        let (kn, ks) = (p.normal_stiffness, p.shear_stiffness);
        s.normal_force -= kn * patch.area * vn * c.dt;
        s.shear_force = shear - vs * (ks * patch.area * c.dt);
        let w_bend = D::angular_across(c.relative_spin, n);
        s.bending = bending - w_bend * (kn * patch.inertia * c.dt);
        if D::DIM == 3 {
            s.twist -= ks * patch.polar * angular_along::<D>(c.relative_spin, n) * c.dt;
        }
        // 3. Strength at the rim.
        let beta = p.moment_factor;
        let sigma = -s.normal_force / patch.area + beta * s.bending.norm() * patch.radius / patch.inertia;
        let twist_stress = if patch.polar > 0.0 {
            beta * s.twist.abs() * patch.radius / patch.polar
        } else {
            0.0
        };
        let tau = s.shear_force.norm() / patch.area + twist_stress;
        let broken = if sigma >= p.tensile_strength {
            Some(BreakMode::Tension)
        } else if tau >= p.shear_strength.at(s.normal_force / patch.area) {
            Some(BreakMode::Shear)
        } else {
            None
        };
        BondOutput {
            force: n * s.normal_force + s.shear_force,
            moment: s.bending + along::<D>(s.twist, n),
            broken,
        }
    }

    fn stiffness(&self, p: &ParallelBondParams, s: &Self::State) -> BondStiffness {
        let patch = Patch::new::<D>(s.radius);
        let (kn, ks) = (p.normal_stiffness * patch.area, p.shear_stiffness * patch.area);
        BondStiffness {
            translational: kn + ks,
            rotational: (p.normal_stiffness * patch.inertia).max(p.shear_stiffness * patch.polar),
            shear: ks,
        }
    }

    fn strain_energy(&self, p: &ParallelBondParams, s: &Self::State) -> f64 {
        energy(p, &Patch::new::<D>(s.radius), s)
    }

    fn radius(&self, s: &Self::State) -> f64 {
        s.radius
    }

    fn exchange_bodies(&self, s: &mut Self::State) {
        // The normal force and the twist's sense about the (reversed) normal stay; the shear
        // force and the bending moment on the other body are opposite.
        s.shear_force = s.shear_force * -1.0;
        s.bending = s.bending * -1.0;
    }
}

/// The energy of the four springs: F_n^2 / (2 kn A) + |F_s|^2 / (2 ks A) + |M_s|^2 / (2 kn I)
/// + M_n^2 / (2 ks J).
fn energy<V: Vector, A: Vector>(p: &ParallelBondParams, patch: &Patch, s: &ParallelBondState<V, A>) -> f64 {
    let (kn, ks) = (p.normal_stiffness, p.shear_stiffness);
    let mut e = 0.5 * s.normal_force * s.normal_force / (kn * patch.area)
        + 0.5 * s.shear_force.norm_squared() / (ks * patch.area)
        + 0.5 * s.bending.norm_squared() / (kn * patch.inertia);
    if patch.polar > 0.0 {
        e += 0.5 * s.twist * s.twist / (ks * patch.polar);
    }
    e
}

/// The angular vector of magnitude `m` along the unit normal `n` (3D); zero in 2D.
#[inline]
fn along<D: Dim>(m: f64, n: D::Vector) -> D::Angular {
    if D::DIM == 3 {
        let mut a = D::Angular::ZERO;
        for k in 0..3 {
            a.set(k, m * n.get(k));
        }
        a
    } else {
        D::Angular::ZERO
    }
}

/// The component of the angular vector `w` along the unit normal `n` (3D); zero in 2D.
#[inline]
fn angular_along<D: Dim>(w: D::Angular, n: D::Vector) -> f64 {
    if D::DIM == 3 {
        (0..3).map(|k| w.get(k) * n.get(k)).sum()
    } else {
        0.0
    }
}
