//! Space-time diagrams of 1D systems, rasterised exactly on the CPU: position across, time down,
//! one row per snapshot, each rod covering its pixels in proportion to the length inside them.

use image::{Rgba, RgbaImage};

use super::color::{linear_to_srgb, srgb_to_linear};
use super::colorbar::{self, Font};
use super::{Camera2d, RenderError, View, validate};
use crate::snapshot::Snapshot;

/// A `width` x `snapshots.len()` image; row `r` shows `snapshots[r]`. From `view` it takes the
/// colouring (an automatic range spans all rows, so a colour means the same value throughout),
/// the background, the colour bar and the `x` crop of `camera2d`.
pub fn spacetime(
    snapshots: &[Snapshot],
    view: &View,
    width: u32,
) -> Result<RgbaImage, RenderError> {
    let Some(first) = snapshots.first() else {
        return Err(RenderError::Snapshot(
            "a space-time diagram needs at least one snapshot".into(),
        ));
    };
    if width == 0 {
        return Err(RenderError::ImageSize {
            width: 0,
            height: snapshots.len() as u64,
            max: u32::MAX as u64,
        });
    }
    let height = u32::try_from(snapshots.len()).map_err(|_| RenderError::ImageSize {
        width: width as u64,
        height: snapshots.len() as u64,
        max: u32::MAX as u64,
    })?;
    for s in snapshots {
        validate(s)?;
        if s.dim != 1 || s.box_len != first.box_len {
            return Err(RenderError::Snapshot(format!(
                "a space-time diagram needs 1D snapshots of one box length; found d = {} and L = {} \
                 after L = {}",
                s.dim, s.box_len, first.box_len
            )));
        }
    }
    view.coloring.validate()?;
    let camera = view
        .camera2d
        .unwrap_or_else(|| Camera2d::whole_box(first.box_len));
    if !camera.is_valid() {
        return Err(RenderError::View(
            "the 2D camera needs a finite centre and positive half sizes".into(),
        ));
    }

    let values: Vec<Vec<f32>> = snapshots.iter().map(|s| view.coloring.values(s)).collect();
    let scale = view.coloring.scale(values.iter().flatten());
    let panel_width = if view.colorbar {
        colorbar::panel_width(height).filter(|&w| 3 * w <= width)
    } else {
        None
    };
    let diagram_width = width - panel_width.unwrap_or(0);

    let box_len = first.box_len;
    let x0 = (camera.center[0] - camera.half_size[0]) as f64;
    let x1 = (camera.center[0] + camera.half_size[0]) as f64;
    let pixel = (x1 - x0) / diagram_width as f64;
    let bg = view.background.map(srgb_to_linear);
    let mut image = RgbaImage::new(width, height);
    let mut light = vec![[0f32; 4]; diagram_width as usize];
    for (row, (snapshot, values)) in snapshots.iter().zip(&values).enumerate() {
        light.fill([0.0; 4]);
        for ((p, &sigma), &value) in snapshot
            .positions
            .iter()
            .zip(&snapshot.diameters)
            .zip(values)
        {
            let colour = view
                .coloring
                .palette
                .eval(scale.fraction(value as f64))
                .map(srgb_to_linear);
            let centre = (p[0] as f64).rem_euclid(box_len);
            let half = sigma.abs() as f64 / 2.0;
            // The rod and its periodic images, cut to the box (the picture) and to the crop.
            for shift in [-box_len, 0.0, box_len] {
                let a = (centre - half + shift).max(0.0).max(x0);
                let b = (centre + half + shift).min(box_len).min(x1);
                if a < b {
                    cover(&mut light, (a - x0) / pixel, (b - x0) / pixel, colour);
                }
            }
        }
        for (x, l) in light.iter().enumerate() {
            // Touching rods can share a pixel; never let their coverage add past one.
            let (norm, rest) = if l[3] > 1.0 {
                (1.0 / l[3], 0.0)
            } else {
                (1.0, 1.0 - l[3])
            };
            let c = |k: usize| linear_to_srgb(l[k] * norm + bg[k] * rest);
            image.put_pixel(x as u32, row as u32, Rgba([c(0), c(1), c(2), 255]));
        }
    }
    if let Some(pw) = panel_width {
        let font = Font::new()?;
        let panel = colorbar::draw_panel(
            &font,
            &scale,
            view.coloring.palette,
            view.coloring.by.label(),
            view.background,
            pw,
            height,
        );
        image::imageops::replace(&mut image, &panel, diagram_width as i64, 0);
    }
    Ok(image)
}

/// Adds `colour` (linear) weighted by the overlap of `[a, b)` (in pixels) with each pixel.
fn cover(light: &mut [[f32; 4]], a: f64, b: f64, colour: [f32; 3]) {
    let first = a.floor().max(0.0) as usize;
    let last = (b.ceil() as usize).min(light.len());
    for (j, l) in light.iter_mut().enumerate().take(last).skip(first) {
        let overlap = (b.min(j as f64 + 1.0) - a.max(j as f64)).max(0.0) as f32;
        for k in 0..3 {
            l[k] += overlap * colour[k];
        }
        l[3] += overlap;
    }
}
