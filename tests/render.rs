//! Rendering checked on real pixels: colours, radii, coverage, occlusion, periodic images and
//! the colour bar. Skips (with one line on stderr) only when the machine has no graphics adapter
//! at all, and fails then instead under CI (`CI` set).

mod common;

use std::sync::{Mutex, MutexGuard, OnceLock};

use clump::render::headless::Headless;
use clump::render::spacetime::spacetime;
use clump::render::{
    Camera3d, ColorBy, ColorRange, Coloring, Palette, RenderError, Renderer, Slab, View,
};
use clump::snapshot::Snapshot;
use common::linear;
use image::RgbaImage;
use rand::{RngExt as _, SeedableRng as _};

fn headless() -> Option<MutexGuard<'static, Headless>> {
    static HEADLESS: OnceLock<Option<Mutex<Headless>>> = OnceLock::new();
    let cell = HEADLESS.get_or_init(|| match Headless::new() {
        Ok(h) => {
            eprintln!("rendering on {}", h.gpu().describe());
            Some(Mutex::new(h))
        }
        Err(RenderError::NoAdapter(_)) => {
            common::skip(
                "the render tests",
                "no graphics adapter",
                common::ADAPTER_PACKAGES,
            );
            None
        }
        Err(e) => panic!("{e}"),
    });
    // A failed test poisons the lock; the device itself is still fine for the others.
    cell.as_ref()
        .map(|m| m.lock().unwrap_or_else(|p| p.into_inner()))
}

/// Particles given as (position, diameter, mass), at rest.
fn snapshot(dim: usize, box_len: f64, particles: &[([f32; 3], f32, f32)]) -> Snapshot {
    Snapshot {
        time: 0.0,
        dim,
        box_len,
        positions: particles.iter().map(|p| p.0).collect(),
        velocities: vec![[0.0; 3]; particles.len()],
        diameters: particles.iter().map(|p| p.1).collect(),
        masses: particles.iter().map(|p| p.2).collect(),
    }
}

/// Black background, no decorations, mass mapped through viridis with fixed ends 0 and 1, so
/// a particle's expected colour is `viridis(mass)`.
fn plain_view() -> View {
    View {
        coloring: Coloring {
            by: ColorBy::Mass,
            palette: Palette::Viridis,
            range: ColorRange::Fixed { min: 0.0, max: 1.0 },
            ..Default::default()
        },
        background: [0, 0, 0],
        colorbar: false,
        box_outline: false,
        ..Default::default()
    }
}

fn viridis(t: f64) -> [u8; 3] {
    Palette::Viridis.eval(t)
}

/// Fraction of `colour` over a black background at each pixel, from the light (linear) sum.
fn coverage(image: &RgbaImage, colour: [u8; 3]) -> Vec<f64> {
    let full: f64 = colour.iter().map(|&c| linear(c)).sum();
    image
        .pixels()
        .map(|p| (0..3).map(|k| linear(p[k])).sum::<f64>() / full)
        .collect()
}

fn rgb(image: &RgbaImage, x: u32, y: u32) -> [u8; 3] {
    let p = image.get_pixel(x, y);
    [p[0], p[1], p[2]]
}

fn assert_close(found: [u8; 3], expected: [u8; 3], tolerance: u8, what: &str) {
    let ok = (0..3).all(|k| found[k].abs_diff(expected[k]) <= tolerance);
    assert!(
        ok,
        "{what}: found {found:?}, expected {expected:?} ± {tolerance}"
    );
}

