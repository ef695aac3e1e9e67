//! Running one variant and keeping its outcome: `results/<index>.json`, written under a
//! temporary name and renamed whole, so a task killed half-way and restarted (both Slurm and
//! HyperQueue restart tasks lost with a node) loses nothing and duplicates nothing, and a
//! variant already done is skipped.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::plan::{MANIFEST, SWEEP, Variant, scenario_file};
use super::spec::{PassCriterion, SweepSpec};
use crate::controller::StopReason;
use crate::lockstep;
use crate::output::{self, OutputError};
use crate::qualify;
use crate::replay::{ControllerOrigin, ControllerSource, LawRun, run_first};
use crate::runner::RunEnd;
use crate::scenario::{Scenario, ScenarioError};

/// The figures of one variant's run that a sweep reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VariantMetrics {
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Force RMS error over the loop, N.
    #[serde(alias = "force_rms_n")]
    pub force_rms_error_n: f64,
    /// Largest force error |e| over the loop, N.
    #[serde(alias = "force_max_n")]
    pub force_max_error_n: f64,
    /// Compensated path RMS error away from sharp corners, mm.
    pub path_away_rms_mm: f64,
    /// Largest path error away from sharp corners, mm.
    pub path_away_max_mm: f64,
    /// Largest path error anywhere, mm.
    pub path_max_mm: f64,
    /// Contact losses.
    pub contact_losses: usize,
    /// True normal-force RMS error, N.
    pub true_normal_rms_n: f64,
    /// Normal angle RMS error, degrees.
    pub normal_angle_rms_deg: f64,
    /// Wall-clock time of the run, s.
    pub wall_time_s: f64,
}

impl VariantMetrics {
    /// The figures' names, in the order the report lists them.
    pub fn figure_names() -> [&'static str; 8] {
        [
            "force_rms_error_n",
            "force_max_error_n",
            "path_away_rms_mm",
            "path_away_max_mm",
            "path_max_mm",
            "true_normal_rms_n",
            "normal_angle_rms_deg",
            "sim_time_s",
        ]
    }

    /// The value of the figure `name`, if there is one by that name.
    pub fn figure(&self, name: &str) -> Option<f64> {
        self.named()
            .into_iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| v)
    }

    /// The names and values of the figures, in the order the report lists them.
    pub fn named(&self) -> [(&'static str, f64); 8] {
        let values = [
            self.force_rms_error_n,
            self.force_max_error_n,
            self.path_away_rms_mm,
            self.path_away_max_mm,
            self.path_max_mm,
            self.true_normal_rms_n,
            self.normal_angle_rms_deg,
            self.sim_time_s,
        ];
        let names = Self::figure_names();
        std::array::from_fn(|i| (names[i], values[i]))
    }

    fn of(run: &LawRun) -> Self {
        let m = &run.metrics;
        Self {
            sim_time_s: m.sim_time_s,
            force_rms_error_n: m.force.rms_error_n,
            force_max_error_n: m.force.max_abs_error_n,
            path_away_rms_mm: m.path.rms_error_away_from_sharp_corners_mm,
            path_away_max_mm: m.path.max_error_away_from_sharp_corners_mm,
            path_max_mm: m.path.max_error_mm,
            contact_losses: m.contact_loss.count,
            true_normal_rms_n: m
                .true_force
                .as_ref()
                .map_or(f64::NAN, |t| t.normal_rms_error_n),
            normal_angle_rms_deg: m
                .normal
                .as_ref()
                .map_or(f64::NAN, |n| n.angle_error_rms_deg),
            wall_time_s: run.wall_time_s(),
        }
    }
}

/// What became of one variant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VariantResult {
    /// The variant's index.
    pub index: usize,
    /// Whether the run completed (loop closed or travel done).
    pub completed: bool,
    /// Why it did not, if it did not.
    pub stop_reason: Option<String>,
    /// Whether it met the sweep's pass criterion.
    pub pass: bool,
    /// Which bounds it broke.
    pub failures: Vec<String>,
    /// Its figures (absent when the run could not be made at all).
    pub metrics: Option<VariantMetrics>,
    /// Why the run could not be made (a plant error, a controller that could not be made or
    /// failed the rig), if it could not.
    pub error: Option<String>,
    /// The controller that made the run: the name it gave itself (the scenario's law, such as
    /// `fuzzy`), or its source's ([`ControllerOrigin::name`], a Python factory's); absent
    /// when no controller was made, and in results written before it was recorded.
    #[serde(default)]
    pub controller: Option<String>,
    /// How to replay the variant with that controller when `run FILE` would not (a Python
    /// factory's): a command, `{scenario}` standing for the variant's scenario file.
    #[serde(default)]
    pub replay_with: Option<String>,
}

