//! The snapshots of a run: an extended XYZ file at each snapshot time, and a picture of it
//! beside it where the caller gives a painter (the command line's renderer, in 2D and 3D).

use std::path::{Path, PathBuf};

use crate::error::usage;
use crate::io::xyz;
use crate::sim::{Model, SimConfig};
use crate::snapshot::Snapshot;

/// Draws a snapshot into a picture file. Pictures along a run are a by-product: a painter that
/// fails says so and gives up, and the run goes on.
pub trait Painter {
    /// The extension of the picture's file, named as the XYZ file beside it.
    fn extension(&self) -> &'static str;
    fn paint(&mut self, snapshot: &Snapshot, path: &Path);
}

/// Makes the painter of a run's snapshots, if its system is drawn at all.
pub type PainterMaker = fn(&SimConfig) -> Option<Box<dyn Painter>>;

/// Writes `DIR/snapshots/t….xyz`, and a picture of each where there is a painter.
pub struct SnapshotWriter {
    dir: PathBuf,
    painter: Option<Box<dyn Painter>>,
    /// The configuration, for every XYZ header.
    header: Vec<(&'static str, String)>,
}

impl SnapshotWriter {
    pub fn new(
        dir: &Path,
        config: &SimConfig,
        painter: Option<PainterMaker>,
    ) -> anyhow::Result<Self> {
        std::fs::create_dir_all(dir)
            .map_err(|e| usage(format!("--snapshots: cannot create {}: {e}", dir.display())))?;
        let model = match config.model {
            Model::Bam => "bam",
            Model::Ggm => "ggm",
        };
        let header = vec![
            ("program", "clump".to_string()),
            ("version", env!("CARGO_PKG_VERSION").to_string()),
            ("model", model.to_string()),
            ("dim", config.dim.to_string()),
            ("phi", config.phi.to_string()),
            ("n0", config.n.to_string()),
            ("e", config.e.to_string()),
            ("seed", config.seed.to_string()),
        ];
        Ok(Self {
            dir: dir.to_path_buf(),
            painter: painter.and_then(|make| make(config)),
            header,
        })
    }

    pub fn write(&mut self, snapshot: &Snapshot) -> anyhow::Result<()> {
        let stem = file_stem(snapshot.time);
        let xyz_path = self.dir.join(format!("{stem}.xyz"));
        xyz::write_file(&xyz_path, snapshot, &self.header)
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", xyz_path.display()))?;
        if let Some(painter) = &mut self.painter {
            let path = self.dir.join(format!("{stem}.{}", painter.extension()));
            painter.paint(snapshot, &path);
        }
        Ok(())
    }
}

/// `t0001000` for t = 1000, `t0000012.5` for t = 12.5: zero-padded so that names sort by time
/// up to t = 10⁷, and the fraction written exactly (shortest round-trip digits), so that
/// distinct times give distinct names (times are ≥ 0 and never -0: the time flags refuse others).
pub fn file_stem(t: f64) -> String {
    let digits = format!("{t}");
    let (whole, fraction) = digits.split_once('.').unwrap_or((&digits, ""));
    if fraction.is_empty() {
        format!("t{whole:0>7}")
    } else {
        format!("t{whole:0>7}.{fraction}")
    }
}

#[cfg(test)]
mod tests {
    use super::file_stem;

    #[test]
    fn file_names_sort_by_time_and_keep_fractions() {
        assert_eq!(file_stem(0.0), "t0000000");
        assert_eq!(file_stem(1000.0), "t0001000");
        assert_eq!(file_stem(12.5), "t0000012.5");
        assert_eq!(file_stem(0.001), "t0000000.001");
        let mut names: Vec<String> = [0.5, 3.0, 12.5, 100.0, 1e4].map(file_stem).to_vec();
        let sorted = names.clone();
        names.sort();
        assert_eq!(names, sorted);
    }
}
