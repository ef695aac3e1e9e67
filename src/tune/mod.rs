//! Tuning a law (`scorbot-sim tune`): CMA-ES over the law's parameters, every generation's
//! candidates run as a sweep on the training scenarios, the best judged against the hand
//! defaults on the training scenarios and on held-out ones it never saw.
//!
//! - [`spec`]: the tuning file.
//! - [`training`]: the training scenarios as the candidates run them.
//! - [`search`]: the optimiser, replayed from its seed through the generations told.
//! - [`generation`]: a generation as a sweep folder, and a candidate's score.
//! - [`report`]: the judged comparison, `best.toml`, `report.md`, `report.json`,
//!   `convergence.png`.
//!
//! Everything a tuning knows is in its output folder: `tuning.json` (the file as read), and
//! `generations/<g>/` (each an ordinary sweep folder with its `candidates.json`), then
//! `judged/`. Running `tune` again with the same folder carries on where it stopped.

pub mod generation;
pub mod report;
pub mod search;
pub mod spec;
pub mod training;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::output::{self, OutputError};
use crate::replay::ControllerSource;
use crate::scenario::{Scenario, ScenarioError, keys};
use crate::sweep::{SweepDir, VariantResult};
use generation::{GenerationError, Score};
use search::{Dimension, Next, Search, SearchError};
use spec::{ScenarioEntry, TuningSpec};

pub use generation::GenerationRecord;
pub use report::TuneReport;
pub use training::TrainingSet;

/// Why a tuning could not go on.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    /// The tuning file or one of its scenarios is bad input.
    #[error(transparent)]
    Input(#[from] ScenarioError),
    /// A generation could not be planned or read.
    #[error(transparent)]
    Generation(#[from] GenerationError),
    /// A file could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A report file could not be written.
    #[error(transparent)]
    Report(#[from] crate::report::ReportFilesError),
    /// The optimiser could not go on.
    #[error("{}: {source}", dir.display())]
    Search {
        /// The tuning's output folder.
        dir: PathBuf,
        /// Why.
        source: SearchError,
    },
    /// The output folder holds another tuning.
    #[error(
        "{}: holds the tuning of another file (or of this file before it changed); give another --out, or delete the folder to start over",
        dir.display()
    )]
    OtherTuning {
        /// The tuning's output folder.
        dir: PathBuf,
    },
    /// A sweep's variant could not be run: its folder could not be read or its result
    /// written (a run that fails is a result, not this).
    #[error("{0}")]
    Run(String),
}

/// How `tune` runs the generations' variants.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Runner {
    /// On this machine, on this many threads.
    Here(usize),
    /// Nowhere: the first generation not yet run is planned and `tune` stops, for a cluster
    /// engine to run it (its folder's `slurm.sbatch` or `hq-job.toml`); `tune` run again
    /// reads its results and goes on.
    Elsewhere,
}

/// Where a tuning ended.
#[derive(Debug)]
pub enum TuneEnd {
    /// The search ran its generations (or converged) and the best was judged: the report
    /// and the files written.
    Finished(Box<TuneReport>, Vec<PathBuf>),
    /// A sweep waits to be run elsewhere ([`Runner::Elsewhere`]).
    Waiting {
        /// Its folder.
        dir: PathBuf,
        /// How many of its variants have no result yet.
        missing: usize,
    },
}

