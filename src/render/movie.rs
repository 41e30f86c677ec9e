//! Movies: frames stamped with their time and streamed, one at a time as they come, into an
//! animated GIF or through `ffmpeg` into an MP4; none is kept.
//!
//! ```no_run
//! use clump::render::{View, headless::Headless, movie::{MovieFormat, MovieWriter}};
//! # let snapshots: Vec<clump::snapshot::Snapshot> = Vec::new();
//! let times = [1.0, 10.0, 100.0];
//! let view = View::default();
//! let mut headless = Headless::new()?;
//! let mut movie =
//!     MovieWriter::create("gas.gif".as_ref(), MovieFormat::Gif, [512, 512], 10, &view, &times)?;
//! for snapshot in &snapshots {
//!     movie.push(headless.render_image(snapshot, &view, 512, 512, 2)?)?;
//! }
//! movie.finish()?; // gas.gif and gas.gif.times.csv
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::cell::RefCell;
use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::rc::Rc;
use std::thread::JoinHandle;

use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, RgbaImage};

use super::colorbar::{self, Font};
use super::{Palette, RenderError, View};

/// A movie's container, from its file name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MovieFormat {
    /// An animated GIF, looping; at most 256 colours a frame.
    Gif,
    /// H.264 in MP4, encoded by `ffmpeg` (libx264).
    Mp4,
}

impl MovieFormat {
    /// `.gif` or `.mp4`, in any case; `None` for anything else.
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "gif" => Some(Self::Gif),
            "mp4" => Some(Self::Mp4),
            _ => None,
        }
    }
}

/// Whether `ffmpeg` with the libx264 encoder is on the PATH, as an MP4 needs.
pub fn ffmpeg_available() -> bool {
    Command::new("ffmpeg")
        .args(["-hide_banner", "-encoders"])
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .output()
        .is_ok_and(|o| o.status.success() && String::from_utf8_lossy(&o.stdout).contains("libx264"))
}

/// `OUT.times.csv`: the frame times beside the movie `OUT`.
pub fn times_path(movie: &Path) -> PathBuf {
    let mut name = movie.as_os_str().to_owned();
    name.push(".times.csv");
    PathBuf::from(name)
}

/// The stamp of each time, `t = 1.00e3`: three significant digits, or as many more as it takes
/// to tell every frame from the next (finely spaced frames late in a run).
pub fn time_labels(times: &[f64]) -> Vec<String> {
    let labels = |decimals| {
        times
            .iter()
            .map(|&t| time_label(t, decimals))
            .collect::<Vec<_>>()
    };
    (2..=16)
        .map(labels)
        .find(|l| l.windows(2).all(|w| w[0] != w[1]))
        .unwrap_or_else(|| labels(16))
}

/// `t = 1.00e3` with `decimals` digits after the point.
fn time_label(t: f64, decimals: usize) -> String {
    if t == 0.0 {
        "t = 0".to_string()
    } else {
        format!("t = {t:.decimals$e}")
    }
}

