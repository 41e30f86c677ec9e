//! The event queue: one entry per particle (its earliest predicted event), in a calendar queue
//! (Paul, J. Comput. Phys. 221, 615 (2007)), so that filing an event costs O(1) instead of the
//! O(log N) sift of a heap, which is a cache miss per level once N is large.
//!
//! Time is cut into buckets of equal width. Events of the current bucket (and any filed for an
//! earlier one) sit in a small binary heap; later events within one turn of the calendar sit
//! unsorted in per-bucket singly linked lists; events beyond it in an overflow array, sorted into
//! buckets as the calendar turns; events that never happen (infinite time) nowhere.
//!
//! The lists are singly linked: filing an event at a bucket's head then writes nothing but the
//! head and the event's own entry, where a back link would have to be written into the old
//! head's entry, a cache miss at nearly every filing. Taking an event out of its bucket walks
//! the list from the head instead, but that is rarer (a collision's partner, once per collision,
//! against a filing at every event) and the lists are short (about two events per bucket near the
//! front of the queue, fewer beyond). Only the
//! monotonicity of `t ↦ floor(t / width)` matters for correctness: the width only sets speed.

/// Marks in `place` for particles not in the heap (a heap particle's place is its heap slot).
const IN_BUCKET: u32 = u32::MAX - 2;
const IN_OVERFLOW: u32 = u32::MAX - 1;
const NEVER: u32 = u32::MAX;
const NIL: u32 = u32::MAX;

/// Buckets per turn of the calendar, per particle (rounded up to a power of two).
const BUCKETS_PER_PARTICLE: usize = 1;
/// Bucket width in units of the mean spacing of the events near the front of the queue:
/// about this many events per bucket there.
const EVENTS_PER_BUCKET: f64 = 2.0;
/// How far ahead of the current bucket [`EventQueue::look_ahead`] walks the lists at most.
const LOOK_AHEAD_BUCKETS: u64 = 16;
/// Below this many particles (1 MB of entries) the entries stay in the private caches and
/// [`EventQueue::look_ahead`] is only work: it slows 3D N = 4000 by about a fifth and
/// N = 32,000 by a few percent, and pays from N = 10⁵ up.
const LOOK_AHEAD_MIN_PARTICLES: usize = 1 << 16;

/// A particle's event and its place in the queue, together in 16 bytes (never across two
/// cache lines): filing and unfiling one touches one line for it.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
struct Entry {
    time: f64,
    /// Heap slot, or one of the marks above.
    place: u32,
    /// The next event of its bucket's list ([`NIL`] after the last), or for an event in the
    /// overflow its slot there.
    next: u32,
}

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct EventQueue {
    entries: Vec<Entry>,
    /// First particle of each bucket's list.
    bucket_head: Vec<u32>,
    /// Particles whose events lie beyond the calendar's turn, in no order.
    overflow: Vec<u32>,
    /// (time, particle) of the current bucket's events, a binary min-heap.
    heap: Vec<(f64, u32)>,
    inverse_width: f64,
    /// Index (time / width, rounded down) of the current bucket.
    current: u64,
    /// Events in bucket lists (not counting the heap or the overflow).
    in_buckets: usize,
    /// Where [`EventQueue::look_ahead`]'s two walks stand: each at a particle in the list of
    /// bucket index `ahead_index`, or at [`NIL`] when that list is done. Only hints: nothing
    /// else reads them.
    #[serde(skip, default = "nils")]
    ahead: [u32; 2],
    #[serde(skip)]
    ahead_index: [u64; 2],
    /// The walk whose turn is next.
    #[serde(skip)]
    turn: usize,
    /// The last bucket index either walk has started on.
    #[serde(skip)]
    claimed: u64,
}

fn nils() -> [u32; 2] {
    [NIL; 2]
}

impl Default for EventQueue {
    fn default() -> Self {
        Self::new(std::iter::empty())
    }
}

impl EventQueue {
    /// A queue holding particles `0..times.len()` with the given event times; the bucket width
    /// is set from their spread.
    pub fn new(times: impl ExactSizeIterator<Item = f64>) -> Self {
        // Each time is asked for once: the engine computes part of them afresh.
        Self::from_entries(
            times
                .map(|time| Entry {
                    time,
                    place: NEVER,
                    next: NIL,
                })
                .collect(),
        )
    }

