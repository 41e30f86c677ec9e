//! PNG figures of the analysis, drawn with plotters into a memory buffer and encoded with
//! `image`. Text uses DejaVu Sans compiled into the binary (`assets/fonts`, with its licence),
//! so no system fonts are needed at run time; it covers the Greek letters, superscripts and
//! arrows the labels use.
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use super::AnalysisError;
use super::report::Analysis;

const SIZE: (u32, u32) = (1100, 800);
const FONT: &str = "sans-serif";
const FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

const DATA: RGBColor = RGBColor(31, 119, 180);
const FIT: RGBColor = RGBColor(214, 39, 40);
const GUIDE: RGBColor = RGBColor(60, 60, 60);
const CPY: RGBColor = RGBColor(44, 160, 44);
const OTHER: RGBColor = RGBColor(150, 150, 150);
const BAND: RGBColor = RGBColor(255, 200, 120);

/// One thing drawn in a figure.
pub(crate) enum Layer {
    Line {
        points: Vec<(f64, f64)>,
        color: RGBColor,
        width: u32,
        dashed: bool,
        label: Option<String>,
    },
    Points {
        points: Vec<(f64, f64)>,
        /// Standard errors in y, drawn as bars.
        err: Option<Vec<f64>>,
        color: RGBColor,
        filled: bool,
        size: u32,
        label: Option<String>,
    },
    /// A shaded band over x0..x1, the full height of the plot.
    Band { x0: f64, x1: f64, label: String },
}

/// How a figure's axes are scaled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axes {
    Linear,
    LogLog,
    /// Logarithmic time, linear values: local slopes against t.
    LogX,
}

/// A figure as drawn: axes over fixed ranges, layers in drawing order.
pub(crate) struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub axes: Axes,
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub legend: SeriesLabelPosition,
    pub layers: Vec<Layer>,
}

/// Draws all figures into `out` and returns their paths.
pub fn write_plots(analysis: &Analysis, out: &Path) -> Result<Vec<PathBuf>, AnalysisError> {
    register_font()?;
    let figures = [
        ("energy.png", energy_figure(analysis)),
        ("mass.png", mass_figure(analysis)),
        ("theta_i.png", theta_figure(analysis)),
        ("zeta_i.png", zeta_figure(analysis)),
        ("vrms_mass.png", velocity_figure(analysis)),
    ];
    let mut written = Vec::new();
    for (name, fig) in figures {
        let path = out.join(name);
        draw(&fig, &path)?;
        written.push(path);
    }
    Ok(written)
}

/// Makes the embedded font known to plotters (once): no system fonts are needed at run time.
pub(crate) fn register_font() -> Result<(), AnalysisError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(AnalysisError::Plot {
            path: PathBuf::from("(embedded font)"),
            message: "the embedded font could not be loaded".into(),
        })
    }
}

fn title_of(a: &Analysis) -> String {
    let r = &a.report;
    let model = r
        .model
        .as_deref()
        .map_or(String::new(), |m| format!(" {}", m.to_uppercase()));
    let runs = if r.runs == 1 {
        "1 run".to_string()
    } else {
        format!("{} runs", r.runs)
    };
    format!("{}D{model}, {runs}", r.dim)
}

/// "v ± e" with the error to two significant digits (at least three decimals).
fn pm(v: f64, e: f64) -> String {
    if e.is_finite() && e > 0.0 {
        let digits = (1 - e.log10().floor() as i32).clamp(3, 12) as usize;
        format!("{v:.digits$} ± {e:.digits$}")
    } else {
        format!("{v:.3}")
    }
}

/// Samples of c·x^p over the given range, evenly in ln x.
pub(crate) fn power_law(c: f64, p: f64, x0: f64, x1: f64) -> Vec<(f64, f64)> {
    (0..=100)
        .map(|k| {
            let x = x0 * (x1 / x0).powf(k as f64 / 100.0);
            (x, c * x.powf(p))
        })
        .collect()
}

fn fit_t_range(a: &Analysis, rows: &[usize]) -> (f64, f64) {
    let t = &a.curves.t;
    rows.iter().fold((f64::INFINITY, 0.0), |(lo, hi), &i| {
        (lo.min(t[i]), hi.max(t[i]))
    })
}

fn log_bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    (lo / 1.5, hi * 1.5)
}

fn lin_bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    let pad = 0.06 * (hi - lo).max(1e-3);
    (lo - pad, hi + pad)
}

