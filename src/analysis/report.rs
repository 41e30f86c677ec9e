//! What the exponent analysis reports: the numbers of `exponents.json` and the curves behind
//! them.
use serde::Serialize;

use super::ics::IcsExponents;
use super::local::Local;

/// The samples of one fit and how they were chosen.
#[derive(Debug, Clone, Serialize)]
pub struct FitRange {
    /// "automatic", or the flag that set it.
    pub selection: String,
    /// The abscissa of the fit: "E" or "1/m".
    pub variable: String,
    pub min: f64,
    pub max: f64,
    pub t_min: f64,
    pub t_max: f64,
    pub points: usize,
    /// χ²/dof of the straight line in units of the pointwise errors of the exponent.
    pub chi2_per_dof: f64,
    /// Automatic ranges: the far end (largest E or 1/m) of the longest range on which the data
    /// are straight, and of the last `fit_span` of it; the range chosen starts between them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub linear_max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub asymptotic_max: Option<f64>,
}

/// E = (θ/A)/(1 + a0 t^θ) fitted to ln E over the θ fit range.
#[derive(Debug, Clone, Serialize)]
pub struct EnergyFit {
    pub theta: f64,
    #[serde(rename = "A")]
    pub a: f64,
    pub a0: f64,
    /// rms of ln(E/fit) over the fit range.
    pub rms_log_residual: f64,
    /// rms of ln(E/fit) from the first sample to the end of the fit range.
    pub rms_log_residual_to_fit_end: f64,
}

impl EnergyFit {
    /// The fitted form and its parameters, as figure legends show it.
    pub fn legend(&self) -> String {
        format!(
            "E = (θ/A)/(1 + a₀tᶿ): θ = {:.3}, A = {:.3}, a₀ = {:.3}",
            self.theta, self.a, self.a0
        )
    }
}

/// m = m0 + B0 t^ζ fitted to ln m over the ζ fit range.
#[derive(Debug, Clone, Serialize)]
pub struct MassFit {
    pub m0: f64,
    pub zeta: f64,
    #[serde(rename = "B0")]
    pub b0: f64,
    pub rms_log_residual: f64,
    pub rms_log_residual_to_fit_end: f64,
}

impl MassFit {
    /// The fitted form and its parameters, as figure legends show it.
    pub fn legend(&self) -> String {
        format!(
            "m = m₀ + B₀t^ζ: m₀ = {:.4}, ζ = {:.3}, B₀ = {:.3}",
            self.m0, self.zeta, self.b0
        )
    }
}

/// Everything `exponents.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct ExponentReport {
    pub version: String,
    pub dim: usize,
    pub model: Option<String>,
    pub runs: usize,
    pub run_dirs: Vec<String>,
    pub window_factor: f64,
    pub min_particles: f64,
    pub error_method: String,
    pub theta: f64,
    pub theta_err: f64,
    /// Range systematic: the largest change of θ when a window's worth of samples is dropped
    /// from either end of the fit range. Not included in `theta_err`.
    pub theta_sys: f64,
    #[serde(rename = "A")]
    pub a: f64,
    #[serde(rename = "A_err")]
    pub a_err: f64,
    pub zeta: f64,
    pub zeta_err: f64,
    /// Range systematic of ζ, as for θ.
    pub zeta_sys: f64,
    /// Slope C of ζ_i = ζ − C/m.
    pub zeta_slope: f64,
    pub zeta_slope_err: f64,
    pub z: f64,
    pub z_err: f64,
    /// c of the fit v_rms = c·m^(−z).
    pub v_rms_prefactor: f64,
    /// ζ = d/(1 + d z), the paper's Eq. (10).
    pub zeta_from_z: f64,
    pub zeta_from_z_err: f64,
    /// 2ζ + dθ, which hyperscaling sets to 2d.
    pub hyperscaling_sum: f64,
    pub hyperscaling_sum_err: f64,
    /// Range systematic of the sum, √(4 ζ_sys² + d² θ_sys²) (the two ranges are chosen apart).
    pub hyperscaling_sum_sys: f64,
    pub hyperscaling_target: f64,
    /// The CPY value 2d/(d + 2) of θ and ζ.
    pub cpy: f64,
    /// Initial mass used in m = m0 + B0 t^ζ.
    pub m0: f64,
    pub theta_range: FitRange,
    pub zeta_range: FitRange,
    /// z is fitted over the samples of the ζ range.
    pub z_range: FitRange,
    pub energy_fit: Option<EnergyFit>,
    pub energy_fit_free: Option<EnergyFit>,
    pub mass_fit: Option<MassFit>,
    pub notes: Vec<String>,
    /// The plateau (ICS) exponents and the cooling's landmarks.
    #[serde(flatten)]
    pub ics: IcsExponents,
    /// How ζ moves with the cluster definition (granular gas runs with `clusters.csv`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensitivity: Option<Sensitivity>,
}

/// The ensemble-mean curves and their instantaneous exponents, on the samples with t > 0 and
/// positive E, m and v_rms. Undefined values (window incomplete) are NaN.
#[derive(Debug, Clone)]
pub struct Curves {
    pub t: Vec<f64>,
    pub energy: Vec<f64>,
    pub energy_err: Vec<f64>,
    pub mass: Vec<f64>,
    pub mass_err: Vec<f64>,
    pub v_rms: Vec<f64>,
    pub n_particles: Vec<f64>,
    pub local: Local,
    /// Pointwise standard errors of θ_i and ζ_i (jackknife, or window fit with one run).
    pub theta_i_err: Vec<f64>,
    pub zeta_i_err: Vec<f64>,
    pub theta_rows: Vec<usize>,
    pub zeta_rows: Vec<usize>,
}

/// The analysis result: the report and the curves behind it.
#[derive(Debug, Clone)]
pub struct Analysis {
    pub report: ExponentReport,
    pub curves: Curves,
}

/// The `sensitivity` object of `exponents.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Sensitivity {
    /// How the variants were fitted.
    pub method: String,
    /// The run's own definition first, then the variants, in the order of `clusters.csv`.
    pub variants: Vec<Variant>,
}

/// ζ under one cluster definition.
#[derive(Debug, Clone, Serialize)]
pub struct Variant {
    /// Its column in `clusters.csv`.
    pub column: String,
    pub phi_c_factor: f64,
    pub cell_factor: f64,
    /// Absent (with `error` saying why) where the fit failed.
    pub zeta: Option<f64>,
    pub zeta_err: Option<f64>,
    pub zeta_sys: Option<f64>,
    /// ζ of this variant minus ζ of the run's own definition.
    pub shift: Option<f64>,
    /// Jackknife error of the shift (absent for one run).
    pub shift_err: Option<f64>,
    /// ζ_ics over the baseline's plateau (absent where the baseline has none), its shift
    /// from the run's own definition and the jackknife error of that.
    pub zeta_ics: Option<f64>,
    pub zeta_ics_err: Option<f64>,
    pub zeta_ics_shift: Option<f64>,
    pub zeta_ics_shift_err: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}
