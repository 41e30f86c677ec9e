//! The granular gas's cluster-definition variants: `clump run` writes them to clusters.csv at
//! the samples of timeseries.csv, and `clump analyze` reports ζ for each.
mod common;

use std::f64::consts::PI;
use std::fs;
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

use clump::cli::analyze::{AnalyzeArgs, run_analyze};
use common::{LONG_GGM, clump, command, scratch_dir, signal_once_written, stderr};
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;

const CLUSTERS_HEADER: &str =
    "t,mean_mass,mean_mass_phi_c_0.8x,mean_mass_phi_c_1.2x,mean_mass_cell_0.5x,mean_mass_cell_2x";
const TIMESERIES_HEADER: &str =
    "t,collisions,n_particles,kinetic_energy,energy_ratio,temperature,v_rms,mean_mass,virial";

fn run(out: &Path, system: &[&str]) {
    let mut args = vec!["run", "--t-end", "20", "--quiet", "--force", "--out"];
    args.push(out.to_str().unwrap());
    args.extend_from_slice(system);
    let result = clump(&args);
    assert!(result.status.success(), "{}", stderr(&result));
}

/// The rows of a CSV file as fields, exactly as written (header first).
fn fields(path: &Path) -> Vec<Vec<String>> {
    fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.split(',').map(String::from).collect())
        .collect()
}

#[test]
fn a_granular_gas_run_writes_every_cluster_definition_at_the_sample_times() {
    let out = scratch_dir("ggm-run");
    run(
        &out,
        &[
            "--model", "ggm", "--dim", "2", "--phi", "0.3", "--n", "2000", "--e", "0.8",
        ],
    );
    let clusters = fields(&out.join("clusters.csv"));
    let series = fields(&out.join("timeseries.csv"));
    assert_eq!(clusters[0].join(","), CLUSTERS_HEADER);
    assert_eq!(series[0].join(","), TIMESERIES_HEADER);
    assert_eq!(clusters.len(), series.len());
    let mass_col = 7;
    for (c, s) in clusters[1..].iter().zip(&series[1..]) {
        assert_eq!(c[0], s[0], "sample times differ");
        assert_eq!(c[1], s[mass_col], "the baseline differs from mean_mass");
        for v in &c[1..] {
            let v: f64 = v.parse().unwrap();
            assert!(v.is_finite() && v >= 0.0);
        }
    }
    // The variants are different definitions, not copies of the baseline.
    let last = clusters.last().unwrap();
    assert!(last[2..].iter().any(|v| *v != last[1]));

    let bam = scratch_dir("bam-run");
    run(
        &bam,
        &[
            "--model", "bam", "--dim", "2", "--phi", "0.1", "--n", "2000",
        ],
    );
    assert!(!bam.join("clusters.csv").exists());
}

/// Synthetic 2D GGM-like runs (m = m0 + B0 t^ζ with ζ = 0.6, noisy) whose clusters.csv holds
/// the baseline, two variants that rescale it (ζ unchanged) and two that raise it to a power
/// p (ζ times p).
fn write_synthetic(dir: &Path, runs: usize, with_clusters: bool) {
    let m0 = PI / 4.0;
    let mut rng = Pcg64Mcg::seed_from_u64(7);
    let times: Vec<f64> = std::iter::once(0.0)
        .chain((0..=180).map(|k| 10f64.powf(-2.0 + k as f64 / 30.0)))
        .collect();
    for r in 0..runs {
        let run = dir.join(format!("run-{r:03}"));
        fs::create_dir_all(&run).unwrap();
        let mut series = String::from(TIMESERIES_HEADER) + "\n";
        let mut clusters = String::from(CLUSTERS_HEADER) + "\n";
        for &t in &times {
            let n = 1e5 * m0 / (m0 + 0.3 * t.powf(0.6));
            let s = if t > 0.0 { 0.3 / n.sqrt() } else { 0.0 };
            let mut wobble = || (s * rng.sample::<f64, _>(StandardNormal)).exp();
            let e = (1.0 / 1.2) / (1.0 + 0.5 * t.powf(1.0)) * wobble();
            let m = (m0 + 0.3 * t.powf(0.6)) * wobble();
            let v = 1.6 * (m / m0).powf(-0.6);
            series += &format!("{t},0,{n},{},{e},{e},{v},{m},0\n", e * 1e5);
            clusters += &format!(
                "{t},{m},{},{},{},{}\n",
                2.0 * m,
                0.5 * m,
                m.powf(1.1),
                m.powf(0.9)
            );
        }
        fs::write(run.join("timeseries.csv"), series).unwrap();
        if with_clusters {
            fs::write(run.join("clusters.csv"), clusters).unwrap();
        }
        fs::write(
            run.join("summary.json"),
            r#"{"config": {"dim": 2, "model": "ggm"}}"#,
        )
        .unwrap();
    }
}

fn analyze_args(dir: &Path) -> AnalyzeArgs {
    AnalyzeArgs {
        out: Some(dir.join("analysis")),
        no_plots: true,
        ..AnalyzeArgs::for_dirs(vec![dir.to_path_buf()])
    }
}

