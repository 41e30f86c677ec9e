//! The egui panels: system form, run controls, view settings, export, help, live plots, and the
//! scene itself as an image in the central panel.
//!
//! [`Panels`] holds everything the user sees and edits. Each frame it takes the worker's newest
//! frame and reports ([`Panels::on_frame`], [`Panels::on_report`]), draws itself
//! ([`Panels::show`]) and returns what only the window can do ([`Action`]s: commands for the
//! simulation, a PNG export).

use std::path::PathBuf;

use egui::{Color32, Key, Pos2, Rect, RichText, Sense, Stroke, TextureId, Vec2};
use egui_plot::{
    AxisHints, Bar, BarChart, Corner, GridInput, GridMark, HLine, Legend, Line, LineStyle, Plot,
    PlotPoints, PlotUi, Span, VLine,
};

use super::DEFAULT_DECADES;
use super::limits::{self, FiniteSize};
use super::scene::{Picked, SceneCamera};
use super::series::{
    self, History, VelocityHistogram, cpy_exponent, guide_line, local_slopes, log_log,
    maxwell_boltzmann, velocity_histogram,
};
use super::worker::{
    Command, Frame, Pause, Report, RunState, SPACETIME_ROWS, SPACETIME_WIDTH, SpacetimeView, Speed,
    WorkerOptions,
};
use crate::cli::ModelArgs;
use crate::io::preset::{self, Preset, PresetColor};
use crate::render::spacetime::RodRow;
use crate::render::{Camera2d, ColorBy, ColorRange, ColorScale, Coloring, Palette, View};
use crate::sim::{Model, SimConfig, VelocityDistribution};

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
}

/// Which form field an error is about, to mark it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Field {
    Size,
    Phi,
    E,
    Tc,
    Seed,
}

/// The system form: text as typed, validated into a [`SimConfig`] on every change.
#[derive(Clone, Debug, PartialEq)]
struct Form {
    model: Model,
    dim: usize,
    by_box: bool,
    size: String,
    phi: String,
    e: String,
    tc: String,
    seed: String,
    velocities: VelocityDistribution,
}

impl Form {
    fn from_config(c: &SimConfig, by_box: bool) -> Self {
        Self {
            model: c.model,
            dim: c.dim,
            by_box,
            size: if by_box {
                format!("{}", c.box_len)
            } else {
                c.n.to_string()
            },
            phi: format!("{}", round_sig(c.phi, 6)),
            e: format!("{}", if c.model == Model::Ggm { c.e } else { 0.8 }),
            tc: format!("{}", c.guard.tc),
            seed: c.seed.to_string(),
            velocities: c.velocities,
        }
    }

    /// The configuration, or the reason it is not one (the engine's own message) and the field.
    fn validate(&self, elastic_below: f64) -> Validated {
        let number = |text: &str, name: &str, field| {
            text.trim()
                .parse::<f64>()
                .map_err(|_| (format!("{name}: `{text}` is not a number"), Some(field)))
        };
        let phi = number(&self.phi, "φ", Field::Phi)?;
        let e = number(&self.e, "e", Field::E)?;
        let tc = number(&self.tc, "tc", Field::Tc)?;
        let seed = self.seed.trim().parse::<u64>().map_err(|_| {
            (
                format!("seed: `{}` is not a whole number ≥ 0", self.seed),
                Some(Field::Seed),
            )
        })?;
        let (n, box_len) = if self.by_box {
            (None, Some(number(&self.size, "L", Field::Size)?))
        } else {
            let n = self.size.trim().parse::<usize>().map_err(|_| {
                (
                    format!("N: `{}` is not a whole number", self.size),
                    Some(Field::Size),
                )
            })?;
            (Some(n), None)
        };
        let args = ModelArgs {
            model: Some(self.model),
            dim: Some(self.dim),
            phi: Some(phi),
            n,
            box_len,
            e,
            seed,
            tc,
            elastic_below,
            velocities: self.velocities,
        };
        args.to_config().map_err(|err| {
            let message = err.to_string();
            let field = [
                ("--phi", Field::Phi),
                ("--n ", Field::Size),
                ("--box", Field::Size),
                ("--e ", Field::E),
                ("--tc", Field::Tc),
            ]
            .into_iter()
            .find(|(flag, _)| message.contains(flag))
            .map(|(_, f)| f);
            (message, field)
        })
    }
}

type Validated = Result<SimConfig, (String, Option<Field>)>;

/// A row of a 1D space-time diagram, as drawn by the worker.
struct SpacetimeRow {
    t: f64,
    /// Time since the diagram's first row: a dyadic multiple of `dt`, exact.
    since: f64,
    rods: RodRow,
    /// The row's pixels as last coloured, with the scale and palette used.
    coloured: Option<((ColorScale, Palette), Vec<u8>)>,
}

/// A 1D space-time diagram: one row of pixels per [`Report::SpacetimeRow`], newest at the
/// bottom. The rows are evenly spaced in simulated time, `dt` apart, so that the time axis is
/// linear: when the worker doubles its spacing the rows off the new spacing are dropped, and a
/// row that does not follow the last by `dt` (a gap) starts the diagram afresh.
struct Spacetime {
    rows: std::collections::VecDeque<SpacetimeRow>,
    /// Simulated time between consecutive rows.
    dt: f64,
    /// The view the worker was last told to draw rows with, and its number: rows drawn with an
    /// earlier one are not shown.
    view: SpacetimeView,
    view_number: u64,
    texture: Option<egui::TextureHandle>,
    /// Rows came since the texture was made.
    dirty: bool,
    /// The colouring the texture was made with.
    drawn_with: Option<Coloring>,
}

impl Spacetime {
    /// The diagram's pixels, four bytes each, row after row, in `coloring`'s palette and
    /// range. One automatic range spans all the rows shown, so that a colour means one value
    /// throughout; rows coloured on another range or palette are coloured again.
    fn pixels(&mut self, coloring: &Coloring, background: [u8; 3]) -> Vec<u8> {
        let scale = coloring.scale(
            self.rows
                .iter()
                .flat_map(|row| row.rods.extent.iter().flatten()),
        );
        let key = (scale, coloring.palette);
        let mut pixels = Vec::with_capacity(SPACETIME_WIDTH as usize * self.rows.len() * 4);
        for row in &mut self.rows {
            if row.coloured.as_ref().is_none_or(|(used, _)| *used != key) {
                let rgba = row.rods.colour(&scale, coloring.palette, background);
                row.coloured = Some((key, rgba));
            }
            if let Some((_, rgba)) = &row.coloured {
                pixels.extend_from_slice(rgba);
            }
        }
        pixels
    }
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
    message: Option<(String, bool)>,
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
            message: None,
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

    /// The size in pixels the scene texture should have (the live strip, in 1D).
    pub fn scene_texture_size(&self, pixels_per_point: f32) -> Option<[u32; 2]> {
        let rect = self.scene_rect?;
        let height = if self.config.dim == 1 {
            STRIP_HEIGHT.min(rect.height())
        } else {
            rect.height()
        };
        let w = (rect.width() * pixels_per_point).round() as u32;
        let h = (height * pixels_per_point).round() as u32;
        (w >= 8 && h >= 8).then_some([w, h])
    }

    /// How the worker should draw space-time rows for the scene as it is: only what the
    /// rasterisation depends on (the quantity, its scale, the `x` extent), so that a new
    /// palette or colour range recolours the diagram instead of starting it again.
    pub fn spacetime_view(&self) -> SpacetimeView {
        let camera = self.camera.camera2d;
        SpacetimeView {
            coloring: Coloring {
                palette: Palette::default(),
                range: ColorRange::Auto,
                ..self.coloring
            },
            camera: Some(Camera2d {
                center: [camera.center[0], 0.0],
                half_size: [camera.half_size[0], camera.half_size[0]],
            }),
        }
    }

