//! The lecture's second example: two balls (m = 1 kg, R = 0.3 m, linear contact k = 1 N/m),
//! 1 m apart, one moving at 0.5 m/s towards the other. Contact detection, contact duration,
//! peak overlap and exit velocities against the exact solution; with a normal dashpot
//! (critical ratio beta, allowed to pull), the restitution coefficient against
//! e = exp(-pi beta / sqrt(1 - beta^2)). 2D and 3D, time steps from the critical estimate
//! (which dashpots shorten) down to a hundredth of it; second order in every case.
//!
//! The lecture's soft spring lets the balls overlap by 0.354 m, more than their radius, so
//! the stage's overlap guard is widened for this scene.
//!
//! `cargo run --release --example colliding_balls -- [--out DIR]`

use dem::contact::analytic::{linear_dashpot_duration, linear_dashpot_restitution};
use dem::core::verify::{relative_error, ConvergenceTable, ImpactRecorder, Verdict};
use dem::prelude::*;
use dem_cli::{out_dir_from_args, Finish};
use std::time::Instant;

const MASS: f64 = 1.0;
const RADIUS: f64 = 0.3;
const K: f64 = 1.0;
const SPEED: f64 = 0.5;
const GAP_CENTRES: f64 = 1.0;

struct Outcome {
    start: Option<f64>,
    duration: Option<f64>,
    peak: f64,
    exit: (f64, f64),
}

type Scene<D> = Simulation<D, ContactStage<D, LinearLaw>>;

fn scene<D: WallDim>(beta: f64) -> Scene<D> {
    let mut world = World::new(WorldConfig::<D>::default()).expect("valid settings");
    let mut v = D::Vector::ZERO;
    v.set(0, SPEED);
    let mut x1 = D::Vector::ZERO;
    x1.set(0, GAP_CENTRES);
    world
        .add_particles([
            ParticleDesc::<D>::new(D::Vector::ZERO, RADIUS, MASS).velocity(v),
            ParticleDesc::<D>::new(x1, RADIUS, MASS),
        ])
        .expect("valid balls");
    let mut params = LinearParams::new(K, K, 0.0).expect("valid law");
    if beta > 0.0 {
        params = params
            .with_normal_damping(Dashpot::CriticalRatio(beta))
            .expect("valid dashpot")
            .with_dashpot_tension(true);
    }
    let settings = ContactSettings {
        max_overlap_fraction: 2.0,
        ..ContactSettings::default()
    };
    let contacts = ContactStage::<D, _>::new(LinearLaw, PairTable::uniform(params))
        .with_settings(settings)
        .expect("valid settings");
    Simulation::new(world, contacts)
}

fn collide<D: WallDim>(beta: f64, dt: f64) -> Outcome {
    let mut sim = scene::<D>(beta);
    sim.set_time_step(TimeStep::Fixed(dt)).expect("dt below the estimate");
    let mut rec = ImpactRecorder::new();
    let t_end = 0.8 + 2.3 * linear_dashpot_duration(0.5 * MASS, K, beta);
    let steps = (t_end / dt).ceil() as u64;
    for _ in 0..steps {
        let p = sim.world.particles();
        let overlap = 2.0 * RADIUS - (p.position()[1] - p.position()[0]).norm();
        rec.sample(sim.world.time(), overlap);
        sim.step().expect("stable run");
    }
    let p = sim.world.particles();
    Outcome {
        start: rec.start,
        duration: rec.duration(),
        peak: rec.peak_overlap,
        exit: (p.velocity()[0].get(0), p.velocity()[1].get(0)),
    }
}

