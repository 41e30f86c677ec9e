//! The pictures that `clump run --snapshots` writes beside its XYZ files.

use super::{default_supersample, default_view};
use crate::render::View;
use crate::render::headless::Headless;
use crate::run::snapshots::Painter;
use crate::sim::SimConfig;
use crate::snapshot::Snapshot;
use std::path::Path;

/// Draws `clump run --snapshots` pictures in the default view: `t….png` beside each XYZ file,
/// in 2D and 3D.
pub(super) struct SnapshotPainter {
    /// `None` after a warning that the pictures are skipped.
    headless: Option<Headless>,
    view: View,
    supersample: u32,
}

/// Pictures along a run are a by-product: the run is never lost over one.
pub(super) const SNAPSHOT_SIDE: u32 = 1024;

/// The painter of a run's snapshots: none in 1D, nor where no GPU adapter opens (with a
/// warning: only the XYZ files are written).
pub fn snapshot_painter(config: &SimConfig) -> Option<Box<dyn Painter>> {
    if config.dim == 1 {
        return None;
    }
    match Headless::new() {
        Ok(headless) => Some(Box::new(SnapshotPainter {
            headless: Some(headless),
            view: default_view(config.model),
            supersample: default_supersample(config.dim),
        })),
        Err(e) => {
            eprintln!("warning: snapshot PNGs skipped, only XYZ files written: {e}");
            None
        }
    }
}

impl Painter for SnapshotPainter {
    fn extension(&self) -> &'static str {
        "png"
    }

    fn paint(&mut self, snapshot: &Snapshot, path: &Path) {
        let Some(headless) = &mut self.headless else {
            return;
        };
        if let Err(e) = headless.render_png(
            snapshot,
            &self.view,
            SNAPSHOT_SIDE,
            SNAPSHOT_SIDE,
            self.supersample,
            path,
        ) {
            eprintln!(
                "warning: snapshot PNGs skipped from t = {} on, XYZ files still written: {e}",
                snapshot.time
            );
            self.headless = None;
        }
    }
}
