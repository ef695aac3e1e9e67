//! The tuning file (`tunings/*.toml`): a law, its parameters with bounds, the scenarios it is
//! trained on and the ones it is judged on, an objective, constraints, and the optimiser's
//! seed and budget.
//!
//! ```toml
//! name = "pi_fig08_30"
//! law = "pi"
//! seed = 2026
//! generations = 12
//! population = 8                      # candidates a generation (default 4 + ⌊3 ln n⌋)
//! step = 0.25                         # first search step, a fraction of each bound's width
//! training = ["../scenarios/fig08_path.toml",
//!             { scenario = "../scenarios/fig08_path.toml", name = "fig08_path_cw",
//!               set = { "controller.direction" = "clockwise" } }]
//! held_out = ["../scenarios/user_contour_example.toml"]
//!
//! [set]                               # on every scenario, trained and held out
//! "controller.feed.max_speed_mm_s" = 30.0
//!
//! [[parameter]]
//! key = "controller.pi.kp_mm_s_per_n"
//! bounds = [1.0, 30.0]
//! scale = "log"                       # or "linear" (default)
//! # start = 6.0                       # default: the first training scenario's value, else
//!                                     # the middle of the bounds
//! [objective]
//! minimise = "sim_time_s"             # any figure a sweep reports
//! over = "mean"                       # or "max": across the training scenarios
//!
//! [constraints]                       # a sweep's [pass], on every training scenario
//! max_force_rms_n = 0.1
//! max_force_max_error_n = 2.0
//! max_path_away_mm = 0.02
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::scenario::{LawKind, ScenarioError};
use crate::sweep::{PassCriterion, VariantMetrics};

/// A tuning file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuningSpec {
    /// Short name (a safe file name, like a scenario's).
    pub name: String,
    /// The law tuned: `controller.law` on every scenario.
    pub law: LawKind,
    /// Seed of the optimiser's draws: the same file and seed give the same candidates, the
    /// same runs and the same result.
    #[serde(default)]
    pub seed: u64,
    /// How many generations at most, 1 to [`MAX_GENERATIONS`]; the search stops sooner when
    /// it has converged.
    pub generations: usize,
    /// Candidates a generation, 2 to [`MAX_POPULATION`]; default CMA-ES's 4 + ⌊3 ln n⌋ for n
    /// parameters.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub population: Option<usize>,
    /// The first search step, as a fraction of each parameter's width between its bounds
    /// (in its scale), in (0, 1]. Default 0.25.
    #[serde(default = "default_step")]
    pub step: f64,
    /// The scenarios the candidates are scored on.
    pub training: Vec<ScenarioEntry>,
    /// The scenarios the tuned parameters are judged on and never trained on.
    #[serde(default)]
    pub held_out: Vec<ScenarioEntry>,
    /// Keys set on every scenario, trained and held out, in the key's own unit: the
    /// operating point the law is tuned for (the feed, say).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub set: BTreeMap<String, toml::Value>,
    /// The parameters searched.
    #[serde(rename = "parameter")]
    pub parameters: Vec<Parameter>,
    /// What is minimised.
    pub objective: Objective,
    /// What every training scenario's run must keep within (a sweep's `[pass]`).
    #[serde(default)]
    pub constraints: PassCriterion,
}

fn default_step() -> f64 {
    0.25
}

/// The most generations a tuning may run.
pub const MAX_GENERATIONS: usize = 1000;
/// The most candidates a generation may hold.
pub const MAX_POPULATION: usize = 1000;

/// A scenario of the training or held-out set: a file, or a file with keys changed and a
/// name of its own (the same part run the other way round, say).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ScenarioEntry {
    /// The scenario file, relative to the tuning file's folder.
    File(PathBuf),
    /// A scenario file with changes.
    Changed(ChangedScenario),
}

/// A scenario file with keys changed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChangedScenario {
    /// The scenario file, relative to the tuning file's folder.
    pub scenario: PathBuf,
    /// Its name in the tuning (default the scenario's own).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Keys set on it, in the key's own unit.
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
}

impl ScenarioEntry {
    /// The scenario file, relative to the tuning file's folder.
    pub fn file(&self) -> &Path {
        match self {
            Self::File(path) => path,
            Self::Changed(changed) => &changed.scenario,
        }
    }

    /// The name given to it, if any.
    pub fn name(&self) -> Option<&str> {
        match self {
            Self::File(_) => None,
            Self::Changed(changed) => changed.name.as_deref(),
        }
    }

    /// The keys it changes.
    pub fn changes(&self) -> Vec<(String, toml::Value)> {
        match self {
            Self::File(_) => Vec::new(),
            Self::Changed(changed) => changed
                .set
                .iter()
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect(),
        }
    }
}

/// One searched parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    /// The scenario key, dotted, with `[i]` for an array element, in the key's own unit.
    pub key: String,
    /// The lowest and highest value searched.
    pub bounds: [f64; 2],
    /// How the search moves between the bounds.
    #[serde(default)]
    pub scale: Scale,
    /// Where the search starts (default: the first training scenario's value, else the
    /// middle of the bounds in the parameter's scale).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<f64>,
}

