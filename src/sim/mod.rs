//! The simulation core: pure Rust, f64, no GPU or UI. One generic engine serves d = 1, 2, 3; the
//! dimension is chosen at run time once, here, through [`AnySimulation`].

pub mod cells;
pub mod collide;
pub mod config;
pub mod engine;
pub mod init;
pub mod queue;
mod serde_arrays;
pub mod sum;
pub mod vector;

pub use collide::{CollapseGuard, CollisionRule};
pub use config::{
    ConfigError, Model, SimConfig, SystemSize, VelocityDistribution, unit_diameter_volume,
};
pub use engine::{Counters, Particle, SimError, Simulation};

use crate::snapshot::Snapshot;

/// Asks for the cache line holding `items[index]` without waiting for it. The index is not
/// checked: a prefetch is a hint that never faults, so an index out of range would only fetch
/// a line nobody reads, while a check costs two instructions at each of the dozens of
/// prefetches an event asks for.
#[inline(always)]
pub(crate) fn prefetch<T>(items: &[T], index: usize) {
    prefetch_address(items.as_ptr().wrapping_add(index).cast());
}

/// Asks for the cache line holding `address` without waiting for it.
#[inline(always)]
pub(crate) fn prefetch_address(address: *const u8) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is only a hint; it never faults, whatever the address.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(address.cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = address;
}

/// A simulation of any dimension.
#[derive(serde::Serialize, serde::Deserialize)]
pub enum AnySimulation {
    D1(Simulation<1>),
    D2(Simulation<2>),
    D3(Simulation<3>),
}

/// Calls `$body` with `$s` bound to the engine of whichever dimension `$any` holds.
macro_rules! each_dim {
    ($any:expr, $s:ident => $body:expr) => {
        match $any {
            AnySimulation::D1($s) => $body,
            AnySimulation::D2($s) => $body,
            AnySimulation::D3($s) => $body,
        }
    };
}

/// The quantities sampled along a run, independent of the dimension.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurements {
    pub time: f64,
    pub collisions: u64,
    pub n_particles: usize,
    pub kinetic_energy: f64,
    /// Σ m v² / (d (n − 1)).
    pub temperature: f64,
    /// √(mean over particles of v²).
    pub v_rms: f64,
    pub total_mass: f64,
    pub virial: f64,
}

impl AnySimulation {
    pub fn new(config: &SimConfig) -> Result<Self, SimError> {
        Ok(match config.dim {
            1 => Self::D1(Simulation::new(config)?),
            2 => Self::D2(Simulation::new(config)?),
            _ => Self::D3(Simulation::new(config)?),
        })
    }

    pub fn dim(&self) -> usize {
        match self {
            Self::D1(_) => 1,
            Self::D2(_) => 2,
            Self::D3(_) => 3,
        }
    }

    pub fn advance_to(&mut self, t: f64) -> Result<(), SimError> {
        each_dim!(self, s => s.advance_to(t))
    }

    /// See [`Simulation::advance_until`].
    pub fn advance_until(&mut self, t: f64, max_events: u64) -> Result<bool, SimError> {
        each_dim!(self, s => s.advance_until(t, max_events))
    }

    /// |E + energy lost − E0| / E0: zero but for round-off, since every collision books its loss.
    pub fn energy_drift(&self, initial_energy: f64) -> f64 {
        each_dim!(self, s => (s.kinetic_energy() + s.energy_lost() - initial_energy).abs() / initial_energy)
    }

    pub fn validate(&self) -> Result<(), String> {
        each_dim!(self, s => s.validate())
    }

    /// Runs events until `count` more collisions have happened, or until none can: no event
    /// is left, or a lone sphere.
    pub fn advance_collisions(&mut self, count: u64) -> Result<(), SimError> {
        each_dim!(self, s => s.advance_collisions(count))
    }

    pub fn time(&self) -> f64 {
        each_dim!(self, s => s.time())
    }

    pub fn counters(&self) -> Counters {
        each_dim!(self, s => s.counters())
    }

    pub fn snapshot(&self) -> Snapshot {
        each_dim!(self, s => s.snapshot())
    }

    /// See [`Simulation::snapshot_into`].
    pub fn snapshot_into(&self, out: &mut Snapshot, velocities: bool) {
        each_dim!(self, s => s.snapshot_into(out, velocities))
    }

    pub fn max_overlap(&self) -> f64 {
        each_dim!(self, s => s.max_overlap())
    }

    pub fn bytes(&self) -> usize {
        each_dim!(self, s => s.bytes())
    }

    pub fn measure(&self) -> Measurements {
        let d = self.dim() as f64;
        each_dim!(self, s => {
            let n = s.n_alive();
            let (mv2, v2) = s.velocity_moments();
            Measurements {
                time: s.time(),
                collisions: s.counters().collisions,
                n_particles: n,
                kinetic_energy: 0.5 * mv2,
                temperature: if n > 1 { mv2 / (d * (n as f64 - 1.0)) } else { 0.0 },
                v_rms: (v2 / n as f64).sqrt(),
                total_mass: s.total_mass(),
                virial: s.virial(),
            }
        })
    }
}