#[test]
fn a_disc_has_its_colour_and_exact_radius() {
    let Some(mut gpu) = headless() else { return };
    // L = 10 on 200 px: 20 px per unit, so the disc of diameter 2 at (3, 6) has radius 20 px
    // and its centre at pixel coordinates (60, 80) (y down from the top).
    let s = snapshot(2, 10.0, &[([3.0, 6.0, 0.0], 2.0, 0.75)]);
    for supersample in [1, 2] {
        let image = gpu
            .render_image(&s, &plain_view(), 200, 200, supersample)
            .unwrap();
        assert_close(rgb(&image, 60, 80), viridis(0.75), 1, "disc centre");
        assert_eq!(rgb(&image, 60 + 22, 80), [0, 0, 0], "outside the disc");
        let cov = coverage(&image, viridis(0.75));
        let area: f64 = cov.iter().sum();
        let (mut cx, mut cy) = (0.0, 0.0);
        for (i, c) in cov.iter().enumerate() {
            cx += c * ((i % 200) as f64 + 0.5);
            cy += c * ((i / 200) as f64 + 0.5);
        }
        // The one-pixel coverage ramp adds π/12 px² to πR²: 0.002 px on the radius.
        let radius = (area / std::f64::consts::PI).sqrt();
        assert!(
            (radius - 20.0).abs() < 0.1,
            "radius {radius} px, supersample {supersample}"
        );
        assert!((cx / area - 60.0).abs() < 0.05 && (cy / area - 80.0).abs() < 0.05);
    }
}

#[test]
fn covered_fraction_equals_the_packing_fraction() {
    let Some(mut gpu) = headless() else { return };
    // Random sequential addition of polydisperse discs (σ in 0.6..1.4) into a periodic box.
    let box_len = 40.0f32;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    let mut discs: Vec<([f32; 3], f32, f32)> = Vec::new();
    let mut area = 0.0f64;
    while area / (box_len as f64).powi(2) < 0.35 {
        let p = [
            rng.random_range(0.0..box_len),
            rng.random_range(0.0..box_len),
            0.0,
        ];
        let sigma = rng.random_range(0.6f32..1.4);
        let overlaps = discs.iter().any(|(q, s, _)| {
            let d = |k: usize| {
                let d = (p[k] - q[k]).abs();
                d.min(box_len - d)
            };
            d(0).hypot(d(1)) < (sigma + s) / 2.0
        });
        if !overlaps {
            discs.push((p, sigma, 1.0));
            area += std::f64::consts::FRAC_PI_4 * (sigma as f64).powi(2);
        }
    }
    let phi = area / (box_len as f64).powi(2);
    let image = gpu
        .render_image(
            &snapshot(2, box_len as f64, &discs),
            &plain_view(),
            800,
            800,
            1,
        )
        .unwrap();
    let covered = coverage(&image, viridis(1.0)).iter().sum::<f64>() / (800.0 * 800.0);
    // Radii are 6..14 px. The coverage ramp adds π/12 px² per disc (< 0.25% of its area) and
    // 8-bit rounding is unbiased; leaving out periodic images would lose about 1% (the parts of
    // the discs that straddle the edges), so 0.5% separates right from wrong.
    let error = (covered - phi).abs() / phi;
    assert!(
        error < 0.005,
        "covered {covered}, φ = {phi}, {} discs",
        discs.len()
    );
}

#[test]
fn periodic_images_appear_on_both_edges_and_in_all_corners() {
    let Some(mut gpu) = headless() else { return };
    let s = snapshot(
        2,
        10.0,
        &[([0.3, 5.0, 0.0], 2.0, 0.5), ([9.8, 9.9, 0.0], 1.0, 1.0)],
    );
    let image = gpu.render_image(&s, &plain_view(), 200, 200, 1).unwrap();
    assert_close(
        rgb(&image, 2, 100),
        viridis(0.5),
        1,
        "left part of the edge disc",
    );
    assert_close(
        rgb(&image, 197, 100),
        viridis(0.5),
        1,
        "its image on the right edge",
    );
    assert_eq!(rgb(&image, 100, 100), [0, 0, 0]);
    for (x, y) in [(0, 0), (199, 0), (0, 199), (199, 199)] {
        assert_close(
            rgb(&image, x, y),
            viridis(1.0),
            1,
            &format!("corner ({x}, {y})"),
        );
    }
}

/// Looking down the x axis from +x at the box centre, 200 x 200 px.
fn side_view() -> View {
    View {
        camera3d: Some(Camera3d {
            target: [5.0; 3],
            yaw: 0.0,
            pitch: 0.0,
            distance: 20.0,
            fov: 35f32.to_radians(),
        }),
        ..plain_view()
    }
}

