//! `clump render`: simulate a system and draw it at chosen times as PNG or as the frames of a
//! movie, or, in 1D, as a space-time diagram, of a system given by flags or a preset. Also the
//! painter of the pictures that `clump run --snapshots` writes along a run.

mod draw;
mod painter;
mod parse;

use draw::{Progress, render_frames, render_movie, render_spacetime};
pub use painter::snapshot_painter;
pub use parse::parse_time;
use parse::{parse_background, parse_color_by, parse_crop, parse_pair, parse_palette, parse_slab};

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};

use super::{ModelArgs, usage};
use crate::render::headless::Headless;
use crate::render::movie::{self, MovieFormat, MovieWriter};
use crate::render::{Camera2d, Camera3d, ColorBy, ColorRange, Coloring, Palette, Slab, View};
use crate::run::preset::Preset;
use crate::run::system::SystemSpec;
use crate::sim::{Model, SimConfig};

/// The largest image side accepted before asking the device; also keeps a typo like
/// `--width 100000` from allocating gigabytes.
const MAX_SIDE: u32 = 16384;

#[derive(Args, Clone, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// A built-in preset (the paper's figures fig1, fig6, fig10, or any other; see `clump
    /// explore --help`) or a preset file: fills the system, times (its stops and t-end), view
    /// and --out (NAME.png, or the folder NAME for several times) that are not given
    #[arg(long, value_name = "NAME|FILE")]
    pub preset: Option<String>,
    /// Times to draw, comma-separated (0 is the initial state); with --movie, the frame times
    #[arg(long, value_delimiter = ',', value_parser = parse_time, value_name = "T,...")]
    pub at: Vec<f64>,
    /// Where to write: a .png file for one time, otherwise a directory that gets one
    /// t<time>.png per time
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// 1D only: instead of pictures at the --at times, one space-time diagram with this many
    /// rows, equally spaced from t = 0 to the last --at time (--width pixels across)
    #[arg(long, value_name = "ROWS", value_parser = clap::value_parser!(u32).range(2..=65536))]
    pub spacetime: Option<u32>,
    /// Write a movie instead of pictures: OUT ending in .gif (animated GIF) or .mp4 (H.264,
    /// needs ffmpeg), a frame at each --at time or at --frames times up to --t-end, each stamped
    /// with its time; the times also go to OUT.times.csv (e.g. gas.gif.times.csv)
    #[arg(long, value_name = "OUT", conflicts_with_all = ["out", "spacetime"])]
    pub movie: Option<PathBuf>,
    #[command(flatten)]
    pub frame_args: FrameArgs,
    #[command(flatten)]
    pub view: ViewArgs,
    /// Never show progress
    #[arg(long)]
    pub quiet: bool,
}

/// A movie's frames and their rate unless given: six seconds.
const DEFAULT_FRAMES: u32 = 60;

const DEFAULT_FPS: u32 = 10;

/// When a movie's frames are, unless --at gives them, and how fast they play. The defaults are
/// applied in `plan`, so that a flag given without --movie can be refused.
#[derive(Args, Clone, Debug)]
pub struct FrameArgs {
    /// Movie: the number of frames, from --t-first to --t-end [default: 60]
    #[arg(long, value_name = "N", conflicts_with = "at",
          value_parser = clap::value_parser!(u32).range(2..=100_000))]
    pub frames: Option<u32>,
    /// Movie: the time of the last frame [default: a --preset's last time]
    #[arg(long, value_name = "T", value_parser = parse_time, conflicts_with = "at")]
    pub t_end: Option<f64>,
    /// Movie: the time of the first frame [default: --t-end/1000 with log spacing, 0 with
    /// linear]
    #[arg(long, value_name = "T", value_parser = parse_time, conflicts_with = "at")]
    pub t_first: Option<f64>,
    /// Movie: frame times equally spaced in log t or in t [default: log]
    #[arg(long, conflicts_with = "at")]
    pub spacing: Option<Spacing>,
    /// Movie: frames a second, at most 50 in a GIF, whose frames last whole hundredths of a
    /// second, rounded down [default: 10]
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=60))]
    pub fps: Option<u32>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Spacing {
    Log,
    Linear,
}

