//! Initial states: random non-overlapping unit spheres, and velocities with zero total momentum
//! scaled to kT = 1.

use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;

use super::cells::NONE;
use super::config::VelocityDistribution;
use super::vector::{Vector, minimum_image, norm2, sub};

/// How the positions were made: random ones can be used at once, a lattice must melt first.
/// A few small systems at the highest packing fractions fit neither (in 2D at φ = 0.7 some
/// n ≤ 20, in 3D at φ = 0.48 some n ≤ 58).
pub enum Placement<const D: usize> {
    Random(Vec<Vector<D>>),
    Lattice(Vec<Vector<D>>),
    Crowded,
}

/// `n` unit spheres in a periodic box of side `box_len`, uniformly at random without overlap.
/// In 1D the gaps between rods are drawn exactly (any density). In 2D and 3D random sequential
/// insertion is tried with a bounded number of attempts; where it cannot reach the density (it
/// jams near 0.55 in 2D and 0.38 in 3D) the spheres go on a simple lattice to be melted.
pub fn place<const D: usize>(n: usize, box_len: f64, rng: &mut Pcg64) -> Placement<D> {
    if D == 1 {
        return Placement::Random(random_rods(n, box_len, rng));
    }
    match random_insertion(n, box_len, rng) {
        Some(positions) => Placement::Random(positions),
        None => lattice(n, box_len, rng).map_or(Placement::Crowded, Placement::Lattice),
    }
}

fn random_rods<const D: usize>(n: usize, box_len: f64, rng: &mut Pcg64) -> Vec<Vector<D>> {
    // Uniform hard rods: n sorted uniform points on the free length L − n, each pushed right by
    // the rods before it, then the whole row shifted by a random offset.
    let free = box_len - n as f64;
    let mut gaps: Vec<f64> = (0..n).map(|_| rng.random::<f64>() * free).collect();
    gaps.sort_by(f64::total_cmp);
    let offset = rng.random::<f64>() * box_len;
    gaps.iter()
        .enumerate()
        .map(|(k, g)| std::array::from_fn(|_| (g + k as f64 + 0.5 + offset).rem_euclid(box_len)))
        .collect()
}

/// Random sequential insertion: uniform trial positions, each kept if it overlaps no sphere kept
/// before, until `n` are placed or the attempt budget runs out.
fn random_insertion<const D: usize>(
    n: usize,
    box_len: f64,
    rng: &mut Pcg64,
) -> Option<Vec<Vector<D>>> {
    let mut grid = InsertionGrid::<D>::new(box_len, n);
    let mut positions: Vec<Vector<D>> = Vec::with_capacity(n);
    let budget = 200 * n as u64 + 1_000_000;
    let mut attempts = 0u64;
    while positions.len() < n {
        attempts += 1;
        if attempts > budget {
            return None;
        }
        let x: Vector<D> = std::array::from_fn(|_| rng.random::<f64>() * box_len);
        let coord = grid.coord_of(&x);
        if !grid.overlaps(&x, &coord) {
            grid.insert(x, &coord);
            positions.push(x);
        }
    }
    Some(positions)
}

/// The spheres kept so far, on cells of side at least one diameter (the layout of
/// [`super::cells::Grid`]), arranged for the overlap test of one trial position.
///
/// Insertion is bound by memory latency: most trials at φ = 0.3 are rejected after a look at a
/// few neighbours, and a linked list per cell would cost a cache miss per neighbour. So most
/// spheres sit in `sorted`, ordered by cell with `start` as offsets (compressed rows): the three
/// cells of a row along the first axis are one contiguous slice. The spheres kept since the last
/// rebuild sit in `recent` with a linked list per cell; when they reach an eighth of cells plus
/// spheres, everything is sorted again (O(cells + n) each time). The decisions are those of a
/// test against every sphere kept, made with the same arithmetic, so a seed gives the same
/// placement as a brute-force search over all of them (tested).
struct InsertionGrid<const D: usize> {
    cells_per_side: usize,
    side: f64,
    box_len: f64,
    /// `sorted[start[c]..start[c + 1]]` are the positions in cell `c`; `start` has one entry more
    /// than there are cells.
    start: Vec<u32>,
    sorted: Vec<Vector<D>>,
    /// Cell index of every kept sphere, in the order kept (sorted ones first).
    cell: Vec<u32>,
    /// Positions kept since the last rebuild (`cell[sorted.len()..]` are their cells), the
    /// first of each cell's list in `head` and the next in `next`.
    recent: Vec<Vector<D>>,
    head: Vec<u32>,
    next: Vec<u32>,
    /// One bit per cell, set where `head` names a recent sphere: a lookup that fits the cache
    /// where `head` would not.
    has_recent: Vec<u64>,
    /// Offsets along the other axes of the rows of cells around a sphere's own, nearest first
    /// (its own row, then those across a face, then across an edge).
    rows: Vec<[isize; D]>,
}

