//! A generation of candidates as a sweep: each candidate on each training scenario is one
//! variant of an ordinary sweep folder (`generations/<g>/`), so it runs here on every core,
//! or on Slurm or HyperQueue from the folder's own job files, and `sweep status` and
//! `sweep report` read it as any sweep. A candidate's score is read back from its variants'
//! results.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::spec::{Aggregate, Objective, TuningSpec};
use super::training::TrainingSet;
use crate::output::{self, OutputError};
use crate::scenario::{Scenario, ScenarioError};
use crate::sweep::{self, PassCriterion, SweepDir, SweepSpec, Variant, VariantResult};

/// The score every infeasible candidate starts from: above any feasible objective, so the
/// search prefers every candidate that keeps the constraints to every one that does not.
pub const INFEASIBLE: f64 = 1.0e6;
/// The score of a candidate whose parameters make no valid scenario (a trapezoid's
/// breakpoints out of order, say): worse than any candidate that ran.
pub const INVALID: f64 = 1.0e7;
/// How heavily a candidate drawn outside the bounds is penalised, per unit of squared
/// distance outside the unit box (it is run at the nearest point inside): CMA-ES's usual
/// repair-and-penalise boundary handling, which keeps its mean from drifting out.
pub const OUTSIDE_WEIGHT: f64 = 10.0;

/// One candidate of a generation as planned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// The point the search drew, in coordinates (maybe outside [0, 1]).
    pub point: Vec<f64>,
    /// The parameter values it runs with (clamped to the bounds), by key.
    pub values: BTreeMap<String, f64>,
    /// Its variants in the generation's sweep, one per training scenario, in the training
    /// set's order; empty when its parameters make no valid scenario.
    pub variants: Vec<usize>,
    /// Why its parameters make no valid scenario, if they do not.
    pub invalid: Option<String>,
}

/// A candidate's score and what it is made of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// What the search is told (lower is better): the merit, plus the penalty for a point
    /// drawn outside the bounds.
    pub value: f64,
    /// What the parameters it ran with (clamped to the bounds) scored: the objective when
    /// feasible, else [`INFEASIBLE`] plus the summed relative excess over the constraints,
    /// or [`INVALID`]. The best candidate is the one of lowest merit.
    pub merit: f64,
    /// The objective over the training set (its figure's mean or worst), when every
    /// training run was made.
    pub objective: Option<f64>,
    /// Whether every training run kept every constraint.
    pub feasible: bool,
    /// The constraints it broke, scenario by scenario.
    pub failures: Vec<String>,
}

/// One generation as it went.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GenerationRecord {
    /// Its number, from 0.
    pub generation: usize,
    /// Its candidates, in the order drawn.
    pub candidates: Vec<Candidate>,
    /// Their scores, in the same order.
    pub scores: Vec<Score>,
}

impl GenerationRecord {
    /// The index of its best candidate (of lowest merit).
    pub fn best(&self) -> usize {
        best_of(self.scores.iter())
    }
}

/// The index of the lowest merit (the first of equals).
pub(crate) fn best_of<'a>(scores: impl Iterator<Item = &'a Score>) -> usize {
    scores
        .enumerate()
        .fold(None, |best: Option<(usize, f64)>, (i, s)| match best {
            Some((_, merit)) if merit <= s.merit => best,
            _ => Some((i, s.merit)),
        })
        .map_or(0, |(i, _)| i)
}

/// The file in a generation's folder that lists its candidates.
pub const CANDIDATES: &str = "candidates.json";

/// A generation's folder under the tuning's output folder.
pub fn folder(out: &Path, generation: usize) -> PathBuf {
    out.join("generations").join(generation.to_string())
}

/// Why a generation could not be planned or read.
#[derive(Debug, thiserror::Error)]
pub enum GenerationError {
    /// A scenario or a folder is bad input.
    #[error(transparent)]
    Input(#[from] ScenarioError),
    /// A file could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The folder holds a generation planned for other candidates.
    #[error(
        "{}: planned for other candidates than this tuning draws; give another --out, or delete the folder to start over",
        dir.display()
    )]
    Stale {
        /// The generation's folder.
        dir: PathBuf,
    },
}

