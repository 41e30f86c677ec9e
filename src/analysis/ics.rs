//! Plateau exponents: the scaling regime of a cooling granular gas, its inhomogeneous cooling
//! state (ICS), read as the plateau of the local slopes θ_i = −d ln E/d ln t and
//! ζ_i = d ln m/d ln t.
//!
//! The extrapolation of [`super::exponents`] assumes θ_i linear in E, as the BAM has it; the
//! gas need not follow that, and its E(t) passes through Haff's law before it clusters and
//! bends again when the clusters grow to the box. Here the exponent is the slope of ln E
//! (ln m) against ln t over the longest range of times on which the local slope is flat:
//!
//! - **Flat** means that the instantaneous exponents of the range all lie within a band of
//!   half-width max(b·p, 3σ_i) about their mean p, with b the relative band (3% unless
//!   `--plateau-band` says otherwise) and σ_i each sample's pointwise error (jackknife over
//!   the runs, smoothed over a window): the runs' noise seldom splits a plateau, a drift of
//!   more than b does. A
//!   plateau spans at least half a decade in t.
//! - **Where θ's search starts.** Among the samples with E ≤ E(0)/2 (past the initial
//!   transient, t ≳ 0.4 t₀ in Haff's law), after Haff's law: at the peak of θ_i, the largest
//!   value before θ_i first falls below (1 − 2b) of its running maximum. A θ_i that never falls so
//!   (a gas that cools homogeneously to the end, or the BAM, whose θ_i rises to its asymptote)
//!   is searched from its first sample, and the report names the regime found: Haff's law
//!   (θ → 2) for the homogeneous gas.
//! - **Where ζ's search starts.** At the onset of clustering, the first sample from which on
//!   m > 2 m(0) holds: before it the unclustered gas has a plateau of its own at ζ_i ≈ 0.
//! - Both end, at the latest, where fewer than `min_particles` particles (clusters) remain;
//!   ζ of the gas, whose particle count never falls, ends at the latest where finite size
//!   shows in the energy (below).
//! - **Errors.** `*_err` is the jackknife error over the runs (leave one run out, same range);
//!   `*_sys` is the range's: the largest shift when one window's worth of samples is dropped
//!   from either end.
//!
//! The cooling's landmarks come with it: the Haff time t₀ fitted to E = (1 + t/t₀)⁻² over the
//! samples with E ≥ 1/4 (t ≲ t₀ in Haff's law), beside the kinetic theory's
//! t₀ = 2d/((1 − e²) ω₀) (Enskog's collision frequency ω₀ at the initial temperature); the
//! end of Haff's law (the peak of θ_i); the onset of clustering; and where finite size begins,
//! the end of the θ plateau where the decay speeds up out of the band before the data end.
use std::f64::consts::PI;

use serde::Serialize;

use super::AnalysisError;
use super::ensemble::Ensemble;
use super::fit::fit_line;
use super::local::{
    Local, Prepared, Series, THETA_MAX_ENERGY, ZETA_MIN_MASS_FACTOR, jackknife_error,
};
use super::options::{AnalysisOptions, Interval};

/// The shortest plateau, in decades of t.
pub const MIN_PLATEAU_DECADES: f64 = 0.5;
/// A plateau's band is at least this many pointwise errors wide on either side of its mean: a
/// run of a few dozen samples then is split by noise in fewer than one case in ten.
const NOISE_SIGMAS: f64 = 3.0;
/// Haff's t₀ is fitted to the samples down to this E/E(0), (1 + t/t₀)⁻² at t = t₀.
const HAFF_FIT_MIN_ENERGY: f64 = 0.25;

/// The samples of one plateau and how its ends were found.
#[derive(Debug, Clone, Serialize)]
pub struct PlateauRange {
    pub t_min: f64,
    pub t_max: f64,
    pub points: usize,
    pub decades: f64,
    /// Relative half-width of the band the local slopes stay in.
    pub band: f64,
    /// What the plateau is: "inhomogeneous cooling", "Haff's law", "aggregation" or
    /// "clustering".
    pub regime: String,
    /// What set each end.
    pub start: String,
    pub end: String,
}

