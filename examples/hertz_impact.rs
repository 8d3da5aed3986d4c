//! A sphere (3D) or disc (2D, the sphere law applied to discs as in PFC2D) hitting a wall of
//! the same material at normal incidence under the Hertz-Mindlin law: contact time, peak
//! overlap and rebound speed against Hertz theory (dem_contact::analytic::hertz_impact),
//! for time steps from the critical estimate down to a hundredth of it.
//!
//! Material: E = 70 GPa, nu = 0.3, density 2700 kg/m^3 (aluminium); R = 10 mm; v = 1 m/s.
//!
//! `cargo run --release --example hertz_impact -- [--out DIR]`

use dem::contact::analytic::hertz_impact;
use dem::core::verify::{relative_error, ConvergenceTable, ImpactRecorder, Verdict};
use dem::prelude::*;
use dem_cli::{out_dir_from_args, Finish};
use std::time::Instant;

const YOUNG: f64 = 70e9;
const POISSON: f64 = 0.3;
const DENSITY: f64 = 2700.0;
const RADIUS: f64 = 0.01;
const SPEED: f64 = 1.0;

type Scene<D> = Simulation<D, ContactStage<D, HertzMindlin>>;

/// The wall z = 0 (3D) or y = 0 (2D).
trait Floor: WallDim {
    fn floor() -> Self::Wall;
}
impl Floor for D2 {
    fn floor() -> Wall2 {
        Wall2::line(DVec2::ZERO, DVec2::Y).expect("valid wall")
    }
}
impl Floor for D3 {
    fn floor() -> Wall3 {
        Wall3::plane(DVec3::ZERO, DVec3::Z).expect("valid wall")
    }
}

fn scene<D: Floor>() -> Scene<D> {
    let mut world = World::new(WorldConfig::<D>::default()).expect("valid settings");
    let up = D::DIM - 1;
    let mut x = D::Vector::ZERO;
    x.set(up, 1.05 * RADIUS);
    let mut v = D::Vector::ZERO;
    v.set(up, -SPEED);
    world
        .add_particle(ParticleDesc::<D>::with_density(x, RADIUS, DENSITY).velocity(v))
        .expect("valid particle");
    let material = ElasticMaterial::new(YOUNG, POISSON, 0.3).expect("valid material");
    let mut contacts = ContactStage::<D, _>::new(
        HertzMindlin::default(),
        PairTable::uniform(HertzParams::pair(&material, &material)),
    );
    contacts.add_wall(D::floor(), 0).expect("valid wall");
    Simulation::new(world, contacts)
}

struct Outcome {
    duration: Option<f64>,
    peak: f64,
    rebound: f64,
    energy_error: f64,
}

fn impact<D: Floor>(dt: f64, t_end: f64) -> Outcome {
    let mut sim = scene::<D>();
    sim.set_time_step(TimeStep::Fixed(dt)).expect("dt below the estimate");
    let up = D::DIM - 1;
    let mut rec = ImpactRecorder::new();
    let mut energy_error: f64 = 0.0;
    while sim.world.time() < t_end {
        let h = sim.world.particles().position()[0].get(up);
        rec.sample(sim.world.time(), RADIUS - h);
        sim.step().expect("stable run");
        energy_error = energy_error.max(sim.world.energy().relative_closure_error());
    }
    Outcome {
        duration: rec.duration(),
        peak: rec.peak_overlap,
        rebound: sim.world.particles().velocity()[0].get(up),
        energy_error,
    }
}

fn main() {
    let out = out_dir_from_args().expect("create --out directory");
    let start = Instant::now();
    let material = ElasticMaterial::new(YOUNG, POISSON, 0.3).expect("valid material");
    let e_star = HertzParams::pair(&material, &material).effective_young;
    let estimate_2d = scene::<D2>().estimate_time_step().expect("stiffness present");
    let estimate_3d = scene::<D3>().estimate_time_step().expect("stiffness present");
    let critical = estimate_2d.min(estimate_3d);
    println!("E* = {e_star:.4e} Pa, critical time step estimate {critical:.4e} s");
    let fractions = [1.0, 0.5, 0.25, 0.1, 0.05, 0.025, 0.01];
    let tolerance = 1e-5;
    let mut table = ConvergenceTable::new();
    let mut pass = true;
    let mut max_checked: f64 = 0.0;
    let mut csv = String::from("dim,dt,duration_err,peak_err,rebound_err,energy_closure,wall_s\n");
    let mut details = String::new();
    for (d, name) in [(2usize, "2D disc"), (3, "3D sphere")] {
        let mass = if d == 2 {
            DENSITY * D2::particle_volume(RADIUS)
        } else {
            DENSITY * D3::particle_volume(RADIUS)
        };
        let (t_c, delta) = hertz_impact(mass, RADIUS, e_star, SPEED);
        let t_end = 0.05 * RADIUS / SPEED + 1.5 * t_c;
        details.push_str(&format!(
            "{name}: m = {mass:.5e} kg, Hertz contact time {t_c:.6e} s, peak overlap {delta:.6e} m\n"
        ));
        for &f in &fractions {
            let dt = f * critical;
            let t0 = Instant::now();
            let o = if d == 2 {
                impact::<D2>(dt, t_end)
            } else {
                impact::<D3>(dt, t_end)
            };
            let wall = t0.elapsed().as_secs_f64();
            let e_dur = relative_error(o.duration, t_c);
            let e_peak = relative_error(Some(o.peak), delta);
            let e_reb = relative_error(Some(o.rebound), SPEED);
            let err = e_dur.max(e_peak).max(e_reb);
            table.push(name, dt, f, err, wall);
            csv.push_str(&format!(
                "{d},{dt},{e_dur},{e_peak},{e_reb},{},{wall}\n",
                o.energy_error
            ));
            if f == 0.01 {
                max_checked = max_checked.max(err);
                details.push_str(&format!(
                    "  at dt = 0.01 crit: contact time {:.6e} s, peak overlap {:.6e} m, rebound {:.6} m/s, \
                     energy closure {:.1e}\n",
                    o.duration.unwrap_or(f64::NAN),
                    o.peak,
                    o.rebound,
                    o.energy_error
                ));
            }
        }
    }
    println!("Hertz impact on a wall, error = max of contact time, peak overlap and rebound errors:");
    print!("{}", table.render());
    print!("\n{details}");
    pass &= table.check_orders(0.25, |_| 1.8);
    pass &= max_checked <= tolerance;
    if let Some(dir) = out {
        std::fs::write(dir.join("hertz_impact.csv"), csv).expect("write CSV");
    }
    let verdict = Verdict {
        case: "hertz_impact".into(),
        max_rel_error: max_checked,
        tolerance,
        wall_s: start.elapsed().as_secs_f64(),
        pass,
    };
    verdict.finish();
}
