//! The egui panels: system form, run controls, view settings, export, help, live plots, and the
//! scene itself as an image in the central panel.
//!
//! [`Panels`] holds everything the user sees and edits. Each frame it takes the worker's newest
//! frame and reports ([`Panels::on_frame`], [`Panels::on_report`]), draws itself
//! ([`Panels::show`]) and returns what only the window can do ([`Action`]s: commands for the
//! simulation, a PNG export).

mod controls;
mod form;
mod picture;
mod plots;
mod settings;
mod spacetime;
#[cfg(test)]
mod tests;

use super::DEFAULT_DECADES;
use super::limits::FiniteSize;
use super::scene::{Picked, SceneCamera};
use super::series::{History, VelocityHistogram, velocity_histogram};
use super::worker::{Command, Frame, Pause, Report, RunState, SpacetimeView, Speed, WorkerOptions};
use crate::render::{ColorBy, ColorScale, Coloring, View};
use crate::run::preset;
use crate::run::preset::{Preset, PresetColor};
use crate::sim::{Model, SimConfig};
use egui::{Color32, Key, Rect, TextureId};
use std::path::PathBuf;

use controls::generic_watch;
use form::{Form, Validated};
use spacetime::Spacetime;

/// Curve colours, distinct from the particle palettes' greens and purples so that the smoke
/// test can find the curves.
pub const ENERGY_COLOR: Color32 = Color32::from_rgb(255, 128, 0);

pub const MASS_COLOR: Color32 = Color32::from_rgb(0, 170, 255);

const GUIDE_COLOR: Color32 = Color32::from_gray(150);

const ERROR_COLOR: Color32 = Color32::from_rgb(255, 90, 90);

/// The finite-size band and banner: amber, apart from the curves' orange and blue.
const LIMIT_COLOR: Color32 = Color32::from_rgb(230, 190, 60);

const NOTE_COLOR: Color32 = Color32::from_rgb(150, 200, 255);

/// How many decades of t the power-law guides span, back from the newest point.
const GUIDE_DECADES: f64 = 1.5;

/// Height of the live strip of rods above a 1D space-time diagram, in points.
const STRIP_HEIGHT: f32 = 48.0;

/// How the run controls pace simulated time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Pacing {
    Log,
    Linear,
    FlatOut,
}

/// What the window must do on the panels' behalf.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    Send(Command),
    ExportPng {
        path: PathBuf,
        width: u32,
        height: u32,
    },
    /// Record the scene at `size` pixels into a movie (GIF or MP4 by the extension).
    StartRecording {
        path: PathBuf,
        size: [u32; 2],
    },
    StopRecording,
}

/// Everything the user sees and edits.
pub struct Panels {
    title: String,
    description: String,
    form: Form,
    /// The form as last validated, and the outcome.
    validated: Option<(Form, Validated)>,
    /// The elastic-below guard is a flag without a form field; it is carried over as given.
    elastic_below: f64,
    config: SimConfig,
    presets: Vec<Preset>,
    running: bool,
    pacing: Pacing,
    /// log10 of the simulated time per wall second, in linear pacing.
    rate_log10: f64,
    /// Decades of simulated time per wall second, in log pacing.
    decades: f64,
    step_dt: f64,
    /// The factor a step multiplies the time by, in log pacing.
    step_factor: f64,
    /// The next time to pause at, and the preset's pauses: its stops, then its end.
    pause_at: Option<f64>,
    pauses: Vec<f64>,
    /// What a student should watch in the preset's system; another system has a general text.
    watch: (SimConfig, String),
    /// When the run met the finite-size rule.
    finite_size: Option<FiniteSize>,
    /// Commands the panels decided on when a frame came, for the window to send at once.
    pending: Vec<Command>,
    coloring: Coloring,
    camera: SceneCamera,
    history: History,
    run: u64,
    awaiting_start: bool,
    stopped: Option<String>,
    frame: Option<Frame>,
    histogram: Option<VelocityHistogram>,
    picked: Option<Picked>,
    spacetime: Spacetime,
    export_width: u32,
    export_height: u32,
    export_dir: String,
    /// The recording's size and format, and whether one is running.
    movie_width: u32,
    movie_height: u32,
    movie_mp4: bool,
    recording: bool,
    message: Option<(String, bool)>,
    /// Whether the side panels are shown: hidden, the scene takes the window's width (a
    /// projector, a bigger picture).
    show_settings: bool,
    show_plots: bool,
    /// Where the scene and the plots were drawn in the last frame, in points.
    pub scene_rect: Option<Rect>,
    pub plots_rect: Option<Rect>,
    /// Frames per second of the window, for the status line.
    pub fps: f64,
}