/// Power-law guides are drawn a factor below (or above) the data so they do not hide it,
/// anchored at the data point where the fit range ends.
fn guide(t_anchor: f64, y_anchor: f64, p: f64, offset: f64, t0: f64, t1: f64) -> Vec<(f64, f64)> {
    power_law(offset * y_anchor / t_anchor.powf(p), p, t0, t1)
}

fn energy_figure(a: &Analysis) -> Figure {
    let (r, c) = (&a.report, &a.curves);
    curve_figure(
        a,
        Curve {
            title: "Energy decay",
            y_label: "E(t) / E(0)",
            data_label: "E(t)/E(0), ensemble mean",
            values: &c.energy,
            fit_rows: &c.theta_rows,
            band_label: "θ fit range",
            fit: r
                .energy_fit
                .as_ref()
                .map(|f| (f.legend(), sampled(a, |t| r.energy_curve(t)))),
            exponent: (-r.theta, format!("guide t⁻ᶿ, θ = {:.3}", r.theta)),
            cpy: (
                -r.cpy,
                format!("CPY guide t^(−2d/(d+2)), exponent {:.3}", r.cpy),
            ),
            legend: SeriesLabelPosition::LowerLeft,
        },
    )
}

fn mass_figure(a: &Analysis) -> Figure {
    let (r, c) = (&a.report, &a.curves);
    curve_figure(
        a,
        Curve {
            title: "Mass growth",
            y_label: "mean mass m  (units of σᵈ)",
            data_label: "m(t), ensemble mean",
            values: &c.mass,
            fit_rows: &c.zeta_rows,
            band_label: "ζ fit range",
            fit: r
                .mass_fit
                .as_ref()
                .map(|f| (f.legend(), sampled(a, |t| r.mass_curve(t)))),
            exponent: (r.zeta, format!("guide t^ζ, ζ = {:.3}", r.zeta)),
            cpy: (
                r.cpy,
                format!("CPY guide t^(2d/(d+2)), exponent {:.3}", r.cpy),
            ),
            legend: SeriesLabelPosition::UpperLeft,
        },
    )
}

/// What the energy and the mass figure each show: a curve of the ensemble against t, its fit
/// range and fitted form, and power-law guides of the fitted and the CPY exponent.
struct Curve<'a> {
    title: &'static str,
    y_label: &'static str,
    data_label: &'static str,
    values: &'a [f64],
    fit_rows: &'a [usize],
    band_label: &'static str,
    /// The fitted form's legend and points.
    fit: Option<(String, Vec<(f64, f64)>)>,
    /// Exponent (signed) and legend of each guide.
    exponent: (f64, String),
    cpy: (f64, String),
    legend: SeriesLabelPosition,
}

/// `f` at the sample times (NaN where it has no value, which the drawing skips).
fn sampled(a: &Analysis, f: impl Fn(f64) -> Option<f64>) -> Vec<(f64, f64)> {
    a.curves
        .t
        .iter()
        .map(|&t| (t, f(t).unwrap_or(f64::NAN)))
        .collect()
}

fn curve_figure(a: &Analysis, curve: Curve) -> Figure {
    let c = &a.curves;
    let data: Vec<(f64, f64)> =
        c.t.iter()
            .copied()
            .zip(curve.values.iter().copied())
            .collect();
    let (t0, t1) = (c.t[0], c.t[c.t.len() - 1]);
    let (f0, f1) = fit_t_range(a, curve.fit_rows);
    let end = *curve
        .fit_rows
        .last()
        .expect("fit ranges have at least three samples");
    let mut layers = vec![
        Layer::Band {
            x0: f0,
            x1: f1,
            label: curve.band_label.into(),
        },
        Layer::Points {
            points: data,
            err: None,
            color: DATA,
            filled: true,
            size: 2,
            label: Some(curve.data_label.into()),
        },
    ];
    if let Some((label, points)) = curve.fit {
        layers.push(Layer::Line {
            points,
            color: FIT,
            width: 2,
            dashed: false,
            label: Some(label),
        });
    }
    // The guides are anchored where the fit range ends, the fitted exponent's below the curve
    // and the CPY one above it, from a decade before the range to a factor 3 after it.
    let (ta, ya) = (c.t[end], curve.values[end]);
    let span = ((f0 / 10.0).max(t0), (f1 * 3.0).min(t1));
    for ((exponent, label), offset, color) in [(curve.exponent, 0.4, GUIDE), (curve.cpy, 2.5, CPY)]
    {
        layers.push(Layer::Line {
            points: guide(ta, ya, exponent, offset, span.0, span.1),
            color,
            width: 2,
            dashed: true,
            label: Some(label),
        });
    }
    Figure {
        title: format!("{} — {}", curve.title, title_of(a)),
        x_label: "t  (units of σ√(m₀/kT₀))".into(),
        y_label: curve.y_label.into(),
        axes: Axes::LogLog,
        x: (t0 / 1.3, t1 * 1.3),
        // Room for the CPY guide above the data at the anchor.
        y: log_bounds(curve.values.iter().copied().chain([2.5 * ya])),
        legend: curve.legend,
        layers,
    }
}

