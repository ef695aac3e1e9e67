//! `Rig`: the scenario's plant step by step, behind the hardware interface the controller
//! sees, with the rig's rules kept (the run loop's `Session`): read a measurement, write a
//! command, read the simulation-only ground truth apart, score what has been recorded.

use std::sync::{Mutex, MutexGuard, TryLockError};
use std::time::Instant;

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use scorbot_sim::controller::{FrictionCompensation, Measurement};
use scorbot_sim::replay::{self, ScenarioPlant};
use scorbot_sim::report::RunCost;
use scorbot_sim::runner::{GroundTruth, RunEnd, Session};

use crate::boundary::{CommandError, RigError, guarded};
use crate::command::{Context, RecoveringSince, read_step};
use crate::controller::compensation_named;
use crate::measurement;
use crate::running::RunResult;
use crate::scenario::{Scenario, scenario_argument};

/// The plant of `scenario` (the rapier world, or the ideal spring wall), at its start, driven
/// one control period at a time: `read()` a measurement, `write(command)` the answer, again,
/// until the run ends (the command's phase finishes or stops it, the time limit, a command
/// the rig cannot apply). `truth()` is what only a simulator knows; `score()` judges the
/// periods recorded so far as `run` judges a whole run. Use it as a context manager, or
/// `close()` it.
///
/// The world steps with the interpreter released, so rigs in several threads run side by
/// side. One rig serves one thread at a time: a call while another thread's call is under
/// way raises `RigError`.
#[pyclass(module = "scorbot_sim", frozen)]
pub struct Rig {
    scenario: Py<Scenario>,
    law: String,
    setpoint_n: f64,
    /// How the law driving it finds the wall normal under friction.
    compensation: FrictionCompensation,
    /// What the calls change, behind a lock that a second thread's call finds taken.
    state: Mutex<RigState>,
}

/// What a rig's calls change.
struct RigState {
    /// `None` once closed.
    session: Option<Session<ScenarioPlant>>,
    since: RecoveringSince,
    /// Wall-clock time spent reading and writing the plant, s: the run's cost as `run`
    /// reports it, without the caller's own time between calls.
    busy_s: f64,
}

impl Rig {
    /// The rig's state, or `RigError` while another thread's call holds it.
    fn state(&self) -> PyResult<MutexGuard<'_, RigState>> {
        match self.state.try_lock() {
            Ok(state) => Ok(state),
            Err(TryLockError::Poisoned(poisoned)) => Ok(poisoned.into_inner()),
            Err(TryLockError::WouldBlock) => Err(RigError::new_err(
                "the rig is in use by another thread's call: one Rig serves one thread at a time (open a Rig for each thread)",
            )),
        }
    }
}

impl RigState {
    fn session(&mut self) -> PyResult<&mut Session<ScenarioPlant>> {
        self.session
            .as_mut()
            .ok_or_else(|| RigError::new_err("the rig is closed"))
    }
}

/// The error for a call on a run that has ended, with how it ended.
fn ended(end: &RunEnd) -> PyErr {
    let how = end
        .stop_reason()
        .unwrap_or_else(|| end.finish_name().unwrap_or("completed").to_owned());
    RigError::new_err(format!("the run has ended ({how}); open a new Rig"))
}

#[pymethods]
impl Rig {
    /// Opens the plant of `scenario` (a `Scenario`, or the path of a scenario file) at its
    /// start (the rapier world settled and tared).
    /// `law` names the run in the trace and the metrics; `setpoint_n` is the force the run
    /// is scored against (default: the scenario's); `friction_compensation` (`"none"`,
    /// `"velocity"`, `"estimated"`) is how the law driving it finds the wall normal, for the
    /// metrics' friction figures.
    #[new]
    #[pyo3(signature = (scenario, *, law = "python".to_owned(), setpoint_n = None, friction_compensation = "none"))]
    fn new(
        py: Python<'_>,
        scenario: &Bound<'_, PyAny>,
        law: String,
        setpoint_n: Option<f64>,
        friction_compensation: &str,
    ) -> PyResult<Self> {
        let compensation = compensation_named(friction_compensation)?;
        let scenario = scenario_argument(scenario, "scenario")?;
        guarded(|| {
            let inner = scenario.get().inner.clone();
            let plant = py
                .detach(|| replay::plant(&inner))
                .map_err(|e| RigError::new_err(format!("{}: {e}", inner.path.display())))?;
            let setpoint_n = setpoint_n.unwrap_or_else(|| inner.setpoint_n());
            let session = Session::new(plant, inner.period_s(), setpoint_n, inner.max_duration_s);
            if let Some(end) = session.end() {
                return Err(RigError::new_err(end.stop_reason().unwrap_or_default()));
            }
            Ok(Self {
                scenario,
                law,
                setpoint_n,
                compensation,
                state: Mutex::new(RigState {
                    session: Some(session),
                    since: RecoveringSince::default(),
                    busy_s: 0.0,
                }),
            })
        })
    }

    /// The control period, s: every command spans exactly one.
    #[getter]
    fn period_s(&self) -> PyResult<f64> {
        Ok(self.state()?.session()?.period_s())
    }

    /// The force set point the run is scored against, N.
    #[getter]
    fn setpoint_n(&self) -> f64 {
        self.setpoint_n
    }

