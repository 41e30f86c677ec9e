//! Observables computed from the state: the sampled time-series rows and clusters.

pub mod clusters;
mod dilute;
mod grid;
mod observer;
pub mod sensitivity;

pub use observer::{Observation, Observer, SearchFailed};

use serde::{Deserialize, Serialize};

use crate::sim::{AnySimulation, Measurements, Model};

/// How the mean mass of a granular gas is measured (see [`clusters`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClusterDefinition {
    pub phi_c: f64,
    pub cell: f64,
}

impl ClusterDefinition {
    /// The paper's thresholds: 0.5, 0.31, 0.21 in d = 1, 2, 3, on cells of one diameter.
    pub fn paper(dim: usize) -> Self {
        let phi_c = match dim {
            1 => 0.5,
            2 => 0.31,
            _ => 0.21,
        };
        Self { phi_c, cell: 1.0 }
    }
}

/// One row of `timeseries.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub t: f64,
    pub collisions: u64,
    pub n_particles: usize,
    pub kinetic_energy: f64,
    pub energy_ratio: f64,
    pub temperature: f64,
    pub v_rms: f64,
    pub mean_mass: f64,
    pub virial: f64,
}

pub const TIMESERIES_HEADER: &str =
    "t,collisions,n_particles,kinetic_energy,energy_ratio,temperature,v_rms,mean_mass,virial";

/// Measures a row. `initial_energy` normalises the energy ratio; the mean mass is total mass over
/// particle count for aggregation, and the mean cluster mass for the granular gas. For a run's
/// schedule of samples, [`Observer`] does the same off the simulation's thread.
pub fn measure(
    sim: &AnySimulation,
    model: Model,
    clusters: &ClusterDefinition,
    initial_energy: f64,
) -> Row {
    let m = sim.measure();
    let mean_mass = match model {
        Model::Bam => m.total_mass / m.n_particles as f64,
        Model::Ggm => {
            let snapshot = sim.snapshot();
            clusters::find_clusters(&snapshot, clusters.phi_c, clusters.cell).mean_mass
        }
    };
    row(&m, initial_energy, mean_mass)
}

/// The row of measurements `m` with the mean mass found for them.
fn row(m: &Measurements, initial_energy: f64, mean_mass: f64) -> Row {
    Row {
        t: m.time,
        collisions: m.collisions,
        n_particles: m.n_particles,
        kinetic_energy: m.kinetic_energy,
        energy_ratio: if initial_energy > 0.0 {
            m.kinetic_energy / initial_energy
        } else {
            0.0
        },
        temperature: m.temperature,
        v_rms: m.v_rms,
        mean_mass,
        virial: m.virial,
    }
}

/// Sample times: t = 0, then `per_decade` log-spaced times from `first` on, then `end`.
pub fn log_schedule(first: f64, end: f64, per_decade: u32) -> Vec<f64> {
    let mut times = vec![0.0];
    let mut k = 0;
    loop {
        let t = log_sample_time(first, per_decade, k);
        if t >= end * (1.0 - 1e-12) {
            break;
        }
        times.push(t);
        k += 1;
    }
    times.push(end);
    times
}

/// The `k`-th log-spaced sample time from `first` on (k = 0 is `first`), exactly as
/// [`log_schedule`] lists it, for a run that meets its samples one by one (the explorer).
pub fn log_sample_time(first: f64, per_decade: u32, k: u64) -> f64 {
    first * 10f64.powf(k as f64 / per_decade as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_is_log_spaced_and_ends_at_t_end() {
        let s = log_schedule(0.01, 100.0, 30);
        assert_eq!(s[0], 0.0);
        assert_eq!(s[1], 0.01);
        assert_eq!(*s.last().unwrap(), 100.0);
        assert_eq!(s.len(), 1 + 4 * 30 + 1);
        let ratio = s[2] / s[1];
        assert!((ratio - 10f64.powf(1.0 / 30.0)).abs() < 1e-12);
    }
}
