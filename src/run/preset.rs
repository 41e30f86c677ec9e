//! Single-system presets: TOML files whose keys are the model flags of `clump run`.
//!
//! ```toml
//! description = "Fig. 1: 2D ballistic aggregation, φ = 0.08, L = 512"
//! model = "bam"          # bam | ggm                       (required)
//! dim = 2                # 1 | 2 | 3                       (required)
//! phi = 0.08             # packing fraction                (required)
//! box = 512              # box side L; or n = particles    (exactly one)
//! e = 0.8                # restitution (ggm)
//! seed = 1
//! tc = 1e-5              # collapse guard
//! elastic-below = 0.0    # collapse guard
//! velocities = "gaussian"  # or "uniform"
//! t-end = 1000           # how long the system is meant to run
//! stops = [100]          # the explorer also pauses at these times, before t-end
//! color-by = "mass"      # the explorer's colouring: mass | diameter | speed | density
//! watch = "..."          # what a student should watch: a few sentences, shown by the explorer
//! crop = [128, 128, 384, 384]   # clump render, 2D: the part of the box drawn (x0, y0, x1, y1)
//! camera = [0, 90, 200]         # clump render, 3D: yaw and pitch in degrees, distance
//! slab = { axis = "z", min = 57, max = 63 }   # clump render, 3D: the slab drawn
//! name = "fig1"          # defaults to the file name without .toml
//! ```
//!
//! `clump render --preset` draws at the stops and `t-end`, into NAME.png for one time and the
//! folder NAME otherwise.
//!
//! Keys left out take the command line's defaults. The built-in presets
//! (`assets/presets/*.toml`) are compiled into the binary, so it works from any directory; any
//! other file is read from its path.

use std::path::Path;

use serde::Deserialize;

use super::system::SystemSpec;
use crate::sim::{Model, SimConfig, VelocityDistribution};

/// The keys a preset may have, in the order of the documentation above.
pub const KEYS: &[&str] = &[
    "description",
    "model",
    "dim",
    "phi",
    "box",
    "n",
    "e",
    "seed",
    "tc",
    "elastic-below",
    "velocities",
    "t-end",
    "stops",
    "color-by",
    "watch",
    "crop",
    "camera",
    "slab",
    "name",
];

/// The most characters a `watch` text may have: a few sentences, which the explorer's panel
/// shows whole.
pub const WATCH_MAX_CHARS: usize = 800;

/// The presets compiled into the binary: name and TOML text.
pub const BUILTIN: &[(&str, &str)] = &[
    (
        "clustering",
        include_str!("../../assets/presets/clustering.toml"),
    ),
    ("fig1", include_str!("../../assets/presets/fig1.toml")),
    ("fig6", include_str!("../../assets/presets/fig6.toml")),
    ("fig10", include_str!("../../assets/presets/fig10.toml")),
    ("ggm-1d", include_str!("../../assets/presets/ggm-1d.toml")),
    ("ggm-2d", include_str!("../../assets/presets/ggm-2d.toml")),
    ("maxwell", include_str!("../../assets/presets/maxwell.toml")),
    ("haff", include_str!("../../assets/presets/haff.toml")),
    (
        "aggregation-1d",
        include_str!("../../assets/presets/aggregation-1d.toml"),
    ),
    (
        "aggregation-2d",
        include_str!("../../assets/presets/aggregation-2d.toml"),
    ),
    (
        "aggregation-3d",
        include_str!("../../assets/presets/aggregation-3d.toml"),
    ),
];

/// The quantity the explorer colours particles by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PresetColor {
    Mass,
    Diameter,
    Speed,
    Density,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Preset {
    #[serde(default)]
    pub name: String,
    pub description: String,
    pub model: Model,
    pub dim: usize,
    pub phi: f64,
    pub n: Option<usize>,
    #[serde(rename = "box")]
    pub box_len: Option<f64>,
    pub e: Option<f64>,
    pub seed: Option<u64>,
    pub tc: Option<f64>,
    pub elastic_below: Option<f64>,
    pub velocities: Option<VelocityDistribution>,
    pub t_end: Option<f64>,
    #[serde(default)]
    pub stops: Vec<f64>,
    pub color_by: Option<PresetColor>,
    pub watch: Option<String>,
    /// The 2D part of the box that `clump render` draws: x0, y0, x1, y1.
    pub crop: Option<[f64; 4]>,
    /// The 3D camera of `clump render`: yaw and pitch in degrees, distance from the centre.
    pub camera: Option<[f64; 3]>,
    /// The 3D slab that `clump render` draws.
    pub slab: Option<PresetSlab>,
}

