//! What the rig does with a controller that goes wrong: a law that holds still, then, once
//! half a second has passed, makes the mistake the `FAULT` environment variable names.
//!
//! ```sh
//! FAULT=nan cargo run --release --example faulty_controller -- run scenarios/fig08_path.toml
//! ```
//!
//! | `FAULT` | the mistake | what the rig does |
//! |---|---|---|
//! | `nan` | a NaN displacement | ends the run: "controller: its command at t = … s is not finite …" |
//! | `fast` | 2 m/s, past the arm's 1000 mm/s | ends the run: "… faster than the rig's limit of 1000 mm/s" |
//! | `panic` | panics in `update` | ends the run: "controller: panicked at t = … s: …" |
//! | `never` | never finishes | ends the run at the scenario's `run.max_duration_s` |
//!
//! Each run still writes its outputs (trace, metrics, figures, recording) up to the fault, and
//! exits 1; `sweep` counts such a variant as one that could not run, and carries on.

use std::process::ExitCode;

use nalgebra::Vector3;
use scorbot_control::{
    BoxedController, CartesianCommand, ControlStep, Controller, Measurement, Phase,
};
use scorbot_sim::scenario::Scenario;

/// The mistakes this controller can make.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Fault {
    Nan,
    Fast,
    Panic,
    Never,
}

impl Fault {
    fn from_name(name: &str) -> Option<Self> {
        match name {
            "nan" => Some(Self::Nan),
            "fast" => Some(Self::Fast),
            "panic" => Some(Self::Panic),
            "never" => Some(Self::Never),
            _ => None,
        }
    }
}

/// Holds still for half a second, then makes its mistake.
#[derive(Debug, Clone)]
struct Faulty {
    fault: Fault,
    period_s: f64,
    setpoint_n: f64,
}

/// When the mistake is made, s.
const FAULT_AT_S: f64 = 0.5;

impl Controller for Faulty {
    fn name(&self) -> &str {
        "faulty"
    }

    fn period_s(&self) -> f64 {
        self.period_s
    }

    fn setpoint_n(&self) -> f64 {
        self.setpoint_n
    }

    fn update(&mut self, measurement: &Measurement) -> ControlStep {
        let mut command = CartesianCommand::hold(self.period_s);
        if measurement.time_s >= FAULT_AT_S {
            match self.fault {
                Fault::Nan => command.displacement_t = Vector3::new(f64::NAN, 0.0, 0.0),
                Fault::Fast => command.displacement_t = Vector3::new(2.0 * self.period_s, 0.0, 0.0),
                Fault::Panic => panic!("the faulty controller panics, as asked"),
                Fault::Never => {}
            }
        }
        ControlStep::from_command(measurement, self.setpoint_n, Phase::Approach, command)
    }
}

/// The faulty controller for `scenario`, its mistake from `FAULT`.
fn faulty(scenario: &Scenario) -> Result<Vec<BoxedController>, String> {
    let name = std::env::var("FAULT").unwrap_or_default();
    let fault = Fault::from_name(&name)
        .ok_or_else(|| format!("FAULT={name:?}: set it to nan, fast, panic or never"))?;
    Ok(vec![Box::new(Faulty {
        fault,
        period_s: scenario.period_s(),
        setpoint_n: scenario.setpoint_n(),
    })])
}

fn main() -> ExitCode {
    scorbot_sim::cli::main_with(&faulty)
}
