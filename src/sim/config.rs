//! What defines a simulation, validated before any work starts.

use serde::{Deserialize, Serialize};
use std::str::FromStr;

use super::collide::{CollapseGuard, CollisionRule};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// Ballistic aggregation: spheres merge on contact.
    Bam,
    /// Freely cooling granular gas with restitution e.
    Ggm,
}

impl FromStr for Model {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "bam" => Ok(Model::Bam),
            "ggm" => Ok(Model::Ggm),
            _ => Err(format!("'{s}' is not a model; use bam or ggm")),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum VelocityDistribution {
    #[default]
    Gaussian,
    /// Each component uniform in a symmetric interval (before rescaling to kT = 1).
    Uniform,
}

impl FromStr for VelocityDistribution {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "gaussian" => Ok(Self::Gaussian),
            "uniform" => Ok(Self::Uniform),
            _ => Err(format!(
                "'{s}' is not a velocity distribution; use gaussian or uniform"
            )),
        }
    }
}

/// The system size as the user gives it: a particle count or a box side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SystemSize {
    Particles(usize),
    BoxSide(f64),
}

/// Volume of a sphere of unit diameter in `dim` dimensions: 1, π/4, π/6.
pub fn unit_diameter_volume(dim: usize) -> f64 {
    match dim {
        1 => 1.0,
        2 => std::f64::consts::PI / 4.0,
        _ => std::f64::consts::PI / 6.0,
    }
}

/// Highest packing fraction the initialisation reaches in each dimension: random gaps in 1D, and
/// random insertion or a melted simple lattice in 2D and 3D (whose close packing is π/4 and π/6).
pub fn max_initial_phi(dim: usize) -> f64 {
    match dim {
        1 => 0.95,
        2 => 0.70,
        _ => 0.48,
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    pub model: Model,
    pub dim: usize,
    pub n: usize,
    pub box_len: f64,
    /// The packing fraction N x_d / L^d actually simulated (rounding N from a box side moves it).
    pub phi: f64,
    pub e: f64,
    pub guard: CollapseGuard,
    pub seed: u64,
    pub velocities: VelocityDistribution,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ConfigError {
    #[error("--dim {0} is not supported; use 1, 2 or 3")]
    Dimension(usize),
    #[error("--phi {0} is not a packing fraction; it must lie strictly between 0 and 1")]
    Phi(f64),
    #[error("--phi {phi} is beyond what the initialisation reaches in {dim}D (at most {max})")]
    PhiUnreachable { phi: f64, dim: usize, max: f64 },
    #[error("--n {0} is too few; at least 2 particles are needed")]
    TooFewParticles(usize),
    #[error("--box {0} must be a finite positive length")]
    BoxSide(f64),
    #[error("--box {box_len} at --phi {phi} holds {n} particle(s); at least 2 are needed")]
    BoxTooSmall { box_len: f64, phi: f64, n: usize },
    #[error("--e {0} is not a restitution coefficient; it must lie in (0, 1]")]
    Restitution(f64),
    #[error("--tc {0} must be a finite duration ≥ 0")]
    Tc(f64),
    #[error("--elastic-below {0} must be a finite speed ≥ 0")]
    ElasticBelow(f64),
}

impl SimConfig {
    /// Validates the parameters and derives the one of N and L that was not given.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        model: Model,
        dim: usize,
        phi: f64,
        size: SystemSize,
        e: f64,
        guard: CollapseGuard,
        seed: u64,
        velocities: VelocityDistribution,
    ) -> Result<Self, ConfigError> {
        if !(1..=3).contains(&dim) {
            return Err(ConfigError::Dimension(dim));
        }
        if !(phi > 0.0 && phi < 1.0) {
            return Err(ConfigError::Phi(phi));
        }
        let max = max_initial_phi(dim);
        if phi > max {
            return Err(ConfigError::PhiUnreachable { phi, dim, max });
        }
        if model == Model::Ggm && !(e > 0.0 && e <= 1.0) {
            return Err(ConfigError::Restitution(e));
        }
        if !(guard.tc >= 0.0 && guard.tc.is_finite()) {
            return Err(ConfigError::Tc(guard.tc));
        }
        if !(guard.elastic_below >= 0.0 && guard.elastic_below.is_finite()) {
            return Err(ConfigError::ElasticBelow(guard.elastic_below));
        }
        let x = unit_diameter_volume(dim);
        let (n, box_len) = match size {
            SystemSize::Particles(n) => {
                if n < 2 {
                    return Err(ConfigError::TooFewParticles(n));
                }
                (n, (n as f64 * x / phi).powf(1.0 / dim as f64))
            }
            SystemSize::BoxSide(l) => {
                if !(l > 0.0 && l.is_finite()) {
                    return Err(ConfigError::BoxSide(l));
                }
                let n = (phi * l.powi(dim as i32) / x).round();
                if n < 2.0 {
                    return Err(ConfigError::BoxTooSmall {
                        box_len: l,
                        phi,
                        n: n as usize,
                    });
                }
                (n as usize, l)
            }
        };
        Ok(Self {
            model,
            dim,
            n,
            box_len,
            phi: n as f64 * x / box_len.powi(dim as i32),
            e: if model == Model::Ggm { e } else { 0.0 },
            guard,
            seed,
            velocities,
        })
    }

    pub fn rule(&self) -> CollisionRule {
        match self.model {
            Model::Bam => CollisionRule::Merge,
            Model::Ggm => CollisionRule::Restitution {
                e: self.e,
                guard: self.guard,
            },
        }
    }

    /// Mass of an initial particle: the volume of a unit-diameter sphere.
    pub fn particle_mass(&self) -> f64 {
        unit_diameter_volume(self.dim)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(dim: usize, phi: f64, size: SystemSize) -> Result<SimConfig, ConfigError> {
        SimConfig::new(
            Model::Ggm,
            dim,
            phi,
            size,
            0.8,
            CollapseGuard::default(),
            1,
            VelocityDistribution::Gaussian,
        )
    }

    #[test]
    fn box_side_follows_from_n_and_phi() {
        let c = config(2, 0.3, SystemSize::Particles(100_000)).unwrap();
        assert!((c.box_len - (1e5 * std::f64::consts::FRAC_PI_4 / 0.3).sqrt()).abs() < 1e-9);
        assert!((c.phi - 0.3).abs() < 1e-12);
    }

    #[test]
    fn n_follows_from_box_and_phi() {
        // The paper's 3D GGM: φ = 0.1, L = 120.
        let c = config(3, 0.1, SystemSize::BoxSide(120.0)).unwrap();
        assert_eq!(
            c.n,
            (0.1 * 120f64.powi(3) / (std::f64::consts::PI / 6.0)).round() as usize
        );
    }

    #[test]
    fn bad_values_are_refused() {
        assert_eq!(
            config(4, 0.3, SystemSize::Particles(10)),
            Err(ConfigError::Dimension(4))
        );
        assert_eq!(
            config(2, 0.0, SystemSize::Particles(10)),
            Err(ConfigError::Phi(0.0))
        );
        assert!(matches!(
            config(2, f64::NAN, SystemSize::Particles(10)),
            Err(ConfigError::Phi(_))
        ));
        assert!(matches!(
            config(3, 0.6, SystemSize::Particles(10)),
            Err(ConfigError::PhiUnreachable { .. })
        ));
        assert_eq!(
            config(2, 0.3, SystemSize::Particles(1)),
            Err(ConfigError::TooFewParticles(1))
        );
        assert!(matches!(
            config(2, 0.3, SystemSize::BoxSide(1.0)),
            Err(ConfigError::BoxTooSmall { .. })
        ));
    }
}
