//! `clump paper TARGET --task I`: one run of a target, so that the runs of a target can be
//! shared out between separate processes (a SLURM job array).
//!
//! The runs of a target are numbered in one fixed order, the task order: the runs of its first
//! case (as the target file lists them) 0, 1, …, then those of the second case, and so on; task
//! I is run I − first of its case. `clump paper TARGET --task I` runs exactly that run into its
//! usual directory, `OUT/runs/<case>/run-NNN/`, and nothing else: tasks are `clump run
//! --run-offset`-style slices of one run each, and a finished run of the same plan is kept, so
//! running a task again runs only what is missing. A plain `clump paper` over the same OUT then
//! finds every run finished and only analyses them.
use std::path::PathBuf;

use anyhow::Context;

use super::PaperArgs;
use super::preset::Target;
use crate::cli::ensemble::{Existing, Progress, run_dir, run_ensemble};
use crate::cli::usage;

/// The output directory of `clump paper` (`--out`, by default `out/paper-SCALE`).
pub fn out_dir(args: &PaperArgs) -> PathBuf {
    args.out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("out/paper-{}", args.scale)))
}

/// Refuses `--task` with `--dry-run`, in one sentence.
pub fn check_flags(args: &PaperArgs) -> anyhow::Result<()> {
    if args.task.is_some() && args.dry_run {
        return Err(usage(
            "--task and --dry-run cannot be combined: --task runs one run, --dry-run runs nothing, so give one of them",
        ));
    }
    Ok(())
}

/// Which run task `task` is, given the number of runs of each case in the target's order: the
/// case's position and the run's index in its ensemble.
pub fn task_of(runs_per_case: &[u64], task: u64) -> Option<(usize, u64)> {
    let mut first = 0u64;
    for (case, &runs) in runs_per_case.iter().enumerate() {
        if task - first < runs {
            return Some((case, task - first));
        }
        first += runs;
    }
    None
}

/// `clump paper TARGET --task I`: run I of the target (in the task order), into its usual
/// directory; a finished run of the same plan is kept. No analysis, no report.
pub fn run_task(args: &PaperArgs, target: &Target, task: u64) -> anyhow::Result<()> {
    let runs: Vec<u64> = target.cases.iter().map(|c| c.runs).collect();
    let total: u64 = runs.iter().sum();
    let (c, index) = task_of(&runs, task).ok_or_else(|| {
        usage(format!(
            "--task {task} is out of range: {} has {total} runs at the {} scale{}, tasks 0 to {}",
            target.name,
            args.scale,
            args.runs
                .map_or(String::new(), |k| format!(" with --runs {k}")),
            total - 1
        ))
    })?;
    let case = &target.cases[c];
    let dir = out_dir(args).join("runs").join(&case.slug);
    if !args.quiet {
        eprintln!(
            "task {task} of {total}: {}, run {index} of {}, into {}",
            case.label,
            case.runs,
            run_dir(&dir, index).display()
        );
    }
    let progress = Progress::new(1, args.quiet);
    // `run_ensemble` also writes the case's ensemble.csv over this one run; the report job
    // writes it again over all of them.
    let result = run_ensemble(
        &case.plan,
        &dir,
        index..index + 1,
        Existing::Reuse,
        None,
        &progress,
    );
    progress.finish();
    result.with_context(|| format!("{}: {}, run {index}", target.name, case.label))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tasks_count_the_runs_of_each_case_in_order() {
        let runs = [3, 1, 2];
        let all: Vec<_> = (0..6).map(|t| task_of(&runs, t).unwrap()).collect();
        assert_eq!(all, [(0, 0), (0, 1), (0, 2), (1, 0), (2, 0), (2, 1)]);
        assert_eq!(task_of(&runs, 6), None);
        assert_eq!(task_of(&runs, u64::MAX), None);
        assert_eq!(task_of(&[], 0), None);
    }
}
