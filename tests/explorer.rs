//! The explorer: its simulation thread and channels without a window, and the real window under
//! Xvfb with the software renderer, checked on the pixels of its own screenshot.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use clump::explorer::channel::triple_buffer;
use clump::explorer::limits::{self, MIN_CLUSTERS};
use clump::explorer::worker::{
    Command as SimCommand, Frame, MAX_LAG, Pause, Report, RunState, SPACETIME_DT0, SPACETIME_ROWS,
    Speed, Worker, WorkerOptions,
};
use clump::render::Palette;
use clump::run::preset::{self, Preset};
use clump::sim::{CollapseGuard, Model, SimConfig, SystemSize, VelocityDistribution};
use common::{command, scratch_dir};

fn gas(n: usize, seed: u64) -> SimConfig {
    SimConfig::new(
        Model::Ggm,
        2,
        0.2,
        SystemSize::Particles(n),
        0.9,
        CollapseGuard::default(),
        seed,
        VelocityDistribution::Gaussian,
    )
    .unwrap()
}

/// Takes frames until one satisfies `done`, or fails after `timeout`.
fn wait_frame(worker: &mut Worker, timeout: Duration, done: impl Fn(&Frame) -> bool) -> Frame {
    let start = Instant::now();
    loop {
        if let Some(frame) = worker.latest()
            && done(&frame)
        {
            return frame;
        }
        assert!(
            start.elapsed() < timeout,
            "no such frame within {timeout:?}"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Runs the worker until the simulation pauses itself at time `t`.
fn run_until_paused_at(worker: &mut Worker, t: f64, timeout: Duration) {
    worker.send(SimCommand::PauseAt(Some(t)));
    wait_frame(worker, timeout, |f| f.state.is_paused());
}

#[test]
fn the_publisher_never_waits_for_a_consumer_that_does_not_take() {
    let (mut publisher, mut subscriber) = triple_buffer();
    let start = Instant::now();
    for i in 0..1_000_000u64 {
        publisher.publish(vec![i; 4]);
    }
    assert!(start.elapsed() < Duration::from_secs(5));
    assert_eq!(
        subscriber.take(),
        Some(vec![999_999; 4]),
        "the newest value wins"
    );
    assert_eq!(subscriber.take(), None);
}

#[test]
fn the_simulation_runs_on_while_nobody_takes_frames_and_the_newest_one_wins() {
    let mut worker = Worker::spawn(gas(2000, 1), WorkerOptions::default()).unwrap();
    let first = wait_frame(&mut worker, Duration::from_secs(20), |f| {
        f.counters.collisions > 0
    });
    // A consumer that does not look for three seconds holds nothing up (the time leaves room
    // for a debug build on a loaded machine, where 500 ms made only a few hundred collisions).
    std::thread::sleep(Duration::from_secs(3));
    assert!(worker.send(SimCommand::Pause));
    let paused = wait_frame(&mut worker, Duration::from_secs(20), |f| {
        f.state.is_paused()
    });
    assert!(
        paused.counters.collisions > first.counters.collisions + 1000,
        "the simulation advanced from {} to {} collisions while unobserved",
        first.counters.collisions,
        paused.counters.collisions
    );
    // Paused, nothing newer is published; the frame taken was the last one made.
    std::thread::sleep(Duration::from_millis(100));
    assert!(worker.latest().is_none());
    assert!(worker.shutdown());
}

#[test]
fn commands_arrive_in_order() {
    let (a, b) = (gas(500, 2), gas(800, 3));
    let options = WorkerOptions {
        start_running: false,
        ..WorkerOptions::default()
    };
    let mut worker = Worker::spawn(gas(300, 1), options).unwrap();
    for command in [
        SimCommand::Run,
        SimCommand::Pause,
        SimCommand::Reset(Box::new(a.clone())),
        SimCommand::Step(0.1),
        SimCommand::Step(0.2),
        SimCommand::Reset(Box::new(b.clone())),
        SimCommand::Step(0.3),
    ] {
        assert!(worker.send(command));
    }
    // Only in this order does the run end as run 2 of system b, paused at exactly t = 0.3.
    let frame = wait_frame(&mut worker, Duration::from_secs(20), |f| {
        f.run == 2 && f.state.is_paused() && f.snapshot.time == 0.3
    });
    assert_eq!(frame.snapshot.len(), 800);
    let mut starts = Vec::new();
    while let Some(report) = worker.wait_report(Duration::from_millis(200)) {
        if let Report::Started { run, config } = report {
            starts.push((run, config));
        }
    }
    assert_eq!(
        starts,
        vec![(0, gas(300, 1)), (1, a), (2, b)],
        "the runs started in the order asked"
    );
    assert!(worker.shutdown());
}

#[test]
fn samples_follow_the_log_schedule_of_clump_run() {
    let mut worker = Worker::spawn(gas(1000, 4), WorkerOptions::default()).unwrap();
    run_until_paused_at(&mut worker, 1.0, Duration::from_secs(30));
    let scheduled: Vec<f64> = worker
        .reports()
        .filter_map(|r| match r {
            Report::Sample {
                row,
                scheduled: true,
                ..
            } => Some(row.t),
            _ => None,
        })
        .collect();
    // t_end = 1 is itself on the schedule (two decades from 0.01), so the lists agree whole.
    assert_eq!(scheduled, clump::observe::log_schedule(0.01, 1.0, 30));
    assert!(worker.shutdown());
}

#[test]
fn shutdown_is_prompt_while_the_simulation_runs_flat_out() {
    let mut worker = Worker::spawn(gas(20_000, 5), WorkerOptions::default()).unwrap();
    wait_frame(&mut worker, Duration::from_secs(30), |f| {
        f.counters.collisions > 0
    });
    let start = Instant::now();
    assert!(worker.shutdown(), "the thread ended without panicking");
    assert!(
        start.elapsed() < Duration::from_secs(2),
        "shutdown took {:?}",
        start.elapsed()
    );
}

// ---- finite size, pacing and the presets' ends ----

fn aggregation(dim: usize, phi: f64, n: usize) -> SimConfig {
    SimConfig::new(
        Model::Bam,
        dim,
        phi,
        SystemSize::Particles(n),
        1.0,
        CollapseGuard::default(),
        1,
        VelocityDistribution::Gaussian,
    )
    .unwrap()
}

/// The finite-size reports among the reports waiting.
fn finite_size_reports(worker: &Worker) -> Vec<limits::FiniteSize> {
    worker
        .reports()
        .filter_map(|r| match r {
            Report::FiniteSize { reached, .. } => Some(reached),
            _ => None,
        })
        .collect()
}

#[test]
fn an_aggregation_pauses_at_finite_size_with_the_reason_and_goes_on_when_asked() {
    // 2D φ = 0.1: even one sphere of all the mass is below half the box, so only the cluster
    // rule ends this run before a single sphere is left.
    let mut worker = Worker::spawn(aggregation(2, 0.1, 1000), WorkerOptions::default()).unwrap();
    let paused = wait_frame(&mut worker, Duration::from_secs(30), |f| {
        f.state != RunState::Running
    });
    let RunState::Paused(Pause::FiniteSize(reached)) = &paused.state else {
        panic!("paused for finite size, not {}", paused.state);
    };
    assert!(
        paused.measurements.n_particles < MIN_CLUSTERS as usize,
        "{} spheres left",
        paused.measurements.n_particles
    );
    assert_eq!(
        paused.snapshot.time, reached.time,
        "paused at the sample that met the rule"
    );
    assert!(
        reached.why.contains("fewer than 100 spheres"),
        "{}",
        reached.why
    );
    assert!(
        paused
            .state
            .to_string()
            .starts_with("paused: finite size reached at t = "),
        "{}",
        paused.state
    );
    assert_eq!(finite_size_reports(&worker), vec![reached.clone()]);
    // Asked to, it runs on past the limit without pausing for it again, to the last merger.
    worker.send(SimCommand::Run);
    let end = wait_frame(&mut worker, Duration::from_secs(30), |f| {
        matches!(f.state, RunState::Stopped(_))
    });
    assert_eq!(end.measurements.n_particles, 1);
    assert!(
        end.state
            .to_string()
            .contains("one sphere holds all the mass"),
        "{}",
        end.state
    );
    assert!(finite_size_reports(&worker).is_empty(), "reported once");
    assert!(worker.shutdown());
}

#[test]
fn the_engines_own_limit_stops_the_run_as_finite_size() {
    // 1D φ = 0.9 with 50 rods: too few for the cluster rule; a rod reaches half the box first.
    let mut worker = Worker::spawn(aggregation(1, 0.9, 50), WorkerOptions::default()).unwrap();
    let stopped = wait_frame(&mut worker, Duration::from_secs(30), |f| {
        f.state != RunState::Running
    });
    let RunState::Stopped(reason) = &stopped.state else {
        panic!("stopped, not {}", stopped.state);
    };
    assert!(reason.contains("finite size reached"), "{reason}");
    assert!(reason.contains(limits::ADVICE), "what to change: {reason}");
    let reports = finite_size_reports(&worker);
    assert_eq!(reports.len(), 1);
    assert!(
        reports[0].why.contains("half the box"),
        "{}",
        reports[0].why
    );
    assert!(worker.shutdown());
}

/// Runs a built-in preset's system flat out to its end and returns the last frame and whether
/// the finite-size rule was met on the way.
fn run_preset_to_its_end(name: &str, timeout: Duration) -> (Frame, bool) {
    let preset = Preset::load(name).unwrap();
    let t_end = preset.t_end.expect("every built-in preset has an end");
    let options = WorkerOptions {
        start_running: false,
        ..WorkerOptions::default()
    };
    let mut worker = Worker::spawn(preset.config().unwrap(), options).unwrap();
    worker.send(SimCommand::PauseAt(Some(t_end)));
    worker.send(SimCommand::Run);
    let frame = wait_frame(&mut worker, timeout, |f| {
        f.state != RunState::Running && f.state != RunState::Paused(Pause::Asked)
    });
    // A pause waits for every sample's cluster search, so its reports are all in.
    let reached = !finite_size_reports(&worker).is_empty();
    assert!(worker.shutdown());
    eprintln!(
        "{name}: t = {:.6e}, N = {}, {}",
        frame.measurements.time, frame.measurements.n_particles, frame.state
    );
    (frame, reached)
}

fn assert_ends_before_finite_size(names: &[&str], timeout: Duration) {
    for name in names {
        let t_end = Preset::load(name).unwrap().t_end.unwrap();
        let (frame, reached) = run_preset_to_its_end(name, timeout);
        assert_eq!(
            frame.state,
            RunState::Paused(Pause::At(t_end)),
            "{name} ends at its t-end"
        );
        assert!(!reached, "{name} met the finite-size rule before its end");
    }
}

/// The presets whose systems run to their end in seconds; the others take minutes (below).
const QUICK_PRESETS: &[&str] = &[
    "clustering",
    "fig1",
    "fig6",
    "haff",
    "maxwell",
    "aggregation-1d",
    "aggregation-2d",
    "aggregation-3d",
];
const SLOW_PRESETS: &[&str] = &["fig10", "ggm-1d", "ggm-2d"];

#[test]
fn every_quick_builtin_preset_ends_before_finite_size() {
    let all: Vec<&str> = preset::builtin_names().collect();
    for name in &all {
        assert!(
            QUICK_PRESETS.contains(name) || SLOW_PRESETS.contains(name),
            "{name} is in neither list"
        );
    }
    assert_ends_before_finite_size(QUICK_PRESETS, Duration::from_secs(120));
}

/// Minutes each on two cores: `cargo test --release --test explorer -- --ignored`.
#[test]
#[ignore]
fn every_slow_builtin_preset_ends_before_finite_size() {
    assert_ends_before_finite_size(SLOW_PRESETS, Duration::from_secs(3600));
}

#[test]
fn log_time_pacing_advances_by_the_decades_asked_per_second() {
    let (t_first, frame) = (0.01, 1.0 / 60.0);
    let speed = Speed::Log(0.5);
    // Frame by frame from t = 0: the time before t_first passes at once, then half a decade
    // per second: 10 s of frames from 0.01 to 10³.
    let mut t = 0.0;
    let mut times = vec![];
    for k in 1..=600 {
        t = speed.due(t, frame, t_first);
        if k % 120 == 0 {
            times.push(t);
        }
    }
    for (k, t) in times.iter().enumerate() {
        let decades = (t / t_first).log10();
        assert!(
            (decades - (k + 1) as f64).abs() < 1e-9,
            "after {} s: {decades} decades",
            2 * (k + 1)
        );
    }
    // The same time whether the clock counts frame by frame or from where it started.
    assert!((speed.due(0.0, 10.0, t_first) / t - 1.0).abs() < 1e-12);
    // Linear pacing adds time, and flat out is never held back.
    assert_eq!(Speed::Rate(3.0).due(1.0, 2.0, t_first), 7.0);
    assert_eq!(Speed::FlatOut.due(1.0, 0.0, t_first), f64::INFINITY);
}

#[test]
fn paced_time_runs_at_most_a_quarter_second_ahead_of_the_engine() {
    let speed = Speed::Log(1.0);
    // The engine keeps up: the clock is not held back.
    let (due, held) = speed.target(1.0, 0.1, 1.2, 0.01);
    assert_eq!((due, held), (10f64.powf(0.1), false));
    // The engine lags: paced time stands MAX_LAG of pacing ahead of it, and counts from there.
    let (due, held) = speed.target(1.0, 5.0, 2.0, 0.01);
    assert!(held);
    assert!((due - 2.0 * 10f64.powf(MAX_LAG)).abs() < 1e-12);
    let (due, held) = Speed::Rate(4.0).target(0.0, 10.0, 1.0, 0.01);
    assert_eq!((due, held), (1.0 + 4.0 * MAX_LAG, true));
}

#[test]
fn a_log_step_multiplies_the_time() {
    let options = WorkerOptions {
        start_running: false,
        ..WorkerOptions::default()
    };
    let mut worker = Worker::spawn(gas(300, 7), options).unwrap();
    // From t = 0 a factor counts from t_first.
    worker.send(SimCommand::StepFactor(10.0));
    let first = wait_frame(&mut worker, Duration::from_secs(20), |f| {
        f.state.is_paused() && f.snapshot.time > 0.0
    });
    assert_eq!(first.snapshot.time, 0.01 * 10.0);
    worker.send(SimCommand::StepFactor(2.5));
    wait_frame(&mut worker, Duration::from_secs(20), |f| {
        f.state.is_paused() && f.snapshot.time == 0.01 * 10.0 * 2.5
    });
    assert!(worker.shutdown());
}

// ---- exports ----

fn system(model: Model, dim: usize, phi: f64, n: usize, seed: u64) -> SimConfig {
    SimConfig::new(
        model,
        dim,
        phi,
        SystemSize::Particles(n),
        0.9,
        CollapseGuard::default(),
        seed,
        VelocityDistribution::Gaussian,
    )
    .unwrap()
}

/// Σ m v per axis, Σ m |v|, and Σ m of a system's particles.
fn momentum(sim: &clump::sim::AnySimulation) -> ([f64; 3], f64, f64) {
    let s = sim.snapshot();
    let (mut p, mut scale, mut mass) = ([0.0; 3], 0.0, 0.0);
    for (v, &m) in s.velocities.iter().zip(&s.masses) {
        let m = m as f64;
        for k in 0..3 {
            p[k] += m * v[k] as f64;
        }
        scale += m * v.iter().map(|&x| (x as f64).powi(2)).sum::<f64>().sqrt();
        mass += m;
    }
    (p, scale, mass)
}

/// Waits for the answer to a checkpoint export; other reports are passed over.
fn wait_exported(worker: &Worker) -> PathBuf {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(60) {
        if let Some(Report::Exported { result, .. }) = worker.wait_report(Duration::from_secs(1)) {
            return result.expect("the checkpoint is written");
        }
    }
    panic!("no export report within a minute");
}

/// Exports `config` from a worker (paused at t = 1, or while running once past t = 0.5), then
/// continues the folder with the real `clump run --resume`.
fn export_and_resume(name: &str, config: SimConfig, paused: bool) {
    // Running, at an even pace: flat out, the aggregation would reach its finite size and pause
    // before the export.
    let options = WorkerOptions {
        speed: if paused {
            Speed::FlatOut
        } else {
            Speed::Rate(2.0)
        },
        ..WorkerOptions::default()
    };
    let mut worker = Worker::spawn(config.clone(), options).unwrap();
    if paused {
        run_until_paused_at(&mut worker, 1.0, Duration::from_secs(60));
    } else {
        wait_frame(&mut worker, Duration::from_secs(60), |f| {
            f.snapshot.time > 0.5
        });
    }
    let folder = scratch_dir(&format!("export-{name}"));
    worker.send(SimCommand::ExportCheckpoint {
        folder: folder.clone(),
        prefix: "clump-test".into(),
    });
    let dir = wait_exported(&worker);
    if !paused {
        // The simulation ran on after the export.
        let after = wait_frame(&mut worker, Duration::from_secs(60), |_| true);
        assert_eq!(after.state, RunState::Running);
    }
    assert!(worker.shutdown());
    assert_eq!(dir.parent(), Some(folder.as_path()));
    let (plan, exported) = clump::run::read_checkpoint(&dir).unwrap();
    let t_export = exported.time();
    assert!(
        dir.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with(&format!("clump-test-t{t_export:.4}")),
        "{}",
        dir.display()
    );
    if paused {
        assert_eq!(t_export, 1.0);
        assert_eq!(plan.t_end, 10.0, "ten times the present time");
    } else {
        assert!(t_export > 0.5);
        assert_eq!(plan.t_end, 10.0 * t_export);
    }
    assert_eq!(plan.sim, config);
    let schedule = clump::observe::log_schedule(plan.t_first, plan.t_end, plan.samples_per_decade);
    let csv = dir.join("timeseries.csv");
    let before_bytes = std::fs::read(&csv).unwrap();
    let before = clump::io::read_timeseries(&csv).unwrap();
    let times: Vec<f64> = before.iter().map(|r| r.t).collect();
    assert_eq!(times, schedule[..times.len()], "the explorer's rows so far");
    assert!(times.last().is_some_and(|&t| t <= t_export) && schedule[times.len()] > t_export);
    let (p0, scale, mass0) = momentum(&exported);

    let out = command()
        .args(["run", "--quiet", "--checkpoint-every", "0", "--resume"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "clump run --resume failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let after_bytes = std::fs::read(&csv).unwrap();
    assert!(
        after_bytes.starts_with(&before_bytes) && after_bytes.len() > before_bytes.len(),
        "the time series goes on after the exported rows"
    );
    let rows = clump::io::read_timeseries(&csv).unwrap();
    let all: Vec<f64> = rows.iter().map(|r| r.t).collect();
    assert_eq!(
        all, schedule,
        "the whole schedule, once each, in order, up to t_end"
    );
    assert_eq!(rows[..before.len()], before[..]);
    // The run's last checkpoint stands at t_end.
    let (_, last) = clump::run::read_checkpoint(&dir).unwrap();
    assert_eq!(last.time(), plan.t_end);
    let (p1, _, mass1) = momentum(&last);
    for k in 0..3 {
        assert!(
            (p1[k] - p0[k]).abs() <= 1e-4 * scale,
            "momentum {k}: {} then {} (scale {scale})",
            p0[k],
            p1[k]
        );
    }
    assert!(
        (mass1 - mass0).abs() <= 1e-6 * mass0,
        "mass {mass0} then {mass1}"
    );
    for pair in rows.windows(2) {
        assert!(
            pair[1].kinetic_energy <= pair[0].kinetic_energy * (1.0 + 1e-12),
            "the energy rose from {} at t = {} to {} at t = {}",
            pair[0].kinetic_energy,
            pair[0].t,
            pair[1].kinetic_energy,
            pair[1].t
        );
        assert!(pair[1].collisions >= pair[0].collisions);
    }
    assert_eq!(rows[0].energy_ratio, 1.0, "E0 is the explorer's");
    match config.model {
        Model::Bam => {
            let total = |r: &clump::observe::Row| r.mean_mass * r.n_particles as f64;
            for r in &rows {
                assert!(
                    (total(r) - total(&rows[0])).abs() <= 1e-9 * total(&rows[0]),
                    "total mass {} at t = {}",
                    total(r),
                    r.t
                );
            }
        }
        Model::Ggm => {
            let clusters: Vec<(f64, f64)> = csv::Reader::from_path(dir.join("clusters.csv"))
                .unwrap()
                .records()
                .map(|r| {
                    let r = r.unwrap();
                    (r[0].parse().unwrap(), r[1].parse().unwrap())
                })
                .collect();
            let expected: Vec<(f64, f64)> = rows.iter().map(|r| (r.t, r.mean_mass)).collect();
            assert_eq!(
                clusters, expected,
                "clusters.csv has a row at every sample, its own definition's mean mass that of \
                 timeseries.csv"
            );
        }
    }
}

#[test]
fn a_paused_granular_gas_exported_as_a_checkpoint_continues_under_clump_run() {
    export_and_resume("ggm", system(Model::Ggm, 2, 0.2, 2000, 7), true);
}

#[test]
fn a_running_aggregation_exported_as_a_checkpoint_continues_under_clump_run() {
    export_and_resume("bam", system(Model::Bam, 2, 0.1, 3000, 8), false);
}

#[test]
fn a_checkpoint_export_never_overwrites_a_folder() {
    let options = WorkerOptions {
        start_running: false,
        ..WorkerOptions::default()
    };
    let worker = Worker::spawn(gas(300, 1), options).unwrap();
    let folder = scratch_dir("export-twice");
    let export = || {
        worker.send(SimCommand::ExportCheckpoint {
            folder: folder.clone(),
            prefix: "x".into(),
        });
        loop {
            match worker.wait_report(Duration::from_secs(30)) {
                Some(Report::Exported { result, .. }) => return result,
                Some(_) => {}
                None => panic!("no export report"),
            }
        }
    };
    let dir = export().unwrap();
    assert_eq!(dir, folder.join("x-t0.0000-checkpoint"));
    let again = export().unwrap_err();
    assert!(again.contains("already holds files"), "{again}");
    assert!(worker.shutdown());
}

#[test]
fn the_time_series_export_has_the_columns_of_clump_run() {
    let mut worker = Worker::spawn(gas(500, 9), WorkerOptions::default()).unwrap();
    run_until_paused_at(&mut worker, 0.1, Duration::from_secs(30));
    let mut history = clump::explorer::series::History::default();
    for report in worker.reports() {
        if let Report::Sample { row, scheduled, .. } = report {
            history.push(row, scheduled);
        }
    }
    assert!(worker.shutdown());
    let path = scratch_dir("csv").join("series.csv");
    history.write_csv(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        text.lines().next(),
        Some(clump::observe::TIMESERIES_HEADER),
        "the header of timeseries.csv"
    );
    let rows = clump::io::read_timeseries(&path).unwrap();
    assert_eq!(rows, history.scheduled());
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    assert_eq!(times, clump::observe::log_schedule(0.01, 0.1, 30));
}

#[test]
fn space_time_rows_are_evenly_spaced_in_simulated_time() {
    let config = system(Model::Ggm, 1, 0.3, 2000, 3);
    let mut worker = Worker::spawn(config, WorkerOptions::default()).unwrap();
    run_until_paused_at(&mut worker, 20.0, Duration::from_secs(60));
    let rows: Vec<(u64, f64, f64)> = worker
        .reports()
        .filter_map(|r| match r {
            Report::SpacetimeRow {
                index, dt, time, ..
            } => Some((index, dt, time)),
            _ => None,
        })
        .collect();
    assert!(worker.shutdown());
    assert!(rows.len() > 10, "{} rows", rows.len());
    assert_eq!(rows[0], (0, SPACETIME_DT0, 0.0));
    for &(index, dt, t) in &rows {
        assert_eq!(t, index as f64 * dt, "a row lies exactly on its spacing");
        let doublings = (dt / SPACETIME_DT0).log2();
        assert_eq!(doublings, doublings.round(), "dt = {dt}");
    }
    for pair in rows.windows(2) {
        let ((_, dt0, t0), (_, dt1, t1)) = (pair[0], pair[1]);
        if dt1 == dt0 {
            assert_eq!(t1 - t0, dt0, "consecutive rows one dt apart");
        } else {
            assert_eq!(dt1, 2.0 * dt0, "the spacing only ever doubles");
            assert_eq!(
                t1,
                ((t0 / dt1).floor() + 1.0) * dt1,
                "the next row of the new spacing"
            );
        }
    }
    // The spacing grows so that the rows since the first, on the final spacing, stay within
    // the diagram's height: t = 20 needs 20480 rows of SPACETIME_DT0.
    let (_, dt, last) = *rows.last().unwrap();
    let held = (last - rows[0].2) / dt + 1.0;
    assert!(
        held <= SPACETIME_ROWS as f64 && held >= SPACETIME_ROWS as f64 / 2.0 - 1.0,
        "{held} rows on the final spacing {dt}"
    );
    // Rows stop with the run: the last one is at or before the pause.
    assert!(last <= 20.0);
}

#[test]
fn a_new_space_time_view_restarts_the_rows_drawn_its_way() {
    use clump::explorer::worker::SpacetimeView;
    use clump::render::{ColorBy, Coloring};
    let config = system(Model::Bam, 1, 0.1, 2000, 3);
    let mut worker = Worker::spawn(config, WorkerOptions::default()).unwrap();
    // Paused off the rows' spacing: the new view must not wait for the next multiple of it.
    let paused_at = 1.0 + SPACETIME_DT0 / 3.0;
    run_until_paused_at(&mut worker, paused_at, Duration::from_secs(60));
    let speed = SpacetimeView {
        coloring: Coloring {
            by: ColorBy::Speed,
            ..Coloring::default()
        },
        camera: None,
    };
    let row = |r| match r {
        Report::SpacetimeRow {
            view,
            index,
            dt,
            time,
            row,
            ..
        } => Some((view, index, dt, time, row.extent.unwrap()[0] as f64)),
        _ => None,
    };
    let mut rows: Vec<_> = worker.reports().filter_map(row).collect();
    assert!(worker.send(SimCommand::SetSpacetimeView(speed)));
    // Still paused, the new view's first row comes at once, at the present time.
    let start = Instant::now();
    while rows.last().is_none_or(|r| r.0 != 1) {
        let report = worker.wait_report(Duration::from_secs(10));
        rows.extend(report.and_then(row));
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "no row of the new view"
        );
    }
    let first_new = rows.len() - 1;
    let (_, index, dt, time, _) = rows[first_new];
    assert_eq!((index, dt, time), (0, SPACETIME_DT0, paused_at));
    worker.send(SimCommand::PauseAt(Some(2.0)));
    worker.send(SimCommand::Run);
    wait_frame(&mut worker, Duration::from_secs(60), |f| {
        f.state.is_paused() && f.snapshot.time >= 2.0
    });
    rows.extend(worker.reports().filter_map(row));
    assert!(worker.shutdown());
    assert!(first_new > 0 && rows[first_new..].iter().all(|r| r.0 == 1));
    // The new view's rows are spaced from its first on the finest spacing, then coarser.
    assert_eq!(rows[first_new + 1].2, SPACETIME_DT0);
    for &(_, index, dt, time, _) in &rows[first_new..] {
        assert_eq!(time, paused_at + index as f64 * dt);
    }
    // Drawn by mass, then by speed: no rod has less than the unit mass, and of 2000 rods at a
    // temperature below one some are far slower than 0.5.
    let (_, _, _, _, least_mass) = rows[first_new - 1];
    let (_, _, _, _, least_speed) = *rows.last().unwrap();
    assert!(
        least_mass >= 1.0 - 1e-6 && least_speed < 0.5,
        "{least_mass} {least_speed}"
    );
}

#[test]
fn picking_reports_the_particle_under_the_cursor() {
    use clump::explorer::scene::SceneCamera;
    use clump::snapshot::Snapshot;
    let snapshot = |dim, positions: Vec<[f32; 3]>| Snapshot {
        time: 2.5,
        dim,
        box_len: 100.0,
        velocities: (0..positions.len())
            .map(|i| [i as f32 + 0.5, -(i as f32), 2.0 * i as f32])
            .collect(),
        diameters: (0..positions.len()).map(|i| 4.0 + i as f32).collect(),
        masses: (0..positions.len()).map(|i| 1.0 + 3.0 * i as f32).collect(),
        positions,
    };
    // 2D: the whole box in a 200 x 200 viewport, 2 pixels per unit, y up.
    let s = snapshot(
        2,
        vec![[50.0, 50.0, 0.0], [20.0, 80.0, 0.0], [80.0, 20.0, 0.0]],
    );
    let cam = SceneCamera::whole_box(2, 100.0);
    let picked = cam.pick_particle(&s, [40.0, 40.0], [200.0, 200.0]).unwrap();
    assert_eq!(picked.index, 1);
    assert_eq!(
        (picked.mass, picked.diameter, picked.velocity),
        (4.0, 5.0, [1.5, -1.0, 2.0])
    );
    assert_eq!((picked.time, picked.position), (2.5, [20.0, 80.0, 0.0]));
    assert_eq!(
        cam.pick_particle(&s, [160.0, 160.0], [200.0, 200.0])
            .unwrap()
            .index,
        2
    );
    assert!(
        cam.pick_particle(&s, [100.0, 20.0], [200.0, 200.0])
            .is_none()
    );
    // 3D: the orbit camera looks at the box centre, so the middle pixel hits the sphere there
    // (of two spheres about one centre, the larger, whose surface is in front).
    let s = snapshot(
        3,
        vec![[10.0, 10.0, 90.0], [50.0, 50.0, 50.0], [50.0, 50.0, 50.0]],
    );
    let cam = SceneCamera::whole_box(3, 100.0);
    let picked = cam
        .pick_particle(&s, [150.0, 100.0], [300.0, 200.0])
        .unwrap();
    assert_eq!(picked.index, 2, "the larger sphere's surface is nearer");
    let i = picked.index as f32;
    assert_eq!(
        (picked.mass, picked.diameter, picked.velocity),
        (1.0 + 3.0 * i, 4.0 + i, [i + 0.5, -i, 2.0 * i])
    );
    assert!(cam.pick_particle(&s, [2.0, 2.0], [300.0, 200.0]).is_none());
    // 1D: rods along x, the whole box across 400 pixels.
    let s = snapshot(1, vec![[25.0, 0.0, 0.0], [75.0, 0.0, 0.0]]);
    let cam = SceneCamera::whole_box(1, 100.0);
    let picked = cam.pick_particle(&s, [300.0, 10.0], [400.0, 48.0]).unwrap();
    assert_eq!((picked.index, picked.mass, picked.diameter), (1, 4.0, 5.0));
    assert!(
        cam.pick_particle(&s, [200.0, 10.0], [400.0, 48.0])
            .is_none()
    );
}

// ---- the real window ----

/// Whether the window tests can run here: `xvfb-run` and a graphics adapter. If not, says so
/// in one line naming the packages (a failure under CI) and the test returns.
fn can_open_a_window(test: &str) -> bool {
    if !common::have_xvfb_run() {
        common::skip(
            test,
            "xvfb-run is not installed",
            &format!("{} {}", common::WINDOW_PACKAGES, common::ADAPTER_PACKAGES),
        );
        return false;
    }
    common::have_adapter(test)
}

/// `clump explore ARGS` in a virtual X server with software rendering.
fn explore_under_xvfb(args: &[&str], runtime_dir: &Path) -> Output {
    let mut command = Command::new("xvfb-run");
    command
        .args(["-a", "-s", "-screen 0 1280x800x24"])
        .arg(env!("CARGO_BIN_EXE_clump"))
        .arg("explore")
        .args(args)
        .env("XDG_RUNTIME_DIR", runtime_dir)
        .env_remove("WAYLAND_DISPLAY");
    command.output().expect("xvfb-run runs")
}

fn private_dir(name: &str) -> PathBuf {
    let dir = scratch_dir(name);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).unwrap();
    }
    dir
}

/// `[x0, y0, x1, y1]` of a region in the `layout:` line the explorer prints with --frames.
fn layout_rect(stdout: &str, name: &str) -> [u32; 4] {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("layout:"))
        .unwrap_or_else(|| panic!("no layout line in {stdout}"));
    let words: Vec<&str> = line.split_whitespace().collect();
    let i = words.iter().position(|w| *w == name).unwrap();
    let v: Vec<u32> = words[i + 1]
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    [v[0], v[1], v[2], v[3]]
}

fn near(a: [u8; 3], b: [u8; 3], tolerance: i32) -> bool {
    (0..3).all(|k| (a[k] as i32 - b[k] as i32).abs() <= tolerance)
}

/// Pixels in `rect` within `tolerance` of any of `colours`.
fn count(image: &image::RgbaImage, rect: [u32; 4], colours: &[[u8; 3]], tolerance: i32) -> usize {
    let mut n = 0;
    for y in rect[1]..rect[3].min(image.height()) {
        for x in rect[0]..rect[2].min(image.width()) {
            let p = image.get_pixel(x, y).0;
            let rgb = [p[0], p[1], p[2]];
            if colours.iter().any(|&c| near(rgb, c, tolerance)) {
                n += 1;
            }
        }
    }
    n
}

fn viridis() -> Vec<[u8; 3]> {
    (0..=64)
        .map(|k| Palette::Viridis.eval(k as f64 / 64.0))
        .collect()
}

/// Runs the window on `system` (a preset or model flags) for `frames` frames and returns its
/// screenshot and what it printed.
fn run_smoke(name: &str, system: &[&str], frames: &str) -> (image::RgbaImage, String) {
    let dir = scratch_dir(name);
    let shot = dir.join("shot.png");
    let mut args = system.to_vec();
    args.extend(["--frames", frames, "--screenshot", shot.to_str().unwrap()]);
    let out = explore_under_xvfb(&args, &private_dir(&format!("{name}-xdg")));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "explore failed: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("frames per second"), "{stdout}");
    eprintln!("{name}: {stdout}");
    let image = image::open(&shot)
        .expect("the screenshot is a PNG")
        .to_rgba8();
    (image, stdout)
}

#[test]
fn the_window_draws_particles_and_live_plots() {
    if !can_open_a_window("the explorer's 2D window test") {
        return;
    }
    let (image, stdout) = run_smoke("2d", &["--preset", "clustering"], "20");
    assert_eq!((image.width(), image.height()), (1280, 800));
    let scene = layout_rect(&stdout, "scene");
    let plots = layout_rect(&stdout, "plots");
    // Colour-mapped discs cover a good part of the scene (φ = 0.3 of the box).
    let area = ((scene[2] - scene[0]) * (scene[3] - scene[1])) as usize;
    let discs = count(&image, scene, &viridis(), 6);
    assert!(discs * 20 > area, "{discs} colour-mapped pixels of {area}");
    // The energy curve is drawn in its own colour in the plot panel.
    let curve = count(&image, plots, &[[255, 128, 0]], 40);
    assert!(curve > 100, "{curve} pixels of the energy curve");
    // And nowhere in the scene, where only the palette belongs.
    assert!(count(&image, scene, &[[255, 128, 0]], 20) < 10);
}

/// Pixels in `rect` that are neither the scene's background nor grey (text, box lines): lit
/// spheres and sub-pixel rods are not exact palette colours.
fn coloured(image: &image::RgbaImage, rect: [u32; 4]) -> usize {
    let background = [18, 18, 24];
    let mut n = 0;
    for y in rect[1]..rect[3].min(image.height()) {
        for x in rect[0]..rect[2].min(image.width()) {
            let p = image.get_pixel(x, y).0;
            let rgb = [p[0], p[1], p[2]];
            let grey = (rgb[0] as i32 - rgb[1] as i32).abs() < 8
                && (rgb[1] as i32 - rgb[2] as i32).abs() < 8;
            if !near(rgb, background, 10) && !grey {
                n += 1;
            }
        }
    }
    n
}

/// Runs `clump explore ARGS --frames FRAMES` under Xvfb while xdotool does `actions` (shell
/// lines run after its window has the focus) and returns what it printed, or `None` where the
/// packages are missing (one line naming them, a failure under CI).
fn drive_the_window(test: &str, name: &str, args: &str, actions: &str) -> Option<String> {
    if !can_open_a_window(test) {
        return None;
    }
    if !common::have_command("xdotool") {
        common::skip(test, "xdotool is not installed", "xdotool");
        return None;
    }
    let dir = scratch_dir(name);
    let out = dir.join("out.txt");
    // XTEST events go to the focused window: there is no window manager to activate it.
    let script = format!(
        "{clump} explore {args} > {out} 2>&1 &\n\
         pid=$!\n\
         window=$(xdotool search --sync --name 'clump explorer' | head -1)\n\
         xdotool windowfocus --sync \"$window\"\n\
         sleep 2\n\
         {actions}\n\
         wait $pid\n",
        clump = env!("CARGO_BIN_EXE_clump"),
        out = out.display(),
    );
    let status = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24", "sh", "-c", &script])
        .env("XDG_RUNTIME_DIR", private_dir(&format!("{name}-xdg")))
        .env_remove("WAYLAND_DISPLAY")
        .current_dir(&dir)
        .status()
        .expect("xvfb-run runs");
    let printed = std::fs::read_to_string(&out).unwrap_or_default();
    assert!(status.success(), "{printed}");
    assert!(!printed.contains("panicked"), "{printed}");
    Some(printed)
}

/// The line of what `--frames` prints that starts with `key`.
fn printed_line<'a>(printed: &'a str, key: &str) -> &'a str {
    printed
        .lines()
        .find(|l| l.starts_with(key))
        .unwrap_or_else(|| panic!("no {key} line in {printed}"))
}

