//! What defines a run (its plan, recorded in `summary.json`), what a run reports when it ends,
//! and the folder it writes to.

use std::path::Path;

use serde::Serialize;

use crate::error::usage;
use crate::observe::ClusterDefinition;
use crate::sim::{Counters, SimConfig};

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
