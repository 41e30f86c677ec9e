//! `clump run`: one simulation, sampled at log-spaced times.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use super::{ClusterArgs, ModelArgs, usage};
use crate::io::{TimeseriesWriter, write_json_atomically};
use crate::observe::{self, ClusterDefinition, log_schedule};
use crate::sim::{AnySimulation, Counters, SimConfig, SimError};

#[derive(Args, Clone, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub clusters: ClusterArgs,
    /// Simulated time to run to
    #[arg(long)]
    pub t_end: Option<f64>,
    /// Output directory (created if missing; must be empty unless --force)
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Sample times per decade
    #[arg(long, default_value_t = 30)]
    pub samples_per_decade: u32,
    /// First log-spaced sample time (t = 0 is always sampled)
    #[arg(long, default_value_t = 0.01)]
    pub t_first: f64,
    /// Write into an output directory that already holds files
    #[arg(long)]
    pub force: bool,
    /// Never show a progress bar
    #[arg(long)]
    pub quiet: bool,
    /// Run K independent seeds (seed, seed+1, ...) in parallel into DIR/run-NNN/ and average
    /// them into DIR/ensemble.csv
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    pub runs: Option<u64>,
    /// With --runs: the first run index J, so that the runs are run-J.. with seeds seed+J..
    /// (slices of one ensemble for job arrays; `clump analyze DIR` merges them)
    #[arg(long, value_name = "J", default_value_t = 0, requires = "runs")]
    pub run_offset: u64,
}

/// Everything that defines a run, as recorded in `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct RunPlan {
    #[serde(flatten)]
    pub sim: SimConfig,
    pub t_end: f64,
    pub t_first: f64,
    pub samples_per_decade: u32,
    pub clusters: ClusterDefinition,
}

#[derive(Debug, Serialize)]
pub struct Summary {
    pub program: &'static str,
    pub version: &'static str,
    pub config: RunPlan,
    pub seed: u64,
    pub collisions: u64,
    pub events: u64,
    pub counters: Counters,
    pub wall_seconds: f64,
    pub collisions_per_second: f64,
    pub final_time: f64,
    pub final_particles: usize,
    pub bytes_per_particle: f64,
    /// Why the run ended before t_end, if it did.
    pub stopped_early: Option<String>,
    /// The run's index in its ensemble (`--runs`); absent for a single run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub run_index: Option<u64>,
}

impl RunArgs {
    pub fn plan(&self) -> anyhow::Result<RunPlan> {
        let sim = self.model.to_config()?;
        let t_end = self
            .t_end
            .ok_or_else(|| usage("--t-end is required: the time to run to"))?;
        if !(t_end > 0.0 && t_end.is_finite()) {
            return Err(usage(format!("--t-end {t_end} must be a finite time > 0")));
        }
        if !(self.t_first > 0.0 && self.t_first.is_finite()) {
            return Err(usage(format!(
                "--t-first {} must be a finite time > 0",
                self.t_first
            )));
        }
        if !(1..=1000).contains(&self.samples_per_decade) {
            return Err(usage(format!(
                "--samples-per-decade {} must lie between 1 and 1000",
                self.samples_per_decade
            )));
        }
        let clusters = self.clusters.definition(sim.dim)?;
        Ok(RunPlan {
            sim,
            t_end,
            t_first: self.t_first,
            samples_per_decade: self.samples_per_decade,
            clusters,
        })
    }
}

/// Makes `dir` ready for output: created if missing, refused if it holds files (unless `force`).
pub fn prepare_out_dir(dir: &Path, force: bool) -> anyhow::Result<()> {
    if dir.exists() {
        if !dir.is_dir() {
            return Err(usage(format!(
                "--out {} is a file, not a directory",
                dir.display()
            )));
        }
        let occupied = std::fs::read_dir(dir)
            .map_err(|e| usage(format!("--out {} cannot be read: {e}", dir.display())))?
            .next()
            .is_some();
        if occupied && !force {
            return Err(usage(format!(
                "--out {} already holds files; choose an empty directory or pass --force",
                dir.display()
            )));
        }
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| usage(format!("--out {} cannot be created: {e}", dir.display())))?;
    Ok(())
}