/// The scene as the window last rendered it, for the central panel.
#[derive(Clone, Copy, Debug)]
pub struct SceneImage {
    /// For egui to draw; `None` when the window copies the scene into place itself.
    pub texture: Option<TextureId>,
    /// The colour range the renderer used for this picture.
    pub scale: Option<ColorScale>,
}

impl Panels {
    pub fn new(preset: &Preset, config: SimConfig, start_running: bool, speed: Speed) -> Self {
        let color_by = match preset.color_by {
            Some(PresetColor::Mass) => ColorBy::Mass,
            Some(PresetColor::Diameter) => ColorBy::Diameter,
            Some(PresetColor::Speed) => ColorBy::Speed,
            Some(PresetColor::Density) => ColorBy::Density,
            None if config.model == Model::Ggm => ColorBy::Density,
            None => ColorBy::Mass,
        };
        let presets = preset::builtin_names()
            .filter_map(|name| Preset::load(name).ok())
            .collect();
        let watch = preset
            .watch
            .clone()
            .unwrap_or_else(|| generic_watch(config.model, config.dim));
        let mut panels = Self {
            title: preset.name.clone(),
            description: preset.description.clone(),
            form: Form::from_config(&config, preset.box_len.is_some()),
            validated: None,
            elastic_below: config.guard.elastic_below,
            camera: SceneCamera::whole_box(config.dim, config.box_len),
            presets,
            running: start_running,
            pacing: match speed {
                Speed::Log(_) => Pacing::Log,
                Speed::Rate(_) => Pacing::Linear,
                Speed::FlatOut => Pacing::FlatOut,
            },
            rate_log10: match speed {
                Speed::Rate(rate) => rate.log10(),
                _ => 1.0,
            },
            decades: match speed {
                Speed::Log(decades) => decades,
                _ => DEFAULT_DECADES,
            },
            step_dt: 1.0,
            step_factor: 2.0,
            pause_at: preset.pauses().first().copied(),
            pauses: preset.pauses(),
            watch: (config.clone(), watch),
            finite_size: None,
            pending: Vec::new(),
            config,
            coloring: Coloring {
                by: color_by,
                log_scale: matches!(color_by, ColorBy::Mass | ColorBy::Diameter),
                ..Coloring::default()
            },
            history: History::default(),
            run: 0,
            awaiting_start: true,
            stopped: None,
            frame: None,
            histogram: None,
            picked: None,
            spacetime: Spacetime {
                rows: Default::default(),
                dt: 0.0,
                view: SpacetimeView::default(),
                view_number: 0,
                texture: None,
                dirty: false,
                drawn_with: None,
            },
            export_width: 1920,
            export_height: 1080,
            export_dir: ".".into(),
            movie_width: 640,
            movie_height: 640,
            movie_mp4: false,
            recording: false,
            message: None,
            show_settings: true,
            show_plots: true,
            scene_rect: None,
            plots_rect: None,
            fps: 0.0,
        };
        panels.spacetime.view = panels.spacetime_view();
        panels
    }

    /// The worker's options for the panels as they are at the start (and `speed`).
    pub fn worker_options(&self, speed: Speed) -> WorkerOptions {
        WorkerOptions {
            speed,
            spacetime_view: self.spacetime.view.clone(),
            ..WorkerOptions::default()
        }
    }

    /// The commands that set the worker up as the panels are at the start.
    pub fn initial_commands(&self) -> Vec<Command> {
        vec![Command::PauseAt(self.pause_at)]
    }

    /// The commands decided on when frames came, to be sent before anything the user does.
    pub fn take_commands(&mut self) -> Vec<Command> {
        std::mem::take(&mut self.pending)
    }

    pub fn frame(&self) -> Option<&Frame> {
        self.frame.as_ref()
    }

    pub fn plotted_points(&self) -> usize {
        self.history.plotted().len()
    }

