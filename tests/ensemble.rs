//! `clump run --runs K [--run-offset J]`: ensembles of independent seeds.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::Duration;

use common::{LONG_GGM, clump, command, scratch, signal_once_written, stderr};

/// A small 2D aggregation run (seed 7 unless `extra` gives one) that merges most of its
/// particles.
fn run(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run", "--model", "bam", "--dim", "2", "--phi", "0.2", "--n", "3000", "--t-end", "50",
        "--out",
    ];
    if !extra.contains(&"--seed") {
        args.extend(["--seed", "7"]);
    }
    args.insert(
        args.iter().position(|a| *a == "--out").unwrap() + 1,
        out.to_str().unwrap(),
    );
    args.extend_from_slice(extra);
    clump(&args)
}

fn ok(output: &Output) {
    assert!(
        output.status.success(),
        "clump failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
}

fn bytes(path: PathBuf) -> Vec<u8> {
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&bytes(dir.join("summary.json"))).unwrap()
}

#[test]
fn ensemble_members_are_the_single_runs_of_their_seeds() {
    let (ens, single, next) = (scratch("members"), scratch("single"), scratch("single-8"));
    let output = run(&ens, &["--runs", "2"]);
    ok(&output);
    ok(&run(&single, &["--quiet"]));
    ok(&run(&next, &["--quiet", "--seed", "8"]));
    assert_eq!(
        bytes(ens.join("run-000/timeseries.csv")),
        bytes(single.join("timeseries.csv"))
    );
    assert_eq!(
        bytes(ens.join("run-001/timeseries.csv")),
        bytes(next.join("timeseries.csv"))
    );
    let s = summary(&ens.join("run-001"));
    assert_eq!(s["run_index"], 1);
    assert_eq!(s["seed"], 8);
    assert!(
        summary(&single).get("run_index").is_none(),
        "a single run has no run index"
    );
    // Not a terminal: one progress line per finished run.
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(stderr.matches(": seed ").count(), 2, "{stderr}");
}

#[test]
fn a_slice_reproduces_its_members_and_the_ensemble_has_errors() {
    let (whole, slice) = (scratch("whole"), scratch("slice"));
    ok(&run(&whole, &["--runs", "3", "--quiet"]));
    ok(&run(
        &slice,
        &["--runs", "1", "--run-offset", "2", "--quiet"],
    ));
    assert_eq!(
        bytes(whole.join("run-002/timeseries.csv")),
        bytes(slice.join("run-002/timeseries.csv"))
    );
    assert!(!slice.join("run-000").exists());
    assert_eq!(summary(&slice.join("run-002"))["run_index"], 2);

    let csv = String::from_utf8(bytes(whole.join("ensemble.csv"))).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for column in [
        "t",
        "energy_ratio",
        "energy_ratio_err",
        "mean_mass_err",
        "runs",
    ] {
        assert!(
            header.contains(&column),
            "ensemble.csv lacks {column}: {header:?}"
        );
    }
    let runs = header.iter().position(|c| *c == "runs").unwrap();
    let err = header.iter().position(|c| *c == "mean_mass_err").unwrap();
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(last[runs], 3.0);
    assert!(
        last[err] > 0.0,
        "three different seeds differ at late times"
    );

    // A further slice may join the directory of the others.
    ok(&run(
        &slice,
        &["--runs", "1", "--run-offset", "0", "--quiet"],
    ));
    assert_eq!(
        bytes(whole.join("run-000/timeseries.csv")),
        bytes(slice.join("run-000/timeseries.csv"))
    );
}

#[test]
fn occupied_runs_and_bad_counts_are_refused() {
    let dir = scratch("occupied");
    ok(&run(&dir, &["--runs", "1", "--quiet"]));
    let again = run(&dir, &["--runs", "1", "--quiet"]);
    assert_eq!(again.status.code(), Some(2));
    let message = String::from_utf8_lossy(&again.stderr);
    assert!(
        message.contains("run-000") && message.contains("--force"),
        "{message}"
    );
    ok(&run(&dir, &["--runs", "1", "--quiet", "--force"]));

    for bad in [&["--runs", "0"][..], &["--run-offset", "1"][..]] {
        let output = run(&scratch("bad"), bad);
        assert_eq!(output.status.code(), Some(2), "{bad:?}");
    }
}

#[test]
fn a_member_resumed_by_hand_keeps_its_run_index() {
    let long_run = |seed: &'static str, out: &Path, extra: &[&'static str]| {
        let mut args = vec![
            "run",
            "--quiet",
            "--checkpoint-every",
            "1e9",
            "--seed",
            seed,
        ];
        args.extend_from_slice(LONG_GGM);
        args.extend_from_slice(extra);
        let mut args: Vec<String> = args.into_iter().map(String::from).collect();
        args.extend(["--out".into(), out.to_str().unwrap().into()]);
        args
    };
    let single = scratch("resume-single");
    ok(&clump(&long_run("11", &single, &[])));

    // Member 4 of an ensemble (seed 7 + 4), stopped by SIGTERM part way.
    let dir = scratch("resume-member");
    let mut child = command()
        .args(long_run("7", &dir, &["--runs", "1", "--run-offset", "4"]))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let member = dir.join("run-004");
    let series = member.join("timeseries.csv");
    signal_once_written(&mut child, &series, Duration::from_millis(200), "TERM");
    let stopped = child.wait_with_output().unwrap();
    if stopped.status.success() {
        // Finished before the signal: resume from its last checkpoint as if it had been
        // killed just after it, before writing its summary.
        std::fs::remove_file(member.join("summary.json")).unwrap();
    } else {
        assert_eq!(stopped.status.code(), Some(130), "{}", stderr(&stopped));
        assert_eq!(summary(&member)["stopped_early"], "interrupted");
    }
    ok(&clump(&[
        "run",
        "--quiet",
        "--resume",
        member.to_str().unwrap(),
    ]));
    let s = summary(&member);
    assert_eq!(s["run_index"], 4, "{s}");
    assert_eq!(s["seed"], 11);
    assert_eq!(
        bytes(member.join("timeseries.csv")),
        bytes(single.join("timeseries.csv"))
    );
}