impl<const D: usize> InsertionGrid<D> {
    fn new(box_len: f64, capacity: usize) -> Self {
        // As in `Grid::new` with a minimum side of one diameter, and at least one sphere in two
        // cells at the end, so that a dilute box costs memory in proportion to its spheres. The
        // spheres kept do not depend on the cells' size.
        let room = (box_len.powi(D as i32) / (2 * capacity.max(1)) as f64).powf(1.0 / D as f64);
        let fit = (box_len / room.max(1.0)).floor();
        let cells_per_side = if fit >= 3.0 { fit as usize } else { 1 };
        let cells = cells_per_side.pow(D as u32);
        let mut rows: Vec<[isize; D]> = (0..3usize.pow(D as u32 - 1))
            .map(|r| {
                let mut rest = r;
                std::array::from_fn(|k| {
                    if k == 0 {
                        return 0;
                    }
                    let digit = rest % 3;
                    rest /= 3;
                    [0, 1, -1][digit]
                })
            })
            .collect();
        rows.sort_by_key(|offset| offset.iter().filter(|&&o| o != 0).count());
        if cells_per_side == 1 {
            rows.truncate(1);
        }
        Self {
            cells_per_side,
            side: box_len / cells_per_side as f64,
            box_len,
            start: vec![0; cells + 1],
            sorted: Vec::new(),
            cell: Vec::with_capacity(capacity),
            recent: Vec::new(),
            head: vec![NONE; cells],
            next: Vec::new(),
            has_recent: vec![0; cells.div_ceil(64)],
            rows,
        }
    }

    /// The cell coordinates of a position inside the box (`Grid::coord_of`; truncation is the
    /// floor for the non-negative coordinates here).
    #[inline(always)]
    fn coord_of(&self, x: &Vector<D>) -> [usize; D] {
        let last = self.cells_per_side - 1;
        std::array::from_fn(|k| ((x[k] / self.side) as usize).min(last))
    }

    #[inline(always)]
    fn touches(&self, p: &Vector<D>, x: &Vector<D>) -> bool {
        norm2(&minimum_image(sub(p, x), self.box_len)) < 1.0
    }

    /// Whether a sphere at `x` (in cell `coord`) would overlap one kept already. The rows of the
    /// neighbourhood are looked at nearest first (the sphere's own row, then those across a face),
    /// so that a rejected trial usually stops after one or two slices.
    fn overlaps(&self, x: &Vector<D>, coord: &[usize; D]) -> bool {
        let m = self.cells_per_side;
        let cx = coord[0];
        for offset in &self.rows {
            // Index of the row's first cell (first axis fastest).
            let mut base = 0;
            for k in (1..D).rev() {
                let c = (coord[k] + m).wrapping_add_signed(offset[k]) % m;
                base = base * m + c;
            }
            let base = base * m;
            // The row's three cells as at most two slices of the sorted part.
            let (a, b) = if m == 1 {
                ((base, base + 1), (0, 0))
            } else if cx == 0 {
                ((base, base + 2), (base + m - 1, base + m))
            } else if cx == m - 1 {
                ((base + m - 2, base + m), (base, base + 1))
            } else {
                ((base + cx - 1, base + cx + 2), (0, 0))
            };
            for (lo, hi) in [a, b] {
                let (lo, hi) = (self.start[lo] as usize, self.start[hi] as usize);
                if self.sorted[lo..hi].iter().any(|p| self.touches(p, x)) {
                    return true;
                }
            }
            if !self.recent.is_empty() {
                for (lo, hi) in [a, b] {
                    for c in lo..hi {
                        if self.has_recent[c / 64] & (1 << (c % 64)) == 0 {
                            continue;
                        }
                        let mut k = self.head[c];
                        while k != NONE {
                            if self.touches(&self.recent[k as usize], x) {
                                return true;
                            }
                            k = self.next[k as usize];
                        }
                    }
                }
            }
        }
        false
    }

