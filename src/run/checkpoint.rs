//! A run's checkpoint: the engine state with where the run stands, written atomically and
//! read back whole, and the hand-over of a system run elsewhere (the explorer) as a resumable run.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::plan::RunPlan;
use crate::error::usage;
use crate::io::{ClustersWriter, TimeseriesWriter, checkpoint};
use crate::observe::sensitivity::{CLUSTERS_FILE, ClusterRow};
use crate::observe::{ClusterDefinition, Row, log_schedule};
use crate::sim::{AnySimulation, Model, SimConfig};

/// Where a run stands: what a checkpoint adds to the engine state.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub(crate) struct Progress {
    /// Index of the next stop (sample or snapshot) in the run's merged schedule.
    pub(crate) next_stop: usize,
    pub(crate) initial_energy: Option<f64>,
    /// Length of timeseries.csv when the checkpoint was taken; rows after it are rewritten.
    pub(crate) csv_bytes: u64,
    /// Length of clusters.csv (granular gas only, else 0), kept like `csv_bytes`.
    pub(crate) clusters_bytes: u64,
    pub(crate) wall_seconds: f64,
    /// The run's index in its ensemble, so that a member resumed by hand keeps it.
    pub(crate) run_index: Option<u64>,
}

/// A checkpoint's content. The plan goes as a tuple: the binary format has no `flatten`.
pub(crate) type CheckpointParts = (
    (SimConfig, f64, f64, u32, ClusterDefinition, Vec<f64>),
    AnySimulation,
    Progress,
);

pub(crate) const CHECKPOINT_FILE: &str = "checkpoint.bin";

/// The plan, state and progress in `dir`'s checkpoint, checked whole.
pub(crate) fn load_checkpoint(dir: &Path) -> anyhow::Result<(RunPlan, AnySimulation, Progress)> {
    let path = dir.join(CHECKPOINT_FILE);
    if !path.exists() {
        return Err(usage(format!(
            "--resume {}: there is no {CHECKPOINT_FILE} in it",
            dir.display()
        )));
    }
    let parts = checkpoint::read(&path).map_err(|e| usage(e.to_string()))?;
    checked(parts, &path.display().to_string())
}

/// A checkpoint's content as a plan, a state and progress, once the state's checks pass.
fn checked(
    parts: CheckpointParts,
    name: &str,
) -> anyhow::Result<(RunPlan, AnySimulation, Progress)> {
    let ((sim_config, t_end, t_first, samples_per_decade, clusters, snapshots), sim, progress) =
        parts;
    sim.validate()
        .map_err(|why| usage(format!("{name}: damaged ({why}); nothing was read from it")))?;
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

/// The plan and the engine state of checkpoint bytes as a file would hold them, checked as
/// `clump run --resume` checks them; `name` names them in messages.
pub fn decode_checkpoint(bytes: &[u8], name: &str) -> anyhow::Result<(RunPlan, AnySimulation)> {
    let parts = checkpoint::decode(bytes, name).map_err(|e| usage(e.to_string()))?;
    checked(parts, name).map(|(plan, sim, _)| (plan, sim))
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

pub(crate) fn save_checkpoint(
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
