//! Extended XYZ snapshots, the format OVITO, ASE and VMD read.
//!
//! One frame per file: the particle count, a comment line of `key=value` pairs, then one line per
//! particle:
//!
//! ```text
//! 3
//! Lattice="64 0 0 0 64 0 0 0 64" Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1:mass:R:1 Time=100 pbc="T T T" program=clump ...
//! A 1.25 30.5 2 0.1 -0.3 0.2 0.5 0.5235988
//! ...
//! ```
//!
//! Positions lie in `[0, L)`. Below three dimensions the unused coordinates are written as 0 and
//! the unused cell vectors have length 1 (one initial diameter) and are not periodic
//! (`pbc="T T F"` in 2D, `"T F F"` in 1D): a reader needs a cell of non-zero volume, and a unit
//! thickness keeps the flat system flat instead of floating in an empty L-sized cube.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use crate::snapshot::Snapshot;

/// The per-particle columns, in the order written.
pub const PROPERTIES: &str = "species:S:1:pos:R:3:velo:R:3:radius:R:1:mass:R:1";

/// Every particle has one species; OVITO needs the column to colour and size particles.
const SPECIES: &str = "A";

/// The comment line: cell, columns, time, periodicity, then `extra` (e.g. the configuration),
/// quoted where a value holds a space.
pub fn header(snapshot: &Snapshot, extra: &[(&str, String)]) -> String {
    let l = snapshot.box_len;
    let side = |axis: usize| if axis < snapshot.dim { l } else { 1.0 };
    let lattice = format!("{} 0 0 0 {} 0 0 0 {}", side(0), side(1), side(2));
    let pbc: Vec<&str> = (0..3)
        .map(|axis| if axis < snapshot.dim { "T" } else { "F" })
        .collect();
    let mut line = format!(
        "Lattice=\"{lattice}\" Properties={PROPERTIES} Time={} pbc=\"{}\"",
        snapshot.time,
        pbc.join(" ")
    );
    for (key, value) in extra {
        if value.contains(char::is_whitespace) || value.is_empty() {
            line.push_str(&format!(" {key}=\"{value}\""));
        } else {
            line.push_str(&format!(" {key}={value}"));
        }
    }
    line
}

/// Writes `snapshot` as one extended XYZ frame.
pub fn write(
    out: &mut impl Write,
    snapshot: &Snapshot,
    extra: &[(&str, String)],
) -> io::Result<()> {
    writeln!(out, "{}", snapshot.len())?;
    writeln!(out, "{}", header(snapshot, extra))?;
    let l = snapshot.box_len as f32;
    for i in 0..snapshot.len() {
        // The f64 position was wrapped before rounding to f32, which can round up to L itself.
        let p = snapshot.positions[i].map(|x| x.rem_euclid(l));
        let v = snapshot.velocities[i];
        writeln!(
            out,
            "{SPECIES} {} {} {} {} {} {} {} {}",
            p[0],
            p[1],
            p[2],
            v[0],
            v[1],
            v[2],
            snapshot.diameters[i] / 2.0,
            snapshot.masses[i]
        )?;
    }
    Ok(())
}

/// [`write()`] into a new file at `path` (replacing one that is there).
pub fn write_file(path: &Path, snapshot: &Snapshot, extra: &[(&str, String)]) -> io::Result<()> {
    let mut out = BufWriter::new(File::create(path)?);
    write(&mut out, snapshot, extra)?;
    out.into_inner().map_err(|e| e.into_error())?.sync_all()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn snapshot(dim: usize) -> Snapshot {
        Snapshot {
            time: 12.5,
            dim,
            box_len: 10.0,
            positions: vec![[1.0, 2.0, 0.0], [10.0, 9.5, 0.0]],
            velocities: vec![[0.5, -0.25, 0.0], [0.0, 1.0, 0.0]],
            diameters: vec![1.0, 2.0],
            masses: vec![std::f32::consts::FRAC_PI_4, std::f32::consts::PI],
        }
    }

    #[test]
    fn a_2d_frame_has_a_flat_cell_and_one_line_per_particle() {
        let mut bytes = Vec::new();
        write(
            &mut bytes,
            &snapshot(2),
            &[("model", "bam".into()), ("note", "a b".into())],
        )
        .unwrap();
        let text = String::from_utf8(bytes).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4);
        assert_eq!(lines[0], "2");
        assert_eq!(
            lines[1],
            format!(
                "Lattice=\"10 0 0 0 10 0 0 0 1\" Properties={PROPERTIES} Time=12.5 \
                 pbc=\"T T F\" model=bam note=\"a b\""
            )
        );
        // 1 + 3 + 3 + 1 + 1 columns, as the Properties string declares.
        let first: Vec<&str> = lines[2].split_whitespace().collect();
        assert_eq!(
            first,
            ["A", "1", "2", "0", "0.5", "-0.25", "0", "0.5", "0.7853982"]
        );
        // A coordinate equal to L (f32 rounding of one just below it) is written wrapped.
        let second: Vec<&str> = lines[3].split_whitespace().collect();
        assert_eq!(&second[1..4], ["0", "9.5", "0"]);
        assert_eq!(second[7], "1");
    }

    #[test]
    fn the_cell_and_periodicity_follow_the_dimension() {
        let h1 = header(&snapshot(1), &[]);
        assert!(h1.starts_with("Lattice=\"10 0 0 0 1 0 0 0 1\""), "{h1}");
        assert!(h1.ends_with("pbc=\"T F F\""), "{h1}");
        let h3 = header(&snapshot(3), &[]);
        assert!(h3.starts_with("Lattice=\"10 0 0 0 10 0 0 0 10\""), "{h3}");
        assert!(h3.ends_with("pbc=\"T T T\""), "{h3}");
    }
}
