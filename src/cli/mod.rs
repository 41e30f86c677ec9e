//! The command line: argument types shared by the subcommands, and their validation.

pub mod bench;
pub mod ensemble;
pub mod paper;
pub mod render;
pub mod run;

use clap::{Args, Parser, Subcommand};

use crate::observe::ClusterDefinition;
use crate::observe::clusters::unit_diameter_volume;
use crate::sim::{
    AnySimulation, CollapseGuard, Model, SimConfig, SimError, SystemSize, VelocityDistribution,
};

#[derive(Parser, Debug)]
#[command(name = "clump", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Simulate one system and write its time series and summary.
    #[command(allow_negative_numbers = true)]
    Run(run::RunArgs),
    /// Measure engine throughput on the standard systems.
    Bench(bench::BenchArgs),
    /// Simulate one system and draw it at chosen times (PNG), as a movie (GIF, MP4), or as a
    /// 1D space-time diagram.
    #[command(allow_negative_numbers = true)]
    Render(render::RenderArgs),
    /// Ensemble-average runs and measure their exponents, with tables and figures.
    Analyze(crate::analysis::AnalyzeArgs),
    /// Watch a system cluster live in a window (the default without a subcommand).
    #[command(allow_negative_numbers = true)]
    Explore(crate::explorer::ExploreArgs),
    /// Reproduce a table or figure of the paper: run its ensembles, analyse them, and write
    /// OUT/TARGET.md with the figures.
    Paper(paper::PaperArgs),
}

/// Bad input: reported as one sentence with exit status 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

pub fn usage(message: impl Into<String>) -> anyhow::Error {
    UsageError(message.into()).into()
}

/// `clump analyze`. Missing, malformed or mismatched runs and bad options are the user's input
/// (exit status 2); failing to write or draw the results is not.
pub fn analyze(args: &crate::analysis::AnalyzeArgs) -> anyhow::Result<()> {
    use crate::analysis::AnalysisError as E;
    match crate::analysis::run_analyze(args) {
        Ok(_) => Ok(()),
        Err(
            e @ (E::Read { .. }
            | E::BadFile { .. }
            | E::NotARunDirectory { .. }
            | E::SampleTimesDiffer { .. }
            | E::Input(_)),
        ) => Err(usage(e.to_string())),
        Err(e @ (E::Write { .. } | E::Plot { .. })) => Err(e.into()),
    }
}

/// The flags that define a system, shared by every command that builds one.
#[derive(Args, Clone, Debug, Default)]
pub struct ModelArgs {
    /// bam (ballistic aggregation) or ggm (granular gas)
    #[arg(long)]
    pub model: Option<Model>,
    /// Space dimension: 1, 2 or 3
    #[arg(long)]
    pub dim: Option<usize>,
    /// Packing fraction φ = N x_d / L^d, with x_d = 1, π/4, π/6
    #[arg(long)]
    pub phi: Option<f64>,
    /// Number of particles (give this or --box)
    #[arg(long)]
    pub n: Option<usize>,
    /// Box side L in initial diameters (give this or --n)
    #[arg(long = "box")]
    pub box_len: Option<f64>,
    /// Coefficient of restitution of the granular gas, in (0, 1]
    #[arg(long, default_value_t = 0.8)]
    pub e: f64,
    /// Random seed
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Collapse guard (TC model): a collision within this time of a particle's previous one is
    /// elastic; 0 switches it off
    #[arg(long, default_value_t = CollapseGuard::default().tc)]
    pub tc: f64,
    /// Collapse guard: collisions with normal relative speed below this are elastic; 0 is off
    #[arg(long, default_value_t = 0.0)]
    pub elastic_below: f64,
    /// Initial velocity distribution: gaussian or uniform
    #[arg(long, default_value = "gaussian")]
    pub velocities: VelocityDistribution,
}