impl VariantResult {
    /// A variant whose run could not be made, for `error`, by a controller from `origin`.
    fn could_not_run(index: usize, error: String, origin: Option<ControllerOrigin>) -> Self {
        let (controller, replay_with) = named(origin, None);
        Self {
            index,
            completed: false,
            stop_reason: None,
            pass: false,
            failures: vec!["the run could not be made".to_owned()],
            metrics: None,
            error: Some(error),
            controller,
            replay_with,
        }
    }
}

/// A result's controller name and replay command: `origin`'s when there is one, else the
/// name the controller of `run` gave itself.
fn named(
    origin: Option<ControllerOrigin>,
    run: Option<&LawRun>,
) -> (Option<String>, Option<String>) {
    match origin {
        Some(origin) => (Some(origin.name), Some(origin.replay)),
        None => (run.map(|run| run.law.clone()), None),
    }
}

/// Why `run-one` could not do its work.
#[derive(Debug, thiserror::Error)]
pub enum OutcomeError {
    /// The sweep folder is not a planned sweep, or a variant is bad input.
    #[error(transparent)]
    Input(#[from] ScenarioError),
    /// No such variant.
    #[error("{}: the sweep has {count} variants, there is no index {index}", dir.display())]
    NoSuchIndex {
        /// The sweep folder.
        dir: PathBuf,
        /// The index asked for.
        index: usize,
        /// How many variants there are.
        count: usize,
    },
    /// The result could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The operator stopped the run (Ctrl-C): no result is kept, so the variant runs again.
    #[error("{}: variant {index} was interrupted by the operator; no result kept", dir.display())]
    Interrupted {
        /// The sweep folder.
        dir: PathBuf,
        /// The variant interrupted.
        index: usize,
    },
}

/// A planned sweep folder: the sweep and its variants.
#[derive(Debug, Clone)]
pub struct SweepDir {
    /// The folder.
    pub dir: PathBuf,
    /// The sweep as planned.
    pub sweep: SweepSpec,
    /// Its variants, by index.
    pub variants: Vec<Variant>,
}

impl SweepDir {
    /// Reads a planned sweep folder without its manifest: enough for [`SweepDir::run_one`],
    /// which reads only its own variant's scenario file (a cluster task then costs the same
    /// whatever the sweep's size).
    pub fn open_for_one(dir: &Path) -> Result<Self, ScenarioError> {
        let path = dir.join(SWEEP);
        let text = std::fs::read_to_string(&path).map_err(|source| ScenarioError::Read {
            path: path.clone(),
            source,
        })?;
        let sweep = serde_json::from_str(&text).map_err(|e| ScenarioError::Invalid {
            path,
            key: format!("line {}", e.line()),
            message: e.to_string(),
        })?;
        Ok(Self {
            dir: dir.to_owned(),
            sweep,
            variants: Vec::new(),
        })
    }

