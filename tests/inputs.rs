//! The input spaces of `clump run` and `clump render`, drawn at random: every draw either runs
//! or is refused with exit status 2 and one sentence, never a panic or an abort. A run's address
//! space is limited to its own memory estimate (the engine's bytes per particle plus what its
//! cluster search holds) and a fixed allowance for the program, its threads and libraries, so
//! that allocating beyond the estimate aborts it and fails the test.

mod common;

use std::io::Read;
use std::process::Stdio;

use clump::observe::ClusterDefinition;
use clump::observe::sensitivity::search_bytes_per_particle;
use clump::sim::{
    CollapseGuard, Model, SimConfig, SystemSize, VelocityDistribution, unit_diameter_volume,
};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

use common::{command, scratch};

/// `cases` draws from a fixed seed, so that every run of the suite draws the same cases (and a
/// failure in CI is one anybody can repeat); another seed or more cases explore further.
fn fixed(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_c1a5),
        ..ProptestConfig::default()
    }
}

/// What the memory check allows a particle, as `clump run` estimates it.
const ENGINE_BYTES_PER_PARTICLE: f64 = 400.0;

/// The address space of a process that does nothing yet: the binary, its libraries, and the
/// stacks and allocator arenas of its threads.
const BASE_BYTES: f64 = 1024.0 * (1 << 20) as f64;

/// One draw of `clump run`'s flags.
#[derive(Debug, Clone)]
struct Draw {
    model: &'static str,
    dim: usize,
    phi: f64,
    /// `--n` if true, else `--box` for about that many particles.
    by_count: bool,
    n: f64,
    e: f64,
    tc: f64,
    elastic_below: f64,
    phi_c: Option<f64>,
    cluster_cell: f64,
    samples_per_decade: u32,
    t_first: f64,
    t_end: f64,
}

fn draw() -> impl Strategy<Value = Draw> {
    (
        (
            prop::bool::ANY,
            1usize..=3,
            -9.0..0.0f64,
            prop::bool::ANY,
            0.3..4.3f64,
        ),
        (
            0.01..1.0f64,
            prop::option::of(-7.0..-2.0f64),
            prop::option::of(0.0..0.1f64),
        ),
        (
            prop::option::of(0.02..0.98f64),
            -1.3..0.7f64,
            1u32..=60,
            -3.0..0.0f64,
            -3.0..-0.5f64,
        ),
    )
        .prop_map(
            |(
                (bam, dim, log_phi, by_count, log_n),
                (e, log_tc, elastic_below),
                (phi_c, log_cell, samples_per_decade, log_first, log_end),
            )| Draw {
                model: if bam { "bam" } else { "ggm" },
                dim,
                phi: 10f64.powf(log_phi),
                by_count,
                n: 10f64.powf(log_n).round().max(2.0),
                e,
                tc: log_tc.map_or(0.0, |l| 10f64.powf(l)),
                elastic_below: elastic_below.unwrap_or(0.0),
                phi_c,
                cluster_cell: 10f64.powf(log_cell),
                samples_per_decade,
                t_first: 10f64.powf(log_first),
                t_end: 10f64.powf(log_end),
            },
        )
}

impl Draw {
    /// `--n`, or the box side that holds about that many particles at the draw's φ.
    fn size(&self) -> SystemSize {
        if self.by_count {
            SystemSize::Particles(self.n as usize)
        } else {
            let volume = self.n * unit_diameter_volume(self.dim) / self.phi;
            SystemSize::BoxSide(volume.powf(1.0 / self.dim as f64))
        }
    }

