//! The identification file (`identifications/*.toml`): the cell's scenario (its geometry and
//! the nominal beliefs the fit starts from), the traces recorded on the cell to fit on and to
//! judge the fit on, the scenario keys to fit with their bounds, and the optimiser's seed and
//! budget.
//!
//! ```toml
//! name = "fig08_cell"
//! scenario = "../scenarios/fig08_path.toml"
//! training = ["traces/run1.csv"]          # relative to this file's folder
//! held_out = ["traces/run2.csv"]
//! seed = 1
//! generations = 0                         # CMA-ES generations first (default 0: none)
//! # population = 10                      # default 4 + ⌊3 ln n⌋ for n searched keys
//! # step = 0.25                           # first step, a fraction of each bound's width
//! # refinements = 8                       # Levenberg–Marquardt iterations after CMA-ES
//!
//! [[parameter]]
//! key = "plant.stiffness_n_per_mm"
//! bounds = [2.0, 10.0]
//! scale = "log"                           # or "linear" (default)
//! ```
//!
//! A parameter is any numeric key of the cell (`plant.*`, `sensor.*`, `drive.*`, `tool.*`,
//! `workpiece.*`) that has a range, in its own unit, with bounds inside that range. Two keys
//! are found their own way ([`Role`]): the command latency is started from a
//! cross-correlation, and the force noise is estimated from the residuals by maximum
//! likelihood.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::scenario::{Scenario, ScenarioError, keys, range_of};
use crate::tune::spec::{Parameter, check_parameters, check_search};

/// The scenario key of the command latency.
pub const COMMAND_DELAY_KEY: &str = "drive.command_delay_ms";
/// The scenario key of the force noise.
pub const FORCE_NOISE_KEY: &str = "sensor.force_noise_n";

/// The key prefixes of the cell: what an open-loop replay of the trace's commands depends on.
const CELL_TABLES: [&str; 5] = ["plant.", "sensor.", "drive.", "tool.", "workpiece."];

/// Keys that are beliefs the controller holds, not properties of the cell.
const BELIEFS: [&str; 3] = [
    "plant.calibrated_stiffness_n_per_mm",
    "plant.calibrated_stiffness_std_error_n_per_mm",
    "tool.calibrated_radius_mm",
];

/// Random keys: what one recorded realisation cannot give back through a deterministic fit.
const RANDOM: [&str; 3] = [
    "drive.command_jitter_ms",
    "drive.sensor_jitter_ms",
    "sensor.torque_noise_n_m",
];

/// An identification file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentificationSpec {
    /// Short name (a safe file name, like a scenario's).
    pub name: String,
    /// The cell's scenario, relative to this file's folder: its geometry, its law and the
    /// beliefs the fit starts from.
    pub scenario: PathBuf,
    /// The traces fitted on (`trace.csv` columns with the commands), relative to this file's
    /// folder; every run of each.
    pub training: Vec<PathBuf>,
    /// The traces the fit is judged on and never fitted on.
    #[serde(default)]
    pub held_out: Vec<PathBuf>,
    /// Seed of the optimiser's draws: the same file, traces and seed give the same fit.
    #[serde(default)]
    pub seed: u64,
    /// CMA-ES generations at most before Levenberg–Marquardt, 0 to
    /// [`MAX_GENERATIONS`](crate::tune::spec::MAX_GENERATIONS). Default 0: Levenberg–Marquardt
    /// from the start alone, which on the shipped cell fits as well in half the time.
    #[serde(default = "default_generations")]
    pub generations: usize,
    /// Candidates a generation, 2 to [`MAX_POPULATION`]; default 4 + ⌊3 ln n⌋.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub population: Option<usize>,
    /// The first search step, a fraction of each searched bound's width, in (0, 1]. Default
    /// 0.25.
    #[serde(default = "default_step")]
    pub step: f64,
    /// Levenberg–Marquardt iterations from the best CMA-ES candidate, 0 to
    /// [`MAX_REFINEMENTS`]. Default 8.
    #[serde(default = "default_refinements")]
    pub refinements: usize,
    /// The keys fitted.
    #[serde(rename = "parameter")]
    pub parameters: Vec<Parameter>,
}

fn default_generations() -> usize {
    0
}

fn default_step() -> f64 {
    0.25
}

fn default_refinements() -> usize {
    8
}

/// The most Levenberg–Marquardt iterations a fit may run.
pub const MAX_REFINEMENTS: usize = 100;

