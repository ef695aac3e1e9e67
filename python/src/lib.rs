//! `scorbot_sim._core`: the rig behind the Python package `scorbot_sim` (python/scorbot_sim/),
//! which re-exports everything here with its docs.
//!
//! Nothing of the simulator is written twice: scenarios load and validate through
//! `scorbot_sim::scenario`, runs go through the same run loop (`runner::Session`) and the
//! same scoring, trace, figures and recording as `scorbot-sim run`. This crate only converts:
//! Python objects and numpy arrays in, the same numbers out, and every Rust error or panic a
//! Python exception (no panic ever unwinds into the interpreter).
//!
//! SI units and the rig's frames throughout (task frame T: the workpiece plane is xy, z up;
//! sensor frame S), as in the Rust crates.

mod boundary;
mod builtin;
mod command;
mod controller;
mod interrupt;
mod measurement;
mod rig;
mod running;
mod scenario;
mod sweeping;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<boundary::ScenarioError>())?;
    m.add("RigError", py.get_type::<boundary::RigError>())?;
    m.add(
        "ControllerError",
        py.get_type::<boundary::ControllerError>(),
    )?;
    m.add("CommandError", py.get_type::<boundary::CommandError>())?;
    m.add("InternalError", py.get_type::<boundary::InternalError>())?;
    m.add(
        "MAX_TOOL_SPEED_M_S",
        scorbot_sim::runner::MAX_TOOL_SPEED_M_S,
    )?;
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<measurement::Measurement>()?;
    m.add_class::<command::Command>()?;
    m.add_class::<running::RunResult>()?;
    m.add_class::<rig::Rig>()?;
    m.add_class::<builtin::BuiltinController>()?;
    m.add_function(wrap_pyfunction!(running::run, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::as_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sweeping::sweep_run_one, m)?)?;
    m.add_function(wrap_pyfunction!(sweeping::sweep_run_batch, m)?)?;
    m.add_function(wrap_pyfunction!(sweeping::sweep_status, m)?)?;
    Ok(())
}
