//! The exponent analysis recovers known exponents from synthetic ensembles.
//!
//! Runs are written as run directories exactly as the engine writes them, with the forms the
//! paper derives from linear instantaneous exponents, E = (θ/A)/(1 + a0 t^θ) and
//! m = m0 + B0 t^ζ, times independent log-normal noise whose size grows as 1/√n like the
//! fluctuations of averages over n clusters.
use std::f64::consts::PI;
use std::fs;
use std::path::{Path, PathBuf};

use clap::Parser;
use clump::analysis::ensemble::find_runs;
use clump::analysis::{
    AnalysisError, AnalysisOptions, Ensemble, Interval, RangeSelect, analyze, write_ensemble,
};
use clump::cli::analyze::{AnalyzeArgs, run_analyze};
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;

const HEADER: &str =
    "t,collisions,n_particles,kinetic_energy,energy_ratio,temperature,v_rms,mean_mass,virial";

/// A fresh, empty directory under cargo's scratch space for integration tests.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("analysis")
        .join(name);
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// t = 0 and 30 samples per decade from 10⁻² to 10⁴, as the engine samples.
fn sample_times() -> Vec<f64> {
    std::iter::once(0.0)
        .chain((0..=180).map(|k| 10f64.powf(-2.0 + k as f64 / 30.0)))
        .collect()
}

/// A synthetic ensemble: exact curves and the noise put on them.
struct Synthetic {
    dim: usize,
    model: &'static str,
    energy: Box<dyn Fn(f64) -> f64>,
    mass: Box<dyn Fn(f64) -> f64>,
    /// v_rms as a function of mass.
    velocity: Box<dyn Fn(f64) -> f64>,
    particles: Box<dyn Fn(f64) -> f64>,
    /// Relative noise of E, m and v_rms at n particles: noise/√n.
    noise: f64,
}

/// BAM-like 2D series with θ = 1.08, A = 1.2, a0 = 0.5, ζ = 0.92, B0 = 0.3, z = 0.6 and
/// N = 10⁵ initial particles, so that fewer than 100 clusters remain after t ≈ 5·10³.
fn bam_2d(noise: f64) -> Synthetic {
    let m0 = PI / 4.0;
    Synthetic {
        dim: 2,
        model: "bam",
        energy: Box::new(|t| (1.08 / 1.2) / (1.0 + 0.5 * t.powf(1.08))),
        mass: Box::new(move |t| m0 + 0.3 * t.powf(0.92)),
        velocity: Box::new(move |m| 1.6 * (m / m0).powf(-0.6)),
        particles: Box::new(move |t| 1e5 * m0 / (m0 + 0.3 * t.powf(0.92))),
        noise,
    }
}

fn write_runs(dir: &Path, syn: &Synthetic, runs: usize, seed: u64) -> Vec<PathBuf> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    (0..runs)
        .map(|r| {
            let run = dir.join(format!("run-{r:03}"));
            fs::create_dir_all(&run).unwrap();
            let mut csv = String::from(HEADER) + "\n";
            for t in sample_times() {
                let n = (syn.particles)(t);
                let s = if t > 0.0 { syn.noise / n.sqrt() } else { 0.0 };
                let mut wobble = || (s * rng.sample::<f64, _>(StandardNormal)).exp();
                let e = (syn.energy)(t) * wobble();
                let m = (syn.mass)(t) * wobble();
                let v = (syn.velocity)((syn.mass)(t)) * wobble();
                csv += &format!(
                    "{t},{},{n},{},{e},{},{v},{m},0\n",
                    (t * 1e3) as u64,
                    e * 1e5,
                    e * 2.0 / syn.dim as f64
                );
            }
            fs::write(run.join("timeseries.csv"), csv).unwrap();
            let summary = format!(
                "{{\"config\": {{\"dim\": {}, \"model\": \"{}\"}}}}",
                syn.dim, syn.model
            );
            fs::write(run.join("summary.json"), summary).unwrap();
            run
        })
        .collect()
}

