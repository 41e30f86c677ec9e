//! The event loop: advancing the clock event by event, and the two kinds of event,
//! a cell crossing and a collision (a bounce, or a merge and the merges it sets off).

use crate::sim::collide::{CollisionRule, bounce, merge};
use crate::sim::prefetch;
use crate::sim::vector::{add_scaled, dot, minimum_image, norm2, sub};

use super::{Body, SimError, Simulation};

/// Stall watchdog: this many consecutive events at one instant means the dynamics no longer
/// advances (an inelastic collapse the guard did not catch).
const STALL_EVENTS: u64 = 10_000_000;

/// Two spheres closer than their contact distance by more than this fraction overlap (after a
/// merge); below it the difference is round-off.
const OVERLAP_TOLERANCE: f64 = 1e-12;

impl<const D: usize> Simulation<D> {
    /// Runs every event up to and including time `t`, then sets the clock to `t`.
    pub fn advance_to(&mut self, t: f64) -> Result<(), SimError> {
        self.advance_until(t, u64::MAX).map(|_| ())
    }

    /// Like [`Self::advance_to`] but stops after `max_events` events; returns whether the clock
    /// reached `t`. Advancing in such slices runs exactly the same events as in one go.
    pub fn advance_until(&mut self, t: f64, max_events: u64) -> Result<bool, SimError> {
        for _ in 0..max_events {
            self.maintain();
            let (next, i) = self.queue.peek();
            if next > t || next == f64::INFINITY {
                self.time = self.time.max(t);
                return Ok(true);
            }
            self.step(next, i)?;
        }
        Ok(false)
    }

    /// Runs events until `count` more collisions have happened, or none can: nothing is left
    /// to happen, or a lone sphere is left, whose crossings would go on for ever (aggregation
    /// can end so: its finite-size limit, a sphere half the box across, stops a run only while
    /// others are left).
    pub fn advance_collisions(&mut self, count: u64) -> Result<(), SimError> {
        let target = self.counters.collisions + count;
        while self.counters.collisions < target && self.n_alive > 1 {
            self.maintain();
            let (next, i) = self.queue.peek();
            if next == f64::INFINITY {
                break;
            }
            self.step(next, i)?;
        }
        Ok(())
    }

    /// Work between events that keeps the engine fast: re-sorting the particles by cell.
    #[inline(always)]
    pub(super) fn maintain(&mut self) {
        if self.counters.events >= self.next_reorder {
            self.reorder();
        }
    }

    pub(super) fn step(&mut self, t: f64, i: usize) -> Result<(), SimError> {
        if t == self.stall_time {
            self.stall_events += 1;
            if self.stall_events > STALL_EVENTS {
                return Err(SimError::Stalled {
                    time: t,
                    events: self.stall_events,
                });
            }
        } else {
            self.stall_time = t;
            self.stall_events = 0;
        }
        self.time = t;
        self.counters.events += 1;
        self.prefetch_likeliest_next();
        self.look_ahead();
        let p = self.predictions[i];
        // The event is a collision at its predicted time, else a crossing (a crossing due at
        // the very instant of the collision is timed again after it).
        let done = if t < p.collision_time {
            self.cross(i);
            Ok(())
        } else {
            let j = p.partner as usize;
            // The partner's cell record and queue entry, which a collision reads next, are asked
            // for before the staleness check, so that their misses overlap the check's read of
            // its body (asked for here too, only a few instructions before that read).
            if self.prefetches() {
                self.prefetch_body(j);
                prefetch(&self.grid.places, j);
                self.queue.prefetch_entry(j);
            }
            // A merged-away partner fails the check too: its merge counted as a collision, and
            // no prediction made since can name it (it left the cells). Asking whether it is
            // alive would read a line that nothing has asked for, a miss at almost every event.
            if self.bodies[j].count == p.partner_count {
                debug_assert!(self.alive[j], "particle {i}'s partner {j} merged away");
                self.collide(i, j)
            } else {
                self.counters.stale_events += 1;
                self.predict(i);
                Ok(())
            }
        };
        // Twice per event: the walk must outpace the calendar's turn, about one listed event
        // per event, or it never gets ahead.
        self.look_ahead();
        self.prefetch_for_next_event();
        done
    }

    pub(super) fn cross(&mut self, i: usize) {
        self.counters.cell_crossings += 1;
        self.advance_body(i);
        if self.grid.is_single_cell() {
            self.predict(i);
            return;
        }
        let (axis, forward, coord) = self.crossing_destination(i);
        let (lower, upper) = self.grid.walls(self.grid.coord(i)[axis]);
        // Put the particle exactly on the wall it crosses, on the far side's coordinates.
        self.bodies[i].pos[axis] = match (forward, coord[axis]) {
            (true, 0) => 0.0,
            (true, _) => upper,
            (false, c) if c as usize + 1 == self.grid.cells_per_side => self.box_len,
            (false, _) => lower,
        };
        // The new layer is walked first, so that its members' bodies arrive while the particle
        // changes cells; the move touches neither the layer's lists (two cells from the old
        // one, with four cells or more per side) nor anything the walk reads.
        let (cells, len) = self.grid.new_layer(&coord, axis, forward);
        let mut scan = self.begin_scan(i);
        self.walk(&mut scan, &cells[..len]);
        self.grid.remove(i);
        self.grid.insert(i, coord);
        // Most crossings find nobody new: the bucket is asked for before the timing.
        let crossing = self.crossing_and_prefetch_bucket(i);
        let found = self.finish_scan(&mut scan);
        self.file_with(i, crossing);
        if found {
            self.remember_partner_count(i);
        }
    }