#[test]
fn a_near_sphere_hides_a_far_one_whatever_the_order() {
    let Some(mut gpu) = headless() else { return };
    // Near: radius 1 at distance 18 (dark purple); far: radius 2 at distance 22 (yellow). Their
    // silhouettes have radii 17.7 px and 29.0 px on screen.
    let near = ([7.0, 5.0, 5.0], 2.0, 0.0);
    let far = ([3.0, 5.0, 5.0], 4.0, 1.0);
    for order in [[near, far], [far, near]] {
        let image = gpu
            .render_image(&snapshot(3, 10.0, &order), &side_view(), 200, 200, 1)
            .unwrap();
        let [r, g, b] = rgb(&image, 100, 100);
        assert!(
            g < 40 && b > g && r > g,
            "centre should be the near purple sphere: {:?}",
            [r, g, b]
        );
        let [r, g, b] = rgb(&image, 100 + 23, 100);
        assert!(
            g > 80 && g > b && r > b,
            "the far yellow sphere's rim: {:?}",
            [r, g, b]
        );
    }
}

#[test]
fn sphere_silhouette_matches_perspective_and_slab_selects_by_centre() {
    let Some(mut gpu) = headless() else { return };
    let s = snapshot(
        3,
        10.0,
        &[([7.0, 5.0, 5.0], 2.0, 0.0), ([3.0, 5.0, 5.0], 4.0, 1.0)],
    );
    let view = View {
        slab: Some(Slab {
            axis: 0,
            min: 6.0,
            max: 10.0,
        }),
        ..side_view()
    };
    let image = gpu.render_image(&s, &view, 200, 200, 1).unwrap();
    // Only the near sphere is left; its silhouette's half-width is tan(asin(r/d)) / tan(fov/2)
    // times half the image.
    let expected = (1.0f64 / 18.0).asin().tan() / (17.5f64.to_radians()).tan() * 100.0;
    let lit = (0..200)
        .filter(|&x| rgb(&image, x, 100) != [0, 0, 0])
        .count() as f64;
    assert!(
        (lit / 2.0 - expected).abs() < 1.0,
        "half-width {} px, expected {expected}",
        lit / 2.0
    );
    assert_eq!(
        rgb(&image, 100 + 23, 100),
        [0, 0, 0],
        "the far sphere lies outside the slab"
    );
}

#[test]
fn colour_bar_ends_are_the_maps_ends() {
    let Some(mut gpu) = headless() else { return };
    let s = snapshot(2, 10.0, &[([5.0, 5.0, 0.0], 3.0, 0.5)]);
    let view = View {
        colorbar: true,
        ..plain_view()
    };
    let image = gpu.render_image(&s, &view, 480, 320, 1).unwrap();
    let find = |colour: [u8; 3]| -> Vec<(u32, u32)> {
        image
            .enumerate_pixels()
            .filter(|(_, _, p)| (0..3).all(|k| p[k].abs_diff(colour[k]) <= 1))
            .map(|(x, y, _)| (x, y))
            .collect()
    };
    let top = find(viridis(1.0));
    let bottom = find(viridis(0.0));
    assert!(
        top.len() >= 5 && bottom.len() >= 5,
        "bar ends: {} and {} pixels",
        top.len(),
        bottom.len()
    );
    // The bar is right of the square scene (320 px wide), top end above bottom end.
    assert!(top.iter().chain(&bottom).all(|&(x, _)| x >= 320));
    let max_top = top.iter().map(|p| p.1).max().unwrap();
    let min_bottom = bottom.iter().map(|p| p.1).min().unwrap();
    assert!(
        max_top + 100 < min_bottom,
        "top end ends at row {max_top}, bottom starts at {min_bottom}"
    );
    // Tick labels and title: light grey text pixels in the panel (no viridis colour is grey).
    let text = image
        .enumerate_pixels()
        .filter(|(x, _, p)| *x >= 320 && p[0] > 120 && p[1] > 120 && p[2] > 120)
        .count();
    assert!(text > 100, "only {text} text pixels");
    // The disc in the middle of the scene keeps its colour and the scene keeps square pixels.
    assert_close(rgb(&image, 160, 160), viridis(0.5), 1, "disc");
}

