//! `clump run`: one simulation, sampled at log-spaced times.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use super::render::{SnapshotWriter, parse_time};
use super::{ClusterArgs, ModelArgs, usage};
use crate::io::preset::Preset;
use crate::io::{ClustersWriter, TimeseriesWriter, checkpoint, write_json_atomically};
use crate::observe::sensitivity::{CLUSTERS_FILE, ClusterRow, search_bytes_per_particle};
use crate::observe::{ClusterDefinition, Observation, Observer, Row, log_schedule};
use crate::sim::{AnySimulation, Counters, Model, SimConfig, SimError, SystemSize};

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

/// Everything that defines a run, as recorded in `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct RunPlan {
    #[serde(flatten)]
    pub sim: SimConfig,
    pub t_end: f64,
    pub t_first: f64,
    pub samples_per_decade: u32,
    pub clusters: ClusterDefinition,
    /// Times of snapshot files (sorted, within [0, t_end]).
    pub snapshots: Vec<f64>,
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

/// Where a run stands: what a checkpoint adds to the engine state.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
struct Progress {
    /// Index of the next stop (sample or snapshot) in the run's merged schedule.
    next_stop: usize,
    initial_energy: Option<f64>,
    /// Length of timeseries.csv when the checkpoint was taken; rows after it are rewritten.
    csv_bytes: u64,
    /// Length of clusters.csv (granular gas only, else 0), kept like `csv_bytes`.
    clusters_bytes: u64,
    wall_seconds: f64,
    /// The run's index in its ensemble, so that a member resumed by hand keeps it.
    run_index: Option<u64>,
}

/// A checkpoint's content. The plan goes as a tuple: the binary format has no `flatten`.
type CheckpointParts = (
    (SimConfig, f64, f64, u32, ClusterDefinition, Vec<f64>),
    AnySimulation,
    Progress,
);

const CHECKPOINT_FILE: &str = "checkpoint.bin";

/// Largest relative difference tolerated between E0 and E plus the energy booked as lost.
const ENERGY_WATCHDOG: f64 = 1e-9;
/// `stopped_early` of a run stopped by a signal (its checkpoint holds the rest).
pub const INTERRUPTED: &str = "interrupted";

/// Events between two looks at the clock and at the stop flag.
const EVENTS_PER_SLICE: u64 = 100_000;

/// Set by SIGINT or SIGTERM: the run loop then writes a checkpoint and stops.
static STOP_REQUESTED: AtomicBool = AtomicBool::new(false);

fn install_stop_handler() {
    // Fails only if a handler is already installed, which is as good.
    let _ = ctrlc::set_handler(|| STOP_REQUESTED.store(true, Ordering::SeqCst));
}

/// A run stopped by a signal, its state saved.
#[derive(Debug, thiserror::Error)]
#[error(
    "interrupted at t = {time:.6e}; the state is saved, continue with: clump run --resume {dir}"
)]
pub struct Interrupted {
    pub time: f64,
    pub dir: String,
}

/// How a run is driven, beyond what defines it.
#[derive(Clone, Copy, Debug)]
pub struct RunOptions {
    pub show_progress: bool,
    pub checkpoint_every: Option<Duration>,
    /// The run's index in an ensemble, recorded in summary.json.
    pub run_index: Option<u64>,
    /// Search the granular gas's clusters on a thread of their own (see [`Observer`]).
    pub observe_aside: bool,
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
            let mut flags = super::size_flags(size, self.model.phi.unwrap_or(sim.phi));
            if let Some(runs) = self.runs.filter(|_| at_once > 1) {
                flags += &format!(" with --runs {runs} ({at_once} at once)");
            }
            super::check_memory_with(sim.n as f64 * at_once as f64, &flags, search)?;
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
    let options = RunOptions {
        show_progress: !args.quiet && std::io::stderr().is_terminal(),
        checkpoint_every: Some(args.checkpoint_interval()?),
        run_index: None,
        observe_aside: true,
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
        return resume(dir, options).map(|_| ());
    }
    let plan = args.plan()?;
    let out = args
        .out
        .clone()
        .ok_or_else(|| usage("--out is required: the output directory"))?;
    if let Some(runs) = args.runs {
        return super::ensemble::execute(args, &plan, &out, runs, options);
    }
    prepare_out_dir(&out, args.force)?;
    run_plan_with(&plan, &out, options).map(|_| ())
}

