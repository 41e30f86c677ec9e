//! Writes sample pictures to $CLUMP_GALLERY (default: the temp dir) for looking at by eye:
//! `cargo test --test render_gallery -- --ignored`.

use clump::render::headless::Headless;
use clump::render::spacetime::spacetime;
use clump::render::{ColorBy, Coloring, View};
use clump::snapshot::Snapshot;
use rand::{RngExt as _, SeedableRng as _};

fn gas(dim: usize, n: usize, box_len: f64, seed: u64) -> Snapshot {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut s = Snapshot {
        dim,
        box_len,
        ..Default::default()
    };
    for _ in 0..n {
        let mut p = [0.0f32; 3];
        let mut v = [0.0f32; 3];
        for k in 0..dim {
            p[k] = rng.random_range(0.0..box_len as f32);
            v[k] = rng.random_range(-1.0..1.0);
        }
        let m: f32 = rng.random_range(1.0f32..50.0);
        s.positions.push(p);
        s.velocities.push(v);
        s.masses.push(m);
        s.diameters.push(m.powf(1.0 / dim as f32) * 0.8);
    }
    s
}

/// Rods of lengths 0.5..2.5 with gaps between them.
fn rods(n: usize, box_len: f64) -> Snapshot {
    let mut s = gas(1, n, box_len, 3);
    let spacing = box_len as f32 / n as f32;
    for (i, (p, sigma)) in s.positions.iter_mut().zip(&mut s.diameters).enumerate() {
        *sigma = 0.5 + 2.0 * (p[0] / box_len as f32);
        p[0] = (i as f32 + 0.5) * spacing;
    }
    s
}

#[test]
#[ignore]
fn gallery() {
    let dir = std::env::var_os("CLUMP_GALLERY").map_or_else(std::env::temp_dir, Into::into);
    let mut h = Headless::new().unwrap();
    let density = View {
        coloring: Coloring {
            by: ColorBy::Density,
            density_cell: 4.0,
            ..Default::default()
        },
        ..View::default()
    };
    h.render_png(
        &gas(2, 300, 60.0, 1),
        &density,
        900,
        700,
        1,
        &dir.join("gallery-2d.png"),
    )
    .unwrap();
    let log = View {
        coloring: Coloring {
            log_scale: true,
            ..Default::default()
        },
        ..View::default()
    };
    h.render_png(
        &gas(3, 2000, 40.0, 2),
        &log,
        900,
        700,
        2,
        &dir.join("gallery-3d.png"),
    )
    .unwrap();
    let speed = View {
        coloring: Coloring {
            by: ColorBy::Speed,
            ..Default::default()
        },
        ..View::default()
    };
    let rods = rods(30, 100.0);
    h.render_png(&rods, &speed, 1200, 120, 1, &dir.join("gallery-1d.png"))
        .unwrap();
    // Free flight only (rods pass through each other): enough to see the diagram's geometry.
    let rows: Vec<Snapshot> = (0..300)
        .map(|t| {
            let mut s = rods.clone();
            for (p, v) in s.positions.iter_mut().zip(&s.velocities) {
                p[0] = (p[0] + 0.2 * t as f32 * v[0]).rem_euclid(100.0);
            }
            s
        })
        .collect();
    spacetime(&rows, &speed, 800)
        .unwrap()
        .save(dir.join("gallery-spacetime.png"))
        .unwrap();
}
