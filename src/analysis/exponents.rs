//! Instantaneous exponents and their extrapolation (Huse's method, as used in the paper).
//!
//! From the ensemble mean we compute, on a sliding window of a fixed factor in t,
//! θ_i = −d ln E/d ln t, ζ_i = d ln m/d ln t and z_i = −d ln v_rms/d ln m. The asymptotic
//! exponents are the intercepts of straight lines θ_i = θ − A·E and ζ_i = ζ − C/m, and
//! z is the slope of ln v_rms against ln m over the ζ fit range.
//!
//! **Automatic fit ranges.** Candidates for the θ fit are samples with E ≤ 0.5 (the paper finds
//! θ_i linear in E there and bent above) and for the ζ fit samples with m ≥ 2 m(0) (the same
//! "one halving/doubling" criterion for the mass). Both also need at least `min_particles`
//! particles (clusters) on average: with fewer, the averages are dominated by a handful of
//! clusters and finite-size effects take over (for the dense 2D BAM, ζ_i against 1/m of
//! N = 5·10⁴ and 2·10⁵ agree down to about 100 clusters of the smaller system). The range then
//! goes through two steps, both measured in jackknife errors over the runs:
//!
//! 1. `trim_to_linear`: from the longest run of candidates, samples are dropped at one end
//!    at a time until a straight line describes the rest (no significant deviation of either
//!    end's window of samples, no significant curvature). The line is the leading term of an
//!    expansion about E, 1/m = 0, so the early end is the one cut, unless the late end is the
//!    larger significant deviation (a late bend in a system whose particle number does not
//!    fall, e.g. a granular gas).
//! 2. `choose_start`, for ζ: the expansion's higher orders are smallest nearest 1/m = 0, and
//!    at high φ ζ_i bends up there (the bend sits at the same 1/m ≈ 0.05 for N = 5·10⁴ and
//!    2·10⁵: it is the approach to scaling, not finite size), too little to be significant
//!    against the noise of the late samples but enough to read ζ low by a few standard errors
//!    from the whole straight range. The start is the one with the smallest estimated mean
//!    squared error: statistical variance plus the squared bias estimated from the shift of
//!    the intercept against the last factor `fit_span` in 1/m. θ keeps the whole straight range:
//!    θ_i is linear in E down to the finite-size end in every system we ran (the intercept of
//!    its last decade agrees with the whole range's within errors for N = 1.25·10⁴ to 2·10⁵).
//!
//! **Errors.** With K ≥ 2 runs every number is recomputed K times with one run left out
//! (same fit samples each time) and its jackknife standard error
//! √((K−1)/K · Σ_j (x_j − x̄)²) is reported. The jackknife sees the true run-to-run
//! fluctuations, including the strong correlations between neighbouring θ_i that share window
//! samples, which the least-squares standard error ignores. With one run only the
//! least-squares errors are available; they underestimate the uncertainty and the report says
//! so. The choice of range is a separate, systematic uncertainty, measured from the data:
//! `theta_sys` and `zeta_sys` are the largest shift of the intercept when one window's worth of
//! samples is dropped from either end, and for an automatic ζ range at least the shift from
//! the chosen range to the whole straight range and to the asymptotic range. They contain the statistical noise of the ranges compared, so they are upper
//! estimates; the report quotes them separately, and the total error of a number is the
//! quadrature sum of both (`hyperscaling_sum_sys` for the sum).
use std::f64::consts::PI;
use std::str::FromStr;

use serde::Serialize;

use super::AnalysisError;
use super::ensemble::Ensemble;
use super::fit::{LineFit, fit_line, fit_parabola, levenberg_marquardt, sliding_fits};
use super::ics::IcsExponents;
use super::sensitivity::Sensitivity;

pub const DEFAULT_WINDOW: f64 = 1.6;
pub const DEFAULT_MIN_PARTICLES: f64 = 100.0;
/// Automatic fit ranges span this factor in the abscissa (E or 1/m), ending at the late end.
pub const DEFAULT_FIT_SPAN: f64 = 10.0;
/// Upper end of the linear θ_i(E) regime found in the paper (Sec. IV A).
pub(super) const THETA_MAX_ENERGY: f64 = 0.5;
/// ζ candidates need the mass at least doubled, the counterpart of E ≤ E(0)/2.
pub(super) const ZETA_MIN_MASS_FACTOR: f64 = 2.0;
/// Pointwise errors of θ_i and ζ_i are floored here, so that nearly noiseless data are not cut
/// by the window's own O(h²) bias.
const SIGMA_FLOOR: f64 = 5e-4;
/// The shortest fit range allowed, in window widths, and in samples at least.
const MIN_RANGE_WINDOWS: usize = 2;
const MIN_RANGE_POINTS: usize = 12;

/// A closed interval `lo,hi` given on the command line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
}

impl Interval {
    fn contains(&self, v: f64) -> bool {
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
            plateau_band: super::ics::DEFAULT_PLATEAU_BAND,
            theta_plateau: None,
            zeta_plateau: None,
        }
    }
}

/// The samples of one fit and how they were chosen.
#[derive(Debug, Clone, Serialize)]
pub struct FitRange {
    /// "automatic", or the flag that set it.
    pub selection: String,
    /// The abscissa of the fit: "E" or "1/m".
    pub variable: String,
    pub min: f64,
    pub max: f64,
    pub t_min: f64,
    pub t_max: f64,
    pub points: usize,
    /// χ²/dof of the straight line in units of the pointwise errors of the exponent.
    pub chi2_per_dof: f64,
    /// Automatic ranges: the far end (largest E or 1/m) of the longest range on which the data
    /// are straight, and of the last `fit_span` of it; the range chosen starts between them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub linear_max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub asymptotic_max: Option<f64>,
}