    /// Tells the worker of a new space-time view, and starts the diagram afresh.
    fn follow_spacetime_view(&mut self, actions: &mut Vec<Action>) {
        let view = self.spacetime_view();
        if self.config.dim == 1 && view != self.spacetime.view {
            self.spacetime.view = view.clone();
            self.spacetime.view_number += 1;
            self.spacetime.rows.clear();
            self.spacetime.dirty = true;
            actions.push(Action::Send(Command::SetSpacetimeView(view)));
        }
    }

    /// Adds `rods`, the row at time `t`, `since` after the diagram's first, on a spacing of
    /// `dt`.
    fn add_spacetime_row(&mut self, t: f64, since: f64, dt: f64, rods: RodRow) {
        let st = &mut self.spacetime;
        if dt > st.dt {
            // A coarser spacing (dt is doubled): keep the rows on it. Times since the first row
            // are dyadic multiples of dt, so the test is exact.
            st.rows.retain(|row| (row.since / dt).fract() == 0.0);
        }
        if st.rows.back().is_some_and(|last| since - last.since != dt) {
            st.rows.clear();
        }
        st.dt = dt;
        st.rows.push_back(SpacetimeRow {
            t,
            since,
            rods,
            coloured: None,
        });
        while st.rows.len() > SPACETIME_ROWS {
            st.rows.pop_front();
        }
        st.dirty = true;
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

    pub fn report_export(&mut self, result: Result<PathBuf, String>) {
        self.message = Some(match result {
            Ok(path) => (format!("saved {}", path.display()), false),
            Err(e) => (e, true),
        });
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
        egui::Panel::left("settings")
            .frame(frame)
            .resizable(false)
            .exact_size(290.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.settings(ui, &mut actions));
            });
        egui::Panel::right("plots")
            .frame(frame)
            .resizable(false)
            .exact_size(400.0)
            .show(ui, |ui| {
                self.plots_rect = Some(ui.max_rect());
                self.plots(ui);
            });
        egui::CentralPanel::no_frame().show(ui, |ui| self.scene(ui, scene));
        self.follow_spacetime_view(&mut actions);
        actions
    }

    fn shortcuts(&mut self, ui: &egui::Ui, actions: &mut Vec<Action>) {
        if ui.ctx().egui_wants_keyboard_input() {
            return;
        }
        let (space, s, r) = ui.input(|i| {
            (
                i.key_pressed(Key::Space),
                i.key_pressed(Key::S),
                i.key_pressed(Key::R),
            )
        });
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

    fn controls(&mut self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
        ui.horizontal_wrapped(|ui| {
            ui.strong(format!("clump explorer · {}", self.title));
            ui.label(RichText::new(&self.description).weak());
        });
        ui.horizontal(|ui| {
            let label = if self.running { "Pause" } else { "Run" };
            if ui
                .add_enabled(self.stopped.is_none(), egui::Button::new(label))
                .on_hover_text("space")
                .clicked()
            {
                self.toggle_running(actions);
            }
            let step_hint = if self.pacing == Pacing::Log {
                "s: multiply t by this factor, then pause"
            } else {
                "s: advance by Δt, then pause"
            };
            if ui
                .add_enabled(self.stopped.is_none(), egui::Button::new("Step"))
                .on_hover_text(step_hint)
                .clicked()
            {
                self.step(actions);
            }
            if self.pacing == Pacing::Log {
                ui.add(
                    egui::DragValue::new(&mut self.step_factor)
                        .range(1.01..=100.0)
                        .speed(0.02)
                        .prefix("t × "),
                );
            } else {
                ui.add(
                    egui::DragValue::new(&mut self.step_dt)
                        .range(1e-4..=1e6)
                        .speed(0.05)
                        .prefix("Δt "),
                );
            }
            if ui
                .button("Reset")
                .on_hover_text("r: start this system again at t = 0")
                .clicked()
            {
                self.reset(actions, self.config.clone());
            }
            ui.separator();
            let before = self.pacing;
            ui.selectable_value(&mut self.pacing, Pacing::Log, "log t")
                .on_hover_text("decades of t per second: each decade takes the same wall time");
            ui.selectable_value(&mut self.pacing, Pacing::Linear, "linear")
                .on_hover_text("simulated time per second, at an even pace");
            ui.selectable_value(&mut self.pacing, Pacing::FlatOut, "max")
                .on_hover_text("as fast as possible");
            let slider = match self.pacing {
                Pacing::Log => Some(
                    egui::Slider::new(&mut self.decades, 0.05..=3.0)
                        .text("decades / s")
                        .logarithmic(true)
                        .fixed_decimals(2),
                ),
                Pacing::Linear => Some(
                    egui::Slider::new(&mut self.rate_log10, -3.0..=4.0)
                        .text("log10 (sim time / s)")
                        .fixed_decimals(1),
                ),
                Pacing::FlatOut => None,
            };
            let moved = slider.is_some_and(|slider| ui.add(slider).changed());
            if moved || self.pacing != before {
                actions.push(Action::Send(Command::SetSpeed(self.speed())));
            }
            ui.separator();
            let mut pause = self.pause_at.is_some();
            if ui.checkbox(&mut pause, "pause at t =").changed() {
                self.pause_at = pause.then_some(self.pause_at.unwrap_or(1000.0));
                actions.push(Action::Send(Command::PauseAt(self.pause_at)));
            }
            if let Some(t) = &mut self.pause_at
                && ui
                    .add(egui::DragValue::new(t).range(1e-3..=1e9).speed(10.0))
                    .changed()
            {
                actions.push(Action::Send(Command::PauseAt(self.pause_at)));
            }
        });
        ui.horizontal(|ui| {
            if self.awaiting_start {
                ui.spinner();
                ui.label("setting the system up…");
            }
            if let Some(f) = &self.frame {
                let m = &f.measurements;
                let energy = self
                    .history
                    .scheduled()
                    .first()
                    .map_or(1.0, |r0| m.kinetic_energy / r0.kinetic_energy);
                // A rate only while the system moves (running, or stepping while paused).
                let idle = f.collision_rate == 0.0;
                let pace = match &f.state {
                    RunState::Stopped(_) if self.finite_size.is_some() => "finite size reached",
                    RunState::Stopped(_) => "stopped",
                    RunState::Paused(Pause::FiniteSize(_)) if idle => "finite size reached",
                    RunState::Paused(_) if idle => "paused",
                    _ => "",
                };
                let pace = if pace.is_empty() {
                    format!("{:>9.3e} collisions/s", f.collision_rate)
                } else {
                    format!("{pace:>20}")
                };
                ui.monospace(format!(
                    "t = {:<11.5}  collisions = {:<11}  N = {:<8}  E/E0 = {energy:<9.3e}  \
                     {pace}  {:>5.1} fps",
                    m.time, m.collisions, m.n_particles, self.fps
                ));
            }
            // A finite-size stop has the banner over the scene instead.
            if let (Some(reason), None) = (&self.stopped, &self.finite_size) {
                ui.colored_label(ERROR_COLOR, format!("stopped: {reason}"));
            }
        });
    }

    /// What to watch in the system shown.
    fn watch_text(&self) -> String {
        let (config, text) = &self.watch;
        if *config == self.config {
            text.clone()
        } else {
            generic_watch(self.config.model, self.config.dim)
        }
    }

    /// The state of the run in words, with the reason for a pause.
    pub fn state_text(&self) -> Option<String> {
        let state = &self.frame.as_ref()?.state;
        Some(match state {
            RunState::Paused(Pause::At(t)) if self.pauses.last() == Some(t) => {
                format!("paused at the end time t = {t:.6e}")
            }
            RunState::Paused(Pause::At(t)) if self.pauses.contains(t) => {
                format!("paused at t = {t:.6e}, a stop of this preset")
            }
            state => state.to_string(),
        })
    }

    /// The note over the scene: why the run waits, and what to do.
    fn banner(&self) -> Option<(String, String, Color32)> {
        let frame = self.frame.as_ref()?;
        if let (Some(_), Some(reached)) = (&self.stopped, &self.finite_size) {
            return Some((
                format!("Finite size: the run ends at t = {:.4e}", reached.time),
                format!(
                    "{}. The engine cannot go on; {}.",
                    capitalised(&reached.why),
                    limits::ADVICE
                ),
                LIMIT_COLOR,
            ));
        }
        let RunState::Paused(pause) = &frame.state else {
            return None;
        };
        match pause {
            Pause::FiniteSize(reached) => Some((
                format!("Finite size reached at t = {:.4e}", reached.time),
                format!(
                    "{}. From here on the box, not the dynamics, sets what happens: the plots \
                     shade these times. {}; Run goes on regardless.",
                    capitalised(&reached.why),
                    capitalised(limits::ADVICE)
                ),
                LIMIT_COLOR,
            )),
            Pause::At(t) if self.pauses.last() == Some(t) => Some((
                format!("Paused at t = {t}, the end of this preset"),
                "Raise \"pause at\" to go on, or pick another preset.".to_string(),
                NOTE_COLOR,
            )),
            Pause::At(t) if self.pauses.contains(t) => Some((
                format!("Paused at t = {t}, one of this preset's times"),
                format!(
                    "See What to watch. Run goes on to t = {}.",
                    self.pause_at
                        .map_or("the end".to_string(), |next| next.to_string())
                ),
                NOTE_COLOR,
            )),
            Pause::At(_) | Pause::Asked => None,
        }
    }

    fn speed(&self) -> Speed {
        match self.pacing {
            Pacing::Log => Speed::Log(self.decades),
            Pacing::Linear => Speed::Rate(10f64.powf(self.rate_log10)),
            Pacing::FlatOut => Speed::FlatOut,
        }
    }

    fn settings(&mut self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
        egui::CollapsingHeader::new(RichText::new("What to watch").heading())
            .default_open(true)
            .show(ui, |ui| ui.label(self.watch_text()));
        ui.separator();
        ui.heading("System");
        self.preset_picker(ui, actions);
        // Validation reads /proc/meminfo (the engine's memory check): redo it only on edits.
        if self
            .validated
            .as_ref()
            .is_none_or(|(form, _)| *form != self.form)
        {
            let result = self.form.validate(self.elastic_below);
            self.validated = Some((self.form.clone(), result));
        }
        let Some((_, validated)) = self.validated.clone() else {
            return;
        };
        let bad = validated.as_ref().err().and_then(|(_, f)| *f);
        egui::Grid::new("form").num_columns(2).show(ui, |ui| {
            ui.label("model");
            egui::ComboBox::from_id_salt("model")
                .selected_text(match self.form.model {
                    Model::Bam => "BAM (aggregation)",
                    Model::Ggm => "GGM (granular gas)",
                })
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut self.form.model, Model::Bam, "BAM (aggregation)");
                    ui.selectable_value(&mut self.form.model, Model::Ggm, "GGM (granular gas)");
                });
            ui.end_row();
            ui.label("dimension");
            ui.horizontal(|ui| {
                for d in 1..=3 {
                    ui.selectable_value(&mut self.form.dim, d, format!("{d}D"));
                }
            });
            ui.end_row();
            ui.horizontal(|ui| {
                ui.selectable_value(&mut self.form.by_box, false, "N");
                ui.selectable_value(&mut self.form.by_box, true, "L");
            });
            text_field(ui, &mut self.form.size, bad == Some(Field::Size));
            ui.end_row();
            ui.label("φ");
            text_field(ui, &mut self.form.phi, bad == Some(Field::Phi));
            ui.end_row();
            if self.form.model == Model::Ggm {
                ui.label("e");
                text_field(ui, &mut self.form.e, bad == Some(Field::E));
                ui.end_row();
                ui.label("collapse guard tc").on_hover_text(
                    "TC model: a collision within tc of a particle's previous one is elastic; \
                     0 is off",
                );
                text_field(ui, &mut self.form.tc, bad == Some(Field::Tc));
                ui.end_row();
            }
            ui.label("seed");
            text_field(ui, &mut self.form.seed, bad == Some(Field::Seed));
            ui.end_row();
            ui.label("velocities");
            ui.horizontal(|ui| {
                let v = &mut self.form.velocities;
                ui.selectable_value(v, VelocityDistribution::Gaussian, "gaussian");
                ui.selectable_value(v, VelocityDistribution::Uniform, "uniform");
            });
            ui.end_row();
        });
        ui.horizontal(|ui| {
            let apply = ui.add_enabled(validated.is_ok(), egui::Button::new("Apply"));
            if let Ok(config) = &validated {
                ui.label(format!("N = {}, L = {:.4}", config.n, config.box_len));
                if apply.clicked() {
                    self.reset(actions, config.clone());
                }
            }
        });
        if let Err((message, _)) = &validated {
            ui.colored_label(ERROR_COLOR, message);
        }

        ui.separator();
        ui.heading("View");
        egui::Grid::new("view").num_columns(2).show(ui, |ui| {
            ui.label("colour by");
            egui::ComboBox::from_id_salt("color_by")
                .selected_text(self.coloring.by.label())
                .show_ui(ui, |ui| {
                    for by in [
                        ColorBy::Mass,
                        ColorBy::Diameter,
                        ColorBy::Speed,
                        ColorBy::Density,
                    ] {
                        ui.selectable_value(&mut self.coloring.by, by, by.label());
                    }
                });
            ui.end_row();
            ui.label("palette");
            egui::ComboBox::from_id_salt("palette")
                .selected_text(format!("{:?}", self.coloring.palette))
                .show_ui(ui, |ui| {
                    for p in [
                        Palette::Viridis,
                        Palette::Inferno,
                        Palette::Magma,
                        Palette::Plasma,
                        Palette::Cividis,
                        Palette::Turbo,
                    ] {
                        ui.selectable_value(&mut self.coloring.palette, p, format!("{p:?}"));
                    }
                });
            ui.end_row();
        });
        ui.checkbox(&mut self.coloring.log_scale, "logarithmic colours");
        // A fixed range never applies here: the live range follows the data.
        self.coloring.range = ColorRange::Auto;
        if ui
            .button("Whole box")
            .on_hover_text("reset pan, zoom and orbit")
            .clicked()
        {
            self.camera = SceneCamera::whole_box(self.config.dim, self.config.box_len);
        }
        ui.label(
            RichText::new(match self.config.dim {
                3 => "drag: orbit · wheel: zoom · click: pick a particle",
                1 => "drag: pan · wheel: zoom · click the strip: pick a rod",
                _ => "drag: pan · wheel: zoom · click: pick a particle",
            })
            .weak(),
        );
        if let Some(p) = &self.picked {
            ui.separator();
            ui.strong(format!("particle at t = {:.4}", p.time));
            let d = self.config.dim;
            let v = &p.velocity[..d];
            ui.monospace(format!(
                "mass      {:.5}\ndiameter  {:.5}\nposition  {:?}\nvelocity  {:?}\nspeed     {:.5}",
                p.mass,
                p.diameter,
                &p.position[..d],
                v,
                v.iter().map(|x| x * x).sum::<f32>().sqrt()
            ));
        }

        ui.separator();
        ui.heading("Export");
        ui.horizontal(|ui| {
            ui.label("folder");
            ui.text_edit_singleline(&mut self.export_dir);
        });
        ui.horizontal(|ui| {
            ui.add(egui::DragValue::new(&mut self.export_width).range(16..=8192));
            ui.label("×");
            ui.add(egui::DragValue::new(&mut self.export_height).range(16..=8192));
            if ui
                .button("PNG")
                .on_hover_text("the scene at this size, with a colour bar")
                .clicked()
            {
                let t = self.frame.as_ref().map_or(0.0, |f| f.snapshot.time);
                actions.push(Action::ExportPng {
                    path: PathBuf::from(&self.export_dir)
                        .join(format!("clump-{}-t{t:.4}.png", self.title)),
                    width: self.export_width,
                    height: self.export_height,
                });
            }
        });
        ui.horizontal(|ui| {
            if ui
                .button("time series CSV")
                .on_hover_text(
                    "the log-spaced samples, with the columns of clump run's timeseries.csv",
                )
                .clicked()
            {
                let result = self.export_csv();
                self.report_export(result);
            }
            if ui
                .add_enabled(self.frame.is_some(), egui::Button::new("checkpoint"))
                .on_hover_text(
                    "a folder that `clump run --resume FOLDER` continues: this state, the \
                     samples so far, on to the pause-at time if it lies ahead, else to ten \
                     times the present time",
                )
                .clicked()
            {
                actions.push(self.export_checkpoint());
            }
        });
        if let Some((message, error)) = &self.message {
            let color = if *error {
                ERROR_COLOR
            } else {
                ui.visuals().text_color()
            };
            ui.colored_label(color, message);
        }

        ui.separator();
        egui::CollapsingHeader::new("Help")
            .default_open(false)
            .show(ui, |ui| {
                ui.monospace("space  run / pause\ns      step by Δt\nr      reset to t = 0");
                ui.label(
                    "Plots: E(t)/E0 and the mean mass m(t) (cluster mass for GGM) on log-log axes \
                 with the CPY power laws t^(−2d/(d+2)) and t^(2d/(d+2)) as dashed guides; \
                 the instantaneous \
                 exponents θ_i = −d ln E/d ln t and ζ_i = d ln m/d ln t; and the velocity \
                 components c = v √(m/kT) against the Maxwell–Boltzmann density.",
                );
            });
    }

    fn preset_picker(&mut self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
        let mut chosen = None;
        egui::ComboBox::from_id_salt("preset")
            .selected_text(format!("preset: {}", self.title))
            .width(260.0)
            .show_ui(ui, |ui| {
                for (i, p) in self.presets.iter().enumerate() {
                    if ui
                        .selectable_label(p.name == self.title, &p.name)
                        .on_hover_text(&p.description)
                        .clicked()
                    {
                        chosen = Some(i);
                    }
                }
            });
        if let Some(i) = chosen {
            let preset = self.presets[i].clone();
            if let Ok(config) = preset.config() {
                let (running, speed) = (self.running, self.speed());
                *self = Self {
                    export_dir: std::mem::take(&mut self.export_dir),
                    decades: self.decades,
                    rate_log10: self.rate_log10,
                    ..Self::new(&preset, config.clone(), running, speed)
                };
                actions.push(Action::Send(Command::PauseAt(self.pause_at)));
                self.reset(actions, config);
            }
        }
    }

    fn plots(&mut self, ui: &mut egui::Ui) {
        let d = self.config.dim;
        let s = cpy_exponent(d);
        let rows = self.history.plotted();
        let energy = log_log(rows, |r| r.energy_ratio);
        let mass = log_log(rows, |r| r.mean_mass);
        // Guides span the last decades only, where the power law should hold, and so do not
        // stretch the axes far beyond the data.
        let guide_range = |points: &[[f64; 2]]| match (points.first(), points.last()) {
            (Some(a), Some(b)) => (a[0].max(b[0] - GUIDE_DECADES), b[0]),
            _ => (-2.0, 0.0),
        };
        let height = ((ui.available_height() - 120.0) / 4.0).max(80.0);
        let now = self
            .frame
            .as_ref()
            .map(|f| f.measurements.time)
            .filter(|&t| t > 0.0)
            .map(f64::log10);
        let limit = self.finite_size.as_ref().map(|f| f.time.log10());
        let marks = |plot: &mut PlotUi| time_marks(plot, now, limit);

        ui.label(RichText::new("E(t) / E0").color(ENERGY_COLOR));
        log_plot("energy", "E/E0", height, Corner::LeftBottom).show(ui, |plot| {
            marks(plot);
            if let Some(&last) = energy.last() {
                plot.line(dashed_guide(
                    guide_line(last, -s, guide_range(&energy)),
                    format!("CPY t^-{s:.3}"),
                ));
            }
            plot.line(
                Line::new("E/E0", PlotPoints::new(energy.clone()))
                    .color(ENERGY_COLOR)
                    .width(2.0),
            );
        });

        let mass_label = match self.config.model {
            Model::Bam => "mean mass m(t)",
            Model::Ggm => "mean cluster mass m(t)",
        };
        ui.label(RichText::new(mass_label).color(MASS_COLOR));
        log_plot("mass", "m", height, Corner::LeftTop).show(ui, |plot| {
            marks(plot);
            if let Some(&last) = mass.last() {
                plot.line(dashed_guide(
                    guide_line(last, s, guide_range(&mass)),
                    format!("CPY t^{s:.3}"),
                ));
            }
            plot.line(
                Line::new("m", PlotPoints::new(mass.clone()))
                    .color(MASS_COLOR)
                    .width(2.0),
            );
        });

        ui.label("instantaneous exponents θ_i, ζ_i");
        let theta: Vec<[f64; 2]> = local_slopes(&energy)
            .into_iter()
            .map(|[x, y]| [x, -y])
            .collect();
        let zeta = local_slopes(&mass);
        Plot::new("exponents")
            .height(height)
            .legend(legend(Corner::LeftTop))
            .x_grid_spacer(log_grid)
            .custom_x_axes(vec![log_axis("t")])
            .include_y(0.0)
            .include_y(s * 1.2)
            .show_background(false)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .show(ui, |plot| {
                marks(plot);
                plot.hline(
                    HLine::new(format!("CPY {s:.3}"), s)
                        .color(GUIDE_COLOR)
                        .style(LineStyle::dashed_dense()),
                );
                plot.line(Line::new("θ_i", PlotPoints::new(theta)).color(ENERGY_COLOR));
                plot.line(Line::new("ζ_i", PlotPoints::new(zeta)).color(MASS_COLOR));
            });

        match &self.histogram {
            Some(h) => ui.label(format!(
                "velocity components c = v √(m/kT): kurtosis {:.2} (Maxwell–Boltzmann 3)",
                h.kurtosis
            )),
            None => ui.label("velocity components"),
        };
        let histogram = self.histogram.clone();
        Plot::new("velocities")
            .height(height)
            .legend(legend(Corner::RightTop))
            .include_y(0.0)
            .include_y(0.45)
            .include_x(-series::HISTOGRAM_RANGE)
            .include_x(series::HISTOGRAM_RANGE)
            .show_background(false)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .show(ui, |plot| {
                if let Some(h) = histogram {
                    let bars = h
                        .bins
                        .iter()
                        .map(|b| Bar::new(b[0], b[1]).width(h.bin_width))
                        .collect();
                    plot.bar_chart(
                        BarChart::new("simulation", bars).color(Color32::from_rgb(120, 120, 200)),
                    );
                }
                let mb = PlotPoints::from_explicit_callback(maxwell_boltzmann, -4.0..=4.0, 200);
                plot.line(
                    Line::new("Maxwell–Boltzmann", mb)
                        .color(Color32::WHITE)
                        .width(1.5),
                );
            });
    }

    fn scene(&mut self, ui: &mut egui::Ui, scene: SceneImage) {
        let full = ui.available_rect_before_wrap();
        let bar_width = 70.0;
        let rect = Rect::from_min_max(full.min, Pos2::new(full.max.x - bar_width, full.max.y));
        self.scene_rect = Some(rect);
        let response = ui.allocate_rect(rect, Sense::click_and_drag());
        let painter = ui.painter_at(full);
        let strip = if self.config.dim == 1 {
            Rect::from_min_size(
                rect.min,
                Vec2::new(rect.width(), STRIP_HEIGHT.min(rect.height())),
            )
        } else {
            rect
        };
        // The scene's background around what the scene texture covers (all of it when egui
        // draws the texture, so it shows before the first frame too).
        let background = Color32::from_rgb(18, 18, 24);
        if let Some(texture) = scene.texture {
            painter.rect_filled(full, 0.0, background);
            let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
            painter.image(texture, strip, uv, Color32::WHITE);
        } else {
            painter.rect_filled(
                Rect::from_min_max(Pos2::new(rect.max.x, full.min.y), full.max),
                0.0,
                background,
            );
            if strip.max.y < full.max.y {
                painter.rect_filled(
                    Rect::from_min_max(
                        Pos2::new(full.min.x, strip.max.y),
                        Pos2::new(rect.max.x, full.max.y),
                    ),
                    0.0,
                    background,
                );
            }
        }
        if let Some(scale) = scene.scale {
            let bar = Rect::from_min_max(Pos2::new(rect.max.x, full.min.y), full.max);
            colorbar(
                &painter,
                bar,
                &scale,
                self.coloring.palette,
                self.coloring.by.label(),
            );
        }
        if self.config.dim == 1 {
            self.draw_spacetime(
                ui,
                &painter,
                Rect::from_min_max(Pos2::new(rect.min.x, strip.max.y + 4.0), rect.max),
            );
        }
        if let Some(p) = &self.picked
            && self.config.dim == 2
            && let Some(at) = self.world_to_point(p.position, strip)
        {
            painter.circle_stroke(at, 8.0, Stroke::new(2.0, Color32::WHITE));
        }

        if let Some((title, body, accent)) = self.banner() {
            // In 1D the top holds the rods of the present; the bottom is free.
            let at_top = self.config.dim != 1;
            banner(&painter, rect, at_top, &title, &body, accent);
        }

        let size = [strip.width(), strip.height()];
        if response.dragged() {
            let d = response.drag_delta();
            self.camera.drag([d.x, d.y], size);
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0
                && let Some(pos) = response.hover_pos()
            {
                let at = pos - strip.min;
                self.camera.zoom((scroll * 0.004).exp(), [at.x, at.y], size);
            }
        }
        if response.clicked()
            && let (Some(pos), Some(frame)) = (response.interact_pointer_pos(), &self.frame)
            && strip.contains(pos)
        {
            let at = pos - strip.min;
            let snapshot = &frame.snapshot;
            self.picked = self.camera.pick_particle(snapshot, [at.x, at.y], size);
        }
    }

    /// Where a 2D world point lies on the scene, inverting the camera around the strip's centre.
    fn world_to_point(&self, p: [f32; 3], strip: Rect) -> Option<Pos2> {
        let c = &self.camera.camera2d;
        let px = (2.0 * c.half_size[0] / strip.width()).max(2.0 * c.half_size[1] / strip.height());
        let at = Pos2::new(
            strip.center().x + (p[0] - c.center[0]) / px,
            strip.center().y - (p[1] - c.center[1]) / px,
        );
        strip.contains(at).then_some(at)
    }

    fn draw_spacetime(&mut self, ui: &egui::Ui, painter: &egui::Painter, area: Rect) {
        let background = self.view().background;
        let st = &mut self.spacetime;
        if st.rows.is_empty() || area.height() < 8.0 {
            return;
        }
        if st.dirty || st.drawn_with != Some(self.coloring) {
            st.drawn_with = Some(self.coloring);
            let pixels = st.pixels(&self.coloring, background);
            let width = SPACETIME_WIDTH as usize;
            let image = egui::ColorImage::from_rgba_unmultiplied([width, st.rows.len()], &pixels);
            match &mut st.texture {
                Some(t) => t.set(image, egui::TextureOptions::LINEAR),
                None => {
                    st.texture = Some(ui.ctx().load_texture(
                        "spacetime",
                        image,
                        egui::TextureOptions::LINEAR,
                    ))
                }
            }
            st.dirty = false;
        }
        let Some(texture) = &st.texture else { return };
        let rows = st.rows.len() as f32;
        let height = area.height().min(rows.max(area.height() * 0.25));
        let target = Rect::from_min_size(area.min, Vec2::new(area.width(), height));
        let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
        painter.image(texture.id(), target, uv, Color32::WHITE);
        if let (Some(first), Some(last)) = (st.rows.front(), st.rows.back()) {
            axis_label(
                painter,
                target.left_top() + Vec2::new(4.0, 2.0),
                egui::Align2::LEFT_TOP,
                format!("t = {}", format_time(first.t)),
            );
            axis_label(
                painter,
                target.left_bottom() + Vec2::new(4.0, -2.0),
                egui::Align2::LEFT_BOTTOM,
                format!(
                    "t = {} ↓ time, linear: one row per Δt = {}",
                    format_time(last.t),
                    format_time(st.dt)
                ),
            );
        }
    }
}

