//! The linear contact law of Cundall & Strack (1979) and PFC's linear model.
//!
//! * Normal: F_n = k_n delta - c_n v_n, no tension: the total is clipped at zero unless
//!   `dashpot_tension` lets the dashpot pull (the classic spring-dashpot oscillator, whose
//!   restitution is exp(-pi beta / sqrt(1 - beta^2))).
//! * Shear: incremental, F_s <- F_s - k_s v_t dt (kept as a force, rotated with the contact
//!   plane), limited by Coulomb slip |F_s| <= mu F_n (Cundall & Strack 1979, eqs. 4-6);
//!   a shear dashpot -c_s v_t acts in parallel when the contact does not slip.
//! * Stored energy: F_n^2 / (2 k_n) + |F_s|^2 / (2 k_s).

use crate::dashpot::Dashpot;
use crate::law::{
    update_shear_force, update_shear_force_lanes, ContactInput, ContactLanes, ContactLaw, ContactOutput, OutputLanes,
    Stiffness,
};
use bytemuck::TransparentWrapper;
use dem_core::lanes::{F64s, Lanes, Mask, Simd, LANES};
use dem_core::{non_negative, positive, Dim, InputError, Vector, VectorLanes};

/// Parameters of the linear law for one material pair.
#[derive(Copy, Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LinearParams {
    /// Normal stiffness k_n (N/m), > 0.
    pub normal_stiffness: f64,
    /// Shear stiffness k_s (N/m), > 0.
    pub shear_stiffness: f64,
    /// Friction coefficient mu, >= 0.
    pub friction: f64,
    /// Normal dashpot.
    pub normal_damping: Dashpot,
    /// Shear dashpot, fed the half-step tangential velocity (first order in dt: the kernel
    /// extrapolates the normal velocity only) and weighted where a contact begins and ends as
    /// the normal one.
    pub shear_damping: Dashpot,
    /// Let the normal dashpot pull (total normal force may be negative while in contact).
    pub dashpot_tension: bool,
}

impl LinearParams {
    /// Spring stiffnesses and friction, without dashpots.
    pub fn new(normal_stiffness: f64, shear_stiffness: f64, friction: f64) -> Result<Self, InputError> {
        Self {
            normal_stiffness,
            shear_stiffness,
            friction,
            normal_damping: Dashpot::None,
            shear_damping: Dashpot::None,
            dashpot_tension: false,
        }
        .validate()
    }
    /// With a normal dashpot.
    pub fn with_normal_damping(mut self, d: Dashpot) -> Result<Self, InputError> {
        self.normal_damping = d.validate()?;
        Ok(self)
    }
    /// With a shear dashpot.
    pub fn with_shear_damping(mut self, d: Dashpot) -> Result<Self, InputError> {
        self.shear_damping = d.validate()?;
        Ok(self)
    }
    /// Lets the normal dashpot pull.
    pub fn with_dashpot_tension(mut self, on: bool) -> Self {
        self.dashpot_tension = on;
        self
    }
    /// Checks every field.
    pub fn validate(self) -> Result<Self, InputError> {
        positive("normal stiffness", self.normal_stiffness)?;
        positive("shear stiffness", self.shear_stiffness)?;
        non_negative("friction coefficient", self.friction)?;
        self.normal_damping.validate()?;
        self.shear_damping.validate()?;
        Ok(self)
    }
}

/// Per-contact state of the linear law: the shear force on body 2.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[repr(transparent)]
pub struct ShearForce<V> {
    /// Shear spring force (N).
    pub force: V,
}

// SAFETY: `repr(transparent)` over its one field, so lanes of states are lanes of forces
// (the law reads and writes them as one array, with no copy).
unsafe impl<V> bytemuck::TransparentWrapper<V> for ShearForce<V> {}

impl<V: Vector> ShearForce<V> {
    /// The state with the two bodies exchanged: the force on the other body, of opposite sign.
    pub fn exchange(&mut self) {
        self.force = self.force * -1.0;
    }
}

/// The linear spring law with Coulomb slip and optional dashpots.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LinearLaw;

impl dem_core::FormatName for LinearLaw {
    fn format_name() -> String {
        "linear".into()
    }
}

impl<D: Dim> ContactLaw<D> for LinearLaw {
    type Params = LinearParams;
    type State = ShearForce<D::Vector>;