#[derive(Debug, thiserror::Error)]
pub enum MovieError {
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot encode the GIF {path}: {source}")]
    Gif {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("cannot start ffmpeg: {0}; install the Debian package `ffmpeg`")]
    Spawn(std::io::Error),
    #[error("ffmpeg failed to write {path}: {message}")]
    Ffmpeg { path: PathBuf, message: String },
    #[error("a frame of {found:?} pixels in a movie of {expected:?}")]
    FrameSize { expected: [u32; 2], found: [u32; 2] },
    #[error("the movie has {expected} frame times but was given {found} frames")]
    FrameCount { expected: usize, found: usize },
    #[error(transparent)]
    Render(#[from] RenderError),
}

/// A movie being written. Frames go to the encoder as they come; the file is written under a
/// `.partial` name and renamed into place by [`finish`](Self::finish), so that a run stopped
/// part way leaves no movie that looks whole (dropping an unfinished writer removes it).
pub struct MovieWriter {
    path: PathBuf,
    partial: PathBuf,
    size: [u32; 2],
    times: Vec<f64>,
    labels: Vec<String>,
    frames: usize,
    font: Font,
    background: [u8; 3],
    sink: Option<Sink>,
    finished: bool,
}

enum Sink {
    Gif {
        encoder: GifEncoder<SharedFile>,
        file: SharedFile,
        delay: Delay,
        fixed: Vec<[u8; 3]>,
    },
    Ffmpeg {
        child: Child,
        stdin: ChildStdin,
        stderr: JoinHandle<String>,
    },
}

impl MovieWriter {
    /// A movie of `size` pixels showing `fps` frames a second, one at each of `times` (which
    /// the frames are stamped with and `OUT.times.csv` lists); `view` gives the colours the GIF
    /// palettes keep. An MP4 starts `ffmpeg` here, so that a missing one is found before any
    /// frame is drawn.
    pub fn create(
        path: &Path,
        format: MovieFormat,
        size: [u32; 2],
        fps: u32,
        view: &View,
        times: &[f64],
    ) -> Result<Self, MovieError> {
        let mut name = path.as_os_str().to_owned();
        name.push(".partial");
        let partial = PathBuf::from(name);
        let sink = match format {
            MovieFormat::Gif => {
                let file = File::create(&partial).map_err(|source| MovieError::Io {
                    path: partial.clone(),
                    source,
                })?;
                let file = SharedFile(Rc::new(RefCell::new(BufWriter::new(file))));
                let mut encoder = GifEncoder::new(file.clone());
                encoder
                    .set_repeat(Repeat::Infinite)
                    .map_err(|source| MovieError::Gif {
                        path: partial.clone(),
                        source,
                    })?;
                Sink::Gif {
                    encoder,
                    file,
                    delay: Delay::from_numer_denom_ms(1000, fps.max(1)),
                    fixed: fixed_colors(view.coloring.palette, view.background),
                }
            }
            MovieFormat::Mp4 => spawn_ffmpeg(&partial, size, fps)?,
        };
        Ok(Self {
            path: path.to_path_buf(),
            partial,
            size,
            times: times.to_vec(),
            labels: time_labels(times),
            frames: 0,
            font: Font::new()?,
            background: view.background,
            sink: Some(sink),
            finished: false,
        })
    }

    /// Adds a frame of a movie whose times come with its frames (made with no times, as the
    /// explorer's recording is): stamped with three significant digits of `t`, or as many more
    /// as tell it from the frame before.
    pub fn push_at(&mut self, frame: RgbaImage, t: f64) -> Result<(), MovieError> {
        let previous = self.times.last().copied();
        let label = (2..=16)
            .find(|&decimals| {
                previous.is_none_or(|p| time_label(p, decimals) != time_label(t, decimals))
            })
            .map_or_else(|| time_label(t, 16), |decimals| time_label(t, decimals));
        self.times.push(t);
        self.labels.push(label);
        let pushed = self.push(frame);
        if pushed.is_err() {
            self.times.pop();
            self.labels.pop();
        }
        pushed
    }

    /// The frames encoded so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Stamps the next frame with its time and encodes it.
    pub fn push(&mut self, mut frame: RgbaImage) -> Result<(), MovieError> {
        let found = [frame.width(), frame.height()];
        if found != self.size {
            return Err(MovieError::FrameSize {
                expected: self.size,
                found,
            });
        }
        let Some(label) = self.labels.get(self.frames) else {
            return Err(MovieError::FrameCount {
                expected: self.times.len(),
                found: self.frames + 1,
            });
        };
        stamp(&self.font, &mut frame, label, self.background);
        let sink = self
            .sink
            .as_mut()
            .expect("a writer has its sink until it finishes");
        match sink {
            Sink::Gif {
                encoder,
                delay,
                fixed,
                ..
            } => {
                quantize(&mut frame, fixed);
                encoder
                    .encode_frame(Frame::from_parts(frame, 0, 0, *delay))
                    .map_err(|source| MovieError::Gif {
                        path: self.partial.clone(),
                        source,
                    })?;
            }
            Sink::Ffmpeg { stdin, .. } => {
                if stdin.write_all(frame.as_raw()).is_err() {
                    // ffmpeg stopped reading: its own message says why.
                    return Err(self.ffmpeg_failed());
                }
            }
        }
        self.frames += 1;
        Ok(())
    }