/// The present time as a vertical line, and the times past the finite-size limit as a band
/// (both in log10 t).
fn time_marks(plot: &mut PlotUi, now: Option<f64>, limit: Option<f64>) {
    if let Some(from) = limit {
        plot.span(
            Span::new("finite size", from..=f64::INFINITY)
                .fill(LIMIT_COLOR.gamma_multiply(0.18))
                .border_color(LIMIT_COLOR)
                .border_width(1.5),
        );
    }
    if let Some(x) = now {
        plot.vline(
            VLine::new("", x)
                .color(Color32::from_gray(200))
                .style(LineStyle::dotted_dense()),
        );
    }
}

/// A note over the top or the bottom of the scene: a title, then wrapped text.
fn banner(
    painter: &egui::Painter,
    area: Rect,
    at_top: bool,
    title: &str,
    body: &str,
    accent: Color32,
) {
    let width = (area.width() - 24.0).clamp(40.0, 560.0);
    let title = painter.layout(
        title.to_string(),
        egui::FontId::proportional(15.0),
        accent,
        width,
    );
    let body = painter.layout(
        body.to_string(),
        egui::FontId::proportional(13.0),
        Color32::from_gray(235),
        width,
    );
    let size = Vec2::new(
        title.size().x.max(body.size().x),
        title.size().y + 4.0 + body.size().y,
    );
    let y = if at_top {
        area.min.y + 12.0
    } else {
        area.max.y - 12.0 - size.y
    };
    let at = Pos2::new(area.center().x - size.x / 2.0, y);
    let backing = Rect::from_min_size(at, size).expand(8.0);
    painter.rect_filled(backing, 4.0, Color32::from_black_alpha(215));
    painter.rect_stroke(
        backing,
        4.0,
        Stroke::new(1.5, accent),
        egui::StrokeKind::Outside,
    );
    let below = at + Vec2::new(0.0, title.size().y + 4.0);
    painter.galley(at, title, accent);
    painter.galley(below, body, Color32::from_gray(235));
}