    fn insert(&mut self, x: Vector<D>, coord: &[usize; D]) {
        let m = self.cells_per_side;
        let c = (0..D).rev().fold(0, |index, k| index * m + coord[k]);
        self.cell.push(c as u32);
        self.next.push(self.head[c]);
        self.head[c] = self.recent.len() as u32;
        self.has_recent[c / 64] |= 1 << (c % 64);
        self.recent.push(x);
        // A rebuild costs O(cells + n): at most one per (cells + n) / 8 insertions keeps their
        // total within a few passes over the final arrays.
        if self.recent.len() > (self.start.len() + self.sorted.len()) / 8 {
            self.rebuild();
        }
    }

    /// Moves the recent spheres into the sorted part (a counting sort of all by cell).
    fn rebuild(&mut self) {
        for &c in &self.cell[self.sorted.len()..] {
            self.head[c as usize] = NONE;
        }
        self.has_recent.fill(0);
        self.next.clear();
        self.start.fill(0);
        for &c in &self.cell {
            self.start[c as usize + 1] += 1;
        }
        for c in 1..self.start.len() {
            self.start[c] += self.start[c - 1];
        }
        let mut fill = self.start.clone();
        let mut sorted = vec![[0.0; D]; self.cell.len()];
        for (x, &c) in self.sorted.iter().chain(&self.recent).zip(&self.cell) {
            sorted[fill[c as usize] as usize] = *x;
            fill[c as usize] += 1;
        }
        self.sorted = sorted;
        self.recent.clear();
        // `cell` follows the new order: each cell's index repeated for its spheres.
        self.cell.clear();
        for c in 0..self.start.len() - 1 {
            let count = (self.start[c + 1] - self.start[c]) as usize;
            self.cell.extend(std::iter::repeat_n(c as u32, count));
        }
    }
}

/// The first `n` sites, in random order, of a periodic lattice with room for unit spheres: the
/// smallest simple lattice with at least `n` sites where its spacing is a diameter or more,
/// else the roomiest of the simple, centred and (in 3D) face-centred lattices with any number
/// of cells along each axis. Just above a square or a cube number of spheres the simple lattice
/// needs a whole row more and its spacing falls below a diameter; a centred one holds twice the
/// sites per cell.
/// The least spacing of lattice sites: a margin over touching, so that rounding in the
/// positions cannot make an overlap, and so that no spheres start in contact (a periodic row
/// of touching spheres passes its momentum round for ever at t = 0).
const ROOM: f64 = 1.0 + 1e-9;

fn lattice<const D: usize>(n: usize, box_len: f64, rng: &mut Pcg64) -> Option<Vec<Vector<D>>> {
    let per_side = (n as f64).powf(1.0 / D as f64).ceil() as usize;
    let per_side = if per_side.pow(D as u32) < n {
        per_side + 1
    } else {
        per_side
    };
    let mut sites = if box_len / per_side as f64 >= ROOM {
        lattice_sites(&[[0.0; D]], [per_side; D], box_len, 0.5)
    } else {
        let (basis, cells) = roomiest_lattice::<D>(n, box_len)?;
        lattice_sites(&basis, cells, box_len, 0.25)
    };
    for k in (1..sites.len()).rev() {
        sites.swap(k, rng.random_range(0..=k));
    }
    sites.truncate(n);
    Some(sites)
}