/// θ_i against E or ζ_i against 1/m: all samples, the fit samples highlighted, the fitted line
/// and its extrapolation to the axis, the asymptote and the CPY value.
#[allow(clippy::too_many_arguments)]
fn instantaneous_figure(
    a: &Analysis,
    name: &str,
    var: &str,
    x: &[f64],
    y: &[f64],
    err: &[f64],
    rows: &[usize],
    intercept: (f64, f64),
    range_sys: f64,
    slope: f64,
    x_max: f64,
) -> Figure {
    let r = &a.report;
    let err_kind = if r.runs > 1 {
        "jackknife error"
    } else {
        "window-fit error"
    };
    let shown: Vec<usize> = (0..x.len())
        .filter(|&i| y[i].is_finite() && x[i] <= x_max)
        .collect();
    let in_fit = |i: &usize| rows.contains(i);
    let collect = |fit: bool| {
        let idx: Vec<usize> = shown.iter().copied().filter(|i| in_fit(i) == fit).collect();
        (
            idx.iter().map(|&i| (x[i], y[i])).collect::<Vec<_>>(),
            idx.iter().map(|&i| err[i]).collect::<Vec<_>>(),
        )
    };
    let (other, other_err) = collect(false);
    let (fit, fit_err) = collect(true);
    let (x_lo, x_hi) = rows.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &i| {
        (lo.min(x[i]), hi.max(x[i]))
    });
    let line = |x0: f64, x1: f64| {
        (0..=50)
            .map(|k| {
                let v = x0 + (x1 - x0) * k as f64 / 50.0;
                (v, intercept.0 + slope * v)
            })
            .collect::<Vec<_>>()
    };
    // The y range follows the fit samples, the asymptote and the CPY value; samples far
    // outside (finite-size scatter at late times) would squash the interesting part and are
    // left off the plot.
    let core = lin_bounds(rows.iter().map(|&i| y[i]).chain([
        intercept.0 - intercept.1,
        intercept.0 + intercept.1,
        r.cpy,
    ]));
    let reach = core.1 - core.0;
    let y_range = lin_bounds(
        shown
            .iter()
            .map(|&i| y[i])
            .filter(|v| *v > core.0 - reach && *v < core.1 + reach)
            .chain([core.0, core.1]),
    );
    let layers = vec![
        Layer::Points {
            points: other,
            err: Some(other_err),
            color: OTHER,
            filled: false,
            size: 3,
            label: Some(format!("{name}ᵢ outside the fit range")),
        },
        Layer::Points {
            points: fit,
            err: Some(fit_err),
            color: DATA,
            filled: true,
            size: 3,
            label: Some(format!("{name}ᵢ in the fit range (± {err_kind})")),
        },
        Layer::Line {
            points: line(x_lo, x_hi),
            color: FIT,
            width: 2,
            dashed: false,
            label: Some(format!("linear fit {name}ᵢ = {name} − {:.3}·{var}", -slope)),
        },
        Layer::Line {
            points: line(0.0, x_lo),
            color: FIT,
            width: 2,
            dashed: true,
            label: None,
        },
        Layer::Points {
            points: vec![(0.0, intercept.0)],
            err: Some(vec![intercept.1]),
            color: FIT,
            filled: true,
            size: 7,
            label: Some(format!(
                "asymptote {name} = {}{} ({var} → 0)",
                pm(intercept.0, intercept.1),
                if range_sys.is_finite() {
                    format!(" ± {range_sys:.1e} (range)")
                } else {
                    String::new()
                }
            )),
        },
        Layer::Line {
            points: vec![(0.0, r.cpy), (x_max, r.cpy)],
            color: CPY,
            width: 2,
            dashed: true,
            label: Some(format!("CPY 2d/(d+2) = {:.3}", r.cpy)),
        },
    ];
    Figure {
        title: format!("Instantaneous exponent {name}ᵢ — {}", title_of(a)),
        x_label: var.into(),
        y_label: format!("{name}ᵢ"),
        axes: Axes::Linear,
        x: (0.0, x_max * 1.02),
        y: y_range,
        legend: SeriesLabelPosition::LowerLeft,
        layers,
    }
}

