//! Platens: a pair of walls (material 1) on the two ends of a sample along one axis,
//! approaching each other at a constant speed, and the load the sample puts on them; the
//! loading of the UCS and Brazilian tests, and how it ends.

use crate::genesis::{grain_extent, RockSimulation};
use crate::LabError;
use dem_contact::WallDim;
use dem_core::{non_negative, open_fraction, positive, InputError, Vector};

/// How platens load a sample.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Loading {
    /// Rate of the platens' approach relative to their first distance (1/s, > 0): the axial
    /// strain rate of a UCS test.
    pub strain_rate: f64,
    /// The test ends once the load has fallen below this fraction of the peak after it, in
    /// (0, 1) (PFC's examples: 0.8).
    pub stop_fraction: f64,
    /// ... or once the platens have closed by this fraction of their first distance.
    pub max_strain: f64,
    /// Closure (as a fraction of the first distance) between records (> 0).
    pub record_strain: f64,
    /// Friction coefficient between the platens and the grains (>= 0). Frictionless platens
    /// let a coarse sample (L5: three or four grains on each end) tilt between them as a
    /// rigid body, a mechanism that ends a UCS test at a few MPa.
    pub platen_friction: f64,
}

impl Default for Loading {
    /// 0.02 /s (quasi-static for the metre-scale granite samples of the `ucs` example: halving
    /// it moves the mean peak of three seeds by 0.4% at L20), to 70% of the peak, at most 3%
    /// closure, a record every 2e-5 of it, platens with the 2004 granite's grain friction 0.5.
    fn default() -> Self {
        Self {
            strain_rate: 0.02,
            stop_fraction: 0.7,
            max_strain: 0.03,
            record_strain: 2e-5,
            platen_friction: 0.5,
        }
    }
}

impl Loading {
    /// Checks the values.
    pub fn validate(&self) -> Result<(), InputError> {
        positive("strain rate", self.strain_rate)?;
        positive("maximum strain", self.max_strain)?;
        positive("record strain", self.record_strain)?;
        non_negative("platen friction", self.platen_friction)?;
        open_fraction("stop fraction", self.stop_fraction)?;
        Ok(())
    }

    /// True when a test whose load is `load` after the peak `peak`, at closure `strain`, is
    /// over.
    pub fn is_over(&self, load: f64, peak: f64, strain: f64) -> bool {
        (peak > 0.0 && load < self.stop_fraction * peak) || strain >= self.max_strain
    }
}

/// Two platens on a sample's ends along `axis`.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Platens {
    low: usize,
    high: usize,
    axis: usize,
    /// Their distance when placed (m).
    placed_gap: f64,
    /// Their closure when the loading started (m), and their distance then.
    origin: f64,
    start_gap: f64,
    /// Steps between records.
    record_every: u64,
}

impl Platens {
    /// Places platens of friction `loading.platen_friction` (wall material 1) on the grains'
    /// extremes along `axis` and starts them ([`Platens::start`]).
    pub fn install<D: WallDim>(sim: &mut RockSimulation<D>, axis: usize, loading: &Loading) -> Result<Self, LabError> {
        let (lo, hi) = grain_extent(sim.world.particles());
        let low = D::half_space(lo, D::unit(axis))?;
        let high = D::half_space(hi, D::unit(axis) * -1.0)?;
        Self::install_walls(sim, axis, loading, (low, high), hi.get(axis) - lo.get(axis))
    }

    /// As [`Platens::install`], with curved jaws ([`WallDim::jaw`]) of radius `radius_ratio`
    /// times the disc's spanning `half_angle` either side of the loading axis, instead of flat
    /// platens: for a disc (2D) or a cylinder along z (3D) loaded across a diameter along
    /// `axis` (x or y). The ISRM method's jaws have 1.5 times the disc's radius.
    pub fn install_jaws<D: WallDim>(
        sim: &mut RockSimulation<D>,
        axis: usize,
        loading: &Loading,
        radius_ratio: f64,
        half_angle: f64,
    ) -> Result<Self, LabError> {
        if axis > 1 {
            return Err(InputError::OutOfRange {
                what: "jaw loading axis",
                range: "x or y (0 or 1): the disc's plane",
                value: axis as f64,
            }
            .into());
        }
        positive("jaw radius ratio", radius_ratio)?;
        let (lo, hi) = grain_extent(sim.world.particles());
        let across = 1 - axis;
        let disc = 0.25 * ((hi.get(0) - lo.get(0)) + (hi.get(1) - lo.get(1)));
        let radius = radius_ratio * disc;
        // The z span reaches past the cylinder's ends.
        let z = if D::DIM == 3 {
            let margin = 0.1 * (hi.get(2) - lo.get(2)).max(disc);
            (lo.get(2) - margin, hi.get(2) + margin)
        } else {
            (0.0, 0.0)
        };
        let middle = 0.5 * (lo.get(across) + hi.get(across));
        // Each jaw first where its circle holds every grain (its centre on the axis at c, side
        // s = -1 low, +1 high: the farthest of s x_a - sqrt((R_jaw - r)^2 - dx^2) over the
        // grains, x_a along the axis, dx across, times s), which no grain overlaps (its pieces
        // lie on or outside the circle); then moved towards the disc by its gap to the nearest
        // grain until that gap closes: a move by the gap brings no grain closer than it, so
        // none overlaps, and the jaw ends touching the grain under its arc that bounds it.
        let p = sim.world.particles();
        let toward = D::unit(axis);
        let shape = |c: f64, side: f64| {
            let mut at = lo;
            at.set(across, middle);
            at.set(axis, c);
            D::jaw(at, toward * side, radius, half_angle, 64, z)
        };
        let place = |side: f64| -> Result<(f64, D::Wall), InputError> {
            let reach = p.position().iter().zip(p.radius()).filter_map(|(x, &r)| {
                let (dx, free) = (x.get(across) - middle, radius - r);
                (dx.abs() < free).then(|| side * x.get(axis) - (free * free - dx * dx).sqrt())
            });
            let mut c = side * reach.fold(f64::NEG_INFINITY, f64::max);
            if !c.is_finite() {
                return Err(InputError::InvalidShape {
                    what: "jaws",
                    detail: format!("no grain fits a jaw of radius {radius} m"),
                });
            }
            for _ in 0..100 {
                let wall = shape(c, side)?;
                let gap = (0..p.len())
                    .filter_map(|i| {
                        dem_contact::wall_distance::<D>(&wall, p.position()[i]).map(|w| w.0 - p.radius()[i])
                    })
                    .fold(f64::INFINITY, f64::min);
                if gap <= 1e-12 * radius {
                    return Ok((c, wall));
                }
                c -= side * gap;
            }
            Ok((c, shape(c, side)?))
        };
        let ((c_low, low), (c_high, high)) = (place(-1.0)?, place(1.0)?);
        let gap = (c_high + radius) - (c_low - radius);
        Self::install_walls(sim, axis, loading, (low, high), gap)
    }

