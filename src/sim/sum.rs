//! Sums of very many small terms.

/// A running sum kept exact to the rounding of its last term (Neumaier's compensated
/// summation). The energy a granular gas loses is booked collision by collision: late in a run,
/// inside clusters, a collision loses less than half the last bit of a sum of the order of
/// E(0), and a plain sum drops it: over the 4.4·10⁸ collisions to t = 2·10⁴ of one 2D run of
/// Fig. 11 at the paper's scale (seed 9) a plain sum falls 1.1·10⁻⁹ of E(0) short of the
/// energy actually lost, past the watchdog's bound; this one stays within a few bits of E(0).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CompensatedSum {
    sum: f64,
    /// What the rounding of `sum` has dropped so far.
    compensation: f64,
}

impl CompensatedSum {
    #[inline(always)]
    pub fn add(&mut self, x: f64) {
        let t = self.sum + x;
        self.compensation += if self.sum.abs() >= x.abs() {
            (self.sum - t) + x
        } else {
            (x - t) + self.sum
        };
        self.sum = t;
    }

    pub fn value(&self) -> f64 {
        self.sum + self.compensation
    }
}

#[cfg(test)]
mod tests {
    use super::CompensatedSum;

    /// Terms below half the last bit of the sum are kept, where a plain sum drops every one.
    #[test]
    fn terms_below_the_sums_last_bit_are_kept() {
        let mut plain = 1.0e5;
        let mut kept = CompensatedSum::default();
        kept.add(1.0e5);
        let tiny = 1.0e-12;
        for _ in 0..1_000_000 {
            plain += tiny;
            kept.add(tiny);
        }
        assert_eq!(
            plain, 1.0e5,
            "a plain sum drops terms under half its last bit"
        );
        let exact = 1.0e5 + 1.0e-6;
        assert!((kept.value() - exact).abs() <= 2.0 * f64::EPSILON * exact);
    }
}
