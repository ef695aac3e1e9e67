//! `Command`: what a Python controller answers a measurement with, and how the rig reads it
//! (a `Command`, or any object with the same attributes) into the control step the run loop
//! applies and records.

use std::collections::HashSet;
use std::sync::{Mutex, OnceLock};

use nalgebra::{Vector2, Vector3};
use numpy::{AllowTypeChange, PyArrayLike1};
use pyo3::exceptions::{PyAttributeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use scorbot_sim::controller::{
    CartesianCommand, ControlStep, FinishReason, Measurement, Phase, StopReason,
};

/// The phases a command may name, as the trace writes them apart from the two finishes.
pub const PHASES: [&str; 6] = [
    "approach",
    "tracking",
    "recovering",
    "loop_closed",
    "travel_done",
    "stopped",
];

/// A controller's answer to one measurement: move the tool centre by `displacement_t` (task
/// frame T, m, shape (3,)) over the next period, and say what the controller is doing.
///
/// `phase` is one of `"approach"` (looking for the wall), `"tracking"` (in contact: these
/// periods' tool centres and forces rebuild the workpiece path), `"recovering"` (contact
/// lost), `"loop_closed"` or `"travel_done"` (done: the run ends, completed), `"stopped"` (a
/// safety stop: the run ends, not completed, with `stop_reason`). `duration_s` defaults to
/// the controller's period and must equal it. The rest is what the trace records, each
/// worked out from the measurement and the displacement when left `None`: the controlled
/// force `normal_force_n` (|F| in plane), the error `error_n` (set point − force, N), the wall
/// normal `wall_normal_t` (unit, from the wall into the pocket, shape (2,); the force's
/// direction), `normal_step_m` (the displacement's part toward the wall) and `feed_m_s` (its
/// part along the wall, per second), and `travelled_m` (0).
///
/// A built-in law's command (`BuiltinController.update`) also carries what its law estimated
/// (friction, contact stiffness), which the rig's path rebuild reads and a command built in
/// Python cannot state; `corrected(delta_t)` moves such a command and keeps it.
#[pyclass(module = "scorbot_sim", frozen)]
pub struct Command {
    #[pyo3(get)]
    displacement_t: Py<PyAny>,
    #[pyo3(get)]
    phase: String,
    #[pyo3(get)]
    duration_s: Option<f64>,
    #[pyo3(get)]
    stop_reason: Option<String>,
    #[pyo3(get)]
    wall_normal_t: Option<Py<PyAny>>,
    #[pyo3(get)]
    normal_force_n: Option<f64>,
    #[pyo3(get)]
    error_n: Option<f64>,
    #[pyo3(get)]
    normal_step_m: Option<f64>,
    #[pyo3(get)]
    feed_m_s: Option<f64>,
    #[pyo3(get)]
    travelled_m: Option<f64>,
    /// The built-in law's whole step, when the command is one (not seen from Python).
    law_step: Option<ControlStep>,
}

#[pymethods]
impl Command {
    #[new]
    #[pyo3(signature = (
        displacement_t, phase, *, duration_s = None, stop_reason = None,
        wall_normal_t = None, normal_force_n = None, error_n = None, normal_step_m = None,
        feed_m_s = None, travelled_m = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        displacement_t: Py<PyAny>,
        phase: String,
        duration_s: Option<f64>,
        stop_reason: Option<String>,
        wall_normal_t: Option<Py<PyAny>>,
        normal_force_n: Option<f64>,
        error_n: Option<f64>,
        normal_step_m: Option<f64>,
        feed_m_s: Option<f64>,
        travelled_m: Option<f64>,
    ) -> PyResult<Self> {
        if !PHASES.contains(&phase.as_str()) {
            return Err(unknown_phase(&phase));
        }
        Ok(Self {
            displacement_t,
            phase,
            duration_s,
            stop_reason,
            wall_normal_t,
            normal_force_n,
            error_n,
            normal_step_m,
            feed_m_s,
            travelled_m,
            law_step: None,
        })
    }

    /// This built-in law's command moved by `delta_t` (m, task frame T, shape (3,)) over the
    /// same period: the displacement `delta_t` more, the normal step and the feed moved by
    /// its parts toward the wall and along it (the law's wall normal), and everything else
    /// the law reported kept, its friction and stiffness estimates included: how a residual
    /// corrects a law. A `ValueError` for a command that is no built-in law's.
    fn corrected(&self, py: Python<'_>, delta_t: &Bound<'_, PyAny>) -> PyResult<Self> {
        let Some(mut step) = self.law_step else {
            return Err(PyValueError::new_err(
                "only a built-in law's command (BuiltinController.update) can be corrected",
            ));
        };
        let delta = Vector3::from(vector::<3>(delta_t, "delta_t")?);
        let normal = step.wall_normal_t;
        let along_wall = |d: &Vector3<f64>| {
            let d = d.xy();
            (d - normal * d.dot(&normal)).norm()
        };
        let before = along_wall(&step.command.displacement_t);
        step.command.displacement_t += delta;
        step.normal_step_m -= delta.xy().dot(&normal);
        step.feed_m_s +=
            (along_wall(&step.command.displacement_t) - before) / step.command.duration_s;
        Self::from_step(py, &step)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let displacement = self
            .displacement_t
            .bind(py)
            .repr()
            .map_or_else(|_| "?".to_owned(), |r| r.to_string());
        format!("Command({displacement}, phase={:?})", self.phase)
    }
}