fn theta_figure(a: &Analysis) -> Figure {
    let (r, c) = (&a.report, &a.curves);
    let x_max = c
        .energy
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max)
        .min(1.0);
    let mut fig = instantaneous_figure(
        a,
        "θ",
        "E",
        &c.energy,
        &c.local.theta_i,
        &c.theta_i_err,
        &c.theta_rows,
        (r.theta, r.theta_err),
        r.theta_sys,
        -r.a,
        x_max,
    );
    fig.title = format!("θᵢ = −d ln E / d ln t — {}", title_of(a));
    fig.x_label = "E(t) / E(0)".into();
    fig
}

fn zeta_figure(a: &Analysis) -> Figure {
    let (r, c) = (&a.report, &a.curves);
    let inv_m: Vec<f64> = c.mass.iter().map(|m| 1.0 / m).collect();
    let mut fig = instantaneous_figure(
        a,
        "ζ",
        "1/m",
        &inv_m,
        &c.local.zeta_i,
        &c.zeta_i_err,
        &c.zeta_rows,
        (r.zeta, r.zeta_err),
        r.zeta_sys,
        -r.zeta_slope,
        1.0 / r.m0,
    );
    fig.title = format!("ζᵢ = d ln m / d ln t — {}", title_of(a));
    fig.x_label = "1/m  (units of σ⁻ᵈ)".into();
    fig
}

fn velocity_figure(a: &Analysis) -> Figure {
    let (r, c) = (&a.report, &a.curves);
    let data: Vec<(f64, f64)> = c
        .mass
        .iter()
        .copied()
        .zip(c.v_rms.iter().copied())
        .collect();
    let rows = &c.zeta_rows;
    let (m0, m1) = (c.mass[rows[0]], c.mass[rows[rows.len() - 1]]);
    let end = rows[rows.len() - 1];
    let (m_lo, m_hi) = log_bounds(c.mass.iter().copied());
    let layers = vec![
        Layer::Band {
            x0: m0,
            x1: m1,
            label: "ζ fit range".into(),
        },
        Layer::Points {
            points: data,
            err: None,
            color: DATA,
            filled: true,
            size: 2,
            label: Some("v_rms against m, ensemble mean".into()),
        },
        Layer::Line {
            points: power_law(r.v_rms_prefactor, -r.z, m0, m1),
            color: FIT,
            width: 3,
            dashed: false,
            label: Some(format!("fit v_rms ∝ m⁻ᶻ, z = {}", pm(r.z, r.z_err))),
        },
        Layer::Line {
            points: guide(c.mass[end], c.v_rms[end], -0.5, 2.5, m0 / 10.0, m1 * 3.0),
            color: CPY,
            width: 2,
            dashed: true,
            label: Some("CPY guide m^(−1/2)".into()),
        },
    ];
    Figure {
        title: format!("v_rms against mass — {}", title_of(a)),
        x_label: "mean mass m  (units of σᵈ)".into(),
        y_label: "v_rms  (units of √(kT₀/m₀))".into(),
        axes: Axes::LogLog,
        x: (m_lo, m_hi),
        y: log_bounds(c.v_rms.iter().copied().chain([2.5 * c.v_rms[end]])),
        legend: SeriesLabelPosition::LowerLeft,
        layers,
    }
}

/// Tick labels: powers of ten as 10^k with superscripts, other values compactly.
fn tick(v: f64) -> String {
    if v > 0.0 {
        let e = v.log10();
        if (e - e.round()).abs() < 1e-6 && e.abs() >= 3.0 {
            return format!("10{}", superscript(e.round() as i32));
        }
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

fn superscript(k: i32) -> String {
    k.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'][d as usize - '0' as usize],
        })
        .collect()
}

/// Draws `fig` into a PNG file at `path`.
pub(crate) fn draw(fig: &Figure, path: &Path) -> Result<(), AnalysisError> {
    let plot_err = |e: &dyn std::fmt::Display| AnalysisError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let (w, h) = SIZE;
    let mut buffer = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(&e))?;
        let result = match fig.axes {
            Axes::LogLog => draw_on(
                fig,
                &root,
                ((fig.x.0..fig.x.1).log_scale(), true),
                ((fig.y.0..fig.y.1).log_scale(), true),
            ),
            Axes::Linear => draw_on(
                fig,
                &root,
                (fig.x.0..fig.x.1, false),
                (fig.y.0..fig.y.1, false),
            ),
            Axes::LogX => draw_on(
                fig,
                &root,
                ((fig.x.0..fig.x.1).log_scale(), true),
                (fig.y.0..fig.y.1, false),
            ),
        };
        result.map_err(|e| plot_err(&e))?;
        root.present().map_err(|e| plot_err(&e))?;
    }
    let image = image::RgbImage::from_raw(w, h, buffer).expect("buffer has w·h·3 bytes");
    image.save(path).map_err(|e| plot_err(&e))
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn builder<'a, 'b>(
    fig: &Figure,
    root: &'a DrawingArea<BitMapBackend<'b>, Shift>,
) -> ChartBuilder<'a, 'b, BitMapBackend<'b>> {
    let mut b = ChartBuilder::on(root);
    b.caption(&fig.title, (FONT, 30))
        .margin(24)
        .x_label_area_size(70)
        .y_label_area_size(100);
    b
}

