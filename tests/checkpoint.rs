//! Checkpoints: a run killed at any instant, or stopped by a signal, continues from its last
//! checkpoint and produces the same time series, byte for byte, as the run that never stopped.

mod common;

use std::path::Path;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use common::{LONG_GGM, command, scratch, signal_once_written, stderr};

const GGM: &[&str] = LONG_GGM;
const BAM: &[&str] = &[
    "--model", "bam", "--dim", "3", "--phi", "0.2", "--n", "30000", "--t-end", "1000",
];

fn start(args: &[&str]) -> Child {
    command()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("clump starts")
}

fn run_args<'a>(system: &[&'a str], out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["run", "--quiet", "--out", out.to_str().unwrap()];
    args.extend_from_slice(system);
    args.extend_from_slice(extra);
    args
}

fn uninterrupted(system: &[&str], name: &str) -> Vec<u8> {
    let out = scratch(name);
    let status = start(&run_args(system, &out, &["--checkpoint-every", "1e9"]))
        .wait()
        .unwrap();
    assert!(status.success());
    std::fs::read(out.join("timeseries.csv")).unwrap()
}

/// Waits until the run has written a checkpoint, then a little more.
fn wait_for_checkpoint(child: &mut Child, out: &Path, extra: Duration) -> bool {
    let started = Instant::now();
    while !out.join("checkpoint.bin").exists() {
        if child.try_wait().unwrap().is_some() || started.elapsed() > Duration::from_secs(60) {
            return false;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(extra);
    child.try_wait().unwrap().is_none()
}

/// `clump run --resume OUT`, checkpointing at every look at the clock.
fn resume_args(out: &Path) -> [&str; 6] {
    [
        "run",
        "--quiet",
        "--checkpoint-every",
        "0",
        "--resume",
        out.to_str().unwrap(),
    ]
}

fn resume(out: &Path) -> std::process::Output {
    start(&resume_args(out)).wait_with_output().unwrap()
}

#[test]
fn a_killed_run_resumes_to_the_same_bytes() {
    for (name, system) in [("ggm", GGM), ("bam", BAM)] {
        let reference = uninterrupted(system, &format!("{name}-ref"));
        let out = scratch(&format!("{name}-killed"));
        // Kill at several instants: SIGKILL gives the program no chance to tidy up.
        let mut child = start(&run_args(system, &out, &["--checkpoint-every", "0"]));
        let mut kills = 0;
        for delay in [50, 200] {
            if !wait_for_checkpoint(&mut child, &out, Duration::from_millis(delay)) {
                break;
            }
            child.kill().unwrap();
            child.wait().unwrap();
            kills += 1;
            child = start(&resume_args(&out));
        }
        let finished = child.wait_with_output().unwrap();
        assert!(finished.status.success(), "{name}: {}", stderr(&finished));
        assert!(
            kills > 0,
            "{name}: the run ended before it could be killed; make it longer"
        );
        let resumed = std::fs::read(out.join("timeseries.csv")).unwrap();
        assert!(
            resumed == reference,
            "{name}: resumed time series differs after {kills} kills"
        );
    }
}

/// Stops a run with signal `name` (as `kill -NAME`) once it is under way, and checks what a
/// user meets: exit status 130, a message naming the command that resumes, the rows so far
/// flushed whole, and a resume that ends with the time series of the run never stopped.
fn a_signal_stops_the_run_cleanly(name: &str) {
    let reference = uninterrupted(GGM, &format!("{name}-ref"));
    let out = scratch(&format!("{name}-stopped"));
    let mut child = start(&run_args(GGM, &out, &["--checkpoint-every", "1e9"]));
    // Not before the handler is installed: the signal would kill the process outright.
    let series = out.join("timeseries.csv");
    signal_once_written(&mut child, &series, Duration::from_millis(200), name);
    let output = child.wait_with_output().unwrap();
    let message = stderr(&output);
    if output.status.success() {
        panic!("the run finished before SIG{name} arrived; make it longer");
    }
    assert_eq!(output.status.code(), Some(130), "SIG{name}: {message}");
    let resume_command = format!("clump run --resume {}", out.display());
    assert!(
        message.contains("interrupted at t = ") && message.contains(&resume_command),
        "SIG{name}: the message should say how to resume: {message}"
    );
    assert!(!message.contains("panicked"), "{message}");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("interrupted"), "{summary}");
    assert!(out.join("checkpoint.bin").is_file());
    // Flushed: whole rows, each as the uninterrupted run wrote it.
    let so_far = std::fs::read(out.join("timeseries.csv")).unwrap();
    assert!(so_far.ends_with(b"\n") && reference.starts_with(&so_far));
    let finished = resume(&out);
    assert!(finished.status.success(), "{}", stderr(&finished));
    assert!(
        std::fs::read(out.join("timeseries.csv")).unwrap() == reference,
        "SIG{name}: the resumed time series differs from the uninterrupted one"
    );
}

#[test]
fn sigterm_stops_cleanly_with_a_checkpoint_and_a_message() {
    a_signal_stops_the_run_cleanly("TERM");
}

#[test]
fn sigint_stops_cleanly_with_a_checkpoint_and_a_message() {
    a_signal_stops_the_run_cleanly("INT");
}

#[test]
fn damaged_or_foreign_checkpoints_are_refused() {
    let out = scratch("damaged");
    let mut child = start(&run_args(GGM, &out, &["--checkpoint-every", "0"]));
    assert!(wait_for_checkpoint(
        &mut child,
        &out,
        Duration::from_millis(50)
    ));
    child.kill().unwrap();
    child.wait().unwrap();
    let path = out.join("checkpoint.bin");
    let good = std::fs::read(&path).unwrap();
    let mut cases: Vec<(Vec<u8>, &str)> = vec![];
    let mut flipped = good.clone();
    let middle = flipped.len() / 2;
    flipped[middle] ^= 0x10;
    cases.push((flipped, "damaged"));
    cases.push((good[..good.len() / 3].to_vec(), "damaged"));
    cases.push((
        b"not a checkpoint at all".to_vec(),
        "not a clump checkpoint",
    ));
    let mut other_version = good.clone();
    other_version[8] = 77;
    cases.push((other_version, "written by clump"));
    for (bytes, expected) in cases {
        std::fs::write(&path, &bytes).unwrap();
        let result = resume(&out);
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.contains(expected),
            "expected '{expected}' in: {stderr}"
        );
    }
    std::fs::remove_file(&path).unwrap();
    let result = resume(&out);
    assert_eq!(result.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&result.stderr).contains("no checkpoint.bin"));
}