/// E = (θ/A)/(1 + a0 t^θ) fitted to ln E over the θ fit range.
#[derive(Debug, Clone, Serialize)]
pub struct EnergyFit {
    pub theta: f64,
    #[serde(rename = "A")]
    pub a: f64,
    pub a0: f64,
    /// rms of ln(E/fit) over the fit range.
    pub rms_log_residual: f64,
    /// rms of ln(E/fit) from the first sample to the end of the fit range.
    pub rms_log_residual_to_fit_end: f64,
}

impl EnergyFit {
    /// The fitted form and its parameters, as figure legends show it.
    pub fn legend(&self) -> String {
        format!(
            "E = (θ/A)/(1 + a₀tᶿ): θ = {:.3}, A = {:.3}, a₀ = {:.3}",
            self.theta, self.a, self.a0
        )
    }
}

/// m = m0 + B0 t^ζ fitted to ln m over the ζ fit range.
#[derive(Debug, Clone, Serialize)]
pub struct MassFit {
    pub m0: f64,
    pub zeta: f64,
    #[serde(rename = "B0")]
    pub b0: f64,
    pub rms_log_residual: f64,
    pub rms_log_residual_to_fit_end: f64,
}

impl MassFit {
    /// The fitted form and its parameters, as figure legends show it.
    pub fn legend(&self) -> String {
        format!(
            "m = m₀ + B₀t^ζ: m₀ = {:.4}, ζ = {:.3}, B₀ = {:.3}",
            self.m0, self.zeta, self.b0
        )
    }
}

/// Everything `exponents.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct ExponentReport {
    pub version: String,
    pub dim: usize,
    pub model: Option<String>,
    pub runs: usize,
    pub run_dirs: Vec<String>,
    pub window_factor: f64,
    pub min_particles: f64,
    pub error_method: String,
    pub theta: f64,
    pub theta_err: f64,
    /// Range systematic: the largest change of θ when a window's worth of samples is dropped
    /// from either end of the fit range. Not included in `theta_err`.
    pub theta_sys: f64,
    #[serde(rename = "A")]
    pub a: f64,
    #[serde(rename = "A_err")]
    pub a_err: f64,
    pub zeta: f64,
    pub zeta_err: f64,
    /// Range systematic of ζ, as for θ.
    pub zeta_sys: f64,
    /// Slope C of ζ_i = ζ − C/m.
    pub zeta_slope: f64,
    pub zeta_slope_err: f64,
    pub z: f64,
    pub z_err: f64,
    /// c of the fit v_rms = c·m^(−z).
    pub v_rms_prefactor: f64,
    /// ζ = d/(1 + d z), the paper's Eq. (10).
    pub zeta_from_z: f64,
    pub zeta_from_z_err: f64,
    /// 2ζ + dθ, which hyperscaling sets to 2d.
    pub hyperscaling_sum: f64,
    pub hyperscaling_sum_err: f64,
    /// Range systematic of the sum, √(4 ζ_sys² + d² θ_sys²) (the two ranges are chosen apart).
    pub hyperscaling_sum_sys: f64,
    pub hyperscaling_target: f64,
    /// The CPY value 2d/(d + 2) of θ and ζ.
    pub cpy: f64,
    /// Initial mass used in m = m0 + B0 t^ζ.
    pub m0: f64,
    pub theta_range: FitRange,
    pub zeta_range: FitRange,
    /// z is fitted over the samples of the ζ range.
    pub z_range: FitRange,
    pub energy_fit: Option<EnergyFit>,
    pub energy_fit_free: Option<EnergyFit>,
    pub mass_fit: Option<MassFit>,
    pub notes: Vec<String>,
    /// The plateau (ICS) exponents and the cooling's landmarks.
    #[serde(flatten)]
    pub ics: IcsExponents,
    /// How ζ moves with the cluster definition (granular gas runs with `clusters.csv`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensitivity: Option<Sensitivity>,
}

/// The ensemble-mean curves and their instantaneous exponents, on the samples with t > 0 and
/// positive E, m and v_rms. Undefined values (window incomplete) are NaN.
#[derive(Debug, Clone)]
pub struct Curves {
    pub t: Vec<f64>,
    pub energy: Vec<f64>,
    pub energy_err: Vec<f64>,
    pub mass: Vec<f64>,
    pub mass_err: Vec<f64>,
    pub v_rms: Vec<f64>,
    pub n_particles: Vec<f64>,
    pub local: Local,
    /// Pointwise standard errors of θ_i and ζ_i (jackknife, or window fit with one run).
    pub theta_i_err: Vec<f64>,
    pub zeta_i_err: Vec<f64>,
    pub theta_rows: Vec<usize>,
    pub zeta_rows: Vec<usize>,
}

/// Sliding-window results for one sample (the full ensemble or a jackknife sample).
#[derive(Debug, Clone)]
pub struct Local {
    pub theta_i: Vec<f64>,
    pub zeta_i: Vec<f64>,
    pub z_i: Vec<f64>,
    theta_fit_err: Vec<f64>,
    zeta_fit_err: Vec<f64>,
}

/// The analysis result: the report and the curves behind it.
#[derive(Debug, Clone)]
pub struct Analysis {
    pub report: ExponentReport,
    pub curves: Curves,
}