    fn can_exchange_bodies(&self) -> bool {
        true
    }

    fn exchange_bodies(&self, state: &mut Self::State) {
        state.exchange();
    }

    #[inline(always)]
    fn force(&self, p: &LinearParams, c: &ContactInput<D>, state: &mut Self::State) -> ContactOutput<D> {
        // The dashpots take the normal velocity at t, weighted by the time the bodies touch
        // in the step's window (their force jumps where the contact begins, and where it ends
        // when they may pull); the springs take the motion of the step.
        let vn_now = c.normal_velocity_at_t;
        let after = if p.dashpot_tension { c.touch_after } else { 1.0 };
        let weight = 0.5 * (c.touch_before + after);
        let cn = p.normal_damping.coefficient(c.effective_mass, p.normal_stiffness) * weight;
        let spring = p.normal_stiffness * c.overlap;
        let mut fn_total = spring - cn * vn_now;
        if !p.dashpot_tension {
            fn_total = fn_total.max(0.0);
        }
        let fn_dashpot = fn_total - spring;
        let vt = c.relative_velocity - c.normal * c.relative_velocity.dot(c.normal);
        let friction_dissipated = update_shear_force::<D>(
            &mut state.force,
            c.normal,
            vt,
            p.shear_stiffness,
            p.friction,
            fn_total.max(0.0),
            c.dt,
        );
        let mut shear = state.force;
        let mut viscous = -fn_dashpot * vn_now * c.dt;
        if friction_dissipated == 0.0 {
            let cs = p.shear_damping.coefficient(c.effective_mass, p.shear_stiffness) * weight;
            if cs > 0.0 {
                shear -= vt * cs;
                viscous += cs * vt.norm_squared() * c.dt;
            }
        }
        ContactOutput {
            force: c.normal * fn_total + shear,
            moment: D::Angular::ZERO,
            normal_force: fn_total,
            strain_energy: 0.5 * spring * c.overlap + 0.5 * state.force.norm_squared() / p.shear_stiffness,
            friction_dissipated,
            viscous_dissipated: viscous,
        }
    }

    /// The same steps as `force`, in lanes (the branches become selections).
    #[inline(always)]
    fn force_lanes<T: Simd>(
        &self,
        p: &[&LinearParams; LANES],
        c: &ContactLanes<D, T>,
        state: &mut [Self::State; LANES],
    ) -> OutputLanes<D, T> {
        if p.iter().all(|q| std::ptr::eq(*q, p[0])) {
            // One material pair for all lanes (always so with one material): its parameters
            // are splat, and the dashpot rule is matched once.
            linear_lanes(&Spread::One(p[0]), c, state)
        } else {
            linear_lanes(&Spread::Each(p), c, state)
        }
    }

    fn stiffness(&self, p: &LinearParams, _overlap: f64, _r: f64) -> Stiffness {
        Stiffness {
            normal: p.normal_stiffness,
            shear: p.shear_stiffness,
            rolling: 0.0,
        }
    }

    fn normal_damping(&self, p: &LinearParams, m: f64, _overlap: f64, _r: f64) -> f64 {
        p.normal_damping.coefficient(m, p.normal_stiffness)
    }

    fn shear_damping(&self, p: &LinearParams, m: f64, _overlap: f64, _r: f64) -> f64 {
        p.shear_damping.coefficient(m, p.shear_stiffness)
    }

    fn uses_velocity_at_t(&self, p: &LinearParams) -> bool {
        p.normal_damping != Dashpot::None || p.shear_damping != Dashpot::None
    }
}

/// The parameters of [`LANES`] contacts: one pair's for all, or each lane's own.
enum Spread<'a> {
    One(&'a LinearParams),
    Each(&'a [&'a LinearParams; LANES]),
}

