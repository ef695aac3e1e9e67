//! The open-loop replay: a candidate cell driven by a recorded trace's commands, period by
//! period, with no law in the loop, so that what it measures can be set beside what the cell
//! measured. The candidate's sensor reads its expected value (no noise, no quantisation) and
//! its latency has no jitter: the residuals are then the recording's noise and the model's
//! error, and the discrepancy is a smooth function of the keys fitted.

use nalgebra::{Point3, UnitQuaternion, Vector3};

use crate::controller::{CartesianCommand, HardwareInterface};
use crate::replay;
use crate::scenario::{Scenario, ScenarioError};
use crate::world::WorldError;

/// What the replay measured in one period, before its command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulatedRow {
    /// The measured tool centre, task frame, m.
    pub tool_centre_t: Point3<f64>,
    /// The measured force, task frame, N.
    pub force_t: Vector3<f64>,
    /// The sensor frame's orientation in the task frame: turns a sensor-frame vector into
    /// the task frame.
    pub rotation_t_s: UnitQuaternion<f64>,
}

/// The keys that make `scenario`'s measurements their expected values: no force or torque
/// noise, no quantisation, no jitter on the latency.
const EXPECTED: [&str; 6] = [
    "sensor.force_noise_n",
    "sensor.force_resolution_kgf",
    "sensor.torque_noise_n_m",
    "sensor.torque_resolution_n_m",
    "drive.command_jitter_ms",
    "drive.sensor_jitter_ms",
];

/// `scenario` measuring its expected values ([`EXPECTED`]) with `changes` made first.
pub fn expected(
    scenario: &Scenario,
    changes: &[(String, toml::Value)],
) -> Result<Scenario, ScenarioError> {
    let mut all = changes.to_vec();
    all.extend(
        EXPECTED
            .iter()
            .map(|key| ((*key).to_owned(), toml::Value::Float(0.0))),
    );
    scenario.with_changes(&all)
}

/// `scenario`'s plant driven by `commands` (task frame, m, one per control period): what it
/// measures at the start of each period.
pub fn simulate(
    scenario: &Scenario,
    commands: &[Vector3<f64>],
) -> Result<Vec<SimulatedRow>, WorldError> {
    let mut plant = replay::plant(scenario)?;
    let period_s = scenario.period_s();
    commands
        .iter()
        .map(|&displacement_t| {
            let measurement = plant.read()?;
            plant.write(&CartesianCommand {
                displacement_t,
                duration_s: period_s,
            })?;
            Ok(SimulatedRow {
                tool_centre_t: measurement.tool_centre_t,
                force_t: measurement.force_t(),
                rotation_t_s: measurement.pose_t_s.rotation,
            })
        })
        .collect()
}
