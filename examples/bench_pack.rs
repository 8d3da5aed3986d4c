//! The pack benchmark of `shared/peers` (the LAMMPS scene `in.pack3d` / `in.pack2d`), built
//! from its spec by `dem::scenes::lattice_pack`: a periodic lattice of unit particles resting
//! on a floor at their exact static heights, about 6 contacts per sphere (4 per disc).
//!
//! Prints particle-steps per second over the timed loop (the scene's construction and the
//! first step, which builds the neighbour list as LAMMPS's setup does, are excluded), the
//! contact census against the lattice's, kinetic energy and largest overlap at the end, and
//! peak memory. The pack must stay at rest with the lattice's census. Last line: the JSON
//! verdict.
//!
//! `cargo run --release --example bench_pack -- [--dim 2|3] [--size 10k|100k|1m | --counts
//! NXxNYxNZ] [--steps N] [--threads N] [--rebuild-every-step] [--record-forces] [--shuffle]
//! [--sort-every N] [--out DIR]`
//!
//! Defaults: 3D, 10k, the spec's step count for the size (5000, 1000, 200), one thread.
//! `--shuffle` puts the particles in random order before the run (`dem::scenes::shuffle`);
//! `--sort-every N` sorts them into cell order every N steps (`WorldConfig::sort_every`),
//! the first time at the untimed first step. The contact forces are not kept
//! (`ContactSettings::record_forces`), as LAMMPS keeps none in this scene, unless
//! `--record-forces`.

use dem::bench::peak_memory_bytes;
use dem::contact::measure::max_overlap;
use dem::core::verify::Verdict;
use dem::prelude::*;
use dem::scenes::{lattice_pack, shuffle, PackCensus};
use dem_cli::{flag_value, has_flag, out_dir_from_args, parsed_flag, Finish};
use std::time::Instant;

/// The spec's sizes: particle counts per axis and steps.
fn size(dim: usize, name: &str) -> Result<([usize; 3], u64), String> {
    Ok(match (dim, name) {
        (3, "10k") => ([25, 25, 16], 5000),
        (3, "100k") => ([50, 50, 40], 1000),
        (3, "1m") => ([100, 100, 100], 200),
        (2, "10k") => ([100, 100, 1], 5000),
        (2, "100k") => ([400, 250, 1], 1000),
        (2, "1m") => ([1000, 1000, 1], 200),
        _ => return Err(format!("--size {name}: use 10k, 100k or 1m")),
    })
}

fn counts_flag(v: &str) -> Result<[usize; 3], String> {
    let parts: Result<Vec<usize>, _> = v.split('x').map(str::parse).collect();
    match parts.as_deref() {
        Ok([a, b]) => Ok([*a, *b, 1]),
        Ok([a, b, c]) => Ok([*a, *b, *c]),
        _ => Err(format!("--counts {v}: use NXxNY or NXxNYxNZ")),
    }
}

struct Outcome {
    particles: usize,
    steps: u64,
    loop_s: f64,
    census: PackCensus,
    expected: PackCensus,
    kinetic: f64,
    overlap: f64,
}

/// How a run is made besides its size.
#[derive(Copy, Clone)]
struct Options {
    rebuild: bool,
    record_forces: bool,
    shuffle: bool,
    sort_every: u64,
}

