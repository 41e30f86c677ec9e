//! Variants of the cluster definition, measured side by side into `clusters.csv`.
//!
//! The granular gas's mean mass depends on how clusters are defined (φ_c and the grid cell,
//! which the paper fixes only partly), so every GGM run also records the mean cluster mass
//! under nearby definitions; `clump analyze` then reports how ζ moves with them.

use serde::{Deserialize, Serialize};

use super::ClusterDefinition;
use super::clusters::{DensityGrid, find_clusters};
use crate::snapshot::Snapshot;

/// File name of the variants' time series in a run directory.
pub const CLUSTERS_FILE: &str = "clusters.csv";

/// The column of each definition, with its factors on φ_c and on the cell side, in the
/// order of `clusters.csv`. The first is the run's own definition, named as in
/// `timeseries.csv`, whose `mean_mass` it equals exactly.
pub const VARIANTS: [(&str, f64, f64); 5] = [
    ("mean_mass", 1.0, 1.0),
    ("mean_mass_phi_c_0.8x", 0.8, 1.0),
    ("mean_mass_phi_c_1.2x", 1.2, 1.0),
    ("mean_mass_cell_0.5x", 1.0, 0.5),
    ("mean_mass_cell_2x", 1.0, 2.0),
];

/// One row of `clusters.csv`; the field names are the columns of [`VARIANTS`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClusterRow {
    pub t: f64,
    pub mean_mass: f64,
    #[serde(rename = "mean_mass_phi_c_0.8x")]
    pub phi_c_low: f64,
    #[serde(rename = "mean_mass_phi_c_1.2x")]
    pub phi_c_high: f64,
    #[serde(rename = "mean_mass_cell_0.5x")]
    pub cell_half: f64,
    #[serde(rename = "mean_mass_cell_2x")]
    pub cell_double: f64,
}

impl ClusterRow {
    /// Measures the variants of `base` on one snapshot; `mean_mass` is the run's own
    /// definition as already measured for `timeseries.csv` on the same snapshot, taken over
    /// rather than searched for twice.
    pub fn measure(snapshot: &Snapshot, base: &ClusterDefinition, mean_mass: f64) -> Self {
        // Variants on the same cell share one density grid.
        let base_grid = DensityGrid::new(snapshot, base.cell);
        let [phi_c_low, phi_c_high, cell_half, cell_double] =
            [&VARIANTS[1], &VARIANTS[2], &VARIANTS[3], &VARIANTS[4]].map(
                |&(_, phi_factor, cell_factor)| {
                    let phi_c = base.phi_c * phi_factor;
                    let stats = if cell_factor == 1.0 {
                        base_grid.clusters(snapshot, phi_c)
                    } else {
                        find_clusters(snapshot, phi_c, base.cell * cell_factor)
                    };
                    stats.mean_mass
                },
            );
        Self {
            t: snapshot.time,
            mean_mass,
            phi_c_low,
            phi_c_high,
            cell_half,
            cell_double,
        }
    }
}

/// `clusters.csv`, written and resumed like `timeseries.csv`.
pub type ClustersWriter = crate::io::CsvLog<ClusterRow>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variants_scale_the_runs_own_definition() {
        assert_eq!(VARIANTS[0], ("mean_mass", 1.0, 1.0));
        // Six rods side by side, so that every variant finds the row.
        let mut s = Snapshot {
            dim: 1,
            box_len: 100.0,
            ..Default::default()
        };
        for k in 0..6 {
            s.positions.push([10.5 + k as f32, 0.0, 0.0]);
            s.diameters.push(1.0);
            s.masses.push(1.0);
            s.velocities.push([0.0; 3]);
        }
        let base = ClusterDefinition::paper(1);
        let own = find_clusters(&s, base.phi_c, base.cell).mean_mass;
        let row = ClusterRow::measure(&s, &base, own);
        assert_eq!(row.mean_mass, own);
        assert_eq!(
            row.phi_c_high,
            find_clusters(&s, 1.2 * base.phi_c, base.cell).mean_mass
        );
        assert_eq!(
            row.cell_double,
            find_clusters(&s, base.phi_c, 2.0 * base.cell).mean_mass
        );
    }
}