fn args(dirs: Vec<PathBuf>, out: &Path) -> AnalyzeArgs {
    AnalyzeArgs {
        out: Some(out.to_path_buf()),
        no_plots: true,
        ..AnalyzeArgs::for_dirs(dirs)
    }
}

#[test]
fn bam_like_ensemble_gives_its_exponents_with_honest_errors() {
    let dir = scratch("bam");
    write_runs(&dir, &bam_2d(0.5), 8, 1);
    let out = dir.join("out");
    let report = run_analyze(&args(vec![dir.clone()], &out)).unwrap();
    assert_eq!((report.runs, report.dim), (8, 2));
    // Bias allowance: the window's own smoothing, well below the statistical error here.
    let close = |got: f64, err: f64, want: f64, name: &str| {
        assert!(
            (got - want).abs() < 4.0 * err + 2e-3,
            "{name} = {got} ± {err}, expected {want}"
        );
        assert!(err > 0.0 && err < 0.05, "{name} error {err}");
    };
    close(report.theta, report.theta_err, 1.08, "θ");
    close(report.a, report.a_err, 1.2, "A");
    close(report.zeta, report.zeta_err, 0.92, "ζ");
    close(report.z, report.z_err, 0.6, "z");
    close(
        report.hyperscaling_sum,
        report.hyperscaling_sum_err,
        2.0 * 0.92 + 2.0 * 1.08,
        "2ζ + dθ",
    );
    assert!((report.cpy - 1.0).abs() < 1e-12 && report.hyperscaling_target == 4.0);
    assert!((report.m0 - PI / 4.0).abs() < 1e-12);

    // The automatic θ range starts where E drops below 0.5 and ends where n < 100.
    let tr = &report.theta_range;
    assert_eq!(tr.selection, "automatic");
    assert!(tr.max <= 0.5 && tr.max > 0.4, "{tr:?}");
    assert!(tr.t_max < 5.3e3 && tr.t_max > 2e3, "{tr:?}");
    assert!(report.zeta_range.t_max < 5.3e3, "{:?}", report.zeta_range);

    let ef = report.energy_fit.as_ref().unwrap();
    assert!(
        (ef.a0 - 0.5).abs() < 0.05 && ef.rms_log_residual < 0.02,
        "{ef:?}"
    );
    let free = report.energy_fit_free.as_ref().unwrap();
    assert!((free.theta - 1.08).abs() < 0.03, "{free:?}");
    let mf = report.mass_fit.as_ref().unwrap();
    assert!(
        (mf.b0 - 0.3).abs() < 0.03 && mf.rms_log_residual < 0.02,
        "{mf:?}"
    );

    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("exponents.json")).unwrap()).unwrap();
    for key in [
        "theta",
        "theta_err",
        "zeta",
        "zeta_err",
        "z",
        "hyperscaling_sum",
        "dim",
        "theta_range",
        "zeta_range",
        "A",
        "cpy",
        "zeta_from_z",
        "runs",
    ] {
        assert!(!json[key].is_null(), "exponents.json lacks {key}");
    }
    for table in ["ensemble.csv", "instantaneous.csv", "fits.csv"] {
        let text = fs::read_to_string(out.join(table)).unwrap();
        assert_eq!(
            text.lines().count(),
            if table == "ensemble.csv" { 183 } else { 182 }
        );
    }
}