/// Runs `plan` into `out` (which must exist), without checkpoints.
pub fn run_plan(plan: &RunPlan, out: &Path, show_progress: bool) -> anyhow::Result<Summary> {
    run_plan_with(
        plan,
        out,
        RunOptions {
            show_progress,
            checkpoint_every: None,
            run_index: None,
            observe_aside: true,
        },
    )
}

pub fn run_plan_with(plan: &RunPlan, out: &Path, options: RunOptions) -> anyhow::Result<Summary> {
    let csv_path = out.join("timeseries.csv");
    let writer = TimeseriesWriter::create(&csv_path).map_err(|e| {
        usage(format!(
            "--out {}: cannot write {}: {e}",
            out.display(),
            csv_path.display()
        ))
    })?;
    let clusters = match plan.sim.model {
        Model::Bam => None,
        Model::Ggm => {
            let path = out.join(CLUSTERS_FILE);
            Some(ClustersWriter::create(&path).map_err(|e| {
                usage(format!(
                    "--out {}: cannot write {}: {e}",
                    out.display(),
                    path.display()
                ))
            })?)
        }
    };
    let sim = super::set_up(&plan.sim)?;
    let progress = Progress {
        next_stop: 0,
        initial_energy: None,
        csv_bytes: 0,
        clusters_bytes: 0,
        wall_seconds: 0.0,
        run_index: options.run_index,
    };
    drive(plan, out, sim, progress, (writer, clusters), options)
}

/// Continues the run in `dir` from its checkpoint; the time series comes out byte for byte as
/// it would have without the interruption.
pub fn resume(dir: &Path, options: RunOptions) -> anyhow::Result<Summary> {
    let (plan, sim, progress) = load_checkpoint(dir)?;
    let options = RunOptions {
        run_index: options.run_index.or(progress.run_index),
        ..options
    };
    let writer = TimeseriesWriter::resume(&dir.join("timeseries.csv"), progress.csv_bytes)
        .map_err(|e| {
            usage(format!(
                "--resume {}: cannot continue timeseries.csv: {e}",
                dir.display()
            ))
        })?;
    let clusters = match plan.sim.model {
        Model::Bam => None,
        Model::Ggm => Some(
            ClustersWriter::resume(&dir.join(CLUSTERS_FILE), progress.clusters_bytes).map_err(
                |e| {
                    usage(format!(
                        "--resume {}: cannot continue {CLUSTERS_FILE}: {e}",
                        dir.display()
                    ))
                },
            )?,
        ),
    };
    drive(&plan, dir, sim, progress, (writer, clusters), options)
}

/// The plan, state and progress in `dir`'s checkpoint, checked whole.
fn load_checkpoint(dir: &Path) -> anyhow::Result<(RunPlan, AnySimulation, Progress)> {
    let path = dir.join(CHECKPOINT_FILE);
    if !path.exists() {
        return Err(usage(format!(
            "--resume {}: there is no {CHECKPOINT_FILE} in it",
            dir.display()
        )));
    }
    let ((sim_config, t_end, t_first, samples_per_decade, clusters, snapshots), sim, progress): CheckpointParts =
        checkpoint::read(&path).map_err(|e| usage(e.to_string()))?;
    sim.validate().map_err(|why| {
        usage(format!(
            "{}: damaged ({why}); nothing was read from it",
            path.display()
        ))
    })?;
    let plan = RunPlan {
        sim: sim_config,
        t_end,
        t_first,
        samples_per_decade,
        clusters,
        snapshots,
    };
    Ok((plan, sim, progress))
}

/// The plan and the engine state of the checkpoint in `dir` (for inspecting a run, e.g. in
/// tests: its particles at the checkpoint's time).
pub fn read_checkpoint(dir: &Path) -> anyhow::Result<(RunPlan, AnySimulation)> {
    load_checkpoint(dir).map(|(plan, sim, _)| (plan, sim))
}