    /// Completes the movie after its last frame, moves it into place and writes
    /// `OUT.times.csv` (`frame,time`, the times in full).
    pub fn finish(mut self) -> Result<(), MovieError> {
        if self.frames != self.times.len() {
            return Err(MovieError::FrameCount {
                expected: self.times.len(),
                found: self.frames,
            });
        }
        if let Some(Sink::Gif { encoder, file, .. }) =
            self.sink.take_if(|s| matches!(s, Sink::Gif { .. }))
        {
            // The encoder writes the GIF's trailer as it is dropped, and would swallow an error
            // there; flushing through the second handle reports it.
            drop(encoder);
            file.0
                .borrow_mut()
                .flush()
                .map_err(|source| MovieError::Io {
                    path: self.partial.clone(),
                    source,
                })?;
        } else if let Some(error) = self.wait_for_ffmpeg() {
            return Err(error);
        }
        let mut csv = String::from("frame,time\n");
        for (k, t) in self.times.iter().enumerate() {
            csv.push_str(&format!("{k},{t}\n"));
        }
        let times = times_path(&self.path);
        std::fs::write(&times, csv).map_err(|source| MovieError::Io {
            path: times.clone(),
            source,
        })?;
        std::fs::rename(&self.partial, &self.path).map_err(|source| MovieError::Io {
            path: self.path.clone(),
            source,
        })?;
        self.finished = true;
        Ok(())
    }

    fn ffmpeg_failed(&mut self) -> MovieError {
        self.wait_for_ffmpeg()
            .unwrap_or_else(|| MovieError::Ffmpeg {
                path: self.partial.clone(),
                message: "it stopped reading frames".into(),
            })
    }

    /// Closes ffmpeg's input and waits for it to finish the file; `None` if it succeeded.
    fn wait_for_ffmpeg(&mut self) -> Option<MovieError> {
        let Some(Sink::Ffmpeg {
            mut child,
            stdin,
            stderr,
        }) = self.sink.take()
        else {
            return None;
        };
        drop(stdin);
        let status = match child.wait() {
            Ok(status) => status,
            Err(e) => {
                return Some(MovieError::Ffmpeg {
                    path: self.partial.clone(),
                    message: e.to_string(),
                });
            }
        };
        let message = stderr.join().unwrap_or_default();
        (!status.success()).then(|| MovieError::Ffmpeg {
            path: self.partial.clone(),
            message: message
                .lines()
                .rev()
                .find(|l| !l.trim().is_empty())
                .map_or_else(|| status.to_string(), |l| l.trim().to_string()),
        })
    }
}

impl Drop for MovieWriter {
    fn drop(&mut self) {
        if let Some(Sink::Ffmpeg {
            mut child, stdin, ..
        }) = self.sink.take()
        {
            drop(stdin);
            let _ = child.kill();
            let _ = child.wait();
        }
        if !self.finished {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

/// The GIF's file, shared with the encoder, which keeps its writer to itself.
#[derive(Clone)]
struct SharedFile(Rc<RefCell<BufWriter<File>>>);

impl Write for SharedFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.0.borrow_mut().flush()
    }
}

/// ffmpeg reading raw RGBA frames on its standard input. The colours go to YUV with the BT.709
/// matrix and are tagged so, as players assume for video of this size; 4:2:0 chroma plays
/// everywhere.
fn spawn_ffmpeg(partial: &Path, [width, height]: [u32; 2], fps: u32) -> Result<Sink, MovieError> {
    let mut child = Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-y"])
        .args(["-f", "rawvideo", "-pix_fmt", "rgba"])
        .args(["-s", &format!("{width}x{height}")])
        .args(["-framerate", &fps.to_string(), "-i", "pipe:0"])
        .args(["-c:v", "libx264", "-crf", "18"])
        .args(["-vf", "scale=out_color_matrix=bt709,format=yuv420p"])
        .args(["-colorspace", "bt709", "-color_primaries", "bt709"])
        .args([
            "-color_trc",
            "bt709",
            "-movflags",
            "+faststart",
            "-f",
            "mp4",
        ])
        .arg(partial)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(MovieError::Spawn)?;
    let stdin = child.stdin.take().expect("stdin is piped");
    let mut pipe = child.stderr.take().expect("stderr is piped");
    // Read all along, so that ffmpeg never blocks on a full pipe while this side writes.
    let stderr = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = pipe.read_to_string(&mut text);
        text
    });
    Ok(Sink::Ffmpeg {
        child,
        stdin,
        stderr,
    })
}