#[test]
fn analyze_reports_zeta_for_every_cluster_definition() {
    let dir = scratch_dir("synthetic");
    write_synthetic(&dir, 4, true);
    let report = run_analyze(&analyze_args(&dir)).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(dir.join("analysis/exponents.json")).unwrap())
            .unwrap();
    let variants = json["sensitivity"]["variants"].as_array().unwrap();
    let columns: Vec<&str> = variants
        .iter()
        .map(|v| v["column"].as_str().unwrap())
        .collect();
    assert_eq!(columns.join(","), CLUSTERS_HEADER["t,".len()..]);
    for v in variants {
        for key in ["zeta", "zeta_err", "zeta_sys", "shift", "shift_err"] {
            assert!(v[key].is_f64(), "{}: {key} is {}", v["column"], v[key]);
        }
    }
    let value = |i: usize, key: &str| variants[i][key].as_f64().unwrap();
    // The baseline is the analysis's own ζ, refitted over the same samples.
    assert!((value(0, "zeta") - report.zeta).abs() < 1e-12);
    assert_eq!(value(0, "shift"), 0.0);
    // A constant factor on m leaves ζ_i and so ζ unchanged; a power p scales ζ by p.
    for i in [1, 2] {
        assert!(value(i, "shift").abs() < 1e-9, "{}", value(i, "shift"));
    }
    for (i, p) in [(3, 1.1), (4, 0.9)] {
        let expected = (p - 1.0) * report.zeta;
        assert!(
            (value(i, "shift") - expected).abs() < 0.01,
            "shift {} against {expected}",
            value(i, "shift")
        );
        // The variants share their noise, so the shift is far better known than ζ itself.
        assert!(value(i, "shift_err") < value(i, "zeta_err"));
    }
    // The plateau exponent moves the same way over the baseline's plateau.
    let zeta_ics = report
        .ics
        .zeta_ics
        .expect("the synthetic mass has a plateau");
    assert!((value(0, "zeta_ics") - zeta_ics).abs() < 1e-12);
    for i in [1, 2] {
        assert!(value(i, "zeta_ics_shift").abs() < 1e-9);
    }
    for (i, p) in [(3, 1.1), (4, 0.9)] {
        let expected = (p - 1.0) * zeta_ics;
        let shift = value(i, "zeta_ics_shift");
        assert!(
            (shift - expected).abs() < 0.01,
            "ζ_ics shift {shift} against {expected}"
        );
        assert!(value(i, "zeta_ics_shift_err") < value(i, "zeta_ics_err"));
    }
    let csv = fs::read_to_string(dir.join("analysis/sensitivity.csv")).unwrap();
    assert!(csv.starts_with(
        "column,phi_c_factor,cell_factor,zeta,zeta_err,zeta_sys,shift,shift_err,zeta_ics,zeta_ics_err,zeta_ics_shift,zeta_ics_shift_err\n"
    ));
    assert_eq!(csv.lines().count(), 6);
}

#[test]
fn without_clusters_csv_the_report_is_unchanged() {
    let dir = scratch_dir("no-clusters");
    write_synthetic(&dir, 3, false);
    run_analyze(&analyze_args(&dir)).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(dir.join("analysis/exponents.json")).unwrap())
            .unwrap();
    assert!(json.get("sensitivity").is_none());
    assert!(!dir.join("analysis/sensitivity.csv").exists());
}

#[test]
fn a_clusters_csv_at_other_times_is_refused_with_its_name() {
    let dir = scratch_dir("bad-times");
    write_synthetic(&dir, 2, true);
    let path = dir.join("run-001/clusters.csv");
    let text = fs::read_to_string(&path)
        .unwrap()
        .replacen("\n0.01,", "\n0.0105,", 1);
    fs::write(&path, text).unwrap();
    let message = run_analyze(&analyze_args(&dir)).unwrap_err().to_string();
    assert!(message.contains("run-001/clusters.csv"), "{message}");
    assert!(message.contains("row 2"), "{message}");
}

#[test]
fn a_resumed_run_continues_clusters_csv_byte_for_byte() {
    let spawn = |out: &Path| {
        command()
            .args(["run", "--force", "--out", out.to_str().unwrap()])
            .args(LONG_GGM)
            .args(["--quiet", "--checkpoint-every", "1e9"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("clump starts")
    };
    let reference = scratch_dir("resume-ref");
    assert!(spawn(&reference).wait().unwrap().success());
    let out = scratch_dir("resume");
    let mut child = spawn(&out);
    let series = out.join("timeseries.csv");
    signal_once_written(&mut child, &series, Duration::from_millis(300), "TERM");
    let stopped = child.wait_with_output().unwrap();
    assert_eq!(
        stopped.status.code(),
        Some(130),
        "the run should have been stopped by SIGTERM: {}",
        stderr(&stopped)
    );
    let resumed = clump(&["run", "--quiet", "--resume", out.to_str().unwrap()]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    for file in ["timeseries.csv", "clusters.csv"] {
        assert!(
            fs::read(out.join(file)).unwrap() == fs::read(reference.join(file)).unwrap(),
            "{file} differs after the resume"
        );
    }
}
