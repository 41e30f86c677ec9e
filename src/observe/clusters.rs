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
//!
//! How it is computed: the grid is never held whole. Particles are sorted by their cell's plane
//! along the last axis (one counting sort), and the planes are swept in order with a window of
//! three: each plane is binned and filtered along its own axes, the filter across planes combines
//! the window, and the dense cells of the plane are labelled (runs along the first axis, joined
//! to the rows and the plane before through a union–find over run labels) while the plane is in
//! cache. Memory is O(N) plus a few planes, time O(N) plus one pass over the cells, and every
//! threshold of one grid is labelled in the same sweep. The sums are taken in the recipe's order
//! (particles in their order, the filter along the first axis, then the second, then the third;
//! clusters in the order of their first cell), so that every digit is that of the recipe
//! computed cell by cell over the whole grid.

use crate::snapshot::Snapshot;

pub use super::grid::{ClusterStats, unit_diameter_volume};
use super::grid::{Grid, combine_three, largest_f32_at_most, union};

/// Finds the clusters of `snapshot` by the recipe in the module documentation.
pub fn find_clusters(snapshot: &Snapshot, phi_c: f64, target_cell: f64) -> ClusterStats {
    ClusterSearch::default().clusters(snapshot, target_cell, &[phi_c])[0]
}

/// Local packing fraction at every particle (the value of the cell holding its centre).
pub fn local_packing_fraction(snapshot: &Snapshot, target_cell: f64) -> Vec<f32> {
    let mut phi = Vec::new();
    ClusterSearch::default().sweep(snapshot, target_cell, &[], Some(&mut phi));
    phi
}

/// The label of a cell that is not dense.
const GAS: u32 = u32::MAX;

/// `out[c] = values[c - 1] + values[c] + values[c + 1]` along `axis` of whole lines of `n`
/// cells, periodically, by the rule of [`combine_three`].
fn box_filter_along(n: usize, axis: usize, values: &[f32], out: &mut [f32]) {
    if n == 1 {
        // A line of one cell is its own neighbour on both sides.
        out.iter_mut()
            .zip(values)
            .for_each(|(o, &v)| *o = combine_three(1, v, v, v));
    } else {
        combine_along(n, axis, values, out, |p, h, x| combine_three(n, p, h, x));
    }
}

/// `out[c] = combine(values[c - 1], values[c], values[c + 1])` along `axis`, periodically,
/// over whole blocks of `n^axis` consecutive cells at a time, so that the loop vectorises; the
/// first axis, whose blocks are single cells, runs along each line instead.
fn combine_along(
    n: usize,
    axis: usize,
    values: &[f32],
    out: &mut [f32],
    combine: impl Fn(f32, f32, f32) -> f32,
) {
    if axis == 0 {
        for (line, o) in values.chunks_exact(n).zip(out.chunks_exact_mut(n)) {
            o[0] = combine(line[n - 1], line[0], line[1]);
            for (o, w) in o[1..n - 1].iter_mut().zip(line.windows(3)) {
                *o = combine(w[0], w[1], w[2]);
            }
            o[n - 1] = combine(line[n - 2], line[n - 1], line[0]);
        }
        return;
    }
    let inner = n.pow(axis as u32);
    for (line, line_out) in values
        .chunks_exact(n * inner)
        .zip(out.chunks_exact_mut(n * inner))
    {
        for (c, block_out) in line_out.chunks_exact_mut(inner).enumerate() {
            let block = |c: usize| &line[c * inner..(c + 1) * inner];
            let (prev, here, next) = (block((c + n - 1) % n), block(c), block((c + 1) % n));
            combine_blocks(prev, here, next, block_out, &combine);
        }
    }
}

fn combine_blocks(
    prev: &[f32],
    here: &[f32],
    next: &[f32],
    out: &mut [f32],
    combine: impl Fn(f32, f32, f32) -> f32,
) {
    for (((o, &p), &h), &x) in out.iter_mut().zip(prev).zip(here).zip(next) {
        *o = combine(p, h, x);
    }
}