/// `text` in the top left corner, in the colour bar's ink and font a quarter larger than its
/// labels, on a plate of the background so that it reads over particles.
fn stamp(font: &Font, image: &mut RgbaImage, text: &str, background: [u8; 3]) {
    let px = 1.25 * colorbar::font_px(image.height());
    let pad = (0.4 * px).round();
    let plate_w = (font.advance(text, px) + 2.0 * pad).ceil() as u32;
    let plate_h = (px + 2.0 * pad).ceil() as u32;
    let [r, g, b] = background;
    for y in 0..plate_h.min(image.height()) {
        for x in 0..plate_w.min(image.width()) {
            image.put_pixel(x, y, image::Rgba([r, g, b, 255]));
        }
    }
    let ink = colorbar::ink_for(background);
    font.draw(image, text, pad, plate_h as f32 / 2.0, px, ink);
}

/// Samples of the colour map that every GIF palette holds.
const MAP_SAMPLES: usize = 126;

/// Steps from the background to the ink that every GIF palette holds, both ends included.
const INK_STEPS: usize = 32;

/// The colours every frame's palette holds, whatever else the frame shows: evenly spaced
/// samples of the colour map, so that the colour bar keeps its gradient and a particle's map
/// colour is off by at most half a step of 1/125 of the map; and the blends of the ink into
/// the background that anti-aliased text is made of, so that labels and the time stamp stay
/// grey. The other entries are fitted to each frame.
fn fixed_colors(palette: Palette, background: [u8; 3]) -> Vec<[u8; 3]> {
    let ink = colorbar::ink_for(background);
    let blend = |a: f32| {
        [0, 1, 2].map(|k| {
            (background[k] as f32 + a * (ink[k] as f32 - background[k] as f32)).round() as u8
        })
    };
    let mut colors: Vec<[u8; 3]> = (0..INK_STEPS)
        .map(|k| blend(k as f32 / (INK_STEPS - 1) as f32))
        .collect();
    colors.extend((0..MAP_SAMPLES).map(|k| palette.eval(k as f64 / (MAP_SAMPLES - 1) as f64)));
    colors
}

/// NeuQuant's usual sampling: it learns from every 10th colour it is given.
const NEUQUANT_SAMPLING: i32 = 10;

/// Rounds of refinement of NeuQuant's entries (k-means); the error stops falling after about
/// five.
const REFINEMENTS: usize = 5;