/// Runs (or carries on) the tuning of `path` into `out`, the variants with the controllers
/// `source` makes; `progress` hears of each generation as it is scored.
pub fn tune(
    path: &Path,
    out: &Path,
    runner: Runner,
    exe: &Path,
    source: &dyn ControllerSource,
    progress: &mut dyn FnMut(&GenerationRecord),
) -> Result<TuneEnd, TuneError> {
    let spec = TuningSpec::load(path)?;
    let training = training_set(&spec, path)?;
    let held_out = scenarios(&spec, path, &spec.held_out, "held_out")?;
    claim(out, &spec)?;
    let search = Search {
        start: start(&spec, &training),
        step: spec.step,
        population: spec
            .population
            .unwrap_or(4 + (3.0 * (spec.parameters.len() as f64).ln()).floor() as usize),
        seed: spec.seed,
    };
    let names = training.names();
    let mut told = Vec::new();
    let mut history: Vec<GenerationRecord> = Vec::new();
    let mut converged = None;
    for g in 0..spec.generations {
        let points = match search.next(&told) {
            Ok(Next::Candidates(points)) => points,
            Ok(Next::Converged(reason)) => {
                converged = Some(reason);
                break;
            }
            Err(source) => {
                return Err(TuneError::Search {
                    dir: out.to_owned(),
                    source,
                });
            }
        };
        let dir = generation::folder(out, g);
        let (sweep, candidates) = generation::plan(&spec, &training, g, &points, &dir, exe)?;
        let Some(results) = run_all(&sweep, runner, source)? else {
            return Ok(waiting(&sweep));
        };
        let scores: Vec<Score> = candidates
            .iter()
            .map(|c| {
                generation::score(c, &results, &spec.objective, &spec.constraints, &names)
                    .ok_or_else(|| TuneError::Run(format!("{}: results missing", dir.display())))
            })
            .collect::<Result<_, _>>()?;
        told.push(
            candidates
                .iter()
                .zip(&scores)
                .map(|(c, s)| (c.point.clone(), s.value))
                .collect(),
        );
        let record = GenerationRecord {
            generation: g,
            candidates,
            scores,
        };
        progress(&record);
        history.push(record);
    }
    let judged = report::plan_judged(&spec, &training, &held_out, &history, out, exe)?;
    let Some(results) = run_all(&judged.sweep, runner, source)? else {
        return Ok(waiting(&judged.sweep));
    };
    let report = report::build(&spec, path, &history, converged, &judged, &results);
    let files = report::write(out, &report)?;
    Ok(TuneEnd::Finished(Box::new(report), files))
}

fn waiting(sweep: &SweepDir) -> TuneEnd {
    TuneEnd::Waiting {
        dir: sweep.dir.clone(),
        missing: sweep.status().missing.len(),
    }
}

/// Every result of `sweep`, its missing variants run first with `runner`; `None` when they
/// are left to run elsewhere.
fn run_all(
    sweep: &SweepDir,
    runner: Runner,
    source: &dyn ControllerSource,
) -> Result<Option<BTreeMap<usize, VariantResult>>, TuneError> {
    let missing = sweep.status().missing;
    if !missing.is_empty() {
        let Runner::Here(jobs) = runner else {
            return Ok(None);
        };
        let errors = crate::parallel::map(&missing, jobs, |&index| {
            sweep
                .run_one(index, source, false)
                .err()
                .map(|e| e.to_string())
        });
        if let Some(error) = errors.into_iter().flatten().next() {
            return Err(TuneError::Run(error));
        }
    }
    Ok(Some(
        sweep.results().into_iter().map(|r| (r.index, r)).collect(),
    ))
}

/// Makes `out` this tuning's folder: `tuning.json` is written if it is new, and must hold
/// this very tuning if it is not.
fn claim(out: &Path, spec: &TuningSpec) -> Result<(), TuneError> {
    output::create_dir(out)?;
    let file = out.join("tuning.json");
    if file.is_file() {
        let same = std::fs::read_to_string(&file)
            .ok()
            .and_then(|text| serde_json::from_str::<TuningSpec>(&text).ok())
            .is_some_and(|held| held == *spec);
        return if same {
            Ok(())
        } else {
            Err(TuneError::OtherTuning {
                dir: out.to_owned(),
            })
        };
    }
    Ok(output::write_json(&file, spec)?)
}

