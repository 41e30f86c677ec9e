//! The granular gas's part of a reproduction: its plateau (ICS) exponents next to the paper's,
//! the landmarks of its cooling, and the local slopes against time with their plateaus.
use std::fmt::Write as _;

use plotters::prelude::SeriesLabelPosition;

use super::chart::{Chart, PALETTE, Series, Style};
use super::figures::shown_rows;
use super::preset::{FigureKind, Target};
use super::{Outcome, cpy, decimals, pm};
use crate::analysis::ics::{Cooling, Plateau};
use crate::analysis::plot::Axes;
use crate::sim::Model;

/// The paper's mass-growth exponent of the gas, "close to 0.6" in every dimension.
const PAPER_ZETA: f64 = 0.6;

fn plateau_cell(p: Option<&Plateau>, missing: Option<&str>) -> String {
    match p {
        Some(p) => format!(
            "{} [{:.digits$}]<br>t = {:.0}–{:.0}",
            pm(p.value, p.err),
            p.sys,
            p.range.t_min,
            p.range.t_max,
            digits = decimals(p.err)
        ),
        None => format!("none: {}", missing.unwrap_or("not determined")),
    }
}

fn time(v: Option<f64>) -> String {
    v.map_or("—".into(), |v| format!("{v:.3}"))
}

fn haff_times(c: &Cooling) -> (String, String) {
    let fitted = match (c.haff_t0, c.haff_t0_err) {
        (Some(t), Some(e)) => pm(t, e),
        (Some(t), None) => format!("{t:.3}"),
        _ => "—".into(),
    };
    (fitted, time(c.haff_t0_kinetic))
}

/// The plateau exponents and cooling landmarks of every granular-gas case (empty when the
/// target has none).
pub(super) fn ics_table(target: &Target, outcomes: &[Outcome]) -> String {
    let mut s = String::new();
    for (case, outcome) in target.cases.iter().zip(outcomes) {
        if case.plan.sim.model != Model::Ggm {
            continue;
        }
        if s.is_empty() {
            writeln!(
                s,
                "| case | θ_ICS | CPY 2d/(d+2) | ζ_ICS | paper ζ | Haff t₀ (fit) | t₀ (kinetic theory) | Haff's law ends | clustering from | finite size from |"
            )
            .unwrap();
            writeln!(s, "|---|---|---|---|---|---|---|---|---|---|").unwrap();
        }
        let cells = match &outcome.analysis {
            Ok(a) => {
                let ics = &a.report.ics;
                let cooling = ics.cooling.as_ref();
                let (fitted, kinetic) = cooling.map_or(("—".into(), "—".into()), haff_times);
                [
                    plateau_cell(ics.theta_plateau.as_ref(), ics.theta_ics_missing.as_deref()),
                    format!("{:.3}", cpy(case.plan.sim.dim)),
                    plateau_cell(ics.zeta_plateau.as_ref(), ics.zeta_ics_missing.as_deref()),
                    format!("≈ {}", case.reference.zeta.unwrap_or(PAPER_ZETA)),
                    fitted,
                    kinetic,
                    time(cooling.and_then(|c| c.haff_end_t)),
                    time(cooling.and_then(|c| c.clustering_onset_t)),
                    time(cooling.and_then(|c| c.finite_size_t)),
                ]
                .join(" | ")
            }
            Err(e) => format!("no analysis: {e} |||||||||"),
        };
        writeln!(s, "| {} | {cells} |", case.label).unwrap();
    }
    s
}

/// What [`ics_table`] means, for the report.
pub(super) const ICS_EXPLANATION: &str = "θ_ICS and ζ_ICS are the plateaus of the local slopes \
−d ln E/d ln t and d ln m/d ln t: the slope of ln E (ln m) against ln t over the longest range \
of times on which every local slope stays within 3% (or three of its own standard errors) of \
their mean, searched after the end of Haff's law (the peak of the local slope) for θ and from \
the onset of clustering (the mean mass above twice its initial value for good) for ζ, at \
least half a decade long (docs/analysis.md). ± is the jackknife error over the runs, [..] the \
largest shift when one window of samples is dropped from either end; the range is below. \
Haff's t₀ is fitted to E = (1 + t/t₀)⁻² for E ≥ 1/4 and compared with 2d/((1 − e²) ω₀), \
Enskog's collision frequency ω₀ at the initial temperature; Haff's law ends at the peak of the \
local slope of E; finite size begins where the slope of E leaves its plateau for a faster \
decay (— where the runs end first).";