/// Reduces `image` to at most 256 colours, opaque, without dithering (which would make still
/// regions shimmer from frame to frame): every pixel becomes the nearest entry of a palette of
/// the `fixed` colours and ones fitted to the frame. NeuQuant places those on the frame's
/// distinct colours, each counted once, so that the colours of a few pixels (the rims of discs
/// and of the colour bar, blended into the background; the shading of spheres) get entries as
/// well as those of many; k-means rounds then move each entry to the mean of the colours it
/// stands for, weighted by the square root of their pixel counts. On the project's pictures
/// that halves the worst errors of NeuQuant alone (the thousandth-worst pixel is off by about
/// 15 levels instead of 25-40). A frame of 256 colours or fewer is kept exactly.
fn quantize(image: &mut RgbaImage, fixed: &[[u8; 3]]) {
    let mut counts: HashMap<[u8; 3], u32> = HashMap::new();
    for p in image.pixels_mut() {
        p[3] = 255;
        *counts.entry([p[0], p[1], p[2]]).or_default() += 1;
    }
    if counts.len() <= 256 {
        return;
    }
    // Sorted, so that the same frame gives the same palette every time.
    let mut counts: Vec<([u8; 3], u32)> = counts.into_iter().collect();
    counts.sort_unstable();
    let samples: Vec<u8> = counts
        .iter()
        .flat_map(|&([r, g, b], _)| [r, g, b, 255])
        .collect();
    let fitted =
        color_quant::NeuQuant::new(NEUQUANT_SAMPLING, 256 - fixed.len(), &samples).color_map_rgb();
    let mut palette: Vec<[u8; 3]> = fixed
        .iter()
        .copied()
        .chain(fitted.chunks_exact(3).map(|c| [c[0], c[1], c[2]]))
        .collect();
    for _ in 0..REFINEMENTS {
        let mut sums = vec![[0.0f64; 4]; palette.len()];
        for &(color, n) in &counts {
            let w = (n as f64).sqrt();
            let sum = &mut sums[closest(&palette, color)];
            for k in 0..3 {
                sum[k] += w * color[k] as f64;
            }
            sum[3] += w;
        }
        for (entry, sum) in palette.iter_mut().zip(&sums).skip(fixed.len()) {
            if sum[3] > 0.0 {
                *entry = [0, 1, 2].map(|k| (sum[k] / sum[3]).round() as u8);
            }
        }
    }
    let nearest: HashMap<[u8; 3], [u8; 3]> = counts
        .iter()
        .map(|&(color, _)| (color, palette[closest(&palette, color)]))
        .collect();
    for p in image.pixels_mut() {
        let q = nearest[&[p[0], p[1], p[2]]];
        p.0[..3].copy_from_slice(&q);
    }
}

