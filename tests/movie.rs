//! `clump render --movie` as a user meets it, checked on the files it writes: the GIF decoded
//! frame by frame, the MP4 through ffprobe, the frame times in `OUT.times.csv`.
//!
//! The movies need a graphics adapter, as the other render tests do, and the MP4 also needs
//! ffmpeg (`.ci/run` installs both): skipped where missing with a line saying so, failures
//! under CI. The refusals of bad input need neither.

mod common;

use std::path::Path;
use std::process::Command;

use common::{clump, clump_env, scratch, stderr};
use image::codecs::gif::GifDecoder;
use image::{AnimationDecoder, RgbaImage};

/// A small 2D granular gas that clusters within a few tens of time units.
const GAS: &[&str] = &[
    "render", "--model", "ggm", "--dim", "2", "--phi", "0.3", "--n", "1500", "--e", "0.6",
];

/// Wide enough for the colour bar beside the scene (it needs three times its width).
const SIZE: &[&str] = &["--width", "320", "--height", "160", "--quiet"];

fn run(extra: &[&str]) {
    let o = clump(&[GAS, SIZE, extra].concat());
    assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
}

fn gif_frames(path: &Path) -> Vec<RgbaImage> {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    GifDecoder::new(file)
        .unwrap()
        .into_frames()
        .map(|f| f.unwrap().into_buffer())
        .collect()
}

/// `OUT.times.csv`: its header, then one `frame,time` row per frame in order.
fn frame_times(movie: &Path) -> Vec<f64> {
    let mut name = movie.as_os_str().to_owned();
    name.push(".times.csv");
    let text = std::fs::read_to_string(&name).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("frame,time"));
    lines
        .enumerate()
        .map(|(k, line)| {
            let (frame, time) = line.split_once(',').unwrap();
            assert_eq!(frame.parse::<usize>().unwrap(), k, "{line}");
            time.parse().unwrap()
        })
        .collect()
}

fn png(path: &Path) -> RgbaImage {
    image::open(path).unwrap().to_rgba8()
}

fn max_diff(a: &image::Rgba<u8>, b: &image::Rgba<u8>) -> u8 {
    (0..3).map(|k| a[k].abs_diff(b[k])).max().unwrap()
}

/// The corner that the time stamp covers at this height, with room to spare: its plate is 26
/// rows high and, for `t = 4.00e-2`, about 105 columns wide.
fn in_corner(x: u32, y: u32) -> bool {
    x < 120 && y < 30
}

