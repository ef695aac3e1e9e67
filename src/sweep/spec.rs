//! The sweep file (`sweeps/*.toml`): a base scenario, perturbations of its keys, how many
//! variants, a seed, and what counts as a pass.
//!
//! ```toml
//! name = "fig08_robustness"
//! base = "../scenarios/fig08_friction.toml"   # relative to the sweep file
//! count = 1000
//! seed = 2026
//!
//! [[perturbation]]
//! key = "workpiece.origin_mm[0]"
//! offset = { uniform = [-2.0, 2.0] }          # or set = …, scale = …
//!
//! [[perturbation]]
//! key = "tool.calibrated_radius_mm"           # believed, apart from the true radius
//! relative_to = "tool.radius_mm"              # offset and scale apply to this key's value
//! offset = { normal = { mean = 0.0, sd = 0.025 } }
//!
//! [pass]
//! completed = true
//! max_contact_losses = 0
//! max_force_rms_n = 0.1
//! max_path_away_mm = 0.05
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::scenario::ScenarioError;

/// A sweep file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Short name (a safe file name, like a scenario's).
    pub name: String,
    /// The base scenario, relative to the sweep file's folder.
    pub base: PathBuf,
    /// How many variants, 1 to [`MAX_VARIANTS`].
    pub count: usize,
    /// Seed of every draw; each variant's draws depend on it and on the variant's index only.
    #[serde(default)]
    pub seed: u64,
    /// Keys set on the base scenario before any draw, in the key's own unit (e.g.
    /// `"controller.stiffness" = "estimated"`): the same variants on another setting.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub set: BTreeMap<String, toml::Value>,
    /// The perturbed keys.
    #[serde(default, rename = "perturbation")]
    pub perturbations: Vec<Perturbation>,
    /// What counts as a pass.
    #[serde(default)]
    pub pass: PassCriterion,
    /// Each variant qualifies its probe first (`scorbot-sim qualify` on its own rig, the
    /// base scenario's `[qualification]` gauge) and believes what it found: the qualified
    /// radius and stiffness replace `tool.calibrated_radius_mm` and
    /// `plant.calibrated_stiffness_n_per_mm`. Default false.
    #[serde(default)]
    pub qualify: bool,
}

/// The most variants a sweep may have.
pub const MAX_VARIANTS: usize = 100_000;

/// One perturbed scenario key: exactly one of `set`, `offset`, `scale`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Perturbation {
    /// The scenario key, dotted, with `[i]` for an array element: `plant.friction`,
    /// `workpiece.origin_mm[1]`, in the key's own unit.
    pub key: String,
    /// The key whose base value `offset` and `scale` apply to (default: `key` itself), for a
    /// believed value perturbed around a true one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_to: Option<String>,
    /// The drawn value replaces the base value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub set: Option<Distribution>,
    /// The drawn value is added to the base value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<Distribution>,
    /// The base value is multiplied by the drawn value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<Distribution>,
}

/// How a perturbation's value is drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum Distribution {
    /// Uniform on `[low, high]`.
    Uniform([f64; 2]),
    /// Gaussian.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (≥ 0).
        sd: f64,
    },
    /// One of these, drawn with equal chance.
    Values(Vec<f64>),
    /// `steps` evenly spaced values from `from` to `to`; the variants go through every
    /// combination of the sweep's grids in turn (variant i takes combination i mod their
    /// number).
    Grid {
        /// First value.
        from: f64,
        /// Last value.
        to: f64,
        /// How many values (≥ 2).
        steps: usize,
    },
}

/// How a drawn value applies to the base value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Apply {
    /// Replaces it.
    Set,
    /// Is added to it.
    Offset,
    /// Multiplies it.
    Scale,
}

impl Apply {
    /// The perturbation's key that gives this rule: `set`, `offset` or `scale`.
    pub fn key(self) -> &'static str {
        match self {
            Self::Set => "set",
            Self::Offset => "offset",
            Self::Scale => "scale",
        }
    }
}

impl Perturbation {
    /// How it applies and its distribution, or `None` unless exactly one is given.
    pub fn rule(&self) -> Option<(Apply, &Distribution)> {
        match (&self.set, &self.offset, &self.scale) {
            (Some(d), None, None) => Some((Apply::Set, d)),
            (None, Some(d), None) => Some((Apply::Offset, d)),
            (None, None, Some(d)) => Some((Apply::Scale, d)),
            _ => None,
        }
    }
}