pub(super) struct Series {
    pub(super) t: Vec<f64>,
    pub(super) e: Vec<f64>,
    pub(super) m: Vec<f64>,
    pub(super) v: Vec<f64>,
}

/// The fitted numbers of one sample.
#[derive(Debug, Clone, Copy)]
struct Estimate {
    theta: LineFit,
    zeta: LineFit,
    velocity: LineFit,
}

impl Estimate {
    /// θ, A, ζ, C, z, ζ(z), 2ζ + dθ: the quantities that get jackknife errors.
    fn values(&self, dim: f64) -> [f64; 7] {
        let (theta, zeta, z) = (
            self.theta.intercept,
            self.zeta.intercept,
            -self.velocity.slope,
        );
        [
            theta,
            -self.theta.slope,
            zeta,
            -self.zeta.slope,
            z,
            dim / (1.0 + dim * z),
            2.0 * zeta + dim * theta,
        ]
    }

    /// Least-squares errors of [`Self::values`], for a single run. The sum combines θ and ζ
    /// errors as if independent.
    fn fit_errors(&self, dim: f64) -> [f64; 7] {
        let z = -self.velocity.slope;
        [
            self.theta.intercept_err,
            self.theta.slope_err,
            self.zeta.intercept_err,
            self.zeta.slope_err,
            self.velocity.slope_err,
            dim * dim / (1.0 + dim * z).powi(2) * self.velocity.slope_err,
            (4.0 * self.zeta.intercept_err.powi(2) + (dim * self.theta.intercept_err).powi(2))
                .sqrt(),
        ]
    }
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

/// Runs the whole exponent analysis on an ensemble.
pub fn analyze(ens: &Ensemble, opts: &AnalysisOptions) -> Result<Analysis, AnalysisError> {
    let prepared = Prepared::new(ens, opts)?;
    let ics = super::ics::IcsExponents::of(&prepared, ens, opts);
    let Prepared {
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
        mut notes,
    } = prepared;
    let dimf = dim as f64;
    let k = ens.num_runs();
    let min_points = MIN_RANGE_POINTS.max(MIN_RANGE_WINDOWS * window_points);
    let inv_m: Vec<f64> = s_full.m.iter().map(|m| 1.0 / m).collect();
    let jack_inv_m: Vec<Vec<f64>> = jack_series
        .iter()
        .map(|s| s.m.iter().map(|m| 1.0 / m).collect())
        .collect();
    let jack_theta: Vec<Points> = jack_series
        .iter()
        .zip(&jack_local)
        .map(|(s, l)| Points {
            x: &s.e,
            y: &l.theta_i,
        })
        .collect();
    let jack_zeta: Vec<Points> = jack_inv_m
        .iter()
        .zip(&jack_local)
        .map(|(x, l)| Points { x, y: &l.zeta_i })
        .collect();

    let theta_sel = select_range(
        &RangeSpec {
            name: "θ",
            flags: ("--theta-range", "--theta-time"),
            variable: "E",
            select: opts.theta,
            candidate: &|i| s_full.e[i] <= THETA_MAX_ENERGY && n_particles[i] >= opts.min_particles,
            auto_rule: format!(
                "E ≤ {THETA_MAX_ENERGY} and n_particles ≥ {}",
                opts.min_particles
            ),
            towards_asymptote: false,
        },
        &s_full.t,
        &s_full.e,
        &local.theta_i,
        &jack_theta,
        &sigma_theta,
        (min_points, window_points, opts.fit_span),
        &mut notes,
    )?;
    let zeta_sel = select_range(
        &RangeSpec {
            name: "ζ",
            flags: ("--zeta-range", "--zeta-time"),
            variable: "1/m",
            select: opts.zeta,
            candidate: &|i| {
                s_full.m[i] >= ZETA_MIN_MASS_FACTOR * m0 && n_particles[i] >= opts.min_particles
            },
            auto_rule: format!(
                "m ≥ {ZETA_MIN_MASS_FACTOR}·m0 = {} and n_particles ≥ {}",
                ZETA_MIN_MASS_FACTOR * m0,
                opts.min_particles
            ),
            towards_asymptote: true,
        },
        &s_full.t,
        &inv_m,
        &local.zeta_i,
        &jack_zeta,
        &sigma_zeta,
        (min_points, window_points, opts.fit_span),
        &mut notes,
    )?;
    let (theta_rows, theta_range, theta_auto_sys) = theta_sel;
    let (zeta_rows, zeta_range, zeta_auto_sys) = zeta_sel;

    let estimate_of = |s: &Series, l: &Local| estimate(s, l, &theta_rows, &zeta_rows);
    let estimate_of_rows = |t: &[usize], z: &[usize]| estimate(&s_full, &local, t, z);
    let est = estimate_of(&s_full, &local).ok_or_else(|| {
        AnalysisError::Input("the fit samples have no spread in E, 1/m or m to fit a line".into())
    })?;
    let values = est.values(dimf);
    let (errors, error_method) = if k >= 2 {
        let samples: Option<Vec<[f64; 7]>> = jack_series
            .iter()
            .zip(&jack_local)
            .map(|(s, l)| estimate_of(s, l).map(|e| e.values(dimf)))
            .collect();
        let samples = samples.ok_or_else(|| {
            AnalysisError::Input(
                "a leave-one-run-out sample has no spread in its fit samples".into(),
            )
        })?;
        let mut errs = [0.0; 7];
        for (q, err) in errs.iter_mut().enumerate() {
            let xs: Vec<f64> = samples.iter().map(|s| s[q]).collect();
            *err = jackknife_error(&xs);
        }
        (
            errs,
            format!(
                "jackknife over the {k} runs (leave one run out, same fit samples), \
                 standard errors"
            ),
        )
    } else {
        notes.push(
            "a single run: errors are least-squares standard errors of the fits, which treat \
             neighbouring instantaneous exponents as independent and so underestimate the \
             uncertainty; analyse several runs for jackknife errors"
                .into(),
        );
        (
            est.fit_errors(dimf),
            "least-squares standard errors of the fits (one run)".into(),
        )
    };
    if ens.model.as_deref() == Some("ggm") {
        notes.push(
            "GGM: the hyperscaling relation 2ζ + dθ = 2d belongs to the BAM; the paper finds \
             that the granular gas does not obey it for d > 1"
                .into(),
        );
    }

    let (theta, a, zeta) = (values[0], values[1], values[2]);
    let energy_fit = fit_energy_fixed(&s_full, &theta_rows, theta, a);
    if energy_fit.is_none() {
        notes.push(format!(
            "E = (θ/A)/(1 + a0 t^θ) could not be fitted with θ = {theta}, A = {a}"
        ));
    }
    let energy_fit_free = energy_fit
        .as_ref()
        .and_then(|f| fit_energy_free(&s_full, &theta_rows, f));
    let mass_fit = fit_mass(&s_full, &zeta_rows, m0, zeta);

    let theta_sys = theta_auto_sys.unwrap_or_else(|| {
        range_systematic(&theta_rows, window_points, |rows| {
            estimate_of_rows(rows, &zeta_rows).map(|e| e.theta.intercept)
        })
    });
    // For an automatic ζ range, the larger of its shift to the straight and the asymptotic
    // ranges and the drop-a-window shift (either can come out small by chance).
    let zeta_sys = range_systematic(&zeta_rows, window_points, |rows| {
        estimate_of_rows(&theta_rows, rows).map(|e| e.zeta.intercept)
    })
    .max(zeta_auto_sys.unwrap_or(0.0));
    let z_range = FitRange {
        variable: "m".into(),
        min: zeta_rows
            .iter()
            .map(|&i| s_full.m[i])
            .fold(f64::INFINITY, f64::min),
        max: zeta_rows.iter().map(|&i| s_full.m[i]).fold(0.0, f64::max),
        chi2_per_dof: f64::NAN,
        ..zeta_range.clone()
    };
    let report = ExponentReport {
        version: env!("CARGO_PKG_VERSION").into(),
        dim,
        model: ens.model.clone(),
        runs: k,
        run_dirs: ens
            .run_dirs
            .iter()
            .map(|p| p.display().to_string())
            .collect(),
        window_factor: opts.window,
        min_particles: opts.min_particles,
        error_method,
        theta,
        theta_err: errors[0],
        theta_sys,
        a,
        a_err: errors[1],
        zeta,
        zeta_err: errors[2],
        zeta_sys,
        zeta_slope: values[3],
        zeta_slope_err: errors[3],
        z: values[4],
        z_err: errors[4],
        v_rms_prefactor: est.velocity.intercept.exp(),
        zeta_from_z: values[5],
        zeta_from_z_err: errors[5],
        hyperscaling_sum: values[6],
        hyperscaling_sum_err: errors[6],
        hyperscaling_sum_sys: (4.0 * zeta_sys * zeta_sys + dimf * dimf * theta_sys * theta_sys)
            .sqrt(),
        hyperscaling_target: 2.0 * dimf,
        cpy: 2.0 * dimf / (dimf + 2.0),
        m0,
        theta_range,
        zeta_range,
        z_range,
        energy_fit,
        energy_fit_free,
        mass_fit,
        notes,
        ics,
        sensitivity: None,
    };

    let err_of = |name: &str| {
        let e = ens.std_error(ens.column_index(name).expect("required column"));
        rows.iter().map(|&i| e[i]).collect::<Vec<f64>>()
    };
    let curves = Curves {
        energy_err: err_of("energy_ratio"),
        mass_err: err_of("mean_mass"),
        t: s_full.t,
        energy: s_full.e,
        mass: s_full.m,
        v_rms: s_full.v,
        n_particles,
        local,
        theta_i_err,
        zeta_i_err,
        theta_rows,
        zeta_rows,
    };
    Ok(Analysis { report, curves })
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

/// How much an intercept moves when the first or the last `window` rows are left out.
fn range_systematic(
    rows: &[usize],
    window: usize,
    intercept: impl Fn(&[usize]) -> Option<f64>,
) -> f64 {
    let Some(full) = intercept(rows) else {
        return f64::NAN;
    };
    if rows.len() < window + 3 {
        return f64::NAN;
    }
    [&rows[window..], &rows[..rows.len() - window]]
        .iter()
        .filter_map(|r| intercept(r))
        .map(|v| (v - full).abs())
        .fold(0.0, f64::max)
}

fn estimate(s: &Series, l: &Local, theta_rows: &[usize], zeta_rows: &[usize]) -> Option<Estimate> {
    let pick = |v: &[f64], rows: &[usize]| rows.iter().map(|&i| v[i]).collect::<Vec<f64>>();
    let inv_m: Vec<f64> = s.m.iter().map(|m| 1.0 / m).collect();
    let ln_m: Vec<f64> = s.m.iter().map(|m| m.ln()).collect();
    let ln_v: Vec<f64> = s.v.iter().map(|v| v.ln()).collect();
    Some(Estimate {
        theta: fit_line(&pick(&s.e, theta_rows), &pick(&l.theta_i, theta_rows))?,
        zeta: fit_line(&pick(&inv_m, zeta_rows), &pick(&l.zeta_i, zeta_rows))?,
        velocity: fit_line(&pick(&ln_m, zeta_rows), &pick(&ln_v, zeta_rows))?,
    })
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

struct RangeSpec<'a> {
    name: &'static str,
    flags: (&'static str, &'static str),
    variable: &'static str,
    select: RangeSelect,
    candidate: &'a dyn Fn(usize) -> bool,
    auto_rule: String,
    /// Whether the automatic range moves towards the asymptote by the estimated bias
    /// ([`choose_start`]) or keeps the whole straight range.
    towards_asymptote: bool,
}

#[allow(clippy::too_many_arguments)]
fn select_range(
    spec: &RangeSpec,
    t: &[f64],
    x: &[f64],
    y: &[f64],
    jack: &[Points],
    sigma: &[f64],
    (min_points, window_points, fit_span): (usize, usize, f64),
    notes: &mut Vec<String>,
) -> Result<(Vec<usize>, FitRange, Option<f64>), AnalysisError> {
    let defined: Vec<usize> = (0..t.len())
        .filter(|&i| y[i].is_finite() && x[i].is_finite())
        .collect();
    let (rows, selection, choice) = match spec.select {
        RangeSelect::Value(iv) | RangeSelect::Time(iv) => {
            let by_time = matches!(spec.select, RangeSelect::Time(_));
            let flag = if by_time { spec.flags.1 } else { spec.flags.0 };
            let rows: Vec<usize> = defined
                .iter()
                .copied()
                .filter(|&i| iv.contains(if by_time { t[i] } else { x[i] }))
                .collect();
            if rows.len() < 3 {
                let (lo, hi) = span(&defined, if by_time { t } else { x });
                return Err(AnalysisError::Input(format!(
                    "{flag} {},{} selects {} samples with a defined {}_i, at least 3 are needed; \
                     the data span {} = {lo:.4e}..{hi:.4e}",
                    iv.lo,
                    iv.hi,
                    rows.len(),
                    spec.name,
                    if by_time { "t" } else { spec.variable },
                )));
            }
            (rows, flag.to_string(), None)
        }
        RangeSelect::Auto => {
            let candidate: Vec<bool> = (0..t.len())
                .map(|i| {
                    y[i].is_finite()
                        && x[i].is_finite()
                        && jack
                            .iter()
                            .all(|p| p.y[i].is_finite() && p.x[i].is_finite())
                        && (spec.candidate)(i)
                })
                .collect();
            let count = candidate.iter().filter(|&&c| c).count();
            let Some((lo, hi, trim)) = trim_to_linear(
                Points { x, y },
                jack,
                sigma,
                &candidate,
                min_points,
                window_points,
            ) else {
                return Err(AnalysisError::Input(format!(
                    "only {count} consecutive samples qualify for the automatic {} fit ({}, with a \
                     complete window) but {min_points} are needed; choose the range with {} or {}, \
                     or lower --min-particles or --window",
                    spec.name, spec.auto_rule, spec.flags.0, spec.flags.1
                )));
            };
            if !trim.passes() {
                notes.push(format!(
                    "{}_i is not straight in {} over any {min_points} consecutive samples; the \
                     automatic range is the last {min_points}, whose early end, late end and \
                     curvature deviate by {:.1}, {:.1} and {:.1} standard errors (bound {:.2})",
                    spec.name,
                    spec.variable,
                    trim.z_early,
                    trim.z_late,
                    trim.z_curvature,
                    trim.bound
                ));
            }
            let span = if spec.towards_asymptote {
                fit_span
            } else {
                f64::INFINITY
            };
            let choice =
                choose_start(Points { x, y }, jack, lo, hi, span, min_points).ok_or_else(|| {
                    AnalysisError::Input(format!(
                        "the automatic {} range has no spread in {} to fit a line",
                        spec.name, spec.variable
                    ))
                })?;
            (
                (choice.start..=hi).collect(),
                "automatic".to_string(),
                spec.towards_asymptote.then_some(choice),
            )
        }
    };
    let (min, max) = span(&rows, x);
    let (t_min, t_max) = span(&rows, t);
    let range = FitRange {
        selection,
        variable: spec.variable.into(),
        min,
        max,
        t_min,
        t_max,
        points: rows.len(),
        chi2_per_dof: line_quality(x, y, sigma, &rows, 0).0,
        linear_max: choice.map(|c| x[c.linear]),
        asymptotic_max: choice.map(|c| x[c.asymptotic]),
    };
    Ok((rows, range, choice.and_then(|c| c.systematic)))
}

fn span(rows: &[usize], v: &[f64]) -> (f64, f64) {
    rows.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &i| {
            (lo.min(v[i]), hi.max(v[i]))
        })
}

/// χ²/dof of a straight line through the rows, in units of the pointwise errors, and the larger
/// magnitude of the mean normalised residual over the first and over the last `ends` rows.
fn line_quality(x: &[f64], y: &[f64], sigma: &[f64], rows: &[usize], ends: usize) -> (f64, f64) {
    let xs: Vec<f64> = rows.iter().map(|&i| x[i]).collect();
    let ys: Vec<f64> = rows.iter().map(|&i| y[i]).collect();
    let Some(fit) = fit_line(&xs, &ys) else {
        return (f64::NAN, f64::NAN);
    };
    let z: Vec<f64> = rows
        .iter()
        .map(|&i| (y[i] - fit.at(x[i])) / sigma[i])
        .collect();
    let chi2 = z.iter().map(|v| v * v).sum::<f64>() / (rows.len() as f64 - 2.0);
    let ends = ends.min(rows.len());
    if ends == 0 {
        return (chi2, 0.0);
    }
    let mean = |v: &[f64]| (v.iter().sum::<f64>() / v.len() as f64).abs();
    (chi2, mean(&z[..ends]).max(mean(&z[z.len() - ends..])))
}

/// The abscissa and the instantaneous exponent of one sample (the full ensemble or one
/// leave-one-run-out sample), for the significance tests of the range choice.
#[derive(Clone, Copy)]
struct Points<'a> {
    x: &'a [f64],
    y: &'a [f64],
}

