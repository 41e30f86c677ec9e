//! A small multi-series chart for the paper figures, where several ensembles share one plot.
//!
//! `analysis::plot` draws one ensemble per figure; this draws many series the same way
//! (plotters into a memory buffer, PNG through `image`), with its size, embedded font and tick
//! labels.
use std::path::Path;

use anyhow::anyhow;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::analysis::plot::{FONT, SIZE, register_font, tick};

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
    /// Log-log if true, otherwise linear axes.
    pub log: bool,
    pub series: Vec<Series>,
    pub legend: SeriesLabelPosition,
    /// Axis ranges; computed from the series that set them where absent.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
}

impl Chart {
    pub fn new(title: &str, x_label: &str, y_label: &str, log: bool) -> Self {
        Self {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            log,
            series: Vec::new(),
            legend: SeriesLabelPosition::UpperRight,
            x_range: None,
            y_range: None,
        }
    }

    fn bounds(&self, pick: impl Fn(&(f64, f64)) -> f64, with_err: bool) -> (f64, f64) {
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
        let ok = |v: &&f64| v.is_finite() && (!self.log || **v > 0.0);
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
            return if self.log { (0.1, 10.0) } else { (0.0, 1.0) };
        }
        if self.log {
            (lo / 1.5, hi * 1.5)
        } else {
            let pad = 0.06 * (hi - lo).max(1e-3);
            (lo - pad, hi + pad)
        }
    }

    /// Draws the chart into a PNG file.
    pub fn write(&self, path: &Path) -> anyhow::Result<()> {
        register_font()?;
        let x = self.x_range.unwrap_or_else(|| self.bounds(|p| p.0, false));
        let y = self.y_range.unwrap_or_else(|| self.bounds(|p| p.1, true));
        let fail = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", path.display());
        let (w, h) = SIZE;
        let mut buffer = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buffer, SIZE).into_drawing_area();
            root.fill(&WHITE).map_err(|e| fail(&e))?;
            let drawn = if self.log {
                self.draw_log(&root, x, y)
            } else {
                self.draw_linear(&root, x, y)
            };
            drawn.map_err(|e| fail(&e))?;
            root.present().map_err(|e| fail(&e))?;
        }
        let image = image::RgbImage::from_raw(w, h, buffer).expect("buffer has w·h·3 bytes");
        image.save(path).map_err(|e| fail(&e))
    }

    fn draw_log(
        &self,
        root: &DrawingArea<BitMapBackend, Shift>,
        x: (f64, f64),
        y: (f64, f64),
    ) -> DrawResult {
        let mut chart = self
            .builder(root)
            .build_cartesian_2d((x.0..x.1).log_scale(), (y.0..y.1).log_scale())?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style((FONT, 20))
            .axis_desc_style((FONT, 24))
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .x_labels(12)
            .y_labels(12)
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.08))
            .draw()?;
        self.draw_series(&mut chart, x, y)
    }

    fn draw_linear(
        &self,
        root: &DrawingArea<BitMapBackend, Shift>,
        x: (f64, f64),
        y: (f64, f64),
    ) -> DrawResult {
        let mut chart = self.builder(root).build_cartesian_2d(x.0..x.1, y.0..y.1)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style((FONT, 20))
            .axis_desc_style((FONT, 24))
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.08))
            .draw()?;
        self.draw_series(&mut chart, x, y)
    }

    fn builder<'a, 'b>(
        &self,
        root: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    ) -> ChartBuilder<'a, 'b, BitMapBackend<'b>> {
        let mut b = ChartBuilder::on(root);
        b.caption(&self.title, (FONT, 28))
            .margin(24)
            .x_label_area_size(70)
            .y_label_area_size(100);
        b
    }

    fn draw_series<'a, X, Y>(
        &self,
        chart: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, Y>>,
        x: (f64, f64),
        y: (f64, f64),
    ) -> DrawResult
    where
        X: Ranged<ValueType = f64>,
        Y: Ranged<ValueType = f64>,
    {
        let inside = |&(px, py): &(f64, f64)| {
            px.is_finite() && py.is_finite() && px >= x.0 && px <= x.1 && py >= y.0 && py <= y.1
        };
        for s in &self.series {
            match s.style {
                Style::Line { width, dashed } => {
                    let style = s.color.stroke_width(width);
                    // plotters does not clip lines to the plot, so draw only the pieces inside.
                    let mut first = true;
                    for piece in s.points.split(|p| !inside(p)).filter(|p| p.len() >= 2) {
                        let series = if dashed {
                            chart.draw_series(DashedLineSeries::new(
                                piece.to_vec(),
                                10,
                                7,
                                style,
                            ))?
                        } else {
                            chart.draw_series(LineSeries::new(piece.to_vec(), style))?
                        };
                        if let (true, Some(label)) = (first, &s.label) {
                            series.label(label.as_str()).legend(move |(lx, ly)| {
                                PathElement::new([(lx, ly), (lx + 24, ly)], style)
                            });
                        }
                        first = false;
                    }
                }
                Style::Markers { size, filled } => {
                    if let Some(err) = &s.y_err {
                        let bars = s
                            .points
                            .iter()
                            .zip(err)
                            .filter(|&(p, &e)| inside(p) && e.is_finite() && e > 0.0)
                            .map(|(&(px, py), &e)| {
                                let (lo, hi) = ((py - e).max(y.0), (py + e).min(y.1));
                                ErrorBar::new_vertical(px, lo, py, hi, s.color.stroke_width(1), 6)
                            });
                        chart.draw_series(bars)?;
                    }
                    let style = if filled {
                        s.color.filled()
                    } else {
                        s.color.stroke_width(2)
                    };
                    let dots = s
                        .points
                        .iter()
                        .copied()
                        .filter(inside)
                        .map(move |p| Circle::new(p, size, style));
                    let series = chart.draw_series(dots)?;
                    if let Some(label) = &s.label {
                        series
                            .label(label.as_str())
                            .legend(move |(lx, ly)| Circle::new((lx + 12, ly), size.max(4), style));
                    }
                }
            }
        }
        chart
            .configure_series_labels()
            .position(self.legend.clone())
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font((FONT, 18))
            .draw()?;
        Ok(())
    }
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;
