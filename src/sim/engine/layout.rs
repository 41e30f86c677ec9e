//! Where particles lie in memory and in the cells: the re-sort by cell, and the grid sized
//! for the density and the largest sphere.

use crate::sim::cells::{Grid, NONE};
use crate::sim::collide::CollisionRule;
use crate::sim::vector::add_scaled;

use super::storage::{keep_alive, permute, shorten};
use super::{STALE, Simulation};

/// Target mean occupancy of a cell sized by density (see `regrid`). In aggregation the cells must
/// leave room for the spheres to grow (a sphere larger than its cell forces a regrid, an O(N)
/// rebuild with every prediction redone): at this size the regrids stay rare.
const DENSITY_CELL_OCCUPANCY: f64 = 1.0;

/// Mean occupancy below which an elastic gas in 2D or 3D gets cells wider than a diameter (see
/// `build_grid`): 3D φ < 0.157, 2D φ < 0.236. Wider cells mean fewer crossings: at 3D φ = 0.1
/// (cells of 1.17σ) 3.54 events per collision instead of 3.87 on cells of side σ, at 3D
/// φ = 0.05 (1.47σ) and 2D φ = 0.1 (1.54σ) about a quarter fewer events, and faster runs. Any
/// occupancy from about 0.16 to 0.55 does about as well; 0.3 lies in the middle.
const ELASTIC_CELL_OCCUPANCY: f64 = 0.3;

/// The lowest mean occupancy of a cell, whatever the rule: at most 16 cells per particle, so
/// that the grid's memory is a bounded multiple of N in a box however dilute. It binds only
/// below φ = 0.033 in 3D and 0.049 in 2D (the narrowest cells of an inelastic gas).
const MIN_CELL_OCCUPANCY: f64 = 1.0 / 16.0;

impl<const D: usize> Simulation<D> {
    /// Events per particle between two re-sortings of the particles by cell. A re-sort is an
    /// O(N) rebuild of every array and the queue; it pays sooner where events cost more, and a
    /// 3D event scans 27 cells where a 2D one scans 9. In 3D every 5 events per particle is
    /// faster than every 10 (most at N = 10⁶, a few percent at 10⁵), while 3 and 20 are no
    /// better than 10; in 2D every 5 is slower than every 10, so 1D and 2D keep 10.
    pub(super) const REORDER_EVENTS_PER_PARTICLE: u64 = if D == 3 { 5 } else { 10 };

    /// Renumbers the live particles in cell order, so that the neighbours a prediction reads lie
    /// close together in memory; particles drift out of that order as they move. Predictions
    /// stay valid: partners are renumbered with them.
    pub(super) fn reorder(&mut self) {
        // The rebuilt queue recomputes the crossing times: they must come out as filed.
        debug_assert!(
            self.queue_matches_predictions(),
            "a particle's event time differs from the one it was filed with"
        );
        // Each particle's new index: cell order for the live, then the merged ones, which the
        // arrays lose at the end.
        let mut new_index = vec![NONE; self.bodies.len()];
        let mut next_index = 0;
        for cell in 0..self.grid.cells() {
            for k in self.grid.members(cell) {
                new_index[k] = next_index;
                next_index += 1;
            }
        }
        let live = next_index as usize;
        for slot in new_index.iter_mut().filter(|slot| **slot == NONE) {
            *slot = next_index;
            next_index += 1;
        }
        for (i, p) in self.predictions.iter_mut().enumerate() {
            if self.alive[p.partner as usize] {
                p.partner = new_index[p.partner as usize];
            } else {
                // A partner merged away: the prediction is stale; make it fail the check.
                p.partner = new_index[i];
                p.partner_count = STALE;
            }
        }
        // In place, so that memory never holds a second copy of an array.
        permute(&mut new_index, |i, j| {
            self.bodies.swap(i, j);
            self.mass.swap(i, j);
            self.diameter.swap(i, j);
            self.predictions.swap(i, j);
            self.grid.places.swap(i, j);
        });
        self.keep_first(live);
        self.grid.relink(live);
        self.rebuild_queue();
        self.next_reorder = self.counters.events + Self::REORDER_EVENTS_PER_PARTICLE * live as u64;
    }

