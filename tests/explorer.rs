//! The explorer: its simulation thread and channels without a window, and the real window under
//! Xvfb with the software renderer, checked on the pixels of its own screenshot.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use clump::explorer::channel::triple_buffer;
use clump::explorer::worker::{
    Command as SimCommand, Frame, Report, RunState, Worker, WorkerOptions,
};
use clump::render::Palette;
use clump::sim::{CollapseGuard, Model, SimConfig, SystemSize, VelocityDistribution};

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
    // A consumer that does not look for half a second holds nothing up.
    std::thread::sleep(Duration::from_millis(500));
    assert!(worker.send(SimCommand::Pause));
    let paused = wait_frame(&mut worker, Duration::from_secs(20), |f| {
        f.state == RunState::Paused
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
        f.run == 2 && f.state == RunState::Paused && f.snapshot.time == 0.3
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
    worker.send(SimCommand::PauseAt(Some(1.0)));
    wait_frame(&mut worker, Duration::from_secs(30), |f| {
        f.state == RunState::Paused
    });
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

// ---- the real window ----

fn clump() -> Command {
    Command::new(env!("CARGO_BIN_EXE_clump"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("clump-explorer-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `clump explore ARGS` in a virtual X server with software rendering.
fn explore_under_xvfb(args: &[&str], runtime_dir: &Path) -> Output {
    let has_xvfb = Command::new("sh")
        .args(["-c", "command -v xvfb-run"])
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        has_xvfb,
        "xvfb-run is not installed: the explorer's window test needs the Debian packages xvfb \
         xauth libx11-xcb1 libxcursor1 libxi6 libxrandr2 libxkbcommon-x11-0 and \
         mesa-vulkan-drivers (.ci/run installs them)"
    );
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
    let dir = scratch(name);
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
    let dir = scratch(name);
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

#[test]
fn the_window_shows_1d_and_3d_systems() {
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

// ---- the command line ----

#[test]
fn without_a_display_one_sentence_and_a_failure() {
    let out = clump()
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
    let out = clump()
        .args(["explore", "--preset", "no-such-thing"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("fig1") && stderr.contains("clustering"),
        "{stderr}"
    );

    let dir = scratch("bad-preset");
    let file = dir.join("mine.toml");
    std::fs::write(
        &file,
        "description = \"x\"\nmodel = \"ggm\"\ndim = 2\nphi = 0.3\nn = 100\nspeed = 3\n",
    )
    .unwrap();
    let out = clump()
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
    let out = clump()
        .args([
            "explore", "--model", "ggm", "--dim", "2", "--phi", "0.9", "--n", "100",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--phi 0.9"));
    let out = clump()
        .args(["explore", "--preset", "fig1", "--seed", "3"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "a preset and model flags conflict"
    );
}