impl FrameArgs {
    /// The first of these flags that was given.
    fn first_given(&self) -> Option<&'static str> {
        [
            ("--frames", self.frames.is_some()),
            ("--t-end", self.t_end.is_some()),
            ("--t-first", self.t_first.is_some()),
            ("--spacing", self.spacing.is_some()),
            ("--fps", self.fps.is_some()),
        ]
        .into_iter()
        .find_map(|(flag, given)| given.then_some(flag))
    }

    /// `--frames` times from `--t-first` to `--t-end` (or the preset's last time), both exactly.
    fn times(&self, preset_end: Option<f64>) -> anyhow::Result<Vec<f64>> {
        let end = self.t_end.or(preset_end).ok_or_else(|| {
            usage(
                "--t-end is required with --movie: the time of the last frame, e.g. --t-end \
                 1000 (or give the frame times with --at)",
            )
        })?;
        if end == 0.0 {
            return Err(usage(
                "--t-end 0: a movie's last frame must come after t = 0",
            ));
        }
        let log = self.spacing.unwrap_or(Spacing::Log) == Spacing::Log;
        let first = self.t_first.unwrap_or(if log { end / 1000.0 } else { 0.0 });
        if log && first == 0.0 {
            return Err(usage(
                "--t-first 0: log-spaced frames start after t = 0; give a later --t-first, or \
                 --spacing linear",
            ));
        }
        if first >= end {
            return Err(usage(format!(
                "--t-first {first} must come before --t-end {end}"
            )));
        }
        let n = self.frames.unwrap_or(DEFAULT_FRAMES) as usize;
        let times: Vec<f64> = (0..n)
            .map(|k| {
                let s = k as f64 / (n - 1) as f64;
                match k {
                    0 => first,
                    _ if k + 1 == n => end,
                    _ if log => first * (end / first).powf(s),
                    _ => first + (end - first) * s,
                }
            })
            .collect();
        if times.windows(2).any(|w| w[0] >= w[1]) {
            return Err(usage(format!(
                "--frames {n}: between --t-first {first} and --t-end {end} frames would share \
                 times; give fewer frames or a wider range"
            )));
        }
        Ok(times)
    }
}

/// How the pictures look.
#[derive(Args, Clone, Debug)]
pub struct ViewArgs {
    /// Image width in pixels
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u32).range(1..=MAX_SIDE as i64))]
    pub width: u32,
    /// Image height in pixels
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u32).range(1..=MAX_SIDE as i64))]
    pub height: u32,
    /// Colour by mass, diameter, speed or density (local packing fraction) [default: mass for
    /// aggregation, density for the granular gas]
    #[arg(long, value_parser = parse_color_by)]
    pub color: Option<ColorBy>,
    /// Colour map: viridis, inferno, magma, plasma, cividis or turbo
    #[arg(long, default_value = "viridis", value_parser = parse_palette)]
    pub palette: Palette,
    /// Colour scale: linear or log [default: log for mass and diameter, linear otherwise]
    #[arg(long)]
    pub scale: Option<Scale>,
    /// Fixed values at the two ends of the colour map (default: each picture's extent)
    #[arg(long, value_name = "MIN,MAX", value_parser = parse_pair, allow_hyphen_values = true)]
    pub color_range: Option<(f64, f64)>,
    /// Leave out the colour bar
    #[arg(long)]
    pub no_colorbar: bool,
    /// Background colour as rrggbb hex (a leading # is optional), black or white
    #[arg(long, value_parser = parse_background)]
    pub background: Option<[u8; 3]>,
    /// Draw at K times the size and average K x K blocks [default: 2 in 2D, 1 in 1D and 3D]
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..=8))]
    pub supersample: Option<u32>,
    /// 1D/2D: show only the rectangle x0..x1 x y0..y1 of the box (1D uses x0..x1)
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = parse_crop, allow_hyphen_values = true)]
    pub crop: Option<[f32; 4]>,
    /// 3D: draw only the particles whose centres lie in a slab, e.g. z,0,10
    #[arg(long, value_name = "AXIS,MIN,MAX", value_parser = parse_slab)]
    pub slab: Option<Slab>,
    /// 3D camera azimuth about z, degrees from the x axis [default: 35]
    #[arg(long, allow_negative_numbers = true)]
    pub yaw: Option<f32>,
    /// 3D camera elevation above the xy plane, degrees [default: 25]
    #[arg(long, allow_negative_numbers = true)]
    pub pitch: Option<f32>,
    /// 3D camera distance from the box centre, in initial diameters [default: the whole box
    /// just fits]
    #[arg(long)]
    pub distance: Option<f32>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Scale {
    Linear,
    Log,
}

