//! `clump run`: one simulation sampled at log-spaced times, or an ensemble of them (`--runs`).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::Args;

use super::progress::{Progress, RunBar};
use super::render::{parse_time, snapshot_painter};
use super::{ClusterArgs, ModelArgs, usage};
use crate::observe::sensitivity::search_bytes_per_particle;
use crate::run::preset::Preset;
use crate::run::system::{check_memory_with, size_flags};
use crate::run::{
    Existing, RunOptions, RunPlan, Summary, Watch, prepare_out_dir, request_stop, resume,
    run_ensemble, run_plan_with,
};
use crate::sim::{Model, SystemSize};

#[derive(Args, Clone, Debug)]
pub struct RunArgs {
    /// A built-in preset (see `clump explore --help`) or a preset file, instead of the model
    /// flags; its t-end applies unless --t-end is given
    #[arg(long, value_name = "NAME|FILE")]
    pub preset: Option<String>,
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
    /// Write a checkpoint (DIR/checkpoint.bin) at least this often, in seconds of wall time;
    /// 0 checkpoints as often as possible
    #[arg(long, default_value_t = 600.0)]
    pub checkpoint_every: f64,
    /// Continue the run in DIR from its checkpoint (all other settings come from it)
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
    /// Also write DIR/snapshots/t<time>.xyz (extended XYZ) and, in 2D and 3D, t<time>.png at
    /// these times, comma-separated; the time series is unchanged
    #[arg(long, value_delimiter = ',', value_parser = parse_time, value_name = "T,...")]
    pub snapshots: Vec<f64>,
    /// Run K independent seeds (seed, seed+1, ...) in parallel into DIR/run-NNN/ and average
    /// them into DIR/ensemble.csv
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..), conflicts_with = "resume")]
    pub runs: Option<u64>,
    /// With --runs: the first run index J, so that the runs are run-J.. with seeds seed+J..
    /// (slices of one ensemble for job arrays; `clump analyze DIR` merges them)
    #[arg(long, value_name = "J", default_value_t = 0, requires = "runs")]
    pub run_offset: u64,
}

fn install_stop_handler() {
    // Fails only if a handler is already installed, which is as good.
    let _ = ctrlc::set_handler(request_stop);
}

impl RunArgs {
    fn checkpoint_interval(&self) -> anyhow::Result<Duration> {
        Duration::try_from_secs_f64(self.checkpoint_every).map_err(|_| {
            usage(format!(
                "--checkpoint-every {} must be a finite number of seconds ≥ 0",
                self.checkpoint_every
            ))
        })
    }

    pub fn plan(&self) -> anyhow::Result<RunPlan> {
        let (sim, preset_t_end) = match &self.preset {
            None => (self.model.to_config()?, None),
            Some(name) => {
                let m = &self.model;
                if m.model.is_some()
                    || m.dim.is_some()
                    || m.phi.is_some()
                    || m.n.is_some()
                    || m.box_len.is_some()
                {
                    return Err(usage(
                        "--preset gives the whole system; drop --model, --dim, --phi, --n and --box",
                    ));
                }
                let preset = Preset::load(name).map_err(|e| usage(format!("--preset: {e}")))?;
                (preset.config()?, preset.t_end)
            }
        };
        let t_end = self
            .t_end
            .or(preset_t_end)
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
        // What one run's cluster search holds, times the runs of an ensemble that run at once.
        let search = match sim.model {
            Model::Ggm => search_bytes_per_particle(sim.dim, sim.box_len, sim.n, &clusters),
            Model::Bam => 0.0,
        };
        let at_once = self
            .runs
            .map_or(1, |k| k.min(rayon::current_num_threads() as u64));
        if search > 0.0 || at_once > 1 {
            let size = match self.model.box_len {
                Some(l) => SystemSize::BoxSide(l),
                None => SystemSize::Particles(sim.n),
            };
            let mut flags = size_flags(size, self.model.phi.unwrap_or(sim.phi));
            if let Some(runs) = self.runs.filter(|_| at_once > 1) {
                flags += &format!(" with --runs {runs} ({at_once} at once)");
            }
            check_memory_with(sim.n as f64 * at_once as f64, &flags, search)?;
        }
        let mut snapshots = self.snapshots.clone();
        snapshots.sort_by(f64::total_cmp);
        snapshots.dedup();
        if let Some(&t) = snapshots.last().filter(|&&t| t > t_end) {
            return Err(usage(format!(
                "--snapshots {t} is after --t-end {t_end}; snapshot times lie between 0 and t_end"
            )));
        }
        Ok(RunPlan {
            sim,
            t_end,
            t_first: self.t_first,
            samples_per_decade: self.samples_per_decade,
            clusters,
            snapshots,
        })
    }
}

pub fn execute(args: &RunArgs) -> anyhow::Result<()> {
    let bar = RunBar::default();
    let show_progress = !args.quiet && std::io::stderr().is_terminal();
    let options = RunOptions {
        watch: show_progress.then_some(&bar as &dyn Watch),
        checkpoint_every: Some(args.checkpoint_interval()?),
        run_index: None,
        observe_aside: true,
        painter: Some(snapshot_painter),
    };
    install_stop_handler();
    if let Some(dir) = &args.resume {
        if args.model.model.is_some()
            || args.preset.is_some()
            || args.t_end.is_some()
            || args.out.is_some()
        {
            return Err(usage(
                "--resume takes the whole configuration from the checkpoint; drop the other run flags",
            ));
        }
        return resume(dir, options).map(|summary| note_early_stop(&summary));
    }
    let plan = args.plan()?;
    let out = args
        .out
        .clone()
        .ok_or_else(|| usage("--out is required: the output directory"))?;
    if let Some(runs) = args.runs {
        return execute_ensemble(args, &plan, &out, runs, options);
    }
    prepare_out_dir(&out, args.force)?;
    run_plan_with(&plan, &out, options).map(|summary| note_early_stop(&summary))
}

/// Says why a single run ended before its t_end, if it did (the members of an ensemble say so
/// in its progress line instead).
fn note_early_stop(summary: &Summary) {
    if let Some(reason) = &summary.stopped_early {
        let t = summary.final_time;
        eprintln!("note: stopped at t = {t:.6e}: {reason}");
        if summary.config.snapshots.last().is_some_and(|&s| s > t) {
            eprintln!("note: no snapshots were written after t = {t:.6e}");
        }
    }
}

/// `clump run ... --runs K [--run-offset J]`; `options` are those of a single run.
fn execute_ensemble(
    args: &RunArgs,
    plan: &RunPlan,
    out: &Path,
    runs: u64,
    options: RunOptions<'_>,
) -> anyhow::Result<()> {
    let first = args.run_offset;
    let end = first.checked_add(runs).ok_or_else(|| {
        usage(format!(
            "--run-offset {first} plus --runs {runs} overflows the run index"
        ))
    })?;
    let existing = if args.force {
        Existing::Overwrite
    } else {
        Existing::Refuse
    };
    let progress = Progress::new(runs, args.quiet);
    let result = run_ensemble(plan, out, first..end, existing, options, &progress);
    progress.finish();
    let ensemble = result?;
    if !args.quiet {
        eprintln!(
            "{} runs in {}; their average is in {}",
            ensemble.num_runs(),
            out.display(),
            out.join("ensemble.csv").display()
        );
    }
    Ok(())
}
