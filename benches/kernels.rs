//! The engine's kernels one by one, for comparing an optimisation of a kernel without the noise
//! of a whole run: the pair prediction, the collision rules, the event queue at the size of the
//! standard systems, and the cell neighbourhood. `cargo bench --bench kernels`.
//! Whole-engine throughput is `clump bench`.

use clump::observe::ClusterDefinition;
use clump::observe::clusters::{ClusterSearch, find_clusters, unit_diameter_volume};
use clump::observe::sensitivity::ClusterRow;
use clump::sim::cells::Grid;
use clump::sim::collide::{bounce, contact_time_before, merge};
use clump::sim::queue::EventQueue;
use clump::sim::vector::Vector;
use clump::snapshot::Snapshot;
use divan::counter::ItemsCount;
use divan::{Bencher, black_box};
use rand::{RngExt as _, SeedableRng as _};

const PAIRS: usize = 4096;

fn main() {
    divan::main();
}

fn rng() -> rand_pcg::Pcg64 {
    rand_pcg::Pcg64::seed_from_u64(3)
}

/// Separations and relative velocities of neighbour pairs as the scan meets them: partners
/// anywhere in the 3 × 3 × 3 block of unit cells, thermal relative velocities.
fn neighbour_pairs() -> Vec<(Vector<3>, Vector<3>)> {
    let mut rng = rng();
    (0..PAIRS)
        .map(|_| {
            let dr = std::array::from_fn(|_| rng.random_range(-2.0..2.0));
            let dv = std::array::from_fn(|_| rng.random_range(-2.0..2.0));
            (dr, dv)
        })
        .collect()
}

/// The pair scan's test, with the horizon a scan typically holds (a mean free time).
#[divan::bench]
fn contact_time(bencher: Bencher) {
    let pairs = neighbour_pairs();
    bencher.counter(ItemsCount::new(PAIRS)).bench(|| {
        pairs
            .iter()
            .map(|(dr, dv)| contact_time_before(dr, dv, 1.0, black_box(0.2)))
            .fold(f64::INFINITY, f64::min)
    });
}

/// Pairs exactly at contact and approaching, as the collision rules see them.
fn contacts() -> Vec<(Vector<3>, Vector<3>, Vector<3>)> {
    neighbour_pairs()
        .into_iter()
        .map(|(dr, dv)| {
            let length = dr.iter().map(|x| x * x).sum::<f64>().sqrt();
            let dr: Vector<3> = dr.map(|x| x / length);
            let b: f64 = dr.iter().zip(&dv).map(|(a, b)| a * b).sum();
            let dv = std::array::from_fn(|k| dv[k] - (b.abs() + 0.1) * dr[k]);
            (dr, dv, [0.0; 3])
        })
        .collect()
}

#[divan::bench]
fn restitution(bencher: Bencher) {
    let pairs = contacts();
    bencher.counter(ItemsCount::new(PAIRS)).bench(|| {
        pairs
            .iter()
            .map(|(dr, dv, _)| bounce(dr, dv, 1.0, black_box(1.0), 0.8).energy_loss)
            .sum::<f64>()
    });
}

#[divan::bench]
fn aggregation(bencher: Bencher) {
    let pairs = contacts();
    bencher.counter(ItemsCount::new(PAIRS)).bench(|| {
        pairs
            .iter()
            .map(|(dr, dv, v)| merge(dr, v, dv, 1.0, black_box(2.0), 1.0, 1.26).diameter)
            .sum::<f64>()
    });
}

/// The queue as the engine drives it, at N = 10⁵: take the earliest event and file its
/// particle's next one a random time later (exponential, as free flights are).
#[divan::bench(args = [10_000, 100_000, 1_000_000])]
fn queue_next_event(bencher: Bencher, n: usize) {
    let mut rng = rng();
    let times: Vec<f64> = (0..n).map(|_| -rng.random::<f64>().ln()).collect();
    let delays: Vec<f64> = (0..PAIRS).map(|_| -rng.random::<f64>().ln()).collect();
    let mut queue = EventQueue::new(times.iter().copied());
    bencher.counter(ItemsCount::new(PAIRS)).bench_local(|| {
        for &delay in &delays {
            let (now, i) = queue.peek();
            queue.update(i, now + delay);
        }
    });
}

#[divan::bench]
fn cell_neighbourhood(bencher: Bencher) {
    let grid = Grid::<3>::new(56.0, 1.0, 0);
    let mut rng = rng();
    let coords: Vec<[u32; 3]> = (0..PAIRS)
        .map(|_| std::array::from_fn(|_| rng.random_range(0..56)))
        .collect();
    bencher.counter(ItemsCount::new(PAIRS)).bench(|| {
        coords
            .iter()
            // Whole, so that the optimiser cannot build only the one cell read.
            .map(|c| divan::black_box(grid.neighbourhood(c)).0[26])
            .fold(0, u32::wrapping_add)
    });
}

/// A granular gas's snapshot at N = 10⁵, φ = 0.3: at the paper's thresholds about half its
/// cells are dense.
fn gas_snapshot(dim: usize) -> Snapshot {
    gas_snapshot_at(dim, 0.3)
}

/// Spheres placed at random, N = 10⁵ at packing fraction `phi`.
fn gas_snapshot_at(dim: usize, phi: f64) -> Snapshot {
    let n = 100_000;
    let box_len = (n as f64 * unit_diameter_volume(dim) / phi).powf(1.0 / dim as f64);
    let mut rng = rng();
    let mut positions: Vec<[f32; 3]> = (0..n)
        .map(|_| {
            std::array::from_fn(|axis| {
                if axis < dim {
                    rng.random_range(0.0..box_len as f32)
                } else {
                    0.0
                }
            })
        })
        .collect();
    // In the order of the engine's unit cells, as its periodic re-sorting keeps particles.
    positions.sort_by_key(|p| (p[2] as u32, p[1] as u32, p[0] as u32));
    Snapshot {
        dim,
        box_len,
        positions,
        velocities: vec![[0.0; 3]; n],
        diameters: vec![1.0; n],
        masses: vec![1.0; n],
        ..Default::default()
    }
}

/// The mean cluster mass of a sample's `timeseries.csv` row (on the simulation thread).
#[divan::bench(args = [2, 3])]
fn cluster_search(bencher: Bencher, dim: usize) {
    let snapshot = gas_snapshot(dim);
    let definition = ClusterDefinition::paper(dim);
    bencher.bench(|| find_clusters(&snapshot, definition.phi_c, definition.cell));
}

/// A whole sample's search: the run's own definition and the four variants of `clusters.csv`
/// (on the observer's thread), with the buffers kept from one sample to the next.
#[divan::bench(args = [1, 2, 3])]
fn cluster_row(bencher: Bencher, dim: usize) {
    let snapshot = gas_snapshot(dim);
    let definition = ClusterDefinition::paper(dim);
    let mut search = ClusterSearch::default();
    bencher.bench_local(|| ClusterRow::measure(&mut search, &snapshot, &definition));
}

/// [`cluster_row`] for the 3D elastic gas at φ = 0.1 of `clump bench`'s whole runs, where the
/// grid of half-diameter cells holds 42 cells per sphere.
#[divan::bench]
fn cluster_row_3d_phi_0_1(bencher: Bencher) {
    let snapshot = gas_snapshot_at(3, 0.1);
    let definition = ClusterDefinition::paper(3);
    let mut search = ClusterSearch::default();
    bencher.bench_local(|| ClusterRow::measure(&mut search, &snapshot, &definition));
}