    pub fn on_report(&mut self, report: Report) {
        match report {
            Report::Started { run, config } => {
                if config.dim != self.config.dim || config.box_len != self.config.box_len {
                    self.camera = SceneCamera::whole_box(config.dim, config.box_len);
                }
                self.run = run;
                self.config = config;
                self.awaiting_start = false;
                self.stopped = None;
                self.finite_size = None;
                self.history.clear();
                self.picked = None;
                self.frame = None;
                self.spacetime.rows.clear();
            }
            Report::Sample {
                run,
                row,
                scheduled,
            } if run == self.run => self.history.push(row, scheduled),
            Report::SpacetimeRow {
                run,
                view,
                index,
                dt,
                time,
                row,
            } if run == self.run && !self.awaiting_start && view == self.spacetime.view_number => {
                self.add_spacetime_row(time, index as f64 * dt, dt, row)
            }
            Report::FiniteSize { run, reached } if run == self.run && !self.awaiting_start => {
                self.finite_size = Some(reached)
            }
            Report::Exported { result, .. } => {
                self.report_export(result.map_err(|e| format!("checkpoint not written: {e}")))
            }
            // A run whose set-up failed has no start report: its stop replaces the old run.
            Report::Stopped { run, reason } if run >= self.run => {
                if run > self.run {
                    self.run = run;
                    self.history.clear();
                    self.frame = None;
                }
                self.awaiting_start = false;
                self.running = false;
                self.stopped = Some(reason);
            }
            _ => {}
        }
    }

    /// Takes a frame the worker published; frames of a run already replaced are dropped.
    pub fn on_frame(&mut self, frame: Frame) {
        if frame.run != self.run || self.awaiting_start {
            return;
        }
        if let RunState::Paused(pause) = &frame.state {
            self.running = false;
            // A preset's stop reached: the next pause is the one after it.
            if let Pause::At(t) = *pause
                && self.pause_at == Some(t)
                && let Some(&next) = self.pauses.iter().find(|&&p| p > t)
            {
                self.pause_at = Some(next);
                self.pending.push(Command::PauseAt(self.pause_at));
            }
        }
        self.histogram = velocity_histogram(&frame.snapshot, 40);
        self.frame = Some(frame);
    }

    /// What the renderer should draw: the live scene has no colour bar of its own (the panel
    /// draws one beside it, so that the texture maps straight to the world for picking).
    pub fn view(&self) -> View {
        View {
            coloring: self.coloring,
            colorbar: false,
            camera2d: Some(self.camera.camera2d),
            camera3d: Some(self.camera.camera3d),
            ..View::default()
        }
    }

    /// The view of an exported picture: the same, with the renderer's colour bar.
    pub fn export_view(&self) -> View {
        View {
            colorbar: true,
            ..self.view()
        }
    }

    /// Writes the time series so far into the export folder.
    fn export_csv(&self) -> Result<PathBuf, String> {
        let path =
            PathBuf::from(&self.export_dir).join(format!("clump-{}-timeseries.csv", self.title));
        self.history
            .write_csv(&path)
            .map(|()| path)
            .map_err(|e| e.to_string())
    }

    /// Asks the worker to write a resumable folder into the export folder; the answer comes as
    /// [`Report::Exported`]. The state is taken between two events on the simulation thread,
    /// which names the folder by its time (the newest frame may be a little older).
    fn export_checkpoint(&self) -> Action {
        Action::Send(Command::ExportCheckpoint {
            folder: PathBuf::from(&self.export_dir),
            prefix: format!("clump-{}", self.title),
        })
    }

    /// Tells the panels how an export went.
    pub fn report_error(&mut self, message: String) {
        self.message = Some((message, true));
    }

    /// The size of a recording's frames.
    pub fn movie_size(&self) -> [u32; 2] {
        [self.movie_width, self.movie_height]
    }

    pub fn recording_started(&mut self) {
        self.recording = true;
        self.message = Some(("recording…".into(), false));
    }

    /// A recording ended: written to its path, or not, and why.
    pub fn recording_ended(&mut self, result: Result<PathBuf, String>) {
        self.recording = false;
        self.report_export(result);
    }

    /// Where the next recording goes: the export folder, named after the preset and the time.
    fn movie_path(&self) -> PathBuf {
        let t = self.frame.as_ref().map_or(0.0, |f| f.snapshot.time);
        let extension = if self.movie_mp4 { "mp4" } else { "gif" };
        PathBuf::from(&self.export_dir).join(format!("clump-{}-t{t:.4}.{extension}", self.title))
    }

