//! The plateau (ICS) exponents on simulated ensembles whose answer is known: a granular gas
//! that cools homogeneously by Haff's law, and the ballistic aggregation model, whose θ and ζ
//! the extrapolation of the instantaneous exponents gives independently.
mod common;

use std::path::Path;

use clump::analysis::ensemble::find_runs;
use clump::analysis::ics::{IcsExponents, kinetic_haff_time, plateaus};
use clump::analysis::{AnalysisOptions, Ensemble, analyze};
use common::{clump, scratch, stderr};

fn run(dir: &Path, args: &[&str]) -> Ensemble {
    let out = dir.display().to_string();
    let mut all = vec!["run", "--quiet", "--out", &out];
    all.extend_from_slice(args);
    let output = clump(&all);
    assert!(output.status.success(), "{}", stderr(&output));
    Ensemble::load(&find_runs(&[dir.to_path_buf()]).unwrap()).unwrap()
}

/// Least-squares slope of −ln E = 2 ln(1 + t/t₀) against ln t over the plateau's samples: what
/// Haff's law itself gives over the same range (it tends to 2 as t/t₀ grows).
fn haff_slope(ens: &Ensemble, ics: &IcsExponents, t0: f64) -> f64 {
    let range = ics.theta_ics_range.as_ref().unwrap();
    let t = &ens.mean[ens.column_index("t").unwrap()];
    let (x, y): (Vec<f64>, Vec<f64>) = t
        .iter()
        .filter(|&&t| t >= range.t_min && t <= range.t_max)
        .map(|&t| (t.ln(), 2.0 * (t / t0).ln_1p()))
        .unzip();
    clump::analysis::fit::fit_line(&x, &y).unwrap().slope
}

/// A dilute 2D gas (φ = 0.02, e = 0.95) in a box below the critical size of the shear
/// instability (L_c ≈ 2π/(nσ√(π(1 − e²))) = 446, here L = 313) cools homogeneously for a
/// thousand Haff times. Its local slope never falls after its rise, so the plateau is Haff's
/// own, and its exponent is the slope Haff's law has over the plateau (about 1.97, tending to
/// 2), within the plateau's errors. The fitted Haff time agrees with the kinetic theory's to
/// within its jackknife error and the Sonine correction of the cooling rate, 3|a₂|/16 = 0.35%
/// at e = 0.95 (see tests/physics.rs).
#[test]
fn a_homogeneous_gas_has_haffs_plateau() {
    let dir = scratch("haff");
    let ens = run(
        &dir,
        &[
            "--model", "ggm", "--dim", "2", "--phi", "0.02", "--n", "2500", "--e", "0.95",
            "--t-end", "4e5", "--runs", "4",
        ],
    );
    let ics = plateaus(&ens, &AnalysisOptions::default()).unwrap();
    let range = ics.theta_ics_range.as_ref().expect("a θ plateau");
    assert_eq!(range.regime, "Haff's law");
    let cooling = ics.cooling.as_ref().unwrap();
    assert_eq!(cooling.haff_end_t, None);
    assert_eq!(cooling.clustering_onset_t, None, "{cooling:?}");
    assert!(ics.zeta_ics.is_none() && ics.zeta_ics_missing.is_some());

    let t0_kinetic = kinetic_haff_time(2, 0.02, 0.95).unwrap();
    assert_eq!(cooling.haff_t0_kinetic, Some(t0_kinetic));
    let (t0, t0_err) = (cooling.haff_t0.unwrap(), cooling.haff_t0_err.unwrap());
    assert!(
        (t0 - t0_kinetic).abs() < 3.0 * t0_err + 0.0035 * t0_kinetic,
        "Haff time {t0} ± {t0_err}, kinetic theory {t0_kinetic}"
    );

    let theta = ics.theta_ics.unwrap();
    let error = ics.theta_ics_err.unwrap().hypot(ics.theta_ics_sys.unwrap());
    let expected = haff_slope(&ens, &ics, t0_kinetic);
    eprintln!(
        "θ_ics = {theta} ± {error} over t = {:.3e}..{:.3e}, Haff's law {expected}; t₀ = {t0} ± {t0_err}, kinetic {t0_kinetic}",
        range.t_min, range.t_max
    );
    assert!(
        (theta - expected).abs() < 3.0 * error,
        "θ_ics = {theta} ± {error}, Haff's law over t = {}..{} gives {expected}",
        range.t_min,
        range.t_max
    );
    assert!(expected > 1.9 && expected < 2.0, "{expected}");
}

/// In the 2D BAM both exponents are known from the extrapolation of θ_i(E) and ζ_i(1/m). The
/// plateau reads the local slopes without extrapolating: its exponent is their mean over the
/// plateau, which the extrapolation's lines give as θ − A·⟨E⟩ and ζ − C·⟨1/m⟩ over the same
/// samples. The two agree within their errors, summed linearly since they come from the same
/// runs.
#[test]
fn the_plateau_agrees_with_the_extrapolated_bam_exponents() {
    let dir = scratch("bam");
    let ens = run(
        &dir,
        &[
            "--model", "bam", "--dim", "2", "--phi", "0.1", "--n", "40000", "--t-end", "1000",
            "--runs", "6",
        ],
    );
    let a = analyze(&ens, &AnalysisOptions::default()).unwrap();
    let (r, c, ics) = (&a.report, &a.curves, &a.report.ics);
    assert!(ics.cooling.is_none(), "the BAM has no Haff's law");
    assert_eq!(ics.theta_ics_range.as_ref().unwrap().regime, "aggregation");
    let mean_over = |rows: (usize, usize), v: &dyn Fn(usize) -> f64| {
        (rows.0..=rows.1).map(v).sum::<f64>() / (rows.1 + 1 - rows.0) as f64
    };
    let theta_p = ics.theta_plateau.as_ref().unwrap();
    let zeta_p = ics.zeta_plateau.as_ref().unwrap();
    let lines = [
        (
            "θ",
            theta_p,
            r.theta - r.a * mean_over(theta_p.rows, &|i| c.energy[i]),
            r.theta_err,
            r.theta_sys,
        ),
        (
            "ζ",
            zeta_p,
            r.zeta - r.zeta_slope * mean_over(zeta_p.rows, &|i| 1.0 / c.mass[i]),
            r.zeta_err,
            r.zeta_sys,
        ),
    ];
    for (name, p, line, err, sys) in lines {
        let allowed = 2.0 * (err + p.err) + sys + p.sys;
        eprintln!(
            "{name}: plateau {} ± {} ± {}, extrapolation's line over the plateau {line} ± {err} ± {sys}",
            p.value, p.err, p.sys
        );
        assert!(
            (p.value - line).abs() < allowed,
            "{name}: plateau {} ± {} ± {}, extrapolation's line {line} ± {err} ± {sys}",
            p.value,
            p.err,
            p.sys
        );
    }
}
