//! The colour bar panel, rasterised on the CPU with a font compiled into the binary, so that
//! labels look the same with or without system fonts, headless or in a window.

use ab_glyph::{Font as _, FontRef, PxScale, ScaleFont as _, point};
use image::{Rgba, RgbaImage};

use super::RenderError;
use super::color::{ColorScale, Palette};

pub(crate) struct Font(FontRef<'static>);

impl Font {
    pub(crate) fn new() -> Result<Self, RenderError> {
        FontRef::try_from_slice(epaint_default_fonts::HACK_REGULAR)
            .map(Font)
            .map_err(|_| RenderError::Font)
    }

    pub(crate) fn advance(&self, text: &str, px: f32) -> f32 {
        let scaled = self.0.as_scaled(PxScale::from(px));
        text.chars()
            .map(|c| scaled.h_advance(scaled.glyph_id(c)))
            .sum()
    }

    /// Draws `text` with its left end at `x` and its digits vertically centred on `y_center`.
    pub(crate) fn draw(
        &self,
        image: &mut RgbaImage,
        text: &str,
        x: f32,
        y_center: f32,
        px: f32,
        ink: [u8; 3],
    ) {
        let scaled = self.0.as_scaled(PxScale::from(px));
        let baseline = y_center + (scaled.ascent() + scaled.descent()) / 2.0;
        let mut caret = x;
        for c in text.chars() {
            let id = scaled.glyph_id(c);
            let glyph = id.with_scale_and_position(px, point(caret, baseline));
            caret += scaled.h_advance(id);
            let Some(outline) = self.0.outline_glyph(glyph) else {
                continue;
            };
            let bounds = outline.px_bounds();
            outline.draw(|gx, gy, coverage| {
                let px = bounds.min.x as i64 + gx as i64;
                let py = bounds.min.y as i64 + gy as i64;
                blend(image, px, py, ink, coverage);
            });
        }
    }
}

fn blend(image: &mut RgbaImage, x: i64, y: i64, ink: [u8; 3], coverage: f32) {
    if x < 0 || y < 0 || x >= image.width() as i64 || y >= image.height() as i64 {
        return;
    }
    let a = coverage.clamp(0.0, 1.0);
    let p = image.get_pixel_mut(x as u32, y as u32);
    for k in 0..3 {
        p[k] = (p[k] as f32 * (1.0 - a) + ink[k] as f32 * a).round() as u8;
    }
}

/// Label size for an image of this height: readable at a few hundred pixels, and proportional
/// above, so a supersampled render downsamples to the same picture.
pub(crate) fn font_px(height: u32) -> f32 {
    (height as f32 / 45.0).max(11.0)
}

/// Width of the panel beside a scene of this height, or `None` when the bar would be too short
/// to carry labels. Fixed by the height alone, so that a changing range does not make the scene
/// jump sideways frame by frame; labels are at most seven characters of the monospaced font.
pub(crate) fn panel_width(height: u32) -> Option<u32> {
    let f = font_px(height);
    let (bar_top, bar_bottom) = bar_rows(height, f);
    (bar_bottom - bar_top >= 2.5 * f).then(|| (7.2 * f).round() as u32)
}

fn bar_rows(height: u32, f: f32) -> (f32, f32) {
    ((2.3 * f).round(), (height as f32 - f).round())
}

/// Dark text on a light background and light text on a dark one.
pub(crate) fn ink_for(background: [u8; 3]) -> [u8; 3] {
    let luma = 0.2126 * background[0] as f32
        + 0.7152 * background[1] as f32
        + 0.0722 * background[2] as f32;
    if luma > 128.0 {
        [20, 20, 20]
    } else {
        [235, 235, 235]
    }
}

/// The panel: title on top, the bar (maximum at the top row, minimum at the bottom row, exactly
/// the map's end colours), ticks and labels to its right.
pub(crate) fn draw_panel(
    font: &Font,
    scale: &ColorScale,
    palette: Palette,
    title: &str,
    background: [u8; 3],
    width: u32,
    height: u32,
) -> RgbaImage {
    let f = font_px(height);
    let ink = ink_for(background);
    let [r, g, b] = background;
    let mut image = RgbaImage::from_pixel(width, height, Rgba([r, g, b, 255]));
    let (top, bottom) = bar_rows(height, f);
    let (top, bottom) = (top as u32, (bottom as u32).min(height));
    let bar_x = (0.6 * f).round() as u32;
    let bar_w = f.round() as u32;
    let rows = bottom.saturating_sub(top);
    if rows < 2 {
        return image;
    }
    for y in top..bottom {
        let t = (bottom - 1 - y) as f64 / (rows - 1) as f64;
        let [r, g, b] = palette.eval(t);
        for x in bar_x..(bar_x + bar_w).min(width) {
            image.put_pixel(x, y, Rgba([r, g, b, 255]));
        }
    }
    font.draw(&mut image, title, bar_x as f32, 1.1 * f, f, ink);
    let tick_len = (0.35 * f).round() as u32;
    let thickness = (f / 12.0).round().max(1.0) as u32;
    let label_x = (bar_x + bar_w + tick_len) as f32 + 0.25 * f;
    let max_ticks = ((rows as f32 / (1.8 * f)) as usize).clamp(2, 7);
    for (value, label) in ticks(scale, max_ticks) {
        let fraction = scale.fraction(value) as f32;
        let y = (bottom - 1) as f32 - fraction * (rows - 1) as f32;
        let y0 = (y - (thickness as f32 - 1.0) / 2.0).round().max(0.0) as u32;
        for yy in y0..(y0 + thickness).min(height) {
            for x in (bar_x + bar_w)..(bar_x + bar_w + tick_len).min(width) {
                image.put_pixel(x, yy, Rgba([ink[0], ink[1], ink[2], 255]));
            }
        }
        let room = width as f32 - label_x;
        let size = if font.advance(&label, f) > room {
            f * room / font.advance(&label, f)
        } else {
            f
        };
        font.draw(&mut image, &label, label_x, y, size, ink);
    }
    image
}

/// Tick values inside the range with their labels: 1-2-5 steps on a linear scale, decades (with
/// 2 and 5 between when the range spans less than two decades) on a logarithmic one.
fn ticks(scale: &ColorScale, max_ticks: usize) -> Vec<(f64, String)> {
    let (lo, hi) = (scale.min, scale.max);
    if scale.log {
        let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        let multiples: &[f64] = if k1 - k0 <= 2 {
            &[1.0, 2.0, 5.0]
        } else {
            &[1.0]
        };
        let mut out: Vec<(f64, String)> = (k0..=k1)
            .flat_map(|k| multiples.iter().map(move |&m| (m, k)))
            .map(|(m, k)| (m * 10f64.powi(k), m, k))
            .filter(|(v, _, _)| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9))
            .map(|(v, m, k)| (v, log_label(m, k)))
            .collect();
        let every = out.len().div_ceil(max_ticks).max(1);
        if every > 1 {
            out = out.into_iter().step_by(every).collect();
        }
        return out;
    }
    // The finest 1-2-5 step that gives no more than `max_ticks` ticks.
    let count = |step: f64| (hi / step + 1e-9).floor() - (lo / step - 1e-9).ceil() + 1.0;
    let mut step = 10f64.powf(((hi - lo) / max_ticks as f64).log10().floor());
    for m in [1.0, 2.0, 5.0].iter().cycle() {
        let candidate = step * m;
        if count(candidate) <= max_ticks as f64 {
            step = candidate;
            break;
        }
        if *m == 5.0 {
            step *= 10.0;
        }
    }
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            (v, linear_label(v, step))
        })
        .collect()
}