    /// Brings every particle to the current time, drops merged ones, and sizes a fresh grid for
    /// the largest sphere and the live density. Predictions must be redone afterwards. Returns
    /// the new index of particle `track`.
    pub(super) fn regrid(&mut self, track: usize) -> usize {
        let tracked = self.alive[..track].iter().filter(|&&alive| alive).count();
        // In place, so that memory never holds a second copy of an array.
        keep_alive(&mut self.bodies, &self.alive);
        self.mass.keep_alive(&self.alive);
        self.diameter.keep_alive(&self.alive);
        keep_alive(&mut self.predictions, &self.alive);
        let live = self.bodies.len();
        self.keep_first(live);
        let (now, box_len) = (self.time, self.box_len);
        for b in &mut self.bodies {
            b.pos = add_scaled(&b.pos, now - b.time, &b.vel).map(|x| x.rem_euclid(box_len));
            b.time = now;
            b.count = 0;
        }
        self.n_alive = live;
        self.build_grid();
        tracked
    }

    /// Cuts every particle array but the grid's to its first `live` elements, all of them live,
    /// freeing room as [`free_unused_room`] says.
    pub(super) fn keep_first(&mut self, live: usize) {
        shorten(&mut self.bodies, live);
        self.mass.shorten(live);
        self.diameter.shorten(live);
        shorten(&mut self.predictions, live);
        shorten(&mut self.alive, live);
        self.alive.fill(true);
    }

    /// A fresh grid for the largest sphere and the live density, all particles live and wrapped
    /// into the box, and an empty queue.
    pub(super) fn build_grid(&mut self) {
        self.counters.grid_rebuilds += 1;
        self.n_at_regrid = self.n_alive;
        // Cells are at least as wide as the largest contact distance. In 2D and 3D the narrowest
        // are the fastest while they hold enough particles: fewer candidates per prediction
        // outweigh the extra crossings (at 3D φ = 0.3 and 0.1 a fifth to two fifths faster than
        // cells of unit occupancy). In a dilute elastic gas crossings dominate (3D φ = 0.05: 7.3
        // events per collision) and cells of a mean occupancy of [`ELASTIC_CELL_OCCUPANCY`] pay.
        // An inelastic gas clusters, and cells sized for its dilute mean slow its clustered state
        // (2D, e = 0.8, φ = 0.08, to t = 10⁴: cells of 1.7σ cost a fifth more per collision than
        // cells of σ), so it keeps the narrowest down to [`MIN_CELL_OCCUPANCY`]. In 1D a
        // neighbourhood is three cells, and with cells of side σ 3.3 of the 4.3 events per
        // collision are crossings (φ = 0.3); cells of unit occupancy are faster there. Growing
        // spheres get room to grow.
        let occupancy = match self.rule {
            CollisionRule::Restitution { e, .. } if D > 1 && e < 1.0 => MIN_CELL_OCCUPANCY,
            CollisionRule::Restitution { .. } if D > 1 => ELASTIC_CELL_OCCUPANCY,
            _ => DENSITY_CELL_OCCUPANCY,
        };
        let volume = self.box_len.powi(D as i32);
        let spacing = (occupancy * volume / self.n_alive.max(1) as f64).powf(1.0 / D as f64);
        let side = self.max_diameter.max(spacing);
        // The old grid is freed first, so that memory never holds both.
        self.grid = Grid::new(self.box_len, self.box_len, 0);
        self.grid = Grid::new(self.box_len, side, self.n_alive);
        for i in 0..self.n_alive {
            let coord = self.grid.coord_of(&self.bodies[i].pos);
            self.grid.insert(i, coord);
        }
        self.queue
            .rebuild(std::iter::repeat_n(f64::INFINITY, self.n_alive));
    }
}