#[test]
fn a_gif_has_a_stamped_frame_at_each_log_spaced_time_with_faithful_colours() {
    if !common::have_adapter("the GIF checks of clump render --movie") {
        return;
    }
    let movie = scratch("gas.gif");
    run(&[
        "--movie",
        movie.to_str().unwrap(),
        "--frames",
        "8",
        "--t-end",
        "40",
    ]);
    assert!(!Path::new(&format!("{}.partial", movie.display())).exists());
    let times = frame_times(&movie);
    assert_eq!(times.len(), 8);
    assert_eq!(
        (times[0], times[7]),
        (0.04, 40.0),
        "the default spans three decades"
    );
    let ratio = (40.0f64 / 0.04).powf(1.0 / 7.0);
    for w in times.windows(2) {
        assert!((w[1] / w[0] / ratio - 1.0).abs() < 1e-9, "{times:?}");
    }

    let frames = gif_frames(&movie);
    assert_eq!(frames.len(), 8);
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f.dimensions(), (320, 160), "frame {k}");
    }
    for (k, pair) in frames.windows(2).enumerate() {
        let changed = pair[0]
            .pixels()
            .zip(pair[1].pixels())
            .filter(|(a, b)| a != b)
            .count();
        assert!(
            changed > 100,
            "frames {k} and {}: {changed} pixels differ",
            k + 1
        );
        let stamp_changed = (0..30)
            .flat_map(|y| (0..90).map(move |x| (x, y)))
            .filter(|&(x, y)| pair[0].get_pixel(x, y) != pair[1].get_pixel(x, y))
            .count();
        assert!(
            stamp_changed > 20,
            "the stamps of frames {k} and {} are alike",
            k + 1
        );
    }

    // The last frame is the still at t = 40 with a stamp: the corner changed, the rest within
    // the palette's rounding (on average and at the thousandth-worst pixel, the rims of discs),
    // the colour bar's gradient to within half a step of the map's 126 samples.
    let still = scratch("gas-40.png");
    run(&["--at", "40", "--out", still.to_str().unwrap()]);
    let still = png(&still);
    let last = &frames[7];
    let corner_changed = still
        .enumerate_pixels()
        .filter(|&(x, y, p)| in_corner(x, y) && max_diff(p, last.get_pixel(x, y)) > 40)
        .count();
    assert!(corner_changed > 100, "{corner_changed} stamped pixels");
    let mut rest: Vec<u8> = still
        .enumerate_pixels()
        .filter(|&(x, y, _)| !in_corner(x, y))
        .map(|(x, y, p)| max_diff(p, last.get_pixel(x, y)))
        .collect();
    rest.sort_unstable();
    let mean = rest.iter().map(|&d| d as f64).sum::<f64>() / rest.len() as f64;
    let p999 = rest[rest.len() * 999 / 1000];
    assert!(
        mean < 1.5 && p999 <= 20,
        "the frame is off by {mean} levels on average, {p999} at the 99.9th percentile"
    );
    // The bar: the columns of the panel (right of x = 240) that are drawn in most rows, less
    // the first and last, and in each the longest run of drawn rows less its ends (above it is
    // the title), so that the rims blended into the background are left out.
    let background = *still.get_pixel(319, 0);
    let drawn = |x: u32, y: u32| *still.get_pixel(x, y) != background;
    let bar: Vec<u32> = (240..320)
        .filter(|&x| (0..160).filter(|&y| drawn(x, y)).count() > 100)
        .collect();
    assert!(bar.len() >= 4, "no colour bar found: columns {bar:?}");
    let mut worst = 0;
    for &x in &bar[1..bar.len() - 1] {
        let mut runs: Vec<Vec<u32>> = vec![Vec::new()];
        for y in 0..160 {
            match drawn(x, y) {
                true => runs.last_mut().unwrap().push(y),
                false => runs.push(Vec::new()),
            }
        }
        let rows = runs.into_iter().max_by_key(Vec::len).unwrap();
        for &y in &rows[1..rows.len() - 1] {
            worst = worst.max(max_diff(still.get_pixel(x, y), last.get_pixel(x, y)));
        }
    }
    assert!(worst <= 3, "the colour bar is off by up to {worst} levels");
}

#[test]
fn linear_spacing_and_at_times_give_exactly_those_frames() {
    if !common::have_adapter("the GIF checks of clump render --movie") {
        return;
    }
    let movie = scratch("linear.gif");
    let m = movie.to_str().unwrap();
    run(&[
        "--movie",
        m,
        "--frames",
        "5",
        "--t-end",
        "10",
        "--spacing",
        "linear",
    ]);
    assert_eq!(frame_times(&movie), [0.0, 2.5, 5.0, 7.5, 10.0]);
    assert_eq!(gif_frames(&movie).len(), 5);
    run(&["--movie", m, "--at", "3,1,2.5", "--fps", "4"]);
    assert_eq!(frame_times(&movie), [1.0, 2.5, 3.0]);
    let file = std::io::BufReader::new(std::fs::File::open(&movie).unwrap());
    let frames: Vec<_> = GifDecoder::new(file)
        .unwrap()
        .into_frames()
        .map(|f| f.unwrap())
        .collect();
    assert_eq!(frames.len(), 3);
    let (ms, denom) = frames[0].delay().numer_denom_ms();
    assert_eq!(ms as f64 / denom as f64, 250.0, "--fps 4");
}

