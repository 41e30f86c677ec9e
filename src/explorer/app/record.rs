//! Recording the scene from the window into a movie: the Record button and `--record`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use super::super::capture::render_image;
use super::super::ui::Panels;
use super::{App, Gfx, export_renderer};
use crate::render::movie::{MovieFormat, MovieWriter};

/// The movie being recorded from the window: the scene drawn offscreen at its own size, one
/// frame per new simulation frame at most [`RECORD_FPS`] times a wall second, so that it plays
/// back at the pace it was watched.
pub(super) struct Recording {
    movie: MovieWriter,
    path: PathBuf,
    size: [u32; 2],
    /// The simulated time and wall time of the last frame taken.
    last: Option<(f64, Instant)>,
}

/// Frames per second of a recording, taken and played.
const RECORD_FPS: u32 = 20;

impl App {
    /// Starts a movie of the scene at `size` pixels into `path` (GIF or MP4 by its extension).
    pub(super) fn start_recording(&mut self, path: PathBuf, size: [u32; 2]) {
        let Some(format) = MovieFormat::from_path(&path) else {
            self.panels.recording_ended(Err(format!(
                "{}: a recording is a .gif or an .mp4",
                path.display()
            )));
            return;
        };
        match MovieWriter::create(
            &path,
            format,
            size,
            RECORD_FPS,
            &self.panels.export_view(),
            &[],
        ) {
            Ok(movie) => {
                self.recording = Some(Recording {
                    movie,
                    path,
                    size,
                    last: None,
                });
                self.panels.recording_started();
            }
            Err(e) => {
                self.recorded = Some(Err(e.to_string()));
                self.panels.recording_ended(Err(e.to_string()));
            }
        }
    }

    /// Takes the scene into the recording if a new frame came and a frame's time has passed.
    pub(super) fn record_frame(&mut self) {
        let (Some(recording), Some(gfx), Some(frame)) =
            (&mut self.recording, &mut self.gfx, self.panels.frame())
        else {
            return;
        };
        let t = frame.snapshot.time;
        let interval = Duration::from_secs(1) / RECORD_FPS;
        if recording
            .last
            .is_some_and(|(last, at)| last == t || at.elapsed() < interval)
        {
            return;
        }
        let taken = gfx
            .capture(&self.panels, recording.size)
            .and_then(|image| recording.movie.push_at(image, t).map_err(|e| e.to_string()));
        match taken {
            Ok(()) => recording.last = Some((t, Instant::now())),
            Err(e) => {
                // The movie so far is dropped with its writer: a recording is whole or absent.
                self.recording = None;
                self.recorded = Some(Err(e.clone()));
                self.panels.recording_ended(Err(e));
            }
        }
    }

    /// Completes the recording, if one runs, and says where it went.
    pub(super) fn stop_recording(&mut self) {
        if let Some(recording) = self.recording.take() {
            let frames = recording.movie.frames();
            let result = if frames < 2 {
                Err(format!(
                    "a recording of {frames} frame(s) is no movie; it was not written"
                ))
            } else {
                recording
                    .movie
                    .finish()
                    .map(|()| recording.path)
                    .map_err(|e| e.to_string())
            };
            self.recorded = Some(result.clone().map(|path| (path, frames)));
            self.panels.recording_ended(result);
        }
    }
}

impl Gfx {
    /// The current snapshot at `size` with a colour bar, drawn with the window's own device,
    /// read back: a frame of a recording, or an exported PNG.
    pub(super) fn capture(
        &mut self,
        panels: &Panels,
        size: [u32; 2],
    ) -> Result<image::RgbaImage, String> {
        let Some(frame) = panels.frame() else {
            return Err("nothing to export yet".into());
        };
        let renderer = export_renderer(&mut self.export_renderer, &self.device, &self.queue)?;
        render_image(
            &self.device,
            &self.queue,
            renderer,
            &frame.snapshot,
            &panels.export_view(),
            size,
        )
    }
}
