//! The event queue: one entry per particle (its earliest predicted event), in an indexed 4-ary
//! heap so that a particle's entry can be moved in place when its prediction changes. Keys sit
//! beside the indices so that sifting reads one array, and the four children of a node share a
//! cache line: half the depth of a binary heap for the same number of memory accesses per level.

const ARITY: usize = 4;

#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct EventQueue {
    heap: Vec<(f64, u32)>,
    slot: Vec<u32>,
}

impl EventQueue {
    /// A queue holding particles `0..times.len()` with the given event times.
    pub fn new(times: &[f64]) -> Self {
        let mut queue = Self {
            heap: times
                .iter()
                .enumerate()
                .map(|(i, &t)| (t, i as u32))
                .collect(),
            slot: (0..times.len() as u32).collect(),
        };
        for k in (0..queue.heap.len().div_ceil(ARITY)).rev() {
            queue.sift_down(k);
        }
        queue
    }

    pub fn len(&self) -> usize {
        self.heap.len()
    }

    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }

    /// The earliest event: (time, particle).
    #[inline]
    pub fn peek(&self) -> (f64, usize) {
        let (t, i) = self.heap[0];
        (t, i as usize)
    }

    /// The particle most likely to have the event after the earliest: the earliest child of
    /// the root (exactly the next one unless the current event files an earlier one).
    #[inline]
    pub fn runner_up(&self) -> Option<usize> {
        let end = self.heap.len().min(ARITY + 1);
        let mut best: Option<(f64, u32)> = None;
        for &(t, i) in self.heap.get(1..end)? {
            if best.is_none_or(|(b, _)| t < b) {
                best = Some((t, i));
            }
        }
        best.map(|(_, i)| i as usize)
    }

    pub fn time_of(&self, particle: usize) -> f64 {
        self.heap[self.slot[particle] as usize].0
    }

    /// Changes a particle's event time.
    #[inline]
    pub fn update(&mut self, particle: usize, time: f64) {
        let k = self.slot[particle] as usize;
        let old = self.heap[k].0;
        self.heap[k].0 = time;
        if time < old {
            self.sift_up(k);
        } else {
            self.sift_down(k);
        }
    }

    fn sift_up(&mut self, mut k: usize) {
        let entry = self.heap[k];
        while k > 0 {
            let parent = (k - 1) / ARITY;
            if self.heap[parent].0 <= entry.0 {
                break;
            }
            self.heap[k] = self.heap[parent];
            self.slot[self.heap[k].1 as usize] = k as u32;
            k = parent;
        }
        self.heap[k] = entry;
        self.slot[entry.1 as usize] = k as u32;
    }

    fn sift_down(&mut self, mut k: usize) {
        let n = self.heap.len();
        let entry = self.heap[k];
        loop {
            let first = ARITY * k + 1;
            if first >= n {
                break;
            }
            let mut child = first;
            for c in first + 1..(first + ARITY).min(n) {
                if self.heap[c].0 < self.heap[child].0 {
                    child = c;
                }
            }
            if self.heap[child].0 >= entry.0 {
                break;
            }
            self.heap[k] = self.heap[child];
            self.slot[self.heap[k].1 as usize] = k as u32;
            k = child;
        }
        self.heap[k] = entry;
        self.slot[entry.1 as usize] = k as u32;
    }

    /// Whether this is a valid heap over particles `0..n` (guards against damaged checkpoints).
    pub fn is_consistent(&self, n: usize) -> bool {
        self.heap.len() == n
            && self.slot.len() == n
            && self.heap.iter().enumerate().all(|(k, &(t, i))| {
                (i as usize) < n
                    && self.slot[i as usize] as usize == k
                    && !t.is_nan()
                    && (k == 0 || self.heap[(k - 1) / ARITY].0 <= t)
            })
    }

    pub fn bytes(&self) -> usize {
        self.heap.capacity() * std::mem::size_of::<(f64, u32)>() + self.slot.capacity() * 4
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn pops_in_time_order_under_random_updates() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut times: Vec<f64> = (0..500).map(|_| rng.random::<f64>()).collect();
        let mut queue = EventQueue::new(&times);
        for _ in 0..5000 {
            let i = rng.random_range(0..times.len());
            times[i] = rng.random::<f64>();
            queue.update(i, times[i]);
            let (t, p) = queue.peek();
            let min = times.iter().cloned().fold(f64::INFINITY, f64::min);
            assert_eq!(t, min);
            assert_eq!(times[p], min);
            assert_eq!(queue.time_of(i), times[i]);
        }
    }
}