/// A slab of the box between two planes normal to an axis.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PresetSlab {
    pub axis: PresetAxis,
    pub min: f64,
    pub max: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PresetAxis {
    X,
    Y,
    Z,
}

impl PresetAxis {
    pub fn index(self) -> usize {
        match self {
            PresetAxis::X => 0,
            PresetAxis::Y => 1,
            PresetAxis::Z => 2,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum PresetError {
    #[error(
        "there is no preset `{0}`: give one of {list} or the path of a .toml file",
        list = builtin_names().collect::<Vec<_>>().join(", ")
    )]
    Unknown(String),
    #[error("cannot read the preset {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error(
        "the preset {origin} has an unknown key `{key}`; the allowed keys are {allowed}",
        allowed = KEYS.join(", ")
    )]
    UnknownKey { origin: String, key: String },
    #[error("the preset {origin} is not valid TOML at line {line}: {message}")]
    Syntax {
        origin: String,
        line: usize,
        message: String,
    },
    #[error("the preset {origin}: {message}")]
    Invalid { origin: String, message: String },
}

pub fn builtin_names() -> impl Iterator<Item = &'static str> {
    BUILTIN.iter().map(|(name, _)| *name)
}

impl Preset {
    /// A built-in preset by name, else a file by path.
    pub fn load(name_or_path: &str) -> Result<Self, PresetError> {
        if let Some((name, text)) = BUILTIN.iter().find(|(name, _)| *name == name_or_path) {
            return Self::parse(text, &format!("assets/presets/{name}.toml"));
        }
        let path = Path::new(name_or_path);
        if !path.exists() {
            return Err(PresetError::Unknown(name_or_path.to_string()));
        }
        let text = std::fs::read_to_string(path).map_err(|source| PresetError::Read {
            path: name_or_path.to_string(),
            source,
        })?;
        Self::parse(&text, name_or_path)
    }

    /// Parses `text`; `origin` names it in errors (a path) and gives the default name.
    pub fn parse(text: &str, origin: &str) -> Result<Self, PresetError> {
        let line_of = |span: Option<std::ops::Range<usize>>| {
            span.map_or(1, |s| {
                text[..s.start.min(text.len())].lines().count().max(1)
            })
        };
        // Unknown keys are checked first so that the message can list the allowed ones, rather
        // than serde's "expected one of" with the Rust field names.
        let table: toml::Table = toml::from_str(text).map_err(|e| PresetError::Syntax {
            origin: origin.to_string(),
            line: line_of(e.span()),
            message: e.message().to_string(),
        })?;
        if let Some(key) = table.keys().find(|k| !KEYS.contains(&k.as_str())) {
            return Err(PresetError::UnknownKey {
                origin: origin.to_string(),
                key: key.clone(),
            });
        }
        let mut preset: Preset = toml::from_str(text).map_err(|e| PresetError::Invalid {
            origin: origin.to_string(),
            message: format!("{} (line {})", e.message(), line_of(e.span())),
        })?;
        if preset.name.is_empty() {
            preset.name = Path::new(origin)
                .file_stem()
                .map_or_else(|| origin.to_string(), |s| s.to_string_lossy().into_owned());
        }
        let invalid = |message: String| PresetError::Invalid {
            origin: origin.to_string(),
            message,
        };
        preset.config().map_err(|e| invalid(e.to_string()))?;
        preset.check_times().map_err(invalid)?;
        preset.check_view().map_err(invalid)?;
        if let Some(watch) = &preset.watch {
            check_watch(watch).map_err(invalid)?;
        }
        Ok(preset)
    }

