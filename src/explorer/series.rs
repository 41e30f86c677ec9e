//! The data behind the live plots: the time series (kept whole for export, thinned in log t for
//! drawing), instantaneous exponents, the CPY power laws and the velocity histogram.

use std::path::Path;

use crate::observe::Row;
use crate::snapshot::Snapshot;

/// Plotted points per decade of t; later samples in a bin replace earlier ones, so a long run
/// costs the plots no more than a short one.
pub const PLOT_POINTS_PER_DECADE: f64 = 40.0;

/// Half-width, in decades of t, of the window that instantaneous exponents are fitted on.
pub const EXPONENT_HALF_WINDOW: f64 = 0.2;

/// The rows of one run.
#[derive(Clone, Debug, Default)]
pub struct History {
    /// The rows on `clump run`'s log-spaced schedule, all of them, for export.
    scheduled: Vec<Row>,
    /// At most one row per log-t bin (the latest), t > 0 only, in time order.
    plotted: Vec<Row>,
}

impl History {
    pub fn clear(&mut self) {
        self.scheduled.clear();
        self.plotted.clear();
    }

    /// Adds a row; rows must come in time order (the worker sends them so).
    pub fn push(&mut self, row: Row, scheduled: bool) {
        if scheduled {
            self.scheduled.push(row);
        }
        if row.t.is_nan() || row.t <= 0.0 {
            return;
        }
        let bin = |t: f64| (t.log10() * PLOT_POINTS_PER_DECADE).floor();
        match self.plotted.last_mut() {
            Some(last) if bin(last.t) == bin(row.t) => *last = row,
            _ => self.plotted.push(row),
        }
    }

    pub fn scheduled(&self) -> &[Row] {
        &self.scheduled
    }

    pub fn plotted(&self) -> &[Row] {
        &self.plotted
    }

    /// The scheduled rows as `timeseries.csv` (the columns of `clump run`).
    pub fn write_csv(&self, path: &Path) -> Result<(), csv::Error> {
        let mut writer = csv::Writer::from_path(path)?;
        for row in &self.scheduled {
            writer.serialize(row)?;
        }
        writer.flush()?;
        Ok(())
    }
}

/// The exponent of the Carnevale–Pomeau–Young scaling, E ~ t^(−θ) and m ~ t^ζ with
/// θ = ζ = 2d/(d + 2).
pub fn cpy_exponent(dim: usize) -> f64 {
    2.0 * dim as f64 / (dim as f64 + 2.0)
}

/// Points (log10 t, log10 y) of the rows with t > 0 and y > 0.
pub fn log_log(rows: &[Row], y: impl Fn(&Row) -> f64) -> Vec<[f64; 2]> {
    rows.iter()
        .filter(|r| r.t > 0.0 && y(r) > 0.0)
        .map(|r| [r.t.log10(), y(r).log10()])
        .collect()
}

/// The local slope d log y / d log t at each point, from a least-squares line through the points
/// within [`EXPONENT_HALF_WINDOW`] decades; points whose window is not full on both sides are
/// left out, because a one-sided slope lags the data.
pub fn local_slopes(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let h = EXPONENT_HALF_WINDOW;
    let (Some(first), Some(last)) = (points.first(), points.last()) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for p in points {
        if p[0] - h < first[0] || p[0] + h > last[0] {
            continue;
        }
        let window: Vec<&[f64; 2]> = points.iter().filter(|q| (q[0] - p[0]).abs() <= h).collect();
        if window.len() < 3 {
            continue;
        }
        let n = window.len() as f64;
        let mx = window.iter().map(|q| q[0]).sum::<f64>() / n;
        let my = window.iter().map(|q| q[1]).sum::<f64>() / n;
        let sxx: f64 = window.iter().map(|q| (q[0] - mx).powi(2)).sum();
        let sxy: f64 = window.iter().map(|q| (q[0] - mx) * (q[1] - my)).sum();
        if sxx > 0.0 {
            out.push([p[0], sxy / sxx]);
        }
    }
    out
}

/// A straight guide of `slope` in log-log through `anchor`, across `x_range` (log10 t).
pub fn guide_line(anchor: [f64; 2], slope: f64, x_range: (f64, f64)) -> Vec<[f64; 2]> {
    let at = |x: f64| [x, anchor[1] + slope * (x - anchor[0])];
    vec![at(x_range.0), at(x_range.1)]
}

/// Velocity components scaled by the thermal speed of their particle, c = v_k √(m / T) with
/// kT = Σ m v² / (d n): in equilibrium each follows the standard normal distribution, whatever
/// the masses (teaching: a gas started with uniform velocities relaxes to it).
#[derive(Clone, Debug, PartialEq)]
pub struct VelocityHistogram {
    /// Bin centres and probability densities.
    pub bins: Vec<[f64; 2]>,
    pub bin_width: f64,
    /// ⟨c⁴⟩ / ⟨c²⟩², 3 for a Gaussian, 1.8 for a uniform distribution.
    pub kurtosis: f64,
}

pub const HISTOGRAM_RANGE: f64 = 4.0;