/// The index of the palette entry nearest to `color`.
fn closest(palette: &[[u8; 3]], color: [u8; 3]) -> usize {
    let distance =
        |c: &[u8; 3]| -> i32 { (0..3).map(|k| (c[k] as i32 - color[k] as i32).pow(2)).sum() };
    (0..palette.len())
        .min_by_key(|&i| distance(&palette[i]))
        .expect("the palette is not empty")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn formats_come_from_the_extension() {
        assert_eq!(
            MovieFormat::from_path("a/b.GIF".as_ref()),
            Some(MovieFormat::Gif)
        );
        assert_eq!(
            MovieFormat::from_path("b.mp4".as_ref()),
            Some(MovieFormat::Mp4)
        );
        assert_eq!(MovieFormat::from_path("b.avi".as_ref()), None);
        assert_eq!(MovieFormat::from_path("gif".as_ref()), None);
        assert_eq!(
            times_path("m/x.gif".as_ref()),
            PathBuf::from("m/x.gif.times.csv")
        );
    }

    #[test]
    fn labels_have_three_digits_or_enough_to_differ() {
        assert_eq!(
            time_labels(&[0.0, 0.1, 1000.0]),
            ["t = 0", "t = 1.00e-1", "t = 1.00e3"]
        );
        assert_eq!(
            time_labels(&[1000.0, 1000.5]),
            ["t = 1.0000e3", "t = 1.0005e3"]
        );
    }

    /// A recording's frames bring their times: each is listed, and stamps that would read
    /// alike get more digits.
    #[test]
    fn a_recording_lists_the_times_its_frames_came_with() {
        let dir = std::env::temp_dir().join(format!("clump-recording-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("r.gif");
        let mut movie =
            MovieWriter::create(&path, MovieFormat::Gif, [32, 16], 20, &View::default(), &[])
                .unwrap();
        for t in [0.5, 1000.0, 1000.4] {
            movie.push_at(RgbaImage::new(32, 16), t).unwrap();
        }
        assert_eq!(movie.labels, ["t = 5.00e-1", "t = 1.00e3", "t = 1.0004e3"]);
        let wrong = movie.push_at(RgbaImage::new(8, 8), 2000.0);
        assert!(
            matches!(wrong, Err(MovieError::FrameSize { .. })),
            "{wrong:?}"
        );
        assert_eq!(movie.frames(), 3);
        movie.finish().unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.join("r.gif.times.csv")).unwrap(),
            "frame,time\n0,0.5\n1,1000\n2,1000.4\n"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_movie_appears_whole_or_not_at_all() {
        let dir = std::env::temp_dir().join(format!("clump-movie-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("m.gif");
        let files = || {
            let mut names: Vec<String> = std::fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().file_name().into_string().unwrap())
                .collect();
            names.sort();
            names
        };
        let create = || {
            MovieWriter::create(
                &path,
                MovieFormat::Gif,
                [32, 16],
                10,
                &View::default(),
                &[1.0, 2.0],
            )
            .unwrap()
        };
        let mut movie = create();
        assert_eq!(files(), ["m.gif.partial"]);
        movie.push(RgbaImage::new(32, 16)).unwrap();
        let wrong = movie.push(RgbaImage::new(16, 16));
        assert!(
            matches!(wrong, Err(MovieError::FrameSize { .. })),
            "{wrong:?}"
        );
        let short = movie.finish();
        assert!(
            matches!(
                short,
                Err(MovieError::FrameCount {
                    expected: 2,
                    found: 1
                })
            ),
            "{short:?}"
        );
        assert!(files().is_empty(), "{:?}", files());

        let mut movie = create();
        movie.push(RgbaImage::new(32, 16)).unwrap();
        movie.push(RgbaImage::new(32, 16)).unwrap();
        movie.finish().unwrap();
        assert_eq!(files(), ["m.gif", "m.gif.times.csv"]);
        assert_eq!(
            std::fs::read_to_string(dir.join("m.gif.times.csv")).unwrap(),
            "frame,time\n0,1\n1,2\n"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn quantizing_keeps_the_colour_map_and_at_most_256_colours() {
        let palette = Palette::Viridis;
        let fixed = fixed_colors(palette, [18, 18, 24]);
        // A colour bar of 500 rows beside a field of colours no map holds.
        let mut image = RgbaImage::from_fn(300, 500, |x, y| {
            if x < 20 {
                let [r, g, b] = palette.eval(1.0 - y as f64 / 499.0);
                image::Rgba([r, g, b, 255])
            } else {
                let h = x.wrapping_mul(2_654_435_761) ^ y.wrapping_mul(40_503);
                image::Rgba([h as u8, (h >> 8) as u8, (h >> 16) as u8, 255])
            }
        });
        let original = image.clone();
        quantize(&mut image, &fixed);
        let colors: HashSet<_> = image.pixels().map(|p| p.0).collect();
        assert!(colors.len() <= 256, "{} colours", colors.len());
        let worst = (0..500)
            .flat_map(|y| (0..20).map(move |x| (x, y)))
            .map(|(x, y)| {
                let (a, b) = (original.get_pixel(x, y), image.get_pixel(x, y));
                (0..3).map(|k| a[k].abs_diff(b[k])).max().unwrap()
            })
            .max()
            .unwrap();
        assert!(worst <= 3, "the bar is off by up to {worst} levels");

        // 256 colours exactly: kept as they are.
        let mut few = RgbaImage::from_fn(16, 16, |x, y| {
            image::Rgba([x as u8 * 16, y as u8 * 16, 7, 255])
        });
        let before = few.clone();
        quantize(&mut few, &fixed);
        assert_eq!(few, before);
    }
}