    /// A queue over `entries` filed afresh by their times (their places and links ignored).
    fn from_entries(entries: Vec<Entry>) -> Self {
        let n = entries.len();
        let finite = || entries.iter().map(|e| e.time).filter(|t| t.is_finite());
        let first = finite().fold(f64::INFINITY, f64::min);
        let (count, ahead) = finite().fold((0usize, 0.0), |(c, s), t| (c + 1, s + (t - first)));
        let mean_ahead = ahead / count.max(1) as f64;
        // Exponential-like spreads put about n / mean_ahead events per unit time at the front.
        // Nearly simultaneous events (just after a merge cascade) must not shrink the width to
        // nothing against the absolute time: a billionth of it keeps the indices meaningful.
        let width = (EVENTS_PER_BUCKET * mean_ahead / count.max(1) as f64).max(first.abs() * 1e-9);
        let inverse_width = if width > 0.0 && width.is_finite() {
            1.0 / width
        } else {
            1.0
        };
        let buckets = (n * BUCKETS_PER_PARTICLE).max(1).next_power_of_two();
        let mut queue = Self {
            entries,
            bucket_head: vec![NIL; buckets],
            overflow: Vec::new(),
            heap: Vec::new(),
            inverse_width,
            current: if first.is_finite() {
                bucket_index(first, inverse_width)
            } else {
                0
            },
            in_buckets: 0,
            ahead: nils(),
            ahead_index: [0; 2],
            turn: 0,
            claimed: 0,
        };
        for i in 0..n {
            queue.file(i);
        }
        queue.fill_heap();
        queue
    }

    /// Becomes [`EventQueue::new`] of `times`, the old queue freed first, so that memory never
    /// holds both.
    pub fn rebuild(&mut self, times: impl ExactSizeIterator<Item = f64>) {
        *self = Self::default();
        *self = Self::new(times);
    }

    /// The earliest event: (time, particle); infinite time if nothing will happen.
    #[inline]
    pub fn peek(&self) -> (f64, usize) {
        match self.heap.first() {
            Some(&(t, i)) => (t, i as usize),
            None => (f64::INFINITY, 0),
        }
    }

    /// The particles most likely to have the event after the earliest: the earlier of the
    /// heap's next two; where the heap holds only the earliest, the first two in the list of
    /// the next bucket, or of the one after if that is empty (a list is in no order, and most
    /// often one or two long). Two at most, padded with `None`.
    #[inline]
    pub fn runners_up(&self) -> [Option<usize>; 2] {
        match self.heap.get(1..3.min(self.heap.len())) {
            Some([a, b]) => [Some(if a.0 <= b.0 { a.1 } else { b.1 } as usize), None],
            Some([a]) => [Some(a.1 as usize), None],
            _ => {
                let mut head = self.bucket_head[self.bucket_ahead(1)];
                if head == NIL {
                    head = self.bucket_head[self.bucket_ahead(2)];
                }
                if head == NIL {
                    return [None, None];
                }
                let second = self.entries[head as usize].next;
                [
                    Some(head as usize),
                    (second != NIL).then_some(second as usize),
                ]
            }
        }
    }

    /// Walks the lists of the coming buckets one entry further, asking for it, so that the
    /// calendar's turn into those buckets finds their entries in cache. A list runs from the
    /// last event filed to the first: its tail was filed long ago and is cold, and each entry
    /// names the next, so turning into a bucket would be a chain of misses. Two walks, on lists of
    /// different buckets, take turns, so that each reads the entry it asked for a whole event
    /// earlier (called twice per event): a single walk would read the entry asked for only half
    /// an event earlier, often before it has arrived.
    ///
    /// Returns the particle whose entry it asked for: one whose event is due within
    /// `LOOK_AHEAD_BUCKETS` buckets, unless refiled since.
    #[inline(always)]
    pub fn look_ahead(&mut self) -> Option<usize> {
        if self.entries.len() < LOOK_AHEAD_MIN_PARTICLES {
            return None;
        }
        let walk = self.turn;
        self.turn ^= 1;
        let mut k = self.ahead[walk];
        if k != NIL {
            let entry = &self.entries[k as usize];
            // Refiled since, its link leads into another list or nowhere.
            k = if entry.place == IN_BUCKET && self.index_of(entry.time) == self.ahead_index[walk] {
                entry.next
            } else {
                NIL
            };
        }
        let last = self.current.saturating_add(LOOK_AHEAD_BUCKETS);
        while k == NIL {
            let index = self.claimed.max(self.current);
            if index >= last {
                break;
            }
            self.claimed = index + 1;
            self.ahead_index[walk] = self.claimed;
            k = self.bucket_head[self.bucket_of(self.claimed)];
        }
        self.ahead[walk] = k;
        if k == NIL {
            return None;
        }
        self.prefetch_entry(k as usize);
        Some(k as usize)
    }

