//! `clump paper TARGET --slurm DIR`: a target's runs as a SLURM job array, and its report as a
//! job that waits for them.
//!
//! The runs of a target are numbered in one fixed order, the task order: the runs of its first
//! case (as the target file lists them) 0, 1, …, then those of the second case, and so on; task
//! I is run I − first of its case. `clump paper TARGET --task I` runs exactly that run into its
//! usual directory, `OUT/runs/<case>/run-NNN/`, and nothing else: the job array's tasks are
//! `clump run --run-offset`-style slices of one run each, and a finished run of the same plan is
//! kept, so resubmitting runs only what is missing. The report job then runs plain `clump paper`
//! over the same OUT, which finds every run finished and only analyses them.
//!
//! Everything that decides the scripts' text is a pure function of [`Batch`], so that it is
//! tested here without SLURM; `tests/slurm.rs` submits them to a real one.
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::PaperArgs;
use super::preset::{BUILTIN, Scale, Target};
use crate::cli::progress::Progress;
use crate::cli::render::snapshot_painter;
use crate::cli::usage;
use crate::run::{Existing, RunOptions, run_dir, run_ensemble};

/// The output directory of `clump paper` (`--out`, by default `out/paper-SCALE`).
pub fn out_dir(args: &PaperArgs) -> PathBuf {
    args.out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("out/paper-{}", args.scale)))
}

/// Refuses the combinations of `--slurm`, `--task` and `--dry-run` that mean nothing, in one
/// sentence each.
pub fn check_flags(args: &PaperArgs) -> anyhow::Result<()> {
    match (&args.slurm, args.task, args.dry_run) {
        (Some(_), Some(_), _) => Err(usage(
            "--slurm and --task cannot be combined: --slurm writes the job array whose tasks each run with --task, so give one of them",
        )),
        (Some(_), None, true) => Err(usage(
            "--slurm and --dry-run cannot be combined: --slurm runs nothing either, it only writes the job scripts, so give one of them",
        )),
        (None, Some(_), true) => Err(usage(
            "--task and --dry-run cannot be combined: --task runs one run, --dry-run runs nothing, so give one of them",
        )),
        _ => Ok(()),
    }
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
    // `run_ensemble` also writes the case's ensemble.csv over this one run (whole, by a
    // rename); the report job writes it again over all of them.
    let result = run_ensemble(
        &case.plan,
        &dir,
        index..index + 1,
        Existing::Reuse,
        RunOptions {
            painter: Some(snapshot_painter),
            ..RunOptions::default()
        },
        &progress,
    );
    progress.finish();
    result.with_context(|| format!("{}: {}, run {index}", target.name, case.label))?;
    Ok(())
}

/// One case as the scripts list it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CaseRuns {
    pub label: String,
    pub slug: String,
    pub runs: u64,
}

/// Everything the three files say: absolute paths, the flags every job passes on, the cases.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Batch {
    /// The clump binary that wrote the scripts, which every job runs.
    pub exe: String,
    /// A built-in target's name, or the absolute path of a target file.
    pub target: String,
    /// The target's name: the report is `OUT/<name>.md`.
    pub name: String,
    pub scale: Scale,
    pub out: String,
    pub runs: Option<u64>,
    pub seed: u64,
    pub quiet: bool,
    /// Where the scripts and `logs/` go.
    pub dir: String,
    pub cases: Vec<CaseRuns>,
}

impl Batch {
    pub fn total_runs(&self) -> u64 {
        self.cases.iter().map(|c| c.runs).sum()
    }

    fn path(&self, file: &str) -> String {
        format!("{}/{file}", self.dir)
    }

    /// `clump paper TARGET …` with every flag explicit, shell-quoted; the job array's tasks
    /// add `--task`.
    pub fn paper_command(&self) -> String {
        format!("{} {}", sh_quote(&self.exe), self.paper_arguments())
    }

