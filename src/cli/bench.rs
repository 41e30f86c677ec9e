//! `clump bench`: engine throughput on the standard systems, with the equilibration outside the
//! timed part, then whole runs as `clump run` makes them, with and without their sampling.
//!
//! Each system runs in a process of its own (this binary again, with `--system`), so that its
//! peak memory is its own and its speed does not depend on what ran before it: in one process,
//! the heap left by the 3D systems makes the identical 2D and 1D code of two builds differ by
//! 10%.

use std::process::Command;
use std::time::Instant;

use anyhow::Context;
use clap::Args;

use crate::sim::{
    AnySimulation, CollapseGuard, Model, SimConfig, SystemSize, VelocityDistribution,
};

#[derive(Args, Clone, Debug)]
pub struct BenchArgs {
    /// Ten times fewer particles and collisions: a check that the benchmark runs, not a figure
    #[arg(long)]
    pub quick: bool,
    /// Run only the systems whose name contains this text
    #[arg(long)]
    pub only: Option<String>,
    /// Timed collisions per particle (at least 10⁶ collisions in all, so that small systems are
    /// timed long enough to mean something)
    #[arg(long, default_value_t = 10.0)]
    pub collisions_per_particle: f64,
    /// Run exactly this system, here: how the benchmark runs each system in a process of its own
    #[arg(long, hide = true)]
    pub system: Option<String>,
}

struct System {
    name: &'static str,
    model: Model,
    dim: usize,
    phi: f64,
    n: usize,
    e: f64,
    /// Aggregation is timed as a whole run to this time instead of per collision.
    t_end: Option<f64>,
}

/// The standard systems in every dimension, with the size scaling of the 3D elastic gas at
/// φ = 0.3 (N = 4000 to 10⁶, the sizes of Smallenburg's published scaling).
const SYSTEMS: [System; 12] = [
    System {
        name: "3d-elastic-phi0.3",
        model: Model::Ggm,
        dim: 3,
        phi: 0.3,
        n: 100_000,
        e: 1.0,
        t_end: None,
    },
    System {
        name: "3d-elastic-phi0.1",
        model: Model::Ggm,
        dim: 3,
        phi: 0.1,
        n: 100_000,
        e: 1.0,
        t_end: None,
    },
    System {
        name: "3d-ggm-e0.8-phi0.3",
        model: Model::Ggm,
        dim: 3,
        phi: 0.3,
        n: 100_000,
        e: 0.8,
        t_end: None,
    },
    System {
        name: "2d-elastic-phi0.3",
        model: Model::Ggm,
        dim: 2,
        phi: 0.3,
        n: 100_000,
        e: 1.0,
        t_end: None,
    },
    System {
        name: "2d-ggm-e0.8-phi0.3",
        model: Model::Ggm,
        dim: 2,
        phi: 0.3,
        n: 100_000,
        e: 0.8,
        t_end: None,
    },
    System {
        name: "1d-elastic-phi0.3",
        model: Model::Ggm,
        dim: 1,
        phi: 0.3,
        n: 100_000,
        e: 1.0,
        t_end: None,
    },
    System {
        name: "1d-ggm-e0.8-phi0.3",
        model: Model::Ggm,
        dim: 1,
        phi: 0.3,
        n: 100_000,
        e: 0.8,
        t_end: None,
    },
    System {
        name: "3d-4k-elastic-phi0.3",
        model: Model::Ggm,
        dim: 3,
        phi: 0.3,
        n: 4_000,
        e: 1.0,
        t_end: None,
    },
    System {
        name: "3d-32k-elastic-phi0.3",
        model: Model::Ggm,
        dim: 3,
        phi: 0.3,
        n: 32_000,
        e: 1.0,
        t_end: None,
    },
    System {
        name: "3d-256k-elastic-phi0.3",
        model: Model::Ggm,
        dim: 3,
        phi: 0.3,
        n: 256_000,
        e: 1.0,
        t_end: None,
    },
    System {
        name: "3d-1M-elastic-phi0.3",
        model: Model::Ggm,
        dim: 3,
        phi: 0.3,
        n: 1_000_000,
        e: 1.0,
        t_end: None,
    },
    System {
        name: "2d-bam-phi0.08-t1000",
        model: Model::Bam,
        dim: 2,
        phi: 0.08,
        n: 100_000,
        e: 1.0,
        t_end: Some(1000.0),
    },
];