    /// Adds `walls` (low, then high) of wall material 1 with the loading's platen friction,
    /// `gap` apart along `axis`, and starts them.
    fn install_walls<D: WallDim>(
        sim: &mut RockSimulation<D>,
        axis: usize,
        loading: &Loading,
        (low, high): (D::Wall, D::Wall),
        gap: f64,
    ) -> Result<Self, LabError> {
        loading.validate()?;
        let contacts = &mut sim.stages.0;
        let mut params = contacts.params().clone();
        let mut platen = *params.get(0, 0);
        platen.friction = loading.platen_friction;
        params.set(0, 1, platen)?;
        contacts.set_params(params)?;
        let low = contacts.add_wall(low, 1)?;
        let high = contacts.add_wall(high, 1)?;
        let mut platens = Self::on_walls((low, high), axis, gap);
        platens.start(sim, loading)?;
        Ok(platens)
    }

    /// Walls `low` and `high` of the contact stage, placed `gap` apart along `axis` (normals
    /// +axis and -axis), as platens at rest.
    pub fn on_walls((low, high): (usize, usize), axis: usize, gap: f64) -> Self {
        Self {
            low,
            high,
            axis,
            placed_gap: gap,
            origin: 0.0,
            start_gap: gap,
            record_every: 1,
        }
    }

    /// Sets them approaching at `loading.strain_rate` times their distance now (half each),
    /// whatever moved them before (a servo); strain is measured from here, and the energy
    /// ledger is rebased so that it covers the test.
    pub fn start<D: WallDim>(&mut self, sim: &mut RockSimulation<D>, loading: &Loading) -> Result<(), LabError> {
        loading.validate()?;
        self.origin = self.closure(sim);
        self.start_gap = self.placed_gap - self.origin;
        let speed = loading.strain_rate * self.start_gap;
        let (axis, contacts) = (D::unit(self.axis), &mut sim.stages.0);
        contacts.set_wall_velocity(self.low, axis * (0.5 * speed), Default::default())?;
        contacts.set_wall_velocity(self.high, axis * (-0.5 * speed), Default::default())?;
        let dt = sim.estimate_time_step().ok_or(dem_core::StepError::NoStiffness)?;
        sim.world.rebase_energy();
        self.record_every = ((loading.record_strain / (loading.strain_rate * dt)).round() as u64).max(1);
        Ok(())
    }

    /// Their distance when the loading started (m).
    pub fn initial_gap(&self) -> f64 {
        self.start_gap
    }

    /// Their distance now (m).
    pub fn gap<D: WallDim>(&self, sim: &RockSimulation<D>) -> f64 {
        self.placed_gap - self.closure(sim)
    }

    /// Steps between records, from the loading's record strain.
    pub fn record_every(&self) -> u64 {
        self.record_every
    }

    /// How far they have closed since placed (m).
    fn closure<D: WallDim>(&self, sim: &RockSimulation<D>) -> f64 {
        let walls = sim.stages.0.walls();
        let d = |k: usize| walls[k].displacement().get(self.axis);
        d(self.low) - d(self.high)
    }

    /// Their closure since the loading started, as a fraction of their distance then.
    pub fn strain<D: WallDim>(&self, sim: &RockSimulation<D>) -> f64 {
        (self.closure(sim) - self.origin) / self.start_gap
    }

    /// The compressive load on them (N; 2D: per unit thickness), the mean of the two.
    pub fn load<D: WallDim>(&self, sim: &RockSimulation<D>) -> f64 {
        let walls = sim.stages.0.walls();
        let n = D::unit(self.axis);
        0.5 * (walls[self.low].stress(n, 1.0) + walls[self.high].stress(n * -1.0, 1.0))
    }
}