#[test]
fn noiseless_exponents_are_exact_to_the_window_bias() {
    let dir = scratch("exact");
    let runs = write_runs(&dir, &bam_2d(0.0), 1, 0);
    let ens = Ensemble::load(&runs).unwrap();
    let a = analyze(&ens, &AnalysisOptions::default()).unwrap();
    let r = &a.report;
    assert!((r.theta - 1.08).abs() < 1e-3, "θ = {}", r.theta);
    assert!((r.a - 1.2).abs() < 2e-3, "A = {}", r.a);
    assert!((r.zeta - 0.92).abs() < 1e-3, "ζ = {}", r.zeta);
    assert!((r.z - 0.6).abs() < 1e-9, "z = {}", r.z);
    assert!(r.error_method.contains("one run"));
    assert!(r.notes.iter().any(|n| n.contains("single run")));
    // θ_i is −d ln E/d ln t, checked pointwise against the exact derivative at the window
    // centre; ζ_i likewise.
    let c = &a.curves;
    for i in 0..c.t.len() {
        let (theta_i, zeta_i) = (c.local.theta_i[i], c.local.zeta_i[i]);
        if theta_i.is_nan() {
            continue;
        }
        let x = 0.5 * c.t[i].powf(1.08);
        assert!(
            (theta_i - 1.08 * x / (1.0 + x)).abs() < 5e-3,
            "t = {}",
            c.t[i]
        );
        let b = 0.3 * c.t[i].powf(0.92);
        assert!(
            (zeta_i - 0.92 * b / (PI / 4.0 + b)).abs() < 5e-3,
            "t = {}",
            c.t[i]
        );
    }
}