/// Every site of the lattice with `cells[k]` cells along axis k and the sites `basis` (in cell
/// units) in each, shifted by `shift` cells from the origin; axis 0 runs fastest.
fn lattice_sites<const D: usize>(
    basis: &[[f64; D]],
    cells: [usize; D],
    box_len: f64,
    shift: f64,
) -> Vec<Vector<D>> {
    let total: usize = cells.iter().product();
    let side: [f64; D] = std::array::from_fn(|k| box_len / cells[k] as f64);
    (0..total)
        .flat_map(|c| {
            let cell = digits(c, cells);
            basis.iter().map(move |offset| {
                std::array::from_fn(|k| (cell[k] as f64 + offset[k] + shift) * side[k])
            })
        })
        .collect()
}

/// The basis and cells per axis of the lattice with at least `n` sites whose nearest sites are
/// farthest apart, if that is more than a diameter.
fn roomiest_lattice<const D: usize>(n: usize, box_len: f64) -> Option<(Vec<[f64; D]>, [usize; D])> {
    let mut bases: Vec<Vec<[f64; D]>> = vec![vec![[0.0; D]], vec![[0.0; D], [0.5; D]]];
    if D == 3 {
        bases.push(
            [
                [0.0, 0.0, 0.0],
                [0.5, 0.5, 0.0],
                [0.5, 0.0, 0.5],
                [0.0, 0.5, 0.5],
            ]
            .iter()
            .map(|o| std::array::from_fn(|k| o[k]))
            .collect(),
        );
    }
    let mut best: Option<(f64, usize, [usize; D])> = None;
    for (b, basis) in bases.iter().enumerate() {
        let ideal = (n as f64 / basis.len() as f64).powf(1.0 / D as f64).ceil() as usize;
        let (low, high) = (ideal.saturating_sub(2).max(1), ideal + 2);
        let choices = (high - low + 1).pow(D as u32);
        for choice in 0..choices {
            let cells = digits(choice, [high - low + 1; D]).map(|m| low + m);
            if basis.len() * cells.iter().product::<usize>() < n {
                continue;
            }
            let room = nearest_sites(basis, cells, box_len);
            if best.is_none_or(|(r, ..)| room > r) {
                best = Some((room, b, cells));
            }
        }
    }
    let (room, b, cells) = best?;
    (room >= ROOM).then(|| (bases.swap_remove(b), cells))
}

/// The digits of `index` in the mixed radix `radix`, the first digit varying fastest: the
/// coordinates of a cell, a choice of cells per axis, a neighbouring image.
fn digits<const D: usize>(mut index: usize, radix: [usize; D]) -> [usize; D] {
    std::array::from_fn(|k| {
        let digit = index % radix[k];
        index /= radix[k];
        digit
    })
}

/// The distance between the nearest two sites of a periodic lattice: cells are rectangular,
/// so the nearest image of each pair of basis sites lies within one cell along every axis.
fn nearest_sites<const D: usize>(basis: &[[f64; D]], cells: [usize; D], box_len: f64) -> f64 {
    let side: [f64; D] = std::array::from_fn(|k| box_len / cells[k] as f64);
    let mut nearest = f64::INFINITY;
    for p in basis {
        for q in basis {
            for shift in 0..3usize.pow(D as u32) {
                let steps = digits(shift, [3; D]);
                let d2: f64 = (0..D)
                    .map(|k| {
                        let j = steps[k] as f64 - 1.0;
                        ((q[k] - p[k] + j) * side[k]).powi(2)
                    })
                    .sum();
                if d2 > 0.0 {
                    nearest = nearest.min(d2.sqrt());
                }
            }
        }
    }
    nearest
}

