//! Helpers shared by the integration tests (`mod common;` in each test file that needs them).
//! Each test binary uses only some of them.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

/// A 2D granular gas that runs for a second or more: long enough to be stopped part way.
pub const LONG_GGM: &[&str] = &[
    "--model", "ggm", "--dim", "2", "--phi", "0.3", "--n", "50000", "--e", "0.8", "--t-end", "1000",
];

/// The `clump` binary built for these tests, as a command to add arguments to.
pub fn command() -> Command {
    Command::new(env!("CARGO_BIN_EXE_clump"))
}

/// Runs `clump ARGS` to completion.
pub fn clump<S: AsRef<OsStr>>(args: &[S]) -> Output {
    clump_env(args, &[])
}

/// Runs `clump ARGS` to completion with extra environment variables.
pub fn clump_env<S: AsRef<OsStr>>(args: &[S], env: &[(&str, &str)]) -> Output {
    command()
        .args(args)
        .envs(env.iter().copied())
        .output()
        .expect("clump runs")
}

/// A path for one test's outputs under the target's temporary folder, one folder per test
/// binary, with nothing there (a folder or file left by an earlier run is removed).
pub fn scratch(name: &str) -> PathBuf {
    let path = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(env!("CARGO_CRATE_NAME"))
        .join(name);
    let _ = std::fs::remove_dir_all(&path);
    let _ = std::fs::remove_file(&path);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    path
}

/// [`scratch`], created as an empty folder.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = scratch(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Sends signal `name` (`"INT"`, `"TERM"`, `"KILL"`) to a running child through kill(1).
pub fn signal(child: &Child, name: &str) {
    let status = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success(), "kill -{name} failed");
}

/// Waits until `child` has created `path` (its run is under way: the signal handler is
/// installed before the time series is created), then `after` more, then sends signal `name`.
pub fn signal_once_written(child: &mut Child, path: &Path, after: Duration, name: &str) {
    let started = Instant::now();
    while !path.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before {} appeared",
            path.display()
        );
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(after);
    signal(child, name);
}

/// An sRGB channel value as linear intensity.
pub fn linear(c: u8) -> f64 {
    let c = c as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The Debian packages that give wgpu a software graphics adapter (lavapipe through Vulkan;
/// llvmpipe through EGL).
pub const ADAPTER_PACKAGES: &str =
    "mesa-vulkan-drivers libvulkan1 libegl1 libegl-mesa0 libgl1-mesa-dri";

/// The Debian packages that give the explorer a window without a screen (`xvfb-run`).
pub const WINDOW_PACKAGES: &str =
    "xvfb xauth libx11-xcb1 libxcursor1 libxi6 libxrandr2 libxkbcommon-x11-0";

/// Whether the tests run under continuous integration (`CI` set, as `.ci/run` does and CI
/// services do), where every test must run: a missing package is then a failure, not a skip.
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "0" && v != "false")
}

/// A test that cannot run on this machine: says so in one line on stderr, naming the Debian
/// packages that would let it run, and returns so that the caller can return; under CI
/// ([`in_ci`]) it fails instead.
pub fn skip(test: &str, why: &str, packages: &str) {
    let line = format!("SKIPPING {test}: {why}; install the Debian packages {packages}");
    assert!(!in_ci(), "{line} (CI is set, so this is a failure)");
    // Written to the stream itself, not through eprintln!, which the test harness captures:
    // the line shows in a plain `cargo test`.
    use std::io::Write as _;
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// Whether `xvfb-run` is on the PATH.
pub fn have_xvfb_run() -> bool {
    have_command("xvfb-run")
}

/// Whether `name` is a command on the PATH.
pub fn have_command(name: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {name}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Why `clump render` cannot draw on this machine, or `None` if it can: a tiny picture is
/// drawn once per test binary. Without an adapter the refusal must be the one-sentence message
/// naming the package (exit status 1); anything else is a failure of its own.
pub fn adapter_refusal() -> Option<String> {
    static REFUSAL: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    REFUSAL
        .get_or_init(|| {
            let out = scratch("adapter-probe.png");
            let o = clump(&[
                "render",
                "--model",
                "bam",
                "--dim",
                "2",
                "--phi",
                "0.1",
                "--n",
                "10",
                "--at",
                "0",
                "--width",
                "8",
                "--height",
                "8",
                "--out",
                out.to_str().unwrap(),
            ]);
            if o.status.success() {
                return None;
            }
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(1), "{err}");
            assert!(err.contains("mesa-vulkan-drivers"), "{err}");
            Some(err.trim().to_string())
        })
        .clone()
}

/// Whether this machine has a graphics adapter; if not, [`skip`]s `test` (a failure under CI),
/// saying so once per test binary.
pub fn have_adapter(test: &str) -> bool {
    static SAID: std::sync::Once = std::sync::Once::new();
    match adapter_refusal() {
        None => true,
        Some(_) => {
            // Under CI the first call fails, and so every later one (the Once is poisoned).
            SAID.call_once(|| skip(test, "no graphics adapter", ADAPTER_PACKAGES));
            false
        }
    }
}
