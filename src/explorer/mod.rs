//! The interactive explorer: winit window, egui panels, live plots, simulation thread.
//!
//! ```text
//!  worker thread: AnySimulation ──Frame (triple buffer, newest wins)──> window
//!                               ──Report (channel: samples, start, stop)──> window
//!                               <──Command (channel, in order)── window
//! ```
//! The simulation runs on its own thread ([`worker`]) and never waits for the window; the window
//! (`app`) draws the newest frame with the same renderer as headless images and lays the egui
//! panels (`ui`) around it.

mod app;
mod capture;
pub mod channel;
pub mod limits;
pub mod scene;
pub mod series;
mod ui;
pub mod worker;

use crate::error::usage;
use crate::run::preset::Preset;
pub use app::{Outcome, WindowOptions};
use worker::{Speed, Worker};

/// The preset shown when no system is given (also `clump` with no subcommand).
pub const DEFAULT_PRESET: &str = "clustering";

/// The default pace: half a decade of simulated time per wall second, so that the ten decades
/// from t = 0.01 to 10⁸ take 20 s and a preset's few decades a few seconds each.
pub const DEFAULT_DECADES: f64 = 0.5;

/// The sentence for a machine without a display.
pub const NO_DISPLAY: &str = "cannot open the explorer window: neither WAYLAND_DISPLAY nor DISPLAY \
                              is set; use `clump render` for headless images";

/// Whether a window system is reachable, as winit decides it.
fn display_available() -> bool {
    ["WAYLAND_DISPLAY", "WAYLAND_SOCKET", "DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

/// Opens the window on `preset`'s system, paced by `speed`, and runs it until it is closed
/// (or the frames asked for are drawn).
pub fn open(preset: &Preset, speed: Speed, window: WindowOptions) -> anyhow::Result<Outcome> {
    let config = preset.config().map_err(|e| usage(e.to_string()))?;
    if !display_available() {
        anyhow::bail!(NO_DISPLAY);
    }
    let event_loop = winit::event_loop::EventLoop::new()
        .map_err(|e| anyhow::anyhow!("cannot open the explorer window: {e}"))?;
    let panels = ui::Panels::new(preset, config.clone(), true, speed);
    let worker = Worker::spawn(config, panels.worker_options(speed))?;
    for command in panels.initial_commands() {
        worker.send(command);
    }
    app::run(window, panels, worker, event_loop)
}
