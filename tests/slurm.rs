//! `clump paper TARGET --slurm DIR` and `--task I`: the job scripts name absolute paths and
//! are valid shell, and the array's tasks, run one by one, give the same runs and report as
//! `clump paper` run in one process.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::{clump, scratch_dir, stderr};

/// Two systems of a few thousand particles, five runs in all: well under a second of work.
const TINY: &str = r#"
title = "Tiny: a granular gas and an aggregating gas"
description = "Two small 2D systems, for the tests of the job array."
dim = 2

[scale.quick]
runs = 2

[scale.paper]
runs = 2

[[case]]
label = "GGM"
model = "ggm"
e = 0.8
phi = 0.3
scale.quick = { box = 80, t_end = 1000 }
scale.paper = { box = 80, t_end = 1000 }

[[case]]
label = "BAM"
model = "bam"
phi = 0.2
scale.quick = { n = 2000, t_end = 1e8, runs = 3 }
scale.paper = { n = 2000, t_end = 1e8, runs = 3 }
"#;

/// The seed every command here passes (not the default, so that it is seen to travel).
const SEED: &str = "5";

fn text(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn succeeded(output: &Output, what: &str) {
    assert!(
        output.status.success(),
        "{what} failed ({}):\n{}\n{}",
        output.status,
        stdout(output),
        stderr(output)
    );
}

/// Writes the tiny target into `dir` and returns its path.
fn tiny_target(dir: &Path) -> PathBuf {
    let path = dir.join("tiny.toml");
    std::fs::write(&path, TINY).unwrap();
    path
}

/// `clump paper TARGET --out OUT --seed SEED` plus `extra`.
fn paper(target: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "paper",
        target.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--seed",
        SEED,
    ];
    args.extend_from_slice(extra);
    clump(&args)
}

/// Every run directory under `OUT/runs`, as `case/run-NNN`, with its time series.
fn runs(out: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut found = BTreeMap::new();
    for case in std::fs::read_dir(out.join("runs")).unwrap() {
        let case = case.unwrap().path();
        for run in std::fs::read_dir(&case).unwrap() {
            let run = run.unwrap().path();
            if !run.is_dir()
                || !run
                    .file_name()
                    .unwrap()
                    .to_str()
                    .unwrap()
                    .starts_with("run-")
            {
                continue;
            }
            let summary: serde_json::Value =
                serde_json::from_str(&text(&run.join("summary.json"))).unwrap();
            assert_ne!(
                summary["stopped_early"],
                "interrupted",
                "{} did not finish",
                run.display()
            );
            let name = format!(
                "{}/{}",
                case.file_name().unwrap().to_str().unwrap(),
                run.file_name().unwrap().to_str().unwrap()
            );
            found.insert(name, std::fs::read(run.join("timeseries.csv")).unwrap());
        }
    }
    found
}

