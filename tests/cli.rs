//! The `clump` binary as a user meets it: outputs, determinism and bad input.

mod common;

use std::path::Path;
use std::process::Output;

use common::{clump, scratch};

fn run_into(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        "--t-end",
        "20",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    clump(&args)
}

const GGM_2D: &[&str] = &[
    "--model", "ggm", "--dim", "2", "--phi", "0.3", "--n", "2000", "--e", "0.8",
];

#[test]
fn a_run_writes_the_documented_files() {
    let out = scratch("files");
    let result = run_into(&out, GGM_2D);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,collisions,n_particles,kinetic_energy,energy_ratio,temperature,v_rms,mean_mass,virial"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    // t = 0, 30 per decade from 0.01 to 20, and t_end.
    assert_eq!(
        rows.len(),
        1 + (30.0 * (20f64 / 0.01).log10()).ceil() as usize + 1
    );
    assert_eq!(rows[0][0], 0.0);
    assert_eq!(rows[0][4], 1.0);
    assert!((rows[0][5] - 1.0).abs() < 1e-12, "kT = 1 at t = 0");
    assert_eq!(rows.last().unwrap()[0], 20.0);
    assert!(
        rows.windows(2)
            .all(|w| w[1][1] >= w[0][1] && w[1][4] <= w[0][4])
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "config",
        "version",
        "seed",
        "collisions",
        "events",
        "wall_seconds",
        "collisions_per_second",
        "final_time",
        "final_particles",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(summary["config"]["dim"], 2);
    assert_eq!(summary["final_time"], 20.0);
    assert_eq!(
        summary["collisions"].as_f64().unwrap(),
        rows.last().unwrap()[1]
    );
}

#[test]
fn the_same_seed_gives_the_same_bytes() {
    for (name, model) in [
        ("ggm", GGM_2D),
        (
            "bam",
            &[
                "--model", "bam", "--dim", "3", "--phi", "0.2", "--n", "3000",
            ][..],
        ),
    ] {
        let (a, b) = (
            scratch(&format!("det-a-{name}")),
            scratch(&format!("det-b-{name}")),
        );
        assert!(run_into(&a, model).status.success());
        assert!(run_into(&b, model).status.success());
        let read = |d: &Path| std::fs::read(d.join("timeseries.csv")).unwrap();
        assert_eq!(read(&a), read(&b), "{name}: same seed, different output");
        let c = scratch(&format!("det-c-{name}"));
        let mut other_seed = model.to_vec();
        other_seed.extend(["--seed", "2"]);
        assert!(run_into(&c, &other_seed).status.success());
        assert_ne!(read(&a), read(&c), "{name}: another seed, same output");
    }
}

/// Spheres just above a square or a cube number, at the highest packing fractions: the simple
/// lattice would need a row more than fits, and a centred one is taken.
#[test]
fn dense_systems_just_above_a_square_or_cube_start() {
    for (dim, phi, n) in [
        ("3", "0.45", "1001"),
        ("3", "0.48", "730"),
        ("2", "0.7", "101"),
    ] {
        let out = scratch(&format!("lattice-{dim}-{n}"));
        let result = run_into(
            &out,
            &[
                "--model", "ggm", "--dim", dim, "--phi", phi, "--n", n, "--e", "0.9",
            ],
        );
        assert!(
            result.status.success(),
            "{dim}D φ = {phi}, N = {n}: {}",
            String::from_utf8_lossy(&result.stderr)
        );
    }
}

/// Each bad input gets exit status 2 and one sentence that names the flag.
#[test]
fn bad_input_is_refused_with_a_clear_message() {
    let out = scratch("bad");
    let o = out.to_str().unwrap();
    let base = |extra: &[&'static str]| -> Vec<String> {
        let mut v: Vec<String> = ["run", "--t-end", "1", "--out", o]
            .iter()
            .map(|s| s.to_string())
            .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let ggm = |phi: &'static str, e: &'static str| {
        base(&[
            "--model", "ggm", "--dim", "2", "--phi", phi, "--n", "100", "--e", e,
        ])
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (ggm("0", "0.8"), "--phi"),
        (ggm("-0.1", "0.8"), "--phi"),
        (ggm("1.2", "0.8"), "--phi"),
        (ggm("NaN", "0.8"), "--phi"),
        (
            base(&["--model", "ggm", "--dim", "3", "--phi", "0.6", "--n", "100"]),
            "--phi",
        ),
        (ggm("0.3", "0"), "--e"),
        (ggm("0.3", "nan"), "--e"),
        (
            base(&[
                "--model", "ggm", "--dim", "2", "--phi", "0.3", "--box", "nan",
            ]),
            "--box",
        ),
        (
            base(&[
                "--model", "ggm", "--dim", "2", "--phi", "0.3", "--n", "100", "--tc", "nan",
            ]),
            "--tc",
        ),
        (
            base(&[
                "--model", "ggm", "--dim", "2", "--phi", "0.3", "--n", "100", "--phi-c", "nan",
            ]),
            "--phi-c",
        ),
        (ggm("0.3", "1.5"), "--e"),
        (
            base(&["--model", "ggm", "--dim", "4", "--phi", "0.3", "--n", "100"]),
            "--dim",
        ),
        (
            base(&["--model", "ggm", "--dim", "2", "--phi", "0.3", "--n", "1"]),
            "--n",
        ),
        (
            base(&[
                "--model", "ggm", "--dim", "2", "--phi", "0.3", "--n", "10", "--box", "10",
            ]),
            "--box",
        ),
        (
            base(&["--model", "ggm", "--dim", "2", "--phi", "0.3"]),
            "--n",
        ),
        (
            base(&["--model", "ggm", "--dim", "2", "--phi", "0.3", "--box", "1"]),
            "--box",
        ),
        (
            base(&[
                "--model",
                "ggm",
                "--dim",
                "2",
                "--phi",
                "0.3",
                "--n",
                "1000000000000",
            ]),
            "memory",
        ),
        (
            base(&["--model", "gas", "--dim", "2", "--phi", "0.3", "--n", "100"]),
            "--model",
        ),
        // The count a box holds is named by the flags that set it, as a finite number.
        (
            base(&[
                "--model", "ggm", "--dim", "3", "--phi", "0.1", "--box", "1e9",
            ]),
            "--box 1000000000 at --phi 0.1: 1.9099e26 particles",
        ),
        (
            base(&[
                "--model",
                "ggm",
                "--dim",
                "3",
                "--phi",
                "0.2",
                "--n",
                "100",
                "--cluster-cell",
                "1e-300",
            ]),
            "--cluster-cell",
        ),
        // One run would fit in memory, several at once would not (these machines have 24 GB).
        (
            base(&[
                "--model", "bam", "--dim", "3", "--phi", "0.1", "--n", "40000000", "--runs", "4",
            ]),
            "--runs 4 (",
        ),
        // Too few spheres for any arrangement at the highest packing fraction.
        (
            base(&["--model", "ggm", "--dim", "2", "--phi", "0.7", "--n", "13"]),
            "--phi",
        ),
        (
            base(&[
                "--model", "ggm", "--dim", "2", "--phi", "0.3", "--n", "100", "--tc", "-1",
            ]),
            "--tc",
        ),
        (
            vec![
                "run", "--model", "ggm", "--dim", "2", "--phi", "0.3", "--n", "100", "--t-end",
                "0", "--out", o,
            ]
            .into_iter()
            .map(String::from)
            .collect(),
            "--t-end",
        ),
        (
            vec![
                "run", "--model", "ggm", "--dim", "2", "--phi", "0.3", "--n", "100", "--t-end",
                "inf", "--out", o,
            ]
            .into_iter()
            .map(String::from)
            .collect(),
            "--t-end",
        ),
        (
            base(&["--model", "ggm", "--dim", "2", "--phi", "0.3", "--n", "100"])
                .into_iter()
                .map(|a| {
                    if a == o {
                        "/proc/clump-cannot-write-here".to_string()
                    } else {
                        a
                    }
                })
                .collect(),
            "--out",
        ),
    ];
    for (args, flag) in cases {
        let result = clump(&args);
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(flag),
            "{args:?}: message does not name {flag}: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}

#[test]
fn an_out_directory_with_results_is_kept_unless_forced() {
    let out = scratch("force");
    assert!(run_into(&out, GGM_2D).status.success());
    let again = run_into(&out, GGM_2D);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    let mut forced = GGM_2D.to_vec();
    forced.push("--force");
    assert!(run_into(&out, &forced).status.success());
    let file = scratch("a-file");
    std::fs::write(&file, "x").unwrap();
    let result = run_into(&file, GGM_2D);
    assert_eq!(result.status.code(), Some(2));
}

#[test]
fn presets_run_and_bad_presets_are_refused() {
    let out = scratch("preset");
    let o = out.to_str().unwrap();
    let ok = clump(&[
        "run",
        "--preset",
        "aggregation-1d",
        "--t-end",
        "5",
        "--out",
        o,
        "--quiet",
    ]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"dim\": 1"));
    let bad = scratch("bad-preset.toml");
    let cases = [
        (
            "description = \"x\"\nmodel = \"ggm\"\ndim = 2\nphi = 0.3\nn = 100\nrestitution = 0.5\n",
            "restitution",
        ),
        (
            "description = \"x\"\nmodel = \"ggm\"\ndim = 2\nphi = 1.3\nn = 100\n",
            "--phi",
        ),
        (
            "description = \"x\"\nmodel = \"gas\"\ndim = 2\nphi = 0.3\nn = 100\n",
            "gas",
        ),
        ("model = \"ggm\" dim = 2", "line 1"),
    ];
    for (text, expected) in cases {
        std::fs::write(&bad, text).unwrap();
        let run_out = scratch("preset-bad-out");
        let result = clump(&[
            "run",
            "--preset",
            bad.to_str().unwrap(),
            "--t-end",
            "1",
            "--out",
            run_out.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(2), "{text}: {stderr}");
        assert!(
            stderr.contains(expected),
            "{text}: message lacks {expected}: {stderr}"
        );
    }
    let both = clump(&[
        "run", "--preset", "fig1", "--phi", "0.2", "--t-end", "1", "--out", o,
    ]);
    assert_eq!(both.status.code(), Some(2));
    let unknown = clump(&[
        "run",
        "--preset",
        "no-such-preset",
        "--t-end",
        "1",
        "--out",
        o,
    ]);
    assert_eq!(unknown.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("no-such-preset"));
}

/// A collapse that the guard was told not to catch (--tc 0) stops with a message, keeping the
/// output written so far, instead of looping for ever. Whether a collapse ends in a round-off
/// cycle at one instant or resolves into touching spheres moving together depends on the order
/// of simultaneous events; this 2D gas cycles (at t ≈ 1–6 for seeds 1–3), where a 1D ring of
/// the same e resolves its collapses.
#[test]
fn an_uncaught_inelastic_collapse_stops_with_a_message() {
    let out = scratch("collapse");
    let result = run_into(
        &out,
        &[
            "--model", "ggm", "--dim", "2", "--phi", "0.3", "--n", "500", "--e", "0.3", "--tc", "0",
        ][..],
    );
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("stalled") && stderr.contains("--tc"),
        "{stderr}"
    );
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("stalled"));
    assert!(
        std::fs::read_to_string(out.join("timeseries.csv"))
            .unwrap()
            .lines()
            .count()
            > 10
    );
}

/// `clump bench` builds, equilibrates and times its systems; checked in its quick form on the
/// cheapest, the 1D gases: a row each, with collisions timed, at least one event per collision
/// (a collision is an event), the engine's memory counted, and a peak at least that (each
/// system runs in a process of its own, which writes every array it holds during set-up).
#[test]
fn the_benchmark_times_its_one_dimensional_gases() {
    let result = clump(&["bench", "--quick", "--only", "1d-"]);
    let stdout = String::from_utf8_lossy(&result.stdout);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    for name in ["1d-elastic-phi0.3", "1d-ggm-e0.8-phi0.3"] {
        let row = stdout
            .lines()
            .find(|line| line.starts_with(name))
            .unwrap_or_else(|| panic!("no row for {name} in\n{stdout}"));
        let field = |k: usize| -> f64 { row.split_whitespace().nth(k).unwrap().parse().unwrap() };
        let (collisions_per_second, events_per_collision) = (field(2), field(3));
        let (bytes, peak) = (field(4), field(5));
        assert!(
            collisions_per_second.is_finite() && collisions_per_second > 0.0,
            "{row}"
        );
        assert!(events_per_collision >= 1.0, "{row}");
        assert!(bytes > 0.0 && peak >= bytes, "{row}");
    }
}