    /// Asks for `particle`'s entry, which its next update will touch.
    #[inline(always)]
    pub fn prefetch_entry(&self, particle: usize) {
        super::prefetch(&self.entries, particle);
    }

    /// Asks for the head of the calendar bucket that an event at `time` would go to (a
    /// meaningless one, harmless, if it goes to the heap or the overflow).
    #[inline(always)]
    pub fn prefetch_bucket(&self, time: f64) {
        super::prefetch(&self.bucket_head, self.bucket_at(time));
    }

    /// Asks for what taking `particle` out of its bucket will read first, its bucket's head
    /// (nothing if it is not in a bucket). Its entry should be in cache.
    #[inline(always)]
    pub fn prefetch_bucket_of(&self, particle: usize) {
        if let Some(b) = self.bucket_holding(particle) {
            super::prefetch(&self.bucket_head, b);
        }
    }

    /// Asks for what taking `particle` out of its bucket will read next, the entry of the list's
    /// first event if that is not `particle`'s own. Its bucket's head should be in cache
    /// ([`Self::prefetch_bucket_of`]).
    #[inline(always)]
    pub fn prefetch_bucket_list_of(&self, particle: usize) {
        if let Some(b) = self.bucket_holding(particle) {
            let head = self.bucket_head[b];
            if head != particle as u32 {
                self.prefetch_entry(head as usize);
            }
        }
    }

    #[inline(always)]
    fn bucket_holding(&self, particle: usize) -> Option<usize> {
        let entry = &self.entries[particle];
        (entry.place == IN_BUCKET).then(|| self.bucket_at(entry.time))
    }

    pub fn time_of(&self, particle: usize) -> f64 {
        self.entries[particle].time
    }

    /// Changes a particle's event time.
    #[inline]
    pub fn update(&mut self, particle: usize, time: f64) {
        self.unfile(particle);
        self.entries[particle].time = time;
        self.file(particle);
        if self.heap.is_empty() {
            self.fill_heap();
        }
        // Most events beyond one turn: the time scale has outgrown the buckets (a cooling gas,
        // a coarsening aggregate), and every turn would rescan them all. Refit the width to the
        // present spread; afterwards at most half lie beyond the turn (which spans at least
        // twice their mean distance ahead), so the rebuild waits for the scale to grow again.
        let in_overflow = self.overflow.len();
        if 4 * in_overflow > 3 * (self.heap.len() + self.in_buckets + in_overflow) {
            let entries = std::mem::take(&mut self.entries);
            *self = Self::from_entries(entries);
        }
    }

    #[inline(always)]
    fn index_of(&self, time: f64) -> u64 {
        bucket_index(time, self.inverse_width)
    }

    /// The bucket whose list holds an event at `time` if it lies within the calendar's turn.
    #[inline(always)]
    fn bucket_at(&self, time: f64) -> usize {
        self.bucket_of(self.index_of(time))
    }

    #[inline(always)]
    fn bucket_of(&self, index: u64) -> usize {
        (index as usize) & (self.bucket_head.len() - 1)
    }

    /// The bucket `steps` after the current one. Wrapping: `current` may be saturated (see
    /// `spill_overflow`), and a bucket is a remainder anyway.
    #[inline(always)]
    fn bucket_ahead(&self, steps: u64) -> usize {
        self.bucket_of(self.current.wrapping_add(steps))
    }

    /// Puts `i` where its time says (heap, bucket, overflow, or nowhere).
    #[inline(always)]
    fn file(&mut self, i: usize) {
        let t = self.entries[i].time;
        if t == f64::INFINITY {
            self.entries[i].place = NEVER;
            return;
        }
        let index = self.index_of(t);
        if index <= self.current {
            self.heap_push(i, t);
        } else if index - self.current < self.bucket_head.len() as u64 {
            let b = self.bucket_of(index);
            self.entries[i].next = self.bucket_head[b];
            self.bucket_head[b] = i as u32;
            self.entries[i].place = IN_BUCKET;
            self.in_buckets += 1;
        } else {
            self.entries[i].next = self.overflow.len() as u32;
            self.overflow.push(i as u32);
            self.entries[i].place = IN_OVERFLOW;
        }
    }