    /// The arguments of [`Self::paper_command`], from `paper` on.
    fn paper_arguments(&self) -> String {
        let mut cmd = format!(
            "paper {} --scale {} --out {} --seed {}",
            sh_quote(&self.target),
            self.scale,
            sh_quote(&self.out),
            self.seed
        );
        if let Some(k) = self.runs {
            write!(cmd, " --runs {k}").unwrap();
        }
        if self.quiet {
            cmd.push_str(" --quiet");
        }
        cmd
    }

    /// The job name's stem: `clump-<target>`, in characters any scheduler takes.
    fn job_name(&self) -> String {
        let name: String = self
            .name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "._-".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        format!("clump-{name}")
    }

    fn header(&self, what: &str) -> String {
        format!(
            "#!/bin/bash\n# {what}\n# Written by clump {}: `clump {} --slurm {}`; write it again\n# so after changing the target, the scale, --runs or --seed.\n",
            env!("CARGO_PKG_VERSION"),
            self.paper_arguments(),
            sh_quote(&self.dir)
        )
    }

    /// `runs.sbatch`: one array task per run, in the task order.
    pub fn runs_sbatch(&self) -> String {
        let n = self.total_runs();
        let mut s = self.header(&format!(
            "The {n} runs of {} as a SLURM job array, one task per run.",
            self.name
        ));
        s.push_str(
            "#\n# Task I runs `clump paper ... --task I`: run I of the target, counting the runs of\n\
             # its cases in order, into OUT/runs/<case>/run-NNN/ (a finished run of the same plan\n\
             # is kept). The tasks:\n",
        );
        let mut first = 0;
        for case in &self.cases {
            let (tasks, runs) = if case.runs == 1 {
                (format!("task  {first}"), "run 0".to_string())
            } else {
                (
                    format!("tasks {first}-{}", first + case.runs - 1),
                    format!("runs 0-{}", case.runs - 1),
                )
            };
            writeln!(
                s,
                "#   {tasks}: {}, {runs} in {}/runs/{}/",
                case.label, self.out, case.slug
            )
            .unwrap();
            first += case.runs;
        }
        write!(
            s,
            "#\n\
             #SBATCH --job-name={}-runs\n\
             #SBATCH --array=0-{}\n\
             #SBATCH --ntasks=1\n\
             #SBATCH --cpus-per-task=1\n\
             #SBATCH --output={}/%A_%a.out\n\
             #\n\
             # The engine is single-threaded: one core per run. Site options go here (or on the\n\
             # command line of submit.sh, which passes its arguments to sbatch), e.g.\n\
             #   #SBATCH --partition=NAME\n\
             #   #SBATCH --account=NAME\n\
             #   #SBATCH --time=HH:MM:SS    the longest run with a margin: see wall_seconds in\n\
             #                              a run's summary.json from a smaller scale\n\
             #   #SBATCH --array=0-{}%50    at most 50 tasks at a time\n\
             \n\
             set -euo pipefail\n\
             : \"${{SLURM_ARRAY_TASK_ID:?runs.sbatch is a job array: submit it with sbatch, or with submit.sh}}\"\n\
             exec {} --task \"$SLURM_ARRAY_TASK_ID\"\n",
            self.job_name(),
            n - 1,
            self.path("logs"),
            n - 1,
            self.paper_command()
        )
        .unwrap();
        s
    }

    /// `report.sbatch`: plain `clump paper` over the same OUT, after the runs.
    pub fn report_sbatch(&self) -> String {
        let mut s = self.header(&format!(
            "The report of {}: {}/{}.md, from the runs of runs.sbatch.",
            self.name, self.out, self.name
        ));
        write!(
            s,
            "#\n\
             # It runs the same `clump paper` without --task. submit.sh starts it only once every\n\
             # task of runs.sbatch has succeeded, so it finds every run finished, keeps them and\n\
             # only analyses them (a missing run it would run itself, on this job's cores).\n\
             #\n\
             #SBATCH --job-name={}-report\n\
             #SBATCH --ntasks=1\n\
             #SBATCH --cpus-per-task=1\n\
             #SBATCH --output={}/report-%j.out\n\
             #\n\
             # Site options go here as in runs.sbatch (--partition, --account, --time).\n\
             \n\
             set -euo pipefail\n\
             exec {}\n",
            self.job_name(),
            self.path("logs"),
            self.paper_command()
        )
        .unwrap();
        s
    }

