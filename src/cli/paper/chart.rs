//! A small multi-series chart for the paper figures, where several ensembles share one plot.
//!
//! `analysis::plot` draws one ensemble per figure; this gathers many series, sets the axis
//! ranges from them, and has `analysis::plot` draw the result.
use std::path::Path;

use plotters::prelude::*;

use crate::analysis::plot::{Axes, Figure, Layer, draw, register_font};

/// Distinct colours for the cases (matplotlib's tab10), in order.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];
pub const BLACK_LINE: RGBColor = RGBColor(40, 40, 40);

#[derive(Clone, Copy, Debug)]
pub enum Style {
    Line { width: u32, dashed: bool },
    Markers { size: u32, filled: bool },
}

#[derive(Clone, Debug)]
pub struct Series {
    pub label: Option<String>,
    pub points: Vec<(f64, f64)>,
    /// Standard errors in y, drawn as bars.
    pub y_err: Option<Vec<f64>>,
    pub color: RGBColor,
    pub style: Style,
    /// Whether the series sets the axis ranges; guide lines do not.
    pub sets_range: bool,
}

impl Series {
    pub fn markers(label: impl Into<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            label: Some(label.into()),
            points,
            y_err: None,
            color,
            style: Style::Markers {
                size: 3,
                filled: true,
            },
            sets_range: true,
        }
    }

    pub fn line(label: Option<String>, points: Vec<(f64, f64)>, color: RGBColor) -> Self {
        Self {
            label,
            points,
            y_err: None,
            color,
            style: Style::Line {
                width: 2,
                dashed: false,
            },
            sets_range: false,
        }
    }

    pub fn dashed(mut self) -> Self {
        if let Style::Line { width, .. } = self.style {
            self.style = Style::Line {
                width,
                dashed: true,
            };
        }
        self
    }

    pub fn hollow(mut self, size: u32) -> Self {
        self.style = Style::Markers {
            size,
            filled: false,
        };
        self
    }

    pub fn sized(mut self, size: u32) -> Self {
        if let Style::Markers { filled, .. } = self.style {
            self.style = Style::Markers { size, filled };
        }
        self
    }

    pub fn with_errors(mut self, err: Vec<f64>) -> Self {
        self.y_err = Some(err);
        self
    }
}

pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub axes: Axes,
    pub series: Vec<Series>,
    pub legend: SeriesLabelPosition,
    /// Axis ranges; computed from the series that set them where absent.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
}

impl Chart {
    pub fn new(title: &str, x_label: &str, y_label: &str, axes: Axes) -> Self {
        Self {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            axes,
            series: Vec::new(),
            legend: SeriesLabelPosition::UpperRight,
            x_range: None,
            y_range: None,
        }
    }

    fn bounds(&self, pick: impl Fn(&(f64, f64)) -> f64, with_err: bool, log: bool) -> (f64, f64) {
        let mut values = Vec::new();
        for s in self.series.iter().filter(|s| s.sets_range) {
            for (k, p) in s.points.iter().enumerate() {
                let v = pick(p);
                let e = match (&s.y_err, with_err) {
                    (Some(err), true) => err.get(k).copied().filter(|e| e.is_finite()),
                    _ => None,
                }
                .unwrap_or(0.0);
                values.extend([v - e, v + e]);
            }
        }
        let ok = |v: &&f64| v.is_finite() && (!log || **v > 0.0);
        let lo = values
            .iter()
            .filter(ok)
            .copied()
            .fold(f64::INFINITY, f64::min);
        let hi = values
            .iter()
            .filter(ok)
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        if !(lo.is_finite() && hi.is_finite()) {
            return if log { (0.1, 10.0) } else { (0.0, 1.0) };
        }
        if log {
            (lo / 1.5, hi * 1.5)
        } else {
            let pad = 0.06 * (hi - lo).max(1e-3);
            (lo - pad, hi + pad)
        }
    }

    /// Draws the chart into a PNG file, as `clump analyze` draws its figures.
    pub fn write(&self, path: &Path) -> anyhow::Result<()> {
        register_font()?;
        let layers = self
            .series
            .iter()
            .map(|s| match s.style {
                Style::Line { width, dashed } => Layer::Line {
                    points: s.points.clone(),
                    color: s.color,
                    width,
                    dashed,
                    label: s.label.clone(),
                },
                Style::Markers { size, filled } => Layer::Points {
                    points: s.points.clone(),
                    err: s.y_err.clone(),
                    color: s.color,
                    filled,
                    size,
                    label: s.label.clone(),
                },
            })
            .collect();
        let figure = Figure {
            title: self.title.clone(),
            x_label: self.x_label.clone(),
            y_label: self.y_label.clone(),
            axes: self.axes,
            x: self
                .x_range
                .unwrap_or_else(|| self.bounds(|p| p.0, false, self.axes != Axes::Linear)),
            y: self
                .y_range
                .unwrap_or_else(|| self.bounds(|p| p.1, true, self.axes == Axes::LogLog)),
            legend: self.legend.clone(),
            layers,
        };
        Ok(draw(&figure, path)?)
    }
}
