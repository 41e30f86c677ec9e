//! Ensemble averaging of independent runs that share their sample times.
//!
//! Each run directory holds `timeseries.csv` (header row, one row per sample time) and
//! optionally `summary.json` with `config.dim` and `config.model`. The mean over runs is taken
//! at each sample time, before any differentiation: the paper's instantaneous exponents are
//! derivatives of the averaged curves, which are far less noisy than averaged derivatives.
use std::fs;
use std::path::{Path, PathBuf};

use super::AnalysisError;

/// Columns every run must provide for the analysis.
pub const REQUIRED_COLUMNS: [&str; 5] = ["t", "energy_ratio", "mean_mass", "v_rms", "n_particles"];

/// Columns whose standard error over runs is written next to the mean.
const ERROR_COLUMNS: [&str; 2] = ["energy_ratio", "mean_mass"];

/// Two sample times are the same if they agree to this relative precision; the engine writes
/// them with full precision, so anything larger means a different schedule.
pub(crate) const TIME_TOLERANCE: f64 = 1e-9;

/// The runs of one ensemble, column by column, with their mean.
#[derive(Debug, Clone)]
pub struct Ensemble {
    pub run_dirs: Vec<PathBuf>,
    pub columns: Vec<String>,
    /// `runs[r][c][i]`: run r, column c, sample i.
    runs: Vec<Vec<Vec<f64>>>,
    /// `mean[c][i]` over all runs.
    pub mean: Vec<Vec<f64>>,
    /// Dimension and model from the runs' `summary.json`, when present.
    pub dim: Option<usize>,
    pub model: Option<String>,
    /// Packing fraction and coefficient of restitution of the first run's `summary.json`
    /// (for the kinetic theory's Haff time).
    pub phi: Option<f64>,
    pub restitution: Option<f64>,
    /// Remarks worth showing the user (e.g. runs of unequal length were cut to the shortest).
    pub notes: Vec<String>,
}

impl Ensemble {
    /// Reads the given run directories (each must contain `timeseries.csv`).
    pub fn load(run_dirs: &[PathBuf]) -> Result<Self, AnalysisError> {
        let Some(first_dir) = run_dirs.first() else {
            return Err(AnalysisError::Input(
                "no run directories were given to average".into(),
            ));
        };
        let first = read_timeseries(&first_dir.join("timeseries.csv"))?;
        let columns = first.0.clone();
        let mut notes = Vec::new();
        let mut runs = vec![first.1];
        for dir in &run_dirs[1..] {
            let path = dir.join("timeseries.csv");
            let (header, data) = read_timeseries(&path)?;
            // Put the columns in the first run's order, so runs written by different versions
            // that merely reorder columns still average correctly.
            let mut reordered = Vec::with_capacity(columns.len());
            for name in &columns {
                let Some(c) = header.iter().position(|h| h == name) else {
                    return Err(AnalysisError::BadFile {
                        path,
                        message: format!(
                            "column '{name}' is missing, but {} has it; all runs must have the same columns",
                            first_dir.join("timeseries.csv").display()
                        ),
                    });
                };
                reordered.push(data[c].clone());
            }
            runs.push(reordered);
        }

        let t_col = column_index(&columns, "t").expect("checked by read_timeseries");
        let rows = runs.iter().map(|r| r[t_col].len()).min().unwrap_or(0);
        let longest = runs.iter().map(|r| r[t_col].len()).max().unwrap_or(0);
        if rows < longest {
            notes.push(format!(
                "runs have between {rows} and {longest} samples; the ensemble uses the {rows} sample times all runs share"
            ));
        }
        for (r, run) in runs.iter().enumerate().skip(1) {
            for i in 0..rows {
                let (a, b) = (runs[0][t_col][i], run[t_col][i]);
                if (a - b).abs() > TIME_TOLERANCE * a.abs().max(b.abs()) {
                    return Err(AnalysisError::SampleTimesDiffer {
                        first: first_dir.clone(),
                        other: run_dirs[r].clone(),
                        row: i + 1,
                        t_first: a,
                        t_other: b,
                    });
                }
            }
        }
        for run in &mut runs {
            for col in run.iter_mut() {
                col.truncate(rows);
            }
        }

        let meta = read_metadata(run_dirs)?;
        let mut ensemble = Self {
            run_dirs: run_dirs.to_vec(),
            columns,
            runs,
            mean: Vec::new(),
            dim: meta.dim,
            model: meta.model,
            phi: meta.phi,
            restitution: meta.restitution,
            notes,
        };
        ensemble.mean = ensemble.mean_excluding(None);
        Ok(ensemble)
    }