    /// Takes `i` out of wherever it is.
    #[inline(always)]
    fn unfile(&mut self, i: usize) {
        match self.entries[i].place {
            NEVER => {}
            IN_BUCKET => {
                let b = self.bucket_at(self.entries[i].time);
                self.unlink(i, b);
                self.in_buckets -= 1;
            }
            IN_OVERFLOW => self.take_from_overflow(self.entries[i].next as usize),
            slot => self.heap_remove(slot as usize),
        }
        self.entries[i].place = NEVER;
    }

    /// Takes `i` out of bucket `b`'s list.
    #[inline(always)]
    fn unlink(&mut self, i: usize, b: usize) {
        let after = self.entries[i].next;
        let mut k = self.bucket_head[b];
        if k == i as u32 {
            self.bucket_head[b] = after;
            return;
        }
        loop {
            let next = self.entries[k as usize].next;
            if next == i as u32 {
                self.entries[k as usize].next = after;
                return;
            }
            k = next;
        }
    }

    /// Takes the particle in overflow slot `slot` out, the last one moving into its place; it
    /// keeps its mark.
    #[inline(always)]
    fn take_from_overflow(&mut self, slot: usize) {
        let last = self
            .overflow
            .pop()
            .expect("an overflow particle is in the overflow");
        if slot < self.overflow.len() {
            self.overflow[slot] = last;
            self.entries[last as usize].next = slot as u32;
        }
    }

    /// Turns the calendar until the heap holds the earliest events (or nothing is left).
    fn fill_heap(&mut self) {
        while self.heap.is_empty() {
            if self.in_buckets == 0 {
                if self.overflow.is_empty() {
                    return;
                }
                // A gap longer than a turn: jump to the earliest overflow event.
                self.current = self
                    .overflow
                    .iter()
                    .map(|&k| self.index_of(self.entries[k as usize].time))
                    .min()
                    .expect("the overflow is not empty");
                self.spill_overflow();
                continue;
            }
            self.current += 1;
            if self.bucket_of(self.current) == 0 {
                self.spill_overflow();
            }
            let b = self.bucket_of(self.current);
            let mut k = self.bucket_head[b];
            self.bucket_head[b] = NIL;
            while k != NIL {
                let next = self.entries[k as usize].next;
                self.in_buckets -= 1;
                self.heap_push(k as usize, self.entries[k as usize].time);
                k = next;
            }
        }
    }

    /// Re-files the overflow events that now fall within one turn of the calendar.
    fn spill_overflow(&mut self) {
        let mut slot = 0;
        while slot < self.overflow.len() {
            let i = self.overflow[slot] as usize;
            // Without an addition to `current`, which may be saturated (see `bucket_index`)
            // like the indices of the farthest events.
            let index = self.index_of(self.entries[i].time);
            if index <= self.current || index - self.current < self.bucket_head.len() as u64 {
                // The last particle moves into this slot, which is looked at again.
                self.take_from_overflow(slot);
                self.file(i);
            } else {
                slot += 1;
            }
        }
    }

    #[inline(always)]
    fn heap_push(&mut self, i: usize, t: f64) {
        self.heap.push((t, i as u32));
        self.heap_sift_up(self.heap.len() - 1);
    }

    #[inline(always)]
    fn heap_remove(&mut self, slot: usize) {
        let last = self.heap.pop().expect("a heap particle is in the heap");
        if slot < self.heap.len() {
            let old = self.heap[slot].0;
            self.heap[slot] = last;
            self.entries[last.1 as usize].place = slot as u32;
            if last.0 < old {
                self.heap_sift_up(slot);
            } else {
                self.heap_sift_down(slot);
            }
        }
    }

    fn heap_sift_up(&mut self, mut k: usize) {
        let entry = self.heap[k];
        while k > 0 {
            let parent = (k - 1) / 2;
            if self.heap[parent].0 <= entry.0 {
                break;
            }
            self.heap[k] = self.heap[parent];
            self.entries[self.heap[k].1 as usize].place = k as u32;
            k = parent;
        }
        self.heap[k] = entry;
        self.entries[entry.1 as usize].place = k as u32;
    }

