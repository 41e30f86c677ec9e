//! The automatic fit ranges of the extrapolation: the longest straight range of the
//! instantaneous exponents, and for ζ its start towards the asymptote (see
//! [`super::exponents`] for the method).
use super::AnalysisError;
use super::fit::{fit_line, fit_parabola};
use super::local::{SIGMA_FLOOR, jackknife_error};
use super::options::RangeSelect;
use super::report::FitRange;

pub(super) struct RangeSpec<'a> {
    pub(super) name: &'static str,
    pub(super) flags: (&'static str, &'static str),
    pub(super) variable: &'static str,
    pub(super) select: RangeSelect,
    pub(super) candidate: &'a dyn Fn(usize) -> bool,
    pub(super) auto_rule: String,
    /// Whether the automatic range moves towards the asymptote by the estimated bias
    /// ([`choose_start`]) or keeps the whole straight range.
    pub(super) towards_asymptote: bool,
}

#[allow(clippy::too_many_arguments)]
pub(super) fn select_range(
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
pub(super) struct Points<'a> {
    pub(super) x: &'a [f64],
    pub(super) y: &'a [f64],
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

pub(super) fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (s / n as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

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
