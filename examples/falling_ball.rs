//! The lecture's first example: a ball (m = 1 kg) hanging on a spring (k = 1 N/m) under
//! gravity (g = 10 m/s^2), released from rest with the spring unstretched.
//!
//! Prints the step-by-step table of the first steps, then runs the undamped and locally damped
//! ball in 2D and 3D for time steps from the critical estimate down to a hundredth of it, against
//! the exact solution (dem_core::analytic), with the error, the wall time and the observed
//! order. Last line: the JSON verdict.
//!
//! `cargo run --release --example falling_ball -- [--out DIR]`

use dem::core::analytic::locally_damped_from_rest;
use dem::core::verify::{ConvergenceTable, Verdict};
use dem::prelude::*;
use dem::scenes::ball_on_spring;
use dem_cli::{out_dir_from_args, Finish};
use std::time::Instant;

const MASS: f64 = 1.0;
const STIFFNESS: f64 = 1.0;
const G: f64 = 10.0;
const DURATION: f64 = 25.0;

fn ball<D: Dim>(alpha: f64, dt: f64) -> Simulation<D, AnchorSprings<D>> {
    let mut gravity = D::Vector::ZERO;
    gravity.set(1, -G);
    let config = WorldConfig::<D> {
        gravity,
        local_damping: alpha,
        time_step: TimeStep::Fixed(dt),
        ..WorldConfig::default()
    };
    ball_on_spring(config, D::Vector::ZERO, MASS, STIFFNESS).expect("valid ball")
}

/// Runs to DURATION; returns the trajectory y(t_n) and the largest error relative to the
/// largest exact displacement.
fn run<D: Dim>(alpha: f64, dt: f64) -> (Vec<f64>, f64) {
    let mut sim = ball::<D>(alpha, dt);
    let omega = (STIFFNESS / MASS).sqrt();
    let y_eq = -MASS * G / STIFFNESS;
    let steps = (DURATION / dt).round() as u64;
    let mut ys = Vec::with_capacity(steps as usize);
    let mut max_err: f64 = 0.0;
    for n in 1..=steps {
        sim.step().expect("stable run");
        let y = sim.world.particles().position()[0].get(1);
        let (u, _) = locally_damped_from_rest(-y_eq, omega, alpha, n as f64 * dt);
        max_err = max_err.max((y - (y_eq + u)).abs());
        ys.push(y);
    }
    (ys, max_err / (2.0 * y_eq.abs()))
}

fn step_table() {
    let dt = 0.1;
    let mut sim = ball::<D2>(0.0, dt);
    println!("Step-by-step, undamped, dt = {dt} s (velocity at half steps, leapfrog):");
    println!(
        "{:>4} {:>6} {:>12} {:>12} {:>12} {:>14}",
        "step", "t (s)", "y(t) (m)", "F(t) (N)", "a(t) (m/s2)", "v(t+dt/2) (m/s)"
    );
    for n in 0..10 {
        let t = sim.world.time();
        let y = sim.world.particles().position()[0].y;
        sim.step().expect("stable");
        let f = sim.world.stage_forces().force[0].y - MASS * G;
        let v = sim.world.particles().velocity()[0].y;
        println!(
            "{:>4} {:>6.2} {:>12.6} {:>12.6} {:>12.6} {:>14.6}",
            n,
            t,
            y,
            f,
            f / MASS,
            v
        );
    }
    println!();
}

fn main() {
    let out = out_dir_from_args().expect("create --out directory");
    let start = Instant::now();
    step_table();

    let critical = 0.8 * (MASS / STIFFNESS).sqrt(); // the estimate, safety factor 0.8
    let fractions = [1.0, 0.5, 0.25, 0.1, 0.05, 0.025, 0.01];
    let alphas = [0.0, 0.1, 0.3, 0.7];
    let mut table = ConvergenceTable::new();
    let mut pass = true;
    let tolerance = 5e-3;
    let mut max_checked: f64 = 0.0;
    let mut csv = String::from("dim,alpha,dt,rel_error,wall_s\n");
    for &alpha in &alphas {
        for &f in &fractions {
            let dt = f * critical;
            let t0 = Instant::now();
            let (y2, e2) = run::<D2>(alpha, dt);
            let w2 = t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            let (y3, e3) = run::<D3>(alpha, dt);
            let w3 = t1.elapsed().as_secs_f64();
            if y2 != y3 {
                println!("2D and 3D trajectories differ at alpha = {alpha}, dt = {dt}");
                pass = false;
            }
            table.push(&format!("2D alpha={alpha}"), dt, f, e2, w2);
            table.push(&format!("3D alpha={alpha}"), dt, f, e3, w3);
            csv.push_str(&format!("2,{alpha},{dt},{e2},{w2}\n3,{alpha},{dt},{e3},{w3}\n"));
            if f == 0.01 {
                max_checked = max_checked.max(e2).max(e3);
            }
        }
    }
    println!("Falling ball on a spring, t = 0..{DURATION} s, error = max |y - y_exact| / 20 m:");
    print!("{}", table.render());
    // Undamped: second order. Damped: the damping force switches sign when the velocity
    // reverses, which the scheme sees up to one step late, so the order drops to one.
    println!();
    pass &= table.check_orders(0.25, |v| if v.ends_with("alpha=0") { 1.9 } else { 0.8 });
    pass &= max_checked <= tolerance;
    if let Some(dir) = out {
        std::fs::write(dir.join("falling_ball.csv"), csv).expect("write CSV");
    }
    let verdict = Verdict {
        case: "falling_ball".into(),
        max_rel_error: max_checked,
        tolerance,
        wall_s: start.elapsed().as_secs_f64(),
        pass,
    };
    verdict.finish();
}
