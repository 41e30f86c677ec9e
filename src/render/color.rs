//! From particle properties to colours, through perceptual maps from `colorous`.

use super::RenderError;
use crate::observe::clusters::local_packing_fraction;
use crate::snapshot::Snapshot;

/// The per-particle quantity shown as colour.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ColorBy {
    #[default]
    Mass,
    Diameter,
    Speed,
    /// Local packing fraction, on the grid that defines clusters (`observe::clusters`).
    Density,
}

impl ColorBy {
    /// The colour bar's title.
    pub fn label(self) -> &'static str {
        match self {
            ColorBy::Mass => "mass",
            ColorBy::Diameter => "diameter",
            ColorBy::Speed => "speed",
            ColorBy::Density => "local φ",
        }
    }
}

/// Perceptually uniform colour maps, dark (low values) to bright (high values).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Palette {
    #[default]
    Viridis,
    Inferno,
    Magma,
    Plasma,
    Cividis,
    Turbo,
}

impl Palette {
    /// The sRGB colour at `t` in `[0, 1]` (clamped).
    pub fn eval(self, t: f64) -> [u8; 3] {
        let gradient = match self {
            Palette::Viridis => colorous::VIRIDIS,
            Palette::Inferno => colorous::INFERNO,
            Palette::Magma => colorous::MAGMA,
            Palette::Plasma => colorous::PLASMA,
            Palette::Cividis => colorous::CIVIDIS,
            Palette::Turbo => colorous::TURBO,
        };
        // NaN would reach colorous' table lookup; map it to the low end instead.
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        gradient.eval_continuous(t).into_array()
    }
}

/// Which values the ends of the colour map stand for.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum ColorRange {
    /// The smallest and largest value in the snapshot (for a space-time diagram: in all rows).
    #[default]
    Auto,
    /// Fixed ends, so that colours compare across frames; values outside are clamped.
    Fixed { min: f64, max: f64 },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coloring {
    pub by: ColorBy,
    pub palette: Palette,
    pub range: ColorRange,
    /// Map log10 of the value: masses in an aggregating gas span decades.
    pub log_scale: bool,
    /// Target cell side for [`ColorBy::Density`], in the snapshot's length unit.
    pub density_cell: f64,
}

impl Default for Coloring {
    fn default() -> Self {
        Self {
            by: ColorBy::Mass,
            palette: Palette::Viridis,
            range: ColorRange::Auto,
            log_scale: false,
            density_cell: 1.0,
        }
    }
}

/// A resolved colour range: the values at the two ends of the map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColorScale {
    pub min: f64,
    pub max: f64,
    pub log: bool,
}

impl ColorScale {
    /// Position of `value` along the map, clamped to `[0, 1]`.
    pub fn fraction(&self, value: f64) -> f64 {
        let (v, lo, hi) = if self.log {
            (
                value.max(f64::MIN_POSITIVE).log10(),
                self.min.log10(),
                self.max.log10(),
            )
        } else {
            (value, self.min, self.max)
        };
        ((v - lo) / (hi - lo)).clamp(0.0, 1.0)
    }
}

impl Coloring {
    /// The quantity per particle, in snapshot order.
    pub(crate) fn values(&self, snapshot: &Snapshot) -> Vec<f32> {
        match self.by {
            ColorBy::Mass => snapshot.masses.clone(),
            ColorBy::Diameter => snapshot.diameters.clone(),
            ColorBy::Speed => (0..snapshot.len()).map(|i| snapshot.speed(i)).collect(),
            ColorBy::Density => local_packing_fraction(snapshot, self.density_cell),
        }
    }

    pub(crate) fn validate(&self) -> Result<(), RenderError> {
        if !(self.density_cell.is_finite() && self.density_cell > 0.0) {
            return Err(RenderError::View(format!(
                "the density cell must be positive and finite, got {}",
                self.density_cell
            )));
        }
        if let ColorRange::Fixed { min, max } = self.range {
            if !(min.is_finite() && max.is_finite() && min < max) {
                return Err(RenderError::View(format!(
                    "the colour range needs finite min < max, got {min}..{max}"
                )));
            }
            if self.log_scale && min <= 0.0 {
                return Err(RenderError::View(format!(
                    "a logarithmic colour range needs min > 0, got {min}"
                )));
            }
        }
        Ok(())
    }

    /// The range for `values`: fixed, or their extent. A single value gets a range around it so
    /// that it lands mid-map instead of dividing by zero.
    pub(crate) fn scale<'a>(&self, values: impl IntoIterator<Item = &'a f32>) -> ColorScale {
        let log = self.log_scale;
        if let ColorRange::Fixed { min, max } = self.range {
            return ColorScale { min, max, log };
        }
        let (lo, hi) = values
            .into_iter()
            .map(|&v| v as f64)
            .filter(|v| v.is_finite() && (!log || *v > 0.0))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        let (min, max) = if lo > hi {
            if log { (1.0, 10.0) } else { (0.0, 1.0) }
        } else if lo == hi {
            if log {
                (lo / 2.0, lo * 2.0)
            } else {
                let pad = (lo.abs() * 0.5).max(0.5);
                (lo - pad, lo + pad)
            }
        } else {
            (lo, hi)
        };
        ColorScale { min, max, log }
    }
}

/// sRGB byte to linear intensity.
pub(crate) fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear intensity to the nearest sRGB byte.
pub(crate) fn linear_to_srgb(v: f32) -> u8 {
    let v = v.clamp(0.0, 1.0);
    let c = if v <= 0.0031308 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (c * 255.0).round() as u8
}