/// One plateau exponent.
#[derive(Debug, Clone)]
pub struct Plateau {
    pub value: f64,
    /// Jackknife error over the runs (least-squares error with one run).
    pub err: f64,
    /// Largest shift when a window's worth of samples is dropped from either end.
    pub sys: f64,
    pub range: PlateauRange,
    /// First and last row of the analysis' curves in the plateau.
    pub rows: (usize, usize),
    /// Whether the local slope rises out of the band right after the plateau (for θ: the
    /// faster decay of finite size).
    pub rises_after: bool,
}

/// The cooling's landmarks (granular gas only).
#[derive(Debug, Clone, Serialize)]
pub struct Cooling {
    /// t₀ of E = (1 + t/t₀)⁻² fitted to the samples with E ≥ 1/4, and its jackknife error.
    pub haff_t0: Option<f64>,
    pub haff_t0_err: Option<f64>,
    /// 2d/((1 − e²) ω₀), with Enskog's ω₀ at kT = 1 from the runs' φ and e.
    pub haff_t0_kinetic: Option<f64>,
    /// The peak of θ_i, where the cooling leaves Haff's law; none if it never does.
    pub haff_end_t: Option<f64>,
    /// The first sample from which on m > 2 m(0).
    pub clustering_onset_t: Option<f64>,
    /// The end of the θ plateau where the decay speeds up out of its band.
    pub finite_size_t: Option<f64>,
}

/// The plateau exponents as `exponents.json` holds them; `*_missing` says why one is absent.
#[derive(Debug, Clone, Default, Serialize)]
pub struct IcsExponents {
    pub theta_ics: Option<f64>,
    pub theta_ics_err: Option<f64>,
    pub theta_ics_sys: Option<f64>,
    pub theta_ics_range: Option<PlateauRange>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta_ics_missing: Option<String>,
    pub zeta_ics: Option<f64>,
    pub zeta_ics_err: Option<f64>,
    pub zeta_ics_sys: Option<f64>,
    pub zeta_ics_range: Option<PlateauRange>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zeta_ics_missing: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cooling: Option<Cooling>,
    /// The plateaus themselves, for figures.
    #[serde(skip)]
    pub theta_plateau: Option<Plateau>,
    #[serde(skip)]
    pub zeta_plateau: Option<Plateau>,
}

/// Which exponent a plateau is of.
#[derive(Clone, Copy, PartialEq)]
enum Quantity {
    Energy,
    Mass,
}

/// The plateau exponents of an ensemble alone, without the extrapolation of
/// [`super::analyze`] (which needs a growing mass and fails for a gas that never clusters).
pub fn plateaus(ens: &Ensemble, opts: &AnalysisOptions) -> Result<IcsExponents, AnalysisError> {
    Ok(IcsExponents::of(&Prepared::new(ens, opts)?, ens, opts))
}

