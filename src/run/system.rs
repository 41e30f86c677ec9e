//! A system set up for a run: its engine at t = 0, with what it will hold in memory checked
//! against what the machine has before anything is allocated.

use crate::error::usage;
use crate::sim::{
    AnySimulation, CollapseGuard, Model, SimConfig, SimError, SystemSize, VelocityDistribution,
    unit_diameter_volume,
};

/// Engine memory per particle, with room for the initialisation and the cluster grid.
const BYTES_PER_PARTICLE_ESTIMATE: u64 = 400;

/// The simulation of `config` at t = 0. A system that cannot be set up at all (no arrangement
/// of its spheres fits, or its box is under two diameters) is the flags' fault: a usage error.
pub fn set_up(config: &SimConfig) -> anyhow::Result<AnySimulation> {
    AnySimulation::new(config).map_err(|e| match e {
        SimError::Crowded { .. } | SimError::FiniteSize { .. } => usage(e.to_string()),
        e => e.into(),
    })
}

/// The flags that set a system's size, as a refusal names them.
pub fn size_flags(size: SystemSize, phi: f64) -> String {
    match size {
        SystemSize::Particles(n) => format!("--n {n}"),
        SystemSize::BoxSide(l) => format!("--box {l} at --phi {phi}"),
    }
}

/// Refuses a system of `count` particles (set by `flags`) that would not fit in memory.
pub fn check_memory(count: f64, flags: &str) -> anyhow::Result<()> {
    check_memory_with(count, flags, 0.0)
}

/// [`check_memory`] with `extra` bytes per particle beyond the engine's.
pub fn check_memory_with(count: f64, flags: &str, extra: f64) -> anyhow::Result<()> {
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

/// A system as a user gives it: on the command line, in a preset file or in the explorer's
/// form. The model, dimension, packing fraction and size may be missing, and a refusal says
/// which; the rest have defaults ([`SystemSpec::default`], which the flags' defaults are).
/// Refusals name each value by its flag, which is also its preset key.
#[derive(Clone, Debug, PartialEq)]
pub struct SystemSpec {
    pub model: Option<Model>,
    pub dim: Option<usize>,
    pub phi: Option<f64>,
    pub n: Option<usize>,
    pub box_len: Option<f64>,
    pub e: f64,
    pub seed: u64,
    pub tc: f64,
    pub elastic_below: f64,
    pub velocities: VelocityDistribution,
}

impl Default for SystemSpec {
    fn default() -> Self {
        Self {
            model: None,
            dim: None,
            phi: None,
            n: None,
            box_len: None,
            e: 0.8,
            seed: 1,
            tc: CollapseGuard::default().tc,
            elastic_below: 0.0,
            velocities: VelocityDistribution::Gaussian,
        }
    }
}

impl SystemSpec {
    /// The validated configuration, its memory checked against the machine's.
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
