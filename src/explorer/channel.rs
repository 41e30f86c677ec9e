//! A triple buffer: the newest value from one producer thread to one consumer thread.
//!
//! The simulation publishes snapshots as fast as it makes them and must never wait for the
//! window; the window wants only the newest one. Three slots make that possible: the producer
//! owns one (it writes there), the consumer owns one (it reads there), and the third sits in the
//! middle. Publishing swaps the producer's slot with the middle one; taking swaps the consumer's
//! slot with the middle one if something new is there. The swaps are single atomic operations,
//! so neither side ever waits for the other, and a value that nobody took before a newer one
//! arrived is simply dropped.
//!
//! The slots are `Mutex`es only so that the ownership protocol needs no `unsafe`: the atomic
//! index hands each slot to exactly one side at a time, so every lock is uncontended and
//! `try_lock` always succeeds.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Mutex, TryLockError};

/// Set in the middle index when the middle slot holds a value the consumer has not seen.
const FRESH: u8 = 4;
const INDEX: u8 = 3;

struct Shared<T> {
    slots: [Mutex<Option<T>>; 3],
    /// Index of the middle slot, plus [`FRESH`].
    middle: AtomicU8,
}

impl<T> Shared<T> {
    /// The slot that `index` hands to the caller.
    fn with_slot<R>(&self, index: u8, f: impl FnOnce(&mut Option<T>) -> R) -> R {
        let slot = &self.slots[(index & INDEX) as usize];
        let mut guard = match slot.try_lock() {
            Ok(guard) => guard,
            // A panic while a slot was held poisons it; the value inside is still whole.
            Err(TryLockError::Poisoned(poisoned)) => poisoned.into_inner(),
            Err(TryLockError::WouldBlock) => {
                unreachable!("a triple-buffer slot is owned by one side at a time")
            }
        };
        f(&mut guard)
    }
}

/// The producing end; see the [module documentation](self).
pub struct Publisher<T> {
    shared: Arc<Shared<T>>,
    back: u8,
}

/// The consuming end; see the [module documentation](self).
pub struct Subscriber<T> {
    shared: Arc<Shared<T>>,
    front: u8,
}

/// A connected pair: slot 0 is the producer's, 1 the middle, 2 the consumer's.
pub fn triple_buffer<T>() -> (Publisher<T>, Subscriber<T>) {
    let shared = Arc::new(Shared {
        slots: [Mutex::new(None), Mutex::new(None), Mutex::new(None)],
        middle: AtomicU8::new(1),
    });
    (
        Publisher {
            shared: shared.clone(),
            back: 0,
        },
        Subscriber { shared, front: 2 },
    )
}

impl<T> Publisher<T> {
    /// Makes `value` the newest; never waits. A value published earlier and not yet taken is
    /// dropped, here, on the producer's thread.
    pub fn publish(&mut self, value: T) {
        self.shared.with_slot(self.back, |slot| *slot = Some(value));
        let old = self.shared.middle.swap(self.back | FRESH, Ordering::AcqRel);
        self.back = old & INDEX;
        // What was in the middle is now ours: either stale or already taken (then `None`).
        self.shared.with_slot(self.back, |slot| *slot = None);
    }
}

impl<T> Subscriber<T> {
    /// The newest value published since the last call, or `None` if nothing new arrived.
    pub fn take(&mut self) -> Option<T> {
        if self.shared.middle.load(Ordering::Acquire) & FRESH == 0 {
            return None;
        }
        let old = self.shared.middle.swap(self.front, Ordering::AcqRel);
        self.front = old & INDEX;
        self.shared.with_slot(self.front, Option::take)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_before_the_first_publish() {
        let (_p, mut s) = triple_buffer::<u32>();
        assert_eq!(s.take(), None);
    }

    #[test]
    fn the_newest_value_wins_and_is_taken_once() {
        let (mut p, mut s) = triple_buffer();
        for i in 0..10 {
            p.publish(i);
        }
        assert_eq!(s.take(), Some(9));
        assert_eq!(s.take(), None);
        p.publish(10);
        assert_eq!(s.take(), Some(10));
    }

    #[test]
    fn unread_values_are_dropped_by_the_producer() {
        let (mut p, mut s) = triple_buffer();
        let first = Arc::new(());
        p.publish(first.clone());
        p.publish(Arc::new(()));
        p.publish(Arc::new(()));
        assert_eq!(Arc::strong_count(&first), 1, "overwritten values are freed");
        assert!(s.take().is_some());
    }

    #[test]
    fn values_cross_threads_in_order() {
        let (mut p, mut s) = triple_buffer();
        let producer = std::thread::spawn(move || {
            for i in 1..=100_000u64 {
                p.publish(i);
            }
        });
        let mut last = 0;
        while last < 100_000 {
            if let Some(v) = s.take() {
                assert!(v > last, "values never go back in time: {v} after {last}");
                last = v;
            }
        }
        producer.join().unwrap();
    }
}