/// A system run elsewhere (the explorer), as `clump run --resume` should continue it: sampled
/// on the log-spaced schedule of `t_first` and `samples_per_decade` up to now, to go on to
/// `t_end`.
pub struct Handover<'a> {
    pub sim: &'a AnySimulation,
    pub config: &'a SimConfig,
    pub clusters: &'a ClusterDefinition,
    pub t_first: f64,
    pub samples_per_decade: u32,
    pub t_end: f64,
    /// The rows taken at the schedule's times up to the present, from t = 0 on.
    pub rows: &'a [Row],
    /// The granular gas's rows of clusters.csv at the same times (empty for aggregation).
    pub cluster_rows: &'a [ClusterRow],
    /// The energy at t = 0, which the rows' energy ratio is normalised by.
    pub initial_energy: f64,
    pub wall_seconds: f64,
}

/// Writes `dir` (created if missing, refused if it holds files) as a stopped `clump run` would
/// have left it: timeseries.csv with the rows so far, clusters.csv for the granular gas, and
/// checkpoint.bin whose progress points at the first stop after the present time, so that
/// `clump run --resume dir` continues the system to `t_end`.
pub fn write_resumable(dir: &Path, handover: &Handover) -> anyhow::Result<()> {
    let h = handover;
    let t = h.sim.time();
    if !(h.t_end > t && h.t_end.is_finite()) {
        anyhow::bail!(
            "the run's end t = {} must lie after the present t = {t}",
            h.t_end
        );
    }
    let schedule = log_schedule(h.t_first, h.t_end, h.samples_per_decade);
    let next_stop = schedule.partition_point(|&s| s <= t);
    let on_schedule =
        h.rows.len() == next_stop && h.rows.iter().zip(&schedule).all(|(row, &s)| row.t == s);
    if !on_schedule {
        anyhow::bail!(
            "the {} samples so far are not those of the schedule up to t = {t} ({next_stop} times)",
            h.rows.len()
        );
    }
    let ggm = h.config.model == Model::Ggm;
    if ggm
        && (h.cluster_rows.len() != h.rows.len()
            || h.cluster_rows.iter().zip(h.rows).any(|(c, r)| c.t != r.t))
    {
        anyhow::bail!("the cluster samples do not match the time series' samples");
    }
    if std::fs::read_dir(dir).is_ok_and(|mut entries| entries.next().is_some()) {
        anyhow::bail!(
            "{} already holds files; choose an empty folder",
            dir.display()
        );
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("{} cannot be created: {e}", dir.display()))?;
    let cannot =
        |path: &Path, e: std::io::Error| anyhow::anyhow!("cannot write {}: {e}", path.display());
    let csv_path = dir.join("timeseries.csv");
    let mut writer = TimeseriesWriter::create(&csv_path).map_err(|e| cannot(&csv_path, e))?;
    for row in h.rows {
        writer.write(row).map_err(|e| cannot(&csv_path, e))?;
    }
    let csv_bytes = writer.bytes().map_err(|e| cannot(&csv_path, e))?;
    let clusters_bytes = if ggm {
        let path = dir.join(CLUSTERS_FILE);
        let mut writer = ClustersWriter::create(&path).map_err(|e| cannot(&path, e))?;
        for row in h.cluster_rows {
            writer.write(row).map_err(|e| cannot(&path, e))?;
        }
        writer.bytes().map_err(|e| cannot(&path, e))?
    } else {
        0
    };
    let plan = RunPlan {
        sim: h.config.clone(),
        t_end: h.t_end,
        t_first: h.t_first,
        samples_per_decade: h.samples_per_decade,
        clusters: *h.clusters,
        snapshots: Vec::new(),
    };
    let progress = Progress {
        next_stop,
        initial_energy: Some(h.initial_energy),
        csv_bytes,
        clusters_bytes,
        wall_seconds: h.wall_seconds,
        run_index: None,
    };
    // Last, and atomically: a folder without its checkpoint is never taken for a resumable one.
    save_checkpoint(&plan, dir, h.sim, progress)
}