fn log_label(mantissa: f64, exponent: i32) -> String {
    if (-2..=3).contains(&exponent) {
        linear_label(mantissa * 10f64.powi(exponent), 10f64.powi(exponent.min(0)))
    } else {
        format!("{mantissa}e{exponent}")
    }
}

/// `value` (a multiple of `step`) with just the digits that `step` resolves.
fn linear_label(value: f64, step: f64) -> String {
    let step_exp = step.log10().floor() as i32;
    // Multiples of a decimal step carry binary rounding noise, 3 × 0.1 = 0.30000000000000004.
    let value = if value.abs() < step * 1e-6 {
        0.0
    } else {
        value
    };
    let value_exp = if value == 0.0 {
        step_exp
    } else {
        value.abs().log10().floor() as i32
    };
    if value_exp >= 5 || step_exp <= -4 {
        if value == 0.0 {
            return "0".into();
        }
        let digits = (value_exp - step_exp).max(0) as usize;
        return format!("{value:.digits$e}");
    }
    let decimals = (-step_exp).max(0) as usize;
    format!("{value:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(min: f64, max: f64, log: bool) -> Vec<String> {
        ticks(&ColorScale { min, max, log }, 6)
            .into_iter()
            .map(|(_, s)| s)
            .collect()
    }

    #[test]
    fn linear_ticks_are_round_and_inside() {
        assert_eq!(
            labels(0.0, 1.0, false),
            ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]
        );
        assert_eq!(labels(1.0, 37.0, false), ["10", "20", "30"]);
        assert_eq!(labels(0.13, 0.52, false), ["0.2", "0.3", "0.4", "0.5"]);
        assert_eq!(labels(0.0, 3e5, false), ["0", "1e5", "2e5", "3e5"]);
    }

    #[test]
    fn log_ticks_are_decades() {
        assert_eq!(labels(1.0, 1e6, true), ["1", "100", "1e4", "1e6"]);
        assert_eq!(labels(1.0, 30.0, true), ["1", "2", "5", "10", "20"]);
    }
}