/// What to watch in a system whose preset says nothing.
fn generic_watch(model: Model, dim: usize) -> String {
    let s = cpy_exponent(dim);
    match model {
        Model::Bam => format!(
            "Ballistic aggregation in {dim}D: spheres that touch merge, so their number falls, \
             the mean mass m grows and every merger loses energy. E/E0 and m turn into power \
             laws; θ_i and ζ_i level off near the dashed guide, the CPY exponent 2d/(d+2) = \
             {s:.3}. The run pauses at its finite-size limit: fewer than 100 spheres left, \
             or one half the box across."
        ),
        Model::Ggm => format!(
            "A granular gas in {dim}D: every collision loses energy. It first cools evenly by \
             Haff's law (θ_i near 2), then, in a box large enough, dense clusters form and the \
             cooling slows: θ_i falls towards the dashed guide, the CPY exponent 2d/(d+2) = \
             {s:.3}, while the mean cluster mass m grows."
        ),
    }
}

/// Text on a dark backing, legible over the space-time diagram.
fn axis_label(painter: &egui::Painter, at: Pos2, align: egui::Align2, text: String) {
    let galley =
        painter.layout_no_wrap(text, egui::FontId::monospace(11.0), Color32::from_gray(230));
    let rect = align.anchor_size(at, galley.size());
    painter.rect_filled(rect.expand(2.0), 2.0, Color32::from_black_alpha(190));
    painter.galley(rect.min, galley, Color32::from_gray(230));
}

