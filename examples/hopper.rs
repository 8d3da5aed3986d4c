//! The lecture's granular hopper and a Beverloo study (`dem_lab::Silo`).
//!
//! Part 1, the lecture's figure: 200 discs, Kn = Ks = 1e8 N/m, mu = 2.5. The geometry as read
//! from the figure's dimensions: a bin 0.5 m wide with vertical walls 0.3 m high, over a
//! converging section 0.3 m high down to an outlet 0.1 m wide; the 0.2 m is read as the fall
//! below the outlet to where discharged discs count (they count once below the outlet here and
//! collect on a floor further down). A servo-controlled lid loads the material to 2.5 MN (per
//! metre of thickness) with the gate closed, then the gate opens and the material discharges
//! under gravity and the lid. Written to --out: the discharged mass over time (CSV) and VTK
//! frames. (With an outlet under three grain diameters and friction 2.5 the flow arches.)
//!
//! Part 2: flat-bottomed silos of 2400 discs (d = 10 mm, mu = 0.5) discharging through outlets
//! of 6.5 to 12 diameters under gravity (at 5 diameters 2D discs clog intermittently: other
//! seeds gave a fifth of the rate, so the smallest outlet sits above that regime); the steady rates fitted by Beverloo's law for 2D,
//! W = C rho_b sqrt(g) (D - k d)^(3/2), with the constants C and k reported. Checks, set from
//! the spread over the seeds 11, 12 and 13 (2026-12-18: C = 1.028, 1.035, 0.975; k = 1.908,
//! 1.947, 1.694; the law's largest misfit 3.35%, 0.96%, 1.95%) with a margin: the rate grows
//! with the outlet, the law fits every rate within 5%, C lies in 0.9-1.1 and k in 1.4-2.2
//! (for discs Janda et al. 2012 report C of order 1 and k between 1 and 3).
//!
//! `cargo run --release --example hopper -- [--seed N] [--out DIR]` (`--seed`: the silos'
//! placement, default 11)

use dem::core::verify::{linear_fit, Verdict};
use dem::core::History;
use dem::lab::beverloo_fit;
use dem::lab::packing::UniformRadii;
use dem::lab::{Silo, SiloSpec};
use dem_cli::{out_dir_from_args, parsed_flag, Finish};
use std::path::Path;
use std::time::Instant;

/// Discharges `silo` for at most `t_max` s (or until 95% is out); samples (time, mass out)
/// every `every` steps and writes a VTK frame every `frame` samples when `out` is given.
fn discharge(silo: &mut Silo, t_max: f64, every: u64, out: Option<(&Path, &str, usize)>) -> History {
    let mut h = History::new(&["time", "discharged_mass"]);
    let t0 = silo.sim.world.time();
    let total = silo.total_mass();
    let mut sample = 0usize;
    while silo.sim.world.time() - t0 < t_max && silo.discharged_mass() < 0.95 * total {
        silo.sim.run(every).expect("stable discharge");
        let collected = silo.collect().expect("valid collection");
        h.record(&[silo.sim.world.time() - t0, collected]).expect("two columns");
        if let Some((dir, name, frame)) = out {
            if sample.is_multiple_of(frame) {
                let path = dir.join(format!("{name}_{:04}.vtk", sample / frame));
                dem::vtk::write_particles(&path, &silo.sim.world).expect("write VTK");
            }
        }
        sample += 1;
    }
    h
}

/// Least-squares slope of mass against time over the samples with 15-55% of `total` out.
fn steady_rate(h: &History, total: f64) -> Option<f64> {
    let (t, m) = (h.column("time")?, h.column("discharged_mass")?);
    let pts: Vec<(f64, f64)> = t
        .into_iter()
        .zip(m)
        .filter(|&(_, m)| m >= 0.15 * total && m <= 0.55 * total)
        .collect();
    if pts.len() < 3 {
        return None;
    }
    linear_fit(&pts).map(|(slope, _)| slope)
}

