//! The boundary between Rust and Python: the package's exceptions, and the guard that turns a
//! Rust panic into one of them, so no panic ever unwinds into the interpreter.

use std::panic::{self, AssertUnwindSafe};

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    scorbot_sim,
    ScenarioError,
    PyValueError,
    "A scenario (or a sweep folder) that cannot be used: its message is the one line the CLI \
     prints, naming the file and the key or line."
);
create_exception!(
    scorbot_sim,
    RigError,
    PyRuntimeError,
    "The rig cannot do what was asked: the plant could not be built or failed, an output could \
     not be written, the rig is closed, or its run has ended."
);
create_exception!(
    scorbot_sim,
    ControllerError,
    PyRuntimeError,
    "A Python controller failed the rig: its update raised, returned something that is not a \
     command, or a command the rig cannot apply. `.result` holds the run up to that period \
     (its outputs are written when an output folder was given); `__cause__` is the exception \
     the controller raised, if it raised."
);
create_exception!(
    scorbot_sim,
    CommandError,
    PyValueError,
    "A command the rig cannot apply (not finite, the wrong shape, not one period long, faster \
     than the arm): the rig's run ends with it, unapplied."
);
create_exception!(
    scorbot_sim,
    InternalError,
    PyRuntimeError,
    "A bug in scorbot-sim: Rust code panicked. The message is the panic's; please report it."
);

/// Runs `body`, turning a panic inside it into [`InternalError`] with the panic's message.
pub fn guarded<T>(body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match panic::catch_unwind(AssertUnwindSafe(body)) {
        Ok(result) => result,
        Err(payload) => Err(InternalError::new_err(format!(
            "scorbot-sim panicked: {}",
            scorbot_sim::runner::panic_message(payload.as_ref())
        ))),
    }
}