fn main() {
    let out = out_dir_from_args().expect("create --out directory");
    let start = Instant::now();
    let m_eff = 0.5 * MASS;
    // The estimate (safety factor 0.8) from k_n + k_s and the rotational stiffness k_s R^2; the
    // sphere's smaller inertia makes 3D the tighter one, and both dimensions use it.
    // Dashpots shorten the estimate; each damping ratio steps from its own.
    let critical_for = |beta: f64| {
        let estimate_2d = scene::<D2>(beta).estimate_time_step().expect("stiffness present");
        let estimate_3d = scene::<D3>(beta).estimate_time_step().expect("stiffness present");
        estimate_2d.min(estimate_3d)
    };
    let fractions = [1.0, 0.5, 0.25, 0.1, 0.05, 0.025, 0.01];
    let betas = [0.0, 0.1, 0.3, 0.7];
    let tolerance = 2e-5;
    let mut table = ConvergenceTable::new();
    let mut pass = true;
    let mut max_checked: f64 = 0.0;
    let mut csv = String::from("dim,beta,dt,start_err,duration_err,peak_err,exit_err,wall_s\n");
    println!("Exact: contact at t = 0.8 s; elastic: duration pi/sqrt(2) = 2.2214 s, peak overlap 0.3536 m,");
    println!("exit velocities (0, 0.5) m/s. Damped: e = exp(-pi beta/sqrt(1-beta^2)), v = 0.25 (1 -/+ e).\n");
    let mut details = String::new();
    for &beta in &betas {
        let critical = critical_for(beta);
        println!("beta = {beta}: critical time step estimate {critical:.6} s");
        let e = linear_dashpot_restitution(beta);
        let exact_duration = linear_dashpot_duration(m_eff, K, beta);
        let exact_exit = (0.25 * (1.0 - e), 0.25 * (1.0 + e));
        // Peak overlap of the damped oscillator delta(t) = (v/w_d) exp(-beta w t) sin(w_d t).
        let w = (K / m_eff).sqrt();
        let wd = w * (1.0 - beta * beta).sqrt();
        let t_peak = (wd / (beta * w)).atan() / wd;
        let exact_peak = if beta > 0.0 {
            SPEED / wd * (-beta * w * t_peak).exp() * (wd * t_peak).sin()
        } else {
            SPEED / w
        };
        for &f in &fractions {
            let dt = f * critical;
            let mut errors = [0.0f64; 2];
            let mut outcomes = Vec::new();
            for (d, err) in errors.iter_mut().enumerate() {
                let t0 = Instant::now();
                let o = if d == 0 {
                    collide::<D2>(beta, dt)
                } else {
                    collide::<D3>(beta, dt)
                };
                let wall = t0.elapsed().as_secs_f64();
                let e_start = relative_error(o.start, 0.8);
                let e_dur = relative_error(o.duration, exact_duration);
                let e_peak = relative_error(Some(o.peak), exact_peak);
                let e_exit = ((o.exit.0 - exact_exit.0).abs() + (o.exit.1 - exact_exit.1).abs()) / SPEED;
                *err = e_start.max(e_dur).max(e_peak).max(e_exit);
                let dim = if d == 0 { "2D" } else { "3D" };
                table.push(&format!("{dim} beta={beta}"), dt, f, *err, wall);
                csv.push_str(&format!(
                    "{},{beta},{dt},{e_start},{e_dur},{e_peak},{e_exit},{wall}\n",
                    d + 2
                ));
                if f == 0.01 {
                    details.push_str(&format!(
                        "{dim} beta={beta}: start {:.6} s, duration {:.6} s (exact {exact_duration:.6}), peak {:.6} m \
                         (exact {exact_peak:.6}), exit ({:.6}, {:.6}) m/s (exact ({:.6}, {:.6})), e = {:.6} (exact {e:.6})\n",
                        o.start.unwrap_or(f64::NAN),
                        o.duration.unwrap_or(f64::NAN),
                        o.peak,
                        o.exit.0,
                        o.exit.1,
                        exact_exit.0,
                        exact_exit.1,
                        (o.exit.1 - o.exit.0) / SPEED
                    ));
                }
                outcomes.push(o.exit);
            }
            if outcomes[0] != outcomes[1] {
                println!("2D and 3D differ at beta = {beta}, dt = {dt}");
                pass = false;
            }
            if f == 0.01 {
                max_checked = max_checked.max(errors[0]).max(errors[1]);
            }
        }
    }
    println!("Colliding balls, error = max of start, duration, peak overlap and exit velocity errors:");
    print!("{}", table.render());
    // The references' check (damped impacts, as in Chung & Ooi 2011): the restitution at
    // dt = t_c / 100 within 1%, up to high damping. Measured here: relative errors 1.5e-4
    // (beta = 0.1) to 1.7e-3 (0.7), where the half-step dashpot gave 1.5e-3 to 9.5e-2; at
    // beta = 0.9 (e = 0.0015) the absolute error is 5e-5, where it was 1.2e-3.
    println!("\nRestitution at dt = t_c/100 (t_c the damped contact time), 2D:");
    println!(
        "{:>6} {:>10} {:>10} {:>10} {:>10} {:>9}",
        "beta", "exact", "got", "abs_err", "rel_err", "wall_s"
    );
    let (mut relative, mut absolute) = (0.0f64, 0.0f64);
    for beta in [0.1, 0.3, 0.5, 0.7, 0.9] {
        let exact = linear_dashpot_restitution(beta);
        let dt = linear_dashpot_duration(m_eff, K, beta) / 100.0;
        let t0 = Instant::now();
        let o = collide::<D2>(beta, dt);
        let wall = t0.elapsed().as_secs_f64();
        let got = (o.exit.1 - o.exit.0) / SPEED;
        let (abs_err, rel_err) = ((got - exact).abs(), (got / exact - 1.0).abs());
        if exact >= 0.01 {
            relative = relative.max(rel_err);
        } else {
            absolute = absolute.max(abs_err);
        }
        println!("{beta:>6} {exact:>10.6} {got:>10.6} {abs_err:>10.2e} {rel_err:>10.2e} {wall:>9.2e}");
    }
    pass &= relative <= 2e-3 && absolute <= 1e-4;
    println!("\nAt dt = 0.01 crit:\n{details}");
    // Second order, elastic (zero crossings interpolated) and damped: the dashpot takes the
    // velocity at t predicted from the last acceleration, weighted by the time the balls
    // touch in the step's window where the contact begins and ends (with the half-step
    // velocity and no weighting, as in PFC, the damped cases were first order: 0.8-1.4).
    pass &= table.check_orders(0.25, |_| 1.8);
    pass &= max_checked <= tolerance;
    if let Some(dir) = out {
        std::fs::write(dir.join("colliding_balls.csv"), csv).expect("write CSV");
    }
    let verdict = Verdict {
        case: "colliding_balls".into(),
        max_rel_error: max_checked,
        tolerance,
        wall_s: start.elapsed().as_secs_f64(),
        pass,
    };
    verdict.finish();
}
