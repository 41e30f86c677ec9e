//! Arithmetic on `[f64; D]`, the engine's vector type. Plain arrays keep the core free of any
//! linear-algebra dependency and let the compiler unroll every loop for the dimension at hand.

use std::hint::select_unpredictable;

pub type Vector<const D: usize> = [f64; D];

#[inline(always)]
pub fn dot<const D: usize>(a: &Vector<D>, b: &Vector<D>) -> f64 {
    let mut s = 0.0;
    for k in 0..D {
        s += a[k] * b[k];
    }
    s
}

#[inline(always)]
pub fn sub<const D: usize>(a: &Vector<D>, b: &Vector<D>) -> Vector<D> {
    std::array::from_fn(|k| a[k] - b[k])
}

#[inline(always)]
pub fn norm2<const D: usize>(a: &Vector<D>) -> f64 {
    dot(a, a)
}

/// `a + s b`
#[inline(always)]
pub fn add_scaled<const D: usize>(a: &Vector<D>, s: f64, b: &Vector<D>) -> Vector<D> {
    std::array::from_fn(|k| a[k] + s * b[k])
}

/// The nearest periodic image of a separation whose components lie within (−L, L); positions are
/// kept inside the box, so one conditional shift per axis suffices.
#[inline(always)]
pub fn minimum_image<const D: usize>(mut d: Vector<D>, box_len: f64) -> Vector<D> {
    let half = 0.5 * box_len;
    for x in d.iter_mut() {
        if *x > half {
            *x -= box_len;
        } else if *x < -half {
            *x += box_len;
        }
    }
    d
}

/// [`minimum_image`] without branches, for the separations of a scan that reaches across the
/// box's edge, where which of them wrap is a coin toss. Only there: elsewhere separations
/// seldom wrap, the branches are foreseen, and the branch-free form costs a few percent more.
#[inline(always)]
pub fn minimum_image_unpredictable<const D: usize>(mut d: Vector<D>, box_len: f64) -> Vector<D> {
    let half = 0.5 * box_len;
    for x in d.iter_mut() {
        // x − 0 is x, bit for bit, and x − (0 − L) is x + L: the same numbers as the branches.
        let shift = select_unpredictable(*x > half, box_len, 0.0)
            - select_unpredictable(*x < -half, box_len, 0.0);
        *x -= shift;
    }
    d
}