pub fn execute(args: &RunArgs) -> anyhow::Result<()> {
    let plan = args.plan()?;
    let out = args
        .out
        .clone()
        .ok_or_else(|| usage("--out is required: the output directory"))?;
    if let Some(runs) = args.runs {
        return super::ensemble::execute(args, &plan, &out, runs);
    }
    prepare_out_dir(&out, args.force)?;
    let show_progress = !args.quiet && std::io::stderr().is_terminal();
    run_plan(&plan, &out, show_progress).map(|_| ())
}

/// Runs `plan` into `out` (which must exist).
pub fn run_plan(plan: &RunPlan, out: &Path, show_progress: bool) -> anyhow::Result<Summary> {
    run_plan_as(plan, out, show_progress, None)
}

/// [`run_plan`] for run `run_index` of an ensemble, which `summary.json` records.
pub fn run_plan_as(
    plan: &RunPlan,
    out: &Path,
    show_progress: bool,
    run_index: Option<u64>,
) -> anyhow::Result<Summary> {
    let csv_path = out.join("timeseries.csv");
    let mut writer = TimeseriesWriter::create(&csv_path).map_err(|e| {
        usage(format!(
            "--out {}: cannot write {}: {e}",
            out.display(),
            csv_path.display()
        ))
    })?;
    let started = Instant::now();
    let mut sim = AnySimulation::new(&plan.sim)?;
    let schedule = log_schedule(plan.t_first, plan.t_end, plan.samples_per_decade);
    let progress = if show_progress {
        let bar = ProgressBar::new(schedule.len() as u64);
        bar.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} samples {msg}")
                .expect("the progress template is valid")
                .progress_chars("=> "),
        );
        bar
    } else {
        ProgressBar::hidden()
    };
    let initial_energy = sim.measure().kinetic_energy;
    let mut stopped_early = None;
    for &t in &schedule {
        match sim.advance_to(t) {
            Ok(()) => {}
            Err(e @ SimError::FiniteSize { .. }) => {
                stopped_early = Some(e.to_string());
                break;
            }
            Err(e) => {
                write_summary(plan, out, &sim, started, Some(e.to_string()), run_index)?;
                return Err(e.into());
            }
        }
        let row = observe::measure(&sim, plan.sim.model, &plan.clusters, initial_energy);
        writer.write(&row)?;
        progress.set_message(format!("t = {t:.3e}, {} collisions", row.collisions));
        progress.inc(1);
    }
    progress.finish_and_clear();
    // Members of an ensemble say so in the ensemble's progress line instead.
    if let (Some(reason), None) = (&stopped_early, run_index) {
        eprintln!("note: stopped at t = {:.6e}: {reason}", sim.time());
    }
    write_summary(plan, out, &sim, started, stopped_early, run_index)
}

fn write_summary(
    plan: &RunPlan,
    out: &Path,
    sim: &AnySimulation,
    started: Instant,
    stopped_early: Option<String>,
    run_index: Option<u64>,
) -> anyhow::Result<Summary> {
    let wall_seconds = started.elapsed().as_secs_f64();
    let counters = sim.counters();
    let summary = Summary {
        program: "clump",
        version: env!("CARGO_PKG_VERSION"),
        config: plan.clone(),
        seed: plan.sim.seed,
        collisions: counters.collisions,
        events: counters.events,
        counters,
        wall_seconds,
        collisions_per_second: counters.collisions as f64 / wall_seconds.max(1e-9),
        final_time: sim.time(),
        final_particles: sim.measure().n_particles,
        bytes_per_particle: sim.bytes() as f64 / plan.sim.n as f64,
        stopped_early,
        run_index,
    };
    write_json_atomically(&out.join("summary.json"), &summary)?;
    Ok(summary)
}