impl Spread<'_> {
    /// A parameter in every lane.
    #[inline(always)]
    fn get<T: Simd>(&self, t: T, field: impl Fn(&LinearParams) -> f64) -> F64s<T> {
        match self {
            Spread::One(p) => t.splat(field(p)),
            Spread::Each(p) => t.from_fn(|l| field(p[l])),
        }
    }
    /// A flag in every lane.
    #[inline(always)]
    fn flag<T: Simd>(&self, t: T, field: impl Fn(&LinearParams) -> bool) -> Mask<T> {
        match self {
            Spread::One(p) => t.mask(|_| field(p)),
            Spread::Each(p) => t.mask(|l| field(p[l])),
        }
    }
    /// A dashpot's coefficient in every lane, for effective masses `m` and stiffnesses `k`.
    #[inline(always)]
    fn dashpot<T: Simd>(&self, t: T, rule: impl Fn(&LinearParams) -> Dashpot, m: F64s<T>, k: F64s<T>) -> F64s<T> {
        match self {
            Spread::One(p) => rule(p).coefficient_lanes(t, m, k),
            Spread::Each(p) => {
                let (m, k) = (m.to_array(), k.to_array());
                t.from_fn(|l| rule(p[l]).coefficient(m[l], k[l]))
            }
        }
    }
}