/// The mean residual of the first and of the last `w` rows about the straight line through
/// all the rows.
fn end_residuals(p: Points, rows: std::ops::RangeInclusive<usize>, w: usize) -> Option<(f64, f64)> {
    let (lo, hi) = (*rows.start(), *rows.end());
    let fit = fit_line(&p.x[lo..=hi], &p.y[lo..=hi])?;
    let mean = |r: std::ops::RangeInclusive<usize>| {
        let n = r.clone().count() as f64;
        r.map(|i| p.y[i] - fit.at(p.x[i])).sum::<f64>() / n
    };
    Some((mean(lo..=lo + w - 1), mean(hi + 1 - w..=hi)))
}

/// The two-sided 95% quantile of Student's t with `dof` degrees of freedom (1.96 beyond 30).
fn student_t95(dof: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match dof {
        0 => f64::INFINITY,
        d if d <= 30 => T[d - 1],
        _ => 1.96,
    }
}

/// How the automatic range ended up: the significance of the misfits, in standard errors,
/// and the bound they had to meet.
#[derive(Debug, Clone, Copy)]
struct Trim {
    /// Mean residual of the early end's window about the line.
    z_early: f64,
    /// Mean residual of the late end's window.
    z_late: f64,
    /// Curvature of the parabola through the range.
    z_curvature: f64,
    bound: f64,
}