impl ModelArgs {
    pub fn to_config(&self) -> anyhow::Result<SimConfig> {
        let model = self
            .model
            .ok_or_else(|| usage("--model is required: bam or ggm"))?;
        let dim = self
            .dim
            .ok_or_else(|| usage("--dim is required: 1, 2 or 3"))?;
        let phi = self
            .phi
            .ok_or_else(|| usage("--phi is required: a packing fraction in (0, 1)"))?;
        let size = match (self.n, self.box_len) {
            (Some(n), None) => SystemSize::Particles(n),
            (None, Some(l)) => SystemSize::BoxSide(l),
            (Some(_), Some(_)) => {
                return Err(usage("--n and --box both given; give exactly one of them"));
            }
            (None, None) => return Err(usage("give exactly one of --n or --box")),
        };
        // Checked before anything is built, with the flags that set the count.
        match size {
            SystemSize::Particles(n) => check_memory(n as f64, &size_flags(size, phi))?,
            SystemSize::BoxSide(l)
                if l > 0.0 && phi > 0.0 && phi < 1.0 && (1..=3).contains(&dim) =>
            {
                let count = phi * l.powi(dim as i32) / unit_diameter_volume(dim);
                check_memory(count, &size_flags(size, phi))?;
            }
            SystemSize::BoxSide(_) => {}
        }
        let guard = CollapseGuard {
            tc: self.tc,
            elastic_below: self.elastic_below,
        };
        let config = SimConfig::new(
            model,
            dim,
            phi,
            size,
            self.e,
            guard,
            self.seed,
            self.velocities,
        )
        .map_err(|e| usage(e.to_string()))?;
        Ok(config)
    }
}

/// Engine memory per particle, with room for the initialisation and the cluster grid.
const BYTES_PER_PARTICLE_ESTIMATE: u64 = 400;

/// The simulation of `config` at t = 0. A system that cannot be set up at all (no arrangement
/// of its spheres fits, or its box is under two diameters) is the flags' fault: a usage error.
pub(crate) fn set_up(config: &SimConfig) -> anyhow::Result<AnySimulation> {
    AnySimulation::new(config).map_err(|e| match e {
        SimError::Crowded { .. } | SimError::FiniteSize { .. } => usage(e.to_string()),
        e => e.into(),
    })
}

/// The flags that set a system's size, as a refusal names them.
pub(crate) fn size_flags(size: SystemSize, phi: f64) -> String {
    match size {
        SystemSize::Particles(n) => format!("--n {n}"),
        SystemSize::BoxSide(l) => format!("--box {l} at --phi {phi}"),
    }
}

/// Refuses a system of `count` particles (set by `flags`) that would not fit in memory.
fn check_memory(count: f64, flags: &str) -> anyhow::Result<()> {
    check_memory_with(count, flags, 0.0)
}

/// [`check_memory`] with `extra` bytes per particle beyond the engine's.
pub(crate) fn check_memory_with(count: f64, flags: &str, extra: f64) -> anyhow::Result<()> {
    let needed = count * (BYTES_PER_PARTICLE_ESTIMATE as f64 + extra);
    if let Some(available) = available_memory()
        && needed > available as f64
    {
        let gib = |bytes: f64| {
            let gib = bytes / (1u64 << 30) as f64;
            if gib < 1e4 {
                format!("{gib:.1}")
            } else {
                format!("{gib:.2e}")
            }
        };
        return Err(usage(format!(
            "{flags}: {count:.4e} particles need about {} GiB of memory but only {} GiB is available",
            gib(needed),
            gib(available as f64)
        )));
    }
    if count > crate::sim::cells::MAX_PARTICLES as f64 {
        return Err(usage(format!(
            "{flags} gives {count:.4e} particles, too many; at most {}",
            crate::sim::cells::MAX_PARTICLES
        )));
    }
    Ok(())
}

fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// How the granular gas's clusters are found.
#[derive(Args, Clone, Debug, Default)]
pub struct ClusterArgs {
    /// Packing-fraction threshold of a cluster (default 0.5, 0.31, 0.21 in d = 1, 2, 3)
    #[arg(long)]
    pub phi_c: Option<f64>,
    /// Side of the cluster grid's cells, in initial diameters
    #[arg(long, default_value_t = 1.0)]
    pub cluster_cell: f64,
}

impl ClusterArgs {
    pub fn definition(&self, dim: usize) -> anyhow::Result<ClusterDefinition> {
        let mut def = ClusterDefinition::paper(dim);
        if let Some(phi_c) = self.phi_c {
            if !(phi_c > 0.0 && phi_c < 1.0) {
                return Err(usage(format!(
                    "--phi-c {phi_c} must lie strictly between 0 and 1"
                )));
            }
            def.phi_c = phi_c;
        }
        // A cell far below a diameter holds no meaning the recipe can give, and a grid of such
        // cells would number more than an index holds.
        if !(self.cluster_cell >= 0.01 && self.cluster_cell.is_finite()) {
            return Err(usage(format!(
                "--cluster-cell {} must be a finite length of at least 0.01 diameters",
                self.cluster_cell
            )));
        }
        def.cell = self.cluster_cell;
        Ok(def)
    }
}