const MIN_TIMED_COLLISIONS: f64 = 1e6;

/// A whole `clump run` as users run it, timed with its default sampling and with one sample
/// per decade: the difference is what sampling costs.
struct WholeRun {
    name: &'static str,
    args: &'static [&'static str],
    /// The same run at about a tenth of the particles (`--quick`).
    quick: &'static [&'static str],
}

const WHOLE_RUNS: [WholeRun; 2] = [
    WholeRun {
        name: "run-3d-elastic-phi0.1",
        args: &[
            "--model", "ggm", "--e", "1", "--dim", "3", "--phi", "0.1", "--n", "100000", "--t-end",
            "10",
        ],
        quick: &[
            "--model", "ggm", "--e", "1", "--dim", "3", "--phi", "0.1", "--n", "10000", "--t-end",
            "10",
        ],
    },
    // The paper's 3D granular gas (L = 120, 330,024 spheres) through Haff's regime.
    WholeRun {
        name: "run-3d-ggm-paper-box",
        args: &[
            "--model", "ggm", "--e", "0.8", "--dim", "3", "--phi", "0.1", "--box", "120",
            "--t-end", "1000",
        ],
        quick: &[
            "--model", "ggm", "--e", "0.8", "--dim", "3", "--phi", "0.1", "--box", "56", "--t-end",
            "100",
        ],
    },
];

pub fn execute(args: &BenchArgs) -> anyhow::Result<()> {
    if let Some(name) = &args.system {
        let system = SYSTEMS
            .iter()
            .find(|s| s.name == name)
            .with_context(|| format!("no benchmark system named {name}"))?;
        return run_system(system, args);
    }
    println!(
        "{:<24} {:>9} {:>13} {:>11} {:>10} {:>11} {:>10} {:>13} {:>11}",
        "system",
        "N",
        "collisions/s",
        "events/coll",
        "bytes/part",
        "peak B/part",
        "wall s",
        "coll/cpu-s",
        "cross/stale"
    );
    let exe = std::env::current_exe().context("cannot find this program to run the systems")?;
    for system in &SYSTEMS {
        if args
            .only
            .as_deref()
            .is_some_and(|only| !system.name.contains(only))
        {
            continue;
        }
        let mut child = Command::new(&exe);
        child.args([
            "bench",
            "--system",
            system.name,
            "--collisions-per-particle",
            &args.collisions_per_particle.to_string(),
        ]);
        if args.quick {
            child.arg("--quick");
        }
        // The child's errors go straight to the terminal; its row comes back here.
        let output = child
            .stderr(std::process::Stdio::inherit())
            .output()
            .with_context(|| format!("cannot run the benchmark of {}", system.name))?;
        anyhow::ensure!(
            output.status.success(),
            "the benchmark of {} failed ({})",
            system.name,
            output.status
        );
        print!("{}", String::from_utf8_lossy(&output.stdout));
    }
    time_whole_runs(args, &exe)
}

