//! clump: event-driven molecular dynamics of ballistic aggregation (BAM) and freely cooling
//! granular gases (GGM) in one, two and three dimensions, with measurement, analysis and
//! rendering on top. The `clump` binary is a thin command line over this library; the README
//! and `docs/` describe the program, this documentation its parts.
//!
//! # Layers
//!
//! The layers, from the bottom up: a module uses only those above it in this list (see
//! `docs/architecture.md`). The engine has no GPU, window or file dependency; only [`render`]
//! and [`explorer`] use the GPU.
//!
//! | module | what it holds |
//! |---|---|
//! | [`snapshot`], [`error`] | a dimension-free picture of the state at one instant; the error of bad input |
//! | [`sim`] | the engine: one generic `Simulation<D>` for d = 1, 2, 3, chosen at run time through [`sim::AnySimulation`]; particles, calendar event queue, cell lists, collision rules (restitution with a collapse guard, or merging), initial states; f64 throughout, no GPU or UI |
//! | [`observe`] | what is measured along a run: energy, v_rms, mean mass, the granular gas's clusters, on a thread of their own |
//! | [`io`] | CSV and JSON outputs, checkpoint files, extended XYZ |
//! | [`analysis`] | ensemble averages, instantaneous exponents, extrapolations, plateaus, fits, plots (`clump analyze`) |
//! | [`run`] | systems as users give them, presets, run plans, the run loop with checkpoints, resume and stop requests, ensembles |
//! | [`render`] | wgpu renderer for discs, spheres and rods into any texture; headless PNG; movies; space-time diagrams |
//! | [`explorer`] | the interactive window (winit + egui): a simulation thread, a triple buffer, live plots |
//! | [`cli`] | argument parsing and printing of the `clump` subcommands |
//!
//! # Driving a simulation from Rust
//!
//! ```
//! use clump::sim::{AnySimulation, CollapseGuard, Model, SimConfig, SystemSize, VelocityDistribution};
//!
//! // A 2D granular gas, e = 0.8, at φ = 0.3 with 2000 discs (σ = 1, kT = 1 at t = 0).
//! let config = SimConfig::new(Model::Ggm, 2, 0.3, SystemSize::Particles(2000), 0.8,
//!     CollapseGuard::default(), 1, VelocityDistribution::Gaussian).unwrap();
//! let mut sim = AnySimulation::new(&config).unwrap();
//! let e0 = sim.measure().kinetic_energy;
//! sim.advance_to(10.0).unwrap();
//! let m = sim.measure();
//! assert!(m.kinetic_energy < e0); // inelastic collisions cool the gas
//! println!("t = {}: {} collisions, E/E0 = {:.3}", m.time, m.collisions, m.kinetic_energy / e0);
//! ```
// The command line's doc comments are also its `--help` text (clap), where a placeholder such
// as `t<time>.png` is written as the user types it, not as HTML.
#![allow(rustdoc::invalid_html_tags)]

pub mod allocator;
pub mod analysis;
#[cfg(feature = "gui")]
pub mod cli;
pub mod error;
#[cfg(feature = "gui")]
pub mod explorer;
pub mod io;
pub mod observe;
#[cfg(feature = "gui")]
pub mod render;
pub mod run;
pub mod sim;
pub mod snapshot;
