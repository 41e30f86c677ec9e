//! Clusters of the granular gas, defined as in the paper (Sec. III): connected regions whose local
//! packing fraction exceeds φ_c, with periodic boundaries.
//!
//! The exact recipe, which the paper leaves open:
//! 1. The box is cut into `n^d` cubic cells with `n = floor(L / cell)`, so a cell side is `L / n ≥ cell`
//!    (default `cell = 1`, one initial diameter).
//! 2. Every particle puts its whole volume `x_d σ^d` into the cell that holds its centre.
//! 3. A cell's local packing fraction is the volume in the block of `3^d` cells around it divided by
//!    the block's volume (a periodic box filter of side three cells, so that one particle does not make
//!    its own cell dense).
//! 4. Cells with local packing fraction above φ_c are dense; face-adjacent dense cells (periodically)
//!    belong to the same cluster.
//! 5. A particle belongs to the cluster of its cell if that cell is dense, else to the dilute gas. A
//!    cluster's mass is the sum of its particles' masses; clusters holding no particle are dropped.
//!
//! The mean cluster mass is then (mass in clusters) / (number of clusters).

use crate::snapshot::Snapshot;

/// Volume of a sphere of unit diameter in `dim` dimensions: 1, π/4, π/6.
pub fn unit_diameter_volume(dim: usize) -> f64 {
    match dim {
        1 => 1.0,
        2 => std::f64::consts::PI / 4.0,
        _ => std::f64::consts::PI / 6.0,
    }
}

/// The coarse-grained packing-fraction field on a periodic grid.
pub struct DensityGrid {
    dim: usize,
    cells_per_side: usize,
    cell_side: f64,
    phi: Vec<f32>,
}

impl DensityGrid {
    /// `target_cell` is the smallest allowed cell side; the actual side divides the box evenly.
    pub fn new(snapshot: &Snapshot, target_cell: f64) -> Self {
        let dim = snapshot.dim;
        let cells_per_side = ((snapshot.box_len / target_cell).floor() as usize).max(1);
        let cell_side = snapshot.box_len / cells_per_side as f64;
        let total = cells_per_side.pow(dim as u32);
        let mut grid = Self {
            dim,
            cells_per_side,
            cell_side,
            phi: vec![0.0; total],
        };
        let x_d = unit_diameter_volume(dim);
        let mut volume = vec![0.0f64; total];
        for (p, &sigma) in snapshot.positions.iter().zip(&snapshot.diameters) {
            volume[grid.cell_of(*p)] += x_d * (sigma as f64).powi(dim as i32);
        }
        for axis in 0..dim {
            volume = grid.box_filter_along(&volume, axis);
        }
        let block_volume = (3.0 * cell_side).powi(dim as i32);
        grid.phi = volume.iter().map(|v| (v / block_volume) as f32).collect();
        grid
    }

    pub fn cell_of(&self, p: [f32; 3]) -> usize {
        let n = self.cells_per_side;
        (0..self.dim).rev().fold(0, |index, axis| {
            let c = ((p[axis] as f64 / self.cell_side).floor() as isize).rem_euclid(n as isize);
            index * n + c as usize
        })
    }

    pub fn phi(&self, cell: usize) -> f32 {
        self.phi[cell]
    }

    pub fn len(&self) -> usize {
        self.phi.len()
    }

    pub fn is_empty(&self) -> bool {
        self.phi.is_empty()
    }

    fn stride(&self, axis: usize) -> usize {
        self.cells_per_side.pow(axis as u32)
    }

    /// Index of the cell one step along `axis` (forward or back), wrapping periodically.
    fn neighbour(&self, cell: usize, axis: usize, forward: bool) -> usize {
        let n = self.cells_per_side;
        let stride = self.stride(axis);
        let coordinate = (cell / stride) % n;
        let moved = if forward {
            (coordinate + 1) % n
        } else {
            (coordinate + n - 1) % n
        };
        cell - coordinate * stride + moved * stride
    }

    fn box_filter_along(&self, values: &[f64], axis: usize) -> Vec<f64> {
        if self.cells_per_side < 3 {
            // The three-cell block wraps onto itself: every cell sees the whole row.
            let mut out = vec![0.0; values.len()];
            for (cell, o) in out.iter_mut().enumerate() {
                let mut seen = [usize::MAX; 3];
                for (k, step) in [None, Some(true), Some(false)].into_iter().enumerate() {
                    let c = step.map_or(cell, |f| self.neighbour(cell, axis, f));
                    if !seen[..k].contains(&c) {
                        *o += values[c];
                    }
                    seen[k] = c;
                }
                *o *= 3.0 / (self.cells_per_side as f64);
            }
            return out;
        }
        (0..values.len())
            .map(|cell| {
                values[cell]
                    + values[self.neighbour(cell, axis, true)]
                    + values[self.neighbour(cell, axis, false)]
            })
            .collect()
    }
}