fn unknown_phase(phase: &str) -> PyErr {
    PyValueError::new_err(format!(
        "phase {phase:?} is not one of {}",
        PHASES.map(|p| format!("{p:?}")).join(", ")
    ))
}

/// The time a run of recovering periods began, for [`Phase::Recovering`]'s `since_s`.
#[derive(Debug, Default, Clone, Copy)]
pub struct RecoveringSince(Option<f64>);

impl RecoveringSince {
    fn phase_at(&mut self, recovering: bool, time_s: f64) -> Option<f64> {
        if recovering {
            Some(*self.0.get_or_insert(time_s))
        } else {
            self.0 = None;
            None
        }
    }
}

/// What the rig needs to read a command: the measurement it answers, the controller's set
/// point (N) and period (s).
pub struct Context<'a> {
    pub measurement: &'a Measurement,
    pub setpoint_n: f64,
    pub period_s: f64,
}

/// Reads `answer` (a `Command`, or any object with its attributes) into the step the run
/// loop applies. A malformed answer is a `TypeError` or `ValueError` naming the attribute;
/// numbers the rig cannot apply (not finite, too fast) pass through, for the run loop's own
/// checks to refuse with the CLI's words.
pub fn read_step(
    answer: &Bound<'_, PyAny>,
    context: &Context<'_>,
    since: &mut RecoveringSince,
) -> PyResult<ControlStep> {
    let attribute = |name: &str| attribute(answer, name);
    let number = |name: &str| number(answer, name);
    let displacement = attribute("displacement_t")?.ok_or_else(|| {
        let kind = answer
            .get_type()
            .name()
            .map_or_else(|_| "?".to_owned(), |n| n.to_string());
        PyTypeError::new_err(format!(
            "a controller's update must return a scorbot_sim.Command (or an object with its \
             displacement_t and phase), not {kind}"
        ))
    })?;
    let displacement: [f64; 3] = vector(&displacement, "displacement_t")?;
    let phase_name: String = match attribute("phase")? {
        Some(phase) => phase.extract().map_err(|_| {
            PyTypeError::new_err(format!("the command's phase must be a str, not {phase}"))
        })?,
        None => return Err(PyValueError::new_err("the command has no phase")),
    };
    let time_s = context.measurement.time_s;
    let recovering = since.phase_at(phase_name == "recovering", time_s);
    let phase = match phase_name.as_str() {
        "approach" => Phase::Approach,
        "tracking" => Phase::Tracking,
        "recovering" => Phase::Recovering {
            since_s: recovering.unwrap_or(time_s),
        },
        "loop_closed" => Phase::Finished(FinishReason::LoopClosed),
        "travel_done" => Phase::Finished(FinishReason::TravelDone),
        "stopped" => {
            let reason: Option<String> = attribute("stop_reason")?
                .map(|r| r.str().map(|s| s.to_string()))
                .transpose()?;
            Phase::Stopped(StopReason::Other(interned(
                reason.unwrap_or_else(|| "stopped by the controller".to_owned()),
            )))
        }
        other => return Err(unknown_phase(other)),
    };
    let command = CartesianCommand {
        displacement_t: Vector3::from(displacement),
        duration_s: number("duration_s")?.unwrap_or(context.period_s),
    };
    let mut step =
        ControlStep::from_command(context.measurement, context.setpoint_n, phase, command);
    if let Some(normal) = attribute("wall_normal_t")? {
        let [x, y]: [f64; 2] = vector(&normal, "wall_normal_t")?;
        step.wall_normal_t = Vector2::new(x, y);
    }
    if let Some(force) = number("normal_force_n")? {
        step.normal_force_n = force;
        step.error_n = context.setpoint_n - force;
    }
    if let Some(error) = number("error_n")? {
        step.error_n = error;
    }
    if let Some(step_m) = number("normal_step_m")? {
        step.normal_step_m = step_m;
    }
    if let Some(feed) = number("feed_m_s")? {
        step.feed_m_s = feed;
    }
    if let Some(travelled) = number("travelled_m")? {
        step.travelled_m = travelled;
    }
    if let Ok(command) = answer.cast::<Command>()
        && let Some(law) = command.get().law_step
    {
        step.friction = law.friction;
        step.stiffness = law.stiffness;
    }
    Ok(step)
}

