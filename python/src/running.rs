//! `run`: a scenario replayed by the rig, with its own controller or a Python one, into the
//! same metrics, trace and (when asked) output files as `scorbot-sim run`.

use std::path::PathBuf;

use indicatif::ProgressBar;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use scorbot_sim::cli::outputs::{self, ReplayError, Viewer};
use scorbot_sim::controller::BoxedController;
use scorbot_sim::replay::{self, LawRun};
use scorbot_sim::report::RunReport;
use scorbot_sim::runner::RunEnd;
use scorbot_sim::trace::csv::{COLUMNS, Cell, CellKind, rows};

use crate::boundary::{ControllerError, InternalError, RigError, guarded};
use crate::controller::{Failure, PyController, describe};
use crate::interrupt::{Interrupt, Interruptible};
use crate::scenario::scenario_argument;

/// What a run produced, in the numbers `scorbot-sim run` writes.
///
/// - `metrics`: the `metrics.json` document, key for key (the scenario's own run at the top,
///   every controller's under `controllers`).
/// - `trace`: `trace.csv`'s columns, by name, as numpy arrays over every period of every run:
///   numbers as float64 (NaN where the CSV cell is empty), counts as int64, words as str.
/// - `files`: the files written (empty without an output folder).
/// - `completed`, `stop_reason`: whether the scenario's own run met its goal, and why not.
#[pyclass(module = "scorbot_sim", frozen, get_all)]
pub struct RunResult {
    metrics: Py<PyDict>,
    trace: Py<PyDict>,
    files: Vec<PathBuf>,
    completed: bool,
    stop_reason: Option<String>,
}

#[pymethods]
impl RunResult {
    fn __repr__(&self) -> String {
        match &self.stop_reason {
            None => "RunResult(completed=True)".to_owned(),
            Some(reason) => format!("RunResult(completed=False, stop_reason={reason:?})"),
        }
    }
}

impl RunResult {
    /// The result of `runs` of `scenario`, with the `files` written.
    pub fn new(
        py: Python<'_>,
        scenario: &scorbot_sim::scenario::Scenario,
        runs: &[LawRun],
        files: Vec<PathBuf>,
    ) -> PyResult<Self> {
        let metrics = match RunReport::new(scenario, runs) {
            Some(report) => {
                let text = serde_json::to_string(&report)
                    .map_err(|e| InternalError::new_err(e.to_string()))?;
                py.import("json")?
                    .call_method1("loads", (text,))?
                    .cast_into::<PyDict>()?
                    .unbind()
            }
            None => PyDict::new(py).unbind(),
        };
        let first = runs.first().map(|run| &run.metrics);
        Ok(Self {
            metrics,
            trace: trace_columns(py, scenario, runs)?.unbind(),
            files,
            completed: first.is_some_and(|m| m.completed),
            stop_reason: first.and_then(|m| m.stop_reason.clone()),
        })
    }
}

/// Whether the calling thread is the interpreter's main thread, the one signals reach.
fn on_main_thread(py: Python<'_>) -> PyResult<bool> {
    let threading = py.import("threading")?;
    let main = threading.call_method0("main_thread")?;
    Ok(threading.call_method0("current_thread")?.is(&main))
}

/// `trace.csv`'s columns as numpy arrays, by name.
fn trace_columns<'py>(
    py: Python<'py>,
    scenario: &scorbot_sim::scenario::Scenario,
    runs: &[LawRun],
) -> PyResult<Bound<'py, PyDict>> {
    let rows = rows(scenario, runs);
    let numpy = py.import("numpy")?;
    let columns = PyDict::new(py);
    for (index, column) in COLUMNS.iter().enumerate() {
        let cells = rows.iter().map(|row| &row[index]);
        let mismatch = |cell: &Cell| {
            InternalError::new_err(format!(
                "trace column {} holds {cell:?}, not a {:?} cell",
                column.name, column.kind
            ))
        };
        let array = match column.kind {
            CellKind::Number => {
                let values = cells
                    .map(|cell| match cell {
                        Cell::Number(x) => Ok(*x),
                        Cell::Empty => Ok(f64::NAN),
                        other => Err(mismatch(other)),
                    })
                    .collect::<PyResult<Vec<f64>>>()?;
                PyArray1::from_vec(py, values).into_any()
            }
            CellKind::Count => {
                let values = cells
                    .map(|cell| match cell {
                        Cell::Count(n) => i64::try_from(*n).map_err(|_| mismatch(cell)),
                        other => Err(mismatch(other)),
                    })
                    .collect::<PyResult<Vec<i64>>>()?;
                PyArray1::from_vec(py, values).into_any()
            }
            CellKind::Text => {
                let values = cells
                    .map(|cell| match cell {
                        Cell::Text(text) => Ok(text.as_str()),
                        other => Err(mismatch(other)),
                    })
                    .collect::<PyResult<Vec<&str>>>()?;
                numpy.call_method1("array", (PyList::new(py, values)?, "str"))?
            }
        };
        columns.set_item(column.name, array)?;
    }
    Ok(columns)
}

