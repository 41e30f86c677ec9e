//! `clump paper TARGET --scale quick|paper`: reproduce a table or figure of the paper.
//!
//! A target (`assets/paper/*.toml`, see [`preset`]) lists the systems the paper used. Each
//! system becomes an ensemble of independent runs ([`crate::run::ensemble`]), all runs of all
//! systems share the cores, and each ensemble is analysed exactly as `clump analyze` does
//! (its files land in `OUT/runs/<system>/analysis/`). The results are written as
//! `OUT/TARGET.md`, our exponents with their errors next to the paper's numbers, with the
//! target's figures in `OUT/TARGET/`. Finished runs of the same plan are kept, so an
//! interrupted reproduction resumes and targets that share a system (Table I and Figs. 2–5)
//! share its runs.

pub mod chart;
mod figures;
pub mod gas;
pub mod preset;
mod report;
pub mod slurm;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use rayon::prelude::*;

use self::figures::draw_figure;
use self::preset::Scale;
use self::report::{markdown, results_table};
use super::analyze::{AnalyzeArgs, run_analyze};
use crate::analysis::report::Analysis;
use crate::analysis::{AnalysisOptions, Ensemble, analyze};
use crate::cli::progress::Progress;
use crate::cli::render::snapshot_painter;
use crate::run::{Existing, RunOptions, run_ensemble};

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

pub(super) fn cpy(dim: usize) -> f64 {
    2.0 * dim as f64 / (dim as f64 + 2.0)
}

/// "v ± e" with the error to two significant digits (at least three decimals).
pub(super) fn pm(v: f64, e: f64) -> String {
    let digits = decimals(e);
    if e.is_finite() && e > 0.0 {
        format!("{v:.digits$} ± {e:.digits$}")
    } else {
        format!("{v:.digits$}")
    }
}

pub(super) fn decimals(e: f64) -> usize {
    if e.is_finite() && e > 0.0 {
        (1 - e.log10().floor() as i32).clamp(3, 6) as usize
    } else {
        3
    }
}

pub(super) fn command_line(args: &PaperArgs) -> String {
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
