//! Time to render and write a 2048 x 2048 PNG of 100,000 discs and of 100,000 spheres.
//! `cargo bench --bench render` (release build); prints one line per case, the best of five
//! runs, since on a shared machine the spread comes from the neighbours.

use std::time::{Duration, Instant};

use clump::render::headless::Headless;
use clump::render::{ColorBy, Coloring, View};
use clump::snapshot::Snapshot;
use rand::{RngExt as _, SeedableRng as _};

const N: usize = 100_000;
const SIDE: u32 = 2048;

/// Unit-diameter particles at random positions with random velocities (overlaps do not matter
/// for timing), at packing fraction `phi`.
fn gas(dim: usize, phi: f64) -> Snapshot {
    let volume = N as f64 * clump::observe::clusters::unit_diameter_volume(dim) / phi;
    let box_len = volume.powf(1.0 / dim as f64);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    let mut point = |d: usize, scale: f32| {
        let mut p = [0.0f32; 3];
        for x in p.iter_mut().take(d) {
            *x = rng.random_range(0.0..scale);
        }
        p
    };
    Snapshot {
        time: 0.0,
        dim,
        box_len,
        positions: (0..N).map(|_| point(dim, box_len as f32)).collect(),
        velocities: (0..N).map(|_| point(dim, 1.0)).collect(),
        diameters: vec![1.0; N],
        masses: vec![1.0; N],
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let started = Instant::now();
    let mut headless = Headless::new()?;
    println!(
        "device: {} (set up in {:.0?})",
        headless.gpu().describe(),
        started.elapsed()
    );
    let view = View {
        coloring: Coloring {
            by: ColorBy::Speed,
            ..Default::default()
        },
        ..Default::default()
    };
    let path = std::env::temp_dir().join("clump-render-bench.png");
    for (name, snapshot) in [("discs (2D)", gas(2, 0.3)), ("spheres (3D)", gas(3, 0.1))] {
        for supersample in [1, 2] {
            let (mut draw, mut write) = (Vec::new(), Vec::new());
            for _ in 0..5 {
                let t = Instant::now();
                let image = headless.render_image(&snapshot, &view, SIDE, SIDE, supersample)?;
                draw.push(t.elapsed());
                let t = Instant::now();
                image.save(&path)?;
                write.push(t.elapsed());
            }
            println!(
                "{N} {name}, {SIDE}x{SIDE}, supersample {supersample}: render + readback {:.0} ms, \
                 PNG write {:.0} ms",
                best(&draw),
                best(&write)
            );
        }
    }
    Ok(())
}

/// Milliseconds of the fastest run.
fn best(times: &[Duration]) -> f64 {
    times
        .iter()
        .copied()
        .min()
        .unwrap_or_default()
        .as_secs_f64()
        * 1e3
}