/// How the search moves between a parameter's bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// Evenly in the value.
    #[default]
    Linear,
    /// Evenly in its logarithm (a gain spanning decades); the bounds must be > 0.
    Log,
}

/// What the tuning minimises.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Objective {
    /// The figure, as a sweep reports it (`sim_time_s`, `force_rms_error_n`, …).
    pub minimise: String,
    /// How the training scenarios' figures combine.
    #[serde(default)]
    pub over: Aggregate,
}

/// How the training scenarios' figures combine into one objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Aggregate {
    /// Their mean.
    #[default]
    Mean,
    /// The worst of them.
    Max,
}

impl TuningSpec {
    /// Reads and checks a tuning file; errors name the file and the key, as a scenario's do.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let spec: Self = crate::scenario::read_toml(path)?;
        spec.validate(path)?;
        Ok(spec)
    }

    /// A scenario file of the tuning, from the tuning file's folder.
    pub fn resolve(&self, tuning_path: &Path, file: &Path) -> PathBuf {
        tuning_path.parent().unwrap_or(Path::new("")).join(file)
    }

    fn validate(&self, path: &Path) -> Result<(), ScenarioError> {
        let invalid = |key: &str, message: String| ScenarioError::Invalid {
            path: path.to_owned(),
            key: key.to_owned(),
            message,
        };
        crate::scenario::check_name(&self.name).map_err(|message| invalid("name", message))?;
        check_search(1, self.generations, self.population, self.step)
            .map_err(|(key, message)| invalid(key, message))?;
        if self.training.is_empty() {
            return Err(invalid(
                "training",
                "must name at least one scenario".to_owned(),
            ));
        }
        for (i, entry) in self.training.iter().chain(&self.held_out).enumerate() {
            let (list, at) = if i < self.training.len() {
                ("training", i)
            } else {
                ("held_out", i - self.training.len())
            };
            if let Some(name) = entry.name() {
                crate::scenario::check_name(name)
                    .map_err(|message| invalid(&format!("{list}[{at}].name"), message))?;
            }
        }
        for (i, held) in self.held_out.iter().enumerate() {
            if self.training.contains(held) {
                return Err(invalid(
                    &format!("held_out[{i}]"),
                    format!(
                        "{} is also in training: a held-out scenario judges parameters it was not tuned on",
                        held.file().display()
                    ),
                ));
            }
        }
        check_parameters(&self.parameters).map_err(|(key, message)| invalid(&key, message))?;
        let figures = VariantMetrics::figure_names();
        if !figures.contains(&self.objective.minimise.as_str()) {
            return Err(invalid(
                "objective.minimise",
                format!(
                    "`{}` is not a figure; one of {}",
                    self.objective.minimise,
                    figures.join(", ")
                ),
            ));
        }
        self.constraints
            .validate()
            .map_err(|(key, message)| invalid(&format!("constraints.{key}"), message))
    }
}

/// Checks a CMA-ES budget: `generations` from `fewest` to [`MAX_GENERATIONS`], a
/// `population` from 2 to [`MAX_POPULATION`], a first `step` in (0, 1]. An error is the key
/// to blame and why.
pub fn check_search(
    fewest: usize,
    generations: usize,
    population: Option<usize>,
    step: f64,
) -> Result<(), (&'static str, String)> {
    if !(fewest..=MAX_GENERATIONS).contains(&generations) {
        return Err((
            "generations",
            format!("{generations} must be between {fewest} and {MAX_GENERATIONS}"),
        ));
    }
    if let Some(population) = population
        && !(2..=MAX_POPULATION).contains(&population)
    {
        return Err((
            "population",
            format!("{population} must be between 2 and {MAX_POPULATION}"),
        ));
    }
    if !(step.is_finite() && step > 0.0 && step <= 1.0) {
        return Err(("step", format!("{step} must be in (0, 1]")));
    }
    Ok(())
}

/// Checks a file's `[[parameter]]` list: at least one, no key twice, bounds two finite
/// numbers low < high (> 0 on a log scale), a start within them. An error is the field to
/// blame (`parameter[1].bounds`) and why.
pub fn check_parameters(parameters: &[Parameter]) -> Result<(), (String, String)> {
    if parameters.is_empty() {
        return Err((
            "parameter".to_owned(),
            "give at least one [[parameter]]".to_owned(),
        ));
    }
    for (i, p) in parameters.iter().enumerate() {
        let at = |field: &str| format!("parameter[{i}].{field}");
        if parameters[..i].iter().any(|q| q.key == p.key) {
            return Err((at("key"), format!("`{}` is given twice", p.key)));
        }
        let [low, high] = p.bounds;
        if !(low.is_finite() && high.is_finite() && low < high) {
            return Err((
                at("bounds"),
                format!("{:?} must be two finite numbers, low < high", p.bounds),
            ));
        }
        if p.scale == Scale::Log && low <= 0.0 {
            return Err((
                at("bounds"),
                format!("{:?}: a log scale needs bounds > 0", p.bounds),
            ));
        }
        if let Some(start) = p.start
            && !(low..=high).contains(&start)
        {
            return Err((
                at("start"),
                format!("{start} must lie within the bounds {:?}", p.bounds),
            ));
        }
    }
    Ok(())
}