/// Where the pictures go.
#[derive(Clone, Debug, PartialEq)]
enum Target {
    /// One PNG file.
    File(PathBuf),
    /// A directory of files named after their times.
    Dir(PathBuf),
    /// One movie file, a frame at each time.
    Movie {
        path: PathBuf,
        format: MovieFormat,
        fps: u32,
    },
}

/// A render request with the preset applied and every input checked.
struct Plan {
    config: SimConfig,
    times: Vec<f64>,
    target: Target,
    view: View,
    width: u32,
    height: u32,
    supersample: u32,
    spacetime: Option<u32>,
}

impl RenderArgs {
    /// The system to draw: the preset's, with the model flags given in its place (the flags
    /// with defaults count as given where they differ from their defaults).
    fn system(&self, preset: Option<&Preset>) -> SystemSpec {
        let given = self.model.spec();
        let Some(preset) = preset else {
            return given;
        };
        let defaults = SystemSpec::default();
        let mut spec = preset.spec();
        spec.model = given.model.or(spec.model);
        spec.dim = given.dim.or(spec.dim);
        spec.phi = given.phi.or(spec.phi);
        if given.n.is_some() || given.box_len.is_some() {
            (spec.n, spec.box_len) = (given.n, given.box_len);
        }
        if given.e != defaults.e {
            spec.e = given.e;
        }
        if given.seed != defaults.seed {
            spec.seed = given.seed;
        }
        if given.tc != defaults.tc {
            spec.tc = given.tc;
        }
        if given.elastic_below != defaults.elastic_below {
            spec.elastic_below = given.elastic_below;
        }
        if given.velocities != defaults.velocities {
            spec.velocities = given.velocities;
        }
        spec
    }

