//! A controller written in Python, run by the rig's own loop: an object with an
//! `update(measurement)` method returning a `Command`, seen by the rig as any other
//! [`Controller`], so its timing, trace, metrics, figures and recording are the ones
//! `scorbot-sim run` makes.

use std::panic;
use std::sync::{Arc, Mutex};

use pyo3::prelude::*;
use scorbot_sim::controller::{
    BoxedController, ControlStep, Controller, FrictionCompensation, Measurement,
};
use scorbot_sim::replay::{ControllerOrigin, ControllerSource};

use crate::command::{Context, RecoveringSince, read_step};
use crate::interrupt::{Interrupt, interrupted_step, is_operators};
use crate::measurement;
use crate::scenario::Scenario;

/// The first failure of a Python controller: the exception its `update` raised, or the
/// error its answer made, kept for whoever started the run to raise.
pub type Failure = Arc<Mutex<Option<PyErr>>>;

/// A Python object driven as a [`Controller`].
///
/// Read once, when the run starts: `name` (default: the object's class name), `period_s`
/// (default: the scenario's), `setpoint_n` (default: the scenario's) and
/// `friction_compensation` (`"none"`, the default, `"velocity"` or `"estimated"`: how the law
/// finds the wall normal under friction, for the metrics' friction figures). Every period:
/// `update(measurement)`. When `update` raises or answers with no command, the period's
/// failure is kept in [`Failure`] and the run ends there as any controller that fails the
/// rig does (`controller: panicked at t = … s: …`, the rig's words for it). When `update`
/// raises what is no `Exception` (Ctrl-C's `KeyboardInterrupt`), or another controller of its
/// [`Interrupt`] was interrupted, the run stops there as the operator's, the exception kept
/// in the `Interrupt`.
pub struct PyController {
    object: Py<PyAny>,
    name: String,
    period_s: f64,
    setpoint_n: f64,
    compensation: FrictionCompensation,
    since: RecoveringSince,
    failure: Failure,
    interrupt: Interrupt,
}

impl PyController {
    /// Wraps `object` for a run of `scenario`; `failure` receives its first failure,
    /// `interrupt` the operator's interrupt.
    pub fn new(
        py: Python<'_>,
        object: Py<PyAny>,
        scenario: &scorbot_sim::scenario::Scenario,
        failure: Failure,
        interrupt: Interrupt,
    ) -> PyResult<Self> {
        let bound = object.bind(py);
        if !bound.hasattr("update")? {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "a controller needs an update(measurement) method; {} has none",
                type_name(bound)
            )));
        }
        let name = match bound.getattr("name") {
            Ok(name) if !name.is_none() => name.str()?.to_string(),
            _ => type_name(bound),
        };
        let number = |attribute: &str, default: f64| -> PyResult<f64> {
            match bound.getattr(attribute) {
                Ok(value) if !value.is_none() => value.extract(),
                _ => Ok(default),
            }
        };
        let compensation = match bound.getattr("friction_compensation") {
            Ok(value) if !value.is_none() => compensation_named(&value.str()?.to_string())?,
            _ => FrictionCompensation::None,
        };
        Ok(Self {
            name,
            period_s: number("period_s", scenario.period_s())?,
            setpoint_n: number("setpoint_n", scenario.setpoint_n())?,
            compensation,
            since: RecoveringSince::default(),
            failure,
            interrupt,
            object,
        })
    }
}

/// The friction compensation called `name` (`none`, `velocity`, `estimated`), or a
/// `ValueError` listing them.
pub fn compensation_named(name: &str) -> PyResult<FrictionCompensation> {
    let all = [
        FrictionCompensation::None,
        FrictionCompensation::Velocity,
        FrictionCompensation::Estimated,
    ];
    all.into_iter().find(|c| c.name() == name).ok_or_else(|| {
        let names: Vec<&str> = all.iter().map(|c| c.name()).collect();
        pyo3::exceptions::PyValueError::new_err(format!(
            "friction_compensation {name:?} is not one of {}",
            names.join(", ")
        ))
    })
}

fn type_name(object: &Bound<'_, PyAny>) -> String {
    object
        .get_type()
        .name()
        .map_or_else(|_| "object".to_owned(), |n| n.to_string())
}

impl Controller for PyController {
    fn name(&self) -> &str {
        &self.name
    }

    fn period_s(&self) -> f64 {
        self.period_s
    }

    fn setpoint_n(&self) -> f64 {
        self.setpoint_n
    }

    fn friction_compensation(&self) -> FrictionCompensation {
        self.compensation
    }

    fn update(&mut self, m: &Measurement) -> ControlStep {
        if self.interrupt.arrived() {
            return interrupted_step(m, self.setpoint_n, self.period_s);
        }
        let answered = Python::attach(|py| {
            let context = Context {
                measurement: m,
                setpoint_n: self.setpoint_n,
                period_s: self.period_s,
            };
            self.object
                .bind(py)
                .call_method1("update", (measurement::Measurement { inner: *m },))
                .and_then(|answer| read_step(&answer, &context, &mut self.since))
                .map_err(|error| {
                    if is_operators(py, &error) {
                        self.interrupt.keep(error);
                        return None;
                    }
                    let message = describe(py, &error);
                    let mut failure = self.failure.lock().unwrap_or_else(|p| p.into_inner());
                    failure.get_or_insert(error);
                    Some(message)
                })
        });
        match answered {
            Ok(step) => step,
            Err(None) => interrupted_step(m, self.setpoint_n, self.period_s),
            // The run loop ends the run on a controller that unwinds, with this message; no
            // panic hook runs, and the unwinding stays inside the run loop's guard.
            Err(Some(message)) => panic::resume_unwind(Box::new(message)),
        }
    }
}

/// A Python exception in one line: `TypeName: message`.
pub fn describe(py: Python<'_>, error: &PyErr) -> String {
    let kind = error
        .get_type(py)
        .name()
        .map_or_else(|_| "Exception".to_owned(), |n| n.to_string());
    format!("{kind}: {}", error.value(py)).replace('\n', " ")
}

/// Python controllers for sweeps: `factory(scenario)` makes a fresh controller for each
/// variant's scenario; `origin` names the factory in the results (its qualified name and
/// parameter digest, and the command that replays a variant with it); all its controllers
/// share one `interrupt`.
pub struct PyControllerSource {
    pub factory: Py<PyAny>,
    pub origin: ControllerOrigin,
    pub interrupt: Interrupt,
}

impl ControllerSource for PyControllerSource {
    fn origin(&self) -> Option<ControllerOrigin> {
        Some(self.origin.clone())
    }

    fn controllers(
        &self,
        scenario: &scorbot_sim::scenario::Scenario,
    ) -> Result<Vec<BoxedController>, String> {
        Python::attach(|py| {
            let made = self
                .factory
                .bind(py)
                .call1((Scenario::new(scenario.clone()),))
                .and_then(|object| {
                    let failure = Failure::default();
                    let interrupt = self.interrupt.clone();
                    PyController::new(py, object.unbind(), scenario, failure, interrupt)
                });
            match made {
                Ok(controller) => Ok(vec![Box::new(controller) as BoxedController]),
                Err(error) => Err(format!(
                    "the controller factory raised {}",
                    describe(py, &error)
                )),
            }
        })
    }
}
