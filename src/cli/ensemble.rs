//! `clump run ... --runs K [--run-offset J]`: an ensemble of independent runs from the command line.

use std::path::Path;

use super::run::RunArgs;
use super::usage;
use crate::run::{Existing, Progress, RunOptions, RunPlan, run_ensemble};

/// `clump run ... --runs K [--run-offset J]`; `options` are those of a single run.
pub fn execute(
    args: &RunArgs,
    plan: &RunPlan,
    out: &Path,
    runs: u64,
    options: RunOptions,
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