/// The dense cells of one plane, labelled by runs along the first axis.
#[derive(Default)]
struct LabelPlane {
    /// A bit per cell, set where the cell is dense: `words` words per row.
    dense: Vec<u64>,
    /// The run label of each dense cell; the other cells hold whatever they last held.
    cells: Vec<u32>,
    /// Whether the plane last labelled here has a dense cell.
    any: bool,
}

/// The clusters of one threshold as the sweep builds them.
#[derive(Default)]
struct Labels {
    /// A cell is dense when its φ exceeds this (the threshold, rounded down to an f32).
    below: f32,
    /// Words of [`LabelPlane::dense`] per row.
    words: usize,
    /// The union–find forest over run labels; a root is the smallest label of its cluster,
    /// which is the label of the cluster's first cell.
    parent: Vec<u32>,
    /// The first plane (kept for the periodic join with the last) and two that alternate.
    planes: [LabelPlane; 3],
    /// Each particle's label, in the snapshot's order, or [`GAS`].
    particle: Vec<u32>,
}

impl Labels {
    fn reset(&mut self, threshold: f64, grid: &Grid, particles: usize) {
        self.below = largest_f32_at_most(threshold);
        self.words = grid.n.div_ceil(64);
        self.parent.clear();
        for plane in &mut self.planes {
            plane.cells.clear();
            plane.cells.resize(grid.plane_len, GAS);
            plane.dense.clear();
            plane.dense.resize(grid.rows() * self.words, 0);
            plane.any = false;
        }
        self.particle.clear();
        self.particle.resize(particles, GAS);
    }

    /// The slot of plane `z`: the first plane has its own, the others alternate.
    fn slot(z: usize) -> usize {
        if z == 0 { 0 } else { 1 + (z & 1) }
    }

    /// Labels the dense cells of plane `z` (φ in `phi`, or none dense if `None`) and joins them
    /// within the plane and to plane `z − 1`.
    fn label_plane(&mut self, grid: &Grid, z: usize, phi: Option<&[f32]>) {
        let (n, words) = (grid.n, self.words);
        let slot = Self::slot(z);
        let Some(phi) = phi else {
            self.planes[slot].any = false;
            return;
        };
        let below = self.below;
        let plane = &mut self.planes[slot];
        plane.any = false;
        for ((row, cells), dense) in phi
            .chunks_exact(n)
            .zip(plane.cells.chunks_exact_mut(n))
            .zip(plane.dense.chunks_exact_mut(words))
        {
            let mut found = 0;
            for (word, chunk) in dense.iter_mut().zip(row.chunks(64)) {
                *word = dense_bits(chunk, below);
                found |= *word;
            }
            if found == 0 {
                continue;
            }
            plane.any = true;
            // Runs of consecutive dense cells share a label.
            let (mut run, mut after_run) = (GAS, usize::MAX);
            let parent = &mut self.parent;
            for_each_bit(dense, |x| {
                if x != after_run {
                    run = parent.len() as u32;
                    parent.push(run);
                }
                cells[x] = run;
                after_run = x + 1;
            });
            let last = n - 1;
            if n > 1 && dense[0] & 1 != 0 && dense[last / 64] >> (last % 64) & 1 != 0 {
                union(parent, cells[0], cells[last]);
            }
        }
        if !plane.any {
            return;
        }
        let rows = grid.rows();
        for r in 0..rows {
            let next = (r + 1) % rows;
            if next != r {
                let (a, b) = (r * n, next * n);
                join_rows(
                    &mut self.parent,
                    [
                        &plane.dense[r * words..][..words],
                        &plane.dense[next * words..][..words],
                    ],
                    [&plane.cells[a..a + n], &plane.cells[b..b + n]],
                );
            }
        }
        if z > 0 {
            self.join_planes(grid, Self::slot(z - 1), slot);
        }
    }

