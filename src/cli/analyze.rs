//! `clump analyze DIR... [--out OUT]`: ensemble average, exponents, tables and figures.
use std::fs;
use std::path::{Path, PathBuf};

use crate::analysis::AnalysisError;
use crate::analysis::ensemble::{Ensemble, create_dir, find_runs, write_csv};
use crate::analysis::exponents::analyze;
use crate::analysis::options::{
    AnalysisOptions, DEFAULT_FIT_SPAN, DEFAULT_MIN_PARTICLES, DEFAULT_PLATEAU_BAND, DEFAULT_WINDOW,
    Interval, RangeSelect,
};
use crate::analysis::plot::write_plots;
use crate::analysis::report::{Analysis, ExponentReport};
use crate::analysis::sensitivity::{cluster_sensitivity, write_sensitivity_csv};

/// Options of `clump analyze`.
#[derive(Debug, Clone, clap::Args)]
pub struct AnalyzeArgs {
    /// Run directories (each with timeseries.csv), or parents holding run-NNN/ run directories;
    /// all runs are averaged into one ensemble.
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Output directory [default: DIR/analysis for the first DIR].
    #[arg(long, value_name = "OUT")]
    pub out: Option<PathBuf>,
    /// Space dimension, overriding config.dim of the runs' summary.json.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=3))]
    pub dim: Option<u8>,
    /// Width of the sliding window for the instantaneous exponents, as a factor in t (> 1).
    #[arg(long, default_value_t = DEFAULT_WINDOW, value_name = "FACTOR")]
    pub window: f64,
    /// Fit θ_i = θ − A·E over exactly the samples with E in this range (instead of the
    /// automatic range; --min-particles does not apply).
    #[arg(long, value_name = "EMIN,EMAX", conflicts_with = "theta_time")]
    pub theta_range: Option<Interval>,
    /// Fit θ_i over exactly the samples with t in this range.
    #[arg(long, value_name = "TMIN,TMAX")]
    pub theta_time: Option<Interval>,
    /// Fit ζ_i = ζ − C/m (and v_rms ∝ m^−z) over exactly the samples with 1/m in this range.
    #[arg(long, value_name = "INVM_MIN,INVM_MAX", conflicts_with = "zeta_time")]
    pub zeta_range: Option<Interval>,
    /// Fit ζ_i (and z) over exactly the samples with t in this range.
    #[arg(long, value_name = "TMIN,TMAX")]
    pub zeta_time: Option<Interval>,
    /// Automatic fit ranges end where fewer particles (clusters) than this remain on average.
    #[arg(long, default_value_t = DEFAULT_MIN_PARTICLES, value_name = "N")]
    pub min_particles: f64,
    /// Automatic fit ranges cover at most this factor in E (θ) or 1/m (ζ), back from where
    /// they end: the extrapolation uses the samples nearest to E, 1/m → 0.
    #[arg(long, default_value_t = DEFAULT_FIT_SPAN, value_name = "FACTOR")]
    pub fit_span: f64,
    /// Relative half-width of the band in which a plateau's local slopes stay (θ_ics, ζ_ics).
    #[arg(long, default_value_t = DEFAULT_PLATEAU_BAND, value_name = "FRACTION")]
    pub plateau_band: f64,
    /// Measure θ_ics over exactly the samples with t in this range instead of the automatic
    /// plateau.
    #[arg(long, value_name = "TMIN,TMAX")]
    pub theta_ics_time: Option<Interval>,
    /// Measure ζ_ics over exactly the samples with t in this range.
    #[arg(long, value_name = "TMIN,TMAX")]
    pub zeta_ics_time: Option<Interval>,
    /// Write the tables and exponents.json but no PNG figures.
    #[arg(long)]
    pub no_plots: bool,
}

impl AnalyzeArgs {
    /// The command line `clump analyze DIRS...`: every option at its default.
    pub fn for_dirs(dirs: Vec<PathBuf>) -> Self {
        Self {
            dirs,
            out: None,
            dim: None,
            window: DEFAULT_WINDOW,
            theta_range: None,
            theta_time: None,
            zeta_range: None,
            zeta_time: None,
            min_particles: DEFAULT_MIN_PARTICLES,
            fit_span: DEFAULT_FIT_SPAN,
            plateau_band: DEFAULT_PLATEAU_BAND,
            theta_ics_time: None,
            zeta_ics_time: None,
            no_plots: false,
        }
    }