    pub(super) fn collide(&mut self, i: usize, j: usize) -> Result<(), SimError> {
        match self.rule {
            CollisionRule::Merge => self.merge_cascade(i, j),
            CollisionRule::Restitution { e, guard } => {
                self.counters.collisions += 1;
                self.advance_body(i);
                self.advance_body(j);
                let dr = minimum_image(sub(&self.bodies[j].pos, &self.bodies[i].pos), self.box_len);
                let dv = sub(&self.bodies[j].vel, &self.bodies[i].vel);
                let last = self.predictions[i].last_collision;
                let since = self.time - last.max(self.predictions[j].last_collision);
                let distance = norm2(&dr).sqrt();
                let contact_error = (distance / self.contact(i, j) - 1.0).abs();
                debug_assert!(
                    contact_error < 1e-9,
                    "pair {i}, {j} collides at {contact_error:e} off contact"
                );
                self.counters.worst_contact_error =
                    self.counters.worst_contact_error.max(contact_error);
                let normal_speed = (dot(&dr, &dv) / distance).abs();
                let e = guard.effective_restitution(e, since, normal_speed);
                let b = bounce(&dr, &dv, self.mass.of(i), self.mass.of(j), e);
                self.bodies[i].vel = add_scaled(&self.bodies[i].vel, 1.0, &b.dv_i);
                self.bodies[j].vel = add_scaled(&self.bodies[j].vel, 1.0, &b.dv_j);
                self.virial += b.virial;
                self.energy_lost.add(b.energy_loss);
                for k in [i, j] {
                    self.predictions[k].last_collision = self.time;
                    self.bodies[k].count += 1;
                }
                self.predict_pair(i, j);
                Ok(())
            }
        }
    }

    /// Merges `i` and `j`, then every sphere the result overlaps, until no overlap remains.
    pub(super) fn merge_cascade(&mut self, i: usize, j: usize) -> Result<(), SimError> {
        let grid_before = self.counters.grid_rebuilds;
        let mut survivor = self.merge_pair(i, j)?;
        while let Some(k) = self.deepest_overlap(survivor) {
            survivor = self.merge_pair(survivor, k)?;
        }
        if self.n_alive * 2 < self.n_at_regrid {
            self.regrid(survivor);
        }
        if self.counters.grid_rebuilds != grid_before {
            self.predict_all();
        } else {
            self.predict(survivor);
        }
        Ok(())
    }

    /// One merge; returns the survivor's index. Regrids (without predicting) if the new sphere
    /// outgrew its cells.
    pub(super) fn merge_pair(&mut self, i: usize, j: usize) -> Result<usize, SimError> {
        let (i, j) = (i.min(j), i.max(j));
        self.counters.collisions += 1;
        self.advance_body(i);
        self.advance_body(j);
        let (bi, bj) = (self.bodies[i], self.bodies[j]);
        let dr = minimum_image(sub(&bj.pos, &bi.pos), self.box_len);
        let m = merge(
            &dr,
            &bi.vel,
            &bj.vel,
            self.mass.of(i),
            self.mass.of(j),
            self.diameter.of(i),
            self.diameter.of(j),
        );
        self.virial += m.virial;
        self.energy_lost.add(m.energy_loss);
        self.grid.remove(j);
        self.alive[j] = false;
        self.bodies[j].count += 1;
        self.queue.update(j, f64::INFINITY);
        self.n_alive -= 1;
        let pos = add_scaled(&bi.pos, 1.0, &m.offset_from_i).map(|x| x.rem_euclid(self.box_len));
        self.bodies[i] = Body {
            pos,
            vel: m.velocity,
            time: self.time,
            count: bi.count + 1,
        };
        self.mass.set(i, m.mass);
        self.diameter.set(i, m.diameter);
        self.predictions[i].last_collision = self.time;
        self.max_diameter = self.max_diameter.max(m.diameter);
        self.check_size()?;
        if m.diameter > self.grid.side {
            return Ok(self.regrid(i));
        }
        self.grid.remove(i);
        let coord = self.grid.coord_of(&pos);
        self.grid.insert(i, coord);
        Ok(i)
    }

    pub(super) fn overlap_depth(&self, i: usize, k: usize) -> f64 {
        let contact = self.contact(i, k);
        let limit = contact * contact * (1.0 - OVERLAP_TOLERANCE);
        limit - norm2(&self.separation_now(i, k))
    }

    pub(super) fn deepest_overlap(&self, i: usize) -> Option<usize> {
        let mut best: Option<(f64, usize)> = None;
        self.for_each_neighbour(i, |k| {
            let depth = self.overlap_depth(i, k);
            if depth > 0.0 && best.is_none_or(|(d, _)| depth > d) {
                best = Some((depth, k));
            }
        });
        best.map(|(_, k)| k)
    }

    pub(super) fn find_any_overlap(&self) -> Option<(usize, usize)> {
        self.live()
            .find_map(|i| self.deepest_overlap(i).map(|k| (i, k)))
    }

    /// The nearest image is only unambiguous while every contact distance is below L/2.
    pub(super) fn check_size(&self) -> Result<(), SimError> {
        if self.max_diameter >= 0.5 * self.box_len && self.n_alive > 1 {
            return Err(SimError::FiniteSize {
                diameter: self.max_diameter,
                box_len: self.box_len,
                time: self.time,
            });
        }
        Ok(())
    }
}