pub fn velocity_histogram(snapshot: &Snapshot, n_bins: usize) -> Option<VelocityHistogram> {
    let d = snapshot.dim;
    let n = snapshot.len();
    if n == 0 || n_bins == 0 || d == 0 {
        return None;
    }
    let mv2: f64 = (0..n)
        .map(|i| snapshot.masses[i] as f64 * (snapshot.speed(i) as f64).powi(2))
        .sum();
    let kt = mv2 / (d * n) as f64;
    if !(kt > 0.0 && kt.is_finite()) {
        return None;
    }
    let width = 2.0 * HISTOGRAM_RANGE / n_bins as f64;
    let mut counts = vec![0u64; n_bins];
    let (mut c2, mut c4) = (0.0, 0.0);
    for i in 0..n {
        let scale = (snapshot.masses[i] as f64 / kt).sqrt();
        for &v in &snapshot.velocities[i][..d] {
            let c = v as f64 * scale;
            c2 += c * c;
            c4 += c * c * c * c;
            let bin = ((c + HISTOGRAM_RANGE) / width).floor();
            if bin >= 0.0 && (bin as usize) < n_bins {
                counts[bin as usize] += 1;
            }
        }
    }
    let samples = (n * d) as f64;
    let bins = counts
        .iter()
        .enumerate()
        .map(|(k, &c)| {
            let centre = -HISTOGRAM_RANGE + (k as f64 + 0.5) * width;
            [centre, c as f64 / (samples * width)]
        })
        .collect();
    let (c2, c4) = (c2 / samples, c4 / samples);
    Some(VelocityHistogram {
        bins,
        bin_width: width,
        kurtosis: c4 / (c2 * c2),
    })
}

/// The standard normal density: the Maxwell–Boltzmann distribution of one scaled component.
pub fn maxwell_boltzmann(c: f64) -> f64 {
    (-0.5 * c * c).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, e: f64) -> Row {
        Row {
            t,
            collisions: 0,
            n_particles: 1,
            kinetic_energy: e,
            energy_ratio: e,
            temperature: 0.0,
            v_rms: 0.0,
            mean_mass: 1.0,
            virial: 0.0,
        }
    }

    #[test]
    fn plotted_rows_stay_few_however_many_arrive() {
        let mut h = History::default();
        h.push(row(0.0, 1.0), true);
        // A hundred thousand rows over six decades: one per bin survives, the latest.
        for k in 1..=100_000 {
            let t = 10f64.powf(-2.0 + 6.0 * k as f64 / 100_000.0);
            h.push(row(t, 1.0 / t), k % 1000 == 0);
        }
        assert_eq!(h.scheduled().len(), 1 + 100);
        assert!(h.plotted().len() <= (6.0 * PLOT_POINTS_PER_DECADE) as usize + 1);
        assert_eq!(h.plotted().last().unwrap().t, 1e4);
        assert!(h.plotted().windows(2).all(|w| w[0].t < w[1].t));
    }

    #[test]
    fn the_csv_has_the_columns_of_clump_run() {
        let mut h = History::default();
        h.push(row(0.0, 1.0), true);
        h.push(row(0.5, 0.7), false);
        h.push(row(1.0, 0.5), true);
        let path = std::env::temp_dir().join(format!("clump-series-{}.csv", std::process::id()));
        h.write_csv(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(crate::observe::TIMESERIES_HEADER));
        assert_eq!(lines.count(), 2, "the scheduled rows only");
    }

    #[test]
    fn local_slopes_recover_a_power_law() {
        let points: Vec<[f64; 2]> = (0..200)
            .map(|k| {
                let x = -1.0 + k as f64 * 0.02;
                [x, 0.3 - (2.0 / 3.0) * x]
            })
            .collect();
        let slopes = local_slopes(&points);
        assert!(!slopes.is_empty());
        for s in slopes {
            assert!((s[1] + 2.0 / 3.0).abs() < 1e-9);
        }
    }

    #[test]
    fn cpy_exponents() {
        assert!((cpy_exponent(1) - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(cpy_exponent(2), 1.0);
        assert!((cpy_exponent(3) - 1.2).abs() < 1e-12);
    }

    #[test]
    fn a_gaussian_gas_matches_maxwell_boltzmann() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let normal = Normal::new(0.0, 1.7).unwrap();
        let n = 50_000;
        let snapshot = Snapshot {
            time: 0.0,
            dim: 2,
            box_len: 1.0,
            positions: vec![[0.0; 3]; n],
            velocities: (0..n)
                .map(|_| [normal.sample(&mut rng), normal.sample(&mut rng), 0.0])
                .collect(),
            diameters: vec![1.0; n],
            masses: vec![0.5; n],
        };
        let h = velocity_histogram(&snapshot, 40).unwrap();
        assert!((h.kurtosis - 3.0).abs() < 0.1, "kurtosis {}", h.kurtosis);
        let area: f64 = h.bins.iter().map(|b| b[1] * h.bin_width).sum();
        assert!((area - 1.0).abs() < 0.01);
        for b in &h.bins {
            assert!((b[1] - maxwell_boltzmann(b[0])).abs() < 0.02, "{b:?}");
        }
    }
}