    /// How the run ended (`"loop closed"`, a stop reason, the time limit), or `None` while it
    /// goes on.
    #[getter]
    fn ended(&self) -> PyResult<Option<String>> {
        Ok(self.state()?.session()?.end().map(|end| {
            end.stop_reason()
                .unwrap_or_else(|| end.finish_name().unwrap_or("completed").to_owned())
        }))
    }

    /// Whether the run ended meeting its goal (a finish).
    #[getter]
    fn completed(&self) -> PyResult<bool> {
        Ok(self
            .state()?
            .session()?
            .end()
            .is_some_and(RunEnd::completed))
    }

    /// The periods recorded so far.
    #[getter]
    fn periods(&self) -> PyResult<usize> {
        Ok(self.state()?.session()?.rows().len())
    }

    /// Reads the measurement that starts the next period (the same one again until a command
    /// answers it). Raises `RigError` once the run has ended, or when the rig is closed.
    fn read(&self) -> PyResult<measurement::Measurement> {
        guarded(|| {
            let started = Instant::now();
            let mut state = self.state()?;
            let read = match state.session()?.read() {
                Ok(inner) => Ok(measurement::Measurement { inner }),
                Err(end) => Err(ended(end)),
            };
            state.busy_s += started.elapsed().as_secs_f64();
            read
        })
    }

    /// Applies `command` (a `Command`, or an object with its attributes) over the next
    /// period, answering the last measurement read (read first if none was). The rig checks
    /// it as `run` does: a command that is not finite, not one period long or faster than
    /// the arm raises `CommandError` and ends the run unapplied; a malformed command raises
    /// `TypeError` or `ValueError` and ends nothing. A `"loop_closed"`, `"travel_done"` or
    /// `"stopped"` phase ends the run after this period.
    fn write(&self, py: Python<'_>, command: &Bound<'_, PyAny>) -> PyResult<()> {
        guarded(|| {
            let started = Instant::now();
            let setpoint_n = self.setpoint_n;
            let mut state = self.state()?;
            let mut since = state.since;
            let session = state.session()?;
            let measurement: Measurement = session.read().map_err(ended)?;
            let context = Context {
                measurement: &measurement,
                setpoint_n,
                period_s: session.period_s(),
            };
            let step = read_step(command, &context, &mut since)?;
            let applied = py.detach(|| session.apply(&step).map(|_| ()).map_err(|end| end.clone()));
            state.since = since;
            state.busy_s += started.elapsed().as_secs_f64();
            match applied {
                Ok(()) => Ok(()),
                Err(RunEnd::Controller(reason)) => Err(CommandError::new_err(reason)),
                Err(end) => Err(ended(&end)),
            }
        })
    }

    /// What only a simulator knows, now (at the measurement `read` gives next), task frame T:
    /// `contact_force_t` (the force the wall exerts on the probe, N, shape (3,)),
    /// `probe_centre_t` (where the probe's centre really is, m, shape (3,)), and against the
    /// exact wall: `wall_point_t` (the wall point nearest the probe's centre, m, shape (2,):
    /// where the probe touches the wall when in contact), `wall_s_m` (its arc length along
    /// the contour, m), `wall_gap_m` (the probe surface's distance from the wall, m: 0 on the
    /// exact tool path, negative into the wall) and `wall_normal_t` (the wall's unit normal
    /// there, into the pocket, shape (2,)).
    fn truth<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let scenario = self.scenario.get().inner.clone();
        let mut state = self.state()?;
        let session = state.session()?;
        let plant = session.hardware();
        let force = plant.true_contact_force_t();
        let centre = plant.true_probe_centre_t();
        let nearest = scenario.workpiece.contour().closest_point(centre.xy());
        let truth = PyDict::new(py);
        truth.set_item(
            "contact_force_t",
            PyArray1::from_slice(py, force.as_slice()),
        )?;
        truth.set_item(
            "probe_centre_t",
            PyArray1::from_slice(py, centre.coords.as_slice()),
        )?;
        truth.set_item(
            "wall_point_t",
            PyArray1::from_slice(py, nearest.point.coords.as_slice()),
        )?;
        truth.set_item("wall_s_m", nearest.s)?;
        truth.set_item(
            "wall_gap_m",
            -nearest.signed_distance - scenario.tool_radius_m,
        )?;
        truth.set_item(
            "wall_normal_t",
            PyArray1::from_slice(py, nearest.inward_normal.as_slice()),
        )?;
        Ok(truth)
    }

    /// The periods recorded so far judged and scored as `run` does a whole run (a run still
    /// going reads `not finished` in `stop_reason`).
    fn score(&self, py: Python<'_>) -> PyResult<RunResult> {
        guarded(|| {
            let scenario = self.scenario.get().inner.clone();
            let law = self.law.clone();
            let mut state = self.state()?;
            let wall_time_s = state.busy_s;
            let session = state.session()?;
            let cost = RunCost {
                physics_steps: session.hardware().physics_steps(),
                wall_time_s,
            };
            let run = replay::law_run(
                &scenario,
                law,
                self.compensation,
                session.record(),
                Some(cost),
            );
            RunResult::new(py, &scenario, &[run], Vec::new())
        })
    }

    /// Closes the rig; every call after raises `RigError`.
    fn close(&self) -> PyResult<()> {
        self.state()?.session = None;
        Ok(())
    }

    fn __enter__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    fn __exit__(
        &self,
        _kind: Option<Bound<'_, PyAny>>,
        _value: Option<Bound<'_, PyAny>>,
        _traceback: Option<Bound<'_, PyAny>>,
    ) -> PyResult<bool> {
        self.close()?;
        Ok(false)
    }
}