/// [`LinearLaw::force`]'s steps for [`LANES`] contacts; the branches become selections.
#[inline(always)]
fn linear_lanes<D: Dim, T: Simd>(
    p: &Spread<'_>,
    c: &ContactLanes<D, T>,
    state: &mut [ShearForce<D::Vector>; LANES],
) -> OutputLanes<D, T> {
    let t = c.simd;
    let zero = t.splat(0.0);
    let half = t.splat(0.5);
    let dt = t.splat(c.dt);
    let kn = p.get(t, |q| q.normal_stiffness);
    let ks = p.get(t, |q| q.shear_stiffness);
    let m = c.effective_mass;
    let vn_now = c.normal_velocity_at_t;
    let tension = p.flag(t, |q| q.dashpot_tension);
    let after = tension.select(c.touch_after, t.splat(1.0));
    let weight = half * (c.touch_before + after);
    let cn = p.dashpot(t, |q| q.normal_damping, m, kn) * weight;
    let spring = kn * c.overlap;
    let pushed = spring - cn * vn_now;
    let fn_total = tension.select(pushed, pushed.max(zero));
    let fn_dashpot = fn_total - spring;
    let vt = c.relative_velocity - c.normal * c.relative_velocity.dot(c.normal);
    let forces: &mut [D::Vector; LANES] = ShearForce::peel_slice_mut(&mut state[..])
        .try_into()
        .expect("LANES states");
    let mut spring_shear = VectorLanes::<D, T>::from_lanes(t, forces);
    let friction_dissipated = update_shear_force_lanes::<D, T>(
        t,
        &mut spring_shear,
        c.normal,
        vt,
        ks,
        p.get(t, |q| q.friction) * fn_total.max(zero),
        c.dt,
    );
    spring_shear.store(forces);
    let cs = p.dashpot(t, |q| q.shear_damping, m, ks) * weight;
    let damped = friction_dissipated.eq(zero) & cs.gt(zero);
    let viscous = -fn_dashpot * vn_now * dt;
    OutputLanes {
        force: c.normal * fn_total + damped.select(spring_shear - vt * cs, spring_shear),
        normal_force: fn_total,
        strain_energy: half * spring * c.overlap + half * spring_shear.norm_squared() / ks,
        friction_dissipated,
        viscous_dissipated: damped.select(viscous + cs * vt.norm_squared() * dt, viscous),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem_core::{D2, D3};
    use proptest::prelude::*;

    /// One contact's draw: overlap, normal angle, relative velocity, stored shear force (its
    /// off-plane part turned by `tilt`), effective mass, and which of two materials it has.
    type Draw = (f64, f64, [f64; 3], [f64; 3], f64, f64, usize);

    fn contact() -> impl Strategy<Value = Draw> {
        (
            -1e-3..2e-3f64,
            0.0..6.3f64,
            prop::array::uniform3(-2.0..2.0f64),
            prop::array::uniform3(-50.0..50.0f64),
            prop::sample::select(vec![0.0, 1e-6, 0.3]),
            0.1..10.0f64,
            0..2usize,
        )
    }

    fn materials(rules: (usize, usize), tension: bool) -> [LinearParams; 2] {
        let dashpot = |k: usize| {
            [
                Dashpot::None,
                Dashpot::CriticalRatio(0.3),
                Dashpot::MassProportional(40.0),
            ][k]
        };
        let a = LinearParams::new(1e5, 4e4, 0.4)
            .unwrap()
            .with_normal_damping(dashpot(rules.0))
            .unwrap()
            .with_shear_damping(dashpot(rules.1))
            .unwrap()
            .with_dashpot_tension(tension);
        let b = LinearParams::new(3e6, 1e6, 0.0).unwrap();
        [a, b]
    }

    /// Lane `l` of `force_lanes` equals `force` on contact `l`, bit for bit: force, energies
    /// and the new state.
    fn lanes_equal_scalar<D: Dim>(draws: &[Draw], rules: (usize, usize), tension: bool, each: bool) {
        dem_core::for_each_simd!(|t| lanes_equal_scalar_with::<D, _>(t, draws, rules, tension, each));
    }

    fn lanes_equal_scalar_with<D: Dim, T: Simd>(
        t: T,
        draws: &[Draw],
        rules: (usize, usize),
        tension: bool,
        each: bool,
    ) {
        let mats = materials(rules, tension);
        let vec = |c: [f64; 3]| D::from_3d(glam::DVec3::from_array(c));
        let inputs: [ContactInput<D>; LANES] = std::array::from_fn(|l| {
            let (overlap, angle, v, _, _, m, _) = draws[l];
            let normal = vec([angle.cos(), angle.sin() * 0.6, angle.sin() * 0.8]);
            let normal = normal * (1.0 / normal.norm());
            ContactInput {
                normal,
                overlap,
                relative_velocity: vec(v),
                // A velocity at t of its own, so that a lane mixing the two fails.
                normal_velocity_at_t: 0.75 * vec(v).dot(normal) + 0.1,
                // Windows of a contact's first or last step in some lanes.
                touch_before: [1.0, 0.4, 2.0][l % 3],
                touch_after: [1.0, 1.0, 0.6][l % 3],
                relative_spin: D::Angular::ZERO,
                effective_radius: 0.5,
                effective_mass: m,
                dt: 1e-4,
            }
        });
        let states: [ShearForce<D::Vector>; LANES] = std::array::from_fn(|l| {
            let (_, _, _, f, tilt, _, _) = draws[l];
            let n = inputs[l].normal;
            let f = vec(f);
            ShearForce {
                force: f - n * f.dot(n) + n * (tilt * f.norm()),
            }
        });
        let params: [&LinearParams; LANES] = std::array::from_fn(|l| &mats[if each { draws[l].6 } else { 0 }]);
        let lanes = ContactLanes::<D, T> {
            normal: Lanes::from_lanes(t, &inputs.map(|c| c.normal)),
            overlap: t.from_fn(|l| inputs[l].overlap),
            relative_velocity: Lanes::from_lanes(t, &inputs.map(|c| c.relative_velocity)),
            normal_velocity_at_t: t.from_fn(|l| inputs[l].normal_velocity_at_t),
            touch_before: t.from_fn(|l| inputs[l].touch_before),
            touch_after: t.from_fn(|l| inputs[l].touch_after),
            effective_radius: t.splat(0.5),
            effective_mass: t.from_fn(|l| inputs[l].effective_mass),
            dt: 1e-4,
            simd: t,
        };
        let mut lane_states = states;
        let out = LinearLaw.force_lanes(&params, &lanes, &mut lane_states);
        let (force, normal) = (out.force.to_lanes(), out.normal_force.to_array());
        let energies = [out.strain_energy, out.friction_dissipated, out.viscous_dissipated].map(F64s::to_array);
        for l in 0..LANES {
            let mut state = states[l];
            let want = LinearLaw.force(params[l], &inputs[l], &mut state);
            assert_eq!(force[l], want.force, "lane {l}");
            assert_eq!(normal[l].to_bits(), want.normal_force.to_bits(), "lane {l}");
            let w = [want.strain_energy, want.friction_dissipated, want.viscous_dissipated];
            for (k, e) in energies.iter().enumerate() {
                assert_eq!(e[l].to_bits(), w[k].to_bits(), "lane {l}, energy {k}");
            }
            assert_eq!(lane_states[l], state, "lane {l}");
        }
    }

    proptest! {
        #[test]
        fn linear_lanes_equal_the_scalar_law(
            draws in prop::collection::vec(contact(), LANES),
            rules in (0..3usize, 0..3usize),
            tension: bool,
            each: bool,
        ) {
            lanes_equal_scalar::<D3>(&draws, rules, tension, each);
            lanes_equal_scalar::<D2>(&draws, rules, tension, each);
        }
    }
}
