//! The live plots: E(t) and m(t) on log-log axes with their guides, the local exponents, the
//! velocity histogram.

use crate::explorer::series;
use crate::explorer::series::{cpy_exponent, guide_line, local_slopes, log_log, maxwell_boltzmann};
use crate::sim::Model;
use egui::{Color32, RichText};
use egui_plot::{
    AxisHints, Bar, BarChart, Corner, GridInput, GridMark, HLine, Legend, Line, LineStyle, Plot,
    PlotPoints, PlotUi, Span, VLine,
};

use super::{ENERGY_COLOR, GUIDE_COLOR, GUIDE_DECADES, LIMIT_COLOR, MASS_COLOR, Panels};

impl Panels {
    pub(super) fn plots(&mut self, ui: &mut egui::Ui) {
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
}

/// The present time as a vertical line, and the times past the finite-size limit as a band
/// (both in log10 t).
pub(super) fn time_marks(plot: &mut PlotUi, now: Option<f64>, limit: Option<f64>) {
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

/// Decade marks and the minor marks at log10(2..9) inside the visible range: log axes for data
/// plotted as log10 (egui_plot has no logarithmic axes).
pub(super) fn log_grid(input: GridInput) -> Vec<GridMark> {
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
pub(super) fn log_axis<'a>(label: &str) -> AxisHints<'a> {
    AxisHints::new_x()
        .label(label.to_string())
        .formatter(|mark, _| decade_label(mark.value))
        .label_spacing(28.0..=40.0)
}

pub(super) fn decade_label(value: f64) -> String {
    let k = value.round();
    if (value - k).abs() < 1e-9 {
        format!("1e{}", k as i64)
    } else {
        String::new()
    }
}

pub(super) fn legend(corner: Corner) -> Legend {
    Legend::default()
        .position(corner)
        .text_style(egui::TextStyle::Small)
        .background_alpha(0.6)
}

pub(super) fn log_plot<'a>(id: &str, y_label: &str, height: f32, corner: Corner) -> Plot<'a> {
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

pub(super) fn dashed_guide(points: Vec<[f64; 2]>, name: String) -> Line<'static> {
    Line::new(name, PlotPoints::new(points))
        .color(GUIDE_COLOR)
        .style(LineStyle::dashed_dense())
}
