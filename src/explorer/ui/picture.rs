//! The scene in the central panel: the rendered image, picking, and its colour bar.

use crate::render::{ColorScale, Palette};
use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};

use super::controls::banner;
use super::{Panels, STRIP_HEIGHT, SceneImage};

impl Panels {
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

    pub(super) fn scene(&mut self, ui: &mut egui::Ui, scene: SceneImage) {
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
    pub(super) fn world_to_point(&self, p: [f32; 3], strip: Rect) -> Option<Pos2> {
        let c = &self.camera.camera2d;
        let px = (2.0 * c.half_size[0] / strip.width()).max(2.0 * c.half_size[1] / strip.height());
        let at = Pos2::new(
            strip.center().x + (p[0] - c.center[0]) / px,
            strip.center().y - (p[1] - c.center[1]) / px,
        );
        strip.contains(at).then_some(at)
    }
}

/// A vertical colour bar with five labelled ticks, minimum at the bottom.
pub(super) fn colorbar(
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

pub(super) fn format_tick(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(0.01..10_000.0).contains(&a) {
        format!("{v:.1e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.3}")
    }
}
