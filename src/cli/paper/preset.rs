//! Paper targets: the TOML files of `assets/paper/`, compiled into the binary, and their
//! validation into ready-to-run plans.
//!
//! A target file names the systems ("cases") that one table or figure of the paper needs, the
//! system size and number of runs at each scale, the paper's numbers where it prints any, and
//! the figures to draw. Keys shared by all cases sit at the top level; a case overrides them.
//! Every key is checked (`deny_unknown_fields`), so a misspelt key is an error rather than a
//! silently ignored setting.
use std::collections::HashSet;
use std::fmt;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::super::run::RunArgs;
use super::super::{ClusterArgs, ModelArgs, usage};
use crate::run::RunPlan;
use crate::sim::config::max_initial_phi;
use crate::sim::{CollapseGuard, Model, VelocityDistribution};

/// The built-in targets, in the paper's order, with their files.
pub const BUILTIN: [(&str, &str); 13] = [
    ("table1", include_str!("../../../assets/paper/table1.toml")),
    ("table2", include_str!("../../../assets/paper/table2.toml")),
    ("fig2", include_str!("../../../assets/paper/fig2.toml")),
    ("fig3", include_str!("../../../assets/paper/fig3.toml")),
    ("fig4", include_str!("../../../assets/paper/fig4.toml")),
    ("fig5", include_str!("../../../assets/paper/fig5.toml")),
    ("fig7", include_str!("../../../assets/paper/fig7.toml")),
    ("fig8", include_str!("../../../assets/paper/fig8.toml")),
    ("fig9", include_str!("../../../assets/paper/fig9.toml")),
    ("fig11", include_str!("../../../assets/paper/fig11.toml")),
    ("fig12", include_str!("../../../assets/paper/fig12.toml")),
    (
        "ggm-clusters",
        include_str!("../../../assets/paper/ggm-clusters.toml"),
    ),
    (
        "ggm-guard",
        include_str!("../../../assets/paper/ggm-guard.toml"),
    ),
];

/// How big the reproduction is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Scale {
    /// Smaller systems and fewer runs: minutes on a laptop.
    Quick,
    /// The paper's N, L and number of runs.
    Paper,
}

impl fmt::Display for Scale {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(match self {
            Scale::Quick => "quick",
            Scale::Paper => "paper",
        })
    }
}

