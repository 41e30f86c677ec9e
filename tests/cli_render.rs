//! `clump render`, `clump run --snapshots` and `clump analyze` as a user meets them, checked on
//! the files they write: PNG pixels, extended XYZ contents, exponents.json.
//!
//! The rendering tests need a graphics adapter; lavapipe (`mesa-vulkan-drivers`, installed by
//! `.ci/run`) is enough. Where there is none they check the one-sentence refusal instead and
//! skip the pixel checks with one line on stderr, or fail under CI (`CI` set).

mod common;

use std::path::Path;

use common::{clump, clump_env, linear, scratch, stderr};

/// Whether this machine can render at all; without an adapter `clump render` must say so in
/// one sentence with exit status 1, which [`common::adapter_refusal`] checks instead.
fn have_adapter() -> bool {
    common::have_adapter("the pixel checks of clump render")
}

use image::RgbaImage;

/// The smallest system worth rendering: ten spheres at t = 0.
const TINY_RENDER: &[&str] = &[
    "render", "--model", "bam", "--dim", "2", "--phi", "0.1", "--n", "10", "--at", "0",
];

fn png(path: &Path) -> RgbaImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgba8()
}

#[test]
fn a_2d_picture_has_its_size_and_covers_phi_of_the_box() {
    if !have_adapter() {
        return;
    }
    let out = scratch("phi.png");
    // The initial state: N non-overlapping unit discs, so the covered area is exactly φ L².
    let o = clump(&[
        "render",
        "--model",
        "ggm",
        "--dim",
        "2",
        "--phi",
        "0.3",
        "--n",
        "2000",
        "--at",
        "0",
        "--width",
        "512",
        "--height",
        "512",
        "--supersample",
        "2",
        "--color",
        "mass",
        "--background",
        "black",
        "--no-colorbar",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let image = png(&out);
    assert_eq!(image.dimensions(), (512, 512));
    // Coloured by mass, all discs at t = 0 share one colour: the brightest pixel (a disc's
    // inside, 3.5 px from its rim) holds the full light, and a pixel's light over it is the
    // share of the pixel that discs cover.
    let light = |p: &image::Rgba<u8>| (0..3).map(|k| linear(p[k])).sum::<f64>();
    let full = image.pixels().map(light).fold(0.0, f64::max);
    assert!(full > 0.0, "nothing drawn");
    let covered = image.pixels().filter(|p| light(p) >= 0.5 * full).count();
    let fraction = covered as f64 / (512.0 * 512.0);
    let phi = 0.3;
    // Pixels are 0.14 σ wide: a disc is R = 256/L ≈ 3.5 px in radius, with about 22 of its ~40
    // pixels on the rim. Supersampled, a rim pixel's light is the share of its area inside the
    // disc, and a pixel centred on the circle holds less than half by the mean sagitta of the
    // arc across it, 1/(24R) px; counting the pixels that are more than half covered thus
    // finds discs of radius R - 1/(24R), an area short by 1/(12R²) = 0.67%. What remains is the
    // rounding at about 44,000 rim pixels, ±√(44000/12) ≈ ±60 pixels or ±0.08% of the 79,000
    // covered. 0.3% allows for that and separates a right picture from a wrong radius (one
    // pixel more or less is ±60%) or missing periodic images (the ~3% of discs that straddle an
    // edge would lose about half their area: -1.4%).
    let box_len = (2000.0 * std::f64::consts::FRAC_PI_4 / phi).sqrt();
    let radius_px = 0.5 * 512.0 / box_len;
    let expected = phi * (1.0 - 1.0 / (12.0 * radius_px * radius_px));
    let error = (fraction - expected).abs() / expected;
    eprintln!("pixels more than half covered: {fraction:.5}, expected {expected:.5}, φ = {phi}");
    assert!(
        error < 0.003,
        "covered {fraction}, expected {expected}, φ = {phi}"
    );
    // Bigger than any device draws: refused before simulating, naming the flags.
    let o = clump(
        &[
            TINY_RENDER,
            &[
                "--width",
                "16384",
                "--supersample",
                "8",
                "--out",
                out.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--supersample"), "{}", stderr(&o));
}

#[test]
fn several_times_give_one_file_per_time_and_3d_works() {
    if !have_adapter() {
        return;
    }
    let dir = scratch("times");
    let o = clump(&[
        "render",
        "--model",
        "bam",
        "--dim",
        "3",
        "--phi",
        "0.1",
        "--n",
        "2000",
        "--at",
        "10,0,2.5",
        "--width",
        "300",
        "--height",
        "200",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["t0000000.png", "t0000002.5.png", "t0000010.png"]);
    // Merging keeps the spheres' total volume, Σσ³, so fewer and bigger spheres cover less of
    // the picture (Σσ² falls): the drawn share must fall from one time to the next.
    let mut drawn = Vec::new();
    for name in &names {
        let image = png(&dir.join(name));
        assert_eq!(image.dimensions(), (300, 200), "{name}");
        let background = *image.get_pixel(0, 0);
        let share = image.pixels().filter(|&&p| p != background).count() as f64 / 60_000.0;
        drawn.push(share);
    }
    assert!(drawn[2] > 0.05, "too little drawn: {drawn:?}");
    assert!(
        drawn[0] > drawn[1] && drawn[1] > drawn[2],
        "drawn share at t = 0, 2.5, 10: {drawn:?}"
    );
}

#[test]
fn a_1d_spacetime_diagram_has_the_requested_rows() {
    // CPU rasterisation: no adapter needed.
    let out = scratch("spacetime.png");
    let o = clump(&[
        "render",
        "--model",
        "bam",
        "--dim",
        "1",
        "--phi",
        "0.3",
        "--n",
        "1000",
        "--at",
        "50",
        "--spacetime",
        "120",
        "--width",
        "400",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let image = png(&out);
    assert_eq!(image.dimensions(), (400, 120));
    // Aggregation in 1D: the first row (t = 0) is 30% rods, later rows fewer but longer rods;
    // every row has some.
    let bg = image.get_pixel(399, 0);
    for y in [0, 60, 119] {
        let drawn = (0..300).filter(|&x| image.get_pixel(x, y) != bg).count();
        assert!(drawn > 20, "row {y}: {drawn} pixels drawn");
    }
}

/// Bad input: exit status 2 and one sentence naming the flag, before any simulation.
#[test]
fn bad_input_names_the_flag_and_exits_2() {
    let base = [
        "render", "--model", "bam", "--dim", "2", "--phi", "0.1", "--n", "100",
    ];
    let out = scratch("bad");
    let o = out.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["--at", "1", "--out", o, "--color", "charm"], "--color"),
        (&["--at", "-1", "--out", o], "--at"),
        (&["--at", "1,x", "--out", o], "--at"),
        (&["--at", "inf", "--out", o], "--at"),
        (&["--at", "1", "--out", o, "--width", "0"], "--width"),
        (&["--at", "1", "--out", o, "--height", "-3"], "--height"),
        (
            &["--at", "1", "--out", o, "--palette", "rainbow"],
            "--palette",
        ),
        (
            &["--at", "1", "--out", o, "--background", "#12"],
            "--background",
        ),
        (&["--at", "1", "--out", o, "--slab", "z,0,5"], "--slab"),
        (
            &["--at", "1", "--out", o, "--spacetime", "10"],
            "--spacetime",
        ),
        (&["--at", "1,2", "--out", "one.png"], "--out"),
        (&["--out", o], "--at"),
        (&["--at", "1"], "--out"),
        (&["--at", "1", "--out", o, "--preset", "fig99"], "--preset"),
    ];
    for (extra, flag) in cases {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        let result = clump(&args);
        let err = stderr(&result);
        assert_eq!(result.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(flag), "{args:?}: does not name {flag}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(!out.exists(), "nothing is written for bad input");
    let run = clump(&[
        "run",
        "--model",
        "bam",
        "--dim",
        "2",
        "--phi",
        "0.1",
        "--n",
        "100",
        "--t-end",
        "5",
        "--snapshots",
        "1,6",
        "--out",
        o,
    ]);
    assert_eq!(run.status.code(), Some(2), "{}", stderr(&run));
    assert!(stderr(&run).contains("--snapshots"));
}

/// One frame of an extended XYZ file: the count line, the comment line, the particle lines.
struct Xyz {
    count: usize,
    comment: String,
    rows: Vec<Vec<f64>>,
}

fn read_xyz(path: &Path) -> Xyz {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let count = lines.next().unwrap().trim().parse().unwrap();
    let comment = lines.next().unwrap().to_string();
    let rows = lines
        .map(|l| {
            let mut fields = l.split_whitespace();
            assert_eq!(fields.next(), Some("A"), "species first: {l}");
            fields.map(|x| x.parse().unwrap()).collect()
        })
        .collect();
    Xyz {
        count,
        comment,
        rows,
    }
}

fn timeseries(dir: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(dir.join("timeseries.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

#[test]
fn run_snapshots_write_xyz_matching_the_time_series_and_change_nothing_else() {
    let adapter = have_adapter();
    for (dim, phi, n, lattice, pbc) in [
        (2, "0.3", "2000", "L 0 0 0 L 0 0 0 1", "T T F"),
        (3, "0.2", "2000", "L 0 0 0 L 0 0 0 L", "T T T"),
        (1, "0.3", "2000", "L 0 0 0 1 0 0 0 1", "T F F"),
    ] {
        let (with, without) = (
            scratch(&format!("snap-{dim}")),
            scratch(&format!("plain-{dim}")),
        );
        let args = |out: &Path, snapshots: Option<&'static str>| {
            let mut a = vec![
                "run".to_string(),
                "--model".into(),
                "bam".into(),
                "--dim".into(),
                dim.to_string(),
                "--phi".into(),
                phi.into(),
                "--n".into(),
                n.into(),
                "--t-end".into(),
                "8".into(),
                "--quiet".into(),
                "--out".into(),
                out.to_str().unwrap().into(),
            ];
            if let Some(s) = snapshots {
                a.extend(["--snapshots".into(), s.into()]);
            }
            a
        };
        // 0 and t_end are sample times, 3.3 is not. (t_end = 8 stays before the 3D system's
        // largest sphere reaches half the box, near t = 12.)
        let a = args(&with, Some("8,0,3.3"));
        let o = clump(&a.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(o.status.success(), "{}", stderr(&o));
        let b = args(&without, None);
        let o = clump(&b.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(
            std::fs::read(with.join("timeseries.csv")).unwrap(),
            std::fs::read(without.join("timeseries.csv")).unwrap(),
            "{dim}D: snapshots changed the time series"
        );

        let rows = timeseries(&with);
        let box_len: f64 = {
            let summary: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(with.join("summary.json")).unwrap())
                    .unwrap();
            summary["config"]["box_len"].as_f64().unwrap()
        };
        let snaps = with.join("snapshots");
        for (stem, t) in [("t0000000", 0.0), ("t0000003.3", 3.3), ("t0000008", 8.0)] {
            let xyz = read_xyz(&snaps.join(format!("{stem}.xyz")));
            assert!(xyz.count > 10, "{dim}D {stem}: {} particles", xyz.count);
            assert_eq!(xyz.count, xyz.rows.len(), "{dim}D {stem}: header count");
            let lattice = lattice.replace('L', &box_len.to_string());
            assert!(
                xyz.comment
                    .starts_with(&format!("Lattice=\"{lattice}\" Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1:mass:R:1 Time={t} pbc=\"{pbc}\"")),
                "{dim}D {stem}: {}",
                xyz.comment
            );
            for r in &xyz.rows {
                assert_eq!(r.len(), 8);
                assert!(r[..3].iter().all(|&x| (0.0..box_len).contains(&x)));
                assert!(r[dim..3].iter().all(|&x| x == 0.0), "padding is 0");
            }
            if let Some(row) = rows.iter().find(|row| row[0] == t) {
                assert_eq!(xyz.count as f64, row[2], "{dim}D {stem}: n_particles");
            } else {
                assert_eq!(stem, "t0000003.3", "only 3.3 is between samples");
            }
            let png = snaps.join(format!("{stem}.png"));
            assert_eq!(png.exists(), adapter && dim > 1, "{}", png.display());
        }
        assert!(xyz_count(&snaps) == 3);
    }
}

fn xyz_count(dir: &Path) -> usize {
    std::fs::read_dir(dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "xyz")
        })
        .count()
}

/// Without any adapter (here: asking wgpu for a backend this build lacks), `render` refuses in
/// one sentence naming the package, and `run --snapshots` still runs, writing XYZ only.
#[test]
fn without_an_adapter_render_refuses_and_run_keeps_going() {
    let no_gpu = [("WGPU_BACKEND", "dx12")];
    let out = scratch("no-gpu.png");
    let o = clump_env(
        &[
            "render",
            "--model",
            "bam",
            "--dim",
            "2",
            "--phi",
            "0.1",
            "--n",
            "100",
            "--at",
            "1",
            "--out",
            out.to_str().unwrap(),
        ],
        &no_gpu,
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("mesa-vulkan-drivers") && !err.contains("panicked"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");

    let dir = scratch("no-gpu-run");
    let o = clump_env(
        &[
            "run",
            "--model",
            "bam",
            "--dim",
            "2",
            "--phi",
            "0.1",
            "--n",
            "100",
            "--t-end",
            "2",
            "--snapshots",
            "1",
            "--quiet",
            "--out",
            dir.to_str().unwrap(),
        ],
        &no_gpu,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let warnings: Vec<String> = stderr(&o)
        .lines()
        .filter(|l| l.contains("warning"))
        .map(String::from)
        .collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].contains("PNG") && warnings[0].contains("mesa-vulkan-drivers"));
    assert!(dir.join("snapshots/t0000001.xyz").exists());
    assert!(!dir.join("snapshots/t0000001.png").exists());
}

#[test]
fn analyze_measures_a_real_run() {
    let run = scratch("analyze-run");
    let o = clump(&[
        "run",
        "--model",
        "bam",
        "--dim",
        "2",
        "--phi",
        "0.3",
        "--n",
        "3000",
        "--t-end",
        "20",
        "--quiet",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = timeseries(&run);
    assert!(
        rows.last().unwrap()[2] <= 300.0,
        "the run must coarsen tenfold"
    );
    let out = scratch("analyze-out");
    let o = clump(&[
        "analyze",
        run.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("exponents.json")).unwrap())
            .unwrap();
    for key in [
        "theta",
        "theta_err",
        "zeta",
        "zeta_err",
        "z",
        "hyperscaling_sum",
        "dim",
    ] {
        assert!(
            report[key].is_number(),
            "exponents.json: {key} = {}",
            report[key]
        );
    }
    assert_eq!(report["dim"], 2);
    // Broad physical sanity only: a single short run of 3000 discs.
    let theta = report["theta"].as_f64().unwrap();
    assert!((0.8..1.6).contains(&theta), "θ = {theta}");
    for name in [
        "energy.png",
        "mass.png",
        "theta_i.png",
        "zeta_i.png",
        "vrms_mass.png",
    ] {
        let image = png(&out.join(name));
        assert!(image.width() > 100 && image.height() > 100, "{name}");
    }
    // Input errors exit 2; a directory without runs is one.
    let o = clump(&["analyze", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("timeseries.csv"), "{}", stderr(&o));
}
