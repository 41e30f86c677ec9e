//! Ensembles of independent runs: `clump run ... --runs K [--run-offset J]`, and the building
//! block of `clump paper`.
//!
//! Run j of an ensemble is the base plan with seed S + j, written to `DIR/run-jjj/`; j runs
//! from the offset J to J + K − 1, so slices of one ensemble made by separate processes (a
//! SLURM job array, GNU parallel) never collide and `clump analyze DIR` merges them. The runs
//! go on rayon's pool, one run per core: the engine is single-threaded, and independent runs
//! are the cheapest parallelism there is. Afterwards `DIR/ensemble.csv` averages the runs of
//! this invocation.

use std::ops::Range;
use std::path::{Path, PathBuf};

use anyhow::Context;
use rayon::prelude::*;

use super::drive::{INTERRUPTED, RunOptions, run_plan_with};
use super::plan::{RunPlan, Summary, prepare_out_dir};
use crate::analysis::{Ensemble, write_ensemble};
use crate::error::usage;

/// The directory of run `index` of the ensemble in `dir`.
pub fn run_dir(dir: &Path, index: u64) -> PathBuf {
    dir.join(format!("run-{index:03}"))
}

/// The plan of run `index`: the base plan with its seed advanced by `index`.
pub fn member_plan(plan: &RunPlan, index: u64) -> anyhow::Result<RunPlan> {
    let seed = plan.sim.seed.checked_add(index).ok_or_else(|| {
        usage(format!(
            "--seed {} plus run index {index} overflows a 64-bit seed; choose a smaller --seed or --run-offset",
            plan.sim.seed
        ))
    })?;
    let mut member = plan.clone();
    member.sim.seed = seed;
    Ok(member)
}

/// What to do with a run directory that already holds files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Existing {
    /// Refuse before anything runs (`clump run` without `--force`).
    Refuse,
    /// Run again over it (`--force`).
    Overwrite,
    /// Keep a finished run of exactly this plan, run the others again (`clump paper`, so that an
    /// interrupted reproduction resumes where it stopped).
    Reuse,
}

/// What an ensemble tells whoever watches it as its members end (the command line draws a
/// progress bar or prints a line per run).
pub trait MemberWatch: Sync {
    /// Member `dir` ran to its end (or stopped early, as `summary` says).
    fn finished(&self, dir: &Path, summary: &Summary);
    /// Member `dir` was a finished run of the same plan, kept.
    fn reused(&self, dir: &Path);
}

/// Runs the members `indices` of the ensemble of `plan` into `dir` in parallel, then writes
/// `dir/ensemble.csv` over exactly these members and returns their ensemble. Each member
/// runs with `options` (checkpoints and pictures; each gets its own index and the progress is
/// `progress`'s); a signal stops them all with their state saved.
pub fn run_ensemble(
    plan: &RunPlan,
    dir: &Path,
    indices: Range<u64>,
    existing: Existing,
    options: RunOptions<'_>,
    progress: &dyn MemberWatch,
) -> anyhow::Result<Ensemble> {
    if indices.is_empty() {
        return Err(usage("--runs must be at least 1"));
    }
    // `dir` may hold other slices of the same ensemble; only the members' directories must be
    // free, and that is checked for all of them before the first run starts.
    prepare_out_dir(dir, true)?;
    let mut members = Vec::new();
    for index in indices {
        let member = member_plan(plan, index)?;
        let run = run_dir(dir, index);
        let keep = existing == Existing::Reuse && is_finished_run_of(&run, &member);
        if !keep {
            prepare_out_dir(&run, existing != Existing::Refuse)?;
        }
        members.push((index, member, run, keep));
    }
    // A run's cluster search takes a core of its own only where the runs leave one free.
    let to_run = members.iter().filter(|(.., keep)| !keep).count();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let observe_aside = to_run.min(rayon::current_num_threads()) < cores;
    let results: Vec<anyhow::Result<()>> = members
        .par_iter()
        .map(|(index, member, run, keep)| {
            if *keep {
                progress.reused(run);
                return Ok(());
            }
            let options = RunOptions {
                watch: None,
                run_index: Some(*index),
                observe_aside,
                ..options
            };
            let summary = run_plan_with(member, run, options)
                .with_context(|| format!("run {} did not finish", run.display()))?;
            progress.finished(run, &summary);
            Ok(())
        })
        .collect();
    results.into_iter().collect::<anyhow::Result<Vec<()>>>()?;
    let run_dirs: Vec<PathBuf> = members.into_iter().map(|(_, _, run, _)| run).collect();
    Ok(write_ensemble(&run_dirs, dir)?)
}

/// Whether `run` holds a finished run of exactly `plan`: its summary (written last) has the
/// plan and the run was not interrupted. A run that stopped on an error counts as finished,
/// since running the same seed again would stop the same way.
fn is_finished_run_of(run: &Path, plan: &RunPlan) -> bool {
    let Ok(text) = std::fs::read_to_string(run.join("summary.json")) else {
        return false;
    };
    let Ok(summary) = serde_json::from_str::<serde_json::Value>(&text) else {
        return false;
    };
    let wanted = serde_json::to_value(plan).expect("a plan serialises");
    run.join("timeseries.csv").is_file()
        && summary["stopped_early"] != INTERRUPTED
        && same_json(&summary["config"], &wanted)
}

/// JSON equality with numbers compared to 1e-12 relative: a float printed and read back by
/// serde_json may differ from the original in its last bit.
fn same_json(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => match (x.as_f64(), y.as_f64()) {
            (Some(x), Some(y)) => x == y || (x - y).abs() <= 1e-12 * x.abs().max(y.abs()),
            _ => x == y,
        },
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(x, y)| same_json(x, y))
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len()
                && x.iter()
                    .all(|(k, v)| y.get(k).is_some_and(|w| same_json(v, w)))
        }
        _ => a == b,
    }
}