impl IcsExponents {
    pub(super) fn of(p: &Prepared, ens: &Ensemble, opts: &AnalysisOptions) -> Self {
        let gas = ens.model.as_deref() == Some("ggm");
        let band = opts.plateau_band;
        let defined = |i: usize, q: Quantity| {
            let v = |l: &Local| match q {
                Quantity::Energy => l.theta_i[i],
                Quantity::Mass => l.zeta_i[i],
            };
            v(&p.local).is_finite()
                && p.jack_local.iter().all(|l| v(l).is_finite())
                && p.n_particles[i] >= opts.min_particles
        };
        let n = p.full.t.len();
        let defined_all = |q: Quantity| (0..n).map(|i| defined(i, q)).collect::<Vec<bool>>();
        // Haff's law and the scaling regimes come after the initial transient: E ≤ 1/2, the
        // extrapolation's own rule (t ≳ 0.4 t₀ in Haff's law).
        let theta_ok: Vec<bool> = (0..n)
            .map(|i| defined(i, Quantity::Energy) && p.full.e[i] <= THETA_MAX_ENERGY)
            .collect();
        // Clustering has set in once the mean mass stays above twice its initial value (NaN,
        // no cluster at all, is below), for a window of samples at least.
        let grown = |i: usize| p.full.m[i] > ZETA_MIN_MASS_FACTOR * p.m0;
        let onset = match (0..n).rev().find(|&i| !grown(i)) {
            None => Some(0),
            Some(last) => (last + p.window_points < n).then_some(last + 1),
        };
        // The BAM has no Haff's law: its θ_i rises to the asymptote, and a dip of its noise
        // is no crossover.
        let peak = gas
            .then(|| haff_peak(&p.local.theta_i, &theta_ok, band))
            .flatten();

        let theta_regime = match (peak, gas) {
            (Some(_), _) => "inhomogeneous cooling",
            (None, true) => "Haff's law",
            (None, false) => "aggregation",
        };
        let theta_start = match peak {
            Some(i) => format!(
                "the end of Haff's law (θ_i peaks at t = {:.4e})",
                p.full.t[i]
            ),
            None => "the first sample with a complete window".into(),
        };
        let theta = match opts.theta_plateau {
            Some(range) => fixed_plateau(
                p,
                Quantity::Energy,
                &defined_all(Quantity::Energy),
                range,
                band,
                theta_regime,
                "--theta-ics-time",
            ),
            None => plateau(
                p,
                Quantity::Energy,
                &theta_ok,
                peak.unwrap_or(0),
                band,
                theta_regime,
                &theta_start,
            ),
        };
        // Where the energy's decay speeds up out of its plateau, finite size has set in, and
        // the mass of a gas (whose particle count never falls) is no longer free either.
        let finite_size_row = theta
            .as_ref()
            .ok()
            .filter(|pl| gas && pl.rises_after)
            .map(|pl| pl.rows.1);
        let zeta_ok: Vec<bool> = (0..n)
            .map(|i| {
                defined(i, Quantity::Mass)
                    && onset.is_some_and(|o| i >= o)
                    && finite_size_row.is_none_or(|f| i <= f)
            })
            .collect();
        let zeta_regime = if gas { "clustering" } else { "aggregation" };
        let zeta = match (opts.zeta_plateau, onset) {
            (Some(range), _) => fixed_plateau(
                p,
                Quantity::Mass,
                &defined_all(Quantity::Mass),
                range,
                band,
                zeta_regime,
                "--zeta-ics-time",
            ),
            (None, Some(o)) => plateau(
                p,
                Quantity::Mass,
                &zeta_ok,
                o,
                band,
                zeta_regime,
                &format!(
                    "the onset of clustering (m > {ZETA_MIN_MASS_FACTOR} m(0) from t = {:.4e})",
                    p.full.t[o]
                ),
            ),
            (None, None) => Err(format!(
                "the mean mass does not stay above {ZETA_MIN_MASS_FACTOR} m(0) = {:.4} to the end",
                ZETA_MIN_MASS_FACTOR * p.m0
            )),
        };
        let cooling = gas.then(|| {
            let (haff_t0, haff_t0_err) = haff_time(p);
            let finite_size_t = finite_size_row.map(|i| p.full.t[i]);
            Cooling {
                haff_t0,
                haff_t0_err,
                haff_t0_kinetic: match (ens.phi, ens.restitution) {
                    (Some(phi), Some(e)) => kinetic_haff_time(p.dim, phi, e),
                    _ => None,
                },
                haff_end_t: peak.map(|i| p.full.t[i]),
                clustering_onset_t: onset.map(|i| p.full.t[i]),
                finite_size_t,
            }
        });
        let zeta = zeta.map(|mut pl| {
            if finite_size_row == Some(pl.rows.1) && opts.zeta_plateau.is_none() {
                pl.range.end = "the start of finite size (the end of the θ plateau)".into();
            }
            pl
        });
        let (theta_plateau, theta_ics_missing) = split(theta);
        let (zeta_plateau, zeta_ics_missing) = split(zeta);
        Self {
            theta_ics: theta_plateau.as_ref().map(|p| p.value),
            theta_ics_err: theta_plateau.as_ref().map(|p| p.err),
            theta_ics_sys: theta_plateau.as_ref().map(|p| p.sys),
            theta_ics_range: theta_plateau.as_ref().map(|p| p.range.clone()),
            theta_ics_missing,
            zeta_ics: zeta_plateau.as_ref().map(|p| p.value),
            zeta_ics_err: zeta_plateau.as_ref().map(|p| p.err),
            zeta_ics_sys: zeta_plateau.as_ref().map(|p| p.sys),
            zeta_ics_range: zeta_plateau.as_ref().map(|p| p.range.clone()),
            zeta_ics_missing,
            cooling,
            theta_plateau,
            zeta_plateau,
        }
    }
}

fn split(r: Result<Plateau, String>) -> (Option<Plateau>, Option<String>) {
    match r {
        Ok(p) => (Some(p), None),
        Err(e) => (None, Some(e)),
    }
}

