//! clump: event-driven molecular dynamics of ballistic aggregation and freely cooling granular
//! gases in one, two and three dimensions, with measurement, analysis and rendering on top.
pub mod allocator;
pub mod analysis;
pub mod cli;
pub mod explorer;
pub mod io;
pub mod observe;
pub mod render;
pub mod sim;
pub mod snapshot;
