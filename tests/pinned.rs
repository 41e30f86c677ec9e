//! Outputs pinned by checksum: `timeseries.csv`, `clusters.csv` and `exponents.json` of a set of
//! systems in d = 1, 2, 3, both models, byte for byte. A change that moves any digit of any of
//! them (the engine, the sampling, the cluster search, the analysis) fails here and must say why.

mod common;

use common::{clump, scratch, stderr};

/// CRC-32 and length of a file, printed as the pins below are written.
fn pin(path: &std::path::Path) -> (u32, usize) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (crc32fast::hash(&bytes), bytes.len())
}

/// [`pin`] of a JSON file less the paths it names (`run_dirs`), which depend on where the
/// test runs; the numbers are kept as written.
fn pin_json(path: &std::path::Path) -> (u32, usize) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value.as_object_mut().expect("an object").remove("run_dirs");
    let bytes = serde_json::to_vec(&value).unwrap();
    (crc32fast::hash(&bytes), bytes.len())
}

/// Runs `clump run FLAGS --out DIR` and checks each listed output of DIR against its pin.
fn check_run(name: &str, flags: &[&str], pins: &[(&str, (u32, usize))]) {
    let out = scratch(name);
    let mut args = vec!["run", "--quiet", "--out", out.to_str().unwrap()];
    args.extend_from_slice(flags);
    let result = clump(&args);
    assert!(result.status.success(), "{name}: {}", stderr(&result));
    check_files(name, &out, pins);
}

fn check_files(name: &str, dir: &std::path::Path, pins: &[(&str, (u32, usize))]) {
    let found: Vec<(&str, (u32, usize))> = pins
        .iter()
        .map(|&(file, _)| {
            let path = dir.join(file);
            let found = if file.ends_with(".json") {
                pin_json(&path)
            } else {
                pin(&path)
            };
            (file, found)
        })
        .collect();
    assert_eq!(
        found, pins,
        "{name}: outputs differ from their pins (found on the left)"
    );
}

#[test]
fn granular_gas_1d() {
    check_run(
        "ggm-1d",
        &[
            "--model", "ggm", "--dim", "1", "--phi", "0.3", "--n", "3000", "--e", "0.7", "--t-end",
            "300", "--seed", "5",
        ],
        &[
            ("timeseries.csv", (2744516504, 19375)),
            ("clusters.csv", (2396251466, 15176)),
        ],
    );
}

#[test]
fn granular_gas_2d() {
    check_run(
        "ggm-2d",
        &[
            "--model", "ggm", "--dim", "2", "--phi", "0.3", "--n", "4000", "--e", "0.7", "--t-end",
            "100", "--seed", "6",
        ],
        &[
            ("timeseries.csv", (3807957688, 17374)),
            ("clusters.csv", (436284629, 13610)),
        ],
    );
}

#[test]
fn granular_gas_3d() {
    check_run(
        "ggm-3d",
        &[
            "--model", "ggm", "--dim", "3", "--phi", "0.2", "--n", "4000", "--e", "0.7", "--t-end",
            "60", "--seed", "7",
        ],
        &[
            ("timeseries.csv", (3266825301, 16480)),
            ("clusters.csv", (2182623521, 12864)),
        ],
    );
}

/// A definition off the paper's, on a grid that does not divide the box into whole diameters.
#[test]
fn granular_gas_3d_other_definition() {
    check_run(
        "ggm-3d-definition",
        &[
            "--model",
            "ggm",
            "--dim",
            "3",
            "--phi",
            "0.15",
            "--n",
            "3000",
            "--e",
            "0.6",
            "--t-end",
            "40",
            "--seed",
            "8",
            "--phi-c",
            "0.17",
            "--cluster-cell",
            "1.3",
            "--samples-per-decade",
            "12",
        ],
        &[
            ("timeseries.csv", (3505740124, 6494)),
            ("clusters.csv", (1547568542, 4852)),
        ],
    );
}

#[test]
fn aggregation_1d() {
    check_run(
        "bam-1d",
        &[
            "--model", "bam", "--dim", "1", "--phi", "0.1", "--n", "5000", "--t-end", "1000",
            "--seed", "9",
        ],
        &[("timeseries.csv", (501191427, 21311))],
    );
}

#[test]
fn aggregation_2d() {
    check_run(
        "bam-2d",
        &[
            "--model", "bam", "--dim", "2", "--phi", "0.08", "--n", "5000", "--t-end", "500",
            "--seed", "10",
        ],
        &[("timeseries.csv", (2339830606, 20072))],
    );
}

/// An ensemble and its analysis: every member's series and the exponents drawn from them.
#[test]
fn aggregation_3d_ensemble_and_exponents() {
    let out = scratch("bam-3d");
    let result = clump(&[
        "run",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
        "--model",
        "bam",
        "--dim",
        "3",
        "--phi",
        "0.03",
        "--n",
        "4000",
        "--t-end",
        "300",
        "--seed",
        "11",
        "--runs",
        "3",
    ]);
    assert!(result.status.success(), "{}", stderr(&result));
    let analysis = out.join("analysis");
    let result = clump(&[
        "analyze",
        out.to_str().unwrap(),
        "--no-plots",
        "--out",
        analysis.to_str().unwrap(),
    ]);
    assert!(result.status.success(), "{}", stderr(&result));
    check_files(
        "bam-3d",
        &out,
        &[
            ("run-000/timeseries.csv", (2659381419, 19206)),
            ("run-001/timeseries.csv", (3968554974, 19215)),
            ("run-002/timeseries.csv", (3081124319, 19182)),
            ("ensemble.csv", (4113639070, 27645)),
            ("analysis/exponents.json", (3509848432, 2755)),
            ("analysis/instantaneous.csv", (822469911, 39546)),
        ],
    );
}