fn main() {
    let out = out_dir_from_args().expect("create --out directory");
    let seed: u64 = parsed_flag("seed", 11).expect("--seed N");
    let start = Instant::now();

    // Part 1: the lecture's hopper.
    let lecture = SiloSpec {
        width: 0.5,
        bin_height: 0.3,
        fill_height: 1.0,
        funnel_height: 0.3,
        outlet: 0.1,
        radii: UniformRadii::new(0.014, 0.02).expect("valid radii"),
        count: 200,
        density: 2650.0,
        stiffness: (1e8, 1e8),
        friction: 2.5,
        seed: 5,
        // The lecture's load and stiffness give overlaps of 2 sigma / k = 10% of the radius on
        // average under the lid (in 2D, whatever the disc size) and peaks near half the radius.
        max_overlap: 0.8,
    };
    let mut hopper = Silo::fill(lecture).expect("hopper filled");
    println!("filled in {:.1} s", start.elapsed().as_secs_f64());
    hopper.load(2.5e6).expect("lid loaded");
    let lid = hopper.lid_force().expect("a lid");
    println!(
        "lecture hopper: {} discs ({:.2} kg/m) settled and loaded by the lid to {:.4} MN in {:.1} s",
        hopper.sim.world.particles().len(),
        hopper.total_mass(),
        lid / 1e6,
        start.elapsed().as_secs_f64()
    );
    hopper.open().expect("gate opened");
    let frames = out.as_deref().map(|d| (d, "hopper", 10usize));
    let record = discharge(&mut hopper, 3.0, 200, frames);
    let times = record.column("time").unwrap_or_default();
    let mass = record.column("discharged_mass").unwrap_or_default();
    println!("{:>8} {:>16}", "t (s)", "discharged (kg/m)");
    for k in (0..times.len()).step_by((times.len() / 12).max(1)) {
        println!("{:8.3} {:16.3}", times[k], mass[k]);
    }
    let out_fraction = hopper.discharged_mass() / hopper.total_mass();
    println!(
        "discharged {:.1}% of the mass in {:.3} s{}",
        100.0 * out_fraction,
        times.last().copied().unwrap_or(0.0),
        if out_fraction < 0.95 {
            " (the outlet, under three grain diameters, arches with friction 2.5)"
        } else {
            ""
        }
    );
    if let Some(dir) = &out {
        record.write_csv(&dir.join("hopper_discharge.csv")).expect("write CSV");
    }

    // Part 2: Beverloo.
    let d = 0.01;
    let outlets = [0.065, 0.08, 0.1, 0.12];
    let mut rates = Vec::new();
    let mut rho_b = 0.0;
    println!("\nflat-bottomed silo, 2400 discs of d = {d} m, mu = 0.5:");
    println!("{:>10} {:>8} {:>16} {:>10}", "D (m)", "D/d", "W (kg/(m s))", "wall (s)");
    for &outlet in &outlets {
        let t0 = Instant::now();
        let spec = SiloSpec {
            width: 0.4,
            bin_height: 1.0,
            fill_height: 1.0,
            funnel_height: 0.0,
            outlet,
            radii: UniformRadii::new(0.0045, 0.0055).expect("valid radii"),
            count: 2400,
            density: 2650.0,
            stiffness: (1e7, 1e7),
            friction: 0.5,
            seed,
            max_overlap: 0.5,
        };
        let mut silo = Silo::fill(spec).expect("silo filled");
        rho_b = silo.bulk_density();
        silo.open().expect("gate opened");
        let h = discharge(&mut silo, 10.0, 100, None);
        let w = steady_rate(&h, silo.total_mass()).unwrap_or(f64::NAN);
        println!(
            "{outlet:10.3} {:8.1} {w:16.3} {:10.2}",
            outlet / d,
            t0.elapsed().as_secs_f64()
        );
        rates.push(w);
    }
    let fit = beverloo_fit(&outlets, &rates, d, rho_b, 9.81);
    let pass = rates.iter().all(|w| w.is_finite()) && rates.windows(2).all(|w| w[1] > w[0]);
    let (c, k) = fit.unwrap_or((f64::NAN, f64::NAN));
    println!("bulk density {rho_b:.1} kg/m^3; Beverloo fit: C = {c:.3}, k = {k:.3}");
    // The fit's own residual: the largest relative misfit of the fitted law to the rates.
    let misfit = outlets
        .iter()
        .zip(&rates)
        .map(|(&o, &w)| ((c * rho_b * 9.81f64.sqrt() * (o - k * d).max(0.0).powf(1.5)) - w).abs() / w)
        .fold(0.0, f64::max);
    println!("largest misfit of the fitted law: {:.2}%", 100.0 * misfit);
    let tolerance = 0.05;
    Verdict {
        case: "hopper".into(),
        max_rel_error: misfit,
        tolerance,
        wall_s: start.elapsed().as_secs_f64(),
        pass: pass && misfit < tolerance && (0.9..1.1).contains(&c) && (1.4..2.2).contains(&k),
    }
    .finish();
}