    fn options(&self) -> Result<AnalysisOptions, AnalysisError> {
        let select = |value: Option<Interval>, time: Option<Interval>, flags: (&str, &str)| match (
            value, time,
        ) {
            (Some(_), Some(_)) => Err(AnalysisError::Input(format!(
                "{} and {} both choose the same fit range; give only one",
                flags.0, flags.1
            ))),
            (Some(v), None) => Ok(RangeSelect::Value(v)),
            (None, Some(t)) => Ok(RangeSelect::Time(t)),
            (None, None) => Ok(RangeSelect::Auto),
        };
        Ok(AnalysisOptions {
            dim: self.dim.map(usize::from),
            window: self.window,
            theta: select(
                self.theta_range,
                self.theta_time,
                ("--theta-range", "--theta-time"),
            )?,
            zeta: select(
                self.zeta_range,
                self.zeta_time,
                ("--zeta-range", "--zeta-time"),
            )?,
            min_particles: self.min_particles,
            fit_span: self.fit_span,
            plateau_band: self.plateau_band,
            theta_plateau: self.theta_ics_time,
            zeta_plateau: self.zeta_ics_time,
        })
    }
}

/// Runs `clump analyze`: writes `ensemble.csv`, `instantaneous.csv`, `fits.csv`,
/// `exponents.json` and the PNG figures into the output directory, prints a summary, and
/// returns the report.
pub fn run_analyze(args: &AnalyzeArgs) -> Result<ExponentReport, AnalysisError> {
    let options = args.options()?;
    let runs = find_runs(&args.dirs)?;
    let ensemble = Ensemble::load(&runs)?;
    let mut analysis = analyze(&ensemble, &options)?;
    analysis.report.sensitivity = cluster_sensitivity(&ensemble, &options, &analysis.report)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.dirs[0].join("analysis"));
    create_dir(&out)?;
    ensemble.write_csv(&out.join("ensemble.csv"))?;
    write_instantaneous(&analysis, &out.join("instantaneous.csv"))?;
    write_fits(&analysis, &out.join("fits.csv"))?;
    if let Some(s) = &analysis.report.sensitivity {
        write_sensitivity_csv(s, &out.join("sensitivity.csv"))?;
    }
    let json_path = out.join("exponents.json");
    let json = serde_json::to_string_pretty(&analysis.report).expect("report serialises");
    fs::write(&json_path, json + "\n").map_err(|source| AnalysisError::Write {
        path: json_path.clone(),
        source,
    })?;
    if !args.no_plots {
        write_plots(&analysis, &out)?;
    }
    print_summary(&analysis.report, &out);
    Ok(analysis.report)
}

fn print_summary(r: &ExponentReport, out: &Path) {
    let range = |f: &crate::analysis::report::FitRange| {
        format!(
            "{} {} = {:.3e}..{:.3e}, t = {:.3e}..{:.3e}, {} samples",
            f.selection, f.variable, f.min, f.max, f.t_min, f.t_max, f.points
        )
    };
    println!(
        "{} run(s), d = {}{}",
        r.runs,
        r.dim,
        r.model
            .as_deref()
            .map_or(String::new(), |m| format!(", {m}"))
    );
    println!(
        "theta = {:.4} ± {:.4} (stat) ± {:.4} (range)   (A = {:.4}; {})",
        r.theta,
        r.theta_err,
        r.theta_sys,
        r.a,
        range(&r.theta_range)
    );
    println!(
        "zeta  = {:.4} ± {:.4} (stat) ± {:.4} (range)   ({})",
        r.zeta,
        r.zeta_err,
        r.zeta_sys,
        range(&r.zeta_range)
    );
    println!(
        "z     = {:.4} ± {:.4}   -> d/(1 + d z) = {:.4} ± {:.4}",
        r.z, r.z_err, r.zeta_from_z, r.zeta_from_z_err
    );
    println!(
        "2 zeta + d theta = {:.4} ± {:.4} (stat) ± {:.4} (range) (hyperscaling: {}), CPY 2d/(d+2) = {:.4}",
        r.hyperscaling_sum,
        r.hyperscaling_sum_err,
        r.hyperscaling_sum_sys,
        r.hyperscaling_target,
        r.cpy
    );
    print_plateaus(r);
    if let Some(s) = &r.sensitivity {
        println!("zeta by cluster definition (same fit samples and plateau as above):");
        let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
        for v in &s.variants {
            match &v.error {
                None => println!(
                    "  {:<22} zeta = {} ± {}   shift = {} ± {}   zeta_ics = {} ± {}   shift = {} ± {}",
                    v.column,
                    opt(v.zeta),
                    opt(v.zeta_err),
                    opt(v.shift),
                    opt(v.shift_err),
                    opt(v.zeta_ics),
                    opt(v.zeta_ics_err),
                    opt(v.zeta_ics_shift),
                    opt(v.zeta_ics_shift_err)
                ),
                Some(e) => println!("  {:<22} no fit: {e}", v.column),
            }
        }
    }
    for note in &r.notes {
        eprintln!("note: {note}");
    }
    println!("errors: {}", r.error_method);
    println!("wrote {}", out.display());
}

