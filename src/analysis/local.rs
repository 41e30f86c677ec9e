//! The ensemble mean and its leave-one-run-out means with their instantaneous exponents and
//! pointwise errors: what the extrapolation ([`super::exponents`]) and the plateaus
//! ([`super::ics`]) both start from.
use std::f64::consts::PI;

use super::AnalysisError;
use super::ensemble::Ensemble;
use super::fit::{LineFit, sliding_fits};
use super::options::AnalysisOptions;

/// Upper end of the linear θ_i(E) regime found in the paper (Sec. IV A).
pub(super) const THETA_MAX_ENERGY: f64 = 0.5;
/// ζ candidates need the mass at least doubled, the counterpart of E ≤ E(0)/2.
pub(super) const ZETA_MIN_MASS_FACTOR: f64 = 2.0;
/// Pointwise errors of θ_i and ζ_i are floored here, so that nearly noiseless data are not cut
/// by the window's own O(h²) bias.
pub(super) const SIGMA_FLOOR: f64 = 5e-4;
/// Sliding-window results for one sample (the full ensemble or a jackknife sample).
#[derive(Debug, Clone)]
pub struct Local {
    pub theta_i: Vec<f64>,
    pub zeta_i: Vec<f64>,
    pub z_i: Vec<f64>,
    theta_fit_err: Vec<f64>,
    zeta_fit_err: Vec<f64>,
}

pub(super) struct Series {
    pub(super) t: Vec<f64>,
    pub(super) e: Vec<f64>,
    pub(super) m: Vec<f64>,
    pub(super) v: Vec<f64>,
}

/// The ensemble mean and its leave-one-run-out means on the samples all of them can take the
/// logarithms of, with their instantaneous exponents and the pointwise errors of those: what
/// both the extrapolation and the plateau analysis ([`super::ics`]) start from.
pub(super) struct Prepared {
    pub(super) dim: usize,
    /// The ensemble's sample indices kept.
    pub(super) rows: Vec<usize>,
    pub(super) full: Series,
    pub(super) local: Local,
    pub(super) jack: Vec<Series>,
    pub(super) jack_local: Vec<Local>,
    pub(super) theta_i_err: Vec<f64>,
    pub(super) zeta_i_err: Vec<f64>,
    /// Pointwise errors averaged over one window and floored.
    pub(super) sigma_theta: Vec<f64>,
    pub(super) sigma_zeta: Vec<f64>,
    pub(super) n_particles: Vec<f64>,
    pub(super) m0: f64,
    pub(super) window_points: usize,
    pub(super) notes: Vec<String>,
}

impl Prepared {
    pub(super) fn new(ens: &Ensemble, opts: &AnalysisOptions) -> Result<Self, AnalysisError> {
        let dim = match (opts.dim, ens.dim) {
            (Some(d), _) | (None, Some(d)) => d,
            (None, None) => {
                return Err(AnalysisError::Input(format!(
                    "{} has no config.dim in summary.json; give the dimension with --dim 1, 2 or 3",
                    ens.run_dirs[0].display()
                )));
            }
        };
        if !(1..=3).contains(&dim) {
            return Err(AnalysisError::Input(format!(
                "the dimension must be 1, 2 or 3 (--dim or config.dim), got {dim}"
            )));
        }
        if !(opts.window > 1.0 && opts.window.is_finite()) {
            return Err(AnalysisError::Input(format!(
                "--window must be a factor in t greater than 1, got {}",
                opts.window
            )));
        }
        if opts.min_particles.is_nan() || opts.min_particles < 0.0 {
            return Err(AnalysisError::Input(format!(
                "--min-particles must be a non-negative number, got {}",
                opts.min_particles
            )));
        }
        if !(opts.plateau_band > 0.0 && opts.plateau_band < 0.5) {
            return Err(AnalysisError::Input(format!(
                "--plateau-band must be a relative half-width between 0 and 0.5, got {}",
                opts.plateau_band
            )));
        }
        if opts.fit_span.is_nan() || opts.fit_span <= 1.0 {
            return Err(AnalysisError::Input(format!(
                "--fit-span must be a factor greater than 1, got {}",
                opts.fit_span
            )));
        }
        let k = ens.num_runs();
        let half = 0.5 * opts.window.ln();
        let mut notes = ens.notes.clone();
        if let (Some(given), Some(found)) = (opts.dim, ens.dim)
            && given != found
        {
            notes.push(format!(
                "--dim {given} overrides config.dim = {found} of the runs' summary.json"
            ));
        }

        let col = |name: &str| {
            ens.column_index(name)
                .expect("required column checked on load")
        };
        let cols = [
            col("t"),
            col("energy_ratio"),
            col("mean_mass"),
            col("v_rms"),
        ];
        let n_col = col("n_particles");
        let full = ens.mean.clone();
        let jack: Vec<Vec<Vec<f64>>> = if k >= 2 {
            (0..k).map(|j| ens.mean_excluding(Some(j))).collect()
        } else {
            Vec::new()
        };

        // A sample enters only if every jackknife sample can take the logarithm of its time
        // and energy too. A mass or v_rms that is not positive (a gas sample without a
        // cluster) is NaN there: it leaves the windows of ζ_i and z_i undefined but keeps θ_i.
        let positive = |v: f64| v > 0.0 && v.is_finite();
        let rows: Vec<usize> = (0..ens.num_samples())
            .filter(|&i| {
                std::iter::once(&full)
                    .chain(&jack)
                    .all(|s| positive(s[cols[0]][i]) && positive(s[cols[1]][i]))
            })
            .collect();
        if rows.len() < 3 {
            return Err(AnalysisError::Input(format!(
                "{}: fewer than three samples have t > 0 and a positive energy_ratio",
                ens.run_dirs[0].display()
            )));
        }
        let series = |s: &[Vec<f64>]| {
            let pick = |c: usize| rows.iter().map(|&i| s[c][i]).collect::<Vec<f64>>();
            let pick_positive = |c: usize| {
                rows.iter()
                    .map(|&i| if positive(s[c][i]) { s[c][i] } else { f64::NAN })
                    .collect::<Vec<f64>>()
            };
            Series {
                t: pick(cols[0]),
                e: pick(cols[1]),
                m: pick_positive(cols[2]),
                v: pick_positive(cols[3]),
            }
        };
        let s_full = series(&full);
        let local = local_exponents(&s_full, half);
        if local.theta_i.iter().all(|v| v.is_nan()) {
            return Err(AnalysisError::Input(format!(
                "--window {} leaves no complete window with three samples in t = {}..{}; use a wider window or longer runs",
                opts.window,
                s_full.t[0],
                s_full.t[s_full.t.len() - 1]
            )));
        }
        let jack_series: Vec<Series> = jack.iter().map(|s| series(s)).collect();
        let jack_local: Vec<Local> = jack_series
            .iter()
            .map(|s| local_exponents(s, half))
            .collect();

        let u: Vec<f64> = s_full.t.iter().map(|t| t.ln()).collect();
        let (theta_i_err, zeta_i_err) = if k >= 2 {
            (
                jackknife_pointwise(&jack_local, |l| &l.theta_i),
                jackknife_pointwise(&jack_local, |l| &l.zeta_i),
            )
        } else {
            (local.theta_fit_err.clone(), local.zeta_fit_err.clone())
        };
        let sigma_theta = smoothed_sigma(&u, &theta_i_err, half);
        let sigma_zeta = smoothed_sigma(&u, &zeta_i_err, half);

        let n_particles: Vec<f64> = rows.iter().map(|&i| full[n_col][i]).collect();
        let m0 = initial_mass(ens, cols[0], cols[2], dim);
        let window_points = points_per_window(&u, half);
        Ok(Self {
            dim,
            rows,
            full: s_full,
            local,
            jack: jack_series,
            jack_local,
            theta_i_err,
            zeta_i_err,
            sigma_theta,
            sigma_zeta,
            n_particles,
            m0,
            window_points,
            notes,
        })
    }
}

