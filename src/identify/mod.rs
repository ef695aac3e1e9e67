//! Identifying a cell (`scorbot-sim identify`): the scenario keys a real cell does not state
//! (its contact stiffness, friction, probe radius, where the part sits, the sensor's bias and
//! noise, the arm's latency and servos) fitted to traces recorded on it, so that the rig
//! resembles the cell a law will run on.
//!
//! - [`spec`]: the identification file.
//! - [`recording`]: the traces, with the commands the replay sends again.
//! - [`open_loop`]: a candidate cell driven by a trace's commands, no law in the loop.
//! - [`discrepancy`]: the weighted residuals of a replay against its recording.
//! - [`delay`]: the command latency by cross-correlation, before the search.
//! - [`fit`]: CMA-ES, then Levenberg–Marquardt, then the curvature.
//! - [`noise`]: the force noise by maximum likelihood from the residuals at the fit.
//! - [`report`]: `fitted.toml`, `report.md`, `report.json`, `fit.png`.
//!
//! The output folder keeps what the search has scored (`search.json`, after every
//! generation), so `identify` run again on the same folder carries on where it stopped; the
//! same file, traces and seed give the same fit, bit for bit.

pub mod delay;
pub mod discrepancy;
pub mod fit;
pub mod noise;
pub mod open_loop;
pub mod recording;
pub mod report;
pub mod spec;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::output::{self, OutputError};
use crate::scenario::{Scenario, ScenarioError};
use crate::tune::search::{Dimension, Search, SearchError, Told};
use discrepancy::Weights;
use fit::{Problem, SearchedKey};
use recording::Recording;
use spec::{IdentificationSpec, Role};

pub use report::IdentifyReport;

/// Why an identification could not be made.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    /// The identification file or its scenario is bad input.
    #[error(transparent)]
    Input(#[from] ScenarioError),
    /// A trace cannot be used.
    #[error("{}: {field}: {message}", spec.display())]
    Trace {
        /// The identification file.
        spec: PathBuf,
        /// Its field that names the trace (`training[0]`).
        field: String,
        /// What is wrong, naming the trace file.
        message: String,
    },
    /// The output folder holds another identification.
    #[error(
        "{}: holds the identification of another file or other traces; give another --out, or delete the folder to start over",
        dir.display()
    )]
    OtherIdentification {
        /// The output folder.
        dir: PathBuf,
    },
    /// The optimiser could not go on.
    #[error("{}: {source}", dir.display())]
    Search {
        /// The output folder.
        dir: PathBuf,
        /// Why.
        source: SearchError,
    },
    /// The cell at the beliefs cannot be replayed at all.
    #[error("{}: the scenario's own cell cannot replay the traces: {message}", spec.display())]
    Replay {
        /// The identification file.
        spec: PathBuf,
        /// Why.
        message: String,
    },
    /// A file could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A report file could not be written.
    #[error(transparent)]
    Report(#[from] crate::report::ReportFilesError),
}

/// What `identify` tells as it goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// The latency the cross-correlation found, s, and the window searched.
    Delay {
        /// The lag found, s.
        lag_s: f64,
        /// The window searched, in the key's unit (ms).
        window_ms: [f64; 2],
    },
    /// A CMA-ES generation scored: its index and its best discrepancy.
    Generation {
        /// The generation.
        index: usize,
        /// Its best discrepancy.
        best: f64,
    },
    /// The refinement ended at this discrepancy.
    Refined {
        /// The training discrepancy.
        cost: f64,
    },
}

/// What the output folder holds of a fit begun: the file as read, the traces' checksums and
/// the generations scored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct SearchState {
    spec: IdentificationSpec,
    traces: Vec<(PathBuf, u32)>,
    told: Vec<Told>,
}