/// Velocities for particles of the given masses: zero total momentum, kT = Σ m v² / (d (N − 1)) = 1.
pub fn velocities<const D: usize>(
    masses: &[f64],
    distribution: VelocityDistribution,
    rng: &mut Pcg64,
) -> Vec<Vector<D>> {
    let mut v: Vec<Vector<D>> = masses
        .iter()
        .map(|_| {
            std::array::from_fn(|_| match distribution {
                VelocityDistribution::Gaussian => StandardNormal.sample(rng),
                VelocityDistribution::Uniform => 2.0 * rng.random::<f64>() - 1.0,
            })
        })
        .collect();
    let total_mass: f64 = masses.iter().sum();
    let mean: Vector<D> = std::array::from_fn(|k| {
        v.iter().zip(masses).map(|(vi, m)| m * vi[k]).sum::<f64>() / total_mass
    });
    for vi in &mut v {
        *vi = sub(vi, &mean);
    }
    let two_ke: f64 = v.iter().zip(masses).map(|(vi, m)| m * norm2(vi)).sum();
    let kt = two_ke / (D as f64 * (masses.len() as f64 - 1.0));
    let scale = 1.0 / kt.sqrt();
    for vi in &mut v {
        for x in vi.iter_mut() {
            *x *= scale;
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use std::f64::consts::PI;

    fn no_overlap<const D: usize>(p: &[Vector<D>], box_len: f64) -> bool {
        (0..p.len()).all(|i| {
            (i + 1..p.len())
                .all(|j| norm2(&minimum_image(sub(&p[i], &p[j]), box_len)) >= 1.0 - 1e-12)
        })
    }

    #[test]
    fn random_placements_do_not_overlap() {
        let mut rng = Pcg64::seed_from_u64(3);
        let Placement::Random(p2) = place::<2>(300, 25.0, &mut rng) else {
            panic!("2D fell back")
        };
        assert!(no_overlap(&p2, 25.0));
        let Placement::Random(p1) = place::<1>(300, 400.0, &mut rng) else {
            panic!()
        };
        assert!(no_overlap(&p1, 400.0));
        assert!(p1.iter().all(|x| x[0] >= 0.0 && x[0] < 400.0));
    }

    /// Random sequential insertion against every sphere kept: the definition the grid must match.
    fn brute_force_insertion<const D: usize>(
        n: usize,
        box_len: f64,
        rng: &mut Pcg64,
    ) -> Vec<Vector<D>> {
        let mut kept: Vec<Vector<D>> = Vec::new();
        while kept.len() < n {
            let x: Vector<D> = std::array::from_fn(|_| rng.random::<f64>() * box_len);
            if kept
                .iter()
                .all(|p| norm2(&minimum_image(sub(p, &x), box_len)) >= 1.0)
            {
                kept.push(x);
            }
        }
        kept
    }

    fn same_as_brute_force<const D: usize>(n: usize, box_len: f64, seed: u64) {
        let mut a = Pcg64::seed_from_u64(seed);
        let mut b = Pcg64::seed_from_u64(seed);
        let grid = random_insertion::<D>(n, box_len, &mut a).expect("insertion fell back");
        assert_eq!(grid, brute_force_insertion::<D>(n, box_len, &mut b));
        // The generator is left where it was: the velocities drawn next are the same too.
        assert_eq!(a.random::<u64>(), b.random::<u64>());
    }

    #[test]
    fn insertion_grid_keeps_exactly_the_spheres_a_full_search_keeps() {
        // Dense enough for many rejections and several rebuilds, boxes of one cell and of
        // three cells per side (every row wrapping), and a larger one.
        same_as_brute_force::<3>(1500, (1500.0 * PI / 6.0 / 0.3_f64).cbrt(), 11);
        same_as_brute_force::<3>(3, 2.5, 12);
        same_as_brute_force::<3>(8, 3.2, 13);
        same_as_brute_force::<2>(1200, (1200.0 * PI / 4.0 / 0.5_f64).sqrt(), 14);
        same_as_brute_force::<2>(6, 3.0, 15);
        same_as_brute_force::<2>(4, 2.9, 16);
    }

    #[test]
    fn dense_3d_falls_back_to_a_lattice_without_overlap() {
        let mut rng = Pcg64::seed_from_u64(3);
        // φ = 0.45 in 3D is beyond random insertion.
        let n = 500;
        let box_len = (n as f64 * std::f64::consts::PI / 6.0 / 0.45).cbrt();
        match place::<3>(n, box_len, &mut rng) {
            Placement::Lattice(p) => assert!(no_overlap(&p, box_len) && p.len() == n),
            Placement::Random(_) => panic!("random insertion should not reach φ = 0.45 in 3D"),
            Placement::Crowded => panic!("500 spheres fit a lattice at φ = 0.45"),
        }
    }

    #[test]
    fn lattices_have_room_up_to_the_highest_packing_fraction_for_every_n() {
        // Every n from those that some lattice fits at the highest φ on, and n just above
        // squares and cubes, where the simple lattice needs a whole row more.
        let cases = |dim: usize, smallest: usize, sides: std::ops::RangeInclusive<usize>| {
            let above = sides.map(move |k| k.pow(dim as u32) + 1);
            (smallest..150)
                .chain(above.filter(move |&n| n >= 150))
                .collect::<Vec<usize>>()
        };
        let box_of =
            |n: usize, dim: usize, phi: f64, x: f64| (n as f64 * x / phi).powf(1.0 / dim as f64);
        let mut rng = Pcg64::seed_from_u64(7);
        for n in cases(2, 21, 2..=40) {
            let box_len = box_of(n, 2, 0.70, PI / 4.0);
            let p = lattice::<2>(n, box_len, &mut rng).expect("a lattice with room");
            assert!(p.len() == n && no_overlap(&p, box_len), "2D, n = {n}");
        }
        for n in cases(3, 59, 2..=12) {
            let box_len = box_of(n, 3, 0.48, PI / 6.0);
            let p = lattice::<3>(n, box_len, &mut rng).expect("a lattice with room");
            assert!(p.len() == n && no_overlap(&p, box_len), "3D, n = {n}");
        }
    }

    #[test]
    fn no_lattice_starts_spheres_in_contact() {
        // 19 discs in a box of 5: the simple lattice of 5 × 5 sites would space them exactly
        // one diameter apart, and the melt would stall at t = 0 (found by fuzzing presets).
        let mut rng = Pcg64::seed_from_u64(8);
        let p = lattice::<2>(19, 5.0, &mut rng).expect("a lattice with room");
        let closest = (0..p.len())
            .flat_map(|i| (i + 1..p.len()).map(move |j| (i, j)))
            .map(|(i, j)| norm2(&minimum_image(sub(&p[i], &p[j]), 5.0)).sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!(closest >= ROOM - 1e-12, "closest pair {closest}");
        for (dim, n, box_len) in [(2, 19, 5.0), (3, 40, 4.0)] {
            let config = crate::sim::SimConfig {
                model: crate::sim::Model::Ggm,
                dim,
                n,
                box_len,
                phi: n as f64 * crate::sim::unit_diameter_volume(dim) / box_len.powi(dim as i32),
                e: 0.8,
                guard: crate::sim::CollapseGuard::default(),
                seed: 1,
                velocities: VelocityDistribution::Gaussian,
            };
            let made = crate::sim::AnySimulation::new(&config);
            assert!(
                made.is_ok(),
                "{dim}D, n = {n}, box {box_len}: {:?}",
                made.err()
            );
        }
    }

    #[test]
    fn velocities_have_zero_momentum_and_unit_temperature() {
        let mut rng = Pcg64::seed_from_u64(5);
        let masses = vec![0.5; 1000];
        for dist in [
            VelocityDistribution::Gaussian,
            VelocityDistribution::Uniform,
        ] {
            let v = velocities::<3>(&masses, dist, &mut rng);
            for k in 0..3 {
                let p: f64 = v.iter().map(|x| 0.5 * x[k]).sum();
                assert!(p.abs() < 1e-10);
            }
            let kt = v.iter().map(|x| 0.5 * norm2(x)).sum::<f64>() / (3.0 * 999.0);
            assert!((kt - 1.0).abs() < 1e-12);
        }
    }
}