    fn plan(&self) -> anyhow::Result<Plan> {
        let preset = match &self.preset {
            Some(name) => Some(Preset::load(name).map_err(|e| usage(format!("--preset: {e}")))?),
            None => None,
        };
        let config = self.system(preset.as_ref()).to_config()?;
        let dim = config.dim;
        if self.movie.is_none()
            && let Some(flag) = self.frame_args.first_given()
        {
            return Err(usage(format!(
                "{flag} sets a movie's frames; give --movie OUT.gif or OUT.mp4 too"
            )));
        }

        let mut times = if !self.at.is_empty() {
            self.at.clone()
        } else if self.movie.is_some() {
            self.frame_args
                .times(preset.as_ref().and_then(|p| p.pauses().last().copied()))?
        } else {
            preset.as_ref().map(Preset::pauses).unwrap_or_default()
        };
        if times.is_empty() {
            return Err(usage(
                "--at is required: the times to draw, e.g. --at 0,100,1000",
            ));
        }
        times.sort_by(f64::total_cmp);
        times.dedup();
        if self.movie.is_some() && times.len() < 2 {
            return Err(usage(
                "--at gives one time, but a movie needs at least two frames",
            ));
        }

        if self.spacetime.is_some() && dim != 1 {
            return Err(usage(format!(
                "--spacetime draws 1D systems only; this one has --dim {dim}"
            )));
        }
        let out = match (&self.movie, &self.out, &preset) {
            (Some(movie), _, _) => movie.clone(),
            (None, Some(out), _) => out.clone(),
            (None, None, Some(p)) if times.len() == 1 => PathBuf::from(format!("{}.png", p.name)),
            (None, None, Some(p)) => PathBuf::from(&p.name),
            (None, None, None) => {
                return Err(usage(
                    "--out is required: a .png file for one time, or a directory",
                ));
            }
        };
        let pictures = if self.spacetime.is_some() {
            1
        } else {
            times.len()
        };
        let target = if self.movie.is_some() {
            movie_target(
                out,
                self.frame_args.fps.unwrap_or(DEFAULT_FPS),
                self.view.width,
                self.view.height,
            )?
        } else if is_png(&out) {
            if pictures > 1 {
                return Err(usage(format!(
                    "--out {} names one PNG file but --at gives {pictures} times; give a \
                     directory instead",
                    out.display()
                )));
            }
            Target::File(out)
        } else {
            Target::Dir(out)
        };

        let v = &self.view;
        let by = v.color.unwrap_or(match config.model {
            Model::Bam => ColorBy::Mass,
            Model::Ggm => ColorBy::Density,
        });
        let log_scale = match v.scale {
            Some(s) => s == Scale::Log,
            None => matches!(by, ColorBy::Mass | ColorBy::Diameter),
        };
        let range = match v.color_range {
            None => ColorRange::Auto,
            Some((min, max)) => {
                if min >= max {
                    return Err(usage(format!(
                        "--color-range {min},{max}: the first value must be the smaller"
                    )));
                }
                if log_scale && min <= 0.0 {
                    return Err(usage(format!(
                        "--color-range {min},{max}: a log scale needs values > 0 (or give \
                         --scale linear)"
                    )));
                }
                ColorRange::Fixed { min, max }
            }
        };
        let mut view = View {
            coloring: Coloring {
                by,
                palette: v.palette,
                range,
                log_scale,
                ..Coloring::default()
            },
            colorbar: !v.no_colorbar,
            ..View::default()
        };
        if let Some(bg) = v.background {
            view.background = bg;
        }
        let crop = v.crop.or(preset
            .as_ref()
            .and_then(|p| p.crop)
            .filter(|_| dim != 3)
            .map(|c| c.map(|x| x as f32)));
        if let Some([x0, y0, x1, y1]) = crop {
            if dim == 3 {
                return Err(usage(
                    "--crop applies to 1D and 2D; in 3D use --slab and the camera flags",
                ));
            }
            if !(x0 < x1 && (dim == 1 || y0 < y1)) {
                return Err(usage(format!(
                    "--crop {x0},{y0},{x1},{y1} needs x0 < x1 and y0 < y1"
                )));
            }
            // 1D draws only x; any positive height keeps the camera valid.
            let (y0, y1) = if dim == 1 { (0.0, 1.0) } else { (y0, y1) };
            view.camera2d = Some(Camera2d::crop([x0, y0], [x1, y1]));
        }
        let slab = v.slab.or(preset
            .as_ref()
            .and_then(|p| p.slab)
            .filter(|_| dim == 3)
            .map(|s| Slab {
                axis: s.axis.index(),
                min: s.min as f32,
                max: s.max as f32,
            }));
        if let Some(s) = slab {
            if dim != 3 {
                return Err(usage("--slab applies to 3D systems only"));
            }
            view.slab = Some(s);
        }
        if (v.yaw.is_some() || v.pitch.is_some() || v.distance.is_some()) && dim != 3 {
            return Err(usage(
                "--yaw, --pitch and --distance set the 3D camera; in 1D and 2D use --crop",
            ));
        }
        let preset_camera = preset
            .as_ref()
            .and_then(|p| p.camera)
            .filter(|_| dim == 3)
            .map(|c| c.map(|x| x as f32));
        let yaw = v.yaw.or(preset_camera.map(|c| c[0]));
        let pitch = v.pitch.or(preset_camera.map(|c| c[1]));
        let distance = v.distance.or(preset_camera.map(|c| c[2]));
        if yaw.is_some() || pitch.is_some() || distance.is_some() {
            let mut camera = Camera3d::whole_box(config.box_len);
            if let Some(yaw) = yaw {
                if !yaw.is_finite() {
                    return Err(usage(format!("--yaw {yaw} must be a finite angle")));
                }
                camera.yaw = yaw.to_radians();
            }
            if let Some(pitch) = pitch {
                if !(-90.0..=90.0).contains(&pitch) {
                    return Err(usage(format!(
                        "--pitch {pitch} must lie between -90 and 90 degrees"
                    )));
                }
                camera.pitch = pitch.to_radians();
            }
            if let Some(distance) = distance {
                if !(distance > 0.0 && distance.is_finite()) {
                    return Err(usage(format!(
                        "--distance {distance} must be a finite length > 0"
                    )));
                }
                camera.distance = distance;
            }
            view.camera3d = Some(camera);
        }
        let supersample = v.supersample.unwrap_or(default_supersample(dim));
        if let Some(rows) = self.spacetime {
            check_spacetime_memory(rows, v.width)?;
        }
        Ok(Plan {
            config,
            times,
            target,
            view,
            width: v.width,
            height: v.height,
            supersample,
            spacetime: self.spacetime,
        })
    }
}