/// Runs (or carries on) the identification of `path` into `out` on `jobs` threads.
pub fn identify(
    path: &Path,
    out: &Path,
    jobs: usize,
    progress: &mut dyn FnMut(&Progress),
) -> Result<(IdentifyReport, Vec<PathBuf>), IdentifyError> {
    let spec = IdentificationSpec::load(path)?;
    let scenario = with_drive_resolved(Scenario::load(&IdentificationSpec::resolve(
        path,
        &spec.scenario,
    ))?)?;
    let roles = spec.roles(path, &scenario)?;
    let training = load_all(path, "training", &spec.training, &scenario)?;
    let held_out = load_all(path, "held_out", &spec.held_out, &scenario)?;
    let mut state = claim(path, out, &spec)?;
    let weights = Weights::of(&scenario);
    let believed =
        fit::replayed(&scenario, &[], &training, &weights).map_err(replay_error(path))?;

    let Searched { keys, start, delay } =
        searched_keys(&spec, &roles, &scenario, &training[0], path, progress)?;
    let problem = Problem {
        base: &scenario,
        keys,
        runs: &training,
        weights,
        jobs,
    };
    let (point, search_summary) = if problem.keys.is_empty() {
        (Vec::new(), None)
    } else {
        let search = Search {
            population: spec
                .population
                .unwrap_or(4 + (3.0 * (start.len() as f64).ln()).floor() as usize),
            start,
            step: spec.step,
            seed: spec.seed,
        };
        let mut saved = Ok(());
        let (kept_spec, kept_traces) = (&state.spec, &state.traces);
        let outcome = fit::search(
            &problem,
            &search,
            spec.generations,
            &mut state.told,
            &mut |told| {
                if saved.is_ok() {
                    saved = save(
                        out,
                        &SearchState {
                            spec: kept_spec.clone(),
                            traces: kept_traces.clone(),
                            told: told.to_vec(),
                        },
                    );
                }
                if let Some(best) = told
                    .last()
                    .and_then(|g| g.iter().map(|(_, c)| *c).min_by(f64::total_cmp))
                {
                    progress(&Progress::Generation {
                        index: told.len() - 1,
                        best,
                    });
                }
            },
        )
        .map_err(|source| IdentifyError::Search {
            dir: out.to_owned(),
            source,
        })?;
        saved?;
        let refined = fit::refine(&problem, &outcome.best, spec.refinements);
        progress(&Progress::Refined { cost: refined.cost });
        (refined.point.clone(), Some((outcome, refined)))
    };
    let fitted = problem
        .replayed(&point, &training)
        .map_err(replay_error(path))?;
    let curvature = if point.is_empty() {
        None
    } else {
        fit::curvature(&problem, &point, &fitted.stacked())
    };
    let noise = roles.iter().position(|r| *r == Role::Noise).map(|i| {
        let (recorded_s, expected_s) = sensor_axes(&training, &fitted.simulated);
        let resolution_n = scenario.sensor.force.resolution;
        let bounds = spec.parameters[i].bounds;
        (
            i,
            noise::estimate(&recorded_s, &expected_s, resolution_n, bounds),
        )
    });
    let judged = report::Judged {
        runs: &held_out,
        believed: fit::replayed(&scenario, &[], &held_out, &weights).map_err(replay_error(path))?,
        fitted: problem
            .replayed(&point, &held_out)
            .map_err(replay_error(path))?,
    };

    let found = report::Found {
        spec: &spec,
        path,
        scenario: &scenario,
        roles: &roles,
        problem: &problem,
        point: &point,
        search: search_summary.as_ref(),
        curvature: curvature.as_ref(),
        noise,
        delay,
        training: report::Judged {
            runs: &training,
            believed,
            fitted,
        },
        held_out: judged,
    };
    let report = report::build(&found)?;
    let files = report::write(out, &report, &found)?;
    Ok((report, files))
}

/// The keys the search moves and where it starts.
struct Searched {
    /// Every parameter but the noise, each with its window.
    keys: Vec<SearchedKey>,
    /// Each key's start, coordinates in its window.
    start: Vec<f64>,
    /// The latency the cross-correlation found, if the latency is fitted.
    delay: Option<report::DelayFound>,
}

