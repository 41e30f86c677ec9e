//! The 1D space-time diagram: its rows as the worker draws them, and its panel.

use crate::explorer::worker::{Command, SPACETIME_ROWS, SPACETIME_WIDTH, SpacetimeView};
use crate::render::spacetime::RodRow;
use crate::render::{Camera2d, ColorRange, ColorScale, Coloring, Palette};
use egui::{Color32, Pos2, Rect, Vec2};

use super::{Action, Panels};

/// A row of a 1D space-time diagram, as drawn by the worker.
pub(super) struct SpacetimeRow {
    pub(super) t: f64,
    /// Time since the diagram's first row: a dyadic multiple of `dt`, exact.
    pub(super) since: f64,
    pub(super) rods: RodRow,
    /// The row's pixels as last coloured, with the scale and palette used.
    pub(super) coloured: Option<((ColorScale, Palette), Vec<u8>)>,
}

/// A 1D space-time diagram: one row of pixels per [`Report::SpacetimeRow`], newest at the
/// bottom. The rows are evenly spaced in simulated time, `dt` apart, so that the time axis is
/// linear: when the worker doubles its spacing the rows off the new spacing are dropped, and a
/// row that does not follow the last by `dt` (a gap) starts the diagram afresh.
pub(super) struct Spacetime {
    pub(super) rows: std::collections::VecDeque<SpacetimeRow>,
    /// Simulated time between consecutive rows.
    pub(super) dt: f64,
    /// The view the worker was last told to draw rows with, and its number: rows drawn with an
    /// earlier one are not shown.
    pub(super) view: SpacetimeView,
    pub(super) view_number: u64,
    pub(super) texture: Option<egui::TextureHandle>,
    /// Rows came since the texture was made.
    pub(super) dirty: bool,
    /// The colouring the texture was made with.
    pub(super) drawn_with: Option<Coloring>,
}

impl Spacetime {
    /// The diagram's pixels, four bytes each, row after row, in `coloring`'s palette and
    /// range. One automatic range spans all the rows shown, so that a colour means one value
    /// throughout; rows coloured on another range or palette are coloured again.
    pub(super) fn pixels(&mut self, coloring: &Coloring, background: [u8; 3]) -> Vec<u8> {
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

impl Panels {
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
    pub(super) fn follow_spacetime_view(&mut self, actions: &mut Vec<Action>) {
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
    pub(super) fn add_spacetime_row(&mut self, t: f64, since: f64, dt: f64, rods: RodRow) {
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

    pub(super) fn draw_spacetime(&mut self, ui: &egui::Ui, painter: &egui::Painter, area: Rect) {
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

/// Text on a dark backing, legible over the space-time diagram.
pub(super) fn axis_label(painter: &egui::Painter, at: Pos2, align: egui::Align2, text: String) {
    let galley =
        painter.layout_no_wrap(text, egui::FontId::monospace(11.0), Color32::from_gray(230));
    let rect = align.anchor_size(at, galley.size());
    painter.rect_filled(rect.expand(2.0), 2.0, Color32::from_black_alpha(190));
    painter.galley(rect.min, galley, Color32::from_gray(230));
}

/// A time for the space-time diagram's axis: enough digits for rows 2^-10 apart.
pub(super) fn format_time(t: f64) -> String {
    if t != 0.0 && !(1e-2..1e5).contains(&t.abs()) {
        format!("{t:.4e}")
    } else {
        format!("{t:.4}")
    }
}