fn text_field(ui: &mut egui::Ui, text: &mut String, bad: bool) {
    let mut edit = egui::TextEdit::singleline(text).desired_width(110.0);
    if bad {
        edit = edit.text_color(ERROR_COLOR);
    }
    let response = ui.add(edit);
    if bad {
        ui.painter().rect_stroke(
            response.rect,
            2.0,
            Stroke::new(1.5, ERROR_COLOR),
            egui::StrokeKind::Outside,
        );
    }
}

/// `text` with its first letter in upper case, to begin a sentence.
fn capitalised(text: &str) -> String {
    let mut chars = text.chars();
    chars
        .next()
        .map_or_else(String::new, |c| c.to_uppercase().chain(chars).collect())
}

fn round_sig(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

/// Decade marks and the minor marks at log10(2..9) inside the visible range: log axes for data
/// plotted as log10 (egui_plot has no logarithmic axes).
fn log_grid(input: GridInput) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    if !(lo.is_finite() && hi.is_finite()) || hi - lo > 60.0 {
        return Vec::new();
    }
    let mut marks = Vec::new();
    for k in lo.floor() as i64..=hi.ceil() as i64 {
        for m in 1..=9 {
            let value = k as f64 + (m as f64).log10();
            if (lo..=hi).contains(&value) {
                let step_size = if m == 1 { 1.0 } else { 0.1 };
                marks.push(GridMark { value, step_size });
            }
        }
    }
    marks
}