#[test]
fn jackknife_errors_match_the_spread_of_independent_ensembles() {
    let dir = scratch("spread");
    let (ensembles, runs) = (24, 6);
    let mut theta = Vec::new();
    let mut zeta = Vec::new();
    for e in 0..ensembles {
        let sub = dir.join(format!("ens-{e}"));
        let dirs = write_runs(&sub, &bam_2d(0.5), runs, 100 + e as u64);
        let r = analyze(&Ensemble::load(&dirs).unwrap(), &AnalysisOptions::default())
            .unwrap()
            .report;
        theta.push((r.theta, r.theta_err));
        zeta.push((r.zeta, r.zeta_err));
    }
    for (name, xs, want) in [("θ", &theta, 1.08), ("ζ", &zeta, 0.92)] {
        let n = xs.len() as f64;
        let mean = xs.iter().map(|x| x.0).sum::<f64>() / n;
        let spread = (xs.iter().map(|x| (x.0 - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let rms_err = (xs.iter().map(|x| x.1 * x.1).sum::<f64>() / n).sqrt();
        // With 24 ensembles the spread itself is known to about 15 %.
        let ratio = rms_err / spread;
        assert!(
            (0.6..1.6).contains(&ratio),
            "{name}: jackknife error {rms_err} against spread {spread}"
        );
        assert!(
            (mean - want).abs() < 4.0 * spread / n.sqrt() + 2e-3,
            "{name}: mean {mean} ± {}",
            spread / n.sqrt()
        );
    }
}

#[test]
fn haff_cooling_has_instantaneous_exponent_two() {
    // The homogeneous cooling state: E = (1 + t/t0)⁻², so θ_i = 2(t/t0)/(1 + t/t0) → 2.
    let dir = scratch("haff");
    let syn = Synthetic {
        dim: 3,
        model: "ggm",
        energy: Box::new(|t| (1.0 + t / 2.0).powi(-2)),
        mass: Box::new(|t| PI / 6.0 + 0.2 * t.powf(0.6)),
        velocity: Box::new(|m| m.powf(-0.3)),
        particles: Box::new(|_| 1e4),
        noise: 0.0,
    };
    let runs = write_runs(&dir, &syn, 1, 0);
    let a = analyze(&Ensemble::load(&runs).unwrap(), &AnalysisOptions::default()).unwrap();
    let c = &a.curves;
    for i in 0..c.t.len() {
        if c.local.theta_i[i].is_finite() {
            let x = c.t[i] / 2.0;
            assert!((c.local.theta_i[i] - 2.0 * x / (1.0 + x)).abs() < 5e-3);
        }
    }
    assert!(
        (a.report.theta - 2.0).abs() < 0.03,
        "θ = {}",
        a.report.theta
    );
    assert!((a.report.zeta - 0.6).abs() < 2e-3, "ζ = {}", a.report.zeta);
    assert!(a.report.notes.iter().any(|n| n.contains("GGM")));
}

#[test]
fn ensemble_csv_holds_means_errors_and_run_count() {
    let dir = scratch("ensemble");
    let runs = write_runs(&dir, &bam_2d(0.5), 3, 7);
    let ens = write_ensemble(std::slice::from_ref(&dir), &dir.join("out")).unwrap();
    assert_eq!(ens.run_dirs, runs);
    let text = fs::read_to_string(dir.join("out/ensemble.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        format!("{HEADER},energy_ratio_err,mean_mass_err,runs")
    );
    let row: Vec<f64> = lines
        .nth(100)
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let e: Vec<f64> = runs
        .iter()
        .map(|r| {
            let t = fs::read_to_string(r.join("timeseries.csv")).unwrap();
            t.lines()
                .nth(101)
                .unwrap()
                .split(',')
                .nth(4)
                .unwrap()
                .parse()
                .unwrap()
        })
        .collect();
    let mean = e.iter().sum::<f64>() / 3.0;
    let err = (e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 2.0 / 3.0).sqrt();
    assert!((row[4] - mean).abs() < 1e-12 * mean);
    assert!((row[9] - err).abs() < 1e-9 * err);
    assert_eq!(row[11], 3.0);
}

fn error_of(result: Result<impl std::fmt::Debug, AnalysisError>) -> String {
    result.unwrap_err().to_string()
}

#[test]
fn bad_input_gets_one_clear_sentence() {
    let dir = scratch("bad");
    let good = write_runs(&dir.join("a"), &bam_2d(0.5), 2, 3);

    // Different sample times.
    let other = dir.join("b/run-000");
    fs::create_dir_all(&other).unwrap();
    let shifted: Vec<String> = fs::read_to_string(good[0].join("timeseries.csv"))
        .unwrap()
        .lines()
        .enumerate()
        .map(|(i, line)| {
            if i == 5 {
                let (_, rest) = line.split_once(',').unwrap();
                format!("0.0123,{rest}")
            } else {
                line.to_string()
            }
        })
        .collect();
    let shifted = shifted.join("\n") + "\n";
    fs::write(other.join("timeseries.csv"), shifted).unwrap();
    let msg = error_of(Ensemble::load(&[good[0].clone(), other.clone()]));
    assert!(msg.contains("does not share the sample times"), "{msg}");

    // A missing column.
    let broken = dir.join("c");
    fs::create_dir_all(&broken).unwrap();
    fs::write(broken.join("timeseries.csv"), "t,energy_ratio\n0,1\n").unwrap();
    let msg = error_of(Ensemble::load(std::slice::from_ref(&broken)));
    assert!(msg.contains("column 'mean_mass' is missing"), "{msg}");

    // Not a run directory.
    let msg = error_of(find_runs(&[dir.join("c/nothing")]));
    assert!(msg.contains("cannot read"), "{msg}");
    let empty = scratch("bad-empty");
    let msg = error_of(find_runs(std::slice::from_ref(&empty)));
    assert!(msg.contains("neither a run directory"), "{msg}");

    // No dimension anywhere.
    fs::remove_file(good[0].join("summary.json")).unwrap();
    fs::remove_file(good[1].join("summary.json")).unwrap();
    let ens = Ensemble::load(&good).unwrap();
    let msg = error_of(analyze(&ens, &AnalysisOptions::default()));
    assert!(msg.contains("--dim"), "{msg}");
    let with_dim = AnalysisOptions {
        dim: Some(2),
        ..AnalysisOptions::default()
    };
    assert!(analyze(&ens, &with_dim).is_ok());

    // Ranges that select too little, and a window that is no window.
    let narrow = AnalysisOptions {
        theta: RangeSelect::Value(Interval {
            lo: 0.1,
            hi: 0.1001,
        }),
        ..with_dim.clone()
    };
    let msg = error_of(analyze(&ens, &narrow));
    assert!(
        msg.contains("--theta-range") && msg.contains("at least 3"),
        "{msg}"
    );
    let strict = AnalysisOptions {
        min_particles: 1e9,
        ..with_dim.clone()
    };
    let msg = error_of(analyze(&ens, &strict));
    assert!(msg.contains("--min-particles"), "{msg}");
    let window = AnalysisOptions {
        window: 1.0,
        ..with_dim
    };
    let msg = error_of(analyze(&ens, &window));
    assert!(msg.contains("--window"), "{msg}");
}

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    analyze: AnalyzeArgs,
}

#[test]
fn command_line_flags_parse_and_reject_bad_values() {
    let cli = Cli::try_parse_from([
        "clump",
        "runs",
        "--theta-range",
        "0.001,0.4",
        "--zeta-time",
        "10,1000",
        "--dim",
        "3",
    ])
    .unwrap();
    assert_eq!(
        cli.analyze.theta_range,
        Some(Interval { lo: 0.001, hi: 0.4 })
    );
    assert_eq!(
        cli.analyze.zeta_time,
        Some(Interval {
            lo: 10.0,
            hi: 1000.0
        })
    );
    assert_eq!(cli.analyze.dim, Some(3));
    for bad in [
        vec!["clump", "runs", "--theta-range", "0.4"],
        vec!["clump", "runs", "--dim", "4"],
        vec![
            "clump",
            "runs",
            "--theta-range",
            "0,1",
            "--theta-time",
            "1,2",
        ],
        vec!["clump"],
    ] {
        assert!(Cli::try_parse_from(&bad).is_err(), "{bad:?}");
    }
    let err = Cli::try_parse_from(["clump", "runs", "--zeta-range", "2,1"])
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("--zeta-range") && err.contains("LO < HI"),
        "{err}"
    );
}

#[test]
fn figures_are_drawn_with_embedded_text() {
    let dir = scratch("plots");
    write_runs(&dir, &bam_2d(0.5), 4, 11);
    let out = dir.join("out");
    let mut a = args(vec![dir.clone()], &out);
    a.no_plots = false;
    run_analyze(&a).unwrap();
    for name in [
        "energy.png",
        "mass.png",
        "theta_i.png",
        "zeta_i.png",
        "vrms_mass.png",
    ] {
        let img = image::open(out.join(name)).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (1100, 800), "{name}");
        let pixels: Vec<&image::Rgb<u8>> = img.pixels().collect();
        let non_white = pixels.iter().filter(|p| p.0 != [255, 255, 255]).count();
        let frac = non_white as f64 / pixels.len() as f64;
        assert!(
            frac > 0.02 && frac < 0.6,
            "{name}: {frac} of the pixels are drawn"
        );
        // The fit lines and markers are red; text is anti-aliased, so grey levels abound.
        assert!(
            pixels.iter().any(|p| p.0 == [214, 39, 40]),
            "{name}: no fit drawn"
        );
        let greys = pixels
            .iter()
            .filter(|p| p.0[0] == p.0[1] && p.0[1] == p.0[2] && p.0[0] > 20 && p.0[0] < 235)
            .count();
        assert!(greys > 500, "{name}: no anti-aliased text");
    }
}

#[test]
fn a_late_finite_size_bend_ends_the_automatic_range() {
    // Finite size makes the late decay faster: E·exp(−(t/t_fs)²) adds 2(t/t_fs)² to θ_i.
    // With the particle number held fixed only the linearity test can find the bend.
    let dir = scratch("bend");
    let mut syn = bam_2d(0.5);
    syn.energy =
        Box::new(|t| (1.08 / 1.2) / (1.0 + 0.5 * t.powf(1.08)) * (-(t / 1e3).powi(2)).exp());
    syn.particles = Box::new(|_| 1e5);
    let dirs = write_runs(&dir, &syn, 6, 5);
    let r = analyze(&Ensemble::load(&dirs).unwrap(), &AnalysisOptions::default())
        .unwrap()
        .report;
    // Where the bend has raised θ_i by 0.02 (t = 100) the range must have ended. What is
    // left of the bend inside the range is a systematic error, which the range systematic
    // (not the statistical error) has to cover.
    assert!(r.theta_range.t_max < 100.0, "{:?}", r.theta_range);
    assert!(r.theta_range.points >= 24, "{:?}", r.theta_range);
    assert!(
        (r.theta - 1.08).abs() < 4.0 * r.theta_err + 2.0 * r.theta_sys,
        "θ = {} ± {} ± {}",
        r.theta,
        r.theta_err,
        r.theta_sys
    );
}

#[test]
fn runs_of_unequal_length_are_cut_to_the_shared_samples() {
    let dir = scratch("unequal");
    let dirs = write_runs(&dir, &bam_2d(0.5), 2, 9);
    let path = dirs[1].join("timeseries.csv");
    let text = fs::read_to_string(&path).unwrap();
    let kept: Vec<&str> = text.lines().take(150).collect();
    fs::write(&path, kept.join("\n") + "\n").unwrap();
    let ens = Ensemble::load(&dirs).unwrap();
    assert_eq!(ens.num_samples(), 149);
    assert!(
        ens.notes[0].contains("between 149 and 182 samples"),
        "{:?}",
        ens.notes
    );
}

#[test]
fn a_crossover_in_the_mass_growth_is_left_out_of_the_zeta_range() {
    // m = m0 + B0 t^ζ / (1 + (τ/t)²)^((ζ − ζ₁)/2): the growth exponent crosses over from ζ₁ to
    // ζ around t = τ, so that ζ_i is not the straight line ζ(1 − m0/m) of m = m0 + B0 t^ζ
    // until 1/m ≈ 0.05 (the dense 2D BAM, too, has a crossover that bends ζ_i against 1/m).
    // A straight line through all of the growth misreads ζ.
    let dir = scratch("late-crossover");
    let (zeta, zeta1, tau) = (0.98, 0.9, 100.0);
    let m0 = PI / 4.0;
    let mass = move |t: f64| {
        m0 + 0.3 * t.powf(zeta) / (1.0 + (tau / t).powi(2)).powf(0.5 * (zeta - zeta1))
    };
    let mut syn = bam_2d(0.5);
    syn.mass = Box::new(mass);
    syn.particles = Box::new(move |t| 1e5 * m0 / mass(t));
    let dirs = write_runs(&dir, &syn, 8, 11);
    let ens = Ensemble::load(&dirs).unwrap();
    let auto = analyze(&ens, &AnalysisOptions::default()).unwrap().report;
    let all = analyze(
        &ens,
        &AnalysisOptions {
            zeta: RangeSelect::Value(Interval {
                lo: auto.zeta_range.min,
                hi: 0.5,
            }),
            ..AnalysisOptions::default()
        },
    )
    .unwrap()
    .report;
    let total = (auto.zeta_err.powi(2) + auto.zeta_sys.powi(2)).sqrt();
    eprintln!(
        "late crossover: ζ = {:.4} ± {:.4} [{:.4}] from 1/m ≤ {:.4} (straight from {:?}); \
         all of 1/m ≤ 0.5: {:.4} ± {:.4}",
        auto.zeta,
        auto.zeta_err,
        auto.zeta_sys,
        auto.zeta_range.max,
        auto.zeta_range.linear_max,
        all.zeta,
        all.zeta_err
    );
    // A line through all of the growth is biased well beyond its statistical error: the
    // situation the range choice is for.
    assert!((all.zeta - zeta).abs() > 3.0 * all.zeta_err, "{all:?}");
    // The automatic range starts after the crossover, and its total error (statistical and
    // range) covers the truth.
    assert!(auto.zeta_range.max < 0.1, "{:?}", auto.zeta_range);
    assert!(
        (auto.zeta - zeta).abs() < 3.0 * total,
        "ζ = {} ± {total}",
        auto.zeta
    );
    assert!(total < 0.05, "{total}");
}
