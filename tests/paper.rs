//! `clump paper`: the target files, their validation, and two exponents the paper's method
//! must recover from small ensembles.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use clump::cli::paper::preset::{self, BUILTIN, FigureKind, Scale};

fn clump(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_clump"))
        .args(args)
        .output()
        .expect("clump runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("paper")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn every_builtin_target_parses_and_validates() {
    for (name, _) in BUILTIN {
        for scale in [Scale::Quick, Scale::Paper] {
            let target = preset::load(name, scale, None, 1)
                .unwrap_or_else(|e| panic!("{name} at the {scale} scale: {e}"));
            assert!(!target.cases.is_empty(), "{name}");
            for case in &target.cases {
                assert!(case.runs >= 1, "{name}: {}", case.label);
            }
        }
    }
    let paper = |name| preset::load(name, Scale::Paper, None, 1).unwrap();
    // φ as simulated, N x_d / L^d, to the precision of the target files.
    let phis = |t: &preset::Target| -> Vec<f64> {
        t.cases
            .iter()
            .map(|c| (c.plan.sim.phi * 1e9).round() / 1e9)
            .collect()
    };
    let table1 = paper("table1");
    assert_eq!(phis(&table1), [0.004, 0.08, 0.24, 0.31, 0.4, 0.44]);
    assert!(table1.cases.iter().all(|c| c.plan.sim.n == 100_000
        && c.plan.sim.dim == 2
        && c.reference.theta.is_some()
        && c.reference.zeta.is_some()));
    let table2 = paper("table2");
    assert_eq!(phis(&table2), [0.003, 0.05, 0.16, 0.21, 0.26]);
    // The paper's granular gases: (d, φ, L) = (1, 0.3, 32768), (2, 0.3, 512), (3, 0.1, 120).
    let fig11 = paper("fig11");
    let systems: Vec<(usize, f64, f64)> = fig11
        .cases
        .iter()
        .map(|c| {
            (
                c.plan.sim.dim,
                (c.plan.sim.phi * 100.0).round() / 100.0,
                c.plan.sim.box_len,
            )
        })
        .collect();
    assert_eq!(
        systems,
        [(1, 0.3, 32768.0), (2, 0.3, 512.0), (3, 0.1, 120.0)]
    );
    // --runs overrides every case, and the quick scale is smaller.
    let quick = preset::load("table2", Scale::Quick, Some(3), 1).unwrap();
    assert!(
        quick
            .cases
            .iter()
            .all(|c| c.runs == 3 && c.plan.sim.n < 100_000)
    );
    assert!(
        paper("fig12")
            .figures
            .iter()
            .any(|f| f.kind == FigureKind::ZetaI && f.cases.len() == 1)
    );
}

/// Runs `clump paper` on a target file written into `dir`; returns the output.
fn paper_file(dir: &Path, name: &str, text: &str, extra: &[&str]) -> Output {
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let mut args = vec![
        "paper",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    clump(&args)
}

const GOOD: &str = r#"
title = "t"
description = "d"
model = "bam"
dim = 2
[scale.quick]
n = 1000
runs = 1
t_end = 10
[scale.paper]
n = 1000
runs = 1
t_end = 10
[[case]]
phi = 0.2
"#;

fn refused(dir: &Path, text: &str, wanted: &[&str]) {
    let output = paper_file(dir, "bad", text, &["--dry-run"]);
    assert_eq!(output.status.code(), Some(2), "{text}");
    let message = String::from_utf8_lossy(&output.stderr);
    assert_eq!(message.trim().lines().count(), 1, "one sentence: {message}");
    for w in wanted {
        assert!(message.contains(w), "'{w}' missing from: {message}");
    }
}

#[test]
fn bad_target_files_are_refused_with_the_key_and_the_allowed_values() {
    let dir = scratch("bad");
    assert!(
        paper_file(&dir, "good", GOOD, &["--dry-run"])
            .status
            .success()
    );
    refused(
        &dir,
        &GOOD.replace("phi = 0.2", "phii = 0.2"),
        &["bad.toml", "line 15", "phii", "`phi`", "`label`"],
    );
    refused(
        &dir,
        &GOOD.replace("\"bam\"", "\"bamm\""),
        &["bad.toml", "model", "bamm", "`bam`", "`ggm`"],
    );
    refused(
        &dir,
        &GOOD.replace("phi = 0.2", "phi = 0.9"),
        &["bad.toml", "phi = 0.9", "0.7"],
    );
    refused(
        &dir,
        &GOOD.replace(
            "runs = 1\nt_end = 10\n[scale.paper]",
            "t_end = 10\n[scale.paper]",
        ),
        &["bad.toml", "scale.quick.runs"],
    );
    refused(
        &dir,
        &format!("{GOOD}[[figure]]\nkind = \"energyy\"\nfile = \"e.png\"\ntitle = \"x\"\n"),
        &["bad.toml", "energyy", "`energy`", "`theta_i`"],
    );
    let output = clump(&["paper", "table9", "--dry-run"]);
    assert_eq!(output.status.code(), Some(2));
    let message = String::from_utf8_lossy(&output.stderr);
    assert!(
        message.contains("table9") && message.contains("table1, table2"),
        "{message}"
    );
}

/// The exponents report of the one case of a target run by `clump paper`.
fn exponents(dir: &Path, name: &str, text: &str) -> serde_json::Value {
    let output = paper_file(dir, name, text, &[]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report = std::fs::read_to_string(dir.join("out").join(format!("{name}.md"))).unwrap();
    assert!(report.contains("| case | θ | ζ |"), "{report}");
    let runs = dir.join("out/runs");
    let case = std::fs::read_dir(&runs)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let json = std::fs::read_to_string(case.join("analysis/exponents.json")).unwrap();
    serde_json::from_str(&json).unwrap()
}

fn num(v: &serde_json::Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} in {v}"))
}

/// The error bar of a number from the analysis: its statistical (jackknife) and fit-range
/// errors in quadrature, both measured from the data (see `analysis::exponents`).
fn total(stat: f64, sys: f64) -> f64 {
    (stat * stat + sys * sys).sqrt()
}

#[test]
fn dense_2d_aggregation_obeys_hyperscaling() {
    let dir = scratch("dense-2d");
    let target = r#"
title = "dense 2D BAM"
description = "θ + ζ = 2"
model = "bam"
dim = 2
[scale.quick]
n = 50_000
runs = 8
t_end = 1e8
[scale.paper]
n = 50_000
runs = 8
t_end = 1e8
[[case]]
phi = 0.44
[[figure]]
kind = "theta_i"
file = "theta_i.png"
title = "θᵢ"
"#;
    let r = exponents(&dir, "dense", target);
    let (sum, stat, sys) = (
        num(&r, "hyperscaling_sum") / 2.0,
        num(&r, "hyperscaling_sum_err") / 2.0,
        num(&r, "hyperscaling_sum_sys") / 2.0,
    );
    let err = total(stat, sys);
    eprintln!(
        "dense 2D BAM: θ = {:.4} ± {:.4} [{:.4}], ζ = {:.4} ± {:.4} [{:.4}], θ + ζ = {sum:.4} ± \
         {stat:.4} [{sys:.4}] (total ± {err:.4}, {:.1}σ from 2)",
        num(&r, "theta"),
        num(&r, "theta_err"),
        num(&r, "theta_sys"),
        num(&r, "zeta"),
        num(&r, "zeta_err"),
        num(&r, "zeta_sys"),
        (sum - 2.0).abs() / err
    );
    assert!(err > 0.0 && err < 0.05, "error bar {err}");
    assert!((sum - 2.0).abs() <= 3.0 * err, "θ + ζ = {sum} ± {err}");
    let png = std::fs::metadata(dir.join("out/dense/theta_i.png")).unwrap();
    assert!(png.len() > 10_000, "the figure has content");
}

#[test]
fn one_dimensional_aggregation_has_the_exact_exponents() {
    let dir = scratch("bam-1d");
    let target = r#"
title = "1D BAM"
description = "θ = ζ = 2/3"
model = "bam"
dim = 1
[scale.quick]
n = 100_000
runs = 8
t_end = 1e8
[scale.paper]
n = 100_000
runs = 8
t_end = 1e8
[[case]]
phi = 0.3
"#;
    let r = exponents(&dir, "one", target);
    for key in ["theta", "zeta"] {
        let (v, stat, sys) = (
            num(&r, key),
            num(&r, &format!("{key}_err")),
            num(&r, &format!("{key}_sys")),
        );
        let e = total(stat, sys);
        eprintln!(
            "1D BAM: {key} = {v:.4} ± {stat:.4} [{sys:.4}] (total ± {e:.4}, {:.1}σ from 2/3)",
            (v - 2.0 / 3.0).abs() / e
        );
        assert!(e > 0.0 && e < 0.03, "{key} error bar {e}");
        assert!((v - 2.0 / 3.0).abs() <= 3.0 * e, "{key} = {v} ± {e}");
    }
}