    /// The same ensemble with column `name` replaced by `per_run[r]` for each run r (each at
    /// least as long as the ensemble; longer columns are cut to its samples).
    pub fn with_column(&self, name: &str, per_run: &[Vec<f64>]) -> Option<Self> {
        let c = self.column_index(name)?;
        if per_run.len() != self.runs.len()
            || per_run.iter().any(|col| col.len() < self.num_samples())
        {
            return None;
        }
        let mut other = self.clone();
        for (run, col) in other.runs.iter_mut().zip(per_run) {
            run[c] = col[..self.num_samples()].to_vec();
        }
        other.mean = other.mean_excluding(None);
        Some(other)
    }

    /// Column `name` of every run, cut to the ensemble's samples.
    pub fn run_column(&self, name: &str) -> Option<Vec<Vec<f64>>> {
        let c = self.column_index(name)?;
        Some(self.runs.iter().map(|run| run[c].clone()).collect())
    }

    /// The ensemble without run `j` (a jackknife sample).
    pub fn without_run(&self, j: usize) -> Self {
        let mut other = self.clone();
        other.runs.remove(j);
        other.run_dirs.remove(j);
        other.mean = other.mean_excluding(None);
        other
    }

    pub fn num_runs(&self) -> usize {
        self.runs.len()
    }

    pub fn num_samples(&self) -> usize {
        self.mean.first().map_or(0, Vec::len)
    }

    pub fn column_index(&self, name: &str) -> Option<usize> {
        column_index(&self.columns, name)
    }

    /// The mean of every column over all runs except `excluded` (the jackknife's
    /// leave-one-out samples).
    pub fn mean_excluding(&self, excluded: Option<usize>) -> Vec<Vec<f64>> {
        let used = self.runs.len() - usize::from(excluded.is_some());
        let rows = self.runs[0].first().map_or(0, Vec::len);
        (0..self.columns.len())
            .map(|c| {
                (0..rows)
                    .map(|i| {
                        let sum: f64 = self
                            .runs
                            .iter()
                            .enumerate()
                            .filter(|&(r, _)| Some(r) != excluded)
                            .map(|(_, run)| run[c][i])
                            .sum();
                        sum / used as f64
                    })
                    .collect()
            })
            .collect()
    }

    /// Standard error of the mean of one column over runs (NaN with a single run).
    pub fn std_error(&self, c: usize) -> Vec<f64> {
        let k = self.runs.len() as f64;
        (0..self.num_samples())
            .map(|i| {
                let mean = self.mean[c][i];
                let ss: f64 = self.runs.iter().map(|run| (run[c][i] - mean).powi(2)).sum();
                (ss / (k - 1.0) / k).sqrt()
            })
            .collect()
    }

    /// Writes the mean of every column, the standard errors of `energy_ratio` and `mean_mass`
    /// and the number of runs, one row per sample time.
    pub fn write_csv(&self, path: &Path) -> Result<(), AnalysisError> {
        let err_cols: Vec<usize> = ERROR_COLUMNS
            .iter()
            .filter_map(|name| self.column_index(name))
            .collect();
        let errors: Vec<Vec<f64>> = err_cols.iter().map(|&c| self.std_error(c)).collect();
        let mut header = self.columns.clone();
        header.extend(err_cols.iter().map(|&c| format!("{}_err", self.columns[c])));
        header.push("runs".into());
        let mut rows = Vec::with_capacity(self.num_samples());
        for i in 0..self.num_samples() {
            let mut row: Vec<String> = self.mean.iter().map(|col| col[i].to_string()).collect();
            row.extend(errors.iter().map(|col| col[i].to_string()));
            row.push(self.num_runs().to_string());
            rows.push(row);
        }
        write_csv(path, &header, &rows)
    }
}

/// Expands the directories given on the command line into run directories: a directory with
/// `timeseries.csv` is a run; otherwise its `run-*` subdirectories holding one are, in name order.
pub fn find_runs(dirs: &[PathBuf]) -> Result<Vec<PathBuf>, AnalysisError> {
    let mut runs = Vec::new();
    for dir in dirs {
        if dir.join("timeseries.csv").is_file() {
            runs.push(dir.clone());
            continue;
        }
        let entries = fs::read_dir(dir).map_err(|source| AnalysisError::Read {
            path: dir.clone(),
            source,
        })?;
        let mut children: Vec<PathBuf> = entries
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("run-"))
                    && p.join("timeseries.csv").is_file()
            })
            .collect();
        if children.is_empty() {
            return Err(AnalysisError::NotARunDirectory { path: dir.clone() });
        }
        children.sort();
        runs.extend(children);
    }
    Ok(runs)
}

/// Averages the runs found in `dirs` (run directories or parents of `run-NNN/`) and writes
/// `out_dir/ensemble.csv`, creating `out_dir` if needed.
pub fn write_ensemble(dirs: &[PathBuf], out_dir: &Path) -> Result<Ensemble, AnalysisError> {
    let ensemble = Ensemble::load(&find_runs(dirs)?)?;
    create_dir(out_dir)?;
    ensemble.write_csv(&out_dir.join("ensemble.csv"))?;
    Ok(ensemble)
}