/// Labels decades as 1e{k} and leaves the minor marks unlabelled.
fn log_axis<'a>(label: &str) -> AxisHints<'a> {
    AxisHints::new_x()
        .label(label.to_string())
        .formatter(|mark, _| decade_label(mark.value))
        .label_spacing(28.0..=40.0)
}

fn decade_label(value: f64) -> String {
    let k = value.round();
    if (value - k).abs() < 1e-9 {
        format!("1e{}", k as i64)
    } else {
        String::new()
    }
}

fn legend(corner: Corner) -> Legend {
    Legend::default()
        .position(corner)
        .text_style(egui::TextStyle::Small)
        .background_alpha(0.6)
}

fn log_plot<'a>(id: &str, y_label: &str, height: f32, corner: Corner) -> Plot<'a> {
    Plot::new(id.to_string())
        .height(height)
        .legend(legend(corner))
        .x_grid_spacer(log_grid)
        .y_grid_spacer(log_grid)
        .custom_x_axes(vec![log_axis("t")])
        .custom_y_axes(vec![
            AxisHints::new_y()
                .label(y_label.to_string())
                .formatter(|mark, _| decade_label(mark.value))
                .label_spacing(14.0..=20.0),
        ])
        .show_background(false)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
}

fn dashed_guide(points: Vec<[f64; 2]>, name: String) -> Line<'static> {
    Line::new(name, PlotPoints::new(points))
        .color(GUIDE_COLOR)
        .style(LineStyle::dashed_dense())
}

/// A vertical colour bar with five labelled ticks, minimum at the bottom.
fn colorbar(
    painter: &egui::Painter,
    rect: Rect,
    scale: &ColorScale,
    palette: Palette,
    title: &str,
) {
    let ink = Color32::from_gray(225);
    let font = egui::FontId::proportional(12.0);
    let bar = Rect::from_min_max(
        Pos2::new(rect.min.x + 8.0, rect.min.y + 28.0),
        Pos2::new(rect.min.x + 22.0, rect.max.y - 14.0),
    );
    if bar.height() < 40.0 {
        return;
    }
    painter.text(
        Pos2::new(rect.min.x + 6.0, rect.min.y + 8.0),
        egui::Align2::LEFT_TOP,
        title,
        font.clone(),
        ink,
    );
    let mut mesh = egui::Mesh::default();
    let steps = 64;
    for k in 0..=steps {
        let f = k as f64 / steps as f64;
        let [r, g, b] = palette.eval(f);
        let y = bar.max.y - f as f32 * bar.height();
        let c = Color32::from_rgb(r, g, b);
        mesh.colored_vertex(Pos2::new(bar.min.x, y), c);
        mesh.colored_vertex(Pos2::new(bar.max.x, y), c);
        if k > 0 {
            let i = 2 * k as u32;
            mesh.add_triangle(i - 2, i - 1, i);
            mesh.add_triangle(i - 1, i + 1, i);
        }
    }
    painter.add(egui::Shape::mesh(mesh));
    for k in 0..=4 {
        let f = k as f64 / 4.0;
        let value = if scale.log {
            10f64.powf(scale.min.log10() + f * (scale.max.log10() - scale.min.log10()))
        } else {
            scale.min + f * (scale.max - scale.min)
        };
        let y = bar.max.y - f as f32 * bar.height();
        painter.line_segment(
            [Pos2::new(bar.max.x, y), Pos2::new(bar.max.x + 4.0, y)],
            Stroke::new(1.0, ink),
        );
        painter.text(
            Pos2::new(bar.max.x + 6.0, y),
            egui::Align2::LEFT_CENTER,
            format_tick(value),
            font.clone(),
            ink,
        );
    }
}

/// A time for the space-time diagram's axis: enough digits for rows 2^-10 apart.
fn format_time(t: f64) -> String {
    if t != 0.0 && !(1e-2..1e5).contains(&t.abs()) {
        format!("{t:.4e}")
    } else {
        format!("{t:.4}")
    }
}