#[test]
fn rods_have_their_exact_length_and_wrap() {
    let Some(mut gpu) = headless() else { return };
    // 50 px per unit: rod [2, 4] covers pixels 100..200; the rod at 9.5 wraps onto 0..25.
    let s = snapshot(
        1,
        10.0,
        &[([3.0, 0.0, 0.0], 2.0, 1.0), ([9.5, 0.0, 0.0], 2.0, 1.0)],
    );
    let image = gpu.render_image(&s, &plain_view(), 500, 40, 1).unwrap();
    let lit = |x: u32| rgb(&image, x, 20) != [0, 0, 0];
    let run: Vec<u32> = (0..500).filter(|&x| lit(x)).collect();
    let expected: Vec<u32> = (0..25).chain(100..200).chain(425..500).collect();
    assert_eq!(run, expected);
    assert!(
        !lit(300) && rgb(&image, 150, 1) == [0, 0, 0],
        "rods fill the middle of the strip only"
    );
}

#[test]
fn spacetime_rows_show_exact_rod_coverage() {
    // CPU only. 10 px per unit; the rod [1.55, 2.55] half-covers pixels 15 and 25.
    let rows: Vec<Snapshot> = [2.05f32, 5.0, 9.9]
        .iter()
        .map(|&x| snapshot(1, 10.0, &[([x, 0.0, 0.0], 1.0, 1.0)]))
        .collect();
    let image = spacetime(&rows, &plain_view(), 100).unwrap();
    assert_eq!(image.dimensions(), (100, 3));
    let cov = coverage(&image, viridis(1.0));
    let at = |x: usize, y: usize| cov[y * 100 + x];
    assert!((at(15, 0) - 0.5).abs() < 0.01 && (at(25, 0) - 0.5).abs() < 0.01);
    assert!((16..25).all(|x| (at(x, 0) - 1.0).abs() < 1e-3) && at(14, 0) == 0.0);
    assert!((45..55).all(|x| at(x, 1) > 0.999) && at(44, 1) == 0.0 && at(55, 1) == 0.0);
    // [9.4, 10.4] wraps: pixels 94..100 and 0..4.
    assert!((0..4).chain(94..100).all(|x| at(x, 2) > 0.999) && at(5, 2) == 0.0);
}

#[test]
fn a_pixel_shared_by_two_rods_takes_the_colour_of_their_mean() {
    // 10 px per unit: rods [1.0, 1.52] (mass 0.2) and [1.52, 2.0] (mass 0.8) meet inside
    // pixel 15, which they share 0.2 : 0.8 px; its value is 0.2·0.2 + 0.8·0.8 = 0.68.
    let row = snapshot(
        1,
        10.0,
        &[([1.26, 0.0, 0.0], 0.52, 0.2), ([1.76, 0.0, 0.0], 0.48, 0.8)],
    );
    let rows = [row];
    let image = spacetime(&rows, &plain_view(), 100).unwrap();
    assert_close(rgb(&image, 12, 0), viridis(0.2), 1, "left rod");
    assert_close(rgb(&image, 17, 0), viridis(0.8), 1, "right rod");
    assert_close(rgb(&image, 15, 0), viridis(0.68), 1, "shared pixel");
    // On a logarithmic scale the mean is of log10: 10^(0.2·log 0.2 + 0.8·log 0.8) ≈ 0.606.
    let log = View {
        coloring: Coloring {
            log_scale: true,
            range: ColorRange::Fixed { min: 0.1, max: 1.0 },
            ..plain_view().coloring
        },
        ..plain_view()
    };
    let image = spacetime(&rows, &log, 100).unwrap();
    let mean_log = 0.2 * 0.2f64.log10() + 0.8 * 0.8f64.log10();
    assert_close(
        rgb(&image, 15, 0),
        viridis(mean_log + 1.0),
        1,
        "shared pixel, log scale",
    );
}