/// The training set of `spec`, each scenario checked to take every parameter at its start.
fn training_set(spec: &TuningSpec, path: &Path) -> Result<TrainingSet, TuneError> {
    let scenarios = scenarios(spec, path, &spec.training, "training")?;
    let dimensions = spec
        .parameters
        .iter()
        .map(|p| (p.key.clone(), Dimension::of(p)))
        .collect();
    let set = TrainingSet {
        tuning_file: std::path::absolute(path).unwrap_or_else(|_| path.to_owned()),
        scenarios,
        dimensions,
    };
    // A key the schema does not have is the tuning file's error, named once, here; and the
    // search must start where the scenarios are valid, or it has nothing to learn from.
    let start_values = set.values(&start(spec, &set));
    let invalid = |key: String, scenario: &Scenario, error: ScenarioError| {
        TuneError::Input(ScenarioError::Invalid {
            path: path.to_owned(),
            key,
            message: format!("on {}: {error}", scenario.name()),
        })
    };
    let value = |key: &str| toml::Value::Float(start_values[key]);
    for scenario in &set.scenarios {
        for (i, p) in spec.parameters.iter().enumerate() {
            scenario
                .with_changes(&[(p.key.clone(), value(&p.key))])
                .map_err(|error| invalid(format!("parameter[{i}].key"), scenario, error))?;
        }
        let all: Vec<(String, toml::Value)> = spec
            .parameters
            .iter()
            .map(|p| (p.key.clone(), value(&p.key)))
            .collect();
        scenario
            .with_changes(&all)
            .map_err(|error| invalid("parameter[].start".to_owned(), scenario, error))?;
    }
    Ok(set)
}

/// The scenarios of `entries` (the list `list` of the file) with the law, the tuning's
/// `[set]` and their own changes, their comparison runs left out.
fn scenarios(
    spec: &TuningSpec,
    path: &Path,
    entries: &[ScenarioEntry],
    list: &str,
) -> Result<Vec<Scenario>, TuneError> {
    entries
        .iter()
        .enumerate()
        .map(|(i, entry)| {
            let file = spec.resolve(path, entry.file());
            let base = Scenario::load(&file).map_err(|error| match error {
                ScenarioError::Read { source, .. } => ScenarioError::Invalid {
                    path: path.to_owned(),
                    key: format!("{list}[{i}]"),
                    message: format!(
                        "{} (relative to the tuning file's folder): cannot read: {source}",
                        entry.file().display()
                    ),
                },
                other => other,
            })?;
            let mut changes = vec![
                (
                    "controller.law".to_owned(),
                    toml::Value::String(spec.law.name().to_owned()),
                ),
                (
                    "report.compare_laws".to_owned(),
                    toml::Value::Boolean(false),
                ),
            ];
            changes.extend(spec.set.iter().map(|(k, v)| (k.clone(), v.clone())));
            changes.extend(entry.changes());
            if let Some(name) = entry.name() {
                changes.push(("name".to_owned(), toml::Value::String(name.to_owned())));
            }
            // A change the scenario refuses is the tuning file's to mend: name its entry.
            base.with_changes(&changes).map_err(|error| {
                TuneError::Input(ScenarioError::Invalid {
                    path: path.to_owned(),
                    key: format!("{list}[{i}]"),
                    message: error.to_string(),
                })
            })
        })
        .collect()
}

/// Where the search starts, in coordinates: each parameter's `start`, else its value in the
/// first training scenario when that lies within its bounds, else the middle of its bounds.
fn start(spec: &TuningSpec, training: &TrainingSet) -> Vec<f64> {
    let doc = training.scenarios.first().map(Scenario::document);
    spec.parameters
        .iter()
        .zip(&training.dimensions)
        .map(|(p, (_, dimension))| {
            let [low, high] = p.bounds;
            p.start
                .or_else(|| {
                    doc.as_ref()
                        .and_then(|d| keys::get_number(d, &p.key))
                        .filter(|v| (low..=high).contains(v))
                })
                .map_or(0.5, |value| dimension.coordinate(value))
        })
        .collect()
}