    /// `submit.sh`: submits the array, then the report with a dependency on all its tasks.
    pub fn submit_sh(&self) -> String {
        let mut s = self.header(&format!(
            "Submits the runs of {} (runs.sbatch) and their report (report.sbatch).",
            self.name
        ));
        write!(
            s,
            "#\n\
             # The report waits for every task of the array to succeed (afterok). Arguments are\n\
             # passed to both sbatch calls: bash submit.sh --partition=NAME --account=NAME\n\
             set -euo pipefail\n\
             mkdir -p {logs}\n\
             # --parsable prints the job id, followed by ;CLUSTER on a multi-cluster site.\n\
             runs=$(sbatch --parsable \"$@\" {runs})\n\
             runs=${{runs%%;*}}\n\
             report=$(sbatch --parsable \"$@\" --dependency=afterok:\"$runs\" {report})\n\
             report=${{report%%;*}}\n\
             echo \"runs: job array $runs ({n} tasks), logs in {logs_text}/\"\n\
             echo \"report: job $report, after every task of $runs has succeeded; it writes {md}\"\n",
            logs = sh_quote(&self.path("logs")),
            runs = sh_quote(&self.path("runs.sbatch")),
            report = sh_quote(&self.path("report.sbatch")),
            n = self.total_runs(),
            logs_text = echo_text(&self.path("logs")),
            md = echo_text(&format!("{}/{}.md", self.out, self.name)),
        )
        .unwrap();
        s
    }
}

