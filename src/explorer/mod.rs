//! The interactive explorer: winit window, egui panels, live plots, simulation thread.
