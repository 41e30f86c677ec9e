//! The cluster search of a dilute box, where a sweep over every cell would cost far more than
//! the particles: the same recipe (see [`super::clusters`]) over the cells that hold a particle
//! and those within one block of them only. Every value is computed by the same operations in
//! the same order as over the whole grid (an absent cell is an exact zero), so the results are
//! those of the sweep to the last digit.
//!
//! The cells are kept as sorted lists of packed keys, not maps: the filter along an axis sorts
//! the field with that axis as the key's lowest part, so that each line of cells along it is a
//! run of the list, and filters the runs one by one. The last axis's filter is not kept whole:
//! only its cells that some threshold finds dense are (and, for φ at the particles, which only
//! the renderer asks for, the whole field). The largest list of a run's search is then the
//! field before the last filter, at most 3^(d−1) cells per particle.

use super::grid::{
    ClusterStats, Grid, combine_three, find, largest_f32_at_most, union, unit_diameter_volume,
};
use crate::snapshot::Snapshot;

/// A cell's coordinates packed into one integer, the axes in a given order, the first lowest.
type Key = u128;

/// One cell of a field and its value.
#[derive(Clone, Copy)]
struct Entry {
    /// The key's high and low halves, so that an entry takes 24 bytes rather than the 32 that a
    /// `u128`'s alignment would make it.
    key: [u64; 2],
    value: f32,
}

/// A key as two halves, high first, so that the halves sort as the key does.
fn split(key: Key) -> [u64; 2] {
    [(key >> 64) as u64, key as u64]
}

fn join([high, low]: [u64; 2]) -> Key {
    (high as Key) << 64 | low as Key
}

impl Entry {
    fn new(key: Key, value: f32) -> Self {
        Self {
            key: split(key),
            value,
        }
    }

    fn key(&self) -> Key {
        join(self.key)
    }
}

/// How cells of one grid are packed into keys.
#[derive(Clone, Copy)]
struct Packing {
    dim: usize,
    /// Cells per side.
    n: u128,
    /// Bits per axis: the whole key in 1D; 42 for d ≥ 2, which holds any box whose particles
    /// fit in memory (a side of 2^42 cells of the smallest size allowed, at the lowest φ,
    /// holds over 10¹² discs in 2D and over 10²⁰ spheres in 3D).
    bits: u32,
}

/// The order of the axes in the key, lowest first: the grid's own order (the last axis
/// slowest), or the same with `axis` moved to the bottom for its filter.
type Order = [usize; 3];

const GRID_ORDER: Order = [0, 1, 2];

fn filter_order(axis: usize) -> Order {
    match axis {
        0 => [0, 1, 2],
        1 => [1, 0, 2],
        _ => [2, 0, 1],
    }
}

impl Packing {
    fn new(grid: &Grid) -> Self {
        let bits = if grid.dim == 1 { 128 } else { 42 };
        debug_assert!(grid.dim == 1 || (grid.n as u128) < 1 << bits);
        Self {
            dim: grid.dim,
            n: grid.n as u128,
            bits,
        }
    }

    fn lowest(&self, key: Key) -> u128 {
        if self.bits == 128 {
            key
        } else {
            key & ((1 << self.bits) - 1)
        }
    }

    /// The key without its lowest axis: the line of cells along that axis.
    fn line(&self, key: Key) -> Key {
        key.checked_shr(self.bits).unwrap_or(0)
    }

    fn pack(&self, cell: [u128; 3], order: Order) -> Key {
        (0..self.dim)
            .rev()
            .fold(0, |key, k| (key << self.bits.min(127)) | cell[order[k]])
    }

    fn unpack(&self, key: Key, order: Order) -> [u128; 3] {
        let mut cell = [0; 3];
        let mut rest = key;
        for &axis in &order[..self.dim] {
            cell[axis] = self.lowest(rest);
            rest = self.line(rest);
        }
        cell
    }

