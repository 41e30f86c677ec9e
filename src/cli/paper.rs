//! `clump paper TARGET --scale quick|paper`: reproduce a table or figure of the paper.
//!
//! A target (`assets/paper/*.toml`, see [`preset`]) lists the systems the paper used. Each
//! system becomes an ensemble of independent runs ([`super::ensemble`]), all runs of all
//! systems share the cores, and each ensemble is analysed exactly as `clump analyze` does
//! (its files land in `OUT/runs/<system>/analysis/`). The results are written as
//! `OUT/TARGET.md`, our exponents with their errors next to the paper's numbers, with the
//! target's figures in `OUT/TARGET/`. Finished runs of the same plan are kept, so an
//! interrupted reproduction resumes and targets that share a system (Table I and Figs. 2–5)
//! share its runs.
pub mod chart;
pub mod gas;
pub mod preset;
pub mod slurm;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use plotters::prelude::SeriesLabelPosition;
use rayon::prelude::*;

use self::chart::{BLACK_LINE, Chart, PALETTE, Series};
use self::preset::{Case, Figure, FigureKind, Guide, Scale, Target};
use crate::analysis::options::DEFAULT_MIN_PARTICLES;
use crate::analysis::plot::{Axes, power_law};
use crate::analysis::report::Analysis;
use crate::analysis::{AnalysisOptions, AnalyzeArgs, Ensemble, analyze, run_analyze};
use crate::cli::render::snapshot_painter;
use crate::run::{Existing, Progress, RunOptions, run_ensemble};
use crate::sim::Model;

#[derive(Args, Clone, Debug)]
pub struct PaperArgs {
    /// table1, table2, fig2, fig3, fig4, fig5, fig7, fig8, fig9, fig11, fig12, or the path of a
    /// target file (.toml) of the same form
    #[arg(value_name = "TARGET")]
    pub target: String,
    /// quick: smaller systems and fewer runs; paper: the paper's N, L and number of runs
    #[arg(long, value_enum, default_value_t = Scale::Quick)]
    pub scale: Scale,
    /// Output directory [default: out/paper-SCALE]
    #[arg(long, value_name = "OUT")]
    pub out: Option<PathBuf>,
    /// Number of runs per system, overriding the target's
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    pub runs: Option<u64>,
    /// Seed of run 0 of every system; run j uses seed + j
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// No progress output
    #[arg(long)]
    pub quiet: bool,
    /// Check the target and list its systems without running anything
    #[arg(long)]
    pub dry_run: bool,
    /// Run nothing; write a SLURM job array of the runs (DIR/runs.sbatch), the report job
    /// (DIR/report.sbatch) and DIR/submit.sh, which submits both
    #[arg(long, value_name = "DIR")]
    pub slurm: Option<PathBuf>,
    /// Run only run I (from 0, counting the runs of the first system, then of the next, and
    /// so on) into its usual directory, with no report: the flag each task of --slurm's job
    /// array runs with
    #[arg(long, value_name = "I")]
    pub task: Option<u64>,
}

/// What one system's ensemble gave.
struct Outcome {
    ensemble: Ensemble,
    /// The analysis, or why it failed (too short a scaling range, say).
    analysis: Result<Analysis, String>,
    dir: PathBuf,
}