/// How a fitted key is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Searched: CMA-ES, then Levenberg–Marquardt, over the discrepancy.
    Searched,
    /// The command latency: searched within one control period of the cross-correlation's
    /// estimate.
    Delay,
    /// The force noise σ: the maximum-likelihood value of the residuals at the fit, the
    /// sensor's quantisation accounted for.
    Noise,
}

impl IdentificationSpec {
    /// Reads and checks an identification file; errors name the file and the key.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let spec: Self = crate::scenario::read_toml(path)?;
        spec.validate(path)?;
        Ok(spec)
    }

    /// A file the identification names, from the identification file's folder.
    pub fn resolve(path: &Path, file: &Path) -> PathBuf {
        path.parent().unwrap_or(Path::new("")).join(file)
    }

    /// Each parameter's role, once checked against `scenario`: the key exists there with a
    /// number, belongs to the cell, has a range, and the bounds lie inside it.
    pub fn roles(&self, path: &Path, scenario: &Scenario) -> Result<Vec<Role>, ScenarioError> {
        let doc = scenario.document();
        self.parameters
            .iter()
            .enumerate()
            .map(|(i, p)| {
                role(&doc, p).map_err(|(field, message)| ScenarioError::Invalid {
                    path: path.to_owned(),
                    key: format!("parameter[{i}].{field}"),
                    message,
                })
            })
            .collect()
    }

    fn validate(&self, path: &Path) -> Result<(), ScenarioError> {
        let invalid = |key: &str, message: String| ScenarioError::Invalid {
            path: path.to_owned(),
            key: key.to_owned(),
            message,
        };
        crate::scenario::check_name(&self.name).map_err(|message| invalid("name", message))?;
        check_search(0, self.generations, self.population, self.step)
            .map_err(|(key, message)| invalid(key, message))?;
        if self.refinements > MAX_REFINEMENTS {
            return Err(invalid(
                "refinements",
                format!("{} must be at most {MAX_REFINEMENTS}", self.refinements),
            ));
        }
        if self.training.is_empty() {
            return Err(invalid(
                "training",
                "must name at least one trace".to_owned(),
            ));
        }
        for (i, held) in self.held_out.iter().enumerate() {
            if self.training.contains(held) {
                return Err(invalid(
                    &format!("held_out[{i}]"),
                    format!(
                        "{} is also in training: a held-out trace judges a fit it did not make",
                        held.display()
                    ),
                ));
            }
        }
        check_parameters(&self.parameters).map_err(|(key, message)| invalid(&key, message))
    }
}

/// The role of `parameter` in the scenario document `doc`, or the field to blame and why not.
fn role(doc: &toml::Value, parameter: &Parameter) -> Result<Role, (&'static str, String)> {
    let key = parameter.key.as_str();
    if !CELL_TABLES.iter().any(|table| key.starts_with(table)) {
        return Err((
            "key",
            format!(
                "`{key}` is not a key of the cell: the replay runs the traces' own commands, so \
                 only plant, sensor, drive, tool and workpiece keys change what it measures"
            ),
        ));
    }
    if BELIEFS.contains(&key) {
        return Err((
            "key",
            format!("`{key}` is a belief the controller holds, not a property of the cell"),
        ));
    }
    if RANDOM.contains(&key) {
        return Err((
            "key",
            format!(
                "`{key}` is random or unmeasured by a trace: identify fits the cell's \
                 deterministic keys and the force noise ({FORCE_NOISE_KEY})"
            ),
        ));
    }
    let range = range_of(key).ok_or_else(|| {
        (
            "key",
            format!("`{key}` is not a numeric scenario key with a range (docs/scenarios.md)"),
        )
    })?;
    match keys::get(doc, key) {
        Some(toml::Value::Float(_)) => {}
        Some(toml::Value::Integer(_)) => {
            return Err((
                "key",
                format!("`{key}` is a whole count: identify fits continuous values"),
            ));
        }
        // A key the scenario leaves to its default (a latency, say) is set by the fit.
        None if !key.contains('[') => {}
        _ => {
            return Err((
                "key",
                format!(
                    "`{key}`: the scenario does not set this element; give the whole array \
                     there for the fit to start from"
                ),
            ));
        }
    }
    let [low, high] = parameter.bounds;
    if low < range.min || high > range.max {
        return Err((
            "bounds",
            format!(
                "{:?} must lie within `{key}`'s range {}",
                parameter.bounds,
                range.describe()
            ),
        ));
    }
    Ok(match key {
        COMMAND_DELAY_KEY => Role::Delay,
        FORCE_NOISE_KEY => Role::Noise,
        _ => Role::Searched,
    })
}