    /// Joins the dense cells of two planes that face each other.
    fn join_planes(&mut self, grid: &Grid, a: usize, b: usize) {
        let [first, second] = [&self.planes[a], &self.planes[b]];
        if !(first.any && second.any) {
            return;
        }
        let (n, words) = (grid.n, self.words);
        for r in 0..grid.rows() {
            let (cells, dense) = (r * n..(r + 1) * n, r * words..(r + 1) * words);
            join_rows(
                &mut self.parent,
                [&first.dense[dense.clone()], &second.dense[dense]],
                [&first.cells[cells.clone()], &second.cells[cells]],
            );
        }
    }

    /// The label of cell `cell` of plane `z`, just labelled, whose φ is `phi`.
    fn label_of(&self, z: usize, cell: usize, phi: f32) -> u32 {
        if phi > self.below {
            self.planes[Self::slot(z)].cells[cell]
        } else {
            GAS
        }
    }

    /// The clusters' statistics once every plane is labelled, masses summed in the snapshot's
    /// order and clusters taken in the order of their roots.
    fn stats(&mut self, masses: &[f32]) -> ClusterStats {
        // Every label's parent is at most the label, so one pass upwards points each at its
        // root.
        for label in 0..self.parent.len() {
            self.parent[label] = self.parent[self.parent[label] as usize];
        }
        let mut cluster_mass = vec![0.0f64; self.parent.len()];
        for (&label, &m) in self.particle.iter().zip(masses) {
            if label != GAS {
                cluster_mass[self.parent[label as usize] as usize] += m as f64;
            }
        }
        ClusterStats::of(cluster_mass)
    }
}

/// Bit k set where `values[k] > below`, for up to 64 values.
fn dense_bits(values: &[f32], below: f32) -> u64 {
    let scalar = |bits: u64, start: usize, values: &[f32]| {
        (start..)
            .zip(values)
            .fold(bits, |bits, (k, &v)| bits | ((v > below) as u64) << k)
    };
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_cmpgt_ps, _mm_loadu_ps, _mm_movemask_ps, _mm_set1_ps};
        let fours = values.chunks_exact(4);
        let rest = fours.remainder();
        let bits = fours.enumerate().fold(0, |bits, (k, four)| {
            // SAFETY: `four` holds the four f32 that the unaligned load reads; SSE is part of
            // every x86_64 processor.
            let mask = unsafe {
                let v = _mm_loadu_ps(four.as_ptr());
                _mm_movemask_ps(_mm_cmpgt_ps(v, _mm_set1_ps(below)))
            };
            bits | (mask as u64) << (4 * k)
        });
        scalar(bits, values.len() - rest.len(), rest)
    }
    #[cfg(not(target_arch = "x86_64"))]
    scalar(0, 0, values)
}

/// Calls `visit(x)` for every set bit `x` of `words`, in increasing order.
fn for_each_bit(words: &[u64], mut visit: impl FnMut(usize)) {
    for (w, &word) in words.iter().enumerate() {
        let mut bits = word;
        while bits != 0 {
            visit(w * 64 + bits.trailing_zeros() as usize);
            bits &= bits - 1;
        }
    }
}

/// Joins the labels of cells facing each other in two rows, where both are dense: once for
/// each stretch of cells dense in both, which lies within one run of each row.
fn join_rows(parent: &mut [u32], [dense_a, dense_b]: [&[u64]; 2], [a, b]: [&[u32]; 2]) {
    let mut carry = 0;
    for (w, (&x, &y)) in dense_a.iter().zip(dense_b).enumerate() {
        let both = x & y;
        let mut starts = both & !(both << 1 | carry);
        carry = both >> 63;
        while starts != 0 {
            let cell = w * 64 + starts.trailing_zeros() as usize;
            starts &= starts - 1;
            union(parent, a[cell], b[cell]);
        }
    }
}

/// The buffers of the cluster search, kept from one search to the next so that a run's
/// samples allocate nothing after the first.
#[derive(Default)]
pub struct ClusterSearch {
    /// Each particle's plane and its cell there, in the snapshot's order.
    located: Vec<(u32, u32)>,
    /// Where each plane's particles start in `order` (one more entry than planes).
    plane_start: Vec<u32>,
    /// Particle indices sorted by plane, in the snapshot's order within a plane.
    order: Vec<u32>,
    /// The cell within its plane of each particle of `order`.
    order_cell: Vec<u32>,
    /// Planes filtered along their own axes: the first, the last, and three for the window.
    first: Vec<f32>,
    last: Vec<f32>,
    window: [Vec<f32>; 3],
    scratch: Vec<f32>,
    zeros: Vec<f32>,
    phi: Vec<f32>,
    labels: Vec<Labels>,
    /// The most the dilute search's lists have held, which it frees after each search.
    dilute_bytes: usize,
}

