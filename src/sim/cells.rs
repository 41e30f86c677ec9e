//! Cell lists on the periodic box. A cell side is at least the largest contact distance, so every
//! pair that can touch before one of them leaves its cell lies in neighbouring cells. A box too
//! small for four cells per side is treated as one cell (all pairs neighbours): with three, two
//! neighbours can be more than half a box apart along an axis, so that the nearest image of the
//! pair changes while both stay in their cells and the prediction made with the old one is wrong
//! (the engine times a one-cell box over every image instead).

use std::hint::select_unpredictable;

use super::vector::Vector;

pub const NONE: u32 = u32::MAX;

/// Bits of a cell's head word that name its first member; the bits above count its members, so
/// that a walk knows where a list ends without reading the last member's link (a cache miss
/// per member: most cells hold one particle or none). It caps the particle count.
const INDEX_BITS: u32 = 28;
const INDEX_MASK: u32 = (1 << INDEX_BITS) - 1;
pub const MAX_PARTICLES: usize = 1 << INDEX_BITS;
/// A count this high means "at least this many" (only growing aggregates crowd small spheres
/// into a cell sized for the largest); such a cell is recounted when it loses a member.
const COUNT_SATURATED: u32 = u32::MAX >> INDEX_BITS;
/// The head word of an empty cell.
const EMPTY: u32 = 0;

/// A walk's place in a cell list, in the format of a head word: the member it is at, and how
/// many members are left from there on, that one included (if `COUNT_SATURATED`, at least
/// that many: the walk then runs to the [`NONE`] link). A cell's head word is the cursor at its
/// first member, so that a walk starts without decoding it; `EMPTY` is no place at all.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct Cursor(u32);

impl Cursor {
    pub const ENDED: Self = Self(EMPTY);

    #[inline(always)]
    pub fn member(self) -> u32 {
        self.0 & INDEX_MASK
    }

    /// Whether a member may follow this one.
    #[inline(always)]
    pub fn has_next(self) -> bool {
        self.0 >> INDEX_BITS > 1
    }

    /// The cursor at `link`, the member's link, read where [`Self::has_next`]; ended otherwise,
    /// or where the link ends the list. Without a branch: where a list ends is a coin toss.
    #[inline(always)]
    pub fn advance(self, link: u32) -> Self {
        let left = self.0 >> INDEX_BITS;
        let after = left - (left != COUNT_SATURATED) as u32;
        let on = self.has_next() & (link != NONE);
        select_unpredictable(on, Self(link | after << INDEX_BITS), Self::ENDED)
    }

    #[inline(always)]
    pub fn is_live(self) -> bool {
        self != Self::ENDED
    }
}

/// Positions in a set of `len` cells (of `Grid::neighbourhood` or `Grid::new_layer`: 3, 9 or
/// 27 in the order of `Grid::neighbourhood`, or one) of its corner cells.
#[inline(always)]
fn corners(len: usize) -> &'static [usize] {
    match len {
        27 => &[0, 2, 6, 8, 18, 20, 24, 26],
        9 => &[0, 2, 6, 8],
        3 => &[0, 2],
        _ => &[0],
    }
}

#[inline(always)]
fn head_word(first: u32, count: u32) -> u32 {
    if count == 0 {
        EMPTY
    } else {
        first | count.min(COUNT_SATURATED) << INDEX_BITS
    }
}

/// Cells of a block of the head array's layout along each axis, in 3D (see `Grid::axis_part`);
/// 4 along every axis in 1D and 2D. A block's 16 heads are one cache line.
const BLOCK_3D: [usize; 3] = [4, 2, 2];

/// A particle's place in the cell lists: its cell's coordinates and the next member of that
/// cell ([`NONE`] after the last), side by side in one record: each event of the particle
/// reads both (its cell set, and its link, which a walk reads where a member has none to
/// follow), and a crossing writes both.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Place<const D: usize> {
    #[serde(with = "super::serde_arrays::array")]
    pub coord: [u32; D],
    pub next: u32,
}