#[test]
fn a_diagram_built_row_by_row_is_the_diagram_of_all_rows() {
    use clump::render::spacetime::SpacetimeDiagram;
    let rows: Vec<Snapshot> = [2.05f32, 5.0, 9.9]
        .iter()
        .map(|&x| snapshot(1, 10.0, &[([x, 0.0, 0.0], 1.0, x / 10.0)]))
        .collect();
    let view = View {
        colorbar: true,
        ..plain_view()
    };
    let mut diagram = SpacetimeDiagram::new(&view, 300, rows.len()).unwrap();
    assert!(
        diagram.image().is_err(),
        "no picture before every row is in"
    );
    for row in &rows {
        diagram.push(row).unwrap();
    }
    assert!(
        diagram.push(&rows[0]).is_err(),
        "no more rows than asked for"
    );
    assert_eq!(
        diagram.image().unwrap(),
        spacetime(&rows, &view, 300).unwrap()
    );
    let other_box = snapshot(1, 12.0, &[([1.0, 0.0, 0.0], 1.0, 1.0)]);
    let mut diagram = SpacetimeDiagram::new(&view, 300, 2).unwrap();
    diagram.push(&rows[0]).unwrap();
    assert!(matches!(
        diagram.push(&other_box),
        Err(RenderError::Snapshot(_))
    ));
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let Some(mut gpu) = headless() else { return };
    let good = snapshot(2, 10.0, &[([1.0, 1.0, 0.0], 1.0, 1.0)]);
    let mut short = good.clone();
    short.masses.clear();
    let bad_dim = Snapshot {
        dim: 4,
        ..good.clone()
    };
    let bad_box = Snapshot {
        box_len: f64::NAN,
        ..good.clone()
    };
    for s in [&short, &bad_dim, &bad_box] {
        assert!(matches!(
            gpu.render_image(s, &plain_view(), 64, 64, 1),
            Err(RenderError::Snapshot(_))
        ));
    }
    let inverted = View {
        coloring: Coloring {
            range: ColorRange::Fixed { min: 1.0, max: 0.0 },
            ..plain_view().coloring
        },
        ..plain_view()
    };
    assert!(matches!(
        gpu.render_image(&good, &inverted, 64, 64, 1),
        Err(RenderError::View(_))
    ));
    assert!(matches!(
        gpu.render_image(&good, &plain_view(), 64, 64, 0),
        Err(RenderError::Supersample(0))
    ));
    assert!(matches!(
        gpu.render_image(&good, &plain_view(), 1 << 20, 64, 1),
        Err(RenderError::ImageSize { .. })
    ));
    assert!(spacetime(&[], &plain_view(), 10).is_err());
    // And the renderer still works afterwards.
    assert!(gpu.render_image(&good, &plain_view(), 64, 64, 1).is_ok());
}

#[test]
fn renders_into_a_caller_owned_unorm_target() {
    // What a window does: its own texture (here BGRA, not sRGB), a Renderer from its device.
    let Some(gpu) = headless() else { return };
    let (device, queue) = (&gpu.gpu().device, &gpu.gpu().queue);
    let format = wgpu::TextureFormat::Bgra8Unorm;
    let mut renderer = Renderer::new(device, queue, format).unwrap();
    let s = snapshot(2, 10.0, &[([3.0, 6.0, 0.0], 2.0, 0.75)]);
    renderer.prepare(&s, &plain_view()).unwrap();
    let texture = device.create_texture(&texture_desc(64, format));
    let view = texture.create_view(&Default::default());
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: 256 * 64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    renderer.render(&mut encoder, &view).unwrap();
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(256),
                rows_per_image: None,
            },
        },
        texture.size(),
    );
    queue.submit([encoder.finish()]);
    buffer.map_async(wgpu::MapMode::Read, .., |r| r.unwrap());
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let data = buffer.get_mapped_range(..).unwrap();
    // 6.4 px per unit: the disc centre is at pixel (19.2, 25.6).
    let at = |x: usize, y: usize| {
        let i = y * 256 + 4 * x;
        [data[i + 2], data[i + 1], data[i]]
    };
    assert_close(
        at(19, 25),
        viridis(0.75),
        1,
        "disc centre in a UNORM target",
    );
    assert_eq!(at(40, 25), [0, 0, 0]);
    // A target of another format is refused, not a wgpu validation panic.
    let other = device.create_texture(&texture_desc(64, wgpu::TextureFormat::Rgba16Float));
    let mut encoder = device.create_command_encoder(&Default::default());
    let result = renderer.render(&mut encoder, &other.create_view(&Default::default()));
    assert!(matches!(result, Err(RenderError::TargetFormat { .. })));
}

fn texture_desc(side: u32, format: wgpu::TextureFormat) -> wgpu::TextureDescriptor<'static> {
    wgpu::TextureDescriptor {
        label: None,
        size: wgpu::Extent3d {
            width: side,
            height: side,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    }
}