#[test]
fn an_mp4_has_its_frames_and_colours() {
    let have_ffmpeg = ["ffmpeg", "ffprobe"].iter().all(|tool| {
        Command::new(tool)
            .arg("-version")
            .output()
            .is_ok_and(|o| o.status.success())
    });
    if !have_ffmpeg {
        common::skip(
            "the MP4 checks of clump render --movie",
            "ffmpeg is not installed",
            "ffmpeg",
        );
        return;
    }
    if !common::have_adapter("the MP4 checks of clump render --movie") {
        return;
    }
    let movie = scratch("gas.mp4");
    run(&[
        "--movie",
        movie.to_str().unwrap(),
        "--frames",
        "6",
        "--t-end",
        "20",
    ]);
    assert_eq!(frame_times(&movie).len(), 6);
    let probe = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args([
            "-show_entries",
            "stream=codec_name,width,height,nb_read_frames",
        ])
        .args(["-of", "csv=p=0"])
        .arg(&movie)
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&probe.stdout).trim(),
        "h264,320,160,6",
        "{}",
        String::from_utf8_lossy(&probe.stderr)
    );
    // The last frame, decoded, is the still at t = 20 but for H.264's losses.
    let decoded = scratch("gas-mp4-last.png");
    let o = Command::new("ffmpeg")
        .args(["-v", "error", "-i"])
        .arg(&movie)
        .args(["-vf", "select=eq(n\\,5)", "-frames:v", "1"])
        .arg(&decoded)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let still = scratch("gas-20.png");
    run(&["--at", "20", "--out", still.to_str().unwrap()]);
    let (still, last) = (png(&still), png(&decoded));
    assert_eq!(last.dimensions(), (320, 160));
    // Per channel and signed: a wrong colour matrix shifts whole colours one way.
    for k in 0..3 {
        let bias = still
            .enumerate_pixels()
            .filter(|&(x, y, _)| !in_corner(x, y))
            .map(|(x, y, p)| last.get_pixel(x, y)[k] as f64 - p[k] as f64)
            .sum::<f64>()
            / (320.0 * 160.0 - 120.0 * 30.0);
        assert!(bias.abs() < 2.0, "channel {k} is off by {bias} on average");
    }
}

/// Bad input: exit status 2 and one sentence naming the flag, before any simulation, and no
/// movie written.
#[test]
fn bad_movie_input_names_the_flag_and_exits_2() {
    let dir = scratch("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let gif = dir.join("m.gif");
    let (g, mp4) = (gif.to_str().unwrap(), dir.join("m.mp4"));
    let mp4 = mp4.to_str().unwrap();
    let missing = dir.join("no/such/dir/m.gif");
    let cases: &[(&[&str], &str)] = &[
        (&["--movie", g, "--t-end", "5", "--frames", "0"], "--frames"),
        (&["--movie", g, "--t-end", "5", "--frames", "1"], "--frames"),
        (&["--movie", g], "--t-end"),
        (&["--movie", g, "--t-end", "0"], "--t-end"),
        (
            &["--movie", g, "--t-first", "10", "--t-end", "5"],
            "--t-first",
        ),
        (
            &["--movie", g, "--t-first", "0", "--t-end", "5"],
            "--t-first",
        ),
        (&["--movie", g, "--at", "5"], "--at"),
        (&["--movie", g, "--at", "1,2", "--frames", "5"], "--frames"),
        (&["--movie", g, "--at", "1,2", "--t-end", "5"], "--t-end"),
        (&["--movie", g, "--t-end", "5", "--out", g], "--out"),
        (&["--movie", g, "--t-end", "5", "--fps", "60"], "--fps"),
        (&["--movie", g, "--t-end", "5", "--fps", "0"], "--fps"),
        (&["--movie", "m.avi", "--t-end", "5"], "--movie"),
        (
            &["--movie", missing.to_str().unwrap(), "--t-end", "5"],
            "--movie",
        ),
        (
            &["--movie", mp4, "--t-end", "5", "--width", "101"],
            "--width",
        ),
        (&["--at", "1", "--out", g, "--frames", "5"], "--frames"),
        (&["--out", g, "--frames", "5"], "--movie"),
        (&["--out", g, "--spacing", "linear"], "--movie"),
    ];
    for (extra, flag) in cases {
        let args = [GAS, *extra].concat();
        let o = clump(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(flag), "{args:?}: does not name {flag}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    // An MP4 without ffmpeg on the PATH: refused by name before the device or the system.
    let o = clump_env(
        &[GAS, &["--movie", mp4, "--t-end", "5"]].concat(),
        &[("PATH", "/nonexistent")],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("`ffmpeg`") && err.contains("--movie"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert!(
        left.is_empty(),
        "nothing is written for bad input: {left:?}"
    );
}

/// Without an adapter a movie stops as `clump render` does, and leaves nothing behind.
#[test]
fn without_an_adapter_a_movie_refuses_and_leaves_nothing() {
    let dir = scratch("no-gpu");
    std::fs::create_dir_all(&dir).unwrap();
    let movie = dir.join("m.gif");
    let o = clump_env(
        &[GAS, &["--movie", movie.to_str().unwrap(), "--t-end", "5"]].concat(),
        &[("WGPU_BACKEND", "dx12")],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("mesa-vulkan-drivers"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert!(left.is_empty(), "{left:?}");
}