    /// Reads a planned sweep folder, manifest included; errors name the file and line.
    pub fn open(dir: &Path) -> Result<Self, ScenarioError> {
        let planned = Self::open_for_one(dir)?;
        let manifest_path = dir.join(MANIFEST);
        let manifest =
            std::fs::read_to_string(&manifest_path).map_err(|source| ScenarioError::Read {
                path: manifest_path.clone(),
                source,
            })?;
        let bad = |line: usize, message: String| ScenarioError::Invalid {
            path: manifest_path.clone(),
            key: format!("line {line}"),
            message,
        };
        let variants = manifest
            .lines()
            .enumerate()
            .map(|(i, line)| {
                serde_json::from_str::<Variant>(line).map_err(|e| bad(i + 1, e.to_string()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        if let Some((i, v)) = variants.iter().enumerate().find(|(i, v)| v.index != *i) {
            return Err(bad(i + 1, format!("holds index {}, expected {i}", v.index)));
        }
        if variants.len() != planned.sweep.count {
            return Err(bad(
                variants.len() + 1,
                format!(
                    "the manifest ends after {} variants; the sweep planned {} (plan it again)",
                    variants.len(),
                    planned.sweep.count
                ),
            ));
        }
        Ok(Self {
            variants,
            ..planned
        })
    }

    /// Where variant `index`'s result goes.
    pub fn result_path(&self, index: usize) -> PathBuf {
        self.dir.join("results").join(format!("{index}.json"))
    }

    /// Variant `index`'s result, if it has one.
    pub fn result(&self, index: usize) -> Option<VariantResult> {
        let text = std::fs::read_to_string(self.result_path(index)).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// Every result there is, by index.
    pub fn results(&self) -> Vec<VariantResult> {
        (0..self.sweep.count)
            .filter_map(|i| self.result(i))
            .collect()
    }

    /// Runs variant `index` from its scenario file with the controllers `source` makes, unless
    /// it is done, on a plant of its own; returns its result and whether it ran now. A
    /// controller that cannot be made, or that fails the rig (a panic, a command the rig cannot
    /// apply), counts as a run that could not be made; with `retry_failed` such a variant is
    /// not done, and runs again (its result replaced by the new one).
    pub fn run_one(
        &self,
        index: usize,
        source: &dyn ControllerSource,
        retry_failed: bool,
    ) -> Result<(VariantResult, bool), OutcomeError> {
        if let Some(done) = self.done(index, retry_failed)? {
            return Ok((done, false));
        }
        let run = self
            .prepared(index)?
            .and_then(|scenario| run_first(&scenario, source));
        Ok((self.keep(index, run, source)?, true))
    }

    /// Runs the variants `indices` as [`Self::run_one`] does (`retry_failed` as there), but up
    /// to `batch` of them at a time in one rapier world ([`lockstep`]: each result the same
    /// as alone, bit for bit), handing each result to `done` as it is kept, with whether it
    /// ran now.
    pub fn run_batch(
        &self,
        indices: &[usize],
        source: &dyn ControllerSource,
        batch: usize,
        retry_failed: bool,
        mut done: impl FnMut(usize, Result<(VariantResult, bool), OutcomeError>),
    ) {
        let mut todo = Vec::new();
        let mut scenarios = Vec::new();
        for &index in indices {
            match self.done(index, retry_failed) {
                Ok(Some(result)) => done(index, Ok((result, false))),
                Err(error) => done(index, Err(error)),
                Ok(None) => match self.prepared(index) {
                    Err(error) => done(index, Err(error)),
                    Ok(Err(error)) => done(
                        index,
                        self.keep(index, Err(error), source).map(|r| (r, true)),
                    ),
                    Ok(Ok(scenario)) => {
                        todo.push(index);
                        scenarios.push(scenario);
                    }
                },
            }
        }
        lockstep::replay_first(&scenarios, source, batch, |k, run| {
            let index = todo[k];
            done(
                index,
                self.keep(index, run, source).map(|result| (result, true)),
            );
        });
    }

    /// Variant `index`'s result if it is done (with `retry_failed`, a run that could not be
    /// made is not); an error if there is no such variant.
    fn done(
        &self,
        index: usize,
        retry_failed: bool,
    ) -> Result<Option<VariantResult>, OutcomeError> {
        if index >= self.sweep.count {
            return Err(OutcomeError::NoSuchIndex {
                dir: self.dir.clone(),
                index,
                count: self.sweep.count,
            });
        }
        Ok(self
            .result(index)
            .filter(|result| !(retry_failed && result.error.is_some())))
    }

    /// Variant `index`'s scenario as it runs (qualified first if the sweep says so), or why
    /// its run cannot be made; an error if its file is bad input.
    fn prepared(&self, index: usize) -> Result<Result<Scenario, String>, OutcomeError> {
        let scenario = Scenario::load(&self.dir.join(scenario_file(index)))?;
        Ok(if self.sweep.qualify {
            qualified(&scenario)
        } else {
            Ok(scenario)
        })
    }

    /// Judges variant `index`'s `run` by a controller of `source` and writes its result
    /// whole; a run the operator interrupted is not judged and leaves no result.
    fn keep(
        &self,
        index: usize,
        run: Result<LawRun, String>,
        source: &dyn ControllerSource,
    ) -> Result<VariantResult, OutcomeError> {
        if let Ok(run) = &run
            && run.record.end == RunEnd::Stopped(StopReason::Interrupted)
        {
            return Err(OutcomeError::Interrupted {
                dir: self.dir.clone(),
                index,
            });
        }
        let result = match run {
            Ok(run) => judge(index, &run, &self.sweep.pass, source.origin()),
            Err(error) => VariantResult::could_not_run(index, error, source.origin()),
        };
        let text = serde_json::to_string_pretty(&result).unwrap_or_default();
        // The results folder is made again if a user deleted it to start the sweep over.
        let path = self.result_path(index);
        if let Some(folder) = path.parent() {
            output::create_dir(folder)?;
        }
        output::write_atomically(&path, |out| out.write_all(text.as_bytes()))?;
        Ok(result)
    }

    /// Every variant's state: done (with a result), failed (its run could not be made) or
    /// missing.
    pub fn status(&self) -> Status {
        let mut status = Status::default();
        for variant in &self.variants {
            match self.result(variant.index) {
                Some(result) if result.error.is_some() => status.failed.push(variant.index),
                Some(result) => {
                    status.done += 1;
                    if result.pass {
                        status.passed += 1;
                    }
                }
                None => status.missing.push(variant.index),
            }
        }
        status
    }
}

/// Where a sweep stands.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Status {
    /// Variants whose run was made (a result without an error).
    pub done: usize,
    /// Of those, the ones that passed.
    pub passed: usize,
    /// Variants whose run could not be made.
    pub failed: Vec<usize>,
    /// Variants without a result.
    pub missing: Vec<usize>,
}

/// Indices in array syntax, as `sbatch --array=` and `hq submit --array=` take them:
/// `3,7,10-12`.
pub fn array_syntax(indices: &[usize]) -> String {
    let mut sorted = indices.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    let mut parts = Vec::new();
    let mut i = 0;
    while i < sorted.len() {
        let start = sorted[i];
        let mut end = start;
        while i + 1 < sorted.len() && sorted[i + 1] == end + 1 {
            i += 1;
            end = sorted[i];
        }
        parts.push(if start == end {
            start.to_string()
        } else {
            format!("{start}-{end}")
        });
        i += 1;
    }
    parts.join(",")
}

/// Scores a run, by a controller from `origin`, against the pass criterion.
fn judge(
    index: usize,
    run: &LawRun,
    pass: &PassCriterion,
    origin: Option<ControllerOrigin>,
) -> VariantResult {
    let metrics = VariantMetrics::of(run);
    let mut failures = Vec::new();
    if pass.completed && !run.metrics.completed {
        failures.push(format!(
            "not completed: {}",
            run.metrics.stop_reason.as_deref().unwrap_or("")
        ));
    }
    if let Some(max) = pass.max_contact_losses
        && metrics.contact_losses > max
    {
        failures.push(format!("{} contact losses > {max}", metrics.contact_losses));
    }
    let bounds = [
        (
            "force RMS",
            "N",
            metrics.force_rms_error_n,
            pass.max_force_rms_n,
        ),
        (
            "largest force error",
            "N",
            metrics.force_max_error_n,
            pass.max_force_max_error_n,
        ),
        (
            "path away from sharp corners",
            "mm",
            metrics.path_away_max_mm,
            pass.max_path_away_mm,
        ),
        (
            "true normal-force RMS",
            "N",
            metrics.true_normal_rms_n,
            pass.max_true_normal_rms_n,
        ),
    ];
    for (what, unit, value, bound) in bounds {
        if let Some(max) = bound
            // A NaN figure fails the bound too.
            && !matches!(
                value.partial_cmp(&max),
                Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
            )
        {
            failures.push(format!("{what} {value:.4} {unit} > {max} {unit}"));
        }
    }
    let error = match &run.record.end {
        RunEnd::Controller(_) => run.metrics.stop_reason.clone(),
        _ => None,
    };
    let (controller, replay_with) = named(origin, Some(run));
    VariantResult {
        index,
        completed: run.metrics.completed,
        stop_reason: run.metrics.stop_reason.clone(),
        pass: failures.is_empty() && error.is_none(),
        failures,
        metrics: Some(metrics),
        error,
        controller,
        replay_with,
    }
}

/// `scenario` believing what a qualification on its own rig found: the qualified radius and
/// stiffness in place of its calibrations.
fn qualified(scenario: &Scenario) -> Result<Scenario, String> {
    let record = qualify::qualify(scenario).map_err(|e| format!("qualification: {e}"))?;
    scenario
        .with_changes(&[
            (
                "tool.calibrated_radius_mm".to_owned(),
                toml::Value::Float(record.tool_radius_mm),
            ),
            (
                "plant.calibrated_stiffness_n_per_mm".to_owned(),
                toml::Value::Float(record.stiffness_n_per_mm),
            ),
            (
                "plant.calibrated_stiffness_std_error_n_per_mm".to_owned(),
                toml::Value::Float(record.stiffness_std_error_n_per_mm),
            ),
        ])
        .map_err(|e| format!("qualification: {e}"))
}

#[cfg(test)]
mod tests {
    use super::array_syntax;

    #[test]
    fn indices_fold_into_ranges() {
        assert_eq!(array_syntax(&[12, 3, 10, 7, 11]), "3,7,10-12");
        assert_eq!(array_syntax(&[]), "");
        assert_eq!(array_syntax(&[0, 1, 2, 3]), "0-3");
    }
}
