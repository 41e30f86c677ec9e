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
    /// The cell of every particle of the snapshot, in its order.
    particle_cells: Vec<u32>,
}

impl DensityGrid {
    /// `target_cell` is the smallest allowed cell side; the actual side divides the box evenly.
    pub fn new(snapshot: &Snapshot, target_cell: f64) -> Self {
        let dim = snapshot.dim;
        let cells_per_side = ((snapshot.box_len / target_cell).floor() as usize).max(1);
        let cell_side = snapshot.box_len / cells_per_side as f64;
        let total = cells_per_side.pow(dim as u32);
        assert!(
            total <= u32::MAX as usize,
            "{total} cells are more than a density grid indexes"
        );
        let mut grid = Self {
            dim,
            cells_per_side,
            cell_side,
            phi: Vec::new(),
            particle_cells: Vec::with_capacity(snapshot.len()),
        };
        // Volumes in units of the block's, so that the filtered field is φ itself; f32 as φ
        // is kept, which halves the memory the passes stream through.
        let unit = (unit_diameter_volume(dim) / (3.0 * cell_side).powi(dim as i32)) as f32;
        let mut volume = vec![0.0f32; total];
        for (p, &sigma) in snapshot.positions.iter().zip(&snapshot.diameters) {
            let cell = grid.cell_of(*p);
            grid.particle_cells.push(cell as u32);
            volume[cell] += unit * sigma.powi(dim as i32);
        }
        let mut filtered = vec![0.0f32; total];
        for axis in 0..dim {
            grid.box_filter_along(&volume, &mut filtered, axis);
            std::mem::swap(&mut volume, &mut filtered);
        }
        grid.phi = volume;
        grid
    }

    fn cell_of(&self, p: [f32; 3]) -> usize {
        let n = self.cells_per_side as isize;
        (0..self.dim).rev().fold(0, |index, axis| {
            let x = p[axis] as f64 / self.cell_side;
            // floor without the libm call: truncation, one lower for negative fractions.
            let truncated = x as isize;
            let c = truncated - ((truncated as f64) > x) as isize;
            index * n as usize + c.rem_euclid(n) as usize
        })
    }

    /// The packing fraction at every particle of the snapshot the grid was built from.
    pub fn phi_at_particles(&self) -> Vec<f32> {
        self.particle_cells
            .iter()
            .map(|&c| self.phi[c as usize])
            .collect()
    }

    pub fn len(&self) -> usize {
        self.phi.len()
    }

    pub fn is_empty(&self) -> bool {
        self.phi.is_empty()
    }

    /// Runs `visit(cell, next)` for every cell and its periodic neighbour one step forward
    /// along `axis`. The grid is seen as `[outer][n][inner]` with `inner = n^axis`, so that
    /// the inner loop runs over consecutive cells and no index needs a division.
    fn for_each_step_along(&self, axis: usize, mut visit: impl FnMut(usize, usize)) {
        let n = self.cells_per_side;
        let inner = n.pow(axis as u32);
        let line = n * inner;
        for start in (0..n.pow(self.dim as u32)).step_by(line) {
            for c in 0..n {
                let here = start + c * inner;
                let next = start + (c + 1) % n * inner;
                for k in 0..inner {
                    visit(here + k, next + k);
                }
            }
        }
    }

    /// `out[c] = values[c - 1] + values[c] + values[c + 1]` along `axis`, periodically. With
    /// fewer than three cells per side the block wraps onto itself, and each cell counts once
    /// (scaled to three cells' worth, as a block of three would see the uniform row).
    fn box_filter_along(&self, values: &[f32], out: &mut [f32], axis: usize) {
        match self.cells_per_side {
            1 => out.iter_mut().zip(values).for_each(|(o, v)| *o = 3.0 * v),
            2 => self.combine_along(values, out, axis, |_, here, next| 1.5 * (here + next)),
            _ => self.combine_along(values, out, axis, |prev, here, next| prev + here + next),
        }
    }