/// A target file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetFile {
    /// Heading of the report, e.g. "Table I: ...".
    pub title: String,
    /// What the paper shows there.
    pub description: String,
    /// Our choices where the paper is silent, printed with the results.
    #[serde(default)]
    pub notes: Vec<String>,
    pub model: Option<Model>,
    pub dim: Option<usize>,
    pub e: Option<f64>,
    /// The collapse guard's tc (granular gas) [default: that of `clump run`].
    pub tc: Option<f64>,
    pub scale: Scales,
    #[serde(rename = "case")]
    pub cases: Vec<CaseSpec>,
    #[serde(default, rename = "figure")]
    pub figures: Vec<FigureSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scales {
    pub quick: ScaleSpec,
    pub paper: ScaleSpec,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseScales {
    pub quick: Option<ScaleSpec>,
    pub paper: Option<ScaleSpec>,
}

/// System size, number of runs and duration at one scale.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScaleSpec {
    pub n: Option<usize>,
    #[serde(rename = "box")]
    pub box_len: Option<f64>,
    pub runs: Option<u64>,
    pub t_end: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseSpec {
    /// Legend and table label (default: `φ = <phi>`).
    pub label: Option<String>,
    pub model: Option<Model>,
    pub dim: Option<usize>,
    pub phi: f64,
    pub e: Option<f64>,
    pub tc: Option<f64>,
    #[serde(default)]
    pub scale: CaseScales,
    /// The paper's numbers for this case.
    #[serde(default)]
    pub reference: Reference,
}

/// Numbers the paper prints (or states) for a case.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    pub theta: Option<f64>,
    pub zeta: Option<f64>,
    /// The hyperscaling combination as printed: θ + ζ (2D), 3θ + 2ζ (3D).
    pub sum: Option<f64>,
    pub z: Option<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FigureKind {
    /// E(t)/E(0) of every case, log-log.
    Energy,
    /// m(t) of every case, log-log.
    Mass,
    /// θ_i against E with the linear fits and their extrapolation.
    ThetaI,
    /// ζ_i against 1/m with the linear fits and their extrapolation.
    ZetaI,
    /// θ_i against t with its plateau (the granular gas's ICS exponent).
    ThetaT,
    /// ζ_i against t with its plateau.
    ZetaT,
    /// θ, ζ and ζ = d/(1 + dz) against φ.
    Exponents,
    /// z against φ.
    Z,
    /// One case's E(t) with the fit E = (θ/A)/(1 + a0 t^θ) (from its analysis).
    EnergyFit,
    /// One case's m(t) with the fit m = m0 + B0 t^ζ.
    MassFit,
    /// One case's v_rms against m with the power-law fit.
    VrmsMass,
}

impl FigureKind {
    /// Kinds that show one case (its fits, drawn under the figure's own title).
    pub fn single_case(self) -> bool {
        matches!(self, Self::EnergyFit | Self::MassFit | Self::VrmsMass)
    }
}

/// Which power laws are drawn next to each case's curve in `energy` and `mass` figures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Guide {
    /// The exponent fitted to the case (θ or ζ).
    #[default]
    Fit,
    /// The CPY value 2d/(d + 2) of the case's dimension.
    Cpy,
    None,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FigureSpec {
    pub kind: FigureKind,
    /// PNG file name, written next to the report.
    pub file: String,
    pub title: String,
    /// Labels of the cases shown [default: all].
    pub cases: Option<Vec<String>>,
    #[serde(default)]
    pub guide: Guide,
    /// One extra power law t^p, drawn solid through the first case shown.
    pub power_law: Option<f64>,
}

/// A target ready to run.
#[derive(Debug)]
pub struct Target {
    /// File stem: the report is `<name>.md`, the runs are under `<name>/`.
    pub name: String,
    /// Where it came from, for messages.
    pub source: String,
    pub title: String,
    pub description: String,
    pub notes: Vec<String>,
    pub cases: Vec<Case>,
    pub figures: Vec<Figure>,
}

/// One system of a target, with its ensemble.
#[derive(Debug, Clone)]
pub struct Case {
    pub label: String,
    /// Directory name of its ensemble, derived from the plan.
    pub slug: String,
    pub plan: RunPlan,
    pub runs: u64,
    pub reference: Reference,
}

#[derive(Debug, Clone)]
pub struct Figure {
    pub kind: FigureKind,
    pub file: String,
    pub title: String,
    /// Indices into `Target::cases`.
    pub cases: Vec<usize>,
    pub guide: Guide,
    pub power_law: Option<f64>,
}

/// The names of the built-in targets, for messages.
pub fn builtin_names() -> String {
    BUILTIN.map(|(n, _)| n).join(", ")
}

/// Reads a target: a built-in name, or a path to a `.toml` file of the same form.
pub fn load(target: &str, scale: Scale, runs: Option<u64>, seed: u64) -> anyhow::Result<Target> {
    if let Some((name, text)) = BUILTIN.iter().find(|(n, _)| *n == target) {
        let source = format!("assets/paper/{name}.toml (built in)");
        return parse(name, &source, text, scale, runs, seed);
    }
    let path = Path::new(target);
    if path.extension().is_some_and(|e| e == "toml") || path.is_file() {
        let text = std::fs::read_to_string(path)
            .map_err(|e| usage(format!("target file {target} cannot be read: {e}")))?;
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .filter(|s| !s.is_empty() && *s != "runs")
            .ok_or_else(|| {
                usage(format!(
                    "target file {target}: its name is the report's name and must not be empty or 'runs' (the ensembles' directory)"
                ))
            })?;
        return parse(name, target, &text, scale, runs, seed);
    }
    Err(usage(format!(
        "'{target}' is not a paper target; use one of {} or the path of a target .toml file",
        builtin_names()
    )))
}

/// Parses and validates a target file's text.
pub fn parse(
    name: &str,
    source: &str,
    text: &str,
    scale: Scale,
    runs: Option<u64>,
    seed: u64,
) -> anyhow::Result<Target> {
    let file: TargetFile =
        toml::from_str(text).map_err(|e| usage(toml_message(source, text, &e)))?;
    file.resolve(name, source, scale, runs, seed)
}

/// One sentence from a TOML error: file, line, the offending line (which names the key) and
/// serde's message, which lists the allowed keys or values.
fn toml_message(source: &str, text: &str, error: &toml::de::Error) -> String {
    let message = error.message().trim().trim_end_matches('.');
    match error.span() {
        Some(span) => {
            let start = span.start.min(text.len());
            let line_no = text[..start].matches('\n').count() + 1;
            let line = text.lines().nth(line_no - 1).unwrap_or("").trim();
            format!("{source}, line {line_no} (`{line}`): {message}")
        }
        None => format!("{source}: {message}"),
    }
}

impl TargetFile {
    fn resolve(
        self,
        name: &str,
        source: &str,
        scale: Scale,
        runs: Option<u64>,
        seed: u64,
    ) -> anyhow::Result<Target> {
        let bad = |what: String| usage(format!("{source}: {what}"));
        if self.cases.is_empty() {
            return Err(bad("it has no [[case]]; give at least one system".into()));
        }
        let top = match scale {
            Scale::Quick => &self.scale.quick,
            Scale::Paper => &self.scale.paper,
        };
        let mut cases = Vec::new();
        let (mut labels, mut slugs) = (HashSet::new(), HashSet::new());
        for (i, spec) in self.cases.iter().enumerate() {
            let label = spec
                .label
                .clone()
                .unwrap_or_else(|| format!("φ = {}", spec.phi));
            let at = |what: String| bad(format!("case {} ('{label}'): {what}", i + 1));
            let model = spec.model.or(self.model).ok_or_else(|| {
                at(
                    "model is missing; set model = \"bam\" or \"ggm\" in the case or at the top"
                        .into(),
                )
            })?;
            let dim = spec
                .dim
                .or(self.dim)
                .ok_or_else(|| at("dim is missing; set dim = 1, 2 or 3".into()))?;
            if !(1..=3).contains(&dim) {
                return Err(at(format!("dim = {dim} is not allowed; use 1, 2 or 3")));
            }
            let max_phi = max_initial_phi(dim);
            if !(spec.phi > 0.0 && spec.phi <= max_phi) {
                return Err(at(format!(
                    "phi = {} is not allowed; in {dim}D it must lie in (0, {max_phi}]",
                    spec.phi
                )));
            }
            let e = spec.e.or(self.e);
            match (model, e) {
                (Model::Bam, Some(_)) => {
                    return Err(at(
                        "e is a restitution coefficient of the granular gas; remove it for model = \"bam\"".into(),
                    ));
                }
                (Model::Ggm, None) => {
                    return Err(at("e is missing; a granular gas needs e in (0, 1]".into()));
                }
                (Model::Ggm, Some(e)) if !(e > 0.0 && e <= 1.0) => {
                    return Err(at(format!("e = {e} is not allowed; use a value in (0, 1]")));
                }
                _ => {}
            }
            let tc = spec.tc.or(self.tc);
            match (model, tc) {
                (Model::Bam, Some(_)) => {
                    return Err(at(
                        "tc is the granular gas's collapse guard; remove it for model = \"bam\""
                            .into(),
                    ));
                }
                (_, Some(tc)) if !(tc >= 0.0 && tc.is_finite()) => {
                    return Err(at(format!(
                        "tc = {tc} is not allowed; use a finite time ≥ 0 (0 switches the guard off)"
                    )));
                }
                _ => {}
            }
            let own = match scale {
                Scale::Quick => spec.scale.quick.as_ref(),
                Scale::Paper => spec.scale.paper.as_ref(),
            };
            let sized = own
                .filter(|s| s.n.is_some() || s.box_len.is_some())
                .unwrap_or(top);
            let (n, box_len) = match (sized.n, sized.box_len) {
                (Some(n), None) if n >= 2 => (Some(n), None),
                (None, Some(l)) if l > 0.0 && l.is_finite() => (None, Some(l)),
                (Some(_), Some(_)) => {
                    return Err(at(format!(
                        "scale.{scale} gives both n and box; give exactly one"
                    )));
                }
                (None, None) => {
                    return Err(at(format!(
                        "scale.{scale} gives neither n nor box; give one, in the case or at the top"
                    )));
                }
                (n, l) => {
                    return Err(at(format!(
                        "scale.{scale}: n = {n:?}, box = {l:?} is not allowed; n must be at least 2 and box a finite length > 0"
                    )));
                }
            };
            let runs = runs
                .or(own.and_then(|s| s.runs))
                .or(top.runs)
                .ok_or_else(|| at(format!("scale.{scale}.runs is missing")))?;
            if runs == 0 {
                return Err(at(format!(
                    "scale.{scale}.runs = 0 is not allowed; use at least 1"
                )));
            }
            let t_end = own
                .and_then(|s| s.t_end)
                .or(top.t_end)
                .ok_or_else(|| at(format!("scale.{scale}.t_end is missing")))?;
            if !(t_end > 0.0 && t_end.is_finite()) {
                return Err(at(format!(
                    "scale.{scale}.t_end = {t_end} is not allowed; use a finite time > 0"
                )));
            }
            let plan = run_args(model, dim, spec.phi, n, box_len, e, tc, t_end, seed)
                .plan()
                .map_err(|err| at(format!("{scale} scale: {err}")))?;
            let slug = slug(&plan);
            if !labels.insert(label.clone()) {
                return Err(at(
                    "another case has the same label; labels must differ".into()
                ));
            }
            if !slugs.insert(slug.clone()) {
                return Err(at(format!(
                    "another case describes the same system ({slug}); remove one"
                )));
            }
            cases.push(Case {
                label,
                slug,
                plan,
                runs,
                reference: spec.reference.clone(),
            });
        }
        let mut figures = Vec::new();
        let mut files = HashSet::new();
        for (i, fig) in self.figures.into_iter().enumerate() {
            let at = |what: String| bad(format!("figure {} ('{}'): {what}", i + 1, fig.file));
            let plain = Path::new(&fig.file).file_name() == Some(fig.file.as_ref());
            if !plain || !fig.file.ends_with(".png") {
                return Err(at(
                    "file must be a plain file name ending in .png, without directories".into(),
                ));
            }
            if !files.insert(fig.file.clone()) {
                return Err(at("another figure has the same file".into()));
            }
            let shown = match &fig.cases {
                None => (0..cases.len()).collect(),
                Some(wanted) => wanted
                    .iter()
                    .map(|w| {
                        cases.iter().position(|c| &c.label == w).ok_or_else(|| {
                            at(format!(
                                "cases lists '{w}', which is no case's label; the labels are {}",
                                cases
                                    .iter()
                                    .map(|c| format!("'{}'", c.label))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ))
                        })
                    })
                    .collect::<anyhow::Result<Vec<usize>>>()?,
            };
            if shown.is_empty() {
                return Err(at("cases is empty; list at least one case label".into()));
            }
            if fig.kind.single_case() && shown.len() != 1 {
                return Err(at(format!(
                    "kind = \"{:?}\" shows one case; give cases = [\"<label>\"] with exactly one label",
                    fig.kind
                )));
            }
            if matches!(fig.kind, FigureKind::Exponents | FigureKind::Z) {
                let dims: HashSet<usize> = shown.iter().map(|&c| cases[c].plan.sim.dim).collect();
                if dims.len() > 1 {
                    return Err(at(
                        "an exponent-against-φ figure needs cases of one dimension".into(),
                    ));
                }
            }
            if let Some(p) = fig.power_law
                && !p.is_finite()
            {
                return Err(at(format!("power_law = {p} must be a finite exponent")));
            }
            figures.push(Figure {
                kind: fig.kind,
                file: fig.file.clone(),
                title: fig.title.clone(),
                cases: shown,
                guide: fig.guide,
                power_law: fig.power_law,
            });
        }
        Ok(Target {
            name: name.to_string(),
            source: source.to_string(),
            title: self.title,
            description: self.description,
            notes: self.notes,
            cases,
            figures,
        })
    }
}

/// The `clump run` arguments of one case, so that it is validated and planned exactly as the
/// command line would be.
#[allow(clippy::too_many_arguments)]
fn run_args(
    model: Model,
    dim: usize,
    phi: f64,
    n: Option<usize>,
    box_len: Option<f64>,
    e: Option<f64>,
    tc: Option<f64>,
    t_end: f64,
    seed: u64,
) -> RunArgs {
    RunArgs {
        preset: None,
        snapshots: Vec::new(),
        model: ModelArgs {
            model: Some(model),
            dim: Some(dim),
            phi: Some(phi),
            n,
            box_len,
            e: e.unwrap_or(1.0),
            seed,
            tc: tc.unwrap_or(CollapseGuard::default().tc),
            elastic_below: 0.0,
            velocities: VelocityDistribution::Gaussian,
        },
        clusters: ClusterArgs {
            phi_c: None,
            cluster_cell: 1.0,
        },
        t_end: Some(t_end),
        out: None::<PathBuf>,
        samples_per_decade: 30,
        t_first: 0.01,
        force: false,
        quiet: true,
        checkpoint_every: 600.0,
        resume: None,
        runs: None,
        run_offset: 0,
    }
}

/// A directory name that identifies the plan: model, dimension, φ, size, e, tc (where not the
/// default), t_end and seed, so that targets sharing a system share its runs and no two plans
/// share a directory.
fn slug(plan: &RunPlan) -> String {
    let s = &plan.sim;
    let model = match s.model {
        Model::Bam => "bam",
        Model::Ggm => "ggm",
    };
    let mut slug = format!("{model}-{}d-phi{}-n{}", s.dim, trim(s.phi), s.n);
    if s.model == Model::Ggm {
        slug.push_str(&format!("-e{}", trim(s.e)));
        if s.guard.tc != CollapseGuard::default().tc {
            slug.push_str(&format!("-tc{:e}", s.guard.tc));
        }
    }
    slug.push_str(&format!("-t{:e}", plan.t_end));
    if s.seed != 1 {
        slug.push_str(&format!("-seed{}", s.seed));
    }
    slug
}

/// φ and e as short as they are unambiguous (φ from a box side is not round).
fn trim(v: f64) -> String {
    let s = format!("{v:.6}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}