impl ClusterSearch {
    /// Bytes the buffers hold.
    pub fn bytes(&self) -> usize {
        let planes = [
            &self.first,
            &self.last,
            &self.scratch,
            &self.zeros,
            &self.phi,
        ]
        .into_iter()
        .chain(&self.window)
        .map(|p| p.capacity() * 4)
        .sum::<usize>();
        let labels = self
            .labels
            .iter()
            .map(|l| {
                (l.parent.capacity() + l.particle.capacity()) * 4
                    + l.planes
                        .iter()
                        .map(|p| p.cells.capacity() * 4 + p.dense.capacity() * 8)
                        .sum::<usize>()
            })
            .sum::<usize>();
        planes
            + labels
            + self.dilute_bytes
            + (self.located.capacity() * 8
                + (self.plane_start.capacity()
                    + self.order.capacity()
                    + self.order_cell.capacity())
                    * 4)
    }

    /// The clusters of `snapshot` on the grid of `target_cell` for each threshold φ_c.
    pub fn clusters(
        &mut self,
        snapshot: &Snapshot,
        target_cell: f64,
        thresholds: &[f64],
    ) -> Vec<ClusterStats> {
        self.sweep(snapshot, target_cell, thresholds, None)
    }

    /// One sweep over the planes of the grid of `target_cell`: the clusters for each threshold
    /// and, if asked for, the local packing fraction at every particle.
    fn sweep(
        &mut self,
        snapshot: &Snapshot,
        target_cell: f64,
        thresholds: &[f64],
        mut phi_at_particles: Option<&mut Vec<f32>>,
    ) -> Vec<ClusterStats> {
        let grid = Grid::new(snapshot.dim, snapshot.box_len, target_cell);
        if !grid.streams(snapshot.len()) {
            let (stats, bytes) =
                super::dilute::sweep(snapshot, &grid, thresholds, phi_at_particles);
            self.dilute_bytes = self.dilute_bytes.max(bytes);
            return stats;
        }
        self.sort_into_planes(snapshot, &grid);
        for buffer in [
            &mut self.first,
            &mut self.last,
            &mut self.scratch,
            &mut self.phi,
        ]
        .into_iter()
        .chain(&mut self.window)
        {
            buffer.clear();
            buffer.resize(grid.plane_len, 0.0);
        }
        self.zeros.clear();
        self.zeros.resize(grid.plane_len, 0.0);
        if self.labels.len() < thresholds.len() {
            self.labels.resize_with(thresholds.len(), Labels::default);
        }
        for (labels, &threshold) in self.labels.iter_mut().zip(thresholds) {
            labels.reset(threshold, &grid, snapshot.len());
        }
        if let Some(phi) = phi_at_particles.as_deref_mut() {
            phi.clear();
            phi.resize(snapshot.len(), 0.0);
        }
        let equal = snapshot
            .diameters
            .split_first()
            .filter(|(first, rest)| rest.iter().all(|d| d == *first))
            .map(|(&first, _)| first);
        let planes = grid.planes;
        let first = self.filter_plane(snapshot, &grid, 0, Buffer::First, equal);
        let last =
            planes > 1 && self.filter_plane(snapshot, &grid, planes - 1, Buffer::Last, equal);
        let mut filled = [false; 3];
        for z in 0..planes {
            let held = |z: usize, filled: &[bool; 3]| match z {
                0 => first,
                z if z == planes - 1 => last,
                z => filled[z % 3],
            };
            if planes > 2 && z + 1 < planes - 1 {
                filled[(z + 1) % 3] =
                    self.filter_plane(snapshot, &grid, z + 1, Buffer::Window((z + 1) % 3), equal);
            }
            let window = [(z + planes - 1) % planes, z, (z + 1) % planes];
            let nonempty = window.map(|w| held(w, &filled));
            let phi = if grid.dim == 1 {
                // The line has been filtered whole along its only axis.
                first.then_some(&self.first[..])
            } else if nonempty.iter().any(|&b| b) {
                let [prev, here, next] = window.map(|w| {
                    if held(w, &filled) {
                        filtered_plane(&self.first, &self.last, &self.window, w, planes)
                    } else {
                        &self.zeros[..]
                    }
                });
                let n = grid.n;
                combine_blocks(prev, here, next, &mut self.phi, |p, h, x| {
                    combine_three(n, p, h, x)
                });
                Some(&self.phi[..])
            } else {
                None
            };
            for labels in &mut self.labels[..thresholds.len()] {
                labels.label_plane(&grid, z, phi);
            }
            if let Some(phi) = phi {
                let range = self.plane_start[z] as usize..self.plane_start[z + 1] as usize;
                for (&i, &cell) in self.order[range.clone()]
                    .iter()
                    .zip(&self.order_cell[range])
                {
                    let here = phi[cell as usize];
                    for labels in &mut self.labels[..thresholds.len()] {
                        labels.particle[i as usize] = labels.label_of(z, cell as usize, here);
                    }
                    if let Some(out) = phi_at_particles.as_deref_mut() {
                        out[i as usize] = phi[cell as usize];
                    }
                }
            }
        }
        self.labels[..thresholds.len()]
            .iter_mut()
            .map(|labels| {
                if planes > 1 {
                    labels.join_planes(&grid, Labels::slot(planes - 1), 0);
                }
                labels.stats(&snapshot.masses)
            })
            .collect()
    }