/// Replays `scenario` (a `Scenario`, or the path of a scenario file) with its own controllers (with `report.compare_laws`, both laws), or
/// with `controller`, a Python object with an `update(measurement)` method returning a
/// `Command` (see `Command` and the package's README). With `out`, writes the outputs `run`
/// writes into that folder (`trace.csv`, `metrics.json`, the figures and, with `recording`,
/// `recording.rrd`).
///
/// Raises `KeyboardInterrupt` when Ctrl-C arrives during the run: the run stops at the next
/// period. Raises `ControllerError` (its `.result` the run up to there, outputs written) when
/// the Python controller raised, answered with something that is no command, or a command the
/// rig cannot apply; `RigError` when the plant could not be built or an output not written.
/// The world steps with the interpreter released, so rigs run in threads side by side.
#[pyfunction]
#[pyo3(signature = (scenario, controller = None, *, out = None, recording = true))]
pub fn run(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    controller: Option<Py<PyAny>>,
    out: Option<PathBuf>,
    recording: bool,
) -> PyResult<RunResult> {
    let scenario = scenario_argument(scenario, "scenario")?;
    guarded(|| {
        let scenario = &*scenario.get().inner;
        let failure = Failure::default();
        let interrupt = Interrupt::default();
        let python_controller = controller.is_some();
        let controllers: Vec<BoxedController> = match controller {
            // Python delivers signals to the main thread only: a run in another thread has
            // none to ask for, and would only take the interpreter's lock every period.
            None if on_main_thread(py)? => scenario
                .controllers()
                .into_iter()
                .map(|law| Interruptible::wrap(law, interrupt.clone()))
                .collect(),
            None => scenario.controllers(),
            Some(object) => vec![Box::new(PyController::new(
                py,
                object,
                scenario,
                failure.clone(),
                interrupt.clone(),
            )?)],
        };
        let replayed = py.detach(|| match &out {
            None => replay::replay_with(scenario, controllers, &mut ())
                .map(|runs| (runs, Vec::new()))
                .map_err(|e| e.to_string()),
            Some(dir) => {
                let viewer = if recording {
                    Viewer::File
                } else {
                    Viewer::None
                };
                outputs::runs_into(
                    scenario,
                    dir,
                    &viewer,
                    &ProgressBar::hidden(),
                    |observer, _| {
                        replay::replay_with(scenario, controllers, observer).map_err(|source| {
                            ReplayError::World {
                                scenario: scenario.path.clone(),
                                source: std::sync::Arc::new(source),
                            }
                        })
                    },
                )
                .map(|replayed| (replayed.runs, replayed.files))
                .map_err(|e| e.to_string())
            }
        });
        interrupt.raise()?;
        let (runs, files) = replayed.map_err(RigError::new_err)?;
        let result = RunResult::new(py, scenario, &runs, files)?;
        let raised = failure.lock().unwrap_or_else(|p| p.into_inner()).take();
        let failed_the_rig = runs
            .first()
            .is_some_and(|run| matches!(run.record.end, RunEnd::Controller(_)));
        if python_controller && (raised.is_some() || failed_the_rig) {
            let message = match &raised {
                Some(error) => format!(
                    "{}: the controller's update raised {}",
                    scenario.name(),
                    describe(py, error)
                ),
                None => format!(
                    "{}: {}",
                    scenario.name(),
                    result.stop_reason.clone().unwrap_or_default()
                ),
            };
            let error = ControllerError::new_err(message);
            let value = error.value(py);
            value.setattr("result", Py::new(py, result)?)?;
            if let Some(cause) = raised {
                error.set_cause(py, Some(cause));
            }
            return Err(error);
        }
        Ok(result)
    })
}