/// Times each of [`WHOLE_RUNS`] twice, by default sampling and at one sample per decade, and
/// prints the share of the default run's wall time that its sampling takes.
fn time_whole_runs(args: &BenchArgs, exe: &std::path::Path) -> anyhow::Result<()> {
    let selected: Vec<&WholeRun> = WHOLE_RUNS
        .iter()
        .filter(|r| {
            args.only
                .as_deref()
                .is_none_or(|only| r.name.contains(only))
        })
        .collect();
    if selected.is_empty() {
        return Ok(());
    }
    println!(
        "\n{:<24} {:>13} {:>13} {:>9} {:>13}",
        "whole run", "wall s 30/dec", "wall s 1/dec", "sampling", "collisions/s"
    );
    let scratch = std::env::temp_dir().join(format!("clump-bench-{}", std::process::id()));
    for run in selected {
        let flags = if args.quick { run.quick } else { run.args };
        let mut timed = Vec::new();
        for per_decade in ["30", "1"] {
            let out = scratch.join(per_decade);
            let started = Instant::now();
            let output = Command::new(exe)
                .arg("run")
                .args(flags)
                .args(["--samples-per-decade", per_decade, "--quiet", "--force"])
                .arg("--out")
                .arg(&out)
                .stderr(std::process::Stdio::inherit())
                .output()
                .with_context(|| format!("cannot run {}", run.name))?;
            let wall = started.elapsed().as_secs_f64();
            anyhow::ensure!(
                output.status.success(),
                "the run {} failed ({})",
                run.name,
                output.status
            );
            let summary: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("summary.json"))?)?;
            timed.push((wall, summary["collisions"].as_f64().unwrap_or(0.0)));
        }
        let [(sampled, collisions), (bare, _)] = [timed[0], timed[1]];
        println!(
            "{:<24} {:>13.2} {:>13.2} {:>8.0}% {:>13.3e}",
            run.name,
            sampled,
            bare,
            100.0 * (sampled - bare) / sampled,
            collisions / sampled
        );
    }
    let _ = std::fs::remove_dir_all(&scratch);
    Ok(())
}

/// Builds, equilibrates and times one system and prints its row.
fn run_system(system: &System, args: &BenchArgs) -> anyhow::Result<()> {
    let resident_before = resident_bytes("VmRSS:");
    let n = if args.quick { system.n / 10 } else { system.n };
    let config = SimConfig::new(
        system.model,
        system.dim,
        system.phi,
        SystemSize::Particles(n),
        system.e,
        CollapseGuard::default(),
        1,
        VelocityDistribution::Gaussian,
    )?;
    let mut sim = AnySimulation::new(&config)?;
    // Taken before the run: aggregation frees most of its memory as spheres merge.
    let bytes = sim.bytes();
    let started;
    let cpu_started;
    let before;
    if let Some(t_end) = system.t_end {
        before = sim.counters();
        started = Instant::now();
        cpu_started = cpu_seconds();
        sim.advance_to(t_end)?;
    } else {
        sim.advance_collisions(n as u64)?;
        before = sim.counters();
        started = Instant::now();
        cpu_started = cpu_seconds();
        let least = if args.quick {
            0.0
        } else {
            MIN_TIMED_COLLISIONS
        };
        let timed = (args.collisions_per_particle * n as f64).max(least);
        sim.advance_collisions(timed as u64)?;
    }
    let wall = started.elapsed().as_secs_f64();
    let cpu = cpu_seconds()
        .zip(cpu_started)
        .map(|(end, start)| end - start);
    // What the system added to the process at its peak (set-up and re-sorts included), over
    // what the process held before it.
    let peak = resident_bytes("VmHWM:")
        .zip(resident_before)
        .map_or("-".into(), |(peak, before)| {
            format!("{:.1}", peak.saturating_sub(before) as f64 / n as f64)
        });
    let after = sim.counters();
    let collisions = after.collisions - before.collisions;
    println!(
        "{:<24} {:>9} {:>13.3e} {:>11.3} {:>10.1} {:>11} {:>10.2} {:>13} {:>5.2}/{:<5.2}",
        system.name,
        n,
        collisions as f64 / wall,
        (after.events - before.events) as f64 / collisions.max(1) as f64,
        bytes as f64 / n as f64,
        peak,
        wall,
        cpu.map_or("-".into(), |c| format!("{:.3e}", collisions as f64 / c)),
        (after.cell_crossings - before.cell_crossings) as f64 / collisions.max(1) as f64,
        (after.stale_events - before.stale_events) as f64 / collisions.max(1) as f64,
    );
    Ok(())
}

/// A memory figure of this process from /proc/self/status (`VmRSS:` now, `VmHWM:` its peak).
fn resident_bytes(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    Some(line.split_whitespace().nth(1)?.parse::<u64>().ok()? * 1024)
}

/// CPU time of the calling thread so far (from /proc, nanosecond resolution): throughput per CPU
/// second is far less disturbed than per wall second when other jobs share the cores.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    Some(stat.split_whitespace().next()?.parse::<f64>().ok()? * 1e-9)
}
