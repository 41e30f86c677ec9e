//! The targets' figures: E(t) and m(t) with power-law guides, instantaneous exponents against
//! E and 1/m with their fits, exponents against φ, and the curve of one case.

use std::path::Path;

use plotters::prelude::SeriesLabelPosition;

use super::chart::{self, BLACK_LINE, Chart, PALETTE, Series};
use super::preset::{self, Case, Figure, FigureKind, Guide, Target};
use super::{Outcome, cpy, gas, pm};
use crate::analysis::Ensemble;
use crate::analysis::options::DEFAULT_MIN_PARTICLES;
use crate::analysis::plot::{Axes, power_law};
use crate::analysis::report::Analysis;

/// Samples (t, y) of an ensemble-mean column with t > 0 and y > 0, for log-log plots, while
/// at least as many particles remain as the analysis needs: later samples are finite-size
/// effects (a handful of clusters), which the paper leaves out too.
pub(super) fn mean_curve(ensemble: &Ensemble, column: &str) -> Vec<(f64, f64)> {
    let (Some(t), Some(y), Some(n)) = (
        ensemble.column_index("t"),
        ensemble.column_index(column),
        ensemble.column_index("n_particles"),
    ) else {
        return Vec::new();
    };
    (0..ensemble.num_samples())
        .filter(|&i| ensemble.mean[n][i] >= DEFAULT_MIN_PARTICLES)
        .map(|i| (ensemble.mean[t][i], ensemble.mean[y][i]))
        .filter(|&(t, y)| t > 0.0 && y > 0.0 && y.is_finite())
        .collect()
}

/// Draws one figure of the target; returns a note when it could not be drawn.
pub(super) fn draw_figure(
    fig: &Figure,
    target: &Target,
    outcomes: &[Outcome],
    target_dir: &Path,
) -> anyhow::Result<Option<String>> {
    let path = target_dir.join(&fig.file);
    let chart = match fig.kind {
        FigureKind::Energy | FigureKind::Mass => time_figure(fig, target, outcomes),
        FigureKind::ThetaI | FigureKind::ZetaI => instantaneous_figure(fig, target, outcomes),
        FigureKind::ThetaT | FigureKind::ZetaT => gas::slope_figure(fig, target, outcomes),
        FigureKind::Exponents | FigureKind::Z => phi_figure(fig, target, outcomes),
        FigureKind::EnergyFit | FigureKind::MassFit | FigureKind::VrmsMass => {
            let case = fig.cases[0];
            match &outcomes[case].analysis {
                Ok(a) => Some(single_case_figure(fig, a, &target.cases[case].label)),
                Err(_) => {
                    return Ok(Some(format!(
                        "{}: not drawn, the analysis of '{}' failed",
                        fig.file, target.cases[case].label
                    )));
                }
            }
        }
    };
    match chart {
        Some(chart) => {
            chart.write(&path)?;
            Ok(None)
        }
        None => Ok(Some(format!(
            "{}: not drawn, no case shown has exponents",
            fig.file
        ))),
    }
}