    fn heap_sift_down(&mut self, mut k: usize) {
        let n = self.heap.len();
        let entry = self.heap[k];
        loop {
            let mut child = 2 * k + 1;
            if child >= n {
                break;
            }
            if child + 1 < n && self.heap[child + 1].0 < self.heap[child].0 {
                child += 1;
            }
            if self.heap[child].0 >= entry.0 {
                break;
            }
            self.heap[k] = self.heap[child];
            self.entries[self.heap[k].1 as usize].place = k as u32;
            k = child;
        }
        self.heap[k] = entry;
        self.entries[entry.1 as usize].place = k as u32;
    }

    /// Whether this is a valid queue over particles `0..n`: every particle filed exactly where
    /// its time says, every list and count intact (guards against damaged checkpoints).
    pub fn is_consistent(&self, n: usize) -> bool {
        if self.entries.len() != n
            || !self.bucket_head.len().is_power_of_two()
            || !(self.inverse_width > 0.0 && self.inverse_width.is_finite())
            || self.entries.iter().any(|e| e.time.is_nan())
        {
            return false;
        }
        let mut seen = vec![false; n];
        for (slot, &(t, i)) in self.heap.iter().enumerate() {
            let i = i as usize;
            if i >= n
                || seen[i]
                || self.entries[i].place as usize != slot
                || self.entries[i].time != t
                || self.index_of(t) > self.current
                || (slot > 0 && self.heap[(slot - 1) / 2].0 > t)
            {
                return false;
            }
            seen[i] = true;
        }
        let turn = self.bucket_head.len() as u64;
        let mut in_buckets = 0;
        for (b, &head) in self.bucket_head.iter().enumerate() {
            let mut k = head;
            while k != NIL {
                let i = k as usize;
                if i >= n || seen[i] || self.entries[i].place != IN_BUCKET {
                    return false;
                }
                let (time, index) = (self.entries[i].time, self.index_of(self.entries[i].time));
                if !time.is_finite()
                    || index <= self.current
                    || index - self.current >= turn
                    || self.bucket_of(index) != b
                {
                    return false;
                }
                seen[i] = true;
                in_buckets += 1;
                k = self.entries[i].next;
            }
        }
        for (slot, &k) in self.overflow.iter().enumerate() {
            let i = k as usize;
            if i >= n
                || seen[i]
                || self.entries[i].place != IN_OVERFLOW
                || self.entries[i].next as usize != slot
                || !self.entries[i].time.is_finite()
                || self.index_of(self.entries[i].time) <= self.current
            {
                return false;
            }
            seen[i] = true;
        }
        in_buckets == self.in_buckets
            && (0..n).all(|i| {
                seen[i] || (self.entries[i].place == NEVER && self.entries[i].time == f64::INFINITY)
            })
            && (!self.heap.is_empty() || (self.in_buckets == 0 && self.overflow.is_empty()))
    }

    pub fn bytes(&self) -> usize {
        self.entries.capacity() * std::mem::size_of::<Entry>()
            + self.bucket_head.capacity() * 4
            + self.overflow.capacity() * 4
            + self.heap.capacity() * std::mem::size_of::<(f64, u32)>()
    }
}

