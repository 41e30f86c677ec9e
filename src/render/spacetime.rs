//! Space-time diagrams of 1D systems, rasterised exactly on the CPU: position across, time down,
//! one row per snapshot, each rod covering its pixels in proportion to the length inside them,
//! each pixel coloured by the length-weighted mean of the quantity over the rods in it.

use image::{Rgba, RgbaImage};

use super::color::{ColorScale, Coloring, Palette, linear_to_srgb, srgb_to_linear};
use super::colorbar::{self, Font};
use super::{Camera2d, RenderError, View, validate};
use crate::snapshot::Snapshot;

/// A `width` x `snapshots.len()` image; row `r` shows `snapshots[r]` (see [`SpacetimeDiagram`]).
pub fn spacetime(
    snapshots: &[Snapshot],
    view: &View,
    width: u32,
) -> Result<RgbaImage, RenderError> {
    let mut diagram = SpacetimeDiagram::new(view, width, snapshots.len())?;
    for snapshot in snapshots {
        diagram.push(snapshot)?;
    }
    diagram.image()
}

/// A space-time diagram built a row at a time, so that only the rows (8 bytes a pixel) are
/// kept, not the snapshots. From `view` it takes the colouring (an automatic range spans all
/// rows, so a colour means the same value throughout), the background, the colour bar and the
/// `x` crop of `camera2d`.
pub struct SpacetimeDiagram {
    view: View,
    width: u32,
    height: u32,
    panel_width: Option<u32>,
    /// The box side and the crop, from the first row.
    frame: Option<(f64, Camera2d)>,
    rows: Vec<RodRow>,
}

impl SpacetimeDiagram {
    /// A diagram of `rows` rows, `width` pixels wide with the colour bar.
    pub fn new(view: &View, width: u32, rows: usize) -> Result<Self, RenderError> {
        if rows == 0 {
            return Err(RenderError::Snapshot(
                "a space-time diagram needs at least one snapshot".into(),
            ));
        }
        let too_large = || RenderError::ImageSize {
            width: width as u64,
            height: rows as u64,
            max: u32::MAX as u64,
        };
        let height = u32::try_from(rows).map_err(|_| too_large())?;
        if width == 0 {
            return Err(too_large());
        }
        view.coloring.validate()?;
        let panel_width = if view.colorbar {
            colorbar::panel_width(height).filter(|&w| 3 * w <= width)
        } else {
            None
        };
        Ok(Self {
            view: view.clone(),
            width,
            height,
            panel_width,
            frame: None,
            rows: Vec::with_capacity(rows),
        })
    }

    /// Adds the next row.
    pub fn push(&mut self, snapshot: &Snapshot) -> Result<(), RenderError> {
        validate(snapshot)?;
        if self.rows.len() == self.height as usize {
            return Err(RenderError::Snapshot(format!(
                "a space-time diagram of {} rows cannot take another",
                self.height
            )));
        }
        let (box_len, camera) = match self.frame {
            Some(frame) => frame,
            None => {
                let camera = self
                    .view
                    .camera2d
                    .unwrap_or_else(|| Camera2d::whole_box(snapshot.box_len));
                if !camera.is_valid() {
                    return Err(RenderError::View(
                        "the 2D camera needs a finite centre and positive half sizes".into(),
                    ));
                }
                *self.frame.insert((snapshot.box_len, camera))
            }
        };
        if snapshot.dim != 1 || snapshot.box_len != box_len {
            return Err(RenderError::Snapshot(format!(
                "a space-time diagram needs 1D snapshots of one box length; found d = {} and L = {} \
                 after L = {box_len}",
                snapshot.dim, snapshot.box_len
            )));
        }
        let diagram_width = self.width - self.panel_width.unwrap_or(0);
        let row = RodRow::new(snapshot, &self.view.coloring, camera, diagram_width)?;
        self.rows.push(row);
        Ok(())
    }

    /// The picture, once every row is in.
    pub fn image(&self) -> Result<RgbaImage, RenderError> {
        if self.rows.len() != self.height as usize {
            return Err(RenderError::Snapshot(format!(
                "a space-time diagram of {} rows has {}",
                self.height,
                self.rows.len()
            )));
        }
        let view = &self.view;
        let scale = view
            .coloring
            .scale(self.rows.iter().flat_map(|r| r.extent.iter().flatten()));
        let mut image = RgbaImage::new(self.width, self.height);
        for (y, row) in self.rows.iter().enumerate() {
            let pixels = row.colour(&scale, view.coloring.palette, view.background);
            for (x, rgba) in pixels.chunks_exact(4).enumerate() {
                image.put_pixel(x as u32, y as u32, Rgba(rgba.try_into().unwrap()));
            }
        }
        if let Some(pw) = self.panel_width {
            let font = Font::new()?;
            let panel = colorbar::draw_panel(
                &font,
                &scale,
                view.coloring.palette,
                view.coloring.by.label(),
                view.background,
                pw,
                self.height,
            );
            image::imageops::replace(&mut image, &panel, (self.width - pw) as i64, 0);
        }
        Ok(image)
    }
}