    /// `t-end` and `stops` are times the explorer can pause at: finite, positive, the stops
    /// in order and before the end.
    fn check_times(&self) -> Result<(), String> {
        let positive = |t: f64| t > 0.0 && t.is_finite();
        if let Some(t) = self.t_end
            && !positive(t)
        {
            return Err(format!("t-end = {t} is not allowed; use a finite time > 0"));
        }
        if let Some(&t) = self.stops.iter().find(|&&t| !positive(t)) {
            return Err(format!("stops: {t} is not allowed; use finite times > 0"));
        }
        if let Some(w) = self.stops.windows(2).find(|w| w[0] >= w[1]) {
            return Err(format!(
                "stops: {} comes after {}; list the times in increasing order",
                w[1], w[0]
            ));
        }
        if let (Some(&last), Some(end)) = (self.stops.last(), self.t_end)
            && last >= end
        {
            return Err(format!(
                "stops: {last} is not before t-end = {end}; stops are the pauses on the way"
            ));
        }
        Ok(())
    }

    /// The view keys are those of their dimension and describe a picture.
    fn check_view(&self) -> Result<(), String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if let Some(c @ [x0, y0, x1, y1]) = self.crop {
            if self.dim == 3 {
                return Err("crop applies to 1D and 2D; in 3D use slab and camera".into());
            }
            if !(finite(&c) && x0 < x1 && y0 < y1) {
                return Err(format!(
                    "crop = [{x0}, {y0}, {x1}, {y1}] needs finite x0 < x1 and y0 < y1"
                ));
            }
        }
        if let Some(c @ [yaw, pitch, distance]) = self.camera {
            if self.dim != 3 {
                return Err("camera applies to 3D systems only; in 1D and 2D use crop".into());
            }
            if !(finite(&c) && (-90.0..=90.0).contains(&pitch) && distance > 0.0) {
                return Err(format!(
                    "camera = [{yaw}, {pitch}, {distance}] needs a finite yaw, a pitch from -90 \
                     to 90 degrees and a distance > 0"
                ));
            }
        }
        if let Some(PresetSlab { min, max, .. }) = self.slab {
            if self.dim != 3 {
                return Err("slab applies to 3D systems only".into());
            }
            if !(finite(&[min, max]) && min <= max) {
                return Err(format!("slab: min = {min} and max = {max} need min ≤ max"));
            }
        }
        Ok(())
    }

    /// The explorer's pauses: the stops, then the end.
    pub fn pauses(&self) -> Vec<f64> {
        self.stops.iter().copied().chain(self.t_end).collect()
    }

    /// The system of the preset; keys left out take the defaults.
    pub fn spec(&self) -> SystemSpec {
        let defaults = SystemSpec::default();
        SystemSpec {
            model: Some(self.model),
            dim: Some(self.dim),
            phi: Some(self.phi),
            n: self.n,
            box_len: self.box_len,
            e: self.e.unwrap_or(defaults.e),
            seed: self.seed.unwrap_or(defaults.seed),
            tc: self.tc.unwrap_or(defaults.tc),
            elastic_below: self.elastic_below.unwrap_or(defaults.elastic_below),
            velocities: self.velocities.unwrap_or(defaults.velocities),
        }
    }

    /// The validated system (errors name the flag, which is also the key).
    pub fn config(&self) -> anyhow::Result<SimConfig> {
        self.spec().to_config()
    }
}

