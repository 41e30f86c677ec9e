//! The options of the exponent analysis: windows, fit ranges chosen or given, the finite-size
//! end.
use std::str::FromStr;

pub const DEFAULT_WINDOW: f64 = 1.6;
pub const DEFAULT_MIN_PARTICLES: f64 = 100.0;
/// Automatic fit ranges span this factor in the abscissa (E or 1/m), ending at the late end.
pub const DEFAULT_FIT_SPAN: f64 = 10.0;
/// Relative half-width of the band a plateau's local slopes stay in ([`super::ics`]).
pub const DEFAULT_PLATEAU_BAND: f64 = 0.03;
/// A closed interval `lo,hi` given on the command line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
}

impl Interval {
    pub fn contains(&self, v: f64) -> bool {
        v >= self.lo && v <= self.hi
    }
}

impl FromStr for Interval {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let nums: Option<Vec<f64>> = parts.iter().map(|p| p.parse().ok()).collect();
        match nums.as_deref() {
            Some(&[lo, hi]) if lo.is_finite() && hi.is_finite() && lo >= 0.0 && lo < hi => {
                Ok(Self { lo, hi })
            }
            _ => Err(format!(
                "expected two numbers LO,HI with 0 ≤ LO < HI, got '{s}'"
            )),
        }
    }
}

/// How the samples of one exponent fit are chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RangeSelect {
    /// The longest linear range among the candidates (see the module documentation).
    Auto,
    /// All samples whose abscissa (E for θ, 1/m for ζ) lies in the interval.
    Value(Interval),
    /// All samples whose time lies in the interval.
    Time(Interval),
}

#[derive(Debug, Clone)]
pub struct AnalysisOptions {
    /// Overrides the dimension read from `summary.json`.
    pub dim: Option<usize>,
    /// Width of the sliding window as a factor in t (> 1).
    pub window: f64,
    pub theta: RangeSelect,
    pub zeta: RangeSelect,
    /// Automatic ranges end where fewer particles than this remain.
    pub min_particles: f64,
    /// Automatic ranges span at most this factor in E or 1/m, back from their late end.
    pub fit_span: f64,
    /// Relative half-width of the band of a plateau's local slopes ([`super::ics`]).
    pub plateau_band: f64,
    /// Plateaus over these times instead of the automatic ones.
    pub theta_plateau: Option<Interval>,
    pub zeta_plateau: Option<Interval>,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        Self {
            dim: None,
            window: DEFAULT_WINDOW,
            theta: RangeSelect::Auto,
            zeta: RangeSelect::Auto,
            min_particles: DEFAULT_MIN_PARTICLES,
            fit_span: DEFAULT_FIT_SPAN,
            plateau_band: DEFAULT_PLATEAU_BAND,
            theta_plateau: None,
            zeta_plateau: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interval_parsing() {
        assert_eq!(
            "0.01, 0.5".parse::<Interval>(),
            Ok(Interval { lo: 0.01, hi: 0.5 })
        );
        for bad in ["0.5", "0.5,0.1", "-1,2", "a,b", "1,2,3", "0,inf"] {
            assert!(bad.parse::<Interval>().is_err(), "{bad}");
        }
    }
}
