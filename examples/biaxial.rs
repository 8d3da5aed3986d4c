//! Biaxial (2D confined compression) test of a granular packing (`dem_lab`): random
//! placement, radius expansion to porosity 0.16, isotropic consolidation to 100 kPa by servo
//! walls, then shearing at an axial strain rate of 0.025 /s to 10% with the side walls' servos
//! holding the confinement. Prints the stress-strain and volumetric-strain record and the peak
//! and residual friction angles; writes CSV and PNG curves and the final state as VTK to --out.
//!
//! Checks (the JSON line), set from the spread over the seeds 1 to 5 (2026-12-18: peak
//! friction angle 25.1-30.7 deg, residual 15.3-20.8 deg, confinement held within 0.72-1.03%,
//! contacts against platens within 0.94-3.16%) with a margin: the side walls hold the confining
//! stress within 1.5%; the contacts' average stress equals the platens' within 4%
//! (quasi-static shearing); the peak friction angle lies in 22-34 deg and the residual in
//! 13-23 deg, below the peak (discs with mu = 0.5).
//!
//! `cargo run --release --example biaxial -- [--seed N] [--out DIR]` (`--seed`: the random
//! placement's, default 1)

use dem::core::verify::Verdict;
use dem::core::History;
use dem::lab::packing::UniformRadii;
use dem::lab::{Biaxial, BiaxialSpec, BiaxialState};
use dem_cli::{out_dir_from_args, parsed_flag, Finish};
use std::time::Instant;

fn main() {
    let out = out_dir_from_args().expect("create --out directory");
    let seed: u64 = parsed_flag("seed", 1).expect("--seed N");
    let start = Instant::now();
    let spec = BiaxialSpec {
        width: 0.4,
        height: 0.8,
        radii: UniformRadii::with_ratio(0.015, 1.66).expect("valid radii"),
        density: 2650.0,
        normal_stiffness: 2e7,
        shear_stiffness: 2e7,
        friction: 0.5,
        confining_stress: 1e5,
        porosity: 0.16,
        damping: 0.7,
        seed,
    };
    let mut test = Biaxial::prepare(spec).expect("sample prepared");
    let s0 = test.state().expect("forces recorded");
    println!(
        "sample: {} discs, porosity {:.4}, consolidated to {:.1} / {:.1} kPa (axial / lateral) in {:.1} s",
        test.sim.world.particles().len(),
        s0.porosity,
        s0.axial_stress / 1e3,
        s0.lateral_stress / 1e3,
        start.elapsed().as_secs_f64()
    );
    // Quasi-static: the platens' speed (strain rate 0.025 /s) is ramped up over the first
    // 0.5% of strain; the stress a sudden start would send through the sample, of order
    // rho c v, stays a few percent of the confinement.
    let (_, h0) = test.size();
    let speed = 0.025 * h0;
    let mut record: Vec<BiaxialState> = vec![s0];
    while record.last().map_or(0.0, |s| s.axial_strain) < 0.10 {
        let strain = record.last().map_or(0.0, |s| s.axial_strain);
        test.shear(speed * (strain / 0.005).clamp(0.05, 1.0), 200)
            .expect("stable shearing");
        record.push(test.state().expect("forces recorded"));
    }
    println!(
        "\n{:>8} {:>8} {:>8} {:>10} {:>10} {:>10} {:>8}",
        "e_axial", "e_lat", "e_vol", "s_a (kPa)", "s_l (kPa)", "contacts", "phi (deg)"
    );
    let mut history = History::new(&[
        "axial_strain",
        "lateral_strain",
        "volumetric_strain",
        "axial_stress",
        "lateral_stress",
        "contact_axial_stress",
        "contact_lateral_stress",
        "friction_angle_deg",
        "porosity",
    ]);
    for (k, s) in record.iter().enumerate() {
        if k % 5 == 0 || k + 1 == record.len() {
            println!(
                "{:8.4} {:8.4} {:8.4} {:10.2} {:10.2} {:10.2} {:8.2}",
                s.axial_strain,
                s.lateral_strain,
                s.volumetric_strain,
                s.axial_stress / 1e3,
                s.lateral_stress / 1e3,
                -s.contact_stress.0 / 1e3,
                s.friction_angle
            );
        }
        history
            .record(&[
                s.axial_strain,
                s.lateral_strain,
                s.volumetric_strain,
                s.axial_stress,
                s.lateral_stress,
                s.contact_stress.0,
                s.contact_stress.1,
                s.friction_angle,
                s.porosity,
            ])
            .expect("one value per column");
    }
    let shear: Vec<&BiaxialState> = record.iter().skip(1).collect();
    let peak = shear.iter().map(|s| s.friction_angle).fold(f64::NEG_INFINITY, f64::max);
    let tail: Vec<f64> = shear
        .iter()
        .filter(|s| s.axial_strain >= 0.08)
        .map(|s| s.friction_angle)
        .collect();
    let residual = tail.iter().sum::<f64>() / tail.len() as f64;
    let confinement = shear
        .iter()
        .map(|s| (s.lateral_stress - spec.confining_stress).abs() / spec.confining_stress)
        .fold(0.0, f64::max);
    let agreement = shear
        .iter()
        .map(|s| (s.contact_stress.0 + s.axial_stress).abs() / s.axial_stress)
        .fold(0.0, f64::max);
    println!(
        "\npeak friction angle {peak:.2} deg, residual (axial strain 8-10%) {residual:.2} deg; \
         confinement held within {:.2}%; contacts vs platens within {:.2}%",
        100.0 * confinement,
        100.0 * agreement
    );
    if let Some(dir) = &out {
        history.write_csv(&dir.join("biaxial.csv")).expect("write CSV");
        let q: Vec<(f64, f64)> = record
            .iter()
            .map(|s| (s.axial_strain, (s.axial_stress - s.lateral_stress) / 1e3))
            .collect();
        let ev: Vec<(f64, f64)> = record.iter().map(|s| (s.axial_strain, s.volumetric_strain)).collect();
        dem::plot::curves_png(&dir.join("biaxial_deviator.png"), &[&q], (640, 420)).expect("write PNG");
        dem::plot::curves_png(&dir.join("biaxial_volumetric.png"), &[&ev], (640, 420)).expect("write PNG");
        dem::vtk::write_particles(&dir.join("biaxial_particles.vtk"), &test.sim.world).expect("write VTK");
        dem::vtk::write_contacts(&dir.join("biaxial_contacts.vtk"), &test.sim.world, &test.sim.stages)
            .expect("write VTK");
        dem::vtk::write_walls(&dir.join("biaxial_walls.vtk"), &test.sim.stages, 0.6).expect("write VTK");
    }
    let tolerance = 0.04;
    let pass = confinement < 0.015
        && agreement < tolerance
        && (22.0..34.0).contains(&peak)
        && (13.0..23.0).contains(&residual)
        && residual < peak;
    let verdict = Verdict {
        case: "biaxial".into(),
        max_rel_error: agreement,
        tolerance,
        wall_s: start.elapsed().as_secs_f64(),
        pass,
    };
    verdict.finish();
}