/// Up to 3^3 neighbouring cell indices.
pub type CellSet = ([u32; 27], usize);

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Grid<const D: usize> {
    pub cells_per_side: usize,
    pub side: f64,
    box_len: f64,
    /// Per cell: its first member and its member count (see [`INDEX_BITS`]).
    head: Vec<u32>,
    /// Per particle: its cell and its link. Singly linked: most cells hold one particle or
    /// none, so a removal rarely walks, and a back link would be more to read and write at
    /// every crossing.
    pub places: Vec<Place<D>>,
    /// Per axis and coordinate (`axis * cells_per_side + c`): that axis's part of the index
    /// (see [`Self::axis_part`]) of the coordinates one before, at and one after `c`, wrapping
    /// round the box; empty in 1D (see [`Self::around`]). Every crossing and prediction builds
    /// a cell set: looked up, a coordinate's parts cost one load from the first-level cache,
    /// where computing them cost a division, a remainder and two wrap tests.
    around: Vec<[u32; 3]>,
}

impl<const D: usize> Grid<D> {
    /// An empty grid for `capacity` particles with cells of side at least `min_side`.
    pub fn new(box_len: f64, min_side: f64, capacity: usize) -> Self {
        let fit = (box_len / min_side).floor();
        let cells_per_side = if fit >= 4.0 { fit as usize } else { 1 };
        let mut grid = Self {
            around: Vec::new(),
            cells_per_side,
            side: box_len / cells_per_side as f64,
            box_len,
            head: vec![
                EMPTY;
                Self::head_len(cells_per_side)
                    .expect("the cell count overflows the address range")
            ],
            places: vec![
                Place {
                    coord: [0; D],
                    next: NONE
                };
                capacity
            ],
        };
        grid.around = grid.parts_around();
        grid
    }

    /// A box too small for a real grid: every pair is a neighbour pair (see the module's note).
    #[inline(always)]
    pub fn is_single_cell(&self) -> bool {
        self.cells_per_side == 1
    }

    /// Cells are stored in blocks ([`Self::block_side`] cells along each axis: 4 × 2 × 2 in
    /// 3D, 4 × 4 in 2D), the blocks and the cells within each in row order. A block's heads
    /// are one cache line, so a neighbourhood's 27 heads lie in 4 or 8 lines in 3D, 6 on
    /// average (4 × 4 × 4 blocks, a line per z-layer: 6.75; plain row order: about 10), and
    /// re-sorting the particles by cell keeps neighbours closer in memory. Each axis adds its
    /// own part to the index: with its block side and its strides between blocks and between
    /// cells of a block, from [`Self::strides`].
    #[inline(always)]
    fn axis_part(c: u32, (side, block_stride, cell_stride): (u32, u32, u32)) -> u32 {
        (c / side) * block_stride + (c % side) * cell_stride
    }

    #[inline(always)]
    fn block_side(axis: usize) -> usize {
        if D == 3 { BLOCK_3D[axis] } else { 4 }
    }

    fn strides(cells_per_side: usize) -> [(u32, u32, u32); D] {
        let mut block_stride: u32 = (0..D).map(|k| Self::block_side(k) as u32).product();
        let mut cell_stride = 1;
        std::array::from_fn(|k| {
            let side = Self::block_side(k);
            let axis = (side as u32, block_stride, cell_stride);
            block_stride *= cells_per_side.div_ceil(side) as u32;
            cell_stride *= side as u32;
            axis
        })
    }

    /// The table [`Self::around`] for this grid's side; none in 1D (see [`Self::around`]).
    fn parts_around(&self) -> Vec<[u32; 3]> {
        if D == 1 {
            return Vec::new();
        }
        let strides = Self::strides(self.cells_per_side);
        (0..D)
            .flat_map(|k| {
                (0..self.cells_per_side as u32).map(move |c| {
                    [self.step(c, false), c, self.step(c, true)]
                        .map(|c| Self::axis_part(c, strides[k]))
                })
            })
            .collect()
    }

