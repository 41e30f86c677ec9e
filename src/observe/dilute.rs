//! The cluster search of a dilute box, where a sweep over every cell would cost far more than
//! the particles: the same recipe (see [`super::clusters`]) over the cells that hold a particle
//! and those within one block of them only, kept in hash maps. Every value is computed by the
//! same operations in the same order as over the whole grid (an absent cell is an exact zero),
//! so the results are those of the sweep to the last digit; it is slower per cell and serves
//! only where the grid has far more cells than particles.

use std::collections::HashMap;

use super::grid::{
    ClusterStats, Grid, combine_three, find, largest_f32_at_most, union, unit_diameter_volume,
};
use crate::snapshot::Snapshot;

/// A cell's coordinates along the three axes (0 on the unused ones).
type Cell = [u64; 3];

/// One field over a set of cells: each cell's value (absent cells are zero). One map of
/// cells to values, the leanest form of the up to 27 cells per particle the last axis reaches.
type Field = HashMap<Cell, f32>;

fn value(field: &Field, cell: &Cell) -> f32 {
    field.get(cell).copied().unwrap_or(0.0)
}

/// `cell` moved `step` (−1 or +1) along `axis`, periodically on `n` cells.
fn step(mut cell: Cell, axis: usize, step: i64, n: usize) -> Cell {
    cell[axis] = (cell[axis] as i64 + step).rem_euclid(n as i64) as u64;
    cell
}

/// Bytes a field's map holds: its entries and a control byte each.
fn field_bytes(field: &Field) -> usize {
    field.capacity() * (std::mem::size_of::<(Cell, f32)>() + 1)
}

/// The clusters of `snapshot` on `grid` for each threshold and, if asked for, φ at every
/// particle: the recipe computed over the occupied cells and their blocks. Also the bytes its
/// maps held at their most.
pub(super) fn sweep(
    snapshot: &Snapshot,
    grid: &Grid,
    thresholds: &[f64],
    phi_at_particles: Option<&mut Vec<f32>>,
) -> (Vec<ClusterStats>, usize) {
    let (dim, n) = (grid.dim, grid.n);
    let unit = (unit_diameter_volume(dim) / (3.0 * grid.side).powi(dim as i32)) as f32;
    // The volume in each occupied cell, added in the snapshot's order.
    let mut field = Field::new();
    let mut particle_cell = Vec::with_capacity(snapshot.len());
    let mut last = (f32::NAN, 0.0);
    for (p, &sigma) in snapshot.positions.iter().zip(&snapshot.diameters) {
        let cell: Cell = std::array::from_fn(|axis| {
            if axis < dim {
                grid.coordinate(p[axis]) as u64
            } else {
                0
            }
        });
        particle_cell.push(cell);
        if sigma != last.0 {
            last = (sigma, unit * sigma.powi(dim as i32));
        }
        *field.entry(cell).or_insert(0.0) += last.1;
    }
    let mut peak = particle_cell.capacity() * std::mem::size_of::<Cell>() + field_bytes(&field);
    // The box filter along each axis in turn, over the cells the previous field reaches.
    for axis in 0..dim {
        let mut filtered = Field::with_capacity(3 * field.len());
        for &cell in field.keys() {
            for s in [-1, 0, 1] {
                filtered
                    .entry(step(cell, axis, s, n))
                    .or_insert_with_key(|c| {
                        let [prev, here, next] =
                            [-1, 0, 1].map(|s| value(&field, &step(*c, axis, s, n)));
                        combine_three(n, prev, here, next)
                    });
            }
        }
        peak = peak.max(field_bytes(&field) + field_bytes(&filtered));
        field = filtered;
    }
    if let Some(out) = phi_at_particles {
        out.clear();
        out.extend(particle_cell.iter().map(|cell| value(&field, cell)));
    }
    let stats = thresholds
        .iter()
        .map(|&threshold| clusters_above(&field, &particle_cell, &snapshot.masses, grid, threshold))
        .collect();
    (stats, peak)
}

/// The clusters of the cells of `phi` above `threshold`, joined face to face periodically,
/// with the masses of the particles in them summed in the snapshot's order and the clusters
/// taken in the order of their first cell (the last axis slowest), as the sweep takes them.
fn clusters_above(
    phi: &Field,
    particle_cell: &[Cell],
    masses: &[f32],
    grid: &Grid,
    threshold: f64,
) -> ClusterStats {
    let below = largest_f32_at_most(threshold);
    let mut cells: Vec<Cell> = phi
        .iter()
        .filter(|&(_, &v)| v > below)
        .map(|(cell, _)| *cell)
        .collect();
    let mut dense: HashMap<Cell, u32> = HashMap::with_capacity(cells.len());
    // Labels in the order of the cells' place in the grid, so that a root (the smallest label
    // of its cluster) is the cluster's first cell.
    let order = |c: &Cell| (c[2], c[1], c[0]);
    cells.sort_by_key(order);
    for (label, cell) in cells.iter().enumerate() {
        dense.insert(*cell, label as u32);
    }
    let mut parent: Vec<u32> = (0..cells.len() as u32).collect();
    for (label, &cell) in cells.iter().enumerate() {
        for axis in 0..grid.dim {
            if let Some(&other) = dense.get(&step(cell, axis, 1, grid.n)) {
                union(&mut parent, label as u32, other);
            }
        }
    }
    let mut cluster_mass = vec![0.0f64; cells.len()];
    for (cell, &m) in particle_cell.iter().zip(masses) {
        if let Some(&label) = dense.get(cell) {
            cluster_mass[find(&mut parent, label) as usize] += m as f64;
        }
    }
    ClusterStats::of(cluster_mass)
}