/// The peak of θ_i before it first falls below (1 − 2·band) of its running maximum.
fn haff_peak(theta_i: &[f64], ok: &[bool], band: f64) -> Option<usize> {
    let mut peak: Option<usize> = None;
    for i in (0..theta_i.len()).filter(|&i| ok[i]) {
        match peak {
            Some(b) if theta_i[i] < (1.0 - 2.0 * band) * theta_i[b] => return Some(b),
            Some(b) if theta_i[i] <= theta_i[b] => {}
            _ => peak = Some(i),
        }
    }
    None
}

/// The longest flat range of local slopes `s` among consecutive allowed samples from `from`
/// on (the later one on a tie), at least `min_len` long in u = ln t.
fn longest_flat(
    u: &[f64],
    s: &[f64],
    sigma: &[f64],
    allowed: &[bool],
    from: usize,
    band: f64,
    min_len: f64,
) -> Option<(usize, usize)> {
    let mut best: Option<(usize, usize)> = None;
    for a in (from..u.len()).filter(|&a| allowed[a]) {
        let mut sum = 0.0;
        let mut b = a;
        for j in (a..u.len()).take_while(|&j| allowed[j]) {
            let mean = (sum + s[j]) / (j + 1 - a) as f64;
            // Each sample against its own error: a noisy late stretch must not widen the band
            // of the precise samples before it.
            let flat = (a..=j)
                .all(|i| (s[i] - mean).abs() <= (band * mean.abs()).max(NOISE_SIGMAS * sigma[i]));
            if !flat {
                break;
            }
            sum += s[j];
            b = j;
        }
        let len = u[b] - u[a];
        if len >= min_len && best.is_none_or(|(x, y)| len >= u[y] - u[x]) {
            best = Some((a, b));
        }
    }
    best
}

/// The plateau of one quantity, searched from row `from`.
fn plateau(
    p: &Prepared,
    q: Quantity,
    allowed: &[bool],
    from: usize,
    band: f64,
    regime: &str,
    search_start: &str,
) -> Result<Plateau, String> {
    let (name, s, sigma) = slopes(p, q);
    let u: Vec<f64> = p.full.t.iter().map(|t| t.ln()).collect();
    let min_len = MIN_PLATEAU_DECADES * std::f64::consts::LN_10;
    let (a, b) = longest_flat(&u, s, sigma, allowed, from, band, min_len).ok_or_else(|| {
        format!(
            "{name}_i stays within ±{:.0}% for less than {MIN_PLATEAU_DECADES} decades of t \
             after {search_start}",
            100.0 * band
        )
    })?;
    let first_allowed = (from..allowed.len()).find(|&i| allowed[i]);
    let start = if Some(a) == first_allowed {
        search_start.to_string()
    } else {
        format!("{name}_i enters the band")
    };
    let mean = s[a..=b].iter().sum::<f64>() / (b + 1 - a) as f64;
    let rises = b + 1 < allowed.len() && allowed[b + 1] && s[b + 1] > mean;
    let end = if b + 1 == allowed.len() {
        "the last sample".to_string()
    } else if allowed[b + 1] {
        if rises {
            format!("{name}_i rises out of the band")
        } else {
            format!("{name}_i falls out of the band")
        }
    } else if p.n_particles[b + 1] < p.n_particles[b].min(p.n_particles[a]) {
        "too few particles remain".to_string()
    } else {
        format!("the last sample with a defined {name}_i")
    };
    let mut plateau = measure(p, q, (a, b), band, regime, start, end)?;
    plateau.rises_after = rises;
    Ok(plateau)
}

/// The plateau over the samples with t in `range`, as a flag gives it (and as the cluster
/// sensitivity fits every definition over its baseline's plateau).
fn fixed_plateau(
    p: &Prepared,
    q: Quantity,
    defined: &[bool],
    range: Interval,
    band: f64,
    regime: &str,
    flag: &str,
) -> Result<Plateau, String> {
    let (name, ..) = slopes(p, q);
    let inside: Vec<usize> = (0..p.full.t.len())
        .filter(|&i| p.full.t[i] >= range.lo && p.full.t[i] <= range.hi)
        .collect();
    let (Some(&a), Some(&b)) = (inside.first(), inside.last()) else {
        return Err(format!("{flag} {},{} holds no sample", range.lo, range.hi));
    };
    if b < a + 2 || !(a..=b).all(|i| defined[i]) {
        return Err(format!(
            "{flag} {},{} needs three or more samples, each with a defined {name}_i",
            range.lo, range.hi
        ));
    }
    measure(p, q, (a, b), band, regime, flag.into(), flag.into())
}