/// The real window driven as a user drives it, with xdotool typing into it: space pauses the
/// run, `p` hides the side panels and the scene takes the window's width. What `--frames`
/// prints at the end says both, and the run ends cleanly.
#[test]
fn keys_typed_into_the_real_window_pause_it_and_hide_its_panels() {
    let Some(printed) = drive_the_window(
        "the explorer's xdotool key test",
        "explore-xdotool-keys",
        "--preset clustering --frames 200",
        "xdotool key space\nsleep 0.5\nxdotool key p",
    ) else {
        return;
    };
    assert!(
        printed_line(&printed, "final:").ends_with("paused"),
        "space did not pause: {printed}"
    );
    assert!(
        printed.contains("plots none"),
        "p did not hide the plots: {printed}"
    );
    let scene = layout_rect(&printed, "scene");
    assert!(
        scene[2] - scene[0] > 1100,
        "the scene is {scene:?}: {printed}"
    );
}

/// A preset picked from the menu with the mouse replaces the system: the clustering gas of
/// 16,000 discs becomes the Haff box of 2,500. The positions are those of the clustering
/// preset's panel in a 1280 × 800 window (the menu below its What to watch text; Haff is its
/// eighth entry).
#[test]
fn a_preset_picked_from_the_menu_replaces_the_system() {
    let Some(printed) = drive_the_window(
        "the explorer's xdotool menu test",
        "explore-xdotool-menu",
        "--preset clustering --frames 120",
        "xdotool mousemove 135 309 click 1\nsleep 1\nxdotool mousemove 40 497 click 1",
    ) else {
        return;
    };
    let last = printed_line(&printed, "final:");
    assert!(
        last.contains("N = 2500,"),
        "the Haff box was not picked: {printed}"
    );
}

