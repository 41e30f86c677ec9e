//! The system form: its fields as typed, and their validation into a configuration.

use crate::run::system::SystemSpec;
use crate::sim::{Model, SimConfig, VelocityDistribution};

/// Which form field an error is about, to mark it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Field {
    Size,
    Phi,
    E,
    Tc,
    Seed,
}

/// The system form: text as typed, validated into a [`SimConfig`] on every change.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Form {
    pub(super) model: Model,
    pub(super) dim: usize,
    pub(super) by_box: bool,
    pub(super) size: String,
    pub(super) phi: String,
    pub(super) e: String,
    pub(super) tc: String,
    pub(super) seed: String,
    pub(super) velocities: VelocityDistribution,
}

pub(super) type Validated = Result<SimConfig, (String, Option<Field>)>;

impl Form {
    pub(super) fn from_config(c: &SimConfig, by_box: bool) -> Self {
        Self {
            model: c.model,
            dim: c.dim,
            by_box,
            size: if by_box {
                format!("{}", c.box_len)
            } else {
                c.n.to_string()
            },
            phi: format!("{}", round_sig(c.phi, 6)),
            e: format!("{}", if c.model == Model::Ggm { c.e } else { 0.8 }),
            tc: format!("{}", c.guard.tc),
            seed: c.seed.to_string(),
            velocities: c.velocities,
        }
    }

    /// The configuration, or the reason it is not one (the engine's own message) and the field.
    pub(super) fn validate(&self, elastic_below: f64) -> Validated {
        let number = |text: &str, name: &str, field| {
            text.trim()
                .parse::<f64>()
                .map_err(|_| (format!("{name}: `{text}` is not a number"), Some(field)))
        };
        let phi = number(&self.phi, "φ", Field::Phi)?;
        let e = number(&self.e, "e", Field::E)?;
        let tc = number(&self.tc, "tc", Field::Tc)?;
        let seed = self.seed.trim().parse::<u64>().map_err(|_| {
            (
                format!("seed: `{}` is not a whole number ≥ 0", self.seed),
                Some(Field::Seed),
            )
        })?;
        let (n, box_len) = if self.by_box {
            (None, Some(number(&self.size, "L", Field::Size)?))
        } else {
            let n = self.size.trim().parse::<usize>().map_err(|_| {
                (
                    format!("N: `{}` is not a whole number", self.size),
                    Some(Field::Size),
                )
            })?;
            (Some(n), None)
        };
        let spec = SystemSpec {
            model: Some(self.model),
            dim: Some(self.dim),
            phi: Some(phi),
            n,
            box_len,
            e,
            seed,
            tc,
            elastic_below,
            velocities: self.velocities,
        };
        spec.to_config().map_err(|err| {
            let message = err.to_string();
            let field = [
                ("--phi", Field::Phi),
                ("--n ", Field::Size),
                ("--box", Field::Size),
                ("--e ", Field::E),
                ("--tc", Field::Tc),
            ]
            .into_iter()
            .find(|(flag, _)| message.contains(flag))
            .map(|(_, f)| f);
            (message, field)
        })
    }
}

pub(super) fn round_sig(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}