    fn args(&self, out: &std::path::Path) -> Vec<String> {
        let size = match self.size() {
            SystemSize::Particles(n) => ["--n".to_string(), n.to_string()],
            SystemSize::BoxSide(side) => ["--box".to_string(), side.to_string()],
        };
        let mut args: Vec<String> = ["run", "--quiet", "--force", "--model", self.model]
            .map(String::from)
            .into();
        args.extend([
            "--dim".into(),
            self.dim.to_string(),
            "--phi".into(),
            self.phi.to_string(),
        ]);
        args.extend(size);
        for (flag, value) in [
            ("--e", self.e),
            ("--tc", self.tc),
            ("--elastic-below", self.elastic_below),
            ("--cluster-cell", self.cluster_cell),
            ("--t-first", self.t_first),
            ("--t-end", self.t_end),
        ] {
            args.extend([flag.to_string(), value.to_string()]);
        }
        if let Some(phi_c) = self.phi_c {
            args.extend(["--phi-c".into(), phi_c.to_string()]);
        }
        args.extend([
            "--samples-per-decade".into(),
            self.samples_per_decade.to_string(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ]);
        args
    }

    /// The memory the run may take: its estimate per particle and what any process holds.
    fn allowed_bytes(&self) -> f64 {
        let size = self.size();
        let model = if self.model == "bam" {
            Model::Bam
        } else {
            Model::Ggm
        };
        let Ok(config) = SimConfig::new(
            model,
            self.dim,
            self.phi,
            size,
            self.e,
            CollapseGuard::default(),
            1,
            VelocityDistribution::Gaussian,
        ) else {
            return BASE_BYTES;
        };
        let mut definition = ClusterDefinition::paper(self.dim);
        definition.cell = self.cluster_cell;
        if let Some(phi_c) = self.phi_c {
            definition.phi_c = phi_c;
        }
        let search = if model == Model::Ggm {
            search_bytes_per_particle(self.dim, config.box_len, config.n, &definition)
        } else {
            0.0
        };
        BASE_BYTES + config.n as f64 * (ENGINE_BYTES_PER_PARTICLE + search)
    }
}

/// Runs `clump ARGS` with at most `limit` bytes of address space; its exit status (128 plus
/// the signal if one ended it) and its standard error.
fn run_limited(args: &[String], limit: Option<f64>) -> (i32, String) {
    use std::os::unix::process::{CommandExt as _, ExitStatusExt as _};
    let mut command = command();
    command
        .args(args)
        .env("XDG_RUNTIME_DIR", runtime_dir())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if let Some(limit) = limit {
        let bytes = limit as libc::rlim_t;
        // SAFETY: between fork and exec the child only calls setrlimit, which is async-signal
        // safe, on a value of its own.
        unsafe {
            command.pre_exec(move || {
                let rlimit = libc::rlimit {
                    rlim_cur: bytes,
                    rlim_max: bytes,
                };
                if libc::setrlimit(libc::RLIMIT_AS, &rlimit) == 0 {
                    Ok(())
                } else {
                    Err(std::io::Error::last_os_error())
                }
            });
        }
    }
    let mut child = command.spawn().expect("clump starts");
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    let status = child.wait().unwrap();
    let code = status
        .code()
        .unwrap_or_else(|| 128 + status.signal().unwrap_or(0));
    (code, stderr)
}

/// A private runtime directory for the children, so that the graphics libraries say nothing
/// of a missing one and a refusal's one sentence is all that standard error holds.
fn runtime_dir() -> &'static std::path::Path {
    static DIR: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        use std::os::unix::fs::PermissionsExt as _;
        let dir = common::scratch_dir("xdg-runtime");
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).unwrap();
        dir
    })
}

/// The verdict on one draw: it ran and wrote `output`, or exited 2 with one sentence.
fn ran_or_refused(
    args: &[String],
    (code, stderr): (i32, String),
    output: &std::path::Path,
) -> Result<(), TestCaseError> {
    prop_assert!(code == 0 || code == 2, "exit {code} for {args:?}: {stderr}");
    if code == 2 {
        prop_assert!(
            one_sentence(&stderr),
            "not one sentence for {args:?}: {stderr}"
        );
    } else {
        prop_assert!(output.exists(), "no {} for {args:?}", output.display());
    }
    Ok(())
}

/// Whether `stderr` is a refusal in one sentence: a first line `error: …`, and after it at most
/// the argument parser's hint.
fn one_sentence(stderr: &str) -> bool {
    let mut lines = stderr.lines().filter(|l| !l.trim().is_empty());
    lines.next().is_some_and(|l| l.starts_with("error: "))
        && lines.all(|l| l.starts_with("For more information") || l.starts_with("Usage: "))
}

proptest! {
    #![proptest_config(fixed(48))]

    #[test]
    fn every_draw_runs_or_is_refused_in_one_sentence(d in draw()) {
        let out = scratch("draw");
        let args = d.args(&out);
        let outcome = run_limited(&args, Some(d.allowed_bytes()));
        ran_or_refused(&args, outcome, &out.join("summary.json"))?;
    }
}