/// A `watch` text is something to read: not blank, and short enough for the explorer's panel.
fn check_watch(text: &str) -> Result<(), String> {
    if text.trim().is_empty() {
        return Err("watch is empty; write what a student should look at, or leave it out".into());
    }
    let chars = text.chars().count();
    if chars > WATCH_MAX_CHARS {
        return Err(format!(
            "watch has {chars} characters; keep it to a few sentences, at most {WATCH_MAX_CHARS}"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_preset_is_valid() {
        for (name, _) in BUILTIN {
            let preset = Preset::load(name).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(preset.name, *name);
            assert!(!preset.description.is_empty());
        }
    }

    #[test]
    fn the_paper_systems_have_the_papers_parameters() {
        let fig1 = Preset::load("fig1").unwrap().config().unwrap();
        assert_eq!((fig1.model, fig1.dim, fig1.box_len), (Model::Bam, 2, 512.0));
        assert!((fig1.phi - 0.08).abs() < 1e-4);
        let fig10 = Preset::load("fig10").unwrap().config().unwrap();
        assert_eq!((fig10.model, fig10.dim, fig10.e), (Model::Ggm, 3, 0.8));
        assert_eq!(fig10.box_len, 120.0);
    }

    #[test]
    fn left_out_keys_take_the_flag_defaults() {
        let p = Preset::parse(
            "description = \"x\"\nmodel = \"ggm\"\ndim = 2\nphi = 0.3\nn = 100\n",
            "x.toml",
        )
        .unwrap();
        assert_eq!(p.name, "x");
        let c = p.config().unwrap();
        assert_eq!((c.e, c.seed), (0.8, 1));
        assert_eq!(c.guard, crate::sim::CollapseGuard::default());
    }

    #[test]
    fn an_unknown_key_is_named_with_the_allowed_ones() {
        let text =
            "description = \"x\"\nmodel = \"ggm\"\ndim = 2\nphi = 0.3\nn = 100\ncolour = 1\n";
        let message = Preset::parse(text, "my.toml").unwrap_err().to_string();
        assert!(message.contains("my.toml"), "{message}");
        assert!(message.contains("`colour`"), "{message}");
        assert!(message.contains("color-by"), "{message}");
        assert!(!message.contains('\n'), "one sentence: {message}");
    }

    #[test]
    fn bad_values_and_syntax_are_one_sentence_naming_the_file() {
        let cases = [
            "description = \"x\"\nmodel = \"gas\"\ndim = 2\nphi = 0.3\nn = 100\n",
            "description = \"x\"\nmodel = \"ggm\"\ndim = 2\nphi = 1.3\nn = 100\n",
            "description = \"x\"\nmodel = \"ggm\"\ndim = 2\nphi = 0.3\n",
            "description = \"x\"\nmodel = \n",
        ];
        for text in cases {
            let message = Preset::parse(text, "bad.toml").unwrap_err().to_string();
            assert!(message.contains("bad.toml"), "{message}");
            assert!(!message.contains('\n'), "one sentence: {message}");
        }
    }

    #[test]
    fn every_builtin_preset_says_what_to_watch_and_ends() {
        for (name, _) in BUILTIN {
            let preset = Preset::load(name).unwrap();
            let watch = preset.watch.as_deref().unwrap_or_default();
            let parts: Vec<&str> = watch.split(". ").collect();
            let sentences = 1 + parts
                .windows(2)
                .filter(|w| !w[0].ends_with("Fig") && !w[0].ends_with("Figs"))
                .count();
            assert!(
                (2..=4).contains(&sentences),
                "{name}: {sentences} sentences: {watch}"
            );
            assert!(preset.t_end.is_some(), "{name} has no t-end");
        }
    }

    #[test]
    fn stops_and_watch_are_read_and_checked() {
        let base = "description = \"x\"\nmodel = \"bam\"\ndim = 2\nphi = 0.1\nn = 100\n";
        let p = Preset::parse(
            &format!("{base}t-end = 1000\nstops = [10, 100]\nwatch = \"Look. Then look again.\"\n"),
            "mine.toml",
        )
        .unwrap();
        assert_eq!(p.pauses(), vec![10.0, 100.0, 1000.0]);
        assert_eq!(p.watch.as_deref(), Some("Look. Then look again."));
        let long = "a".repeat(WATCH_MAX_CHARS + 1);
        for (extra, says) in [
            ("watch = \"  \"", "watch is empty"),
            ("watch = 3", "invalid type"),
            (&format!("watch = \"{long}\"") as &str, "at most 800"),
            ("stops = [100, 10]", "increasing order"),
            ("stops = [-1]", "finite times > 0"),
            ("stops = 5", "invalid type"),
            ("t-end = 50\nstops = [100]", "not before t-end"),
            ("t-end = 0", "t-end = 0"),
        ] {
            let message = Preset::parse(&format!("{base}{extra}\n"), "mine.toml")
                .unwrap_err()
                .to_string();
            assert!(message.contains("mine.toml"), "{message}");
            assert!(message.contains(says), "{extra}: {message}");
            assert!(!message.contains('\n'), "one sentence: {message}");
        }
    }

    #[test]
    fn an_unknown_name_lists_the_builtin_ones() {
        let message = Preset::load("no-such-preset").unwrap_err().to_string();
        assert!(message.contains("fig1") && message.contains("clustering"));
    }
}