/// E(t)/E(0) or m(t) of every case shown, with power-law guides.
pub(super) fn time_figure(fig: &Figure, target: &Target, outcomes: &[Outcome]) -> Option<Chart> {
    let energy = fig.kind == FigureKind::Energy;
    let (column, y_label) = if energy {
        ("energy_ratio", "E(t) / E(0)")
    } else {
        ("mean_mass", "mean mass m  (units of σᵈ)")
    };
    let mut chart = Chart::new(
        &fig.title,
        "t  (units of σ√(m₀/kT₀))",
        y_label,
        Axes::LogLog,
    );
    chart.legend = if energy {
        SeriesLabelPosition::LowerLeft
    } else {
        SeriesLabelPosition::UpperLeft
    };
    let mut first_anchor = None;
    for (k, &c) in fig.cases.iter().enumerate() {
        let (case, outcome) = (&target.cases[c], &outcomes[c]);
        let color = PALETTE[k % PALETTE.len()];
        let data = mean_curve(&outcome.ensemble, column);
        if data.is_empty() {
            continue;
        }
        chart
            .series
            .push(Series::markers(case.label.clone(), data.clone(), color).sized(2));
        // Guides run through the end of the fit range if there is one, else through the
        // last sample: the late times are the scaling regime the guide stands for (a granular
        // gas still cooling homogeneously has no fit, and its early times are Haff's law).
        let (anchor, fit_start) = match &outcome.analysis {
            Ok(a) => {
                let rows = if energy {
                    &a.curves.theta_rows
                } else {
                    &a.curves.zeta_rows
                };
                let (first, last) = (rows[0], rows[rows.len() - 1]);
                let y = if energy {
                    a.curves.energy[last]
                } else {
                    a.curves.mass[last]
                };
                ((a.curves.t[last], y), a.curves.t[first])
            }
            Err(_) => {
                let p = data[data.len() - 1];
                (p, p.0 / 30.0)
            }
        };
        first_anchor.get_or_insert((anchor, fit_start));
        let sign = if energy { -1.0 } else { 1.0 };
        let exponent = match (fig.guide, &outcome.analysis) {
            (Guide::Fit, Ok(a)) => Some(if energy {
                a.report.theta
            } else {
                a.report.zeta
            }),
            (Guide::Cpy, _) => Some(cpy(case.plan.sim.dim)),
            _ => None,
        };
        if let Some(p) = exponent {
            let what = match fig.guide {
                Guide::Cpy => "CPY ",
                _ => "",
            };
            chart.series.push(guide_line(
                Some(if energy {
                    format!("{what}t^(−{p:.3}) ({})", case.label)
                } else {
                    format!("{what}t^{p:.3} ({})", case.label)
                }),
                anchor,
                sign * p,
                (fit_start / 3.0, anchor.0 * 3.0),
                color,
            ));
        }
    }
    if chart.series.is_empty() {
        return None;
    }
    if let (Some(p), Some((anchor, fit_start))) = (fig.power_law, first_anchor) {
        let mut line = guide_line(
            Some(format!("t^{p}")),
            anchor,
            p,
            (fit_start / 3.0, anchor.0 * 10.0),
            BLACK_LINE,
        );
        line.style = chart::Style::Line {
            width: 3,
            dashed: false,
        };
        chart.series.push(line);
    }
    Some(chart)
}

/// The samples of an analysis that the figures show: those where at least as many particles
/// remain as the analysis needs (as `mean_curve`), so that the last handful of clusters does
/// not crowd the plot.
pub(super) fn shown_rows(a: &Analysis) -> Vec<usize> {
    (0..a.curves.t.len())
        .filter(|&i| a.curves.n_particles[i] >= DEFAULT_MIN_PARTICLES)
        .collect()
}