    /// Sorts the particles by plane (a stable counting sort).
    fn sort_into_planes(&mut self, snapshot: &Snapshot, grid: &Grid) {
        self.located.clear();
        self.plane_start.clear();
        self.plane_start.resize(grid.planes + 1, 0);
        for &p in &snapshot.positions {
            let (plane, cell) = grid.locate(p);
            self.located.push((plane as u32, cell));
            self.plane_start[plane + 1] += 1;
        }
        for z in 0..grid.planes {
            self.plane_start[z + 1] += self.plane_start[z];
        }
        self.order.clear();
        self.order.resize(snapshot.len(), 0);
        self.order_cell.clear();
        self.order_cell.resize(snapshot.len(), 0);
        let mut cursor = self.plane_start.clone();
        for (i, &(plane, cell)) in self.located.iter().enumerate() {
            let k = &mut cursor[plane as usize];
            self.order[*k as usize] = i as u32;
            self.order_cell[*k as usize] = cell;
            *k += 1;
        }
    }

    /// Bins plane `z`'s particles into `buffer` and filters it along the plane's own axes;
    /// false (and the buffer untouched) if the plane holds no particle, so that it is all zero.
    fn filter_plane(
        &mut self,
        snapshot: &Snapshot,
        grid: &Grid,
        z: usize,
        buffer: Buffer,
        equal_diameter: Option<f32>,
    ) -> bool {
        let range = self.plane_start[z] as usize..self.plane_start[z + 1] as usize;
        if range.is_empty() {
            return false;
        }
        let dim = grid.dim as i32;
        // Volumes in units of the block's, so that the filtered field is φ itself; f32 as φ
        // is kept, which halves the memory the passes stream through.
        let unit = (unit_diameter_volume(grid.dim) / (3.0 * grid.side).powi(dim)) as f32;
        let out = match buffer {
            Buffer::First => &mut self.first,
            Buffer::Last => &mut self.last,
            Buffer::Window(k) => &mut self.window[k],
        };
        out.fill(0.0);
        let cells = &self.order_cell[range.clone()];
        if let Some(sigma) = equal_diameter {
            // Spheres of one size (a granular gas) share one volume, computed once.
            let volume = unit * sigma.powi(dim);
            for &cell in cells {
                out[cell as usize] += volume;
            }
        } else {
            for (&i, &cell) in self.order[range].iter().zip(cells) {
                out[cell as usize] += unit * snapshot.diameters[i as usize].powi(dim);
            }
        }
        for axis in 0..grid.plane_axes {
            box_filter_along(grid.n, axis, out, &mut self.scratch);
            std::mem::swap(out, &mut self.scratch);
        }
        true
    }
}

