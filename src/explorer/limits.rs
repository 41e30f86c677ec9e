//! Where a run stops saying anything about the infinite system: the finite-size rule.
//!
//! Two limits apply, whichever comes first:
//!
//! - **The box's own** (BAM): a sphere half the box across makes the nearest image ambiguous,
//!   and the engine refuses to go on ([`SimError::FiniteSize`]), as `clump run` does.
//! - **Too few clusters**: the box holds fewer than [`MIN_CLUSTERS`] clusters of the mean mass,
//!   M / m̄ < 100, with M the total mass and m̄ the mean mass of the time series (BAM: per
//!   sphere, so that M / m̄ is the number of spheres; GGM: per cluster). This is the end of the
//!   range the analysis fits exponents on (`--min-particles`): with fewer, the averages follow a
//!   handful of clusters and the box, not the dynamics, sets how they grow. For the gas it is an
//!   upper estimate of the number of clusters (the mass outside clusters counts too), so it
//!   fires no earlier than the true count would. It needs no measurement beyond the sample's row,
//!   so it costs nothing. A run that starts with fewer than [`MIN_CLUSTERS`] clusters by the same
//!   count is never stopped by it: a system of few particles, or a gas as dense as the cluster
//!   threshold φ_c, whose dense cells join into a few clusters from the start (3D φ = 0.2 against
//!   φ_c = 0.21).
//!
//! The BAM's sphere limit lies beyond the cluster limit in every system but the densest (one
//! sphere of half the box holds 39% of the mass at 2D φ = 0.5), and beyond the last merger below
//! 2D φ = 0.196 and 3D φ = 0.065: there the cluster rule is the only one that ends a run before a
//! single sphere is left.

use crate::analysis::options::DEFAULT_MIN_PARTICLES;
use crate::observe::Row;
use crate::sim::{Model, SimError};

/// Fewer clusters of the mean mass than this in the box: finite size.
pub const MIN_CLUSTERS: f64 = DEFAULT_MIN_PARTICLES;

/// What to change to see later times.
pub const ADVICE: &str = "for later times, give a bigger box: more particles (N) or a larger L at \
                          the same φ";

/// The moment a run reached its finite-size limit, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct FiniteSize {
    pub time: f64,
    /// What was reached, one clause: "fewer than 100 spheres are left (97)".
    pub why: String,
}

impl std::fmt::Display for FiniteSize {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "finite size reached at t = {:.4e}: {}",
            self.time, self.why
        )
    }
}

/// The clusters of the mean mass that the box's mass `total_mass` makes, by the sample `row`:
/// the number of spheres for the BAM.
pub fn clusters_left(model: Model, row: &Row, total_mass: f64) -> f64 {
    match model {
        Model::Bam => row.n_particles as f64,
        Model::Ggm if row.mean_mass > 0.0 => total_mass / row.mean_mass,
        // No cluster at all: nothing has grown yet.
        Model::Ggm => f64::INFINITY,
    }
}

/// Whether the sample `row` of a run whose sample at t = 0 was `start` lies past the cluster
/// limit.
pub fn too_few_clusters(
    model: Model,
    start: &Row,
    row: &Row,
    total_mass: f64,
) -> Option<FiniteSize> {
    let left = clusters_left(model, row, total_mass);
    let at_start = clusters_left(model, start, total_mass);
    if at_start < MIN_CLUSTERS || left >= MIN_CLUSTERS || row.t <= 0.0 {
        return None;
    }
    let why = match model {
        Model::Bam => format!(
            "fewer than {MIN_CLUSTERS:.0} spheres are left ({})",
            row.n_particles
        ),
        Model::Ggm => format!(
            "the mean cluster mass {:.4} is over 1/{MIN_CLUSTERS:.0} of the box's mass, so \
             fewer than {MIN_CLUSTERS:.0} such clusters fit ({left:.0})",
            row.mean_mass
        ),
    };
    Some(FiniteSize { time: row.t, why })
}

/// The engine's own limit, if that is what `error` is.
pub fn box_limit(error: &SimError) -> Option<FiniteSize> {
    match *error {
        SimError::FiniteSize {
            diameter,
            box_len,
            time,
        } => Some(FiniteSize {
            time,
            why: format!(
                "a sphere of diameter {diameter:.4} is half the box across (L/2 = {:.4}), \
                 where the engine stops",
                box_len / 2.0
            ),
        }),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, n_particles: usize, mean_mass: f64) -> Row {
        Row {
            t,
            collisions: 0,
            n_particles,
            kinetic_energy: 1.0,
            energy_ratio: 1.0,
            temperature: 1.0,
            v_rms: 1.0,
            mean_mass,
            virial: 0.0,
        }
    }

    #[test]
    fn aggregation_reaches_finite_size_below_a_hundred_spheres() {
        let (m, start) = (1000.0, row(0.0, 1000, 1.0));
        let not_yet = row(5.0, 100, 10.0);
        assert_eq!(too_few_clusters(Model::Bam, &start, &not_yet, m), None);
        let reached = too_few_clusters(Model::Bam, &start, &row(6.0, 99, m / 99.0), m).unwrap();
        assert_eq!(reached.time, 6.0);
        assert!(reached.why.contains("(99)"), "{}", reached.why);
    }

    #[test]
    fn the_gas_counts_clusters_of_the_mean_mass() {
        let (m, start) = (10_000.0, row(0.0, 5000, 2.0));
        // No clusters yet, then clusters of 1% of the mass, then of more.
        for not_yet in [row(1.0, 5000, 0.0), row(2.0, 5000, 100.0)] {
            assert_eq!(too_few_clusters(Model::Ggm, &start, &not_yet, m), None);
        }
        let reached = too_few_clusters(Model::Ggm, &start, &row(3.0, 5000, 125.0), m).unwrap();
        assert!(reached.why.contains("(80)"), "{}", reached.why);
    }

    #[test]
    fn a_run_that_starts_with_few_clusters_is_never_stopped_by_the_cluster_rule() {
        // Few particles, or a gas whose dense cells make few clusters from the start.
        let (bam, later) = (row(0.0, 50, 1.0), row(1.0, 10, 5.0));
        assert_eq!(too_few_clusters(Model::Bam, &bam, &later, 50.0), None);
        let (gas, later) = (row(0.0, 5000, 200.0), row(1.0, 5000, 400.0));
        assert_eq!(too_few_clusters(Model::Ggm, &gas, &later, 10_000.0), None);
    }

    #[test]
    fn the_engines_limit_is_finite_size_and_nothing_else_is() {
        let e = SimError::FiniteSize {
            diameter: 10.0,
            box_len: 20.0,
            time: 3.0,
        };
        assert_eq!(box_limit(&e).map(|f| f.time), Some(3.0));
        let stalled = SimError::Stalled {
            time: 1.0,
            events: 5,
        };
        assert_eq!(box_limit(&stalled), None);
    }
}