    /// The parts of the index along `axis` of the coordinates one before, at and one after `c`.
    /// In 1D a cell's index is its coordinate, and the table would be as long as the head array
    /// (cells there hold one particle's share of the line), out of the first-level cache.
    #[inline(always)]
    fn around(&self, axis: usize, c: u32) -> [u32; 3] {
        if D == 1 {
            return [self.step(c, false), c, self.step(c, true)];
        }
        self.around[axis * self.cells_per_side + c as usize]
    }

    /// Heads for `cells_per_side` cells per side, the last blocks padded with cells that no
    /// coordinate reaches; `None` if that many do not fit in memory's address range.
    fn head_len(cells_per_side: usize) -> Option<usize> {
        (0..D).try_fold(1usize, |len, k| {
            let side = Self::block_side(k);
            len.checked_mul(cells_per_side.div_ceil(side) * side)
        })
    }

    /// The cell coordinates of particle `i`.
    #[inline(always)]
    pub fn coord(&self, i: usize) -> &[u32; D] {
        &self.places[i].coord
    }

    /// The member after `k` in its cell, [`NONE`] if it is the last.
    #[inline(always)]
    pub fn next(&self, k: usize) -> u32 {
        self.places[k].next
    }

    #[inline(always)]
    pub fn index(&self, coord: &[u32; D]) -> usize {
        (0..D).map(|k| self.around(k, coord[k])[1] as usize).sum()
    }

    pub fn coord_of(&self, x: &Vector<D>) -> [u32; D] {
        let n = self.cells_per_side;
        std::array::from_fn(|k| ((x[k] / self.side).floor().max(0.0) as usize).min(n - 1) as u32)
    }

    /// Lower and upper wall of cell coordinate `c` along an axis. The top wall of the last cell is
    /// the box edge itself, with no round-off from `n · side`.
    #[inline(always)]
    pub fn walls(&self, c: u32) -> (f64, f64) {
        (self.wall(c, false), self.wall(c, true))
    }

    /// The upper wall of cell coordinate `c` along an axis if `forward`, else the lower, as
    /// [`Self::walls`]: the one a particle moving that way crosses.
    #[inline(always)]
    pub fn wall(&self, c: u32, forward: bool) -> f64 {
        let w = c + forward as u32;
        if w as usize == self.cells_per_side {
            self.box_len
        } else {
            w as f64 * self.side
        }
    }

    /// Whether the neighbourhood of cell `coord` may hold a particle whose nearest image
    /// from one in `coord` is not its position in the box: where it reaches across the box's
    /// edge, or where the box is under five cells wide. Elsewhere two such particles lie less
    /// than two cell sides apart along every axis, under half the box (at least five sides),
    /// so the nearest image is the separation itself.
    #[inline(always)]
    pub fn wraps_around(&self, coord: &[u32; D]) -> bool {
        // c − 1 wraps below zero for the first cell, and lies at or above n − 2 for the last.
        let inner = if self.cells_per_side < 5 {
            0
        } else {
            self.cells_per_side as u32 - 2
        };
        coord
            .iter()
            .fold(false, |edge, &c| edge | (c.wrapping_sub(1) >= inner))
    }

    /// A walk's start in `cell`'s list (ended if it is empty).
    #[inline(always)]
    pub fn cursor(&self, cell: usize) -> Cursor {
        Cursor(self.head[cell])
    }

    /// The first member of `cell` and how many it holds (if `COUNT_SATURATED`, at least that
    /// many); the first is meaningless for an empty cell.
    #[inline(always)]
    pub fn list_start(&self, cell: usize) -> (u32, u32) {
        let word = self.head[cell];
        (word & INDEX_MASK, word >> INDEX_BITS)
    }

