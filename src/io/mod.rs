//! Input and output files: the time series as CSV, the run's record as JSON, checkpoints,
//! presets, and snapshots as extended XYZ.

pub mod checkpoint;
pub mod xyz;

use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

use crate::observe::Row;
use crate::observe::sensitivity::ClusterRow;

/// Writes a CSV file row by row, flushing each so that a crash loses nothing written, and a
/// checkpoint can record its length for a resumed run to continue it exactly.
pub struct CsvLog<R> {
    writer: csv::Writer<BufWriter<File>>,
    rows: PhantomData<R>,
}

/// `timeseries.csv`.
pub type TimeseriesWriter = CsvLog<Row>;

/// `clusters.csv`, written and resumed like `timeseries.csv`.
pub type ClustersWriter = CsvLog<ClusterRow>;

impl<R: serde::Serialize> CsvLog<R> {
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let file = File::create(path)?;
        Ok(Self {
            writer: csv::Writer::from_writer(BufWriter::new(file)),
            rows: PhantomData,
        })
    }

    /// Continues a file after its first `keep` bytes, dropping whatever follows them (rows
    /// written after the checkpoint that is being resumed).
    pub fn resume(path: &Path, keep: u64) -> std::io::Result<Self> {
        let mut file = std::fs::OpenOptions::new().write(true).open(path)?;
        if file.metadata()?.len() < keep {
            return Err(std::io::Error::other(format!(
                "it is shorter than the {keep} bytes checkpointed"
            )));
        }
        file.set_len(keep)?;
        file.seek(std::io::SeekFrom::End(0))?;
        let writer = csv::WriterBuilder::new()
            .has_headers(keep == 0)
            .from_writer(BufWriter::new(file));
        Ok(Self {
            writer,
            rows: PhantomData,
        })
    }

    /// Bytes in the file so far (everything written is flushed).
    pub fn bytes(&self) -> std::io::Result<u64> {
        self.writer.get_ref().get_ref().metadata().map(|m| m.len())
    }

    pub fn write(&mut self, row: &R) -> std::io::Result<()> {
        self.writer.serialize(row).map_err(std::io::Error::other)?;
        self.writer.flush()
    }
}

pub fn read_timeseries(path: &Path) -> Result<Vec<Row>, csv::Error> {
    csv::Reader::from_path(path)?.deserialize().collect()
}

/// Writes `value` as pretty JSON through a temporary file and a rename, so that a reader never
/// sees half a file.
pub fn write_json_atomically(path: &Path, value: &impl serde::Serialize) -> std::io::Result<()> {
    let tmp: PathBuf = path.with_extension("json.tmp");
    {
        let mut f = BufWriter::new(File::create(&tmp)?);
        serde_json::to_writer_pretty(&mut f, value).map_err(std::io::Error::other)?;
        f.write_all(b"\n")?;
        f.into_inner().map_err(|e| e.into_error())?.sync_all()?;
    }
    std::fs::rename(tmp, path)
}
