//! The run loop: the one place that does read → update → write, once per control period,
//! until the controller finishes or stops, the hardware fails, or time runs out. It records
//! every period for traces and metrics, and lets an observer (a live viewer) see each period
//! and the hardware it ran on.

use nalgebra::{Point3, Vector2, Vector3};

use crate::controller::{
    FinishReason, FrictionEstimate, HardwareInterface, Phase, StopReason, TrackingController,
};

/// What a simulated plant knows and a real one does not: the ground truth the report scores
/// the run against.
pub trait GroundTruth {
    /// The force the wall exerts on the probe (normal and friction), task frame, N.
    fn true_contact_force_t(&self) -> Vector3<f64>;
    /// Where the probe's centre really is, task frame, m.
    fn true_probe_centre_t(&self) -> Point3<f64>;
}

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
    /// The controlled force F·n̂ along the wall normal in use, N (|F| without friction
    /// compensation).
    pub normal_force_n: f64,
    /// The wall normal the controller used (unit, from the wall into the pocket, task plane;
    /// zero before the first contact).
    pub wall_normal_t: Vector2<f64>,
    /// Force error e = F_set − F_n, N; exactly 0 within a part per billion of the set point
    /// ([`crate::controller::SETPOINT_MATCH_FRACTION`]).
    pub error_n: f64,
    /// Signed normal step (positive toward the wall), m.
    pub normal_step_m: f64,
    /// Tangential feed, m/s.
    pub feed_m_s: f64,
    /// The controller's friction estimate.
    pub friction: FrictionEstimate,
    /// Ground truth: the force the wall exerts on the probe, task frame, N.
    pub true_force_t: Vector3<f64>,
    /// Ground truth: the probe's centre, task frame, m.
    pub probe_centre_t: Point3<f64>,
}

impl TraceRow {
    /// The controlled force, N: F·n̂ along the controller's wall normal, which without
    /// friction compensation is the in-plane magnitude |F| itself.
    pub fn contact_force_n(&self) -> f64 {
        self.normal_force_n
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
    H: HardwareInterface + GroundTruth,
    H::Error: std::fmt::Display,
{
    let period = controller.config().period_s;
    // Grown as the run goes: a run that finishes early never holds its time limit's rows.
    let mut rows = Vec::new();
    let end = loop {
        // The controller's read → update → write, with the ground truth taken at the
        // measurement, before the command moves the plant on.
        let measurement = match hardware.read() {
            Ok(measurement) => measurement,
            Err(error) => break RunEnd::Hardware(error.to_string()),
        };
        let true_force_t = hardware.true_contact_force_t();
        let probe_centre_t = hardware.true_probe_centre_t();
        let step = controller.update(&measurement);
        if let Err(error) = hardware.write(&step.command) {
            break RunEnd::Hardware(error.to_string());
        }
        let row = TraceRow {
            time_s: step.time_s,
            phase: step.phase,
            tool_centre_t: measurement.tool_centre_t,
            force_t: measurement.force_t(),
            normal_force_n: step.normal_force_n,
            wall_normal_t: step.wall_normal_t,
            error_n: step.error_n,
            normal_step_m: step.normal_step_m,
            feed_m_s: step.feed_m_s,
            friction: step.friction,
            true_force_t,
            probe_centre_t,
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