/// `s` as one word for the shell: as it is where that is safe, else in single quotes.
pub fn sh_quote(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@".contains(c));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// `s` inside a double-quoted `echo` argument, as written.
fn echo_text(s: &str) -> String {
    s.chars()
        .flat_map(|c| match c {
            '"' | '\\' | '$' | '`' => vec!['\\', c],
            c => vec![c],
        })
        .collect()
}

/// A path as absolute (against the working directory) and UTF-8, for the scripts.
fn absolute(path: &Path, what: &str) -> anyhow::Result<String> {
    let abs = std::path::absolute(path).map_err(|e| {
        usage(format!(
            "{what} {} has no absolute path: {e}",
            path.display()
        ))
    })?;
    abs.to_str().map(str::to_string).ok_or_else(|| {
        usage(format!(
            "{what} {} is not valid UTF-8, which the job scripts cannot hold; choose another path",
            abs.display()
        ))
    })
}

/// The batch that `clump paper … --slurm DIR` writes.
pub fn batch(args: &PaperArgs, target: &Target, dir: &Path) -> anyhow::Result<Batch> {
    let dir = absolute(dir, "--slurm")?;
    // An #SBATCH line is not a shell line: its --output path cannot be quoted portably, and %
    // would be a file-name pattern.
    if dir
        .chars()
        .any(|c| c.is_whitespace() || "\"'\\%#".contains(c))
    {
        return Err(usage(format!(
            "--slurm {dir} contains a space, quote, backslash, % or #, which the #SBATCH --output line cannot hold; choose another directory"
        )));
    }
    let exe = std::env::current_exe().context("cannot find the path of the clump binary")?;
    let builtin = BUILTIN.iter().any(|(n, _)| *n == args.target);
    Ok(Batch {
        exe: absolute(&exe, "the clump binary")?,
        target: if builtin {
            args.target.clone()
        } else {
            absolute(Path::new(&args.target), "the target file")?
        },
        name: target.name.clone(),
        scale: args.scale,
        out: absolute(&out_dir(args), "--out")?,
        runs: args.runs,
        seed: args.seed,
        quiet: args.quiet,
        dir,
        cases: target
            .cases
            .iter()
            .map(|c| CaseRuns {
                label: c.label.clone(),
                slug: c.slug.clone(),
                runs: c.runs,
            })
            .collect(),
    })
}

/// `clump paper TARGET --slurm DIR`: writes runs.sbatch, report.sbatch and submit.sh (and
/// an empty DIR/logs) and says how to submit them. Nothing runs.
pub fn write(args: &PaperArgs, target: &Target, dir: &Path) -> anyhow::Result<()> {
    let batch = batch(args, target, dir)?;
    let logs = batch.path("logs");
    std::fs::create_dir_all(&logs)
        .map_err(|e| usage(format!("--slurm {} cannot be created: {e}", batch.dir)))?;
    let files = [
        (
            "runs.sbatch",
            batch.runs_sbatch(),
            format!(
                "the job array, one task per run ({} tasks)",
                batch.total_runs()
            ),
        ),
        (
            "report.sbatch",
            batch.report_sbatch(),
            format!(
                "the report job, which writes {}/{}.md",
                batch.out, batch.name
            ),
        ),
        (
            "submit.sh",
            batch.submit_sh(),
            "submits both, the report to start once every run has succeeded".to_string(),
        ),
    ];
    for (file, text, what) in files {
        let path = batch.path(file);
        std::fs::write(&path, text).with_context(|| format!("cannot write {path}"))?;
        println!("wrote {path}: {what}");
    }
    println!("submit with: bash {}", sh_quote(&batch.path("submit.sh")));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn batch() -> Batch {
        Batch {
            exe: "/opt/clump/bin/clump".into(),
            target: "/home/me/my targets/tiny.toml".into(),
            name: "tiny".into(),
            scale: Scale::Quick,
            out: "/scratch/out".into(),
            runs: None,
            seed: 7,
            quiet: false,
            dir: "/scratch/jobs".into(),
            cases: vec![
                CaseRuns {
                    label: "d = 2".into(),
                    slug: "ggm-2d-a".into(),
                    runs: 3,
                },
                CaseRuns {
                    label: "bam".into(),
                    slug: "bam-2d-b".into(),
                    runs: 1,
                },
                CaseRuns {
                    label: "last".into(),
                    slug: "bam-2d-c".into(),
                    runs: 2,
                },
            ],
        }
    }

    #[test]
    fn tasks_count_the_runs_of_each_case_in_order() {
        let runs = [3, 1, 2];
        let all: Vec<_> = (0..6).map(|t| task_of(&runs, t).unwrap()).collect();
        assert_eq!(all, [(0, 0), (0, 1), (0, 2), (1, 0), (2, 0), (2, 1)]);
        assert_eq!(task_of(&runs, 6), None);
        assert_eq!(task_of(&runs, u64::MAX), None);
        assert_eq!(task_of(&[], 0), None);
    }

    #[test]
    fn the_array_has_one_task_per_run_and_each_runs_its_task() {
        let s = batch().runs_sbatch();
        assert!(s.starts_with("#!/bin/bash\n"));
        for line in [
            "#SBATCH --job-name=clump-tiny-runs",
            "#SBATCH --array=0-5",
            "#SBATCH --cpus-per-task=1",
            "#SBATCH --output=/scratch/jobs/logs/%A_%a.out",
            "#   tasks 0-2: d = 2, runs 0-2 in /scratch/out/runs/ggm-2d-a/",
            "#   task  3: bam, run 0 in /scratch/out/runs/bam-2d-b/",
            "#   tasks 4-5: last, runs 0-1 in /scratch/out/runs/bam-2d-c/",
            "exec /opt/clump/bin/clump paper '/home/me/my targets/tiny.toml' --scale quick \
             --out /scratch/out --seed 7 --task \"$SLURM_ARRAY_TASK_ID\"",
        ] {
            assert!(s.lines().any(|l| l == line), "{line:?} missing from:\n{s}");
        }
        // sbatch reads #SBATCH lines only up to the first command; the examples are comments.
        let first_command = s
            .lines()
            .position(|l| !l.is_empty() && !l.starts_with('#'))
            .unwrap();
        let directives: Vec<usize> = s
            .lines()
            .enumerate()
            .filter(|(_, l)| l.starts_with("#SBATCH"))
            .map(|(i, _)| i)
            .collect();
        assert_eq!(directives.len(), 5);
        assert!(directives.iter().all(|&i| i < first_command));
        assert!(!s.contains("--time=") || s.contains("#   #SBATCH --time="));
    }

    #[test]
    fn the_report_runs_the_same_command_without_a_task() {
        let mut b = batch();
        b.runs = Some(2);
        b.quiet = true;
        b.target = "fig11".into();
        let s = b.report_sbatch();
        assert!(
            s.contains("\n#SBATCH --job-name=clump-tiny-report\n"),
            "{s}"
        );
        assert!(s.contains("\n#SBATCH --output=/scratch/jobs/logs/report-%j.out\n"));
        assert!(s.ends_with(
            "\nexec /opt/clump/bin/clump paper fig11 --scale quick --out /scratch/out --seed 7 \
             --runs 2 --quiet\n"
        ));
        let commands = s
            .lines()
            .filter(|l| !l.starts_with('#') || l.starts_with("#SBATCH"));
        assert!(commands.clone().all(|l| !l.contains("--task")), "{s}");
        assert!(commands.clone().all(|l| !l.contains("--array")), "{s}");
        assert!(b.runs_sbatch().contains(" --runs 2 --quiet --task "));
    }

    #[test]
    fn submit_chains_the_report_on_the_array() {
        let s = batch().submit_sh();
        assert!(s.contains("\nruns=$(sbatch --parsable \"$@\" /scratch/jobs/runs.sbatch)\n"));
        assert!(s.contains(
            "\nreport=$(sbatch --parsable \"$@\" --dependency=afterok:\"$runs\" \
             /scratch/jobs/report.sbatch)\n"
        ));
        assert!(s.contains("\nmkdir -p /scratch/jobs/logs\n"));
        assert!(s.contains("echo \"runs: job array $runs (6 tasks)"));
        assert!(s.contains("it writes /scratch/out/tiny.md\"\n"));
    }

    #[test]
    fn paths_are_quoted_for_the_shell() {
        assert_eq!(sh_quote("/a/b-c_d.e"), "/a/b-c_d.e");
        assert_eq!(sh_quote("/a b"), "'/a b'");
        assert_eq!(sh_quote("it's"), r"'it'\''s'");
        assert_eq!(sh_quote("$HOME"), "'$HOME'");
        assert_eq!(sh_quote(""), "''");
        assert_eq!(echo_text("a\"$b`\\"), "a\\\"\\$b\\`\\\\");
        let mut b = batch();
        b.name = "my target".into();
        assert!(
            b.runs_sbatch()
                .contains("--job-name=clump-my_target-runs\n")
        );
    }

    #[test]
    fn the_scripts_are_valid_shell() {
        let mut b = batch();
        b.out = "/o/it's \"here\" $x".into();
        for (name, text) in [
            ("runs", b.runs_sbatch()),
            ("report", b.report_sbatch()),
            ("submit", b.submit_sh()),
        ] {
            let Ok(o) = std::process::Command::new("bash")
                .args(["-n", "-c", &text])
                .output()
            else {
                return; // no bash here: the integration test runs the scripts
            };
            assert!(
                o.status.success(),
                "{name}: {}\n{text}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
    }
}