/// The mouse in a 3D window, recording: a drag across the scene orbits the camera away from its
/// default yaw of 35°, a click on the box's centre picks a sphere, and the recording from the
/// first frame holds the frames before the pause.
#[test]
fn the_mouse_orbits_and_picks_in_a_recorded_3d_window() {
    let Some(printed) = drive_the_window(
        "the explorer's xdotool mouse test",
        "explore-xdotool-mouse",
        "--model ggm --dim 3 --phi 0.2 --n 5000 --frames 150 --record orbit.gif",
        // A drag is seen over several frames: each step waits for the window to draw one.
        "sleep 1\nxdotool key space\nsleep 0.5\n\
         xdotool mousemove 550 440 mousedown 1\nsleep 0.3\n\
         for x in 580 610 640 670 700; do xdotool mousemove $x 440; sleep 0.3; done\n\
         xdotool mouseup 1\nsleep 0.5\nxdotool mousemove 550 440 click 1",
    ) else {
        return;
    };
    let view = printed_line(&printed, "view:");
    let yaw: f32 = view
        .split_whitespace()
        .skip_while(|w| *w != "yaw")
        .nth(1)
        .and_then(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("no yaw in {view}"));
    assert!((yaw - 35.0).abs() > 5.0, "the drag did not orbit: {view}");
    assert!(
        view.contains("picked particle"),
        "the click picked nothing: {view}"
    );
    let recorded = printed_line(&printed, "recorded");
    let frames: usize = recorded.split_whitespace().nth(1).unwrap().parse().unwrap();
    assert!(frames >= 2, "{recorded}");
}