    pub fn report_export(&mut self, result: Result<PathBuf, String>) {
        self.message = Some(match result {
            Ok(path) => (format!("saved {}", path.display()), false),
            Err(e) => (e, true),
        });
    }

    /// Runs one frame of the panels on `input`; returns egui's output and what the window
    /// must do. egui may run a frame in several passes (a pass that changed the layout is
    /// discarded and run again), and only the first sees the input: the actions of every pass
    /// are kept, or a click that came in a discarded pass would be lost.
    pub fn run(
        &mut self,
        ctx: &egui::Context,
        input: egui::RawInput,
        scene: SceneImage,
    ) -> (egui::FullOutput, Vec<Action>) {
        let mut actions = Vec::new();
        let output = ctx.run_ui(input, |ui| actions.extend(self.show(ui, scene)));
        (output, actions)
    }

    /// Draws everything; returns what the window must do.
    pub fn show(&mut self, ui: &mut egui::Ui, scene: SceneImage) -> Vec<Action> {
        let mut actions = Vec::new();
        self.shortcuts(ui, &mut actions);
        // No fills: the window clears to the panel colour (see `app`).
        let frame = egui::Frame::NONE.inner_margin(6.0);
        egui::Panel::top("controls")
            .frame(frame)
            .show(ui, |ui| self.controls(ui, &mut actions));
        if self.show_settings {
            egui::Panel::left("settings")
                .frame(frame)
                .resizable(false)
                .exact_size(290.0)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| self.settings(ui, &mut actions));
                });
        }
        self.plots_rect = None;
        if self.show_plots {
            egui::Panel::right("plots")
                .frame(frame)
                .resizable(false)
                .exact_size(400.0)
                .show(ui, |ui| {
                    self.plots_rect = Some(ui.max_rect());
                    self.plots(ui);
                });
        }
        egui::CentralPanel::no_frame().show(ui, |ui| self.scene(ui, scene));
        self.follow_spacetime_view(&mut actions);
        actions
    }

    fn shortcuts(&mut self, ui: &egui::Ui, actions: &mut Vec<Action>) {
        if ui.ctx().egui_wants_keyboard_input() {
            return;
        }
        let (space, s, r, panels) = ui.input(|i| {
            (
                i.key_pressed(Key::Space),
                i.key_pressed(Key::S),
                i.key_pressed(Key::R),
                i.key_pressed(Key::P),
            )
        });
        if panels {
            // Both go together, and come back together.
            let show = !(self.show_settings || self.show_plots);
            (self.show_settings, self.show_plots) = (show, show);
        }
        if space {
            self.toggle_running(actions);
        }
        if s {
            self.step(actions);
        }
        if r {
            self.reset(actions, self.config.clone());
        }
    }

    fn toggle_running(&mut self, actions: &mut Vec<Action>) {
        if self.stopped.is_some() {
            return;
        }
        self.running = !self.running;
        actions.push(Action::Send(if self.running {
            Command::Run
        } else {
            Command::Pause
        }));
    }

    fn step(&mut self, actions: &mut Vec<Action>) {
        if self.stopped.is_none() {
            self.running = false;
            actions.push(Action::Send(if self.pacing == Pacing::Log {
                Command::StepFactor(self.step_factor)
            } else {
                Command::Step(self.step_dt)
            }));
        }
    }

    fn reset(&mut self, actions: &mut Vec<Action>, config: SimConfig) {
        self.awaiting_start = true;
        self.stopped = None;
        // A run through the preset's pauses starts them again from the first.
        let first = self.pauses.first().copied();
        if self.pause_at != first && self.pause_at.is_some_and(|t| self.pauses.contains(&t)) {
            self.pause_at = first;
            actions.push(Action::Send(Command::PauseAt(self.pause_at)));
        }
        actions.push(Action::Send(Command::Reset(Box::new(config))));
    }

    fn speed(&self) -> Speed {
        match self.pacing {
            Pacing::Log => Speed::Log(self.decades),
            Pacing::Linear => Speed::Rate(10f64.powf(self.rate_log10)),
            Pacing::FlatOut => Speed::FlatOut,
        }
    }
}
