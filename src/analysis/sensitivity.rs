//! How ζ (and ζ_ics) of the granular gas move with the cluster definition.
//!
//! A GGM run writes `clusters.csv` next to `timeseries.csv`: the mean cluster mass at the same
//! sample times under the run's own definition and under φ_c × 0.8, × 1.2 and the grid cell
//! × 0.5, × 2 (see [`crate::observe::sensitivity`]). Each variant replaces `mean_mass` in the
//! ensemble and is fitted over the samples of the baseline's ζ fit (the same times), so that
//! a shift measures the definition, not a different choice of range. The shifts' errors are
//! jackknifed over runs on the differences: the variants are measured on the same
//! configurations, so their fluctuations largely cancel in the shift.
use std::path::Path;

use super::AnalysisError;
use super::ensemble::{Ensemble, TIME_TOLERANCE, read_columns, write_csv};
use super::exponents::analyze;
use super::local::jackknife_error;
use super::options::{AnalysisOptions, Interval, RangeSelect};
use super::report::{ExponentReport, Sensitivity, Variant};
use crate::observe::sensitivity::{CLUSTERS_FILE, VARIANTS};

/// ζ and ζ_ics of one leave-one-run-out sample.
type LeftOut = (f64, Option<f64>);

/// The sensitivity of `baseline` (the analysis of `ens`) to the cluster definition, or `None`
/// when not every run has a `clusters.csv` (aggregation, or runs of older versions).
pub fn cluster_sensitivity(
    ens: &Ensemble,
    opts: &AnalysisOptions,
    baseline: &ExponentReport,
) -> Result<Option<Sensitivity>, AnalysisError> {
    let paths: Vec<_> = ens.run_dirs.iter().map(|d| d.join(CLUSTERS_FILE)).collect();
    if !paths.iter().all(|p| p.is_file()) {
        return Ok(None);
    }
    let times = ens
        .run_column("t")
        .expect("t is a required column of every run");
    let mut required = vec!["t"];
    required.extend(VARIANTS.iter().map(|v| v.0));
    // per_variant[v][r]: variant v's mean mass in run r.
    let mut per_variant = vec![Vec::new(); VARIANTS.len()];
    for (path, run_t) in paths.iter().zip(&times) {
        let (header, data) = read_columns(path, &required)?;
        let col = |name: &str| &data[header.iter().position(|h| h == name).expect("required")];
        let t = col("t");
        if t.len() < run_t.len() {
            return Err(AnalysisError::BadFile {
                path: path.clone(),
                message: format!(
                    "it has {} rows but timeseries.csv has {}; both are written at the same sample times",
                    t.len(),
                    run_t.len()
                ),
            });
        }
        if let Some(i) = (0..run_t.len())
            .find(|&i| (t[i] - run_t[i]).abs() > TIME_TOLERANCE * t[i].abs().max(run_t[i].abs()))
        {
            return Err(AnalysisError::BadFile {
                path: path.clone(),
                message: format!(
                    "row {} has t = {} but timeseries.csv has t = {}; both are written at the same sample times",
                    i + 1,
                    t[i],
                    run_t[i]
                ),
            });
        }
        for (v, (name, _, _)) in VARIANTS.iter().enumerate() {
            per_variant[v].push(col(name).clone());
        }
    }

    // The baseline's ζ samples by time, widened by the time tolerance so that its end samples
    // are inside.
    let r = &baseline.zeta_range;
    let range = Interval {
        lo: r.t_min * (1.0 - TIME_TOLERANCE),
        hi: r.t_max * (1.0 + TIME_TOLERANCE),
    };
    let widen = |lo: f64, hi: f64| Interval {
        lo: lo * (1.0 - TIME_TOLERANCE),
        hi: hi * (1.0 + TIME_TOLERANCE),
    };
    let fixed = AnalysisOptions {
        zeta: RangeSelect::Time(range),
        zeta_plateau: baseline
            .ics
            .zeta_ics_range
            .as_ref()
            .map(|p| widen(p.t_min, p.t_max)),
        ..opts.clone()
    };
    let ensembles: Vec<Ensemble> = per_variant
        .iter()
        .map(|cols| {
            ens.with_column("mean_mass", cols)
                .expect("the columns were checked against the ensemble's samples")
        })
        .collect();
    let fits: Vec<Result<ExponentReport, AnalysisError>> = ensembles
        .iter()
        .map(|e| analyze(e, &fixed).map(|a| a.report))
        .collect();
    // Leave-one-out ζ and ζ_ics of every variant, for the jackknife of the shifts.
    let k = ens.num_runs();
    let left_out: Vec<Option<Vec<LeftOut>>> = ensembles
        .iter()
        .map(|e| {
            (k > 1)
                .then(|| {
                    (0..k)
                        .map(|j| {
                            analyze(&e.without_run(j), &fixed)
                                .ok()
                                .map(|a| (a.report.zeta, a.report.ics.zeta_ics))
                        })
                        .collect::<Option<Vec<_>>>()
                })
                .flatten()
        })
        .collect();
    let base = fits[0].as_ref().ok();
    let base_zeta = base.map(|f| f.zeta);
    let base_ics = base.and_then(|f| f.ics.zeta_ics);
    let shift_error = |v: &[LeftOut], b: &[LeftOut], ics: bool| {
        let d: Option<Vec<f64>> = v
            .iter()
            .zip(b)
            .map(|(x, y)| {
                if ics {
                    Some(x.1? - y.1?)
                } else {
                    Some(x.0 - y.0)
                }
            })
            .collect();
        d.map(|d| jackknife_error(&d))
    };
    let variants = VARIANTS
        .iter()
        .zip(&fits)
        .zip(&left_out)
        .map(|((&(column, phi_c_factor, cell_factor), fit), loo)| {
            let (shift_err, ics_shift_err) = match (loo, &left_out[0]) {
                (Some(v), Some(b)) => (shift_error(v, b, false), shift_error(v, b, true)),
                _ => (None, None),
            };
            match fit {
                Ok(f) => Variant {
                    column: column.into(),
                    phi_c_factor,
                    cell_factor,
                    zeta: Some(f.zeta),
                    zeta_err: Some(f.zeta_err),
                    zeta_sys: Some(f.zeta_sys),
                    shift: base_zeta.map(|b| f.zeta - b),
                    shift_err,
                    // Without a baseline plateau there are no common samples to compare on.
                    zeta_ics: base_ics.and(f.ics.zeta_ics),
                    zeta_ics_err: base_ics.and(f.ics.zeta_ics_err),
                    zeta_ics_shift: f.ics.zeta_ics.zip(base_ics).map(|(v, b)| v - b),
                    zeta_ics_shift_err: ics_shift_err,
                    error: None,
                },
                Err(e) => Variant {
                    column: column.into(),
                    phi_c_factor,
                    cell_factor,
                    zeta: None,
                    zeta_err: None,
                    zeta_sys: None,
                    shift: None,
                    shift_err: None,
                    zeta_ics: None,
                    zeta_ics_err: None,
                    zeta_ics_shift: None,
                    zeta_ics_shift_err: None,
                    error: Some(e.to_string()),
                },
            }
        })
        .collect();
    Ok(Some(Sensitivity {
        method: format!(
            "each column of {CLUSTERS_FILE} replaces mean_mass and is fitted over the samples of the baseline's zeta fit (t = {:.4e}..{:.4e}), zeta_ics over those of its plateau; shift = zeta - zeta(mean_mass), its error jackknifed over runs on the differences",
            r.t_min, r.t_max
        ),
        variants,
    }))
}

/// Writes the sensitivity as a table, one row per variant (empty fields where a fit failed).
pub fn write_sensitivity_csv(s: &Sensitivity, path: &Path) -> Result<(), AnalysisError> {
    let header = [
        "column",
        "phi_c_factor",
        "cell_factor",
        "zeta",
        "zeta_err",
        "zeta_sys",
        "shift",
        "shift_err",
        "zeta_ics",
        "zeta_ics_err",
        "zeta_ics_shift",
        "zeta_ics_shift_err",
    ]
    .map(String::from);
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    let rows: Vec<Vec<String>> = s
        .variants
        .iter()
        .map(|v| {
            vec![
                v.column.clone(),
                v.phi_c_factor.to_string(),
                v.cell_factor.to_string(),
                opt(v.zeta),
                opt(v.zeta_err),
                opt(v.zeta_sys),
                opt(v.shift),
                opt(v.shift_err),
                opt(v.zeta_ics),
                opt(v.zeta_ics_err),
                opt(v.zeta_ics_shift),
                opt(v.zeta_ics_shift_err),
            ]
        })
        .collect();
    write_csv(path, &header, &rows)
}