/// `[pass]`: a variant passes when every given bound holds. Unset bounds are not checked.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PassCriterion {
    /// The run must complete (close its loop or finish its travel). Default true.
    pub completed: bool,
    /// At most this many contact losses. Default 0.
    pub max_contact_losses: Option<usize>,
    /// Force RMS error over the loop at most this, N.
    pub max_force_rms_n: Option<f64>,
    /// Largest force error |e| over the loop at most this, N.
    pub max_force_max_error_n: Option<f64>,
    /// Path error away from sharp corners at most this, mm.
    pub max_path_away_mm: Option<f64>,
    /// True normal-force RMS error at most this, N.
    pub max_true_normal_rms_n: Option<f64>,
}

impl Default for PassCriterion {
    fn default() -> Self {
        Self {
            completed: true,
            max_contact_losses: Some(0),
            max_force_rms_n: None,
            max_force_max_error_n: None,
            max_path_away_mm: None,
            max_true_normal_rms_n: None,
        }
    }
}

impl PassCriterion {
    /// Checks every bound is a finite number ≥ 0; the error names the bound's key.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let bounds = [
            ("max_force_rms_n", self.max_force_rms_n),
            ("max_force_max_error_n", self.max_force_max_error_n),
            ("max_path_away_mm", self.max_path_away_mm),
            ("max_true_normal_rms_n", self.max_true_normal_rms_n),
        ];
        for (key, bound) in bounds {
            if let Some(value) = bound
                && !(value.is_finite() && value >= 0.0)
            {
                return Err((key, format!("{value} must be a finite number >= 0")));
            }
        }
        Ok(())
    }
}

impl SweepSpec {
    /// Reads and checks a sweep file; errors name the file and the key, as a scenario's do.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let spec: Self = crate::scenario::read_toml(path)?;
        spec.validate(path)?;
        Ok(spec)
    }

    /// The base scenario's path.
    pub fn base_path(&self, sweep_path: &Path) -> PathBuf {
        sweep_path
            .parent()
            .unwrap_or(Path::new(""))
            .join(&self.base)
    }

    fn validate(&self, path: &Path) -> Result<(), ScenarioError> {
        let invalid = |key: String, message: String| ScenarioError::Invalid {
            path: path.to_owned(),
            key,
            message,
        };
        if !(1..=MAX_VARIANTS).contains(&self.count) {
            return Err(invalid(
                "count".into(),
                format!("{} must be between 1 and {MAX_VARIANTS}", self.count),
            ));
        }
        crate::scenario::check_name(&self.name)
            .map_err(|message| invalid("name".into(), message))?;
        for (i, p) in self.perturbations.iter().enumerate() {
            let at = |field: &str| format!("perturbation[{i}].{field}");
            let Some((apply, distribution)) = p.rule() else {
                return Err(invalid(
                    at("set"),
                    "give exactly one of set, offset and scale".into(),
                ));
            };
            distribution
                .validate()
                .map_err(|message| invalid(at(apply.key()), message))?;
        }
        self.pass
            .validate()
            .map_err(|(key, message)| invalid(format!("pass.{key}"), message))?;
        Ok(())
    }
}

impl Distribution {
    fn validate(&self) -> Result<(), String> {
        let finite = |v: f64| v.is_finite();
        match self {
            Self::Uniform([low, high]) if finite(*low) && finite(*high) && low <= high => Ok(()),
            Self::Uniform(bounds) => Err(format!(
                "uniform = {bounds:?} must be two finite numbers, low <= high"
            )),
            Self::Normal { mean, sd } if finite(*mean) && finite(*sd) && *sd >= 0.0 => Ok(()),
            Self::Normal { .. } => Err("normal needs a finite mean and a finite sd >= 0".into()),
            Self::Values(values) if !values.is_empty() && values.iter().all(|v| finite(*v)) => {
                Ok(())
            }
            Self::Values(_) => Err("values must be a non-empty list of finite numbers".into()),
            Self::Grid { from, to, steps }
                if finite(*from) && finite(*to) && (2..=MAX_VARIANTS).contains(steps) =>
            {
                Ok(())
            }
            Self::Grid { .. } => Err(format!(
                "grid needs finite from and to and 2 to {MAX_VARIANTS} steps"
            )),
        }
    }
}