/// θ_i or ζ_i with its smoothed pointwise errors, and its name.
fn slopes(p: &Prepared, q: Quantity) -> (&'static str, &[f64], &[f64]) {
    match q {
        Quantity::Energy => ("θ", &p.local.theta_i, &p.sigma_theta),
        Quantity::Mass => ("ζ", &p.local.zeta_i, &p.sigma_zeta),
    }
}

/// The plateau exponent over rows a..=b, with its jackknife and range errors.
fn measure(
    p: &Prepared,
    q: Quantity,
    (a, b): (usize, usize),
    band: f64,
    regime: &str,
    start: String,
    end: String,
) -> Result<Plateau, String> {
    let (name, ..) = slopes(p, q);
    let u: Vec<f64> = p.full.t.iter().map(|t| t.ln()).collect();
    let sign = if q == Quantity::Energy { -1.0 } else { 1.0 };
    let slope = |series: &Series, lo: usize, hi: usize| {
        let y: Vec<f64> = match q {
            Quantity::Energy => series.e[lo..=hi].iter().map(|v| v.ln()).collect(),
            Quantity::Mass => series.m[lo..=hi].iter().map(|v| v.ln()).collect(),
        };
        fit_line(&u[lo..=hi], &y).map(|f| (sign * f.slope, f.slope_err))
    };
    let (value, ls_err) =
        slope(&p.full, a, b).ok_or_else(|| format!("the {name} plateau has no spread in t"))?;
    let err = if p.jack.len() >= 2 {
        let xs: Option<Vec<f64>> = p.jack.iter().map(|j| slope(j, a, b).map(|v| v.0)).collect();
        xs.map_or(f64::NAN, |xs| jackknife_error(&xs))
    } else {
        ls_err
    };
    let w = p.window_points;
    let sys = [(a + w, b), (a, b.saturating_sub(w))]
        .iter()
        .filter(|(lo, hi)| hi > lo && hi - lo >= 2)
        .filter_map(|&(lo, hi)| slope(&p.full, lo, hi))
        .map(|(v, _)| (v - value).abs())
        .fold(0.0, f64::max);
    Ok(Plateau {
        value,
        err,
        sys,
        range: PlateauRange {
            t_min: p.full.t[a],
            t_max: p.full.t[b],
            points: b + 1 - a,
            decades: (u[b] - u[a]) / std::f64::consts::LN_10,
            band,
            regime: regime.into(),
            start,
            end,
        },
        rows: (a, b),
        rises_after: false,
    })
}

