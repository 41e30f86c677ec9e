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

use super::AnalysisError;
use super::ensemble::Ensemble;
use super::fit::{LineFit, fit_line, levenberg_marquardt};
use super::local::{
    Local, Prepared, Series, THETA_MAX_ENERGY, ZETA_MIN_MASS_FACTOR, jackknife_error,
};
use super::options::AnalysisOptions;
use super::range::{Points, RangeSpec, rms, select_range};
use super::report::{Analysis, Curves, EnergyFit, ExponentReport, FitRange, MassFit};

/// The shortest fit range allowed, in window widths, and in samples at least.
const MIN_RANGE_WINDOWS: usize = 2;
const MIN_RANGE_POINTS: usize = 12;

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
