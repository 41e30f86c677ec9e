//! The input space of `clump run`, drawn at random: every draw either runs or is refused with
//! exit status 2 and one sentence, never a panic, an abort or more memory than the run's own
//! estimate (the engine's bytes per particle plus what its cluster search holds).

mod common;

use std::io::Read;
use std::process::Stdio;

use clump::observe::ClusterDefinition;
use clump::observe::sensitivity::search_bytes_per_particle;
use clump::sim::{CollapseGuard, Model, SimConfig, SystemSize, VelocityDistribution};
use proptest::prelude::*;

use common::{command, scratch};

/// What the memory check allows a particle, as `clump run` estimates it.
const ENGINE_BYTES_PER_PARTICLE: f64 = 400.0;

/// The resident memory of a process that does nothing yet: the binary and its libraries.
const BASE_BYTES: f64 = 96.0 * (1 << 20) as f64;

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
    fn args(&self, out: &std::path::Path) -> Vec<String> {
        let unit = [1.0, std::f64::consts::PI / 4.0, std::f64::consts::PI / 6.0][self.dim - 1];
        let size = if self.by_count {
            ["--n".to_string(), format!("{}", self.n)]
        } else {
            let side = (self.n * unit / self.phi).powf(1.0 / self.dim as f64);
            ["--box".to_string(), format!("{side}")]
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
        let size = if self.by_count {
            SystemSize::Particles(self.n as usize)
        } else {
            let unit = [1.0, std::f64::consts::PI / 4.0, std::f64::consts::PI / 6.0][self.dim - 1];
            SystemSize::BoxSide((self.n * unit / self.phi).powf(1.0 / self.dim as f64))
        };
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

/// Runs `clump ARGS`; its exit status, standard error and peak resident bytes.
#[expect(
    clippy::zombie_processes,
    reason = "wait4 reaps the child, which is how its own peak memory is read"
)]
fn run_measured(args: &[String]) -> (i32, String, f64) {
    let mut child = command()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("clump starts");
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value for wait4 to fill in.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: the child is ours and not yet reaped; wait4 reaps it and fills `usage`.
    let pid = unsafe { libc::wait4(child.id() as i32, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as i32, "wait4 failed");
    let code = if libc::WIFEXITED(status) {
        libc::WEXITSTATUS(status)
    } else {
        128 + libc::WTERMSIG(status)
    };
    (code, stderr, usage.ru_maxrss as f64 * 1024.0)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn every_draw_runs_or_is_refused_in_one_sentence(d in draw()) {
        let out = scratch("draw");
        let args = d.args(&out);
        let (code, stderr, peak) = run_measured(&args);
        prop_assert!(code == 0 || code == 2, "exit {code} for {args:?}: {stderr}");
        if code == 2 {
            let lines: Vec<&str> = stderr.lines().collect();
            prop_assert!(
                lines.len() == 1 && lines[0].starts_with("error: "),
                "not one sentence for {args:?}: {stderr}"
            );
        } else {
            prop_assert!(out.join("summary.json").is_file(), "no summary for {args:?}");
        }
        let allowed = d.allowed_bytes();
        prop_assert!(
            peak <= allowed,
            "{args:?} took {:.1} MB, more than the {:.1} MB estimated",
            peak / 1e6,
            allowed / 1e6
        );
    }
}