fn format_tick(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(0.01..10_000.0).contains(&a) {
        format!("{v:.1e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.3}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::sim::CollapseGuard;

    fn form() -> Form {
        Form::from_config(
            &SimConfig::new(
                Model::Ggm,
                2,
                0.3,
                crate::sim::SystemSize::Particles(1000),
                0.8,
                CollapseGuard::default(),
                1,
                VelocityDistribution::Gaussian,
            )
            .unwrap(),
            false,
        )
    }

    #[test]
    fn a_valid_form_gives_its_config() {
        let c = form().validate(0.0).unwrap();
        assert_eq!((c.n, c.dim, c.e), (1000, 2, 0.8));
    }

    #[test]
    fn invalid_values_are_refused_with_the_engines_reason_and_their_field() {
        let mut f = form();
        f.phi = "1.5".into();
        let (message, field) = f.validate(0.0).unwrap_err();
        assert!(message.contains("--phi 1.5"), "{message}");
        assert_eq!(field, Some(Field::Phi));
        let mut f = form();
        f.e = "abc".into();
        assert_eq!(f.validate(0.0).unwrap_err().1, Some(Field::E));
        let mut f = form();
        f.size = "1".into();
        assert_eq!(f.validate(0.0).unwrap_err().1, Some(Field::Size));
        let mut f = form();
        f.e = "1.2".into();
        assert_eq!(f.validate(0.0).unwrap_err().1, Some(Field::E));
    }

    fn panels() -> Panels {
        let preset = Preset::load("haff").unwrap();
        let config = preset.config().unwrap();
        Panels::new(&preset, config, true, Speed::FlatOut)
    }

    /// One egui pass of the panels with these input events, headless.
    fn pass(ctx: &egui::Context, panels: &mut Panels, events: Vec<egui::Event>) -> Vec<Action> {
        let input = egui::RawInput {
            screen_rect: Some(Rect::from_min_size(Pos2::ZERO, Vec2::new(1280.0, 800.0))),
            events,
            ..Default::default()
        };
        let mut actions = Vec::new();
        let mut output = ctx.run_ui(input, |ui| {
            actions = panels.show(
                ui,
                SceneImage {
                    texture: None,
                    scale: None,
                },
            )
        });
        output.textures_delta.clear();
        actions
    }

    fn key(key: Key) -> egui::Event {
        egui::Event::Key {
            key,
            physical_key: None,
            pressed: true,
            repeat: false,
            modifiers: egui::Modifiers::NONE,
        }
    }

    #[test]
    fn the_keys_pause_step_and_reset() {
        let ctx = egui::Context::default();
        let mut p = panels();
        pass(&ctx, &mut p, vec![]);
        assert_eq!(
            pass(&ctx, &mut p, vec![key(Key::Space)]),
            vec![Action::Send(Command::Pause)]
        );
        assert_eq!(
            pass(&ctx, &mut p, vec![key(Key::Space)]),
            vec![Action::Send(Command::Run)]
        );
        assert_eq!(
            pass(&ctx, &mut p, vec![key(Key::S)]),
            vec![Action::Send(Command::Step(1.0))]
        );
        let config = p.config.clone();
        assert_eq!(
            pass(&ctx, &mut p, vec![key(Key::R)]),
            vec![Action::Send(Command::Reset(Box::new(config)))]
        );
        assert!(pass(&ctx, &mut p, vec![]).is_empty());
    }

    /// A frame of run `run` at time `t` in `state`, of no particles.
    fn frame(run: u64, t: f64, state: RunState) -> Frame {
        Frame {
            run,
            snapshot: crate::snapshot::Snapshot::default(),
            measurements: crate::sim::Measurements {
                time: t,
                collisions: 0,
                n_particles: 0,
                kinetic_energy: 0.0,
                temperature: 0.0,
                v_rms: 0.0,
                total_mass: 0.0,
                virial: 0.0,
            },
            counters: Default::default(),
            collision_rate: 0.0,
            state,
        }
    }

    #[test]
    fn frames_of_a_replaced_run_are_dropped() {
        let mut p = panels();
        let config = p.config.clone();
        p.on_report(Report::Started { run: 3, config });
        p.on_frame(frame(2, 0.0, RunState::Running));
        assert!(p.frame().is_none());
        p.on_frame(frame(3, 0.0, RunState::Running));
        assert_eq!(p.frame().map(|f| f.run), Some(3));
    }

    /// Every text one pass of the panels draws.
    fn texts(ctx: &egui::Context, panels: &mut Panels) -> Vec<String> {
        fn collect(shape: &egui::Shape, out: &mut Vec<String>) {
            match shape {
                egui::Shape::Text(text) => out.push(text.galley.text().to_string()),
                egui::Shape::Vec(shapes) => shapes.iter().for_each(|s| collect(s, out)),
                _ => {}
            }
        }
        let input = egui::RawInput {
            screen_rect: Some(Rect::from_min_size(Pos2::ZERO, Vec2::new(1280.0, 800.0))),
            ..Default::default()
        };
        let mut output = ctx.run_ui(input, |ui| {
            panels.show(
                ui,
                SceneImage {
                    texture: None,
                    scale: None,
                },
            );
        });
        output.textures_delta.clear();
        let mut out = Vec::new();
        for clipped in &output.shapes {
            collect(&clipped.shape, &mut out);
        }
        out
    }

    /// Panels for `preset`, its run started.
    fn started(preset: Preset, speed: Speed) -> Panels {
        let config = preset.config().unwrap();
        let mut p = Panels::new(&preset, config.clone(), true, speed);
        p.on_report(Report::Started { run: 0, config });
        p
    }

    /// A preset of a teacher's own: a small 2D BAM with a stop on the way.
    fn own_preset() -> Preset {
        let text = "description = \"mine\"\nmodel = \"bam\"\ndim = 2\nphi = 0.08\nn = 2000\n\
                    t-end = 1000\nstops = [100]\nwatch = \"The big ones grow. Watch them.\"\n";
        Preset::parse(text, "mine.toml").unwrap()
    }

    #[test]
    fn the_what_to_watch_text_of_every_builtin_preset_is_shown() {
        for name in preset::builtin_names() {
            let preset = Preset::load(name).unwrap();
            let watch = preset.watch.clone().unwrap();
            let ctx = egui::Context::default();
            let mut p = started(preset, Speed::Log(DEFAULT_DECADES));
            // Twice: a collapsing header lays itself out on the first pass.
            texts(&ctx, &mut p);
            let shown = texts(&ctx, &mut p);
            assert!(shown.contains(&watch), "{name}: {watch}");
        }
    }

    #[test]
    fn a_presets_watch_text_is_shown_and_another_system_gets_its_models() {
        let ctx = egui::Context::default();
        let mut p = started(own_preset(), Speed::FlatOut);
        texts(&ctx, &mut p);
        let shown = texts(&ctx, &mut p);
        assert!(
            shown.iter().any(|t| t == "The big ones grow. Watch them."),
            "{shown:?}"
        );
        let mut config = p.config.clone();
        config.dim = 3;
        p.on_report(Report::Started { run: 1, config });
        let shown = texts(&ctx, &mut p);
        assert!(
            shown
                .iter()
                .any(|t| t.starts_with("Ballistic aggregation in 3D")),
            "{shown:?}"
        );
    }

    #[test]
    fn a_preset_pauses_at_its_stops_then_at_its_end() {
        let ctx = egui::Context::default();
        let mut p = started(own_preset(), Speed::Log(DEFAULT_DECADES));
        assert_eq!(p.initial_commands(), vec![Command::PauseAt(Some(100.0))]);
        p.on_frame(frame(0, 100.0, RunState::Paused(Pause::At(100.0))));
        assert_eq!(p.take_commands(), vec![Command::PauseAt(Some(1000.0))]);
        assert!(p.take_commands().is_empty(), "once");
        let shown = texts(&ctx, &mut p);
        assert!(
            shown
                .iter()
                .any(|t| t == "See What to watch. Run goes on to t = 1000."),
            "{shown:?}"
        );
        assert_eq!(
            p.state_text().unwrap(),
            "paused at t = 1.000000e2, a stop of this preset"
        );
        p.on_frame(frame(0, 1000.0, RunState::Paused(Pause::At(1000.0))));
        assert_eq!(
            p.state_text().unwrap(),
            "paused at the end time t = 1.000000e3"
        );
        // A reset starts from the first stop again.
        let config = p.config.clone();
        assert_eq!(
            pass(&ctx, &mut p, vec![key(Key::R)]),
            vec![
                Action::Send(Command::PauseAt(Some(100.0))),
                Action::Send(Command::Reset(Box::new(config)))
            ]
        );
    }

    #[test]
    fn finite_size_is_said_in_the_status_line_and_a_banner() {
        let ctx = egui::Context::default();
        let mut p = started(own_preset(), Speed::Log(DEFAULT_DECADES));
        let reached = FiniteSize {
            time: 1467.8,
            why: "fewer than 100 spheres are left (99)".into(),
        };
        p.on_report(Report::FiniteSize {
            run: 0,
            reached: reached.clone(),
        });
        p.on_frame(frame(
            0,
            reached.time,
            RunState::Paused(Pause::FiniteSize(reached)),
        ));
        let shown = texts(&ctx, &mut p);
        let has = |part: &str| shown.iter().any(|t| t.contains(part));
        assert!(has("finite size reached  "), "status line: {shown:?}");
        assert!(has("Finite size reached at t = 1.4678e3"), "{shown:?}");
        assert!(has("bigger box"), "what to change: {shown:?}");
        assert!(has("finite size"), "the plots' band: {shown:?}");
    }

    #[test]
    fn in_log_time_a_step_multiplies_the_time() {
        let ctx = egui::Context::default();
        let mut p = started(Preset::load("haff").unwrap(), Speed::Log(DEFAULT_DECADES));
        pass(&ctx, &mut p, vec![]);
        assert_eq!(
            pass(&ctx, &mut p, vec![key(Key::S)]),
            vec![Action::Send(Command::StepFactor(2.0))]
        );
    }

    /// A 1D system of two rods, at time `t`.
    fn rods(t: f64, box_len: f64) -> crate::snapshot::Snapshot {
        crate::snapshot::Snapshot {
            time: t,
            dim: 1,
            box_len,
            positions: vec![[1.0, 0.0, 0.0], [box_len as f32 / 2.0, 0.0, 0.0]],
            velocities: vec![[1.0, 0.0, 0.0]; 2],
            diameters: vec![1.0; 2],
            masses: vec![1.0, 2.0],
        }
    }

    /// The worker's report of `snapshot` as the row `index · dt` after the diagram's first,
    /// drawn with view `view`.
    fn row_report(
        p: &Panels,
        view: u64,
        index: u64,
        dt: f64,
        snapshot: &crate::snapshot::Snapshot,
    ) -> Report {
        let camera = Camera2d::whole_box(snapshot.box_len);
        let row = RodRow::new(snapshot, &p.coloring, camera, SPACETIME_WIDTH).unwrap();
        Report::SpacetimeRow {
            run: 0,
            view,
            index,
            dt,
            time: snapshot.time,
            row,
        }
    }

    /// Panels for the 1D granular-gas preset past their first frame, its run started.
    fn started_1d() -> (Panels, SimConfig) {
        let preset = Preset::load("ggm-1d").unwrap();
        let config = preset.config().unwrap();
        let mut p = Panels::new(&preset, config.clone(), true, Speed::FlatOut);
        pass(&egui::Context::default(), &mut p, vec![]);
        p.on_report(Report::Started {
            run: 0,
            config: config.clone(),
        });
        (p, config)
    }

    fn spacetime_times(p: &Panels) -> Vec<f64> {
        p.spacetime.rows.iter().map(|row| row.t).collect()
    }

    #[test]
    fn the_space_time_diagram_keeps_its_rows_evenly_spaced() {
        let (mut p, config) = started_1d();
        let l = config.box_len;
        let dt0 = super::super::worker::SPACETIME_DT0;
        let row = |p: &mut Panels, index: u64, dt: f64| {
            let report = row_report(p, 0, index, dt, &rods(index as f64 * dt, l));
            p.on_report(report)
        };
        for k in 0..10 {
            row(&mut p, k, dt0);
        }
        let even = |n: u64, step: f64| (0..n).map(|k| k as f64 * step).collect::<Vec<_>>();
        assert_eq!(spacetime_times(&p), even(10, dt0));
        // The worker doubled its spacing after the row at 9 dt0: the next is at 10 dt0, and
        // the rows at odd multiples of dt0 go.
        row(&mut p, 5, 2.0 * dt0);
        row(&mut p, 6, 2.0 * dt0);
        assert_eq!(spacetime_times(&p), even(7, 2.0 * dt0));
        assert_eq!(p.spacetime.dt, 2.0 * dt0);
        // A row that does not follow the last by dt starts the diagram afresh.
        row(&mut p, 8, 2.0 * dt0);
        assert_eq!(spacetime_times(&p), vec![16.0 * dt0]);
        // Rows of a replaced run, or drawn with a replaced view, are not shown.
        let Report::SpacetimeRow { row: rods_row, .. } =
            row_report(&p, 0, 9, 2.0 * dt0, &rods(0.0, l))
        else {
            unreachable!()
        };
        for (run, view) in [(7, 0), (0, 1)] {
            p.on_report(Report::SpacetimeRow {
                run,
                view,
                index: 9,
                dt: 2.0 * dt0,
                time: 18.0 * dt0,
                row: rods_row.clone(),
            });
        }
        assert_eq!(spacetime_times(&p).len(), 1);
        // A long run keeps the newest rows, still evenly spaced.
        for k in 9..9 + 2 * SPACETIME_ROWS as u64 {
            row(&mut p, k, 2.0 * dt0);
        }
        let times = spacetime_times(&p);
        assert_eq!(times.len(), SPACETIME_ROWS);
        assert!(times.windows(2).all(|w| w[1] - w[0] == 2.0 * dt0));
        assert_eq!(
            times.last(),
            Some(&((8 + 2 * SPACETIME_ROWS) as f64 * 2.0 * dt0))
        );
    }

    /// A new view started the diagram at the present time, off the spacing's multiples: the
    /// rows are spaced from there.
    #[test]
    fn a_space_time_diagram_started_at_any_time_keeps_its_rows_evenly_spaced() {
        let (mut p, config) = started_1d();
        let (l, origin) = (config.box_len, 1.3);
        let dt0 = super::super::worker::SPACETIME_DT0;
        let at = |index: u64, dt: f64| origin + index as f64 * dt;
        for k in 0..10 {
            let report = row_report(&p, 0, k, dt0, &rods(at(k, dt0), l));
            p.on_report(report);
        }
        for k in [5, 6] {
            let report = row_report(&p, 0, k, 2.0 * dt0, &rods(at(k, 2.0 * dt0), l));
            p.on_report(report);
        }
        let expected: Vec<f64> = (0..7).map(|k| at(k, 2.0 * dt0)).collect();
        assert_eq!(spacetime_times(&p), expected);
    }

    #[test]
    fn a_value_keeps_its_colour_down_the_space_time_diagram() {
        let (mut p, config) = started_1d();
        p.coloring = Coloring {
            by: ColorBy::Mass,
            range: ColorRange::Auto,
            log_scale: false,
            ..p.coloring
        };
        let l = config.box_len;
        let dt = super::super::worker::SPACETIME_DT0;
        // The first row holds masses 1 and 2; the second also a mass of 5, which widens the
        // range: the first row's rods must then be coloured as the second's.
        let mut wider = rods(dt, l);
        wider.positions.push([l as f32 * 0.75, 0.0, 0.0]);
        wider.velocities.push([0.0; 3]);
        wider.diameters.push(1.0);
        wider.masses.push(5.0);
        let background = p.view().background;
        for (index, snapshot) in [rods(0.0, l), wider].into_iter().enumerate() {
            let report = row_report(&p, 0, index as u64, dt, &snapshot);
            p.on_report(report);
            p.spacetime.pixels(&p.coloring, background);
        }
        let pixels = p.spacetime.pixels(&p.coloring, background);
        let width = SPACETIME_WIDTH as usize;
        let pixel = |row: usize, x: f64| {
            let column = (x / l * width as f64) as usize;
            &pixels[4 * (row * width + column)..][..4]
        };
        for x in [1.0, l / 2.0] {
            assert_eq!(pixel(0, x), pixel(1, x), "the rod at {x}");
        }
        assert_ne!(
            pixel(0, 1.0),
            pixel(0, l / 2.0),
            "masses 1 and 2 told apart"
        );
    }

    #[test]
    fn the_exports_go_to_the_export_folder_and_report_back() {
        let mut p = panels();
        let dir = std::env::temp_dir().join(format!("clump-ui-export-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        p.export_dir = dir.to_string_lossy().into_owned();
        let config = p.config.clone();
        p.on_report(Report::Started { run: 0, config });
        let row = |t: f64| crate::observe::Row {
            t,
            collisions: 0,
            n_particles: 10,
            kinetic_energy: 1.0,
            energy_ratio: 1.0,
            temperature: 1.0,
            v_rms: 1.0,
            mean_mass: 1.0,
            virial: 0.0,
        };
        for (t, scheduled) in [(0.0, true), (0.01, true), (0.015, false)] {
            p.on_report(Report::Sample {
                run: 0,
                row: row(t),
                scheduled,
            });
        }
        let path = p.export_csv().unwrap();
        assert_eq!(path, dir.join("clump-haff-timeseries.csv"));
        let rows = crate::io::read_timeseries(&path).unwrap();
        assert_eq!(rows, vec![row(0.0), row(0.01)], "the scheduled rows only");
        assert_eq!(
            p.export_checkpoint(),
            Action::Send(Command::ExportCheckpoint {
                folder: dir.clone(),
                prefix: "clump-haff".into(),
            })
        );
        p.on_report(Report::Exported {
            run: 0,
            result: Err("x already holds files".into()),
        });
        assert_eq!(
            p.message,
            Some(("checkpoint not written: x already holds files".into(), true))
        );
        p.on_report(Report::Exported {
            run: 0,
            result: Ok(dir.join("c")),
        });
        assert_eq!(
            p.message,
            Some((format!("saved {}", dir.join("c").display()), false))
        );
    }

    #[test]
    fn log_grid_marks_decades_and_minor_ticks_inside_the_range() {
        let marks = log_grid(GridInput {
            bounds: (-0.5, 1.2),
            base_step_size: 0.01,
        });
        assert!(marks.iter().all(|m| (-0.5..=1.2).contains(&m.value)));
        let decades: Vec<f64> = marks
            .iter()
            .filter(|m| m.step_size == 1.0)
            .map(|m| m.value)
            .collect();
        assert_eq!(decades, vec![0.0, 1.0]);
        assert_eq!(decade_label(1.0), "1e1");
        assert_eq!(decade_label(2f64.log10()), "");
    }
}
