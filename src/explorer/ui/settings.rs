//! The view settings: colouring, camera, space-time view, presets and export.

use crate::explorer::scene::SceneCamera;
use crate::explorer::worker::Command;
use crate::render::{ColorBy, ColorRange, Palette};
use crate::sim::{Model, VelocityDistribution};
use egui::{RichText, Stroke};
use std::path::PathBuf;

use super::form::Field;
use super::{Action, ERROR_COLOR, Panels};

impl Panels {
    pub(super) fn settings(&mut self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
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
            ui.add_enabled_ui(!self.recording, |ui| {
                ui.add(egui::DragValue::new(&mut self.movie_width).range(16..=4096));
                ui.label("×");
                ui.add(egui::DragValue::new(&mut self.movie_height).range(16..=4096));
                ui.selectable_value(&mut self.movie_mp4, false, "GIF");
                ui.selectable_value(&mut self.movie_mp4, true, "MP4")
                    .on_hover_text("H.264, written by ffmpeg");
            });
            let label = if self.recording { "Stop" } else { "Record" };
            if ui
                .add_enabled(self.frame.is_some(), egui::Button::new(label))
                .on_hover_text(
                    "a movie of the scene at this size, a frame for each new picture (at most \
                     20 a second, played at 20), each stamped with its time",
                )
                .clicked()
            {
                actions.push(if self.recording {
                    Action::StopRecording
                } else {
                    Action::StartRecording {
                        path: self.movie_path(),
                        size: self.movie_size(),
                    }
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
                ui.monospace(
                    "space  run / pause\ns      step by Δt\nr      reset to t = 0\np      hide or show the panels",
                );
                ui.label(
                    "Plots: E(t)/E0 and the mean mass m(t) (cluster mass for GGM) on log-log axes \
                 with the CPY power laws t^(−2d/(d+2)) and t^(2d/(d+2)) as dashed guides; \
                 the instantaneous \
                 exponents θ_i = −d ln E/d ln t and ζ_i = d ln m/d ln t; and the velocity \
                 components c = v √(m/kT) against the Maxwell–Boltzmann density.",
                );
            });
    }

    pub(super) fn preset_picker(&mut self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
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
}

pub(super) fn text_field(ui: &mut egui::Ui, text: &mut String, bad: bool) {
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