    fn reorder(&self, key: Key, from: Order, to: Order) -> Key {
        self.pack(self.unpack(key, from), to)
    }

    /// `c + step` along a line of `n` cells, periodically (`step` is −1, 0 or +1).
    fn step(&self, c: u128, step: i8) -> u128 {
        match step {
            -1 => (c + self.n - 1) % self.n,
            0 => c,
            _ => (c + 1) % self.n,
        }
    }
}

/// The clusters of `snapshot` on `grid` for each threshold and, if asked for, φ at every
/// particle: the recipe computed over the occupied cells and their blocks. Also the bytes its
/// lists held at their most.
pub(super) fn sweep(
    snapshot: &Snapshot,
    grid: &Grid,
    thresholds: &[f64],
    phi_at_particles: Option<&mut Vec<f32>>,
) -> (Vec<ClusterStats>, usize) {
    let (dim, packing) = (grid.dim, Packing::new(grid));
    let unit = (unit_diameter_volume(dim) / (3.0 * grid.side).powi(dim as i32)) as f32;
    let particle_keys: Vec<[u64; 2]> = snapshot
        .positions
        .iter()
        .map(|p| {
            let cell = std::array::from_fn(|axis| {
                if axis < dim {
                    grid.coordinate(p[axis]) as u128
                } else {
                    0
                }
            });
            split(packing.pack(cell, GRID_ORDER))
        })
        .collect();
    // The volume in each occupied cell, added in the snapshot's order: a stable sort by cell
    // keeps that order within a cell.
    let mut by_cell: Vec<u32> = (0..snapshot.len() as u32).collect();
    by_cell.sort_by_key(|&i| particle_keys[i as usize]);
    let mut field: Vec<Entry> = Vec::with_capacity(by_cell.len());
    let mut last = (f32::NAN, 0.0);
    for &i in &by_cell {
        let sigma = snapshot.diameters[i as usize];
        if sigma != last.0 {
            last = (sigma, unit * sigma.powi(dim as i32));
        }
        let key = particle_keys[i as usize];
        match field.last_mut() {
            Some(entry) if entry.key == key => entry.value += last.1,
            _ => field.push(Entry { key, value: last.1 }),
        }
    }
    drop(by_cell);
    let list_bytes = |entries: usize| entries * std::mem::size_of::<Entry>();
    let mut peak = particle_keys.len() * 16 + field.capacity() * (std::mem::size_of::<Entry>() + 4);
    // The box filter along every axis but the last, each field kept whole.
    let mut order = GRID_ORDER;
    for axis in 0..dim - 1 {
        let to = filter_order(axis);
        let mut filtered = Vec::with_capacity(3 * field.len());
        filter_lines(&packing, &mut field, order, to, |key, value| {
            filtered.push(Entry::new(key, value))
        });
        peak = peak.max(particle_keys.len() * 16 + list_bytes(field.len() + filtered.capacity()));
        field = filtered;
        order = to;
    }
    // The last filter keeps the cells some threshold finds dense, and φ at the particles'
    // cells if it is asked for.
    let lowest = thresholds
        .iter()
        .map(|&t| largest_f32_at_most(t))
        .fold(f32::INFINITY, f32::min);
    let mut particle_phi: Option<Vec<Entry>> = phi_at_particles.is_some().then(Vec::new);
    let mut dense = Vec::new();
    let last_order = filter_order(dim - 1);
    filter_lines(&packing, &mut field, order, last_order, |key, value| {
        let key = packing.reorder(key, last_order, GRID_ORDER);
        if value > lowest {
            dense.push(Entry::new(key, value));
        }
        if let Some(kept) = particle_phi.as_mut() {
            kept.push(Entry::new(key, value));
        }
    });
    let kept = particle_phi.as_ref().map_or(0, Vec::capacity);
    peak =
        peak.max(particle_keys.len() * 16 + list_bytes(field.capacity() + dense.capacity() + kept));
    drop(field);
    if let (Some(out), Some(mut kept)) = (phi_at_particles, particle_phi) {
        kept.sort_unstable_by_key(|e| e.key);
        out.clear();
        out.extend(particle_keys.iter().map(|key| {
            let at = kept.partition_point(|e| e.key < *key);
            kept[at].value
        }));
    }
    dense.sort_unstable_by_key(|e| e.key);
    let stats = thresholds
        .iter()
        .map(|&threshold| {
            clusters_above(
                &packing,
                &dense,
                &particle_keys,
                &snapshot.masses,
                threshold,
            )
        })
        .collect();
    (stats, peak)
}

