//! A planned sweep's variants run with a Python controller, into the sweep folder's own
//! `results/<index>.json`, so `scorbot-sim sweep status` and `sweep report` read them as their
//! own. The package's `run_sweep` spreads the variants over processes, one per core, each
//! stepping its share three to a rapier world as `sweep run` does.

use std::path::PathBuf;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use scorbot_sim::lockstep;
use scorbot_sim::replay::ControllerOrigin;
use scorbot_sim::sweep::outcome::SweepDir;

use crate::boundary::{RigError, ScenarioError, guarded};
use crate::controller::PyControllerSource;
use crate::interrupt::Interrupt;

/// Runs variant `index` of the sweep planned in `directory` (by `scorbot-sim sweep plan`)
/// with the controller `factory(scenario)` makes, unless it has a result already; writes
/// `results/<index>.json` as `sweep run-one` does. Returns `(result, ran_now)`, `result` the
/// JSON document as a dict. A controller that raises or fails the rig counts as a variant
/// whose run could not be made, as in `sweep run`; with `retry_failed` such a variant runs
/// again. The result names the factory as `scorbot_sim.sweeping.controller_origin` does. Ctrl-C
/// stops the run at the next period, keeps no result and raises `KeyboardInterrupt`.
#[pyfunction]
#[pyo3(signature = (directory, index, factory, retry_failed = false))]
pub fn sweep_run_one(
    py: Python<'_>,
    directory: PathBuf,
    index: usize,
    factory: Py<PyAny>,
    retry_failed: bool,
) -> PyResult<(Py<PyDict>, bool)> {
    guarded(|| {
        let sweep = SweepDir::open_for_one(&directory)
            .map_err(|e| ScenarioError::new_err(e.to_string()))?;
        let source = source(py, factory)?;
        let ran = py.detach(|| sweep.run_one(index, &source, retry_failed));
        source.interrupt.raise()?;
        let (result, ran) = ran.map_err(|e| RigError::new_err(e.to_string()))?;
        let text = serde_json::to_string(&result).map_err(|e| RigError::new_err(e.to_string()))?;
        let dict = py
            .import("json")?
            .call_method1("loads", (text,))?
            .cast_into::<PyDict>()?;
        Ok((dict.unbind(), ran))
    })
}

/// Runs the variants `indices` of the sweep planned in `directory` with the controllers
/// `factory(scenario)` makes, as `sweep run` runs a worker's share: up to `batch` (1 to 3) in
/// one rapier world, each result bit for bit the one `sweep_run_one` gives, written to
/// `results/<index>.json` as its variant ends; a variant with a result is skipped (unless
/// `retry_failed` and its run could not be made). Returns
/// `(index, passed, ran_now)` for each, in the order they ended. Raises `RigError` for the
/// first variant whose result could not be kept, after the others are done; on Ctrl-C, every
/// run under way stops at its next period, keeps no result, and `KeyboardInterrupt` is
/// raised. Results name the factory as for `sweep_run_one`.
#[pyfunction]
#[pyo3(signature = (directory, indices, factory, batch = lockstep::MAX_BATCH, retry_failed = false))]
pub fn sweep_run_batch(
    py: Python<'_>,
    directory: PathBuf,
    indices: Vec<usize>,
    factory: Py<PyAny>,
    batch: usize,
    retry_failed: bool,
) -> PyResult<Vec<(usize, bool, bool)>> {
    guarded(|| {
        if !(1..=lockstep::MAX_BATCH).contains(&batch) {
            return Err(PyValueError::new_err(format!(
                "batch must be from 1 to {}, not {batch}",
                lockstep::MAX_BATCH
            )));
        }
        let sweep = SweepDir::open_for_one(&directory)
            .map_err(|e| ScenarioError::new_err(e.to_string()))?;
        let source = source(py, factory)?;
        let (ended, first_error) =
            py.detach(|| {
                let (mut ended, mut first_error) = (Vec::new(), None);
                sweep.run_batch(&indices, &source, batch, retry_failed, |index, outcome| {
                    match outcome {
                        Ok((result, ran)) => ended.push((index, result.pass, ran)),
                        Err(error) => {
                            first_error.get_or_insert(error.to_string());
                        }
                    }
                });
                (ended, first_error)
            });
        source.interrupt.raise()?;
        match first_error {
            Some(error) => Err(RigError::new_err(error)),
            None => Ok(ended),
        }
    })
}

/// The controllers `factory` makes, named as `scorbot_sim.sweeping.controller_origin` names
/// them (their qualified name, a digest of their parameters, the replay command).
fn source(py: Python<'_>, factory: Py<PyAny>) -> PyResult<PyControllerSource> {
    let (name, replay) = py
        .import("scorbot_sim.sweeping")?
        .getattr("controller_origin")?
        .call1((factory.bind(py),))?
        .extract()?;
    Ok(PyControllerSource {
        factory,
        origin: ControllerOrigin { name, replay },
        interrupt: Interrupt::default(),
    })
}

/// The state of the sweep planned in `directory`, as `sweep status` counts it: `count`,
/// `done` (variants whose run was made), `passed` (of those), `failed` (indices whose run
/// could not be made) and `missing` (indices without a result).
#[pyfunction]
pub fn sweep_status(py: Python<'_>, directory: PathBuf) -> PyResult<Py<PyDict>> {
    guarded(|| {
        let sweep =
            SweepDir::open(&directory).map_err(|e| ScenarioError::new_err(e.to_string()))?;
        let status = sweep.status();
        let dict = PyDict::new(py);
        dict.set_item("count", sweep.sweep.count)?;
        dict.set_item("done", status.done)?;
        dict.set_item("passed", status.passed)?;
        dict.set_item("failed", status.failed)?;
        dict.set_item("missing", status.missing)?;
        Ok(dict.unbind())
    })
}