/// t₀ of E = (1 + t/t₀)⁻² by least squares in ln E over the samples with E ≥ 1/4, and its
/// jackknife error; none unless those samples reach E ≤ 1/2 (t ≳ 0.4 t₀).
fn haff_time(p: &Prepared) -> (Option<f64>, Option<f64>) {
    let fit = |series: &Series| -> Option<f64> {
        let rows: Vec<usize> = (0..series.t.len())
            .take_while(|&i| series.e[i] >= HAFF_FIT_MIN_ENERGY)
            .collect();
        if rows.len() < 3 || series.e[*rows.last()?] > 0.5 {
            return None;
        }
        let cost = |ln_t0: f64| -> f64 {
            let t0 = ln_t0.exp();
            rows.iter()
                .map(|&i| (series.e[i].ln() + 2.0 * (series.t[i] / t0).ln_1p()).powi(2))
                .sum()
        };
        let (mut lo, mut hi) = (
            series.t[0].ln() - 10.0,
            series.t[rows[rows.len() - 1]].ln() + 10.0,
        );
        // Golden-section search: the cost is unimodal in ln t₀.
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..200 {
            let (x1, x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
            if cost(x1) < cost(x2) {
                hi = x2;
            } else {
                lo = x1;
            }
        }
        Some((0.5 * (lo + hi)).exp())
    };
    let Some(t0) = fit(&p.full) else {
        return (None, None);
    };
    let err = if p.jack.len() >= 2 {
        let xs: Option<Vec<f64>> = p.jack.iter().map(fit).collect();
        xs.map(|xs| jackknife_error(&xs))
    } else {
        None
    };
    (Some(t0), err)
}

/// Haff's time 2d/((1 − e²) ω₀) at kT = 1, with Enskog's collision frequency
/// ω₀ = 2d (Z − 1) √(kT/(π m)) and Z from Tonks (1D), Henderson (2D) or Carnahan–Starling (3D).
pub fn kinetic_haff_time(dim: usize, phi: f64, e: f64) -> Option<f64> {
    if !(e < 1.0 && phi > 0.0 && phi < 1.0) {
        return None;
    }
    let z = match dim {
        1 => 1.0 / (1.0 - phi),
        2 => (1.0 + phi * phi / 8.0) / (1.0 - phi).powi(2),
        _ => (1.0 + phi + phi * phi - phi.powi(3)) / (1.0 - phi).powi(3),
    };
    let m = crate::sim::config::unit_diameter_volume(dim);
    let d = dim as f64;
    let omega0 = 2.0 * d * (z - 1.0) / (PI * m).sqrt();
    Some(2.0 * d / ((1.0 - e * e) * omega0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Local slopes of Haff's law, θ_i = 2t/(t + t₀) with t₀ = e², giving way to a plateau at
    /// 1.2 about u = ln t = 5 and rising to 1.7 about u = 9, without noise.
    fn crossover(u: &[f64]) -> Vec<f64> {
        u.iter()
            .map(|&x| {
                let haff = 2.0 * x.exp() / (x.exp() + 2f64.exp());
                let w = 1.0 / (1.0 + ((x - 5.0) * 4.0).exp());
                w * haff + (1.0 - w) * 1.2 + 0.5 / (1.0 + (-(x - 9.0) * 4.0).exp())
            })
            .collect()
    }

    #[test]
    fn the_plateau_is_the_flat_stretch_between_the_crossovers() {
        let u: Vec<f64> = (0..300).map(|i| i as f64 * 0.04).collect();
        let s = crossover(&u);
        let sigma = vec![1e-3; u.len()];
        let ok = vec![true; u.len()];
        let peak = haff_peak(&s, &ok, 0.05).unwrap();
        let (a, b) = longest_flat(&u, &s, &sigma, &ok, peak, 0.05, 1.15).unwrap();
        let mean = s[a..=b].iter().sum::<f64>() / (b + 1 - a) as f64;
        assert!((mean - 1.2).abs() < 0.03, "{mean}");
        assert!(u[a] > 5.0 && u[a] < 6.0, "start {}", u[a]);
        assert!(u[b] > 8.0 && u[b] < 9.0, "end {}", u[b]);
    }

    #[test]
    fn noise_of_two_errors_does_not_split_a_plateau() {
        let u: Vec<f64> = (0..100).map(|i| i as f64 * 0.05).collect();
        // ±2σ alternating about 1, with σ = 0.1: far outside a 5% band, inside 3σ of the
        // running mean.
        let s: Vec<f64> = (0..100)
            .map(|i| 1.0 + if i % 2 == 0 { 0.2 } else { -0.2 })
            .collect();
        let sigma = vec![0.1; 100];
        let (a, b) = longest_flat(&u, &s, &sigma, &[true; 100], 0, 0.05, 1.0).unwrap();
        assert_eq!((a, b), (0, 99));
    }

    #[test]
    fn the_haff_peak_is_found_before_the_fall_and_not_without_one() {
        let u: Vec<f64> = (0..300).map(|i| i as f64 * 0.04).collect();
        let s = crossover(&u);
        let ok = vec![true; u.len()];
        let peak = haff_peak(&s, &ok, 0.05).unwrap();
        assert!(u[peak] < 5.0, "{}", u[peak]);
        let rising: Vec<f64> = u.iter().map(|x| 2.0 * x / (x + 1.0)).collect();
        assert_eq!(haff_peak(&rising, &ok, 0.05), None);
    }

    #[test]
    fn kinetic_haff_time_of_a_dilute_2d_gas() {
        // φ = 0.02, e = 0.9: Z − 1 = 1.00005/0.98² − 1 = 0.041285, ω₀ = 4 (Z − 1)/√(π·π/4)
        // = 0.105133, t₀ = 4/(0.19 ω₀) = 200.25.
        let t0 = kinetic_haff_time(2, 0.02, 0.9).unwrap();
        assert!((t0 - 200.25).abs() < 0.01, "{t0}");
        assert_eq!(kinetic_haff_time(2, 0.02, 1.0), None);
    }
}
