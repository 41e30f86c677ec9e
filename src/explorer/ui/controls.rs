//! The run controls: start, pause, step and reset, the pacing of time, the status line, the
//! banners and what to watch.

use crate::explorer::limits;
use crate::explorer::series::cpy_exponent;
use crate::explorer::worker::{Command, Pause, RunState};
use crate::sim::Model;
use egui::{Color32, Pos2, Rect, RichText, Stroke, Vec2};

use super::{Action, ERROR_COLOR, LIMIT_COLOR, NOTE_COLOR, Pacing, Panels};

impl Panels {
    pub(super) fn controls(&mut self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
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
            ui.toggle_value(&mut self.show_settings, "Settings")
                .on_hover_text("the system, view and export panel (p: both panels)");
            ui.toggle_value(&mut self.show_plots, "Plots")
                .on_hover_text("the live plots (p: both panels)");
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
    pub(super) fn watch_text(&self) -> String {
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

    /// The camera and the picked particle, as `--frames` prints them at the end: what a
    /// script driving the window checks.
    pub fn view_text(&self) -> String {
        let camera = if self.camera.dim == 3 {
            let c = &self.camera.camera3d;
            format!(
                "yaw {:.1} pitch {:.1} distance {:.1}",
                c.yaw.to_degrees(),
                c.pitch.to_degrees(),
                c.distance
            )
        } else {
            let c = &self.camera.camera2d;
            format!(
                "centre {:.1},{:.1} half size {:.1},{:.1}",
                c.center[0], c.center[1], c.half_size[0], c.half_size[1]
            )
        };
        let picked = self
            .picked
            .as_ref()
            .map_or("none".to_string(), |p| format!("particle {}", p.index));
        format!("{camera}; picked {picked}")
    }

    /// The note over the scene: why the run waits, and what to do.
    pub(super) fn banner(&self) -> Option<(String, String, Color32)> {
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
}

/// A note over the top or the bottom of the scene: a title, then wrapped text.
pub(super) fn banner(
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
pub(super) fn generic_watch(model: Model, dim: usize) -> String {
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

/// `text` with its first letter in upper case, to begin a sentence.
pub(super) fn capitalised(text: &str) -> String {
    let mut chars = text.chars();
    chars
        .next()
        .map_or_else(String::new, |c| c.to_uppercase().chain(chars).collect())
}