impl Trim {
    fn passes(&self) -> bool {
        [self.z_early, self.z_late, self.z_curvature]
            .iter()
            .all(|z| z.abs() <= self.bound)
    }
}

/// The automatic fit range. It starts as the longest run of consecutive candidates (which
/// ends where fewer than `min_particles` clusters remain: the finite-size end) and is
/// shortened, one sample at a time, until a straight line describes it: neither end's window
/// of samples deviates significantly from the line, and the parabola through the range has no
/// significant curvature.
///
/// Which end is cut follows from what the line is: θ_i = θ − A·E and ζ_i = ζ − C/m are the
/// leading terms of expansions in E and 1/m, exact in the limit E, 1/m → 0, so higher-order
/// terms (curvature, the crossover from the initial transient) are largest at the early,
/// large-E or large-1/m end, and that end is cut. The late end is cut only where it is itself
/// the larger significant deviation (a finite-size bend that the cluster count does not
/// catch); an upturn of the late samples that stays within their own noise is the data
/// nearest to the asymptote and is kept.
///
/// Every misfit is measured in its own standard error: the jackknife error over the
/// leave-one-run-out samples (each refits its own line or parabola), which includes the
/// correlations between neighbouring instantaneous exponents. With one run, the end
/// deviations use the rms pointwise error over the window (a mean of one window of strongly
/// correlated values is about as noisy as one value) and the curvature test is skipped. A
/// misfit is significant beyond the two-sided 95% quantile of Student's t with K − 1 degrees
/// of freedom (the jackknife error of K runs has K − 1), 2 for one run.
fn trim_to_linear(
    full: Points,
    jack: &[Points],
    sigma: &[f64],
    candidate: &[bool],
    min_points: usize,
    window_points: usize,
) -> Option<(usize, usize, Trim)> {
    // The longest block of consecutive candidates, the later one on a tie.
    let mut block: Option<(usize, usize)> = None;
    let mut i = 0;
    while i < candidate.len() {
        if !candidate[i] {
            i += 1;
            continue;
        }
        let mut j = i;
        while j + 1 < candidate.len() && candidate[j + 1] {
            j += 1;
        }
        if block.is_none_or(|(a, b)| j - i >= b - a) {
            block = Some((i, j));
        }
        i = j + 1;
    }
    let (mut lo, mut hi) = block.filter(|(a, b)| b + 1 - a >= min_points)?;
    let w = window_points.clamp(2, min_points / 2);
    let resampled = jack.len() >= 2;
    let bound = if resampled {
        student_t95(jack.len() - 1)
    } else {
        2.0
    };
    let weight: Vec<f64> = sigma.iter().map(|s| 1.0 / (s * s)).collect();
    let parabola = |p: Points, lo: usize, hi: usize| {
        fit_parabola(&p.x[lo..=hi], &p.y[lo..=hi], &weight[lo..=hi])
    };
    let curv = |p: Points, lo: usize, hi: usize| parabola(p, lo, hi).map(|f| f.curvature());
    let measure = |lo: usize, hi: usize| -> Option<Trim> {
        let (early, late) = end_residuals(full, lo..=hi, w)?;
        let fit = parabola(full, lo, hi)?;
        let c = fit.curvature();
        let (s_early, s_late, s_curv) = if resampled {
            let mut e = Vec::with_capacity(jack.len());
            let mut l = Vec::with_capacity(jack.len());
            let mut k = Vec::with_capacity(jack.len());
            for p in jack {
                let (a, b) = end_residuals(*p, lo..=hi, w)?;
                e.push(a);
                l.push(b);
                k.push(curv(*p, lo, hi)?);
            }
            (
                jackknife_error(&e),
                jackknife_error(&l),
                jackknife_error(&k),
            )
        } else {
            let rms_sigma = |r: std::ops::RangeInclusive<usize>| rms(r.map(|i| sigma[i]));
            // Neighbouring values share window samples: about one independent value per
            // window, so the independent-points error is √w times too small.
            (
                rms_sigma(lo..=lo + w - 1),
                rms_sigma(hi + 1 - w..=hi),
                fit.curvature_err * (w as f64).sqrt(),
            )
        };
        Some(Trim {
            z_early: early / s_early.max(SIGMA_FLOOR),
            z_late: late / s_late.max(SIGMA_FLOOR),
            z_curvature: c / s_curv.max(SIGMA_FLOOR),
            bound,
        })
    };
    let last = hi;
    while hi + 1 - lo > min_points {
        let trim = measure(lo, hi)?;
        if trim.passes() {
            return Some((lo, hi, trim));
        }
        if trim.z_late.abs() > bound && trim.z_late.abs() >= trim.z_early.abs() {
            hi -= 1;
        } else {
            lo += 1;
        }
    }
    // Straight nowhere: extrapolate from the samples nearest to the asymptote.
    let lo = last + 1 - min_points;
    Some((lo, last, measure(lo, last)?))
}

