//! Cache lines asked for ahead of the events that will read them.

use std::hint::select_unpredictable;

use crate::sim::{prefetch, prefetch_address};

use super::{Body, Simulation};

/// Below this many particles the engine asks for no cache lines ahead but a scan's candidates'
/// bodies. At 3D N = 4000 (570 kB of arrays, about the second-level cache) everything is in
/// cache and the other prefetches, dozens per event, are only work (about 5% of the
/// instructions and slower overall), while the candidates' bodies still pay: they arrive from
/// the second level in time for the filter. At N = 32,000 (4.5 MB, in the last level) all of
/// them pay. The threshold lies between these two measured sizes.
const PREFETCH_MIN_PARTICLES: usize = 8192;

impl<const D: usize> Simulation<D> {
    /// Walks the calendar's coming lists one entry further ([`EventQueue::look_ahead`]) and
    /// asks for what the event of the particle it reached reads first, a few dozen events
    /// before it is due: the runners-up asked for at the event before
    /// ([`Self::prefetch_likeliest_next`]) were not always right, nor in time.
    #[inline(always)]
    pub(super) fn look_ahead(&mut self) {
        if let Some(k) = self.queue.look_ahead() {
            self.prefetch_particle(k);
        }
    }

    /// Asks for what an event of particle `k` reads first of its own: its body, prediction,
    /// place in the cell lists (its queue entry is the queue's to ask for).
    #[inline(always)]
    pub(super) fn prefetch_particle(&self, k: usize) {
        self.prefetch_body(k);
        prefetch(&self.predictions, k);
        prefetch(&self.grid.places, k);
    }

    /// Whether asking for cache lines ahead pays (see [`PREFETCH_MIN_PARTICLES`]).
    #[inline(always)]
    pub(super) fn prefetches(&self) -> bool {
        self.bodies.len() >= PREFETCH_MIN_PARTICLES
    }

    /// Asks now for what the next event will read first, so that its misses overlap this
    /// event's work: for the likeliest particles, which are right for 89% of the events at 3D
    /// φ = 0.1, where the one likeliest was right for 75% (the heap then often holds only this
    /// event, and the next bucket's list is in no order).
    #[inline(always)]
    pub(super) fn prefetch_likeliest_next(&self) {
        if !self.prefetches() {
            return;
        }
        for n in self.queue.runners_up().into_iter().flatten() {
            self.prefetch_particle(n);
            self.queue.prefetch_entry(n);
        }
    }

    /// Asks for the cell heads that the next event reads first, the start of its chain of
    /// misses (heads, then the members' bodies), and for a collision the partner's body, which
    /// its staleness check reads first, and prediction (the collapse guard's clock, and the
    /// partner is predicted afresh). The runners-up asked for at this
    /// event's start most often include that event, so its prediction and cell are in cache by
    /// now.
    #[inline(always)]
    pub(super) fn prefetch_for_next_event(&self) {
        let (t, n) = self.queue.peek();
        if t == f64::INFINITY || self.grid.is_single_cell() || !self.prefetches() {
            return;
        }
        let coord = self.grid.coord(n);
        if t < self.predictions[n].collision_time {
            let (axis, forward, destination) = self.crossing_destination(n);
            self.grid.prefetch_head(coord);
            self.grid.prefetch_head(&destination);
            self.grid
                .prefetch_heads(&self.grid.new_layer(&destination, axis, forward));
        } else {
            let partner = self.predictions[n].partner as usize;
            prefetch(&self.predictions, partner);
            self.prefetch_body(partner);
            self.grid.prefetch_heads(&self.grid.neighbourhood(coord));
        }
    }

    /// The axis and direction of `i`'s next crossing, and the cell it enters.
    #[inline(always)]
    pub(super) fn crossing_destination(&self, i: usize) -> (usize, bool, [u32; D]) {
        let code = self.predictions[i].crossing;
        let (axis, forward) = ((code / 2) as usize, code % 2 == 1);
        let coord = *self.grid.coord(i);
        // Each element chosen, not the one at `axis` overwritten: a store at a run-time index
        // into the copy, read back whole, cannot be forwarded from the store buffer, and the
        // read stalls until the store reaches the cache.
        let destination = std::array::from_fn(|k| {
            select_unpredictable(k == axis, self.grid.step(coord[k], forward), coord[k])
        });
        (axis, forward, destination)
    }

    /// Asks for the cache lines of body `k`. A body whose size divides a line lies within one
    /// (the binary's allocator aligns large arrays to lines); others may reach into the next.
    #[inline(always)]
    pub(super) fn prefetch_body(&self, k: usize) {
        let size = std::mem::size_of::<Body<D>>();
        let body = self.bodies.as_ptr().wrapping_add(k).cast::<u8>();
        prefetch_address(body);
        if 64 % size != 0 {
            prefetch_address(body.wrapping_add(size - 1));
        }
    }
}
