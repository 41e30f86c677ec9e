//! Exponent analysis of measured time series: instantaneous exponents, extrapolation, fits.
//!
//! The pipeline follows the paper (Huse's method): average the runs first
//! ([`ensemble`]), then differentiate the ensemble mean on a sliding window in ln t, fit the
//! instantaneous exponents linearly in E and 1/m and extrapolate ([`exponents`]), and finally
//! draw the figures ([`plot`]). `clump analyze` (in the command line) writes them with CSV and
//! JSON files.
pub mod ensemble;
pub mod exponents;
pub mod fit;
pub mod ics;
pub mod local;
pub mod options;
pub mod plot;
pub mod range;
pub mod report;
pub mod sensitivity;

use std::path::PathBuf;

pub use ensemble::{Ensemble, write_ensemble};
pub use exponents::analyze;
pub use options::{AnalysisOptions, Interval, RangeSelect};
pub use report::ExponentReport;

/// Everything that can go wrong while reading runs or analysing them. Each message is one
/// sentence that names the file or flag concerned.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    BadFile { path: PathBuf, message: String },
    #[error(
        "{path} is neither a run directory (no timeseries.csv) nor a parent of run-NNN/ run directories"
    )]
    NotARunDirectory { path: PathBuf },
    #[error(
        "{other} does not share the sample times of {first}: row {row} has t = {t_other} instead of t = {t_first}; only runs of one ensemble can be averaged"
    )]
    SampleTimesDiffer {
        first: PathBuf,
        other: PathBuf,
        row: usize,
        t_first: f64,
        t_other: f64,
    },
    #[error("{0}")]
    Input(String),
    #[error("cannot draw {path}: {message}")]
    Plot { path: PathBuf, message: String },
}