/// Where an automatic range starts, and what the choice costs.
#[derive(Debug, Clone, Copy)]
struct StartChoice {
    start: usize,
    /// First sample of the straight range and of its last `fit_span`.
    linear: usize,
    asymptotic: usize,
    /// The largest shift of the intercept between the chosen range and either of those two;
    /// `None` where they are the same range (shorter than `fit_span`).
    systematic: Option<f64>,
}

/// The start of the fit range within the straight range `lo..=hi`, by the smallest estimated
/// mean squared error of the intercept.
///
/// The straight line is the leading term of an expansion about E, 1/m = 0, so the samples
/// nearest to 0 extrapolate with the least bias; the ensemble's last factor `fit_span` in the
/// abscissa (the asymptotic range, ending at the finite-size end) is taken as unbiased. Longer
/// ranges reach back into the crossover from the initial transient: their intercept has a
/// smaller statistical error σ(s) but may be biased, and that bias is estimated from the data
/// as the shift D(s) of their intercept from the asymptotic range's. D(s) carries the noise of
/// both, whose variance σ_D² is the jackknife variance of the difference (the two fits share
/// samples and runs), so D² − σ_D² estimates the squared bias without it. The start minimises
/// σ(s)² + max(0, D(s)² − σ_D(s)²): a curvature too small to show against the noise of the
/// late samples keeps the long range and its small error; one that shows moves the range
/// towards the asymptote. With one run the least-squares errors stand in for the jackknife.
fn choose_start(
    full: Points,
    jack: &[Points],
    lo: usize,
    hi: usize,
    fit_span: f64,
    min_points: usize,
) -> Option<StartChoice> {
    let asymptotic = (lo..=hi)
        .find(|&i| full.x[i] <= fit_span * full.x[hi])
        .unwrap_or(hi)
        .min((hi + 1).saturating_sub(min_points))
        .max(lo);
    let intercept = |p: Points, s: usize| fit_line(&p.x[s..=hi], &p.y[s..=hi]);
    let values = |s: usize| -> Option<(f64, f64, Vec<f64>)> {
        let fit = intercept(full, s)?;
        let jk: Vec<f64> = jack
            .iter()
            .map(|p| intercept(*p, s).map(|f| f.intercept))
            .collect::<Option<Vec<f64>>>()?;
        let err = if jack.len() >= 2 {
            jackknife_error(&jk)
        } else {
            fit.intercept_err
        };
        Some((fit.intercept, err, jk))
    };
    let (v_ref, err_ref, jk_ref) = values(asymptotic)?;
    let mut best = (err_ref * err_ref, asymptotic, v_ref);
    let mut all = Vec::with_capacity(asymptotic + 1 - lo);
    for s in lo..asymptotic {
        let (v, err, jk) = values(s)?;
        let d = v - v_ref;
        let var_d = if jack.len() >= 2 {
            let diffs: Vec<f64> = jk.iter().zip(&jk_ref).map(|(a, b)| a - b).collect();
            jackknife_error(&diffs).powi(2)
        } else {
            (err_ref * err_ref - err * err).max(0.0)
        };
        let mse = err * err + (d * d - var_d).max(0.0);
        if mse < best.0 {
            best = (mse, s, v);
        }
        all.push(v);
    }
    let v_lin = all.first().copied().unwrap_or(v_ref);
    Some(StartChoice {
        start: best.1,
        linear: lo,
        asymptotic,
        systematic: (asymptotic > lo).then(|| (best.2 - v_lin).abs().max((best.2 - v_ref).abs())),
    })
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (s / n as f64).sqrt()
}