/// The attribute `name` of `answer`, `None` where it has none or it is `None`; an
/// attribute that raises anything but `AttributeError` raises.
fn attribute<'py>(answer: &Bound<'py, PyAny>, name: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
    match answer.getattr(name) {
        Ok(value) if value.is_none() => Ok(None),
        Ok(value) => Ok(Some(value)),
        Err(error) if error.is_instance_of::<PyAttributeError>(answer.py()) => Ok(None),
        Err(error) => Err(error),
    }
}

/// The number at attribute `name` of `answer`, if it has one; a `TypeError` if it is no number.
fn number(answer: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<f64>> {
    attribute(answer, name)?
        .map(|v| {
            v.extract::<f64>().map_err(|_| {
                PyTypeError::new_err(format!("the command's {name} must be a number, not {v}"))
            })
        })
        .transpose()
}

/// `value` as `N` numbers (a sequence or a 1-D array), or a `ValueError` naming the attribute
/// and the shape it has.
fn vector<const N: usize>(value: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; N]> {
    let wrong = || {
        let shape = value
            .getattr("shape")
            .and_then(|s| s.repr().map(|r| r.to_string()))
            .unwrap_or_else(|_| {
                value
                    .repr()
                    .map_or_else(|_| "?".to_owned(), |r| r.to_string())
            });
        PyValueError::new_err(format!(
            "the command's {name} must be {N} numbers (shape ({N},)), got {shape}"
        ))
    };
    let array = value
        .extract::<PyArrayLike1<'_, f64, AllowTypeChange>>()
        .map_err(|_| wrong())?;
    let slice = array.as_slice().map_err(|_| wrong())?;
    <[f64; N]>::try_from(slice).map_err(|_| wrong())
}

/// A controller's own stop reason with the `'static` lifetime a phase carries: each distinct
/// text is kept once for the process, so a controller that stops for the same reason in every
/// run leaks nothing more.
fn interned(reason: String) -> &'static str {
    static REASONS: OnceLock<Mutex<HashSet<&'static str>>> = OnceLock::new();
    let mut reasons = REASONS
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(known) = reasons.get(reason.as_str()) {
        return known;
    }
    let leaked: &'static str = Box::leak(reason.into_boxed_str());
    reasons.insert(leaked);
    leaked
}

impl Command {
    /// The command a Rust controller's `step` answered with, as Python sees it.
    pub fn from_step(py: Python<'_>, step: &ControlStep) -> PyResult<Self> {
        let (phase, stop_reason) = match step.phase {
            Phase::Approach => ("approach", None),
            Phase::Tracking => ("tracking", None),
            Phase::Recovering { .. } => ("recovering", None),
            Phase::Finished(FinishReason::LoopClosed) => ("loop_closed", None),
            Phase::Finished(FinishReason::TravelDone) => ("travel_done", None),
            Phase::Stopped(reason) => ("stopped", Some(reason.to_string())),
        };
        let array = |values: &[f64]| numpy::PyArray1::from_slice(py, values).into_any().unbind();
        Ok(Self {
            displacement_t: array(step.command.displacement_t.as_slice()),
            phase: phase.to_owned(),
            duration_s: Some(step.command.duration_s),
            stop_reason,
            wall_normal_t: Some(array(step.wall_normal_t.as_slice())),
            normal_force_n: Some(step.normal_force_n),
            error_n: Some(step.error_n),
            normal_step_m: Some(step.normal_step_m),
            feed_m_s: Some(step.feed_m_s),
            travelled_m: Some(step.travelled_m),
            law_step: Some(*step),
        })
    }
}