/// The filtered plane `z` of `planes`, held in the buffer its place in the sweep gives it.
fn filtered_plane<'a>(
    first: &'a [f32],
    last: &'a [f32],
    window: &'a [Vec<f32>; 3],
    z: usize,
    planes: usize,
) -> &'a [f32] {
    match z {
        0 => first,
        z if z == planes - 1 => last,
        z => &window[z % 3],
    }
}

/// Where a filtered plane is kept.
#[derive(Clone, Copy)]
enum Buffer {
    First,
    Last,
    Window(usize),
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

    /// Most of `particles` spheres of assorted sizes and masses in four blobs (one may cross
    /// the boundary), the rest a gas.
    fn blobs(dim: usize, box_len: f64, particles: usize, rng: &mut rand_pcg::Pcg64) -> Snapshot {
        use rand::RngExt as _;
        let mut s = Snapshot {
            dim,
            box_len,
            ..Default::default()
        };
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
        s
    }

    #[test]
    fn the_dilute_search_gives_the_sweeps_digits() {
        use rand::SeedableRng as _;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(12);
        for (dim, box_len, particles) in [
            (1, 300.0, 200),
            (2, 24.0, 300),
            (3, 14.0, 400),
            (3, 7.3, 150),
            (2, 2.5, 6),
            (2, 1.6, 3),
        ] {
            let s = blobs(dim, box_len, particles, &mut rng);
            for (thresholds, cell) in [
                (&[0.2, 0.3, 0.15][..], 1.0),
                (&[0.31][..], 0.5),
                (&[0.21][..], 2.0),
                (&[0.5][..], 1.3),
            ] {
                let grid = Grid::new(dim, box_len, cell);
                assert!(grid.streams(s.len()), "{dim}D {box_len} {cell}");
                let (mut phi_swept, mut phi_dilute) = (Vec::new(), Vec::new());
                let swept =
                    ClusterSearch::default().sweep(&s, cell, thresholds, Some(&mut phi_swept));
                let (dilute, _) =
                    super::super::dilute::sweep(&s, &grid, thresholds, Some(&mut phi_dilute));
                assert_eq!(swept, dilute, "{dim}D {box_len} {cell}");
                assert_eq!(phi_swept, phi_dilute, "{dim}D {box_len} {cell}");
                assert!(swept.iter().any(|c| c.count > 0) || box_len < 3.0);
            }
        }
    }

    #[test]
    fn a_dilute_box_is_searched_without_its_empty_cells() {
        // Two pairs of touching spheres in a box of 10⁹ cells in 3D and 10¹⁰ in 1D.
        for (dim, box_len) in [(3, 1000.0), (1, 1e10)] {
            let mut s = Snapshot {
                dim,
                box_len,
                ..Default::default()
            };
            for x in [10.2f32, 10.9, 500.1, 500.8] {
                s.positions.push([x, if dim == 3 { 7.5 } else { 0.0 }, 0.0]);
                s.diameters.push(1.0);
                s.masses.push(1.0);
                s.velocities.push([0.0; 3]);
            }
            assert!(!Grid::new(dim, box_len, 1.0).streams(s.len()));
            let stats = find_clusters(&s, 0.01, 1.0);
            assert_eq!(stats.count, 2, "{dim}D: {stats:?}");
            assert_eq!(stats.mass_in_clusters, 4.0);
        }
    }

    #[test]
    fn the_search_agrees_with_the_recipe_followed_literally() {
        use rand::SeedableRng as _;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        for (dim, box_len, particles) in [(2, 24.0, 120), (3, 14.0, 240)] {
            let s = blobs(dim, box_len, particles, &mut rng);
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