/// One case's E(t) with E = (θ/A)/(1 + a₀tᶿ) (`energy_fit`), m(t) with m = m₀ + B₀tᶻ
/// (`mass_fit`) or v_rms against m with its power law (`vrms_mass`), under the figure's
/// title: filled markers over the fit range, hollow ones outside it.
pub(super) fn single_case_figure(fig: &Figure, a: &Analysis, label: &str) -> Chart {
    let (r, c) = (&a.report, &a.curves);
    let rows = shown_rows(a);
    let (x, y, fit_rows): (&[f64], &[f64], &[usize]) = match fig.kind {
        FigureKind::EnergyFit => (&c.t, &c.energy, &c.theta_rows),
        FigureKind::MassFit => (&c.t, &c.mass, &c.zeta_rows),
        _ => (&c.mass, &c.v_rms, &c.zeta_rows),
    };
    let (x_label, y_label) = match fig.kind {
        FigureKind::EnergyFit => ("t  (units of σ√(m₀/kT₀))", "E(t) / E(0)"),
        FigureKind::MassFit => ("t  (units of σ√(m₀/kT₀))", "mean mass m  (units of σᵈ)"),
        _ => ("mean mass m  (units of σᵈ)", "v_rms  (units of √(kT₀/m₀))"),
    };
    let mut chart = Chart::new(&fig.title, x_label, y_label, Axes::LogLog);
    chart.legend = match fig.kind {
        FigureKind::MassFit => SeriesLabelPosition::UpperLeft,
        _ => SeriesLabelPosition::LowerLeft,
    };
    let ok = |i: &usize| x[*i] > 0.0 && y[*i] > 0.0 && y[*i].is_finite();
    let points = |fit: bool| -> Vec<(f64, f64)> {
        rows.iter()
            .filter(|i| ok(i) && fit_rows.contains(i) == fit)
            .map(|&i| (x[i], y[i]))
            .collect()
    };
    let what = match fig.kind {
        FigureKind::EnergyFit => "θ",
        _ => "ζ",
    };
    chart.series.push(Series {
        label: None,
        ..Series::markers("", points(false), PALETTE[0]).hollow(4)
    });
    chart.series.push(
        Series::markers(
            format!("{label}, ensemble mean ({what} fit range filled)"),
            points(true),
            PALETTE[0],
        )
        .sized(3),
    );
    let (x0, x1) = rows
        .iter()
        .filter(|i| ok(i))
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &i| {
            (lo.min(x[i]), hi.max(x[i]))
        });
    let end = fit_rows[fit_rows.len() - 1];
    let (f0, f1) = (x[fit_rows[0]], x[end]);
    let along = |f: &dyn Fn(f64) -> Option<f64>| -> Vec<(f64, f64)> {
        (0..=200)
            .filter_map(|k| {
                let t = x0 * (x1 / x0).powf(k as f64 / 200.0);
                f(t).map(|v| (t, v))
            })
            .collect()
    };
    match fig.kind {
        FigureKind::EnergyFit | FigureKind::MassFit => {
            // The fitted form over the whole range, and a power law of the fitted exponent
            // through the end of the fit range.
            let (fit, exponent, guide) = if matches!(fig.kind, FigureKind::EnergyFit) {
                (
                    r.energy_fit
                        .as_ref()
                        .map(|f| (f.legend(), along(&|t| r.energy_curve(t)))),
                    -r.theta,
                    format!("power law t^(−θ), θ = {:.3}", r.theta),
                )
            } else {
                (
                    r.mass_fit
                        .as_ref()
                        .map(|f| (f.legend(), along(&|t| r.mass_curve(t)))),
                    r.zeta,
                    format!("power law t^ζ, ζ = {:.3}", r.zeta),
                )
            };
            if let Some((legend, points)) = fit {
                chart
                    .series
                    .push(Series::line(Some(legend), points, PALETTE[1]));
            }
            chart.series.push(guide_line(
                Some(guide),
                (x[end], y[end]),
                exponent,
                (f0 / 3.0, f1 * 3.0),
                BLACK_LINE,
            ));
        }
        _ => {
            chart.series.push(Series {
                style: chart::Style::Line {
                    width: 3,
                    dashed: false,
                },
                ..Series::line(
                    Some(format!("fit v_rms ∝ m^(−z), z = {}", pm(r.z, r.z_err))),
                    power_law(r.v_rms_prefactor, -r.z, f0, f1),
                    PALETTE[1],
                )
            });
            chart.series.push(guide_line(
                Some("CPY m^(−1/2)".into()),
                (x[end], y[end]),
                -0.5,
                (f0 / 3.0, f1 * 3.0),
                BLACK_LINE,
            ));
        }
    }
    chart
}

/// A dashed power law c·t^p a factor 2 below the anchor point, so that it does not hide the
/// data it describes.
pub(super) fn guide_line(
    label: Option<String>,
    anchor: (f64, f64),
    p: f64,
    span: (f64, f64),
    color: plotters::style::RGBColor,
) -> Series {
    let c = 0.5 * anchor.1 / anchor.0.powf(p);
    Series::line(label, power_law(c, p, span.0, span.1), color).dashed()
}