    /// `out[c] = combine(values[c - 1], values[c], values[c + 1])` along `axis`, periodically,
    /// over whole blocks of `n^axis` consecutive cells at a time, so that the loop vectorises.
    fn combine_along(
        &self,
        values: &[f32],
        out: &mut [f32],
        axis: usize,
        combine: impl Fn(f32, f32, f32) -> f32,
    ) {
        let n = self.cells_per_side;
        let inner = n.pow(axis as u32);
        for (line, line_out) in values
            .chunks_exact(n * inner)
            .zip(out.chunks_exact_mut(n * inner))
        {
            for (c, block_out) in line_out.chunks_exact_mut(inner).enumerate() {
                let block = |c: usize| &line[c * inner..(c + 1) * inner];
                let (prev, here, next) = (block((c + n - 1) % n), block(c), block((c + 1) % n));
                for (k, o) in block_out.iter_mut().enumerate() {
                    *o = combine(prev[k], here[k], next[k]);
                }
            }
        }
    }

    /// The clusters of the snapshot the grid was built from, as in the module documentation.
    pub fn clusters(&self, snapshot: &Snapshot, phi_c: f64) -> ClusterStats {
        let n = self.cells_per_side;
        // The union-find forest over dense cells; GAS marks the others. Runs of dense cells
        // along the first axis are joined directly, each under its first cell.
        let mut parent = vec![GAS; self.len()];
        for (row_start, row) in (0..).step_by(n).zip(self.phi.chunks_exact(n)) {
            let mut run_root = GAS;
            for (cell, &phi) in (row_start..).zip(row) {
                if phi as f64 > phi_c {
                    if run_root == GAS {
                        run_root = cell as u32;
                    }
                    parent[cell] = run_root;
                } else {
                    run_root = GAS;
                }
            }
            let last = row_start + n - 1;
            if n > 1 && parent[row_start] != GAS && parent[last] != GAS {
                union(&mut parent, row_start, last);
            }
        }
        for axis in 1..self.dim {
            self.for_each_step_along(axis, |here, next| {
                if parent[here] != GAS && parent[next] != GAS {
                    union(&mut parent, here, next);
                }
            });
        }
        let mut cluster_mass = vec![0.0f64; self.len()];
        for (&cell, &m) in self.particle_cells.iter().zip(&snapshot.masses) {
            if parent[cell as usize] != GAS {
                let root = find(&mut parent, cell as usize);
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
}

/// Local packing fraction at every particle (the value of the cell holding its centre).
pub fn local_packing_fraction(snapshot: &Snapshot, target_cell: f64) -> Vec<f32> {
    DensityGrid::new(snapshot, target_cell).phi_at_particles()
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
    DensityGrid::new(snapshot, target_cell).clusters(snapshot, phi_c)
}

/// The parent of a cell that is not dense.
const GAS: u32 = u32::MAX;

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

    #[test]
    fn fewer_than_three_cells_per_side_still_give_the_global_packing_fraction() {
        // One unit disc per cell on grids of one and two cells per side.
        for side in [1usize, 2] {
            let mut s = Snapshot {
                dim: 2,
                box_len: side as f64,
                ..Default::default()
            };
            for i in 0..side {
                for j in 0..side {
                    s.positions.push([i as f32 + 0.5, j as f32 + 0.5, 0.0]);
                    s.diameters.push(1.0);
                    s.masses.push(1.0);
                    s.velocities.push([0.0; 3]);
                }
            }
            for phi in local_packing_fraction(&s, 1.0) {
                assert!(
                    (phi - std::f32::consts::FRAC_PI_4).abs() < 1e-6,
                    "{side}: {phi}"
                );
            }
        }
    }

    /// The recipe followed literally: every cell sums the particles whose cell lies within one
    /// step along every axis, and dense cells are flooded face by face.
    fn brute_force_clusters(s: &Snapshot, phi_c: f64, target_cell: f64) -> ClusterStats {
        let n = (s.box_len / target_cell).floor() as i64;
        let side = s.box_len / n as f64;
        let cells = n.pow(s.dim as u32) as usize;
        let coords = |cell: usize| -> Vec<i64> {
            (0..s.dim)
                .map(|a| (cell as i64 / n.pow(a as u32)) % n)
                .collect()
        };
        let particle_coords: Vec<Vec<i64>> = s
            .positions
            .iter()
            .map(|p| {
                (0..s.dim)
                    .map(|a| ((p[a] as f64 / side).floor() as i64).rem_euclid(n))
                    .collect()
            })
            .collect();
        let near = |a: i64, b: i64| {
            let d = (a - b).rem_euclid(n);
            d <= 1 || d == n - 1
        };
        let block = (3.0 * side).powi(s.dim as i32);
        let phi: Vec<f64> = (0..cells)
            .map(|cell| {
                let c = coords(cell);
                s.diameters
                    .iter()
                    .zip(&particle_coords)
                    .filter(|(_, pc)| pc.iter().zip(&c).all(|(&a, &b)| near(a, b)))
                    .map(|(&d, _)| unit_diameter_volume(s.dim) * (d as f64).powi(s.dim as i32))
                    .sum::<f64>()
                    / block
            })
            .collect();
        let mut label = vec![usize::MAX; cells];
        let mut masses = Vec::new();
        for start in 0..cells {
            if phi[start] <= phi_c || label[start] != usize::MAX {
                continue;
            }
            let id = masses.len();
            let mut stack = vec![start];
            label[start] = id;
            while let Some(cell) = stack.pop() {
                let c = coords(cell);
                for axis in 0..s.dim {
                    for step in [1, n - 1] {
                        let mut d = c.clone();
                        d[axis] = (d[axis] + step) % n;
                        let next = d.iter().rev().fold(0, |i, &x| i * n + x) as usize;
                        if phi[next] > phi_c && label[next] == usize::MAX {
                            label[next] = id;
                            stack.push(next);
                        }
                    }
                }
            }
            masses.push(0.0);
        }
        for (pc, &m) in particle_coords.iter().zip(&s.masses) {
            let cell = pc.iter().rev().fold(0, |i, &x| i * n + x) as usize;
            if label[cell] != usize::MAX {
                masses[label[cell]] += m as f64;
            }
        }
        masses.retain(|&m| m > 0.0);
        let mass_in_clusters: f64 = masses.iter().sum();
        ClusterStats {
            count: masses.len(),
            mean_mass: mass_in_clusters / masses.len().max(1) as f64,
            mass_in_clusters,
            largest_mass: masses.iter().cloned().fold(0.0, f64::max),
        }
    }

    #[test]
    fn the_search_agrees_with_the_recipe_followed_literally() {
        use rand::{RngExt as _, SeedableRng as _};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        for (dim, box_len, particles) in [(2, 24.0, 120), (3, 14.0, 240)] {
            let mut s = Snapshot {
                dim,
                box_len,
                ..Default::default()
            };
            // Most particles in four blobs (one may cross the boundary), the rest a gas.
            let centres: Vec<[f32; 3]> = (0..4)
                .map(|_| std::array::from_fn(|_| rng.random_range(0.0..box_len as f32)))
                .collect();
            for k in 0..particles {
                let blob = centres[k % 4];
                let in_blob = rng.random::<f64>() < 0.7;
                s.positions.push(std::array::from_fn(|a| {
                    let x = if in_blob {
                        blob[a] + rng.random_range(-1.2..1.2)
                    } else {
                        rng.random_range(0.0..box_len as f32)
                    };
                    if a < dim {
                        x.rem_euclid(box_len as f32)
                    } else {
                        0.0
                    }
                }));
                s.diameters.push(rng.random_range(0.5..1.5));
                s.masses.push(rng.random_range(0.5..2.0));
                s.velocities.push([0.0; 3]);
            }
            for (phi_c, cell) in [(0.2, 1.0), (0.3, 0.5), (0.15, 2.0)] {
                let fast = find_clusters(&s, phi_c, cell);
                let literal = brute_force_clusters(&s, phi_c, cell);
                // Separate clusters on the finer grids; on the coarse one the blobs may join.
                let at_least = if cell > 1.0 { 1 } else { 2 };
                assert!(
                    literal.count >= at_least,
                    "{dim}D {phi_c} {cell}: {literal:?}"
                );
                assert_eq!(fast.count, literal.count, "{dim}D {phi_c} {cell}");
                for (a, b) in [
                    (fast.mass_in_clusters, literal.mass_in_clusters),
                    (fast.largest_mass, literal.largest_mass),
                    (fast.mean_mass, literal.mean_mass),
                ] {
                    assert!(
                        (a - b).abs() < 1e-9 * b,
                        "{dim}D {phi_c} {cell}: {fast:?} {literal:?}"
                    );
                }
            }
        }
    }
}