fn save_checkpoint(
    plan: &RunPlan,
    out: &Path,
    sim: &AnySimulation,
    progress: Progress,
) -> anyhow::Result<()> {
    let parts = (
        (
            &plan.sim,
            plan.t_end,
            plan.t_first,
            plan.samples_per_decade,
            &plan.clusters,
            &plan.snapshots,
        ),
        sim,
        progress,
    );
    checkpoint::write(&out.join(CHECKPOINT_FILE), &parts)?;
    Ok(())
}

/// The files a run's samples go to.
struct Outputs {
    timeseries: TimeseriesWriter,
    clusters: Option<ClustersWriter>,
}

impl Outputs {
    fn write(&mut self, observations: impl IntoIterator<Item = Observation>) -> anyhow::Result<()> {
        for o in observations {
            self.timeseries.write(&o.row)?;
            if let (Some(w), Some(row)) = (&mut self.clusters, &o.clusters) {
                w.write(row)?;
            }
        }
        Ok(())
    }

    /// Writes every sample taken so far, waiting for those still being measured, and records
    /// the files' lengths in `progress`, as a checkpoint needs them.
    fn settle(&mut self, observer: &mut Observer, progress: &mut Progress) -> anyhow::Result<()> {
        self.write(observer.flush()?)?;
        progress.csv_bytes = self.timeseries.bytes()?;
        if let Some(w) = &self.clusters {
            progress.clusters_bytes = w.bytes()?;
        }
        Ok(())
    }
}

/// The sampling loop, from wherever `progress` says the run stands.
fn drive(
    plan: &RunPlan,
    out: &Path,
    mut sim: AnySimulation,
    mut progress: Progress,
    (timeseries, clusters): (TimeseriesWriter, Option<ClustersWriter>),
    options: RunOptions,
) -> anyhow::Result<Summary> {
    let started = Instant::now();
    let mut last_checkpoint = Instant::now();
    let mut outputs = Outputs {
        timeseries,
        clusters,
    };
    let mut observer = Observer::new(plan.sim.model, plan.clusters, options.observe_aside)?;
    let schedule = log_schedule(plan.t_first, plan.t_end, plan.samples_per_decade);
    let stops = merge_stops(&schedule, &plan.snapshots);
    let mut snapshot_writer = if plan.snapshots.is_empty() {
        None
    } else {
        Some(SnapshotWriter::new(&out.join("snapshots"), &plan.sim)?)
    };
    let bar = if options.show_progress {
        let bar = ProgressBar::new(stops.len() as u64);
        bar.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} stops {msg}")
                .expect("the progress template is valid")
                .progress_chars("=> "),
        );
        bar.set_position(progress.next_stop as u64);
        bar
    } else {
        ProgressBar::hidden()
    };
    let wall = |progress: &Progress| progress.wall_seconds + started.elapsed().as_secs_f64();
    let mut stopped_early = None;
    while let Some(stop) = stops.get(progress.next_stop) {
        let t = stop.t;
        match sim.advance_until(t, EVENTS_PER_SLICE) {
            Ok(true) if !stop.sample => {
                if let Some(w) = &mut snapshot_writer {
                    w.write(&sim.snapshot())?;
                }
                progress.next_stop += 1;
                bar.inc(1);
            }
            Ok(true) => {
                if let (true, Some(w)) = (stop.snapshot, &mut snapshot_writer) {
                    w.write(&sim.snapshot())?;
                }
                // Taken from the first row itself, so that its energy ratio is exactly 1.
                let e0 = *progress
                    .initial_energy
                    .get_or_insert_with(|| sim.measure().kinetic_energy);
                observer.sample(&sim, e0)?;
                outputs.write(observer.finished())?;
                let drift = sim.energy_drift(e0);
                if drift > ENERGY_WATCHDOG {
                    let why =
                        format!("energy bookkeeping drifted by {drift:.2e} of E0 by t = {t:.6e}");
                    outputs.settle(&mut observer, &mut progress)?;
                    let summary = Ending::new(&sim, &observer, wall(&progress), Some(why.clone()));
                    write_summary(plan, out, summary, options)?;
                    anyhow::bail!(
                        "{why}; the run is stopped, its output kept (please report this)"
                    );
                }
                progress.next_stop += 1;
                bar.set_message(format!(
                    "t = {t:.3e}, {} collisions",
                    sim.counters().collisions
                ));
                bar.inc(1);
            }
            Ok(false) => {}
            Err(e @ SimError::FiniteSize { .. }) => {
                stopped_early = Some(e.to_string());
                break;
            }
            Err(e) => {
                outputs.settle(&mut observer, &mut progress)?;
                let summary = Ending::new(&sim, &observer, wall(&progress), Some(e.to_string()));
                write_summary(plan, out, summary, options)?;
                return Err(e.into());
            }
        }
        if STOP_REQUESTED.load(Ordering::SeqCst) {
            bar.finish_and_clear();
            outputs.settle(&mut observer, &mut progress)?;
            let saved = Progress {
                wall_seconds: wall(&progress),
                ..progress
            };
            save_checkpoint(plan, out, &sim, saved)?;
            let summary = Ending::new(
                &sim,
                &observer,
                saved.wall_seconds,
                Some(INTERRUPTED.into()),
            );
            write_summary(plan, out, summary, options)?;
            return Err(Interrupted {
                time: sim.time(),
                dir: out.display().to_string(),
            }
            .into());
        }
        if options
            .checkpoint_every
            .is_some_and(|every| last_checkpoint.elapsed() >= every)
        {
            // The checkpoint holds every sample before its next stop, searched or not.
            outputs.settle(&mut observer, &mut progress)?;
            save_checkpoint(
                plan,
                out,
                &sim,
                Progress {
                    wall_seconds: wall(&progress),
                    ..progress
                },
            )?;
            last_checkpoint = Instant::now();
        }
    }
    outputs.settle(&mut observer, &mut progress)?;
    bar.finish_and_clear();
    // Members of an ensemble say so in the ensemble's progress line instead.
    if let (Some(reason), None) = (&stopped_early, options.run_index) {
        eprintln!("note: stopped at t = {:.6e}: {reason}", sim.time());
        if plan.snapshots.last().is_some_and(|&t| t > sim.time()) {
            eprintln!(
                "note: no snapshots were written after t = {:.6e}",
                sim.time()
            );
        }
    }
    let summary = Ending::new(&sim, &observer, wall(&progress), stopped_early);
    write_summary(plan, out, summary, options)
}