/// Draws `fig` on axes `x` and `y`, each a plain or a log-scaled range; a log axis gets more
/// labels, one per decade or so.
fn draw_on<X, Y>(
    fig: &Figure,
    root: &DrawingArea<BitMapBackend, Shift>,
    (x, x_log): (X, bool),
    (y, y_log): (Y, bool),
) -> DrawResult
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = builder(fig, root).build_cartesian_2d(x, y)?;
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(&fig.x_label)
        .y_desc(&fig.y_label)
        .label_style((FONT, 20))
        .axis_desc_style((FONT, 24))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08));
    if x_log {
        mesh.x_labels(12);
    }
    if y_log {
        mesh.y_labels(12);
    }
    mesh.draw()?;
    draw_layers(fig, &mut chart)
}

/// Splits a polyline into the pieces inside the plot: plotters does not clip lines to the
/// plotting area, and guide lines would run over the axes.
fn clip(fig: &Figure, points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let inside = |&(x, y): &(f64, f64)| {
        x.is_finite()
            && y.is_finite()
            && x >= fig.x.0
            && x <= fig.x.1
            && y >= fig.y.0
            && y <= fig.y.1
    };
    let mut pieces = Vec::new();
    let mut current = Vec::new();
    for p in points {
        if inside(p) {
            current.push(*p);
        } else if !current.is_empty() {
            pieces.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        pieces.push(current);
    }
    pieces
}

fn draw_layers<'a, X, Y>(
    fig: &Figure,
    chart: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, Y>>,
) -> DrawResult
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    for layer in &fig.layers {
        match layer {
            Layer::Band { x0, x1, label } => {
                let rect = [(*x0, fig.y.0), (*x1, fig.y.1)];
                chart
                    .draw_series([Rectangle::new(rect, BAND.mix(0.25).filled())])?
                    .label(label.as_str())
                    .legend(|(x, y)| {
                        Rectangle::new([(x, y - 7), (x + 24, y + 7)], BAND.mix(0.5).filled())
                    });
            }
            Layer::Line {
                points,
                color,
                width,
                dashed,
                label,
            } => {
                let style = color.stroke_width(*width);
                let mut first = true;
                for piece in clip(fig, points) {
                    let series = if *dashed {
                        chart.draw_series(DashedLineSeries::new(piece, 10, 7, style))?
                    } else {
                        chart.draw_series(LineSeries::new(piece, style))?
                    };
                    if let (true, Some(label)) = (first, label) {
                        series
                            .label(label.as_str())
                            .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], style));
                    }
                    first = false;
                }
            }
            Layer::Points {
                points,
                err,
                color,
                filled,
                size,
                label,
            } => {
                if let Some(err) = err {
                    chart.draw_series(points.iter().zip(err).filter_map(|(&(x, y), &e)| {
                        // Error bars are clipped to the plot like lines.
                        let lo = (y - e).max(fig.y.0);
                        let hi = (y + e).min(fig.y.1);
                        (e.is_finite() && e > 0.0).then(|| {
                            ErrorBar::new_vertical(x, lo, y, hi, color.mix(0.7).stroke_width(1), 6)
                        })
                    }))?;
                }
                let style = if *filled {
                    color.filled()
                } else {
                    color.stroke_width(2)
                };
                let s = *size;
                let inside = points
                    .iter()
                    .copied()
                    .filter(|p| !clip(fig, &[*p]).is_empty())
                    .map(move |p| Circle::new(p, s, style));
                let series = chart.draw_series(inside)?;
                if let Some(label) = label {
                    series
                        .label(label.as_str())
                        .legend(move |(x, y)| Circle::new((x + 12, y), s.max(4), style));
                }
            }
        }
    }
    chart
        .configure_series_labels()
        .position(fig.legend.clone())
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .label_font((FONT, 19))
        .draw()?;
    Ok(())
}
