//! Cundall & Strack's (1979) nine-disc test as the lecture gives it (`dem::scenes::nine_disc`):
//! nine discs of radius 1 m in a 6 m x 6 m box, contact stiffness from ball and wall
//! stiffness 1e5 N/m, friction 0.5, local damping 0.7. Biaxial loading: the four walls move
//! inwards at 0.001 m/s; loading stops after 300 cycles, then the assembly is cycled to
//! equilibrium.
//!
//! What is exact for this geometry. With frictionless walls (PFC's default wall friction is 0
//! and a contact takes the smaller friction), every row and every column is a chain of four
//! contacts in series (wall, three discs, wall) loaded by the two walls' displacements u: every
//! contact carries F = k (2u) / 4, shear forces vanish, and each wall carries 3F. With
//! frictional walls (mu = 0.5), the corner discs, pushed along the walls they touch, load the
//! wall contacts in shear and the chains share load: no longer uniform, but still symmetric
//! (opposite walls equal and opposite, x and y alike) and, below the slip limit, elastic.
//! Printed: the contact forces, and the error against F as the unbalanced-force ratio target
//! tightens, with the run time. Written to --out: force networks (PNG), forces (CSV) and the
//! final state as VTK (particles, contacts, walls) for ParaView.
//!
//! `cargo run --release --example nine_disc -- [--out DIR]`

use dem::contact::analytic::series_chain_force;
use dem::contact::measure::{average_stress, Region};
use dem::core::verify::{ConvergenceTable, Verdict};
use dem::prelude::*;
use dem::scenes::{nine_disc, NINE_DISC_WALLS};
use dem_cli::{out_dir_from_args, Finish};
use std::time::Instant;

type Scene = dem::Simulation<D2, ContactStage<D2, LinearLaw>>;

/// Loads the box, stops, and cycles to ever tighter ratios; returns the scene, the exact chain
/// force and the convergence rows (error against the chain force).
fn run_case(wall_friction: f64, table: &mut ConvergenceTable) -> (Scene, f64) {
    let mut sim = nine_disc(wall_friction).expect("valid scene");
    let [left, right, bottom, top] = NINE_DISC_WALLS;
    let speed = 0.001;
    for (wall, v) in [
        (left, DVec2::new(speed, 0.0)),
        (right, DVec2::new(-speed, 0.0)),
        (bottom, DVec2::new(0.0, speed)),
        (top, DVec2::new(0.0, -speed)),
    ] {
        sim.stages.set_wall_velocity(wall, v, 0.0).expect("valid wall");
    }
    sim.run(300).expect("stable loading");
    for wall in NINE_DISC_WALLS {
        sim.stages
            .set_wall_velocity(wall, DVec2::ZERO, 0.0)
            .expect("valid wall");
    }
    // The walls' travel over the 300 cycles (automatic time step: read, not assumed).
    let u = |w: usize| sim.stages.wall(w).expect("wall").displacement();
    let (ux, uy) = (u(left).x - u(right).x, u(bottom).y - u(top).y);
    let k = sim.stages.params().get(0, 0).normal_stiffness;
    let f = series_chain_force(k, 4, ux);
    println!(
        "wall friction {wall_friction}: after 300 cycles (t = {:.3} s) the walls moved {ux:.6} m (x) and {uy:.6} m \
         (y) in all; chain force F = k 2u / 4 = {f:.6} N",
        sim.world.time()
    );
    let variant = if wall_friction == 0.0 {
        "frictionless walls".to_string()
    } else {
        format!("walls mu={wall_friction}: deviation")
    };
    for ratio in [1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8] {
        let t0 = Instant::now();
        sim.solve_ratio(ratio, 10, 1_000_000).expect("equilibrium reached");
        table.push(&variant, ratio, 1.0, chain_error(&sim, f), t0.elapsed().as_secs_f64());
    }
    (sim, f)
}

/// Largest deviation of any contact from the chain solution (normal force F, no shear),
/// relative to F; infinite unless all 24 contacts are closed.
fn chain_error(sim: &Scene, f: f64) -> f64 {
    let x = sim.world.particles().position();
    let mut worst: f64 = 0.0;
    for ((i, j), force) in sim
        .stages
        .particle_contacts()
        .contact_forces()
        .expect("forces recorded")
    {
        let n = (x[j as usize] - x[i as usize]).normalize();
        let fnormal = force.dot(n);
        worst = worst
            .max((fnormal - f).abs() / f)
            .max((force - n * fnormal).length() / f);
    }
    for (_, force) in sim.stages.wall_contacts().contact_forces().expect("forces recorded") {
        worst = worst.max((force.length() - f).abs() / f);
    }
    let contacts = sim.stages.particle_contacts().contact_count() + sim.stages.wall_contacts().contact_count();
    if contacts == 24 {
        worst
    } else {
        f64::INFINITY
    }
}