/// A movie's file, with the limits of its format.
fn movie_target(path: PathBuf, fps: u32, width: u32, height: u32) -> anyhow::Result<Target> {
    let format = MovieFormat::from_path(&path).ok_or_else(|| {
        usage(format!(
            "--movie {}: a movie is a .gif or an .mp4 file, chosen by its extension",
            path.display()
        ))
    })?;
    match format {
        MovieFormat::Gif if fps > 50 => Err(usage(format!(
            "--fps {fps}: a GIF shows at most 50 frames a second; give --fps 50 or fewer, or \
             write an .mp4"
        ))),
        // libx264's 4:2:0 chroma covers 2 x 2 pixel blocks.
        MovieFormat::Mp4 if width % 2 == 1 || height % 2 == 1 => Err(usage(format!(
            "--width {width} --height {height}: an MP4 needs an even width and height"
        ))),
        _ => Ok(Target::Movie { path, format, fps }),
    }
}

fn is_png(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
}

/// Discs gain from supersampling only at their rims, which the shader smooths already, but the
/// smaller discs of a big box are a few pixels wide; spheres' silhouettes are cheap to leave.
pub fn default_supersample(dim: usize) -> u32 {
    if dim == 2 { 2 } else { 1 }
}

/// The view of pictures nobody configured (`clump run --snapshots`): aggregation coloured by
/// mass on a log scale (masses span decades), the granular gas by local packing fraction (its
/// masses are all equal; its clusters are the dense regions).
pub fn default_view(model: Model) -> View {
    let coloring = match model {
        Model::Bam => Coloring {
            by: ColorBy::Mass,
            log_scale: true,
            ..Coloring::default()
        },
        Model::Ggm => Coloring {
            by: ColorBy::Density,
            ..Coloring::default()
        },
    };
    View {
        coloring,
        ..View::default()
    }
}

/// Every row of a space-time diagram is held until the end (the colour range spans all rows),
/// at 8 bytes a pixel, and the picture takes 4 more.
fn check_spacetime_memory(rows: u32, width: u32) -> anyhow::Result<()> {
    let needed = rows as u64 * width as u64 * 12;
    let available = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|info| {
            let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
            line.split_whitespace().nth(1)?.parse::<u64>().ok()
        })
        .map(|kib| kib * 1024);
    if let Some(available) = available
        && needed > available / 2
    {
        return Err(usage(format!(
            "--spacetime {rows} at --width {width} needs about {:.1} GiB of memory, more than \
             half of the {:.1} GiB available; use fewer rows",
            needed as f64 / (1u64 << 30) as f64,
            available as f64 / (1u64 << 30) as f64
        )));
    }
    Ok(())
}