/// The generation's sweep, planned into `dir` unless it is there already (then checked to
/// hold these very candidates): each valid candidate on each training scenario.
pub fn plan(
    spec: &TuningSpec,
    training: &TrainingSet,
    generation: usize,
    points: &[Vec<f64>],
    dir: &Path,
    exe: &Path,
) -> Result<(SweepDir, Vec<Candidate>), GenerationError> {
    let name = format!("{}_g{generation}", spec.name);
    let mut candidates = Vec::with_capacity(points.len());
    let mut variants = Vec::new();
    for (c, point) in points.iter().enumerate() {
        let values = training.values(point);
        let mut planned = Vec::new();
        let mut invalid = None;
        for (s, scenario) in training.scenarios.iter().enumerate() {
            let index = variants.len() + planned.len();
            let description = format!(
                "tuning {}, generation {generation}, candidate {c} on {}: {}",
                spec.name,
                scenario.name(),
                values
                    .iter()
                    .map(|(k, v)| format!("{k} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            match variant(scenario, &values, index, &name, &description) {
                Ok(variant) => planned.push(variant),
                Err(error) => {
                    invalid = Some(format!("on training[{s}] ({}): {error}", scenario.name()));
                    planned.clear();
                    break;
                }
            }
        }
        candidates.push(Candidate {
            point: point.clone(),
            values,
            variants: planned.iter().map(|v| v.index).collect(),
            invalid,
        });
        variants.extend(planned);
    }
    let sweep = sweep_spec(spec, training, name, variants.len());
    let opened = plan_or_open(&sweep, &variants, dir, exe)?;
    output::write_json(&dir.join(CANDIDATES), &candidates)?;
    Ok((opened, candidates))
}

/// The sweep of `variants` in `dir`: planned there, or, when `dir` holds a plan already,
/// opened and checked to be this very plan (so a tuning carries on where it stopped and
/// never mixes in runs of other candidates).
pub fn plan_or_open(
    sweep: &SweepSpec,
    variants: &[Variant],
    dir: &Path,
    exe: &Path,
) -> Result<SweepDir, GenerationError> {
    if dir.join(sweep::plan::SWEEP).is_file() {
        let opened = SweepDir::open(dir)?;
        if opened.variants != variants || opened.sweep != *sweep {
            return Err(GenerationError::Stale {
                dir: dir.to_owned(),
            });
        }
        return Ok(opened);
    }
    sweep::plan::write(sweep, variants, dir, exe)?;
    Ok(SweepDir::open(dir)?)
}

/// The sweep of a tuning named `name`, of `count` variants, judged by the tuning's
/// constraints.
pub fn sweep_spec(
    spec: &TuningSpec,
    training: &TrainingSet,
    name: String,
    count: usize,
) -> SweepSpec {
    SweepSpec {
        name,
        base: training.tuning_file.clone(),
        count,
        seed: spec.seed,
        set: BTreeMap::new(),
        perturbations: Vec::new(),
        pass: spec.constraints.clone(),
        qualify: false,
    }
}

/// Variant `index` of the tuning's sweep `sweep_name`: `scenario` with the parameter
/// `values`, named `<sweep_name>_<index>` and described, validated as a scenario file.
pub fn variant(
    scenario: &Scenario,
    values: &BTreeMap<String, f64>,
    index: usize,
    sweep_name: &str,
    description: &str,
) -> Result<Variant, ScenarioError> {
    let mut changes: Vec<(String, toml::Value)> = values
        .iter()
        .map(|(key, value)| (key.clone(), toml::Value::Float(*value)))
        .collect();
    changes.push((
        "name".to_owned(),
        toml::Value::String(format!("{sweep_name}_{index}")),
    ));
    changes.push((
        "description".to_owned(),
        toml::Value::String(description.to_owned()),
    ));
    let changed = scenario.with_changes(&changes)?;
    Ok(Variant {
        index,
        seed: changed.spec.seed,
        values: values.clone(),
        scenario_file: sweep::plan::scenario_file(index),
        scenario: changed.spec,
    })
}

/// The candidate's score from its variants' results (`None` until every one is done).
pub fn score(
    candidate: &Candidate,
    results: &BTreeMap<usize, VariantResult>,
    objective: &Objective,
    constraints: &PassCriterion,
    training_names: &[String],
) -> Option<Score> {
    let outside = super::search::outside_squared(&candidate.point);
    if let Some(reason) = &candidate.invalid {
        return Some(Score {
            value: INVALID * (1.0 + outside),
            merit: INVALID,
            objective: None,
            feasible: false,
            failures: vec![format!("no valid scenario: {reason}")],
        });
    }
    let runs: Vec<&VariantResult> = candidate
        .variants
        .iter()
        .map(|index| results.get(index))
        .collect::<Option<_>>()?;
    let mut failures = Vec::new();
    let mut violation = 0.0;
    let mut figures = Vec::with_capacity(runs.len());
    for (run, name) in runs.iter().zip(training_names) {
        failures.extend(run.failures.iter().map(|f| format!("{name}: {f}")));
        if let Some(error) = &run.error {
            failures.push(format!("{name}: {error}"));
        }
        violation += violations(run, constraints);
        figures.push(
            run.metrics
                .as_ref()
                .and_then(|m| m.figure(&objective.minimise)),
        );
    }
    let figures: Option<Vec<f64>> = figures.into_iter().collect();
    let objective_value = figures.map(|f| match objective.over {
        Aggregate::Mean => f.iter().sum::<f64>() / f.len() as f64,
        Aggregate::Max => f.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    });
    let feasible = runs.iter().all(|r| r.pass) && objective_value.is_some_and(f64::is_finite);
    let base = match objective_value {
        Some(value) if feasible => value,
        // A run that broke no bound by a measure (a NaN figure, a controller error) still
        // counts one whole violation.
        _ if violation > 0.0 => INFEASIBLE + violation,
        _ => INFEASIBLE + 1.0,
    };
    Some(Score {
        value: base + (base.abs() + 1.0) * OUTSIDE_WEIGHT * outside,
        merit: base,
        objective: objective_value,
        feasible,
        failures,
    })
}

/// How far one run is from keeping the constraints: each bound broken adds its relative
/// excess, a run not completed or that could not be made adds one, each contact loss over
/// the limit one.
fn violations(run: &VariantResult, constraints: &PassCriterion) -> f64 {
    let Some(m) = &run.metrics else {
        return 1.0;
    };
    let mut total = 0.0;
    if (constraints.completed && !run.completed) || run.error.is_some() {
        total += 1.0;
    }
    if let Some(max) = constraints.max_contact_losses {
        total += m.contact_losses.saturating_sub(max) as f64;
    }
    let bounds = [
        (m.force_rms_error_n, constraints.max_force_rms_n),
        (m.force_max_error_n, constraints.max_force_max_error_n),
        (m.path_away_max_mm, constraints.max_path_away_mm),
        (m.true_normal_rms_n, constraints.max_true_normal_rms_n),
    ];
    for (value, bound) in bounds {
        if let Some(max) = bound {
            let excess = (value - max).max(0.0);
            total += if value.is_nan() {
                1.0
            } else if max > 0.0 {
                excess / max
            } else {
                excess
            };
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::VariantMetrics;

    fn run(index: usize, sim_time_s: f64, force_rms_error_n: f64, pass: bool) -> VariantResult {
        VariantResult {
            index,
            completed: true,
            stop_reason: None,
            pass,
            failures: if pass {
                Vec::new()
            } else {
                vec!["force RMS".to_owned()]
            },
            metrics: Some(VariantMetrics {
                sim_time_s,
                force_rms_error_n,
                force_max_error_n: 0.5,
                path_away_rms_mm: 0.001,
                path_away_max_mm: 0.01,
                path_max_mm: 0.02,
                contact_losses: 0,
                true_normal_rms_n: 0.01,
                normal_angle_rms_deg: 0.1,
                wall_time_s: 0.3,
            }),
            error: None,
            controller: Some("pi".to_owned()),
            replay_with: None,
        }
    }

    fn candidate(point: Vec<f64>, variants: Vec<usize>) -> Candidate {
        Candidate {
            point,
            values: BTreeMap::new(),
            variants,
            invalid: None,
        }
    }

    fn objective(over: Aggregate) -> Objective {
        Objective {
            minimise: "sim_time_s".to_owned(),
            over,
        }
    }

    fn constraints() -> PassCriterion {
        PassCriterion {
            max_force_rms_n: Some(0.1),
            ..PassCriterion::default()
        }
    }

    /// `c`'s score from `results` with the objective `sim_time_s` over `over`, a force RMS
    /// bound of 0.1 N and training scenarios named after `results`' count.
    fn scored(
        c: &Candidate,
        results: &BTreeMap<usize, VariantResult>,
        over: Aggregate,
    ) -> Option<Score> {
        let names: Vec<String> = (0..c.variants.len().max(1))
            .map(|i| format!("s{i}"))
            .collect();
        score(c, results, &objective(over), &constraints(), &names)
    }

    #[test]
    fn a_feasible_candidate_scores_its_objective_over_the_training_set() {
        let results =
            BTreeMap::from([(0, run(0, 30.0, 0.05, true)), (1, run(1, 40.0, 0.05, true))]);
        let c = candidate(vec![0.5, 0.5], vec![0, 1]);
        let mean = scored(&c, &results, Aggregate::Mean).unwrap();
        assert!(mean.feasible);
        assert_eq!(mean.value, 35.0);
        assert_eq!(scored(&c, &results, Aggregate::Max).unwrap().value, 40.0);
        // Not every variant done: no score yet.
        let partial = BTreeMap::from([(0, run(0, 30.0, 0.05, true))]);
        assert!(scored(&c, &partial, Aggregate::Mean).is_none());
    }

    #[test]
    fn an_infeasible_candidate_scores_above_every_feasible_one_by_its_relative_excess() {
        // Force RMS 0.15 N against 0.1 N: half the bound over.
        let results = BTreeMap::from([(0, run(0, 10.0, 0.15, false))]);
        let c = candidate(vec![0.5], vec![0]);
        let s = scored(&c, &results, Aggregate::Mean).unwrap();
        assert!(!s.feasible);
        assert!((s.value - (INFEASIBLE + 0.5)).abs() < 1e-9, "{}", s.value);
        let worse = BTreeMap::from([(0, run(0, 10.0, 0.4, false))]);
        let w = scored(&c, &worse, Aggregate::Mean).unwrap();
        assert!((w.value - (INFEASIBLE + 3.0)).abs() < 1e-9, "{}", w.value);
        assert_eq!(s.failures, vec!["s0: force RMS".to_owned()]);
    }

    #[test]
    fn a_candidate_outside_the_bounds_pays_for_the_distance() {
        let results = BTreeMap::from([(0, run(0, 20.0, 0.05, true))]);
        let a = scored(&candidate(vec![1.0], vec![0]), &results, Aggregate::Mean).unwrap();
        let b = scored(&candidate(vec![1.1], vec![0]), &results, Aggregate::Mean).unwrap();
        assert_eq!(a.value, 20.0);
        assert_eq!(b.merit, 20.0);
        // (20 + 1) · 10 · 0.1².
        assert!((b.value - (20.0 + 21.0 * OUTSIDE_WEIGHT * 0.01)).abs() < 1e-9);
        let invalid = Candidate {
            invalid: Some("nb_n out of order".to_owned()),
            ..candidate(vec![0.5], Vec::new())
        };
        let i = scored(&invalid, &results, Aggregate::Mean).unwrap();
        assert_eq!(i.value, INVALID);
        assert!(!i.feasible);
    }
}
