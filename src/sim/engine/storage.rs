//! Per-particle arrays: a value shared by all or one each, and the in-place edits that keep
//! the arrays in step.

use crate::sim::collide::CollisionRule;

/// A value of every particle, mass or diameter. A granular gas never changes them, and mostly
/// starts them equal: one value then serves all, sparing 8 bytes per particle and, at every
/// collision or candidate timed, a read of the partner's; the filter then takes the contact
/// distance of equal spheres as it is, 0.5 (σ + σ) = σ bit for bit. Aggregation, whose merges
/// make them differ, keeps one per particle.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub(super) enum PerParticle {
    Equal(f64),
    Each(Vec<f64>),
}

impl PerParticle {
    pub(super) fn new(values: impl Iterator<Item = f64> + Clone, rule: CollisionRule) -> Self {
        let first = values.clone().next().unwrap_or(1.0);
        if rule != CollisionRule::Merge && values.clone().all(|v| v == first) {
            PerParticle::Equal(first)
        } else {
            PerParticle::Each(values.collect())
        }
    }

    #[inline(always)]
    pub(super) fn of(&self, i: usize) -> f64 {
        match self {
            PerParticle::Equal(value) => *value,
            PerParticle::Each(values) => values[i],
        }
    }

    /// Every particle's value, unless one serves all.
    #[inline(always)]
    pub(super) fn each(&self) -> Option<&[f64]> {
        match self {
            PerParticle::Equal(_) => None,
            PerParticle::Each(values) => Some(values),
        }
    }

    pub(super) fn set(&mut self, i: usize, value: f64) {
        match self {
            PerParticle::Each(values) => values[i] = value,
            PerParticle::Equal(_) => {
                unreachable!("only merges change a particle's value, and merging keeps each")
            }
        }
    }

    /// Whether this can be a value of `n` particles under `rule`.
    pub(super) fn fits(&self, n: usize, rule: CollisionRule) -> bool {
        match self {
            PerParticle::Equal(value) => {
                rule != CollisionRule::Merge && *value > 0.0 && value.is_finite()
            }
            PerParticle::Each(values) => values.len() == n,
        }
    }

    pub(super) fn swap(&mut self, i: usize, j: usize) {
        if let PerParticle::Each(values) = self {
            values.swap(i, j);
        }
    }

    pub(super) fn keep_alive(&mut self, alive: &[bool]) {
        if let PerParticle::Each(values) = self {
            keep_alive(values, alive);
        }
    }

    pub(super) fn shorten(&mut self, len: usize) {
        if let PerParticle::Each(values) = self {
            shorten(values, len);
        }
    }

    pub(super) fn bytes(&self) -> usize {
        match self {
            PerParticle::Equal(_) => 0,
            PerParticle::Each(values) => values.capacity() * 8,
        }
    }
}

/// Drops the elements of merged particles, keeping the order of the others (their room is
/// left to [`free_unused_room`]).
pub(super) fn keep_alive<T>(items: &mut Vec<T>, alive: &[bool]) {
    let mut index = 0;
    items.retain(|_| {
        index += 1;
        alive[index - 1]
    });
}

pub(super) fn shorten<T>(items: &mut Vec<T>, len: usize) {
    items.truncate(len);
    free_unused_room(items);
}

/// Frees an array's room once three quarters of it are unused. A shrink copies the array (the
/// allocator cannot shrink a line-aligned block in place), and a copy of half the particles
/// beside the whole array made the peak memory of aggregation (2D, N = 10⁵: 202 bytes per
/// particle, against 168 with this).
pub(super) fn free_unused_room<T>(items: &mut Vec<T>) {
    if items.len() <= items.capacity() / 4 {
        items.shrink_to_fit();
    }
}

/// Moves the element at each index `i` to `destination[i]` by swaps, `swap(i, j)` exchanging
/// elements `i` and `j` of every array concerned; `destination` must be a permutation, and is
/// left as the identity. Each swap puts one element in its final place.
pub(super) fn permute(destination: &mut [u32], mut swap: impl FnMut(usize, usize)) {
    for i in 0..destination.len() {
        loop {
            let j = destination[i] as usize;
            if j == i {
                break;
            }
            swap(i, j);
            destination.swap(i, j);
        }
    }
}
