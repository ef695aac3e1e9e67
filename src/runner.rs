//! The run loop: the one place that does read → update → write, once per control period,
//! until the controller finishes or stops, the hardware fails, or time runs out. It records
//! every period for traces and metrics, and lets an observer (a live viewer) see each period
//! and the hardware it ran on.

use nalgebra::{Point3, Vector3};

use crate::controller::{FinishReason, HardwareInterface, Phase, StopReason, TrackingController};

/// One control period as recorded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceRow {
    /// Time stamp of the measurement, s.
    pub time_s: f64,
    /// Controller phase after the update.
    pub phase: Phase,
    /// Measured tool-centre position, task frame, m.
    pub tool_centre_t: Point3<f64>,
    /// Measured force on the tool, task frame, N (the controller uses its in-plane part).
    pub force_t: Vector3<f64>,
    /// Force error e = F_set − |F|, N.
    pub error_n: f64,
    /// Signed normal step (positive toward the wall), m.
    pub normal_step_m: f64,
    /// Tangential feed, m/s.
    pub feed_m_s: f64,
}

impl TraceRow {
    /// The controlled force magnitude: the in-plane part of the measured force, N.
    pub fn contact_force_n(&self) -> f64 {
        self.force_t.xy().norm()
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunEnd {
    /// The controller reached its goal.
    Finished(FinishReason),
    /// The controller made a safety stop.
    Stopped(StopReason),
    /// The simulated-time limit was reached first.
    TimeLimit {
        /// The limit, s.
        limit_s: f64,
    },
    /// The hardware reported an error.
    Hardware(String),
}

impl RunEnd {
    /// Whether the run met its goal.
    pub fn completed(&self) -> bool {
        matches!(self, Self::Finished(_))
    }

    /// A one-line reason for anything but a finish, for reports.
    pub fn stop_reason(&self) -> Option<String> {
        match self {
            Self::Finished(_) => None,
            Self::Stopped(reason) => Some(reason.to_string()),
            Self::TimeLimit { limit_s } => Some(format!("time limit of {limit_s} s reached")),
            Self::Hardware(message) => Some(format!("hardware: {message}")),
        }
    }
}

/// Everything a run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// One row per control period.
    pub rows: Vec<TraceRow>,
    /// How it ended.
    pub end: RunEnd,
    /// The controller's force set point, N.
    pub setpoint_n: f64,
}

/// Drives `controller` on `hardware` until the run ends or simulated time reaches
/// `max_duration_s`, handing every recorded period and the hardware to `observe`.
pub fn run<H>(
    controller: &mut TrackingController,
    hardware: &mut H,
    max_duration_s: f64,
    mut observe: impl FnMut(&TraceRow, &H),
) -> RunRecord
where
    H: HardwareInterface,
    H::Error: std::fmt::Display,
{
    let period = controller.config().period_s;
    // Grown as the run goes: a run that finishes early never holds its time limit's rows.
    let mut rows = Vec::new();
    let end = loop {
        let (measurement, step) = match controller.cycle(hardware) {
            Ok(cycle) => cycle,
            Err(error) => break RunEnd::Hardware(error.to_string()),
        };
        let row = TraceRow {
            time_s: step.time_s,
            phase: step.phase,
            tool_centre_t: measurement.tool_centre_t,
            force_t: measurement.force_t(),
            error_n: step.error_n,
            normal_step_m: step.normal_step_m,
            feed_m_s: step.feed_m_s,
        };
        observe(&row, hardware);
        rows.push(row);
        match step.phase {
            Phase::Finished(reason) => break RunEnd::Finished(reason),
            Phase::Stopped(reason) => break RunEnd::Stopped(reason),
            _ if measurement.time_s + period > max_duration_s => {
                break RunEnd::TimeLimit {
                    limit_s: max_duration_s,
                };
            }
            _ => {}
        }
    };
    RunRecord {
        rows,
        end,
        setpoint_n: controller.config().setpoint_n,
    }
}