/// Local packing fraction at every particle (the value of the cell holding its centre).
pub fn local_packing_fraction(snapshot: &Snapshot, target_cell: f64) -> Vec<f32> {
    let grid = DensityGrid::new(snapshot, target_cell);
    snapshot
        .positions
        .iter()
        .map(|&p| grid.phi(grid.cell_of(p)))
        .collect()
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClusterStats {
    pub count: usize,
    pub mean_mass: f64,
    pub mass_in_clusters: f64,
    pub largest_mass: f64,
}

/// Finds the clusters of `snapshot` by the recipe in the module documentation.
pub fn find_clusters(snapshot: &Snapshot, phi_c: f64, target_cell: f64) -> ClusterStats {
    let grid = DensityGrid::new(snapshot, target_cell);
    let mut parent: Vec<u32> = (0..grid.len() as u32).collect();
    let dense = |c: usize| grid.phi(c) as f64 > phi_c;
    for cell in 0..grid.len() {
        if !dense(cell) {
            continue;
        }
        for axis in 0..grid.dim {
            let next = grid.neighbour(cell, axis, true);
            if dense(next) {
                union(&mut parent, cell, next);
            }
        }
    }
    let mut cluster_mass = vec![0.0f64; grid.len()];
    for (p, &m) in snapshot.positions.iter().zip(&snapshot.masses) {
        let cell = grid.cell_of(*p);
        if dense(cell) {
            let root = find(&mut parent, cell);
            cluster_mass[root] += m as f64;
        }
    }
    let masses: Vec<f64> = cluster_mass.into_iter().filter(|&m| m > 0.0).collect();
    let mass_in_clusters: f64 = masses.iter().sum();
    let count = masses.len();
    ClusterStats {
        count,
        mean_mass: if count > 0 {
            mass_in_clusters / count as f64
        } else {
            0.0
        },
        mass_in_clusters,
        largest_mass: masses.iter().cloned().fold(0.0, f64::max),
    }
}

fn find(parent: &mut [u32], mut x: usize) -> usize {
    while parent[x] as usize != x {
        let grandparent = parent[parent[x] as usize];
        parent[x] = grandparent;
        x = grandparent as usize;
    }
    x
}

fn union(parent: &mut [u32], a: usize, b: usize) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        parent[ra.max(rb)] = ra.min(rb) as u32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn snapshot_1d(positions: &[f32], box_len: f64) -> Snapshot {
        Snapshot {
            time: 0.0,
            dim: 1,
            box_len,
            positions: positions.iter().map(|&x| [x, 0.0, 0.0]).collect(),
            velocities: vec![[0.0; 3]; positions.len()],
            diameters: vec![1.0; positions.len()],
            masses: vec![1.0; positions.len()],
        }
    }

    #[test]
    fn two_separate_dense_rows_are_two_clusters() {
        // Rods packed side by side at 10..15 and 50..54 in a box of 100; nothing else.
        let mut xs: Vec<f32> = (0..5).map(|k| 10.5 + k as f32).collect();
        xs.extend((0..4).map(|k| 50.5 + k as f32));
        let stats = find_clusters(&snapshot_1d(&xs, 100.0), 0.5, 1.0);
        assert_eq!(stats.count, 2);
        assert_eq!(stats.mass_in_clusters, 9.0);
        assert_eq!(stats.largest_mass, 5.0);
        assert_eq!(stats.mean_mass, 4.5);
    }

    #[test]
    fn an_isolated_particle_is_gas() {
        let stats = find_clusters(&snapshot_1d(&[3.5, 40.2, 77.7], 100.0), 0.5, 1.0);
        assert_eq!(stats.count, 0);
        assert_eq!(stats.mean_mass, 0.0);
    }

    #[test]
    fn a_cluster_across_the_periodic_boundary_is_one() {
        let xs = [98.5, 99.5, 0.5, 1.5];
        let stats = find_clusters(&snapshot_1d(&xs, 100.0), 0.5, 1.0);
        assert_eq!(stats.count, 1);
        assert_eq!(stats.mass_in_clusters, 4.0);
    }

    #[test]
    fn uniform_field_reproduces_the_global_packing_fraction() {
        // One unit disc per unit cell in 2D: φ = π/4 everywhere.
        let mut s = Snapshot {
            dim: 2,
            box_len: 8.0,
            ..Default::default()
        };
        for i in 0..8 {
            for j in 0..8 {
                s.positions.push([i as f32 + 0.5, j as f32 + 0.5, 0.0]);
                s.diameters.push(1.0);
                s.masses.push(std::f32::consts::FRAC_PI_4);
                s.velocities.push([0.0; 3]);
            }
        }
        for phi in local_packing_fraction(&s, 1.0) {
            assert!((phi - std::f32::consts::FRAC_PI_4).abs() < 1e-6);
        }
    }
}