/// θ_i against E or ζ_i against 1/m for every case shown, with the linear fits, their
/// extrapolation and the asymptotes.
pub(super) fn instantaneous_figure(
    fig: &Figure,
    target: &Target,
    outcomes: &[Outcome],
) -> Option<Chart> {
    let theta = fig.kind == FigureKind::ThetaI;
    let (x_label, y_label) = if theta {
        ("E(t) / E(0)", "θᵢ = −d ln E / d ln t")
    } else {
        ("1/m  (units of σ⁻ᵈ)", "ζᵢ = d ln m / d ln t")
    };
    let mut chart = Chart::new(&fig.title, x_label, y_label, Axes::Linear);
    // θᵢ and ζᵢ fall with E and 1/m, so the upper right is where no data lie.
    chart.legend = SeriesLabelPosition::UpperRight;
    let (mut x_max, mut y_core): (f64, Vec<f64>) = (0.0, Vec::new());
    let mut x_seen = 0.0f64;
    let mut points_x: Vec<(f64, f64)> = Vec::new();
    let mut dims = Vec::new();
    for (k, &c) in fig.cases.iter().enumerate() {
        let Ok(a) = &outcomes[c].analysis else {
            continue;
        };
        let (r, cv) = (&a.report, &a.curves);
        let color = PALETTE[k % PALETTE.len()];
        let label = &target.cases[c].label;
        dims.push(r.dim);
        let (x, y, err, rows, (asymptote, asymptote_err), slope) = if theta {
            (
                cv.energy.clone(),
                &cv.local.theta_i,
                &cv.theta_i_err,
                &cv.theta_rows,
                (r.theta, r.theta_err),
                -r.a,
            )
        } else {
            (
                cv.mass.iter().map(|m| 1.0 / m).collect(),
                &cv.local.zeta_i,
                &cv.zeta_i_err,
                &cv.zeta_rows,
                (r.zeta, r.zeta_err),
                -r.zeta_slope,
            )
        };
        let limit = if theta { 1.0 } else { 1.0 / r.m0 };
        x_max = x_max.max(limit);
        let kept = shown_rows(a);
        let shown = |fit: bool| {
            kept.iter()
                .copied()
                .filter(|&i| y[i].is_finite() && x[i] <= limit && rows.contains(&i) == fit)
                .collect::<Vec<usize>>()
        };
        let outside = shown(false);
        chart.series.push(Series {
            label: None,
            ..Series::markers("", outside.iter().map(|&i| (x[i], y[i])).collect(), color).hollow(4)
        });
        let inside = shown(true);
        chart.series.push(
            Series::markers(
                format!("{label}, fit range"),
                inside.iter().map(|&i| (x[i], y[i])).collect(),
                color,
            )
            .with_errors(inside.iter().map(|&i| err[i]).collect()),
        );
        let (x_lo, x_hi) = inside.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &i| {
            (lo.min(x[i]), hi.max(x[i]))
        });
        let line = |x0: f64, x1: f64| {
            (0..=40)
                .map(|j| {
                    let v = x0 + (x1 - x0) * j as f64 / 40.0;
                    (v, asymptote + slope * v)
                })
                .collect::<Vec<_>>()
        };
        chart
            .series
            .push(Series::line(None, line(x_lo, x_hi), color));
        chart
            .series
            .push(Series::line(None, line(0.0, x_lo), color).dashed());
        chart.series.push(
            Series::markers(
                format!(
                    "{label}: {} = {}",
                    if theta { "θ" } else { "ζ" },
                    pm(asymptote, asymptote_err)
                ),
                vec![(0.0, asymptote)],
                color,
            )
            .sized(7)
            .with_errors(vec![asymptote_err]),
        );
        y_core.extend(inside.iter().map(|&i| y[i]));
        y_core.extend([asymptote - asymptote_err, asymptote + asymptote_err]);
        x_seen = x_seen.max(x_hi);
        points_x.extend(outside.iter().chain(&inside).map(|&i| (x[i], y[i])));
    }
    if y_core.is_empty() {
        return None;
    }
    dims.dedup();
    let level = match dims[..] {
        [d] => Some(cpy(d)),
        _ => None,
    };
    y_core.extend(level);
    // The range follows the fit samples and asymptotes; late-time scatter outside it (finite
    // size) would squash the linear part the figure is about.
    let lo = y_core.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = y_core.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let pad = 0.5 * (hi - lo).max(0.02);
    let (y_lo, y_hi) = (lo - pad, hi + pad);
    // The x axis ends just past the last sample that falls inside the y range (early times,
    // where θᵢ or ζᵢ is still small, lie below it), never before the end of a fit range.
    let x_end = points_x
        .iter()
        .filter(|&&(_, y)| y >= y_lo && y <= y_hi)
        .fold(x_seen, |m, &(x, _)| m.max(x));
    let x_end = (x_end * 1.08).min(x_max * 1.02);
    if let Some(v) = level {
        chart.series.push(
            Series::line(
                Some(format!("CPY 2d/(d+2) = {v:.3}")),
                vec![(0.0, v), (x_end, v)],
                BLACK_LINE,
            )
            .dashed(),
        );
    }
    chart.x_range = Some((0.0, x_end));
    chart.y_range = Some((y_lo, y_hi));
    Some(chart)
}