/// The plateau exponents and, for the gas, the landmarks of its cooling.
fn print_plateaus(r: &ExponentReport) {
    let ics = &r.ics;
    let one = |name: &str,
               value: Option<f64>,
               err: Option<f64>,
               sys: Option<f64>,
               range: &Option<crate::analysis::ics::PlateauRange>,
               missing: &Option<String>| {
        match (value, range) {
            (Some(v), Some(p)) => println!(
                "{name} = {v:.4} ± {:.4} (stat) ± {:.4} (range)   ({} plateau t = {:.3e}..{:.3e}, \
                 {:.2} decades, {} samples; from {} to {})",
                err.unwrap_or(f64::NAN),
                sys.unwrap_or(f64::NAN),
                p.regime,
                p.t_min,
                p.t_max,
                p.decades,
                p.points,
                p.start,
                p.end
            ),
            _ => println!(
                "{name}: no plateau: {}",
                missing.as_deref().unwrap_or("not determined")
            ),
        }
    };
    one(
        "theta_ics",
        ics.theta_ics,
        ics.theta_ics_err,
        ics.theta_ics_sys,
        &ics.theta_ics_range,
        &ics.theta_ics_missing,
    );
    one(
        "zeta_ics ",
        ics.zeta_ics,
        ics.zeta_ics_err,
        ics.zeta_ics_sys,
        &ics.zeta_ics_range,
        &ics.zeta_ics_missing,
    );
    if let Some(c) = &ics.cooling {
        let time = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3e}"));
        println!(
            "Haff time t0 = {} ± {} (kinetic theory {}); Haff's law ends at t = {}, clustering \
             from t = {}, finite size from t = {}",
            time(c.haff_t0),
            time(c.haff_t0_err),
            time(c.haff_t0_kinetic),
            time(c.haff_end_t),
            time(c.clustering_onset_t),
            time(c.finite_size_t)
        );
    }
}

fn num(v: f64) -> String {
    v.to_string()
}

fn write_instantaneous(a: &Analysis, path: &Path) -> Result<(), AnalysisError> {
    let (r, c) = (&a.report, &a.curves);
    let header = [
        "t",
        "energy_ratio",
        "energy_ratio_err",
        "theta_i",
        "theta_i_err",
        "theta_i_fit",
        "in_theta_fit",
        "mean_mass",
        "mean_mass_err",
        "inv_mass",
        "zeta_i",
        "zeta_i_err",
        "zeta_i_fit",
        "in_zeta_fit",
        "v_rms",
        "z_i",
        "n_particles",
    ]
    .map(String::from);
    let rows: Vec<Vec<String>> = (0..c.t.len())
        .map(|i| {
            let (e, inv_m) = (c.energy[i], 1.0 / c.mass[i]);
            vec![
                num(c.t[i]),
                num(c.energy[i]),
                num(c.energy_err[i]),
                num(c.local.theta_i[i]),
                num(c.theta_i_err[i]),
                num(r.theta - r.a * e),
                u8::from(c.theta_rows.contains(&i)).to_string(),
                num(c.mass[i]),
                num(c.mass_err[i]),
                num(inv_m),
                num(c.local.zeta_i[i]),
                num(c.zeta_i_err[i]),
                num(r.zeta - r.zeta_slope * inv_m),
                u8::from(c.zeta_rows.contains(&i)).to_string(),
                num(c.v_rms[i]),
                num(c.local.z_i[i]),
                num(c.n_particles[i]),
            ]
        })
        .collect();
    write_csv(path, &header, &rows)
}

fn write_fits(a: &Analysis, path: &Path) -> Result<(), AnalysisError> {
    let (r, c) = (&a.report, &a.curves);
    let header = [
        "t",
        "energy_ratio",
        "energy_fit",
        "energy_fit_free",
        "mean_mass",
        "mass_fit",
        "v_rms",
        "v_rms_fit",
    ]
    .map(String::from);
    let opt = |v: Option<f64>| num(v.unwrap_or(f64::NAN));
    let rows: Vec<Vec<String>> = (0..c.t.len())
        .map(|i| {
            let t = c.t[i];
            vec![
                num(t),
                num(c.energy[i]),
                opt(r.energy_curve(t)),
                opt(r.energy_curve_free(t)),
                num(c.mass[i]),
                opt(r.mass_curve(t)),
                num(c.v_rms[i]),
                num(r.v_rms_prefactor * c.mass[i].powf(-r.z)),
            ]
        })
        .collect();
    write_csv(path, &header, &rows)
}

/// `clump analyze`. Missing, malformed or mismatched runs and bad options are the user's input
/// (exit status 2); failing to write or draw the results is not.
pub fn execute(args: &AnalyzeArgs) -> anyhow::Result<()> {
    use crate::analysis::AnalysisError as E;
    match run_analyze(args) {
        Ok(_) => Ok(()),
        Err(
            e @ (E::Read { .. }
            | E::BadFile { .. }
            | E::NotARunDirectory { .. }
            | E::SampleTimesDiffer { .. }
            | E::Input(_)),
        ) => Err(super::usage(e.to_string())),
        Err(e @ (E::Write { .. } | E::Plot { .. })) => Err(e.into()),
    }
}