pub fn execute(args: &RenderArgs) -> anyhow::Result<()> {
    let plan = args.plan()?;
    let show_progress = !args.quiet && std::io::stderr().is_terminal();
    let progress = Progress::new(show_progress);
    if let Target::Dir(dir) = &plan.target {
        std::fs::create_dir_all(dir)
            .map_err(|e| usage(format!("--out {} cannot be created: {e}", dir.display())))?;
    }
    if let Target::File(file) | Target::Movie { path: file, .. } = &plan.target
        && let Some(parent) = file.parent().filter(|p| !p.as_os_str().is_empty())
        && !parent.is_dir()
    {
        let flag = if args.movie.is_some() {
            "--movie"
        } else {
            "--out"
        };
        return Err(usage(format!(
            "{flag} {}: the directory {} does not exist",
            file.display(),
            parent.display()
        )));
    }
    if let Target::Movie {
        path,
        format: MovieFormat::Mp4,
        ..
    } = &plan.target
        && !movie::ffmpeg_available()
    {
        return Err(usage(format!(
            "--movie {}: an MP4 is encoded by ffmpeg (with libx264), which is not installed; \
             install the Debian package `ffmpeg`, or write a .gif",
            path.display()
        )));
    }
    match plan.spacetime {
        Some(rows) => {
            let mut sim = crate::run::system::set_up(&plan.config)?;
            render_spacetime(&plan, &mut sim, rows, &progress)?;
        }
        None => {
            // The device first: without one, or with too small a one, there is no point
            // simulating.
            let mut headless = Headless::new()?;
            let max = headless.gpu().device.limits().max_texture_dimension_2d;
            let side = plan.width.max(plan.height) as u64 * plan.supersample as u64;
            if side > max as u64 {
                return Err(usage(format!(
                    "--width {} --height {} --supersample {}: this graphics device draws at most \
                     {max} pixels a side, after supersampling; choose a smaller size or factor",
                    plan.width, plan.height, plan.supersample
                )));
            }
            // Before the system is built, so that an unwritable movie is found at once.
            let movie = match &plan.target {
                Target::Movie { path, format, fps } => Some((
                    MovieWriter::create(
                        path,
                        *format,
                        [plan.width, plan.height],
                        *fps,
                        &plan.view,
                        &plan.times,
                    )?,
                    path,
                )),
                _ => None,
            };
            let mut sim = crate::run::system::set_up(&plan.config)?;
            match movie {
                Some((movie, path)) => {
                    render_movie(&plan, &mut sim, &mut headless, &progress, movie, path)?
                }
                None => render_frames(&plan, &mut sim, &mut headless, &progress)?,
            }
        }
    }
    progress.finish();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        render: RenderArgs,
    }

    fn plan(args: &[&str]) -> anyhow::Result<Plan> {
        let mut argv = vec!["render"];
        argv.extend_from_slice(args);
        Cli::try_parse_from(argv)?.render.plan()
    }

    #[test]
    fn presets_fill_what_is_not_given_and_flags_override() {
        let p = plan(&["--preset", "fig10"]).unwrap();
        assert_eq!(p.config.model, Model::Ggm);
        assert_eq!(
            (p.config.dim, p.config.box_len, p.config.e),
            (3, 120.0, 0.8)
        );
        assert!((p.config.phi - 0.1).abs() < 1e-4);
        assert_eq!(p.target, Target::File("fig10.png".into()));
        assert!(p.view.slab.is_some());

        let p = plan(&["--preset", "fig1"]).unwrap();
        assert_eq!(p.times, [100.0, 1000.0]);
        assert_eq!(p.target, Target::Dir("fig1".into()));
        assert_eq!(p.supersample, 2);
        assert!(p.view.camera2d.is_some());

        let p = plan(&[
            "--preset", "fig1", "--n", "500", "--at", "5", "--out", "x.png",
        ])
        .unwrap();
        assert_eq!((p.config.n, p.times.as_slice()), (500, &[5.0][..]));
        // fig6 asked for in 2D: the 3D view settings of the preset do not apply.
        let p = plan(&["--preset", "fig6", "--dim", "2"]).unwrap();
        assert_eq!((p.config.dim, p.supersample), (2, 2));
        assert_eq!(p.view.slab, None);
    }

    #[test]
    fn inputs_are_checked_before_any_work() {
        let base = ["--model", "bam", "--dim", "2", "--phi", "0.1", "--n", "100"];
        let with = |extra: &[&str]| {
            let mut v = base.to_vec();
            v.extend_from_slice(extra);
            plan(&v).err().map(|e| e.to_string()).unwrap_or_default()
        };
        assert!(with(&["--out", "a"]).contains("--at"));
        assert!(with(&["--at", "1,2", "--out", "a.png"]).contains("--out"));
        assert!(with(&["--at", "1", "--out", "a", "--slab", "z,0,1"]).contains("--slab"));
        assert!(with(&["--at", "1", "--out", "a", "--spacetime", "10"]).contains("--spacetime"));
        assert!(with(&["--at", "1", "--out", "a", "--crop", "5,0,1,1"]).contains("--crop"));
        assert!(with(&["--at", "1", "--out", "a", "--yaw", "10"]).contains("--yaw"));
        assert!(with(&["--at", "1", "--out", "a", "--color-range", "0,1"]).contains("log"));
        let p = plan(&[&base[..], &["--at", "3,1,3", "--out", "a"]].concat()).unwrap();
        assert_eq!(p.times, [1.0, 3.0], "sorted, duplicates merged");
    }

    #[test]
    fn movie_frames_come_from_the_flags_or_the_preset() {
        let base = ["--model", "bam", "--dim", "2", "--phi", "0.1", "--n", "100"];
        let movie = |extra: &[&str]| plan(&[&base[..], &["--movie", "m.gif"], extra].concat());
        let p = movie(&["--t-end", "1000", "--frames", "4"]).unwrap();
        assert_eq!((p.times[0], p.times[3]), (1.0, 1000.0));
        for (t, expected) in p.times.iter().zip([1.0, 10.0, 100.0, 1000.0]) {
            assert!((t / expected - 1.0).abs() < 1e-12, "{:?}", p.times);
        }
        let target = Target::Movie {
            path: "m.gif".into(),
            format: MovieFormat::Gif,
            fps: DEFAULT_FPS,
        };
        assert_eq!(p.target, target);
        let p = movie(&["--t-end", "10", "--frames", "3", "--spacing", "linear"]).unwrap();
        assert_eq!(p.times, [0.0, 5.0, 10.0]);
        let p = movie(&["--at", "4,2"]).unwrap();
        assert_eq!(p.times, [2.0, 4.0]);
        // fig10's time is the movie's end; its --out is not the movie.
        let p = plan(&["--preset", "fig10", "--movie", "m.gif"]).unwrap();
        assert_eq!(p.times.len(), DEFAULT_FRAMES as usize);
        assert_eq!((p.times[0], p.times[p.times.len() - 1]), (3.0, 3000.0));
        assert_eq!(p.target, target);
    }

    #[test]
    fn value_parsers_accept_the_documented_forms() {
        assert_eq!(parse_background("#ff8000"), Ok([255, 128, 0]));
        assert_eq!(parse_background("white"), Ok([255; 3]));
        assert!(parse_background("#ff80").is_err());
        assert!(parse_background("ééé").is_err());
        let slab = parse_slab("z,0,10").unwrap();
        assert_eq!((slab.axis, slab.min, slab.max), (2, 0.0, 10.0));
        assert!(parse_slab("w,0,1").is_err());
        assert!(parse_slab("x,2,1").is_err());
        assert!(parse_time("-1").is_err());
        assert!(parse_time("NaN").is_err());
        assert!(parse_time("ten").is_err());
        assert_eq!(parse_time("1e3"), Ok(1000.0));
        assert!(parse_time("-0").unwrap().is_sign_positive());
        assert!(parse_crop("0,0,1").is_err());
    }
}