/// `--record`, as the Record button does: a GIF of the scene at 640 × 640 with a frame for each
/// new picture, its times in order in OUT.times.csv, the system visibly moving between frames.
#[test]
fn the_window_records_the_scene_as_a_movie() {
    if !can_open_a_window("the explorer's recording test") {
        return;
    }
    let dir = scratch_dir("explore-record");
    let movie = dir.join("gas.gif");
    let out = explore_under_xvfb(
        &[
            "--preset",
            "clustering",
            "--frames",
            "30",
            "--record",
            movie.to_str().unwrap(),
        ],
        &private_dir("explore-record-xdg"),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("recorded"), "{stderr}");
    use image::AnimationDecoder;
    let file = std::io::BufReader::new(std::fs::File::open(&movie).unwrap());
    let frames: Vec<image::RgbaImage> = image::codecs::gif::GifDecoder::new(file)
        .unwrap()
        .into_frames()
        .map(|f| f.unwrap().into_buffer())
        .collect();
    assert!(frames.len() >= 2, "{} frames", frames.len());
    assert!(frames.iter().all(|f| f.dimensions() == (640, 640)));
    let mut name = movie.as_os_str().to_owned();
    name.push(".times.csv");
    let times: Vec<f64> = std::fs::read_to_string(&name)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(times.len(), frames.len());
    assert!(times.windows(2).all(|w| w[0] < w[1]), "{times:?}");
    let first = frames.first().unwrap();
    let last = frames.last().unwrap();
    let changed = first
        .pixels()
        .zip(last.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(changed > 640 * 640 / 50, "{changed} pixels changed");
}

#[test]
fn the_window_shows_1d_and_3d_systems() {
    if !can_open_a_window("the explorer's 1D and 3D window test") {
        return;
    }
    // A granular gas in 3D: aggregation would be down to a few spheres by the last frame.
    let gas_3d = [
        "--model", "ggm", "--dim", "3", "--phi", "0.2", "--n", "5000",
    ];
    for (name, system, least) in [
        ("1d", &["--preset", "ggm-1d"][..], 2000),
        ("3d", &gas_3d[..], 20_000),
    ] {
        let (image, stdout) = run_smoke(name, system, "4");
        let scene = layout_rect(&stdout, "scene");
        let n = coloured(&image, scene);
        assert!(n > least, "{name}: {n} coloured pixels in the scene");
    }
}

/// The `final:` line the explorer prints with --frames.
fn final_line(stdout: &str) -> &str {
    stdout
        .lines()
        .find(|l| l.starts_with("final:"))
        .unwrap_or_else(|| panic!("no final line in {stdout}"))
}

#[test]
fn the_final_state_says_why_the_run_paused() {
    if !can_open_a_window("the explorer's pause-reason window test") {
        return;
    }
    let bam = [
        "--model",
        "bam",
        "--dim",
        "2",
        "--phi",
        "0.2",
        "--n",
        "2000",
        "--flat-out",
    ];
    let (_, stdout) = run_smoke("finite-size", &bam, "30");
    let line = final_line(&stdout);
    assert!(
        line.contains("paused: finite size reached at t = ")
            && line.contains("fewer than 100 spheres"),
        "{line}"
    );
    let (_, stdout) = run_smoke("end-time", &["--preset", "fig6", "--flat-out"], "30");
    assert!(
        final_line(&stdout).ends_with("paused at the end time t = 1.000000e2"),
        "{stdout}"
    );
}

// ---- the command line ----

#[test]
fn without_a_display_one_sentence_and_a_failure() {
    let out = command()
        .args(["explore", "--preset", "haff"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("neither WAYLAND_DISPLAY nor DISPLAY is set")
            && stderr.contains("clump render"),
        "{stderr}"
    );
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(!stderr.contains("panicked"));
}

#[test]
fn bad_presets_are_one_sentence_with_exit_status_2() {
    let out = command()
        .args(["explore", "--preset", "no-such-thing"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("fig1") && stderr.contains("clustering"),
        "{stderr}"
    );

    let dir = scratch_dir("bad-preset");
    let file = dir.join("mine.toml");
    std::fs::write(
        &file,
        "description = \"x\"\nmodel = \"ggm\"\ndim = 2\nphi = 0.3\nn = 100\nspeed = 3\n",
    )
    .unwrap();
    let out = command()
        .args(["explore", "--preset", file.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("mine.toml") && stderr.contains("`speed`"),
        "{stderr}"
    );
    assert!(
        stderr.contains("elastic-below"),
        "the allowed keys are listed: {stderr}"
    );
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
}

#[test]
fn model_flags_are_checked_like_clump_runs() {
    let out = command()
        .args([
            "explore", "--model", "ggm", "--dim", "2", "--phi", "0.9", "--n", "100",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--phi 0.9"));
    let out = command()
        .args(["explore", "--preset", "fig1", "--seed", "3"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "a preset and model flags conflict"
    );
    for pace in [
        &["--decades", "0"][..],
        &["--decades", "inf"],
        &["--speed", "1", "--flat-out"],
        &["--decades", "1", "--speed", "1"],
    ] {
        let out = command()
            .args(["explore", "--preset", "haff"])
            .args(pace)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{pace:?}");
    }
}
