//! The run loop: a plan driven through its merged sample and snapshot times, its samples
//! written in order, checkpointed on a wall-clock interval and on a stop request, from the start
//! or from a checkpoint.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::checkpoint::{Progress, load_checkpoint, save_checkpoint};
use super::plan::{RunPlan, Summary};
use super::snapshots::{PainterMaker, SnapshotWriter};
use super::system::set_up;
use crate::error::usage;
use crate::io::{ClustersWriter, TimeseriesWriter, write_json_atomically};
use crate::observe::sensitivity::CLUSTERS_FILE;
use crate::observe::{Observation, Observer, log_schedule};
use crate::sim::{AnySimulation, Model, SimError};

/// Largest relative difference tolerated between E0 and E plus the energy booked as lost.
const ENERGY_WATCHDOG: f64 = 1e-9;

/// `stopped_early` of a run stopped by a signal (its checkpoint holds the rest).
pub const INTERRUPTED: &str = "interrupted";

/// Events between two looks at the clock and at the stop flag.
const EVENTS_PER_SLICE: u64 = 100_000;

/// Set by SIGINT or SIGTERM: the run loop then writes a checkpoint and stops.
static STOP_REQUESTED: AtomicBool = AtomicBool::new(false);

/// Asks every run of this process to save its state and stop at its next look at the clock
/// (the command line calls this on SIGINT and SIGTERM).
pub fn request_stop() {
    STOP_REQUESTED.store(true, Ordering::SeqCst);
}

/// What a run tells whoever watches it as it goes (the command line draws a progress bar).
pub trait Watch: Sync {
    /// The run stands at stop `done` of `stops` (its samples and snapshots).
    fn begin(&self, stops: usize, done: usize);
    /// One more stop is behind it; at a sample, its time and the collisions so far.
    fn stop(&self, sample: Option<(f64, u64)>);
    /// The run is over: finished, stopped early or interrupted.
    fn end(&self);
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
#[derive(Clone, Copy)]
pub struct RunOptions<'a> {
    /// Who is told how the run goes (the command line's progress bar).
    pub watch: Option<&'a dyn Watch>,
    pub checkpoint_every: Option<Duration>,
    /// The run's index in an ensemble, recorded in summary.json.
    pub run_index: Option<u64>,
    /// Search the granular gas's clusters on a thread of their own (see [`Observer`]).
    pub observe_aside: bool,
    /// What draws the snapshots' pictures; without one only their XYZ files are written.
    pub painter: Option<PainterMaker>,
}

impl Default for RunOptions<'_> {
    /// Nobody watching, no checkpoints, not in an ensemble, clusters searched aside, no
    /// pictures.
    fn default() -> Self {
        Self {
            watch: None,
            checkpoint_every: None,
            run_index: None,
            observe_aside: true,
            painter: None,
        }
    }
}

/// Runs `plan` into `out`, which must exist, from t = 0.
pub fn run_plan_with(
    plan: &RunPlan,
    out: &Path,
    options: RunOptions<'_>,
) -> anyhow::Result<Summary> {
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
    let sim = set_up(&plan.sim)?;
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
pub fn resume(dir: &Path, options: RunOptions<'_>) -> anyhow::Result<Summary> {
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
    options: RunOptions<'_>,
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
        Some(SnapshotWriter::new(
            &out.join("snapshots"),
            &plan.sim,
            options.painter,
        )?)
    };
    let watch = |tell: &dyn Fn(&dyn Watch)| {
        if let Some(w) = options.watch {
            tell(w)
        }
    };
    watch(&|w| w.begin(stops.len(), progress.next_stop));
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
                watch(&|w| w.stop(None));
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
                let collisions = sim.counters().collisions;
                watch(&|w| w.stop(Some((t, collisions))));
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
            watch(&|w| w.end());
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
    watch(&|w| w.end());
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
    options: RunOptions<'_>,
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
