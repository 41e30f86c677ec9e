//! The cluster grid's geometry and the pieces its two searches share: the statistics of a
//! search, the filter's rule for one cell, the dense test's threshold and the union–find.

pub use crate::sim::unit_diameter_volume;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClusterStats {
    pub count: usize,
    pub mean_mass: f64,
    pub mass_in_clusters: f64,
    pub largest_mass: f64,
}

impl ClusterStats {
    /// The statistics of the clusters whose masses are the non-zero entries of `masses`, in
    /// the order of their first cells (each root's entry; the others are zero).
    pub(super) fn of(masses: Vec<f64>) -> Self {
        let masses: Vec<f64> = masses.into_iter().filter(|&m| m > 0.0).collect();
        let mass_in_clusters: f64 = masses.iter().sum();
        let count = masses.len();
        Self {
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

/// The cluster grid of one cell size over one box, seen as planes along the last axis.
#[derive(Clone, Copy, Debug)]
pub(super) struct Grid {
    pub(super) dim: usize,
    /// Cells per side.
    pub(super) n: usize,
    pub(super) side: f64,
    pub(super) inverse_side: f64,
    /// How close to a whole number a coordinate's product with the inverse may come before it
    /// is divided instead: 8ε(n + 1), over the product's error anywhere in the box.
    margin: f64,
    /// Axes within a plane: all but the last for d ≥ 2, the whole line in 1D.
    pub(super) plane_axes: usize,
    /// Cells in a plane.
    pub(super) plane_len: usize,
    /// Planes: `n` for d ≥ 2, one in 1D.
    pub(super) planes: usize,
}

impl Grid {
    /// `target_cell` is the smallest allowed cell side; the actual side divides the box evenly.
    pub(super) fn new(dim: usize, box_len: f64, target_cell: f64) -> Self {
        let n = ((box_len / target_cell).floor() as usize).max(1);
        let plane_axes = (dim - 1).max(1);
        let plane_len = n.saturating_pow(plane_axes as u32);
        let side = box_len / n as f64;
        Self {
            dim,
            n,
            side,
            inverse_side: 1.0 / side,
            margin: 8.0 * f64::EPSILON * (n as f64 + 1.0),
            plane_axes,
            plane_len,
            planes: if dim == 1 { 1 } else { n },
        }
    }

    /// Whether the grid is swept plane by plane: unless its planes or its cells are so many
    /// more than the particles that the dilute search's lists cost less.
    pub(super) fn streams(&self, particles: usize) -> bool {
        let cells = self.plane_len as f64 * self.planes as f64;
        self.plane_len <= 8 * particles + 65_536 && cells <= 1024.0 * particles as f64 + 1e6
    }

    /// Rows of `n` cells along the first axis in a plane.
    pub(super) fn rows(&self) -> usize {
        self.plane_len / self.n
    }

    /// The cell coordinate of `x` along one axis, periodically: `floor(x / side)` as the
    /// division rounds it.
    #[inline]
    pub(super) fn coordinate(&self, x: f32) -> usize {
        // The product with the inverse is within 2^-51 q of the quotient, so inside the box
        // its truncation is the quotient's floor unless it lies within `margin` of a whole
        // number; only then, or outside the box, is it divided.
        let q = x as f64 * self.inverse_side;
        if q >= 0.0 && q < self.n as f64 {
            let c = q as i64;
            let fraction = q - c as f64;
            if fraction > self.margin && fraction < 1.0 - self.margin {
                return c as usize;
            }
        }
        self.coordinate_by_division(x)
    }

    #[cold]
    fn coordinate_by_division(&self, x: f32) -> usize {
        let c = (x as f64 / self.side).floor();
        let n = self.n as f64;
        let c = if (0.0..n).contains(&c) {
            c
        } else {
            c.rem_euclid(n)
        };
        c as usize
    }

    /// The plane holding `p`, and its cell within the plane.
    pub(super) fn locate(&self, p: [f32; 3]) -> (usize, u32) {
        let in_plane = (0..self.plane_axes)
            .rev()
            .fold(0, |index, axis| index * self.n + self.coordinate(p[axis]));
        let plane = if self.dim == 1 {
            0
        } else {
            self.coordinate(p[self.dim - 1])
        };
        (plane, in_plane as u32)
    }
}

/// One cell of the box filter along an axis: its value from the cells before, at and after it on a
/// line of `n` cells. With fewer than three cells per side the block wraps onto itself, and each
/// cell counts once, scaled to three cells' worth as a block of three would see the uniform row.
/// The one rule of the sweep and of the dilute search.
pub(super) fn combine_three(n: usize, prev: f32, here: f32, next: f32) -> f32 {
    match n {
        1 => 3.0 * here,
        2 => 1.5 * (here + next),
        _ => prev + here + next,
    }
}

/// The largest f32 at most `x`: an f32 `v` exceeds it exactly when `v as f64 > x`.
pub(super) fn largest_f32_at_most(x: f64) -> f32 {
    let t = x as f32;
    if t as f64 > x { t.next_down() } else { t }
}

pub(super) fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let grandparent = parent[parent[x as usize] as usize];
        parent[x as usize] = grandparent;
        x = grandparent;
    }
    x
}

pub(super) fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        parent[ra.max(rb) as usize] = ra.min(rb);
    }
}