/// One draw of `clump render`'s flags: a small system drawn at one or two times, with any
/// view, colouring and size, valid or not.
#[derive(Debug, Clone)]
struct RenderDraw {
    model: &'static str,
    dim: usize,
    phi: f64,
    n: u32,
    at: Vec<f64>,
    size: (u32, u32),
    color: &'static str,
    palette: &'static str,
    supersample: u32,
    crop: Option<[f64; 4]>,
    slab: Option<(&'static str, f64, f64)>,
    camera: Option<(f64, f64, f64)>,
    spacetime: Option<u32>,
}

fn render_draw() -> impl Strategy<Value = RenderDraw> {
    let colors = prop::sample::select(vec!["mass", "diameter", "speed", "density"]);
    // Mostly valid values, some not: each must be drawn or refused in one sentence.
    let palettes = prop::sample::select(vec!["viridis", "inferno", "turbo", "cividis", "nonsense"]);
    let axes = prop::sample::select(vec!["x", "y", "z", "z", "w"]);
    let sorted = |(a, b): (f64, f64)| (a.min(b), a.max(b));
    (
        (prop::bool::ANY, 1usize..=3, -6.0..-0.4f64, 2u32..3000),
        (
            prop::collection::vec(0.0..3.0f64, 1..3),
            (1u32..700, 1u32..700),
        ),
        (colors, palettes, prop::option::weighted(0.9, 1u32..4)),
        (
            prop::option::of((
                (-20.0..120.0f64, -20.0..120.0f64),
                (-20.0..120.0f64, -20.0..120.0f64),
            )),
            prop::option::of((axes, (-10.0..100.0f64, -10.0..100.0f64))),
            prop::option::of((-400.0..400.0f64, -100.0..100.0f64, 1.0..500.0f64)),
            prop::option::weighted(0.2, 1u32..400),
        ),
    )
        .prop_map(
            move |((bam, dim, log_phi, n), (at, size), (color, palette, supersample), view)| {
                let (crop, slab, camera, spacetime) = view;
                RenderDraw {
                    model: if bam { "bam" } else { "ggm" },
                    dim,
                    phi: 10f64.powf(log_phi),
                    n,
                    at,
                    size,
                    color,
                    palette,
                    supersample: supersample.unwrap_or(0),
                    // The flags of other dimensions are refused; draw them now and then.
                    crop: crop.filter(|_| dim < 3 || n % 7 == 0).map(|(x, y)| {
                        let ((x0, x1), (y0, y1)) = (sorted(x), sorted(y));
                        [x0, y0, x1, y1]
                    }),
                    slab: slab
                        .filter(|_| dim == 3 || n % 7 == 0)
                        .map(|(axis, range)| {
                            let (low, high) = sorted(range);
                            (axis, low, high)
                        }),
                    camera: camera.filter(|_| dim == 3 || n % 7 == 0),
                    spacetime: spacetime.filter(|_| dim == 1 || n % 7 == 0),
                }
            },
        )
}

impl RenderDraw {
    fn args(&self, out: &std::path::Path) -> Vec<String> {
        let join = |v: &[f64]| v.iter().map(f64::to_string).collect::<Vec<_>>().join(",");
        let mut args: Vec<String> = vec![
            "render".into(),
            "--quiet".into(),
            "--model".into(),
            self.model.into(),
            "--dim".into(),
            self.dim.to_string(),
            "--phi".into(),
            self.phi.to_string(),
            "--n".into(),
            self.n.to_string(),
            "--at".into(),
            join(&self.at),
            "--width".into(),
            self.size.0.to_string(),
            "--height".into(),
            self.size.1.to_string(),
            "--color".into(),
            self.color.into(),
            "--palette".into(),
            self.palette.into(),
            "--supersample".into(),
            self.supersample.to_string(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ];
        // Values that start with a minus sign are taken as values, not flags.
        if let Some(crop) = self.crop {
            args.extend(["--crop".into(), join(&crop)]);
        }
        if let Some((axis, low, high)) = self.slab {
            args.extend(["--slab".into(), format!("{axis},{low},{high}")]);
        }
        if let Some((yaw, pitch, distance)) = self.camera {
            args.extend([
                "--yaw".into(),
                yaw.to_string(),
                "--pitch".into(),
                pitch.to_string(),
                "--distance".into(),
                distance.to_string(),
            ]);
        }
        if let Some(rows) = self.spacetime {
            args.extend(["--spacetime".into(), rows.to_string()]);
        }
        args
    }
}

proptest! {
    #![proptest_config(fixed(24))]

    #[test]
    fn every_render_draw_draws_or_is_refused_in_one_sentence(d in render_draw()) {
        if !common::have_adapter("every_render_draw_draws_or_is_refused_in_one_sentence") {
            return Ok(());
        }
        let out = scratch("render-draw");
        let args = d.args(&out);
        let outcome = run_limited(&args, None);
        ran_or_refused(&args, outcome, &out)?;
    }
}