/// The local slopes θ_i or ζ_i against t of every case shown (kinds `theta_t`, `zeta_t`), the
/// plateau's samples filled and the others hollow, the plateau value over its range and the
/// paper's exponent (the CPY value for θ, 0.6 for ζ) as a dashed line.
pub(super) fn slope_figure(
    fig: &super::preset::Figure,
    target: &Target,
    outcomes: &[Outcome],
) -> Option<Chart> {
    let theta = fig.kind == FigureKind::ThetaT;
    let y_label = if theta {
        "θᵢ = −d ln E / d ln t"
    } else {
        "ζᵢ = d ln m / d ln t"
    };
    let mut chart = Chart::new(&fig.title, "t  (units of σ√(m₀/kT₀))", y_label, Axes::LogX);
    chart.legend = SeriesLabelPosition::UpperLeft;
    let (mut t_lo, mut t_hi) = (f64::INFINITY, 0.0f64);
    let mut core: Vec<f64> = Vec::new();
    let mut papers = Vec::new();
    for (k, &c) in fig.cases.iter().enumerate() {
        let Ok(a) = &outcomes[c].analysis else {
            continue;
        };
        let case = &target.cases[c];
        let color = PALETTE[k % PALETTE.len()];
        let cv = &a.curves;
        let (y, err, plateau) = if theta {
            (
                &cv.local.theta_i,
                &cv.theta_i_err,
                a.report.ics.theta_plateau.as_ref(),
            )
        } else {
            (
                &cv.local.zeta_i,
                &cv.zeta_i_err,
                a.report.ics.zeta_plateau.as_ref(),
            )
        };
        let rows: Vec<usize> = shown_rows(a)
            .into_iter()
            .filter(|&i| y[i].is_finite())
            .collect();
        let within = |i: usize| plateau.is_some_and(|p| i >= p.rows.0 && i <= p.rows.1);
        let points = |inside: bool| -> Vec<usize> {
            rows.iter()
                .copied()
                .filter(|&i| within(i) == inside)
                .collect()
        };
        let outside = points(false);
        chart.series.push(Series {
            label: None,
            ..Series::markers(
                "",
                outside.iter().map(|&i| (cv.t[i], y[i])).collect(),
                color,
            )
            .hollow(3)
        });
        let inside = points(true);
        if let Some(p) = plateau {
            chart.series.push(
                Series::markers(
                    format!("{}: plateau {}", case.label, pm(p.value, p.err)),
                    inside.iter().map(|&i| (cv.t[i], y[i])).collect(),
                    color,
                )
                .with_errors(inside.iter().map(|&i| err[i]).collect()),
            );
            let mut line = Series::line(
                None,
                vec![(p.range.t_min, p.value), (p.range.t_max, p.value)],
                color,
            );
            line.style = Style::Line {
                width: 3,
                dashed: false,
            };
            chart.series.push(line);
            core.extend(inside.iter().map(|&i| y[i]));
        }
        let paper = if theta {
            cpy(case.plan.sim.dim)
        } else {
            case.reference.zeta.unwrap_or(PAPER_ZETA)
        };
        core.push(paper);
        for &i in &rows {
            t_lo = t_lo.min(cv.t[i]);
            t_hi = t_hi.max(cv.t[i]);
        }
        let label = if theta {
            format!("CPY 2d/(d+2) = {paper:.3} ({})", case.label)
        } else {
            format!("paper ζ ≈ {paper} ({})", case.label)
        };
        papers.push((label, paper, color));
    }
    if core.is_empty() || !t_lo.is_finite() {
        return None;
    }
    let lo = core.iter().copied().fold(f64::INFINITY, f64::min).min(0.0);
    let hi = core.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    // The plateaus and the paper's lines set the range; Haff's rise to 2 shows in full for θ.
    let hi = if theta { hi.max(2.0) } else { hi };
    let pad = 0.08 * (hi - lo).max(0.1);
    let (x0, x1) = (t_lo / 1.3, t_hi * 1.3);
    for (label, paper, color) in papers {
        chart
            .series
            .push(Series::line(Some(label), vec![(x0, paper), (x1, paper)], color).dashed());
    }
    chart.x_range = Some((x0, x1));
    chart.y_range = Some((lo - pad, hi + pad * (2.0 + fig.cases.len() as f64)));
    Some(chart)
}
