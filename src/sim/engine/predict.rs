//! Predicting a particle's next event, the earlier of its next collision and its next cell
//! crossing, and filing it in the queue.

use super::Simulation;

impl<const D: usize> Simulation<D> {
    /// Completes a prediction that [`Self::scan_cells`] changed.
    pub(super) fn remember_partner_count(&mut self, i: usize) {
        let partner = self.predictions[i].partner as usize;
        self.predictions[i].partner_count = self.bodies[partner].count;
    }

    /// When `i` next leaves its cell, and through which wall. Without branches: the signs of
    /// the velocity components are random.
    #[inline(always)]
    pub(super) fn crossing(&self, i: usize) -> (f64, u8) {
        let b = &self.bodies[i];
        if self.grid.is_single_cell() {
            // No cell to leave: the event is the next fresh prediction, once the particle has
            // moved a quarter box along an axis (see `pair_time_any_image`).
            let speed = b.vel.iter().fold(0.0, |s: f64, v| s.max(v.abs()));
            let dt = 0.25 * self.box_len / speed;
            return ((b.time + dt).max(self.time), 0);
        }
        let coord = self.grid.coord(i);
        let (mut best, mut code) = (f64::INFINITY, 0u8);
        for (k, &c) in coord.iter().enumerate() {
            let v = b.vel[k];
            let forward = v > 0.0;
            let wall = self.grid.wall(c, forward);
            // At rest along this axis it never crosses (the quotient would be ±∞ or NaN).
            let dt = if v == 0.0 {
                f64::INFINITY
            } else {
                (wall - b.pos[k]) / v
            };
            let earlier = dt < best;
            best = if earlier { dt } else { best };
            code = if earlier {
                (2 * k) as u8 + forward as u8
            } else {
                code
            };
        }
        ((b.time + best.max(0.0)).max(self.time), code)
    }

    /// Predicts `i`'s next event from scratch and files it.
    pub(super) fn predict(&mut self, i: usize) {
        let found = self.rescan(i);
        self.file(i);
        if found {
            self.remember_partner_count(i);
        }
    }

    /// Predicts both particles of a collision afresh, so that the cache misses of the second
    /// half overlap the first: `j`'s cell heads are asked for before `i`'s walk; `j`'s walk,
    /// which asks for its candidates' bodies, comes before `i`'s candidates are timed, so that
    /// their bodies have `j`'s walk to arrive in; `i`'s event is filed only after `j`'s scan,
    /// its calendar bucket's head (a miss once N is large) asked for before it; the bucket that
    /// `j`'s old event leaves, whose list its refiling walks, is asked for before `i`'s walk and
    /// the list's first entry after `i`'s timing.
    pub(super) fn predict_pair(&mut self, i: usize, j: usize) {
        let (cells_j, len_j) = self.grid.neighbourhood(self.grid.coord(j));
        if self.prefetches() {
            self.grid.prefetch_heads(&(cells_j, len_j));
            self.queue.prefetch_bucket_of(j);
        }
        let (cells_i, len_i) = self.grid.neighbourhood(self.grid.coord(i));
        self.clear_prediction(i);
        let mut scan_i = self.begin_scan(i);
        self.walk(&mut scan_i, &cells_i[..len_i]);
        self.clear_prediction(j);
        let mut scan_j = self.begin_scan(j);
        self.walk(&mut scan_j, &cells_j[..len_j]);
        let found_i = self.finish_scan(&mut scan_i);
        if self.prefetches() {
            self.queue.prefetch_bucket_list_of(j);
        }
        let crossing = self.crossing_and_prefetch_bucket(i);
        let found_j = self.finish_scan(&mut scan_j);
        let crossing_j = self.crossing_and_prefetch_bucket(j);
        self.file_with(i, crossing);
        self.file_with(j, crossing_j);
        for (k, found) in [(i, found_i), (j, found_j)] {
            if found {
                self.remember_partner_count(k);
            }
        }
    }

    /// `i`'s next collision from scratch, not filed: whether it found one, as
    /// [`Self::scan_cells`].
    #[must_use]
    pub(super) fn rescan(&mut self, i: usize) -> bool {
        let (cells, len) = self.grid.neighbourhood(self.grid.coord(i));
        self.clear_prediction(i);
        self.scan_cells(i, &cells[..len])
    }

    /// Readies `i` for a prediction from scratch: no collision predicted.
    pub(super) fn clear_prediction(&mut self, i: usize) {
        if self.grid.is_single_cell() {
            // No crossing puts it back into the box: it is put back at every prediction, and
            // strays less than a quarter box outside until the next.
            let box_len = self.box_len;
            let b = &mut self.bodies[i];
            b.pos = b.pos.map(|x| x.rem_euclid(box_len));
        }
        let p = &mut self.predictions[i];
        p.collision_time = f64::INFINITY;
        p.partner = i as u32;
    }

    pub(super) fn file(&mut self, i: usize) {
        self.file_with(i, self.crossing(i));
    }

    /// [`Self::crossing`], with the calendar bucket that `i`'s event would go to now asked
    /// for: a cache miss once N is large, which then overlaps the work before the filing.
    #[inline(always)]
    pub(super) fn crossing_and_prefetch_bucket(&self, i: usize) -> (f64, u8) {
        let crossing = self.crossing(i);
        if self.prefetches() {
            self.queue
                .prefetch_bucket(crossing.0.min(self.predictions[i].collision_time));
        }
        crossing
    }

    /// Files `i`'s event with its next crossing, `self.crossing(i)`, computed already.
    pub(super) fn file_with(&mut self, i: usize, (t, code): (f64, u8)) {
        let p = &mut self.predictions[i];
        p.crossing = code;
        self.queue.update(i, p.collision_time.min(t));
    }

    pub(super) fn predict_all(&mut self) {
        for i in 0..self.bodies.len() {
            self.predictions[i].collision_time = f64::INFINITY;
            self.predictions[i].partner = i as u32;
        }
        for i in 0..self.bodies.len() {
            // Spheres merged away since the last regrid keep no event.
            if !self.alive[i] {
                continue;
            }
            let (cells, len) = self.grid.neighbourhood(self.grid.coord(i));
            if self.scan_cells(i, &cells[..len]) {
                self.remember_partner_count(i);
            }
            self.predictions[i].crossing = self.crossing(i).1;
        }
        self.rebuild_queue();
    }

    /// Particle `i`'s next event time, the earlier of its predictions (none for the merged):
    /// the time it is filed with, since a body changes only at its own events, which file it.
    pub(super) fn event_time(&self, i: usize) -> f64 {
        if self.alive[i] {
            self.predictions[i].collision_time.min(self.crossing(i).0)
        } else {
            f64::INFINITY
        }
    }

    /// Whether every particle is filed with [`Self::event_time`].
    pub(super) fn queue_matches_predictions(&self) -> bool {
        (0..self.bodies.len()).all(|i| self.queue.time_of(i) == self.event_time(i))
    }

    /// Files every particle afresh with its next event time.
    pub(super) fn rebuild_queue(&mut self) {
        let mut queue = std::mem::take(&mut self.queue);
        queue.rebuild((0..self.bodies.len()).map(|i| self.event_time(i)));
        self.queue = queue;
    }
}