/// θ, ζ and ζ = d/(1 + dz) against φ (kind `exponents`), or z against φ (kind `z`), with the
/// paper's values where it prints them.
pub(super) fn phi_figure(fig: &Figure, target: &Target, outcomes: &[Outcome]) -> Option<Chart> {
    let with = |get: &dyn Fn(&Analysis) -> (f64, f64)| {
        let (mut points, mut errs) = (Vec::new(), Vec::new());
        for &c in &fig.cases {
            if let Ok(a) = &outcomes[c].analysis {
                let (v, e) = get(a);
                points.push((target.cases[c].plan.sim.phi, v));
                errs.push(e);
            }
        }
        (points, errs)
    };
    let reference = |get: &dyn Fn(&preset::Reference) -> Option<f64>| {
        fig.cases
            .iter()
            .filter_map(|&c| {
                let case: &Case = &target.cases[c];
                get(&case.reference).map(|v| (case.plan.sim.phi, v))
            })
            .collect::<Vec<_>>()
    };
    let phi_max = fig
        .cases
        .iter()
        .map(|&c| target.cases[c].plan.sim.phi)
        .fold(0.0, f64::max);
    let dim = target.cases[fig.cases[0]].plan.sim.dim;
    let mut chart = Chart::new(&fig.title, "packing fraction φ", "exponent", Axes::Linear);
    let mut add = |label: &str, (points, errs): (Vec<(f64, f64)>, Vec<f64>), k: usize| {
        if !points.is_empty() {
            chart.series.push(
                Series::markers(label, points, PALETTE[k])
                    .sized(5)
                    .with_errors(errs),
            );
        }
    };
    let (level, level_label) = if fig.kind == FigureKind::Exponents {
        add(
            "θ (θᵢ → E = 0)",
            with(&|a| (a.report.theta, a.report.theta_err)),
            0,
        );
        add(
            "ζ (ζᵢ → 1/m = 0)",
            with(&|a| (a.report.zeta, a.report.zeta_err)),
            1,
        );
        add(
            "ζ = d/(1 + dz)",
            with(&|a| (a.report.zeta_from_z, a.report.zeta_from_z_err)),
            2,
        );
        (cpy(dim), format!("CPY 2d/(d+2) = {:.3}", cpy(dim)))
    } else {
        chart.y_label = "z  (v_rms ∝ m⁻ᶻ)".into();
        add("z", with(&|a| (a.report.z, a.report.z_err)), 0);
        (0.5, "z = 1/2 (CPY)".to_string())
    };
    if chart.series.is_empty() {
        return None;
    }
    type Points = Vec<(f64, f64)>;
    let papers: Vec<(&str, Points, usize)> = if fig.kind == FigureKind::Exponents {
        vec![
            ("paper θ", reference(&|r| r.theta), 0),
            ("paper ζ", reference(&|r| r.zeta), 1),
        ]
    } else {
        vec![("paper z", reference(&|r| r.z), 0)]
    };
    for (label, points, k) in papers {
        if !points.is_empty() {
            chart
                .series
                .push(Series::markers(label, points, PALETTE[k]).hollow(9));
        }
    }
    chart.series.push(
        Series {
            sets_range: true,
            ..Series::line(
                Some(level_label),
                vec![(0.0, level), (phi_max * 1.08, level)],
                BLACK_LINE,
            )
        }
        .dashed(),
    );
    chart.x_range = Some((0.0, phi_max * 1.08));
    // Room above the data for the legend (upper right), which would otherwise hide the
    // highest points at large φ.
    let (lo, hi) = chart
        .series
        .iter()
        .filter(|s| s.sets_range)
        .flat_map(|s| {
            let err = s.y_err.clone().unwrap_or_default();
            s.points.iter().enumerate().map(move |(k, p)| {
                let e = err.get(k).copied().filter(|e| e.is_finite()).unwrap_or(0.0);
                (p.1 - e, p.1 + e)
            })
        })
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (a, b)| {
            (lo.min(a), hi.max(b))
        });
    let span = (hi - lo).max(1e-3);
    let entries = chart.series.iter().filter(|s| s.label.is_some()).count() as f64;
    chart.y_range = Some((lo - 0.06 * span, hi + span * (0.1 + 0.07 * entries)));
    Some(chart)
}