fn energy_model(theta: f64, a: f64, a0: f64, t: f64) -> f64 {
    (theta / a) / (1.0 + a0 * t.powf(theta))
}

fn energy_fit_from(s: &Series, rows: &[usize], theta: f64, a: f64, a0: f64) -> EnergyFit {
    let res = |i: usize| (s.e[i] / energy_model(theta, a, a0, s.t[i])).ln();
    let end = rows.iter().copied().max().unwrap_or(0);
    EnergyFit {
        theta,
        a,
        a0,
        rms_log_residual: rms(rows.iter().map(|&i| res(i))),
        rms_log_residual_to_fit_end: rms((0..=end).map(res)),
    }
}

/// a0 of E = (θ/A)/(1 + a0 t^θ) with θ and A from the θ_i fit.
fn fit_energy_fixed(s: &Series, rows: &[usize], theta: f64, a: f64) -> Option<EnergyFit> {
    if !(theta > 0.0 && a > 0.0) {
        return None;
    }
    // Start from the median of the a0 that each sample alone would give.
    let mut guesses: Vec<f64> = rows
        .iter()
        .map(|&i| ((theta / a) / s.e[i] - 1.0) / s.t[i].powf(theta))
        .filter(|g| *g > 0.0)
        .collect();
    guesses.sort_by(f64::total_cmp);
    let guess = guesses.get(guesses.len() / 2).copied().unwrap_or(1.0);
    let p = levenberg_marquardt(&[guess.ln()], |p| {
        rows.iter()
            .map(|&i| (s.e[i] / energy_model(theta, a, p[0].exp(), s.t[i])).ln())
            .collect()
    })?;
    Some(energy_fit_from(s, rows, theta, a, p[0].exp()))
}