/// The searched keys, their starts, and the latency the cross-correlation found on `first`
/// (the first training run) if the latency is fitted.
fn searched_keys(
    spec: &IdentificationSpec,
    roles: &[Role],
    scenario: &Scenario,
    first: &Recording,
    path: &Path,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Searched, IdentifyError> {
    let mut keys = Vec::new();
    let mut start = Vec::new();
    let mut delay = None;
    for (parameter, role) in spec.parameters.iter().zip(roles) {
        let bounds = Dimension::of(parameter);
        let (window, from) = match role {
            Role::Noise => continue,
            Role::Searched => {
                let from = parameter
                    .start
                    .or_else(|| fit::belief(scenario, &parameter.key))
                    .map_or(0.5, |v| {
                        bounds.coordinate(v.clamp(bounds.low(), bounds.high()))
                    });
                (bounds, from)
            }
            Role::Delay => {
                let found = latency(scenario, &parameter.key, bounds, first, path)?;
                progress(&Progress::Delay {
                    lag_s: found.lag_ms * 1e-3,
                    window_ms: found.window_ms,
                });
                delay = Some(found);
                let window = Dimension::linear(found.window_ms[0], found.window_ms[1]);
                (window, window.coordinate(found.lag_ms))
            }
        };
        keys.push(SearchedKey {
            key: parameter.key.clone(),
            window,
        });
        start.push(from);
    }
    Ok(Searched { keys, start, delay })
}

/// The latency `key` (ms, within `bounds`) by cross-correlating `run`'s recorded motion
/// with its replay at the lower bound, and the window the search then moves it in: one
/// control period either side.
fn latency(
    scenario: &Scenario,
    key: &str,
    bounds: Dimension,
    run: &Recording,
    path: &Path,
) -> Result<report::DelayFound, IdentifyError> {
    let recorded: Vec<_> = run.rows().iter().map(|r| r.tool_centre_t).collect();
    let changes = [(key.to_owned(), toml::Value::Float(bounds.low()))];
    let reference: Vec<_> = fit::replay(scenario, &changes, std::slice::from_ref(run))
        .map_err(replay_error(path))?
        .remove(0)
        .into_iter()
        .map(|row| row.tool_centre_t)
        .collect();
    let found = delay::lag_s(
        &recorded,
        &reference,
        scenario.period_s(),
        (bounds.high() - bounds.low()) * 1e-3,
    );
    let period_ms = scenario.period_s() * 1e3;
    let lag_ms = bounds.low() + found.unwrap_or(0.0) * 1e3;
    Ok(report::DelayFound {
        lag_ms,
        window_ms: [
            (lag_ms - period_ms).max(bounds.low()),
            (lag_ms + period_ms).min(bounds.high()),
        ],
        correlated: found.is_some(),
    })
}

/// The error of a cell that cannot replay the traces, for the identification `path`.
fn replay_error(path: &Path) -> impl Fn(String) -> IdentifyError + '_ {
    move |message| IdentifyError::Replay {
        spec: path.to_owned(),
        message,
    }
}

/// `scenario` with its `[drive]` preset written out key by key, so that each of the
/// preset's values (a servo's bandwidth, a joint's stiffness) is a key the fit can move.
fn with_drive_resolved(scenario: Scenario) -> Result<Scenario, ScenarioError> {
    if scenario.spec.drive.preset.is_none() {
        return Ok(scenario);
    }
    let mut spec = scenario.spec.clone();
    spec.drive = spec.drive.resolved();
    Scenario::from_spec(&scenario.path, spec)
}

/// Every training period's recorded and expected force in the sensor's axes (the replay's
/// orientation taking the task-frame force back), N.
fn sensor_axes(
    runs: &[Recording],
    simulated: &[Vec<open_loop::SimulatedRow>],
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    runs.iter()
        .zip(simulated)
        .flat_map(|(run, sims)| run.rows().iter().zip(sims))
        .map(|(row, sim)| {
            let back = sim.rotation_t_s.inverse();
            let recorded = back * row.force_t;
            let expected = back * sim.force_t;
            (
                [recorded.x, recorded.y, recorded.z],
                [expected.x, expected.y, expected.z],
            )
        })
        .unzip()
}

/// Every run of each trace of the list `field`.
fn load_all(
    path: &Path,
    field: &str,
    files: &[PathBuf],
    scenario: &Scenario,
) -> Result<Vec<Recording>, IdentifyError> {
    let mut runs = Vec::new();
    for (i, file) in files.iter().enumerate() {
        runs.extend(recording::load(
            path,
            &format!("{field}[{i}]"),
            &IdentificationSpec::resolve(path, file),
            scenario,
        )?);
    }
    Ok(runs)
}

/// The output folder for this identification: created, or the state of the fit begun there
/// on the same file and traces; another identification's folder is refused.
fn claim(path: &Path, out: &Path, spec: &IdentificationSpec) -> Result<SearchState, IdentifyError> {
    let traces = spec
        .training
        .iter()
        .chain(&spec.held_out)
        .map(|file| {
            let text = std::fs::read(IdentificationSpec::resolve(path, file)).unwrap_or_default();
            (file.clone(), crc32fast::hash(&text))
        })
        .collect::<Vec<_>>();
    let file = out.join("search.json");
    if let Ok(text) = std::fs::read_to_string(&file) {
        let state: SearchState =
            serde_json::from_str(&text).map_err(|_| IdentifyError::OtherIdentification {
                dir: out.to_owned(),
            })?;
        if state.spec != *spec || state.traces != traces {
            return Err(IdentifyError::OtherIdentification {
                dir: out.to_owned(),
            });
        }
        return Ok(state);
    }
    output::create_dir(out)?;
    let state = SearchState {
        spec: spec.clone(),
        traces,
        told: Vec::new(),
    };
    save(out, &state)?;
    Ok(state)
}

/// Writes the fit's state into `out/search.json`, whole.
fn save(out: &Path, state: &SearchState) -> Result<(), OutputError> {
    output::write_json(&out.join("search.json"), state)
}
