//! The restart loader against files that pass every check of the header: a valid file of a
//! scene with contacts, walls and a servo, its payload mutated (bytes set at random, 8-byte
//! windows overwritten with NaN, infinities, -1, 1e300 or signed zeros, lengths and indices
//! inflated by runs of 0xff, the payload cut short or extended), then framed again with the
//! right length and CRC-32, so that the decoder and the consistency checks get every input.
//! None may panic, and no allocation may exceed a bound set by the file's size (a length
//! field of 2^60 must not be believed). 1e5 inputs in CI's release run (`--ignored`), a
//! thousand in the ordinary one.
//!
//! Stepping what loads is the hardening issue's (a far-flung particle in an accepted file
//! still panics the cell grid); here the loader alone is held to it.
#![cfg(feature = "serde")]

use dem::contact::{Servo, Wall2};
use dem::prelude::*;
use dem::restart::{load_simulation, save, FORMAT_VERSION};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The system allocator, recording the largest single request.
struct Largest;

static LARGEST: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LARGEST.fetch_max(new_size, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Largest = Largest;

/// A valid restart file: discs on a floor under a servo lid, after 200 steps.
fn valid_file() -> Vec<u8> {
    let mut world = World::new(WorldConfig::<D2> {
        gravity: DVec2::new(0.0, -9.81),
        local_damping: 0.1,
        ..WorldConfig::default()
    })
    .unwrap();
    world
        .add_particles((0..12).map(|k| {
            let x = DVec2::new(0.1 + 0.21 * (k % 4) as f64, 0.1 + 0.21 * (k / 4) as f64);
            ParticleDesc::new(x, 0.1, 1.0)
        }))
        .unwrap();
    let law = LinearParams::new(1e5, 5e4, 0.5).unwrap();
    let mut stage = ContactStage::new(LinearLaw, PairTable::uniform(law));
    stage.add_wall(Wall2::line(DVec2::ZERO, DVec2::Y).unwrap(), 0).unwrap();
    let lid = stage
        .add_wall(Wall2::line(DVec2::new(0.0, 0.8), -DVec2::Y).unwrap(), 0)
        .unwrap();
    let servo = Servo {
        direction: -DVec2::Y,
        area: 0.9,
        target_stress: 20.0,
        gain_fraction: 0.5,
        max_speed: 0.5,
    };
    stage.set_wall_servo(lid, Some(servo)).unwrap();
    let mut sim = Simulation::new(world, stage);
    sim.run(200).unwrap();
    save(&sim).unwrap()
}

/// The payload framed as a restart file: magic, version, length and CRC-32 all right.
fn framed(payload: &[u8]) -> Vec<u8> {
    let mut f = Vec::with_capacity(24 + payload.len());
    f.extend_from_slice(b"DEMRST\0\0");
    f.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    f.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    f.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    f.extend_from_slice(payload);
    f
}

/// Loads `inputs` mutated files; returns how many loaded.
fn fuzz(inputs: usize) -> usize {
    let file = valid_file();
    assert!(load_simulation::<D2, ContactStage<D2, LinearLaw>>(&file).is_ok());
    let payload = &file[24..];
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let specials = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0, 1e300, 0.0, -0.0];
    let bound = 64 * file.len();
    let mut loaded = 0;
    for _ in 0..inputs {
        let mut b = payload.to_vec();
        for _ in 0..1 + next() % 3 {
            let at = next() as usize % b.len();
            match next() % 5 {
                0 => b[at] = next() as u8,
                1 => {
                    let v = specials[next() as usize % specials.len()].to_le_bytes();
                    let end = (at + 8).min(b.len());
                    b[at..end].copy_from_slice(&v[..end - at]);
                }
                2 => {
                    let end = (at + 1 + next() as usize % 9).min(b.len());
                    b[at..end].fill(0xff);
                }
                3 => b.truncate(at.max(1)),
                _ => b.extend((0..1 + next() % 64).map(|_| next() as u8)),
            }
        }
        LARGEST.store(0, Ordering::Relaxed);
        let ok = load_simulation::<D2, ContactStage<D2, LinearLaw>>(&framed(&b)).is_ok();
        let largest = LARGEST.load(Ordering::Relaxed);
        assert!(
            largest <= bound,
            "an allocation of {largest} bytes for a file of {}",
            file.len()
        );
        loaded += usize::from(ok);
    }
    loaded
}

#[test]
fn mutated_payloads_with_a_valid_frame_never_panic_the_loader() {
    let loaded = fuzz(1000);
    assert!(loaded > 0 && loaded < 1000, "{loaded}");
}

#[test]
#[ignore = "1e5 inputs: run in release (CI runs the ignored tests)"]
fn a_hundred_thousand_mutated_payloads_never_panic_the_loader() {
    let start = std::time::Instant::now();
    let loaded = fuzz(100_000);
    let s = start.elapsed().as_secs_f64();
    eprintln!(
        "100000 inputs in {s:.2} s ({:.0} a second), {loaded} loaded, no panic",
        1e5 / s
    );
}