pub(crate) fn create_dir(dir: &Path) -> Result<(), AnalysisError> {
    fs::create_dir_all(dir).map_err(|source| AnalysisError::Write {
        path: dir.to_path_buf(),
        source,
    })
}

pub(crate) fn write_csv(
    path: &Path,
    header: &[String],
    rows: &[Vec<String>],
) -> Result<(), AnalysisError> {
    let io_err = |source| AnalysisError::Write {
        path: path.to_path_buf(),
        source,
    };
    // Written beside and renamed into place, so that a reader never sees half a table, even
    // where several slices of one ensemble (a job array's tasks) write its ensemble.csv at
    // once: the last one to finish wins whole.
    let mut partial = path.as_os_str().to_owned();
    partial.push(format!(".partial-{}", std::process::id()));
    let partial = PathBuf::from(partial);
    let mut writer = csv::Writer::from_path(&partial).map_err(|e| io_err(e.into()))?;
    writer.write_record(header).map_err(|e| io_err(e.into()))?;
    for row in rows {
        writer.write_record(row).map_err(|e| io_err(e.into()))?;
    }
    writer.flush().map_err(io_err)?;
    drop(writer);
    fs::rename(&partial, path).map_err(io_err)
}

fn column_index(columns: &[String], name: &str) -> Option<usize> {
    columns.iter().position(|c| c == name)
}

/// Reads a run's `timeseries.csv` into (names, columns).
fn read_timeseries(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), AnalysisError> {
    read_columns(path, &REQUIRED_COLUMNS)
}

/// Reads a numeric CSV with a header row, which must name `required` and a strictly
/// increasing `t` among them, into (names, columns).
pub(crate) fn read_columns(
    path: &Path,
    required: &[&str],
) -> Result<(Vec<String>, Vec<Vec<f64>>), AnalysisError> {
    let bad = |message: String| AnalysisError::BadFile {
        path: path.to_path_buf(),
        message,
    };
    let file = fs::File::open(path).map_err(|source| AnalysisError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let mut reader = csv::Reader::from_reader(file);
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| bad(format!("the header row cannot be read ({e})")))?
        .iter()
        .map(|h| h.trim().to_string())
        .collect();
    for name in required {
        if column_index(&header, name).is_none() {
            return Err(bad(format!(
                "column '{name}' is missing; the analysis needs {}",
                required.join(", ")
            )));
        }
    }
    let mut columns = vec![Vec::new(); header.len()];
    for (line, record) in reader.records().enumerate() {
        let record = record.map_err(|e| bad(format!("row {} cannot be read ({e})", line + 1)))?;
        for (c, field) in record.iter().enumerate() {
            let value: f64 = field.trim().parse().map_err(|_| {
                bad(format!(
                    "row {}, column '{}' holds '{field}', which is not a number",
                    line + 1,
                    header[c]
                ))
            })?;
            columns[c].push(value);
        }
    }
    let t = &columns[column_index(&header, "t").expect("checked above")];
    if t.is_empty() {
        return Err(bad("it has a header but no data rows".into()));
    }
    if t.windows(2)
        .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(bad(
            "the times in column 't' are not strictly increasing".into()
        ));
    }
    Ok((header, columns))
}

/// What the runs' `summary.json` files say of the system.
#[derive(Default)]
struct Metadata {
    dim: Option<usize>,
    model: Option<String>,
    phi: Option<f64>,
    restitution: Option<f64>,
}

/// Dimension and model from the runs' `summary.json` files (φ and e from the first that has
/// one); runs without one are skipped, but runs that disagree in dimension or model are an
/// error.
fn read_metadata(run_dirs: &[PathBuf]) -> Result<Metadata, AnalysisError> {
    let mut found: Option<(PathBuf, Option<usize>, Option<String>)> = None;
    let mut meta = Metadata::default();
    for dir in run_dirs {
        let path = dir.join("summary.json");
        let Ok(text) = fs::read_to_string(&path) else {
            continue;
        };
        let json: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| AnalysisError::BadFile {
                path: path.clone(),
                message: format!("it is not valid JSON ({e})"),
            })?;
        let config = &json["config"];
        let dim = config["dim"].as_u64().map(|d| d as usize);
        let model = config["model"].as_str().map(str::to_lowercase);
        match &found {
            None => {
                meta.phi = config["phi"].as_f64();
                meta.restitution = config["e"].as_f64();
                found = Some((path, dim, model));
            }
            Some((first, d0, m0)) => {
                if (dim.is_some() && *d0 != dim) || (model.is_some() && *m0 != model) {
                    return Err(AnalysisError::BadFile {
                        path,
                        message: format!(
                            "its config.dim/config.model ({dim:?}, {model:?}) differ from those of {} ({d0:?}, {m0:?}); only runs of one ensemble can be averaged",
                            first.display()
                        ),
                    });
                }
            }
        }
    }
    if let Some((_, dim, model)) = found {
        meta.dim = dim;
        meta.model = model;
    }
    Ok(meta)
}