/// θ, A and a0 all free, started from the fixed fit.
fn fit_energy_free(s: &Series, rows: &[usize], start: &EnergyFit) -> Option<EnergyFit> {
    let p = levenberg_marquardt(
        &[start.theta, (start.theta / start.a).ln(), start.a0.ln()],
        |p| {
            let (theta, a) = (p[0], p[0] / p[1].exp());
            rows.iter()
                .map(|&i| (s.e[i] / energy_model(theta, a, p[2].exp(), s.t[i])).ln())
                .collect()
        },
    )?;
    let (theta, a) = (p[0], p[0] / p[1].exp());
    (theta > 0.0).then(|| energy_fit_from(s, rows, theta, a, p[2].exp()))
}

/// B0 of m = m0 + B0 t^ζ with m0 the initial mass and ζ from the ζ_i fit.
fn fit_mass(s: &Series, rows: &[usize], m0: f64, zeta: f64) -> Option<MassFit> {
    let model = |b0: f64, t: f64| m0 + b0 * t.powf(zeta);
    let mut guesses: Vec<f64> = rows
        .iter()
        .map(|&i| (s.m[i] - m0) / s.t[i].powf(zeta))
        .filter(|g| *g > 0.0)
        .collect();
    guesses.sort_by(f64::total_cmp);
    let guess = *guesses.get(guesses.len() / 2)?;
    let p = levenberg_marquardt(&[guess.ln()], |p| {
        rows.iter()
            .map(|&i| (s.m[i] / model(p[0].exp(), s.t[i])).ln())
            .collect()
    })?;
    let b0 = p[0].exp();
    let res = |i: usize| (s.m[i] / model(b0, s.t[i])).ln();
    let end = rows.iter().copied().max().unwrap_or(0);
    Some(MassFit {
        m0,
        zeta,
        b0,
        rms_log_residual: rms(rows.iter().map(|&i| res(i))),
        rms_log_residual_to_fit_end: rms((0..=end).map(res)),
    })
}

impl ExponentReport {
    /// E(t) from the fit with θ and A fixed, for plots and the fits table.
    pub fn energy_curve(&self, t: f64) -> Option<f64> {
        self.energy_fit
            .as_ref()
            .map(|f| energy_model(f.theta, f.a, f.a0, t))
    }

    pub fn energy_curve_free(&self, t: f64) -> Option<f64> {
        self.energy_fit_free
            .as_ref()
            .map(|f| energy_model(f.theta, f.a, f.a0, t))
    }

    pub fn mass_curve(&self, t: f64) -> Option<f64> {
        self.mass_fit.as_ref().map(|f| f.m0 + f.b0 * t.powf(f.zeta))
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

    #[test]
    fn a_late_bend_is_trimmed_and_an_early_one_too() {
        // θ_i = 1 − 0.5 x, bent upward at the late end (small x, samples above 80) and at the
        // early end (large x, samples below 10), with pointwise errors 0.001 and no resampling.
        let x: Vec<f64> = (0..100).map(|i| 1.0 - i as f64 / 100.0).collect();
        let y: Vec<f64> = (0..100)
            .map(|i| {
                let late = if i > 80 { 0.02 * (i - 80) as f64 } else { 0.0 };
                let early = if i < 10 { 0.02 * (10 - i) as f64 } else { 0.0 };
                1.0 - 0.5 * x[i] + late + early
            })
            .collect();
        let sigma = vec![1e-3; 100];
        let (lo, hi, trim) =
            trim_to_linear(Points { x: &x, y: &y }, &[], &sigma, &[true; 100], 12, 6).unwrap();
        assert!((9..=12).contains(&lo), "{lo}");
        assert!((78..=81).contains(&hi), "{hi}");
        assert!(trim.passes(), "{trim:?}");
    }

    #[test]
    fn student_t_quantiles() {
        assert_eq!(student_t95(4), 2.776);
        assert_eq!(student_t95(100), 1.96);
        assert!(student_t95(0).is_infinite());
    }
}