fn local_exponents(s: &Series, half: f64) -> Local {
    let u: Vec<f64> = s.t.iter().map(|t| t.ln()).collect();
    let le: Vec<f64> = s.e.iter().map(|v| v.ln()).collect();
    let lm: Vec<f64> = s.m.iter().map(|v| v.ln()).collect();
    let lv: Vec<f64> = s.v.iter().map(|v| v.ln()).collect();
    let fe = sliding_fits(&u, &u, &le, half);
    let fm = sliding_fits(&u, &u, &lm, half);
    let fv = sliding_fits(&u, &lm, &lv, half);
    let map = |fits: &[Option<LineFit>], f: fn(&LineFit) -> f64| -> Vec<f64> {
        fits.iter()
            .map(|fit| fit.as_ref().map_or(f64::NAN, f))
            .collect()
    };
    Local {
        theta_i: map(&fe, |f| -f.slope),
        zeta_i: map(&fm, |f| f.slope),
        z_i: map(&fv, |f| -f.slope),
        theta_fit_err: map(&fe, |f| f.slope_err),
        zeta_fit_err: map(&fm, |f| f.slope_err),
    }
}

pub(crate) fn jackknife_error(xs: &[f64]) -> f64 {
    let k = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / k;
    ((k - 1.0) / k * xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>()).sqrt()
}

fn jackknife_pointwise(samples: &[Local], get: impl Fn(&Local) -> &Vec<f64>) -> Vec<f64> {
    let n = get(&samples[0]).len();
    (0..n)
        .map(|i| {
            let xs: Vec<f64> = samples.iter().map(|s| get(s)[i]).collect();
            jackknife_error(&xs)
        })
        .collect()
}

/// Averages the pointwise variances over one window (a few runs give noisy single values)
/// and applies the floor.
fn smoothed_sigma(u: &[f64], sigma: &[f64], half: f64) -> Vec<f64> {
    (0..u.len())
        .map(|k| {
            if sigma[k].is_nan() {
                return f64::NAN;
            }
            let (sum, n) = (0..u.len())
                .filter(|&j| (u[j] - u[k]).abs() <= half && sigma[j].is_finite())
                .fold((0.0, 0usize), |(s, n), j| (s + sigma[j] * sigma[j], n + 1));
            (sum / n as f64).sqrt().max(SIGMA_FLOOR)
        })
        .collect()
}

fn points_per_window(u: &[f64], half: f64) -> usize {
    let mid = u[u.len() / 2];
    u.iter()
        .filter(|&&v| (v - mid).abs() <= half + 1e-9)
        .count()
}

/// The mass at t = 0 when the series has that sample, else the mass of one initial particle
/// (the volume of a unit-diameter sphere: 1, π/4, π/6).
fn initial_mass(ens: &Ensemble, t_col: usize, m_col: usize, dim: usize) -> f64 {
    let (t0, m_first) = (ens.mean[t_col][0], ens.mean[m_col][0]);
    if t0 == 0.0 && m_first > 0.0 && m_first.is_finite() {
        m_first
    } else {
        [1.0, PI / 4.0, PI / 6.0][dim - 1]
    }
}
