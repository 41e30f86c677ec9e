//! The command line: argument types shared by the subcommands, and their validation.

pub mod analyze;
pub mod bench;
pub mod explore;
pub mod paper;
pub mod progress;
pub mod render;
pub mod run;

use clap::{Args, Parser, Subcommand};

pub use crate::error::{UsageError, usage};
use crate::observe::ClusterDefinition;
use crate::run::system::SystemSpec;
use crate::sim::{Model, SimConfig, VelocityDistribution};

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
    Analyze(analyze::AnalyzeArgs),
    /// Watch a system cluster live in a window (the default without a subcommand).
    #[command(allow_negative_numbers = true)]
    Explore(explore::ExploreArgs),
    /// Reproduce a table or figure of the paper: run its ensembles, analyse them, and write
    /// OUT/TARGET.md with the figures.
    Paper(paper::PaperArgs),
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
    #[arg(long, default_value_t = SystemSpec::default().e)]
    pub e: f64,
    /// Random seed
    #[arg(long, default_value_t = SystemSpec::default().seed)]
    pub seed: u64,
    /// Collapse guard (TC model): a collision within this time of a particle's previous one is
    /// elastic; 0 switches it off
    #[arg(long, default_value_t = SystemSpec::default().tc)]
    pub tc: f64,
    /// Collapse guard: collisions with normal relative speed below this are elastic; 0 is off
    #[arg(long, default_value_t = SystemSpec::default().elastic_below)]
    pub elastic_below: f64,
    /// Initial velocity distribution: gaussian or uniform
    #[arg(long, default_value = "gaussian")]
    pub velocities: VelocityDistribution,
}

impl ModelArgs {
    /// The system these flags give.
    pub fn spec(&self) -> SystemSpec {
        SystemSpec {
            model: self.model,
            dim: self.dim,
            phi: self.phi,
            n: self.n,
            box_len: self.box_len,
            e: self.e,
            seed: self.seed,
            tc: self.tc,
            elastic_below: self.elastic_below,
            velocities: self.velocities,
        }
    }

    pub fn to_config(&self) -> anyhow::Result<SimConfig> {
        self.spec().to_config()
    }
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

#[cfg(test)]
mod tests {
    use clap::{Args, FromArgMatches};

    use super::ModelArgs;
    use crate::run::system::SystemSpec;

    /// A flag left out means what a key left out of a preset or the explorer's form means.
    #[test]
    fn the_model_flags_default_to_the_system_specs_defaults() {
        let command = ModelArgs::augment_args(clap::Command::new("x"));
        let matches = command.try_get_matches_from(["x"]).unwrap();
        let args = ModelArgs::from_arg_matches(&matches).unwrap();
        assert_eq!(args.spec(), SystemSpec::default());
    }
}
