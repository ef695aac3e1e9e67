//! Ctrl-C during a run: the rig stops at the next period and the caller gets the
//! `KeyboardInterrupt`, not a result and not a `ControllerError`.
//!
//! Python raises `KeyboardInterrupt` only when its own code runs on the main thread. A Python
//! controller runs Python code every period, so its `update` raises it there; the scenario's
//! own law does not, so [`Interruptible`] asks the interpreter for pending signals every
//! period. Either way the period ends the run with [`StopReason::Interrupted`], the exception
//! is kept in an [`Interrupt`], and whoever started the run raises it once the run is over.
//! Every controller that shares an `Interrupt` stops at its next period once one is kept, so
//! a batch of variants in one world stops together.

use std::sync::{Arc, Mutex};

use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use scorbot_sim::controller::{
    BoxedController, CartesianCommand, ControlStep, Controller, FrictionCompensation, Measurement,
    Phase, StopReason,
};

/// The operator's interrupt, once one arrived during a run: shared by the run's controllers.
#[derive(Clone, Default)]
pub struct Interrupt(Arc<Mutex<Option<PyErr>>>);

impl Interrupt {
    /// Keeps `error` unless an interrupt is kept already.
    pub fn keep(&self, error: PyErr) {
        self.0
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get_or_insert(error);
    }

    /// Whether an interrupt has arrived.
    pub fn arrived(&self) -> bool {
        self.0.lock().unwrap_or_else(|p| p.into_inner()).is_some()
    }

    /// The interrupt to raise, if one arrived: `Err(KeyboardInterrupt)`, else `Ok(())`.
    pub fn raise(&self) -> PyResult<()> {
        match self.0.lock().unwrap_or_else(|p| p.into_inner()).take() {
            Some(error) => Err(error),
            None => Ok(()),
        }
    }
}

/// Whether `error` is the operator's, not the controller's: an exception that is no
/// `Exception` (`KeyboardInterrupt`, `SystemExit`), which `except Exception` must not catch.
pub fn is_operators(py: Python<'_>, error: &PyErr) -> bool {
    !error.is_instance_of::<PyException>(py)
}

/// The step that ends a run on the operator's interrupt: the tool held still for one period.
pub fn interrupted_step(measurement: &Measurement, setpoint_n: f64, period_s: f64) -> ControlStep {
    ControlStep::from_command(
        measurement,
        setpoint_n,
        Phase::Stopped(StopReason::Interrupted),
        CartesianCommand::hold(period_s),
    )
}

/// A Rust controller that stops its run at the first period after Ctrl-C.
pub struct Interruptible {
    inner: BoxedController,
    interrupt: Interrupt,
}

impl Interruptible {
    /// `inner`, stopping when `interrupt` has an interrupt or the interpreter has a pending one.
    pub fn wrap(inner: BoxedController, interrupt: Interrupt) -> BoxedController {
        Box::new(Self { inner, interrupt })
    }
}

impl Controller for Interruptible {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }

    fn setpoint_n(&self) -> f64 {
        self.inner.setpoint_n()
    }

    fn friction_compensation(&self) -> FrictionCompensation {
        self.inner.friction_compensation()
    }

    fn update(&mut self, measurement: &Measurement) -> ControlStep {
        if let Err(error) = Python::attach(|py| py.check_signals()) {
            self.interrupt.keep(error);
        }
        if self.interrupt.arrived() {
            return interrupted_step(measurement, self.setpoint_n(), self.period_s());
        }
        self.inner.update(measurement)
    }
}