/// The index of the bucket of an event at `time` (never negative). It saturates for huge times
/// (at i64::MAX): still monotonic, so still correct. Through i64, whose conversion from f64 costs
/// half the instructions of u64's, and the queue converts several times at every event.
#[inline(always)]
fn bucket_index(time: f64, inverse_width: f64) -> u64 {
    (time * inverse_width) as i64 as u64
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Drives the queue like the engine: pop the earliest, file new times at or after it.
    #[test]
    fn pops_in_time_order_under_engine_like_updates() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut times: Vec<f64> = (0..500).map(|_| rng.random::<f64>()).collect();
        times[3] = f64::INFINITY;
        let mut queue = EventQueue::new(times.iter().copied());
        let mut now = 0.0;
        for step in 0..20_000 {
            let (t, p) = queue.peek();
            let min = times.iter().cloned().fold(f64::INFINITY, f64::min);
            assert_eq!(t, min);
            assert_eq!(times[p], min);
            assert!(t >= now);
            now = t;
            // The popped particle and a random other one get new times; some far ahead (the
            // overflow), some never, some at the current instant.
            for i in [p, rng.random_range(0..times.len())] {
                times[i] = match rng.random_range(0..20) {
                    0 => f64::INFINITY,
                    1 => now + 1e3 * rng.random::<f64>(),
                    2 => now,
                    _ => now + rng.random::<f64>(),
                };
                queue.update(i, times[i]);
                assert_eq!(queue.time_of(i), times[i]);
            }
            if step % 1000 == 0 {
                assert!(queue.is_consistent(times.len()));
            }
        }
        assert!(queue.is_consistent(times.len()));
    }

    /// Delays growing a millionfold, as the free times of a coarsening aggregate do: the
    /// calendar must follow, never leaving most events beyond its turn (where every turn would
    /// rescan them all).
    #[test]
    fn the_calendar_follows_a_growing_time_scale() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let n = 1000;
        let mut times: Vec<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
        let mut queue = EventQueue::new(times.iter().copied());
        let mut scale = 1.0;
        for _ in 0..100_000 {
            let (now, p) = queue.peek();
            assert_eq!(now, times.iter().cloned().fold(f64::INFINITY, f64::min));
            scale *= 1.000_14;
            times[p] = now + scale * rng.random::<f64>();
            queue.update(p, times[p]);
            assert!(
                4 * queue.overflow.len() <= 3 * n,
                "{} of {n} events overflow",
                queue.overflow.len()
            );
        }
        assert!(scale > 1e6);
        assert!(queue.is_consistent(n));
    }

    /// Two events a hair apart at a late time, then one far ahead: indices beyond i64 saturate,
    /// and the queue must still deliver every event in order.
    #[test]
    fn far_events_behind_a_tiny_width_are_still_delivered() {
        let now = 2.7e7;
        // Padded with particles that never have an event, up to the size at which the
        // look-ahead runs: its bucket indices saturate with the calendar's.
        let n = LOOK_AHEAD_MIN_PARTICLES;
        let mut times = vec![f64::INFINITY; n];
        times[..2].copy_from_slice(&[now, now + 1e-300]);
        let mut queue = EventQueue::new(times.into_iter());
        queue.update(0, now + 1e8);
        queue.update(1, now + 2e8);
        queue.update(2, now + 3e8);
        queue.look_ahead();
        assert_eq!(queue.peek(), (now + 1e8, 0));
        queue.update(0, f64::INFINITY);
        queue.look_ahead();
        assert_eq!(queue.peek(), (now + 2e8, 1));
        queue.update(1, f64::INFINITY);
        queue.look_ahead();
        assert_eq!(queue.peek(), (now + 3e8, 2));
        assert!(queue.is_consistent(n));
    }

    /// The look-ahead at a size where it runs, its lists changing under it as the engine
    /// changes them: the queue must pop in time order as without it (the reference is a sorted
    /// set of (time, particle); the times are never negative, so their bits sort like them).
    #[test]
    fn the_look_ahead_leaves_the_order_alone_as_lists_change() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(13);
        let n = LOOK_AHEAD_MIN_PARTICLES;
        let mut times: Vec<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
        let mut queue = EventQueue::new(times.iter().copied());
        let mut order: std::collections::BTreeSet<(u64, usize)> = times
            .iter()
            .enumerate()
            .map(|(i, t)| (t.to_bits(), i))
            .collect();
        let mut walked = 0;
        for _ in 0..200_000 {
            let (t, p) = queue.peek();
            assert_eq!((t.to_bits(), p), *order.first().unwrap());
            // The popped particle and a random other one (a collision partner) get new times.
            for i in [p, rng.random_range(0..n)] {
                order.remove(&(times[i].to_bits(), i));
                times[i] = t + rng.random::<f64>();
                order.insert((times[i].to_bits(), i));
                queue.update(i, times[i]);
                queue.look_ahead();
                walked += queue.ahead.iter().any(|&k| k != NIL) as usize;
            }
        }
        // It did walk lists, most of the time.
        assert!(
            walked > 200_000,
            "the look-ahead stood on a list {walked} times in 400,000"
        );
        assert!(queue.is_consistent(n));
    }

    #[test]
    fn an_empty_or_never_queue_reports_infinity() {
        assert_eq!(EventQueue::default().peek().0, f64::INFINITY);
        let queue = EventQueue::new([f64::INFINITY; 3].into_iter());
        assert_eq!(queue.peek().0, f64::INFINITY);
        assert!(queue.is_consistent(3));
    }

    #[test]
    fn a_queue_survives_serialisation() {
        let queue = EventQueue::new([0.5, 2.0, 1e9, f64::INFINITY].into_iter());
        let bytes = postcard::to_allocvec(&queue).unwrap();
        let back: EventQueue = postcard::from_bytes(&bytes).unwrap();
        assert!(back.is_consistent(4));
        assert_eq!(back.peek(), (0.5, 0));
    }
}