pub fn execute(args: &PaperArgs) -> anyhow::Result<()> {
    slurm::check_flags(args)?;
    let target = preset::load(&args.target, args.scale, args.runs, args.seed)?;
    if let Some(dir) = &args.slurm {
        return slurm::write(args, &target, dir);
    }
    if let Some(task) = args.task {
        return slurm::run_task(args, &target, task);
    }
    if args.dry_run {
        println!("{}: {} ({} scale)", target.source, target.title, args.scale);
        for case in &target.cases {
            let s = &case.plan.sim;
            println!(
                "  {}: {:?} d = {} φ = {:.4} N = {} L = {:.1} e = {} runs = {} t_end = {:e}",
                case.label, s.model, s.dim, s.phi, s.n, s.box_len, s.e, case.runs, case.plan.t_end
            );
        }
        return Ok(());
    }
    let out = slurm::out_dir(args);
    let target_dir = out.join(&target.name);
    let runs_dir = out.join("runs");
    crate::run::prepare_out_dir(&target_dir, true)?;
    let started = Instant::now();

    let total: u64 = target.cases.iter().map(|c| c.runs).sum();
    let progress = Progress::new(total, args.quiet);
    // All runs of all systems go on one pool: nested parallel iterators keep every core busy
    // even where a system has fewer runs than there are cores.
    let ensembles: Vec<anyhow::Result<Ensemble>> = target
        .cases
        .par_iter()
        .map(|case| {
            run_ensemble(
                &case.plan,
                &runs_dir.join(&case.slug),
                0..case.runs,
                Existing::Reuse,
                // Nothing resumes a member's checkpoint here: an interrupted run is run
                // again, which gives the same result.
                RunOptions {
                    painter: Some(snapshot_painter),
                    ..RunOptions::default()
                },
                &progress,
            )
        })
        .collect();
    progress.finish();

    let mut outcomes = Vec::new();
    for (case, ensemble) in target.cases.iter().zip(ensembles) {
        let ensemble = ensemble.with_context(|| format!("{}: {}", target.name, case.label))?;
        let dir = runs_dir.join(&case.slug);
        if !args.quiet {
            println!("== {} ({})", case.label, dir.display());
        }
        let analysis = analyse(&ensemble, &dir);
        if let Err(message) = &analysis {
            eprintln!("note: {}: no exponents: {message}", case.label);
        }
        outcomes.push(Outcome {
            ensemble,
            analysis,
            dir,
        });
    }

    let mut notes = Vec::new();
    for fig in &target.figures {
        if let Some(note) = draw_figure(fig, &target, &outcomes, &target_dir)? {
            notes.push(note);
        }
    }
    let report = markdown(
        &target,
        &outcomes,
        args,
        started.elapsed().as_secs_f64(),
        &notes,
    );
    let md_path = out.join(format!("{}.md", target.name));
    std::fs::write(&md_path, &report)
        .with_context(|| format!("cannot write {}", md_path.display()))?;
    println!("{}", results_table(&target, &outcomes));
    println!(
        "wrote {} ({:.0} s)",
        md_path.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The ensemble's exponents, with `clump analyze`'s files (tables, exponents.json, figures)
/// written into `dir/analysis`.
fn analyse(ensemble: &Ensemble, dir: &Path) -> Result<Analysis, String> {
    let options = AnalysisOptions::default();
    let args = AnalyzeArgs {
        out: Some(dir.join("analysis")),
        ..AnalyzeArgs::for_dirs(ensemble.run_dirs.clone())
    };
    let report = run_analyze(&args).map_err(|e| e.to_string())?;
    // The curves behind the report, for the figures that combine several systems; the report
    // itself (with the granular gas's cluster sensitivity) is the one written to disk.
    let mut analysis = analyze(ensemble, &options).map_err(|e| e.to_string())?;
    analysis.report = report;
    Ok(analysis)
}

/// Samples (t, y) of an ensemble-mean column with t > 0 and y > 0, for log-log plots, while
/// at least as many particles remain as the analysis needs: later samples are finite-size
/// effects (a handful of clusters), which the paper leaves out too.
fn mean_curve(ensemble: &Ensemble, column: &str) -> Vec<(f64, f64)> {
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

fn cpy(dim: usize) -> f64 {
    2.0 * dim as f64 / (dim as f64 + 2.0)
}

/// Draws one figure of the target; returns a note when it could not be drawn.
fn draw_figure(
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
fn time_figure(fig: &Figure, target: &Target, outcomes: &[Outcome]) -> Option<Chart> {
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
fn shown_rows(a: &Analysis) -> Vec<usize> {
    (0..a.curves.t.len())
        .filter(|&i| a.curves.n_particles[i] >= DEFAULT_MIN_PARTICLES)
        .collect()
}

/// One case's E(t) with E = (θ/A)/(1 + a₀tᶿ) (`energy_fit`), m(t) with m = m₀ + B₀tᶻ
/// (`mass_fit`) or v_rms against m with its power law (`vrms_mass`), under the figure's
/// title: filled markers over the fit range, hollow ones outside it.
fn single_case_figure(fig: &Figure, a: &Analysis, label: &str) -> Chart {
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
fn guide_line(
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
fn instantaneous_figure(fig: &Figure, target: &Target, outcomes: &[Outcome]) -> Option<Chart> {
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
fn phi_figure(fig: &Figure, target: &Target, outcomes: &[Outcome]) -> Option<Chart> {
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

/// "v ± e" with the error to two significant digits (at least three decimals).
fn pm(v: f64, e: f64) -> String {
    let digits = decimals(e);
    if e.is_finite() && e > 0.0 {
        format!("{v:.digits$} ± {e:.digits$}")
    } else {
        format!("{v:.digits$}")
    }
}

fn decimals(e: f64) -> usize {
    if e.is_finite() && e > 0.0 {
        (1 - e.log10().floor() as i32).clamp(3, 6) as usize
    } else {
        3
    }
}

/// The hyperscaling combination as the paper prints it in d dimensions, from 2ζ + dθ: θ + ζ
/// in 2D, 3θ + 2ζ in 3D, θ + 2ζ in 1D; target 2, 6, 2.
fn hyperscaling(dim: usize, sum: f64, err: f64) -> (&'static str, f64, f64, f64) {
    match dim {
        2 => ("θ + ζ", sum / 2.0, err / 2.0, 2.0),
        3 => ("3θ + 2ζ", sum, err, 6.0),
        _ => ("θ + 2ζ", sum, err, 2.0),
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or("—".into(), |v| format!("{v}"))
}

/// The exponents of every case next to the paper's.
fn results_table(target: &Target, outcomes: &[Outcome]) -> String {
    let dims: Vec<usize> = target.cases.iter().map(|c| c.plan.sim.dim).collect();
    let one_dim = dims.windows(2).all(|w| w[0] == w[1]);
    let sum_name = if one_dim {
        hyperscaling(dims[0], 0.0, 0.0).0
    } else {
        "hyperscaling (θ + 2ζ, θ + ζ, 3θ + 2ζ)"
    };
    let mut s = String::new();
    writeln!(
        s,
        "| case | θ | ζ | {sum_name} | z | d/(1 + dz) | CPY 2d/(d+2) | paper θ | paper ζ | paper {sum_name} |"
    )
    .unwrap();
    writeln!(s, "|---|---|---|---|---|---|---|---|---|---|").unwrap();
    for (case, outcome) in target.cases.iter().zip(outcomes) {
        let r = &case.reference;
        let ours = match &outcome.analysis {
            Ok(a) => {
                let r = &a.report;
                let with_sys = |v: f64, e: f64, sys: f64| {
                    if sys.is_finite() {
                        format!("{} [{sys:.digits$}]", pm(v, e), digits = decimals(e))
                    } else {
                        pm(v, e)
                    }
                };
                let (_, sum, sum_err, _) =
                    hyperscaling(r.dim, r.hyperscaling_sum, r.hyperscaling_sum_err);
                let (_, _, sum_sys, _) =
                    hyperscaling(r.dim, r.hyperscaling_sum, r.hyperscaling_sum_sys);
                [
                    with_sys(r.theta, r.theta_err, r.theta_sys),
                    with_sys(r.zeta, r.zeta_err, r.zeta_sys),
                    with_sys(sum, sum_err, sum_sys),
                    pm(r.z, r.z_err),
                    pm(r.zeta_from_z, r.zeta_from_z_err),
                ]
                .join(" | ")
            }
            Err(_) => ["no fit"; 5].join(" | "),
        };
        writeln!(
            s,
            "| {} | {ours} | {:.3} | {} | {} | {} |",
            case.label,
            cpy(case.plan.sim.dim),
            opt(r.theta),
            opt(r.zeta),
            opt(r.sum)
        )
        .unwrap();
    }
    s
}

/// ζ (or, with `ics`, ζ_ICS) of each granular-gas case under the other cluster definitions,
/// from `clusters.csv` (empty when no case has them).
fn sensitivity_table(target: &Target, outcomes: &[Outcome], ics: bool) -> String {
    let rows: Vec<(&str, &crate::analysis::report::Sensitivity)> = target
        .cases
        .iter()
        .zip(outcomes)
        .filter_map(|(case, outcome)| {
            let sens = outcome
                .analysis
                .as_ref()
                .ok()?
                .report
                .sensitivity
                .as_ref()?;
            Some((case.label.as_str(), sens))
        })
        .collect();
    let Some((_, first)) = rows.first() else {
        return String::new();
    };
    let heading = |v: &crate::analysis::report::Variant| match (v.phi_c_factor, v.cell_factor) {
        (1.0, 1.0) => "own definition".to_string(),
        (p, 1.0) => format!("φ_c × {p}"),
        (1.0, c) => format!("cell × {c}"),
        (p, c) => format!("φ_c × {p}, cell × {c}"),
    };
    let mut s = String::new();
    let headings: Vec<String> = first.variants.iter().map(heading).collect();
    writeln!(s, "| case | {} |", headings.join(" | ")).unwrap();
    writeln!(s, "|---|{}", "---|".repeat(headings.len())).unwrap();
    for (label, sens) in rows {
        let cells: Vec<String> = sens
            .variants
            .iter()
            .map(|v| {
                let (value, err, shift, shift_err) = if ics {
                    (
                        v.zeta_ics,
                        v.zeta_ics_err,
                        v.zeta_ics_shift,
                        v.zeta_ics_shift_err,
                    )
                } else {
                    (v.zeta, v.zeta_err, v.shift, v.shift_err)
                };
                match (value, &v.error) {
                    (Some(z), _) => {
                        let zeta = pm(z, err.unwrap_or(f64::NAN));
                        match (v.phi_c_factor == 1.0 && v.cell_factor == 1.0, shift) {
                            (true, _) | (_, None) => zeta,
                            (false, Some(d)) => {
                                format!("{zeta}<br>shift {}", pm(d, shift_err.unwrap_or(f64::NAN)))
                            }
                        }
                    }
                    (None, Some(e)) => format!("no fit: {e}"),
                    (None, None) => "—".into(),
                }
            })
            .collect();
        writeln!(s, "| {label} | {} |", cells.join(" | ")).unwrap();
    }
    s
}

/// The systems actually simulated and the automatic fit ranges.
fn systems_table(target: &Target, outcomes: &[Outcome]) -> String {
    let mut s = String::new();
    writeln!(
        s,
        "| case | model | d | φ | N | L | e | runs | t_end | θ fit: E (t) | ζ fit: 1/m (t) | directory |"
    )
    .unwrap();
    writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|").unwrap();
    for (case, outcome) in target.cases.iter().zip(outcomes) {
        let p = &case.plan.sim;
        let (model, e) = match p.model {
            Model::Bam => ("BAM", "—".to_string()),
            Model::Ggm => ("GGM", format!("{}", p.e)),
        };
        let ranges = match &outcome.analysis {
            Ok(a) => {
                let f = |r: &crate::analysis::report::FitRange| {
                    format!(
                        "{:.3e}–{:.3e} ({:.3e}–{:.3e})",
                        r.min, r.max, r.t_min, r.t_max
                    )
                };
                format!("{} | {}", f(&a.report.theta_range), f(&a.report.zeta_range))
            }
            Err(_) => "— | —".into(),
        };
        writeln!(
            s,
            "| {} | {model} | {} | {:.4} | {} | {:.1} | {e} | {} | {:.0e} | {ranges} | `{}` |",
            case.label,
            p.dim,
            p.phi,
            p.n,
            p.box_len,
            outcome.ensemble.num_runs(),
            case.plan.t_end,
            outcome.dir.display()
        )
        .unwrap();
    }
    s
}

fn command_line(args: &PaperArgs) -> String {
    let mut cmd = format!("clump paper {} --scale {}", args.target, args.scale);
    if let Some(out) = &args.out {
        write!(cmd, " --out {}", out.display()).unwrap();
    }
    if let Some(runs) = args.runs {
        write!(cmd, " --runs {runs}").unwrap();
    }
    if args.seed != 1 {
        write!(cmd, " --seed {}", args.seed).unwrap();
    }
    cmd
}

fn markdown(
    target: &Target,
    outcomes: &[Outcome],
    args: &PaperArgs,
    wall_seconds: f64,
    figure_notes: &[String],
) -> String {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut s = String::new();
    writeln!(s, "# {}\n", target.title).unwrap();
    writeln!(s, "{}\n", target.description).unwrap();
    writeln!(
        s,
        "Made by `{}` (clump {}, target {}) in {:.0} s of wall time on {cores} core(s); {} scale.\n",
        command_line(args),
        env!("CARGO_PKG_VERSION"),
        target.source,
        wall_seconds,
        args.scale
    )
    .unwrap();
    writeln!(s, "## Exponents\n").unwrap();
    s.push_str(&results_table(target, outcomes));
    writeln!(
        s,
        "\nθ and ζ are the intercepts of linear fits θᵢ = θ − A·E and ζᵢ = ζ − C/m to the \
         instantaneous exponents of the ensemble mean (Huse's method, as in the paper), over \
         automatically chosen linear ranges (the finite-size end where fewer than 100 clusters \
         remain; the early transient cut where it bends the line significantly; for ζ the start \
         with the smallest estimated error, statistical plus the bias measured against the last \
         decade in 1/m). ± is the statistical error (jackknife over the runs); [..] is the \
         fit-range systematic measured from the data (the largest shift of the intercept when \
         one window of samples is dropped at either end, for ζ at least its shift to the whole \
         straight range and to the last decade). Both are errors of the number: their quadrature \
         sum is its total uncertainty. z is the slope of ln v_rms against ln m over the ζ \
         range.\n"
    )
    .unwrap();
    let ics = gas::ics_table(target, outcomes);
    if !ics.is_empty() {
        writeln!(s, "## Granular gas: the inhomogeneous cooling state\n").unwrap();
        s.push_str(&ics);
        writeln!(s, "\n{}\n", gas::ICS_EXPLANATION).unwrap();
    }
    let sensitivity = sensitivity_table(target, outcomes, false);
    let sensitivity_ics = sensitivity_table(target, outcomes, true);
    if !ics.is_empty() && !sensitivity_ics.is_empty() {
        writeln!(s, "## Granular gas: ζ_ICS against the cluster definition\n").unwrap();
        s.push_str(&sensitivity_ics);
        writeln!(
            s,
            "\nζ_ICS of each cluster definition over the samples of the run's own plateau, with \
             its shift from the run's own ζ_ICS and the jackknife error of the shift (see the next \
             table for the definitions).\n"
        )
        .unwrap();
    }
    if !sensitivity.is_empty() {
        writeln!(s, "## Granular gas: ζ against the cluster definition\n").unwrap();
        s.push_str(&sensitivity);
        writeln!(
            s,
            "\nThe GGM mass is the mean mass of the clusters, regions denser than φ_c on a grid \
             (docs/models.md, \"Clusters of the granular gas\"). Each column refits ζ with the mass of another \
             definition over the same samples as the run's own (so that a shift measures the \
             definition, not a different range): φ_c × 0.8 and × 1.2, the grid cell × 0.5 and \
             × 2. Entries are ζ, and below it the shift from the run's own definition with its \
             jackknife error over the runs (the variants are measured on the same \
             configurations, so the shift is better determined than ζ itself).\n"
        )
        .unwrap();
    }
    writeln!(s, "## Systems and fit ranges\n").unwrap();
    s.push_str(&systems_table(target, outcomes));
    if !target.figures.is_empty() {
        writeln!(s, "\n## Figures\n").unwrap();
        for fig in &target.figures {
            if target.figures.len() > 1 {
                writeln!(s, "### {}\n", fig.title).unwrap();
            }
            writeln!(s, "![{}]({}/{})\n", fig.title, target.name, fig.file).unwrap();
        }
    }
    let mut notes: Vec<String> = target.notes.clone();
    notes.extend(figure_notes.iter().cloned());
    // The same remark about several cases is listed once, with their labels.
    let mut remarks: Vec<(String, Vec<&str>)> = Vec::new();
    for (case, outcome) in target.cases.iter().zip(outcomes) {
        // The analysis report repeats the ensemble's notes.
        let case_notes = match &outcome.analysis {
            Ok(a) => a.report.notes.clone(),
            Err(e) => outcome
                .ensemble
                .notes
                .iter()
                .cloned()
                .chain([format!("no exponents: {e}")])
                .collect(),
        };
        for note in case_notes {
            match remarks.iter_mut().find(|(n, _)| *n == note) {
                Some((_, labels)) => labels.push(&case.label),
                None => remarks.push((note, vec![&case.label])),
            }
        }
    }
    notes.extend(
        remarks
            .into_iter()
            .map(|(note, labels)| format!("{}: {note}", labels.join(", "))),
    );
    if !notes.is_empty() {
        writeln!(s, "\n## Notes\n").unwrap();
        for n in notes {
            writeln!(s, "- {n}").unwrap();
        }
    }
    s
}