/// Prints the forces; returns whether the load is symmetric (opposite walls equal and
/// opposite, x like y) and below the slip limit, and the forces as CSV.
fn report(sim: &Scene, f: f64) -> (bool, String) {
    let x = sim.world.particles().position();
    let mut csv = String::from("body_a,body_b,kind,normal_force,shear_force\n");
    let mut below_slip = true;
    for ((i, j), force) in sim
        .stages
        .particle_contacts()
        .contact_forces()
        .expect("forces recorded")
    {
        let n = (x[j as usize] - x[i as usize]).normalize();
        let (fnormal, fshear) = (force.dot(n), (force - n * force.dot(n)).length());
        println!("  disc {i} - disc {j}: {fnormal:12.6} / {fshear:.3e}");
        csv.push_str(&format!("{i},{j},disc,{fnormal},{fshear}\n"));
        below_slip &= fshear < 0.5 * fnormal;
    }
    for ((w, i), force) in sim.stages.wall_contacts().contact_forces().expect("forces recorded") {
        let wall = sim.stages.wall(w as usize).expect("wall");
        let (_, _, n) = wall.nearest(x[i as usize]).expect("contact normal");
        let (fnormal, fshear) = (force.dot(n), (force - n * force.dot(n)).length());
        println!("  wall {w} - disc {i}: {fnormal:12.6} / {fshear:.3e}");
        csv.push_str(&format!("{w},{i},wall,{fnormal},{fshear}\n"));
        below_slip &= fshear <= 0.5 * fnormal;
    }
    let [left, right, bottom, top] = NINE_DISC_WALLS;
    let load = |w: usize| sim.stages.wall(w).expect("wall").force();
    let symmetric = (load(left) + load(right)).length() < 1e-6 * f
        && (load(bottom) + load(top)).length() < 1e-6 * f
        && (load(left).x - load(bottom).y).abs() < 1e-6 * f;
    println!(
        "  wall loads: left {:.6}, right {:.6}, bottom {:.6}, top {:.6} N (chains alone: 3F = {:.6}); \
         symmetric: {symmetric}; below slip: {below_slip}",
        load(left).x,
        load(right).x,
        load(bottom).y,
        load(top).y,
        3.0 * f
    );
    let s =
        average_stress(&sim.stages, sim.world.particles(), &Region::Whole { volume: 36.0 }).expect("forces recorded");
    println!(
        "  average stress over the box (tension positive): sxx {:.4}, syy {:.4}, sxy {:.2e} Pa\n",
        s.x_axis.x, s.y_axis.y, s.y_axis.x
    );
    (symmetric && below_slip, csv)
}

fn main() {
    let out = out_dir_from_args().expect("create --out directory");
    let start = Instant::now();
    let mut table = ConvergenceTable::over("ratio", "-");
    let mut pass = true;
    let mut max_error = 0.0;
    for wall_friction in [0.0, 0.5] {
        let (sim, f) = run_case(wall_friction, &mut table);
        println!("contact forces at equilibrium (N, normal / shear):");
        let (ok, csv) = report(&sim, f);
        pass &= ok;
        if wall_friction == 0.0 {
            max_error = chain_error(&sim, f);
        }
        if let Some(dir) = &out {
            let name = format!("nine_disc_wall_friction_{wall_friction}");
            std::fs::write(dir.join(format!("{name}.csv")), csv).expect("write CSV");
            dem::plot::force_network_png(
                &dir.join(format!("{name}.png")),
                sim.world.particles(),
                sim.stages.walls(),
                &sim.stages,
                (DVec2::new(-0.5, -0.5), DVec2::new(6.5, 6.5)),
                700,
                12.0,
            )
            .expect("write PNG");
            dem::vtk::write_particles(&dir.join(format!("{name}_particles.vtk")), &sim.world).expect("write VTK");
            dem::vtk::write_contacts(&dir.join(format!("{name}_contacts.vtk")), &sim.world, &sim.stages)
                .expect("write VTK");
            dem::vtk::write_walls(&dir.join(format!("{name}_walls.vtk")), &sim.stages, 4.0).expect("write VTK");
        }
    }
    println!("error against the chain solution as the solve ratio tightens (exact for frictionless walls):");
    print!("{}", table.render());
    let tolerance = 1e-6;
    let verdict = Verdict {
        case: "nine_disc".into(),
        max_rel_error: max_error,
        tolerance,
        wall_s: start.elapsed().as_secs_f64(),
        pass: pass && max_error <= tolerance,
    };
    verdict.finish();
}
