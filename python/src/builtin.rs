//! `BuiltinController`: the scenario's own Rust controller, callable from Python one
//! measurement at a time, to compose with (a correction on top of the paper's law) or to
//! measure what the Python call itself costs.

use std::sync::Mutex;

use pyo3::prelude::*;
use scorbot_sim::controller::BoxedController;

use crate::boundary::{RigError, guarded};
use crate::command::Command;
use crate::measurement::Measurement;
use crate::scenario::scenario_argument;

/// The scenario's own controller (its `[controller] law`), before its first update: a
/// controller object like yours (`name`, `period_s`, `setpoint_n`, `update(measurement)`
/// returning a `Command`), so a Python controller can delegate to it.
#[pyclass(module = "scorbot_sim")]
pub struct BuiltinController {
    /// In a mutex only so the class may be shared between threads; every method takes the
    /// controller mutably, so `get_mut` reaches it without locking.
    inner: Mutex<BoxedController>,
}

impl BuiltinController {
    fn inner(&mut self) -> &mut BoxedController {
        self.inner
            .get_mut()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

#[pymethods]
impl BuiltinController {
    #[new]
    fn new(scenario: &Bound<'_, PyAny>) -> PyResult<Self> {
        let scenario = scenario_argument(scenario, "scenario")?;
        let inner = scenario
            .get()
            .inner
            .controllers()
            .into_iter()
            .next()
            .ok_or_else(|| RigError::new_err("the scenario makes no controller"))?;
        Ok(Self {
            inner: Mutex::new(inner),
        })
    }

    /// The law's name (`fuzzy`, `constant`, `pi`, `admittance`, `curvature`).
    #[getter]
    fn name(&mut self) -> String {
        self.inner().name().to_owned()
    }

    /// The control period, s.
    #[getter]
    fn period_s(&mut self) -> f64 {
        self.inner().period_s()
    }

    /// The force set point, N.
    #[getter]
    fn setpoint_n(&mut self) -> f64 {
        self.inner().setpoint_n()
    }

    /// How the law finds the wall normal under friction: `"none"`, `"velocity"` or
    /// `"estimated"` (the scenario's `controller.friction_compensation`).
    #[getter]
    fn friction_compensation(&mut self) -> &'static str {
        self.inner().friction_compensation().name()
    }

    /// The law's command for the next period from `measurement`, every field of its step
    /// filled in.
    fn update(&mut self, py: Python<'_>, measurement: &Measurement) -> PyResult<Command> {
        guarded(|| {
            let step = self.inner().update(&measurement.inner);
            Command::from_step(py, &step)
        })
    }
}