fn run<D: WallDim>(
    counts: [usize; 3],
    steps: u64,
    o: Options,
) -> Result<Outcome, Box<dyn std::error::Error + Send + Sync>> {
    let mut sim = lattice_pack::<D>(counts, false)?;
    if o.shuffle {
        shuffle(&mut sim, 7)?;
    }
    sim.world.set_sort_every(o.sort_every);
    let settings = ContactSettings {
        rebuild_every_step: o.rebuild,
        record_forces: o.record_forces,
        ..ContactSettings::default()
    };
    sim.stages.set_settings(settings)?;
    sim.step()?;
    let start = Instant::now();
    sim.run(steps)?;
    let loop_s = start.elapsed().as_secs_f64();
    Ok(Outcome {
        particles: sim.world.particles().len(),
        steps,
        loop_s,
        census: PackCensus::of(&sim),
        expected: PackCensus::expected(counts, D::DIM),
        kinetic: sim.world.kinetic_energy(),
        overlap: max_overlap(&sim.stages, sim.world.particles()),
    })
}

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let wall = Instant::now();
    let dim: usize = parsed_flag("dim", 3)?;
    if dim != 2 && dim != 3 {
        return Err(format!("--dim {dim}: use 2 or 3").into());
    }
    let size_name = flag_value("size").unwrap_or_else(|| "10k".into());
    let (counts, default_steps) = match flag_value("counts") {
        Some(c) => (counts_flag(&c)?, 100),
        None => size(dim, &size_name)?,
    };
    let steps: u64 = parsed_flag("steps", default_steps)?;
    let threads: usize = parsed_flag("threads", 1)?;
    let rebuild = has_flag("rebuild-every-step");
    let options = Options {
        rebuild,
        record_forces: has_flag("record-forces"),
        shuffle: has_flag("shuffle"),
        sort_every: parsed_flag("sort-every", 0)?,
    };
    let out = out_dir_from_args()?;
    let go = || {
        if dim == 2 {
            run::<D2>(counts, steps, options)
        } else {
            run::<D3>(counts, steps, options)
        }
    };
    let o = dem::parallel::with_threads(threads, go)??;

    let rate = (o.particles as u64 * o.steps) as f64 / o.loop_s;
    let peak = peak_memory_bytes();
    println!(
        "pack {dim}D {:?}: {} particles, {} steps, {} thread(s){}",
        &counts[..dim],
        o.particles,
        o.steps,
        threads,
        if rebuild {
            ", neighbour list rebuilt every step"
        } else {
            ""
        }
    );
    println!(
        "particle order        {}{}",
        if options.shuffle { "shuffled" } else { "lattice" },
        match options.sort_every {
            0 => String::new(),
            n => format!(", sorted into cell order every {n} steps"),
        }
    );
    println!(
        "contact forces kept   {}",
        if options.record_forces {
            "yes"
        } else {
            "no (as in LAMMPS)"
        }
    );
    println!(
        "vector lanes          {}",
        dem::core::lanes::Isa::detect().map_or("none (pairs one by one)", |isa| isa.name())
    );
    println!("timed loop            {:.3} s", o.loop_s);
    println!("particle-steps/s      {rate:.4e}");
    println!("time per particle-step {:.2} ns", 1e9 / rate);
    println!(
        "contacts per particle {:.6} (lattice {:.6}), floor contacts {} (lattice {})",
        o.census.per_particle, o.expected.per_particle, o.census.floor, o.expected.floor
    );
    println!("kinetic energy        {:.4e}", o.kinetic);
    println!("largest overlap       {:.6e}", o.overlap);
    if let Some(b) = peak {
        println!(
            "peak memory           {:.1} MiB ({:.0} bytes per particle)",
            b as f64 / (1 << 20) as f64,
            b as f64 / o.particles as f64
        );
    }
    // Machine-readable line for scripts/compare_lammps.
    println!(
        "RESULT dim={dim} n={} steps={} threads={threads} rebuild={rebuild} record_forces={} shuffle={} sort_every={} rate={rate:.6e} peak_bytes={}",
        o.particles,
        o.steps,
        options.record_forces,
        options.shuffle,
        options.sort_every,
        peak.unwrap_or(0)
    );
    if let Some(dir) = out {
        let line = format!(
            "dim,particles,steps,threads,rebuild,loop_s,particle_steps_per_s,contacts_per_particle,kinetic,max_overlap,peak_bytes\n{dim},{},{},{threads},{rebuild},{},{rate},{},{},{},{}\n",
            o.particles,
            o.steps,
            o.loop_s,
            o.census.per_particle,
            o.kinetic,
            o.overlap,
            peak.unwrap_or(0)
        );
        std::fs::write(dir.join("bench_pack.csv"), line)?;
    }
    // The pack must keep the lattice's census and stay at rest.
    let census_error = (o.census.per_particle - o.expected.per_particle).abs() / o.expected.per_particle;
    let at_rest = o.kinetic / (o.particles as f64) < 1e-12;
    let floor_ok = o.census.floor == o.expected.floor;
    let tolerance = 1e-12;
    Verdict {
        case: format!("bench_pack {dim}d {}", o.particles),
        max_rel_error: census_error,
        tolerance,
        wall_s: wall.elapsed().as_secs_f64(),
        pass: census_error <= tolerance && at_rest && floor_ok && o.overlap.is_finite(),
    }
    .finish()
}