/// One row of a space-time diagram before it is coloured: per pixel, the length of rod inside
/// it and the mean over that length of the colouring quantity (of its log10 on a logarithmic
/// scale), so that the row can be coloured again when the range changes, as it does in the
/// explorer while rows arrive. To first order in the spread of values within a pixel, the
/// colour of the mean is the mean of the rods' colours.
#[derive(Clone, Debug, PartialEq)]
pub struct RodRow {
    coverage: Vec<f32>,
    mean: Vec<f32>,
    log: bool,
    /// The least and greatest value among the row's rods that the scale can show.
    pub extent: Option<[f32; 2]>,
}

impl RodRow {
    /// The row of `snapshot` (1D) over the `x` extent of `camera`, `width` pixels wide.
    pub fn new(
        snapshot: &Snapshot,
        coloring: &Coloring,
        camera: Camera2d,
        width: u32,
    ) -> Result<Self, RenderError> {
        validate(snapshot)?;
        let values = coloring.values(snapshot);
        let log = coloring.log_scale;
        let shown = |v: f32| v.is_finite() && (!log || v > 0.0);
        let extent = values
            .iter()
            .filter(|&&v| shown(v))
            .fold(None, |e: Option<[f32; 2]>, &v| {
                Some(e.map_or([v, v], |[lo, hi]| [lo.min(v), hi.max(v)]))
            });
        let mut row = Self {
            coverage: vec![0.0; width as usize],
            mean: vec![0.0; width as usize],
            log,
            extent,
        };
        let box_len = snapshot.box_len;
        let x0 = (camera.center[0] - camera.half_size[0]) as f64;
        let x1 = (camera.center[0] + camera.half_size[0]) as f64;
        let pixel = (x1 - x0) / width as f64;
        for ((p, &sigma), &value) in snapshot
            .positions
            .iter()
            .zip(&snapshot.diameters)
            .zip(&values)
        {
            if !shown(value) {
                continue;
            }
            let value = if log { value.log10() } else { value };
            let centre = (p[0] as f64).rem_euclid(box_len);
            let half = sigma.abs() as f64 / 2.0;
            // The rod and its periodic images, cut to the box (the picture) and to the crop.
            for shift in [-box_len, 0.0, box_len] {
                let a = (centre - half + shift).max(0.0).max(x0);
                let b = (centre + half + shift).min(box_len).min(x1);
                if a < b {
                    row.cover((a - x0) / pixel, (b - x0) / pixel, value);
                }
            }
        }
        for (m, &c) in row.mean.iter_mut().zip(&row.coverage) {
            if c > 0.0 {
                *m /= c;
            }
        }
        Ok(row)
    }

    /// Adds `value` weighted by the overlap of `[a, b)` (in pixels) with each pixel.
    fn cover(&mut self, a: f64, b: f64, value: f32) {
        let first = a.floor().max(0.0) as usize;
        let last = (b.ceil() as usize).min(self.coverage.len());
        for j in first..last {
            let overlap = (b.min(j as f64 + 1.0) - a.max(j as f64)).max(0.0) as f32;
            self.coverage[j] += overlap;
            self.mean[j] += overlap * value;
        }
    }

    /// The row as sRGB bytes, four per pixel, coloured on `scale` over `background`.
    pub fn colour(&self, scale: &ColorScale, palette: Palette, background: [u8; 3]) -> Vec<u8> {
        let bg = background.map(srgb_to_linear);
        let mut pixels = Vec::with_capacity(4 * self.coverage.len());
        for (&coverage, &mean) in self.coverage.iter().zip(&self.mean) {
            // Touching rods can share a pixel; never let their coverage add past one.
            let covered = coverage.min(1.0);
            let colour = if covered > 0.0 {
                let value = if self.log {
                    10f64.powf(mean as f64)
                } else {
                    mean as f64
                };
                palette.eval(scale.fraction(value)).map(srgb_to_linear)
            } else {
                bg
            };
            pixels.extend(
                (0..3).map(|k| linear_to_srgb(colour[k] * covered + bg[k] * (1.0 - covered))),
            );
            pixels.push(255);
        }
        pixels
    }
}