    /// The members of `cell`, first to last.
    pub fn members(&self, cell: usize) -> impl Iterator<Item = usize> + '_ {
        let (first, count) = self.list_start(cell);
        std::iter::successors((count != 0).then_some(first as usize), |&k| {
            let next = self.next(k);
            (next != NONE).then_some(next as usize)
        })
    }

    pub fn cells(&self) -> usize {
        self.head.len()
    }

    pub fn insert(&mut self, i: usize, coord: [u32; D]) {
        let cell = self.index(&coord);
        let (first, count) = self.list_start(cell);
        self.places[i] = Place {
            coord,
            next: if count == 0 { NONE } else { first },
        };
        self.head[cell] = head_word(i as u32, count + 1);
    }

    pub fn remove(&mut self, i: usize) {
        let cell = self.index(self.coord(i));
        let (mut first, count) = self.list_start(cell);
        // A lone member (most often) leaves an empty cell without a link read.
        if count == 1 {
            self.head[cell] = EMPTY;
            return;
        }
        let after = self.next(i);
        if first == i as u32 {
            first = after;
        } else {
            let before = self
                .members(cell)
                .find(|&k| self.next(k) == i as u32)
                .expect("a particle is a member of its cell");
            self.places[before].next = after;
        }
        self.head[cell] = head_word(first, count - 1);
        if count == COUNT_SATURATED {
            let left = self.members(cell).take(COUNT_SATURATED as usize).count();
            self.head[cell] = head_word(first, left as u32);
        }
    }

    /// Shifts a coordinate by ±1 along `axis`, wrapping around the box.
    #[inline(always)]
    pub fn step(&self, c: u32, forward: bool) -> u32 {
        let n = self.cells_per_side as u32;
        if forward {
            if c + 1 == n { 0 } else { c + 1 }
        } else if c == 0 {
            n - 1
        } else {
            c - 1
        }
    }

    /// The 3^D cells around `coord` (or the single cell of a one-cell grid), the first axis
    /// varying fastest, so that the cells come in memory order as far as the blocks of the
    /// layout allow. Inlined: it is built at every prediction, and a call returned the whole
    /// set through memory, where the prefetch of the next event's heads reads only its corners.
    #[inline(always)]
    pub fn neighbourhood(&self, coord: &[u32; D]) -> CellSet {
        let mut set = ([0; 27], 0);
        if self.is_single_cell() {
            set.0[0] = 0;
            set.1 = 1;
            return set;
        }
        // A product of per-axis choices, each axis's parts looked up once; unused axes (d < 3)
        // take the single choice 0. Fixed-length loops, so that it unrolls: it is built at every
        // prediction.
        let mut parts = [[0u32; 3]; 3];
        let mut choices = [1usize; 3];
        for (k, &c) in coord.iter().enumerate() {
            parts[k] = self.around(k, c);
            choices[k] = 3;
        }
        let mut len = 0;
        for &z in &parts[2][..choices[2]] {
            for &y in &parts[1][..choices[1]] {
                for &x in &parts[0][..choices[0]] {
                    set.0[len] = x + y + z;
                    len += 1;
                }
            }
        }
        set.1 = len;
        set
    }

    /// Asks for the head of the cell at `coord`.
    #[inline(always)]
    pub fn prefetch_head(&self, coord: &[u32; D]) {
        super::prefetch(&self.head, self.index(coord));
    }

    /// Asks for the heads of a neighbourhood or a new layer (of [`Self::neighbourhood`] or
    /// [`Self::new_layer`]): those of its corner cells, whose cache lines hold all its heads,
    /// since a block spans at least two of its three cells along each axis. Not quite
    /// everywhere: where the side leaves a last block (in 1D a last line) of a single cell
    /// along an axis, the neighbourhoods that wrap through it span three blocks there, and the
    /// middle one's line is left to the scan. A hint, so only speed is at stake: in 3D at
    /// φ = 0.3, N = 10⁵ (55 cells per side, odd, so a last block of one cell along y and z)
    /// it is the neighbourhoods centred on the last row or layer, 2 in 55.
    #[inline(always)]
    pub fn prefetch_heads(&self, (cells, len): &CellSet) {
        for &k in corners(*len) {
            super::prefetch(&self.head, cells[k] as usize);
        }
    }

    /// The 3^(D−1) cells that become neighbours when a particle enters the cell `coord` by moving
    /// along `axis` (forward if `forward`): the far layer of its new neighbourhood, in the order
    /// of [`Self::neighbourhood`]. Inlined, and with loops of a length fixed by `D` alone, where
    /// a product over a run-time choice of axes costs some 500 instructions and a copy of the
    /// whole set on return, at every crossing.
    #[inline(always)]
    pub fn new_layer(&self, coord: &[u32; D], axis: usize, forward: bool) -> CellSet {
        let mut set = ([0; 27], 0);
        if self.is_single_cell() {
            return set;
        }
        let far = self.around(axis, self.step(coord[axis], forward))[1];
        // The axes other than `axis`, lower first: it varies fastest.
        let first = (axis == 0) as usize;
        let second = if axis == 2 { 1 } else { 2 };
        match D {
            1 => {
                set.0[0] = far;
                set.1 = 1;
            }
            2 => {
                let xs = self.around(first, coord[first]);
                for (cell, x) in set.0.iter_mut().zip(xs) {
                    *cell = far + x;
                }
                set.1 = 3;
            }
            _ => {
                let xs = self.around(first, coord[first]);
                let ys = self.around(second, coord[second]);
                for (row, y) in set.0.chunks_exact_mut(3).zip(ys) {
                    for (cell, x) in row.iter_mut().zip(xs) {
                        *cell = far + x + y;
                    }
                }
                set.1 = 9;
            }
        }
        set
    }

    /// Links the first `n` particles afresh from their coordinates (dropping any others), each
    /// cell's list in ascending order.
    pub fn relink(&mut self, n: usize) {
        self.places.truncate(n);
        self.head.fill(EMPTY);
        for i in (0..n).rev() {
            self.insert(i, *self.coord(i));
        }
    }

    /// Whether the lists are well formed for `n` particles: every link in range, every live
    /// particle in the cell its coordinate names, every count right. Guards against damaged
    /// checkpoints.
    pub fn is_consistent(&self, n: usize, alive: &[bool]) -> bool {
        if Self::head_len(self.cells_per_side) != Some(self.head.len())
            || self.around != self.parts_around()
            || self.places.len() != n
            || !(self.side > 0.0 && self.box_len > 0.0)
        {
            return false;
        }
        let in_range = |k: u32| k == NONE || (k as usize) < n;
        if self.places.iter().any(|place| {
            !in_range(place.next)
                || place
                    .coord
                    .iter()
                    .any(|&c| c as usize >= self.cells_per_side)
        }) {
            return false;
        }
        let mut seen = vec![false; n];
        for cell in 0..self.head.len() {
            let (first, count) = self.list_start(cell);
            if (count == 0 && self.head[cell] != EMPTY) || (count != 0 && first as usize >= n) {
                return false;
            }
            let mut members = 0;
            for i in self.members(cell) {
                if seen[i] || self.index(self.coord(i)) != cell {
                    return false;
                }
                seen[i] = true;
                members += 1;
            }
            if members.min(COUNT_SATURATED) != count {
                return false;
            }
        }
        seen == alive
    }

    pub fn bytes(&self) -> usize {
        self.head.capacity() * 4
            + self.places.capacity() * std::mem::size_of::<Place<D>>()
            + self.around.capacity() * std::mem::size_of::<[u32; 3]>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbourhood_is_27_distinct_cells_and_wraps() {
        let grid = Grid::<3>::new(10.0, 1.0, 0);
        let (cells, len) = grid.neighbourhood(&[0, 9, 4]);
        assert_eq!(len, 27);
        let mut v = cells[..len].to_vec();
        v.sort();
        v.dedup();
        assert_eq!(v.len(), 27);
        assert!(v.contains(&(grid.index(&[9, 0, 3]) as u32)));
    }

    /// The looked-up parts of the index (and 1D's shortcut past the table) are the layout's.
    fn check_parts_around<const D: usize>(cells_per_side: u32) {
        let grid = Grid::<D>::new(cells_per_side as f64, 1.0, 0);
        for (axis, strides) in Grid::<D>::strides(cells_per_side as usize)
            .into_iter()
            .enumerate()
        {
            for c in 0..cells_per_side {
                let [before, at, after] = grid.around(axis, c);
                let part = |c| Grid::<D>::axis_part(c, strides);
                let n = cells_per_side;
                assert_eq!(before, part((c + n - 1) % n), "axis {axis}, {c}");
                assert_eq!(at, part(c), "axis {axis}, {c}");
                assert_eq!(after, part((c + 1) % n), "axis {axis}, {c}");
            }
        }
    }

    #[test]
    fn looked_up_index_parts_follow_the_layout() {
        for side in [4, 5, 9, 50] {
            check_parts_around::<1>(side);
            check_parts_around::<2>(side);
            check_parts_around::<3>(side);
        }
    }

    /// The corners that `prefetch_heads` asks for share a cache line (16 heads) with every cell
    /// of any neighbourhood and new layer, in every dimension, also where the side is no
    /// multiple of a block (but leaves no last block of a single cell: see `prefetch_heads`).
    fn check_corners_cover_lines<const D: usize>(cells_per_side: u32) {
        let grid = Grid::<D>::new(cells_per_side as f64, 1.0, 0);
        let line = |cell: u32| cell as usize / 16;
        let covered = |(cells, len): CellSet| {
            let lines: Vec<usize> = corners(len).iter().map(|&k| line(cells[k])).collect();
            cells[..len].iter().all(|&c| lines.contains(&line(c)))
        };
        for flat in 0..cells_per_side.pow(D as u32) {
            let coord: [u32; D] =
                std::array::from_fn(|k| flat / cells_per_side.pow(k as u32) % cells_per_side);
            assert!(
                covered(grid.neighbourhood(&coord)),
                "neighbourhood of {coord:?}"
            );
            for axis in 0..D {
                for forward in [false, true] {
                    let layer = grid.new_layer(&coord, axis, forward);
                    assert!(covered(layer), "layer of {coord:?} along {axis}, {forward}");
                }
            }
        }
    }

    #[test]
    fn corner_heads_cover_every_line_of_a_neighbourhood() {
        for side in [50, 60, 70] {
            check_corners_cover_lines::<1>(side);
        }
        for side in [10, 11, 12, 15] {
            check_corners_cover_lines::<2>(side);
        }
        for side in [10, 12, 14] {
            check_corners_cover_lines::<3>(side);
        }
    }

    /// The blocked layout numbers every cell of a side that is no multiple of the block once,
    /// within the padded head array.
    #[test]
    fn blocked_indices_are_distinct_and_in_range() {
        let grid = Grid::<3>::new(10.0, 1.0, 0);
        let mut seen = vec![false; grid.head.len()];
        for x in 0..10 {
            for y in 0..10 {
                for z in 0..10 {
                    let index = grid.index(&[x, y, z]);
                    assert!(!seen[index], "cell {x} {y} {z} shares index {index}");
                    seen[index] = true;
                }
            }
        }
        assert_eq!(seen.iter().filter(|&&s| s).count(), 1000);
    }

    /// What the layout is for: a 3D neighbourhood's 27 heads lie in 4 or 8 cache lines of 16
    /// heads, 6 on average over all centres.
    #[test]
    fn a_neighbourhood_spans_six_lines_of_heads_on_average() {
        const SIDE: u32 = 16;
        const HEADS_PER_LINE: u32 = 16;
        let grid = Grid::<3>::new(SIDE as f64, 1.0, 0);
        let mut total = 0;
        for x in 0..SIDE {
            for y in 0..SIDE {
                for z in 0..SIDE {
                    let (cells, len) = grid.neighbourhood(&[x, y, z]);
                    let mut lines: Vec<u32> =
                        cells[..len].iter().map(|c| c / HEADS_PER_LINE).collect();
                    lines.sort();
                    lines.dedup();
                    assert!([4, 8].contains(&lines.len()), "{x} {y} {z}: {lines:?}");
                    total += lines.len();
                }
            }
        }
        assert_eq!(total, 6 * (SIDE * SIDE * SIDE) as usize);
    }

    #[test]
    fn new_layer_is_the_far_face() {
        let grid = Grid::<2>::new(10.0, 1.0, 0);
        let (cells, len) = grid.new_layer(&[9, 5], 0, true);
        let mut v = cells[..len].to_vec();
        v.sort();
        let mut expected: Vec<u32> = [4, 5, 6]
            .iter()
            .map(|&y| grid.index(&[0, y]) as u32)
            .collect();
        expected.sort();
        assert_eq!(v, expected);
    }

    #[test]
    fn small_boxes_become_one_cell() {
        let grid = Grid::<2>::new(2.5, 1.0, 0);
        assert_eq!(grid.cells_per_side, 1);
        assert_eq!(grid.neighbourhood(&[0, 0]).1, 1);
    }

    #[test]
    fn insert_and_remove_keep_lists_consistent() {
        let mut grid = Grid::<1>::new(10.0, 1.0, 3);
        for i in 0..3 {
            grid.insert(i, [4]);
        }
        grid.remove(1);
        let cell = grid.index(&[4]);
        assert_eq!(grid.members(cell).collect::<Vec<_>>(), vec![2, 0]);
        assert_eq!(grid.list_start(cell), (2, 2));
        assert!(grid.is_consistent(3, &[true, false, true]));
        grid.remove(0);
        assert_eq!(grid.members(cell).collect::<Vec<_>>(), vec![2]);
        assert!(grid.is_consistent(3, &[false, false, true]));
        grid.insert(1, [4]);
        grid.remove(1);
        assert!(grid.is_consistent(3, &[false, false, true]));
        grid.remove(2);
        assert_eq!(grid.list_start(cell).1, 0);
        assert!(grid.is_consistent(3, &[false; 3]));
    }

    /// A walk by cursors visits a cell's members in list order, reading a link only where a
    /// member may follow, and runs a saturated cell to its end.
    #[test]
    fn a_cursor_walks_every_member_without_reading_the_last_link() {
        let crowd = COUNT_SATURATED as usize + 3;
        // Cells of none, one, two, and more members than the count holds.
        for (members, coord) in [(0, [0, 0]), (1, [1, 0]), (2, [2, 0]), (crowd, [3, 0])] {
            let mut grid = Grid::<2>::new(40.0, 10.0, crowd);
            for i in 0..members {
                grid.insert(i, coord);
            }
            let mut cursor = grid.cursor(grid.index(&coord));
            let mut walked = Vec::new();
            let mut links_read = 0;
            while cursor.is_live() {
                let k = cursor.member();
                walked.push(k as usize);
                // What the scan does: a link is read only where one may follow.
                let link = if cursor.has_next() {
                    links_read += 1;
                    grid.next(k as usize)
                } else {
                    NONE
                };
                cursor = cursor.advance(link);
            }
            let expected: Vec<usize> = grid.members(grid.index(&coord)).collect();
            assert_eq!(walked, expected, "{members} members");
            assert_eq!(walked.len(), members);
            // The saturated cell's walk runs to its last member's NONE link.
            let last_read = members > COUNT_SATURATED as usize;
            assert_eq!(links_read, members.saturating_sub(1) + last_read as usize);
        }
    }

    /// A cell crowded past what its count can say (small spheres in a cell sized for a large
    /// one) is recounted as it empties, so that the count is exact again below the cap.
    #[test]
    fn a_crowded_cell_is_counted_again_as_it_empties() {
        let crowd = COUNT_SATURATED as usize + 3;
        let mut grid = Grid::<2>::new(40.0, 10.0, crowd);
        let all = vec![true; crowd];
        for i in 0..crowd {
            grid.insert(i, [1, 2]);
        }
        let cell = grid.index(&[1, 2]);
        assert_eq!(grid.list_start(cell).1, COUNT_SATURATED);
        assert!(grid.is_consistent(crowd, &all));
        let mut alive = all;
        for i in 0..crowd {
            grid.remove(i);
            alive[i] = false;
            let left = crowd - 1 - i;
            assert_eq!(grid.members(cell).count(), left);
            assert_eq!(
                grid.list_start(cell).1,
                left.min(COUNT_SATURATED as usize) as u32
            );
            assert!(grid.is_consistent(crowd, &alive));
        }
        assert_eq!(grid.head[cell], EMPTY);
    }
}