/// The box filter of `field` (keys in `from` order) along the axis that `to` puts lowest:
/// every cell within one step of a cell of the field along that axis, with its value, is
/// passed to `emit` with its key in `to` order.
fn filter_lines(
    packing: &Packing,
    field: &mut [Entry],
    from: Order,
    to: Order,
    mut emit: impl FnMut(Key, f32),
) {
    for entry in field.iter_mut() {
        *entry = Entry::new(packing.reorder(entry.key(), from, to), entry.value);
    }
    field.sort_unstable_by_key(|e| e.key);
    let mut candidates: Vec<u128> = Vec::new();
    let mut start = 0;
    while start < field.len() {
        let line = packing.line(field[start].key());
        let len = field[start..].partition_point(|e| packing.line(e.key()) == line);
        let cells = &field[start..start + len];
        start += len;
        let value_at = |c: u128| {
            let at = cells.partition_point(|e| packing.lowest(e.key()) < c);
            cells
                .get(at)
                .filter(|e| packing.lowest(e.key()) == c)
                .map_or(0.0, |e| e.value)
        };
        candidates.clear();
        for e in cells {
            let c = packing.lowest(e.key());
            candidates.extend([-1, 0, 1].map(|s| packing.step(c, s)));
        }
        candidates.sort_unstable();
        candidates.dedup();
        let base = line.checked_shl(packing.bits).unwrap_or(0);
        for &c in &candidates {
            let [prev, here, next] = [-1, 0, 1].map(|s| value_at(packing.step(c, s)));
            emit(
                base | c,
                combine_three(packing.n as usize, prev, here, next),
            );
        }
    }
}

/// The clusters of the cells of `dense` (sorted by key, in grid order) above `threshold`,
/// joined face to face periodically, with the masses of the particles in them summed in the
/// snapshot's order and the clusters taken in the order of their first cell (the last axis
/// slowest), as the sweep takes them.
fn clusters_above(
    packing: &Packing,
    dense: &[Entry],
    particle_keys: &[[u64; 2]],
    masses: &[f32],
    threshold: f64,
) -> ClusterStats {
    let below = largest_f32_at_most(threshold);
    // Labels in the order of the cells' place in the grid, so that a root (the smallest label
    // of its cluster) is the cluster's first cell.
    let cells: Vec<[u64; 2]> = dense
        .iter()
        .filter(|e| e.value > below)
        .map(|e| e.key)
        .collect();
    let label_of = |key: [u64; 2]| cells.binary_search(&key).ok();
    let mut parent: Vec<u32> = (0..cells.len() as u32).collect();
    for (label, &key) in cells.iter().enumerate() {
        let cell = packing.unpack(join(key), GRID_ORDER);
        for axis in 0..packing.dim {
            let mut next = cell;
            next[axis] = packing.step(cell[axis], 1);
            let next = split(packing.pack(next, GRID_ORDER));
            if let Some(other) = label_of(next) {
                union(&mut parent, label as u32, other as u32);
            }
        }
    }
    let mut cluster_mass = vec![0.0f64; cells.len()];
    for (&key, &m) in particle_keys.iter().zip(masses) {
        if let Some(label) = label_of(key) {
            cluster_mass[find(&mut parent, label as u32) as usize] += m as f64;
        }
    }
    ClusterStats::of(cluster_mass)
}