/// A time the run stops at: a sample of the time series, a snapshot, or both.
struct Stop {
    t: f64,
    sample: bool,
    snapshot: bool,
}

/// The sample and snapshot times (both sorted) in one sorted list, a time in both once. The
/// extra stops leave the time series unchanged bit for bit: every event happens at its own
/// time whatever the clock is stopped at in between.
fn merge_stops(samples: &[f64], snapshots: &[f64]) -> Vec<Stop> {
    let mut stops: Vec<Stop> = samples
        .iter()
        .map(|&t| Stop {
            t,
            sample: true,
            snapshot: false,
        })
        .collect();
    for &t in snapshots {
        match stops.binary_search_by(|s| s.t.total_cmp(&t)) {
            Ok(i) => stops[i].snapshot = true,
            Err(i) => stops.insert(
                i,
                Stop {
                    t,
                    sample: false,
                    snapshot: true,
                },
            ),
        }
    }
    stops
}

/// How a run ended, as its summary records it.
struct Ending<'a> {
    sim: &'a AnySimulation,
    /// Bytes of the engine and of the observer's copies of the particles.
    bytes: usize,
    wall_seconds: f64,
    stopped_early: Option<String>,
}

impl<'a> Ending<'a> {
    fn new(
        sim: &'a AnySimulation,
        observer: &Observer,
        wall_seconds: f64,
        stopped_early: Option<String>,
    ) -> Self {
        Self {
            sim,
            bytes: sim.bytes() + observer.bytes(),
            wall_seconds,
            stopped_early,
        }
    }
}

fn write_summary(
    plan: &RunPlan,
    out: &Path,
    ending: Ending,
    options: RunOptions,
) -> anyhow::Result<Summary> {
    let Ending {
        sim,
        bytes,
        wall_seconds,
        stopped_early,
    } = ending;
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
        bytes_per_particle: bytes as f64 / plan.sim.n as f64,
        stopped_early,
        run_index: options.run_index,
    };
    write_json_atomically(&out.join("summary.json"), &summary)?;
    Ok(summary)
}
