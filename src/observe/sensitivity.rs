//! Variants of the cluster definition, measured side by side into `clusters.csv`.
//!
//! The granular gas's mean mass depends on how clusters are defined (φ_c and the grid cell,
//! which the paper fixes only partly), so every GGM run also records the mean cluster mass
//! under nearby definitions; `clump analyze` then reports how ζ moves with them.

use serde::{Deserialize, Serialize};

use super::ClusterDefinition;
use super::clusters::{ClusterSearch, ClusterStats};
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
    /// Measures the run's own definition `base` (the statistics behind `timeseries.csv`'s
    /// mean mass) and its variants on one snapshot. The definitions on `base`'s cell share
    /// one sweep of its grid; the other two cells take one sweep each.
    pub fn measure(
        search: &mut ClusterSearch,
        snapshot: &Snapshot,
        base: &ClusterDefinition,
    ) -> (ClusterStats, Self) {
        let [own, phi_c_low, phi_c_high] = [VARIANTS[0], VARIANTS[1], VARIANTS[2]]
            .map(|(_, phi_factor, _)| base.phi_c * phi_factor);
        let on_base = search.clusters(snapshot, base.cell, &[own, phi_c_low, phi_c_high]);
        let other_cell = |search: &mut ClusterSearch,
                          (_, phi_factor, cell_factor): (&str, f64, f64)| {
            search.clusters(
                snapshot,
                base.cell * cell_factor,
                &[base.phi_c * phi_factor],
            )[0]
        };
        let cell_half = other_cell(search, VARIANTS[3]);
        let cell_double = other_cell(search, VARIANTS[4]);
        let row = Self {
            t: snapshot.time,
            mean_mass: on_base[0].mean_mass,
            phi_c_low: on_base[1].mean_mass,
            phi_c_high: on_base[2].mean_mass,
            cell_half: cell_half.mean_mass,
            cell_double: cell_double.mean_mass,
        };
        (on_base[0], row)
    }
}

/// A bound on the bytes per particle that a run's observer holds for the cluster search of
/// `n` particles in a box of side `box_len` (two searches, one on each thread): some tens of
/// bytes where the grids are swept, up to 3.1 kB in 3D where one of them is so dilute that
/// its occupied cells and their blocks are kept in lists.
pub fn search_bytes_per_particle(
    dim: usize,
    box_len: f64,
    n: usize,
    base: &ClusterDefinition,
) -> f64 {
    let per_search = VARIANTS
        .iter()
        .map(|&(_, _, cell_factor)| {
            let grid = super::grid::Grid::new(dim, box_len, base.cell * cell_factor);
            if grid.streams(n) {
                // Particle order and labels, and about twenty planes.
                40.0 + 80.0 * grid.plane_len as f64 / n.max(1) as f64
            } else {
                // Each particle's cell key, the field before the last filter (3^(d−1) cells
                // per particle) and the dense cells of the last (at most 3^d per particle, in
                // a list that may grow to twice that), at 24 bytes a cell.
                let cells = |k: i32| 3f64.powi(k);
                16.0 + 24.0 * (cells(dim as i32 - 1) + 2.0 * cells(dim as i32))
            }
        })
        .fold(0.0, f64::max);
    2.0 * per_search
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observe::clusters::find_clusters;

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
        let own = find_clusters(&s, base.phi_c, base.cell);
        let (stats, row) = ClusterRow::measure(&mut ClusterSearch::default(), &s, &base);
        assert_eq!(stats, own);
        let columns = [
            row.mean_mass,
            row.phi_c_low,
            row.phi_c_high,
            row.cell_half,
            row.cell_double,
        ];
        for (value, (name, phi_factor, cell_factor)) in columns.into_iter().zip(VARIANTS) {
            let alone = find_clusters(&s, phi_factor * base.phi_c, cell_factor * base.cell);
            assert_eq!(value, alone.mean_mass, "{name}");
        }
    }
}