/// The report `OUT/tiny.md` as it would read with `OUT` at `as_if`, without its line on how
/// it was made (the command line and the wall time).
fn report(out: &Path, as_if: &Path) -> String {
    text(&out.join("tiny.md"))
        .replace(out.to_str().unwrap(), as_if.to_str().unwrap())
        .lines()
        .filter(|l| !l.starts_with("Made by "))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The runs and report in `out` are exactly those of a local `clump paper` into `local`: five
/// finished runs with byte-identical time series, and the same report.
fn same_as_local(out: &Path, local: &Path) {
    let (ours, theirs) = (runs(out), runs(local));
    assert_eq!(
        ours.keys().collect::<Vec<_>>(),
        theirs.keys().collect::<Vec<_>>(),
        "the same run directories"
    );
    assert_eq!(ours.len(), 5, "2 + 3 runs: {:?}", ours.keys());
    for (run, series) in &ours {
        assert!(series == &theirs[run], "{run}: timeseries.csv differs");
    }
    let (a, b) = (report(out, local), report(local, local));
    assert!(
        a.contains("| GGM | GGM | 2 |") && a.contains("| BAM | BAM | 2 |"),
        "{a}"
    );
    assert_eq!(a, b, "the report differs from the local one");
}

#[test]
fn conflicting_flags_and_bad_tasks_are_refused_in_one_sentence() {
    let dir = scratch_dir("refused");
    let target = tiny_target(&dir);
    let out = dir.join("out");
    let jobs = dir.join("jobs");
    let jobs = jobs.to_str().unwrap();
    for (extra, wanted) in [
        (vec!["--slurm", jobs, "--task", "0"], "--slurm and --task"),
        (vec!["--slurm", jobs, "--dry-run"], "--slurm and --dry-run"),
        (vec!["--task", "0", "--dry-run"], "--task and --dry-run"),
        (
            vec!["--task", "5"],
            "--task 5 is out of range: tiny has 5 runs",
        ),
        (
            vec!["--slurm", &format!("{jobs}/a b")],
            "contains a space, quote, backslash, % or #",
        ),
    ] {
        let output = paper(&target, &out, &extra);
        let message = stderr(&output);
        assert_eq!(output.status.code(), Some(2), "{extra:?}: {message}");
        assert_eq!(message.trim().lines().count(), 1, "one sentence: {message}");
        assert!(message.contains(wanted), "{extra:?}: {message}");
    }
    assert!(
        !out.exists() && !Path::new(jobs).exists(),
        "nothing written"
    );
}

#[test]
fn the_tasks_run_one_by_one_then_the_report_reuses_them() {
    let dir = scratch_dir("tasks");
    let target = tiny_target(&dir);
    let (out, local) = (dir.join("out"), dir.join("local"));
    // Task 3 is the BAM's run 1: it alone is run, and no report is written.
    let output = paper(&target, &out, &["--task", "3"]);
    succeeded(&output, "--task 3");
    let bam = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect::<Vec<_>>();
    assert_eq!(bam.len(), 1, "{bam:?}");
    assert!(
        bam[0]
            .file_name()
            .unwrap()
            .to_str()
            .unwrap()
            .starts_with("bam-")
    );
    assert!(bam[0].join("run-001/timeseries.csv").is_file());
    assert!(!bam[0].join("run-000").exists() && !bam[0].join("run-002").exists());
    assert!(!out.join("tiny.md").exists() && !out.join("tiny").exists());
    // Again: the finished run is kept.
    let output = paper(&target, &out, &["--task", "3"]);
    succeeded(&output, "--task 3 again");
    assert!(
        stderr(&output).contains("already done, kept"),
        "{}",
        stderr(&output)
    );
    for task in ["0", "1", "2", "4"] {
        succeeded(&paper(&target, &out, &["--task", task]), task);
    }
    let output = paper(&target, &out, &[]);
    succeeded(&output, "the report");
    assert_eq!(stderr(&output).matches("already done, kept").count(), 5);
    succeeded(&paper(&target, &local, &["--quiet"]), "the local run");
    same_as_local(&out, &local);
}

#[test]
fn the_scripts_name_absolute_paths_and_are_valid_shell() {
    let dir = scratch_dir("scripts");
    tiny_target(&dir);
    // Relative paths, from the scratch folder: the scripts must not depend on where they run.
    let output = common::command()
        .args([
            "paper",
            "tiny.toml",
            "--slurm",
            "jobs",
            "--out",
            "out",
            "--runs",
            "2",
        ])
        .current_dir(&dir)
        .output()
        .unwrap();
    succeeded(&output, "--slurm");
    let jobs = dir.join("jobs");
    let exe = std::fs::canonicalize(env!("CARGO_BIN_EXE_clump")).unwrap();
    let (exe, target, out) = (
        exe.to_str().unwrap(),
        dir.join("tiny.toml"),
        dir.join("out"),
    );
    let printed = stdout(&output);
    for file in ["runs.sbatch", "report.sbatch", "submit.sh"] {
        assert!(
            printed.contains(&format!("wrote {}: ", jobs.join(file).display())),
            "{printed}"
        );
        let check = Command::new("bash")
            .arg("-n")
            .arg(jobs.join(file))
            .output()
            .unwrap();
        succeeded(&check, &format!("bash -n {file}"));
    }
    assert!(
        printed.ends_with(&format!(
            "submit with: bash {}\n",
            jobs.join("submit.sh").display()
        )),
        "{printed}"
    );
    assert!(jobs.join("logs").is_dir());
    let command = format!(
        "exec {exe} paper {} --scale quick --out {} --seed 1 --runs 2",
        target.display(),
        out.display()
    );
    let runs = text(&jobs.join("runs.sbatch"));
    assert!(runs.contains("\n#SBATCH --array=0-3\n"), "{runs}");
    assert!(
        runs.contains(&format!("\n{command} --task \"$SLURM_ARRAY_TASK_ID\"\n")),
        "{runs}"
    );
    assert!(
        text(&jobs.join("report.sbatch")).ends_with(&format!("\n{command}\n")),
        "report.sbatch"
    );
    assert!(!out.exists(), "nothing ran");
}
