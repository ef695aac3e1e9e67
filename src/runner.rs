//! The run loop: the one place that does read → update → write, once per control period,
//! until the controller finishes or stops, the hardware fails, the controller fails the rig
//! (a command it cannot apply, a panic), or time runs out. It drives any [`Controller`], the
//! paper's or a user's, records every period for traces and metrics, and lets an observer (a
//! live viewer) see each period and the hardware it ran on.

use std::panic::{self, AssertUnwindSafe};

use nalgebra::{Point3, Vector2, Vector3};

use crate::controller::{
    CartesianCommand, ControlStep, Controller, FinishReason, FrictionEstimate, HardwareInterface,
    Measurement, Phase, PhaseKind, StiffnessEstimate, StopReason,
};

/// The fastest the rig moves the tool centre, m/s: the SCORBOT-ER VII's maximum path speed
/// (1000 mm/s, its user manual). A command asking for more ends the run.
pub const MAX_TOOL_SPEED_M_S: f64 = 1.0;

/// How far a command's duration may stray from the controller's period, as a fraction of
/// the period (rounding in a user's own arithmetic, nothing more).
pub const PERIOD_TOLERANCE: f64 = 1e-9;

/// What a simulated plant knows and a real one does not: the ground truth the report scores
/// the run against.
pub trait GroundTruth {
    /// The force the wall exerts on the probe (normal and friction), task frame, N.
    fn true_contact_force_t(&self) -> Vector3<f64>;
    /// Where the probe's centre really is, task frame, m.
    fn true_probe_centre_t(&self) -> Point3<f64>;
}

impl<G: GroundTruth + ?Sized> GroundTruth for &mut G {
    fn true_contact_force_t(&self) -> Vector3<f64> {
        (**self).true_contact_force_t()
    }

    fn true_probe_centre_t(&self) -> Point3<f64> {
        (**self).true_probe_centre_t()
    }
}

/// One control period as recorded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceRow {
    /// Time stamp of the measurement, s.
    pub time_s: f64,
    /// Controller phase after the update (how a run ended is [`RunRecord::end`]).
    pub phase: PhaseKind,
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
    /// The controller's contact-stiffness estimate.
    pub stiffness: StiffnessEstimate,
    /// Ground truth: the force the wall exerts on the probe, task frame, N.
    pub true_force_t: Vector3<f64>,
    /// Ground truth: the probe's centre, task frame, m.
    pub probe_centre_t: Point3<f64>,
    /// The tool displacement commanded over the period that starts at this row's time, task
    /// frame, m: what was asked of the arm (`None` on a row of a trace that recorded none).
    pub command_t: Option<Vector3<f64>>,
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
    /// The controller failed the rig: a command the rig cannot apply (not finite, not one
    /// period long, faster than [`MAX_TOOL_SPEED_M_S`]), a period or set point that is no
    /// number a run can use, or a panic in `update`.
    Controller(String),
    /// Not ended yet: the run was scored while it went on (a session scored mid-way).
    Unfinished {
        /// The simulated time reached, s.
        at_s: f64,
    },
    /// The end as a trace recorded elsewhere states it (`scorbot-sim score`): whether the
    /// run met its goal, and why not.
    Recorded {
        /// Whether the run met its goal.
        completed: bool,
        /// Why not, in words.
        reason: Option<String>,
    },
}

impl RunEnd {
    /// The finish's name (`loop closed`, `travel done`) if the run finished.
    pub fn finish_name(&self) -> Option<&'static str> {
        match self {
            Self::Finished(reason) => Some(reason.name()),
            _ => None,
        }
    }

    /// Whether the run met its goal.
    pub fn completed(&self) -> bool {
        match self {
            Self::Finished(_) => true,
            Self::Recorded { completed, .. } => *completed,
            _ => false,
        }
    }

    /// A one-line reason for anything but a finish, for reports.
    pub fn stop_reason(&self) -> Option<String> {
        match self {
            Self::Finished(_) => None,
            Self::Stopped(reason) => Some(reason.to_string()),
            Self::TimeLimit { limit_s } => Some(format!("time limit of {limit_s} s reached")),
            Self::Hardware(message) => Some(format!("hardware: {message}")),
            Self::Controller(message) => Some(format!("controller: {message}")),
            Self::Unfinished { at_s } => Some(format!("not finished: scored at t = {at_s:.3} s")),
            Self::Recorded { reason, .. } => reason.clone(),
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
    /// Whether the rows' ground truth (`true_force_t`, `probe_centre_t`) is known: always on a
    /// simulated plant, never on a trace recorded without it (the metrics that need it are
    /// then left out).
    pub ground_truth: bool,
}

/// Drives `controller` on `hardware` until the run ends or simulated time reaches
/// `max_duration_s`, handing every recorded period and the hardware to `observe`.
pub fn run<H>(
    controller: &mut dyn Controller,
    hardware: &mut H,
    max_duration_s: f64,
    mut observe: impl FnMut(&TraceRow, &H),
) -> RunRecord
where
    H: HardwareInterface + GroundTruth,
    H::Error: std::fmt::Display,
{
    let mut session = Session::new(
        hardware,
        controller.period_s(),
        controller.setpoint_n(),
        max_duration_s,
    );
    while let Some(step) = session.decide(controller) {
        if let Ok(row) = session.apply(&step) {
            let row = *row;
            observe(&row, &**session.hardware());
        }
    }
    session.into_record()
}

/// A run in progress, one period at a time: whoever holds it reads a measurement, decides a
/// step (a controller in this process, in another language, a learning agent) and applies
/// it. It keeps the rig's rules whoever decides: no command runs past the time limit, every
/// command is checked before the hardware sees it ([`check_command`]), the ground truth is
/// taken at each measurement, and every applied period is recorded. [`run`] is its loop.
#[derive(Debug)]
pub struct Session<H> {
    hardware: H,
    period_s: f64,
    setpoint_n: f64,
    max_duration_s: f64,
    rows: Vec<TraceRow>,
    /// The measurement read and not yet answered, with the ground truth at it.
    pending: Option<Reading>,
    /// A step accepted for the hardware and not yet completed, with the reading it answers.
    in_flight: Option<(Reading, ControlStep)>,
    end: Option<RunEnd>,
}

/// A measurement and the ground truth taken with it.
#[derive(Debug, Clone, Copy)]
struct Reading {
    measurement: Measurement,
    true_force_t: Vector3<f64>,
    probe_centre_t: Point3<f64>,
}

impl<H> Session<H>
where
    H: HardwareInterface + GroundTruth,
    H::Error: std::fmt::Display,
{
    /// A run of a controller with period `period_s` and set point `setpoint_n` on
    /// `hardware`, limited to `max_duration_s` of simulated time. A period or set point that
    /// no run can use ends it before its first period.
    pub fn new(hardware: H, period_s: f64, setpoint_n: f64, max_duration_s: f64) -> Self {
        let end = if !(period_s.is_finite() && period_s > 0.0) {
            Some(format!(
                "its period {period_s} s is not a finite number > 0"
            ))
        } else if !(setpoint_n.is_finite() && setpoint_n > 0.0) {
            Some(format!(
                "its set point {setpoint_n} N is not a finite number > 0"
            ))
        } else {
            None
        };
        Self {
            hardware,
            period_s,
            setpoint_n,
            max_duration_s,
            // Grown as the run goes: a run that finishes early never holds its limit's rows.
            rows: Vec::new(),
            pending: None,
            in_flight: None,
            end: end.map(RunEnd::Controller),
        }
    }

    /// Reads the next measurement (the same one again while it is unanswered), or how the
    /// run ended: the hardware failed, or the period starting now would end past the time
    /// limit (within a part per billion of a period, for a limit a whole number of periods
    /// long).
    pub fn read(&mut self) -> Result<Measurement, &RunEnd> {
        match self.next_measurement() {
            Some(measurement) => Ok(measurement),
            None => Err(self.ended()),
        }
    }

    fn next_measurement(&mut self) -> Option<Measurement> {
        if self.end.is_some() {
            return None;
        }
        if let Some(reading) = &self.pending {
            return Some(reading.measurement);
        }
        let measurement = match self.hardware.read() {
            Ok(measurement) => measurement,
            Err(error) => {
                self.fail(RunEnd::Hardware(error.to_string()));
                return None;
            }
        };
        if measurement.time_s + self.period_s > self.max_duration_s + 1e-9 * self.period_s {
            let limit_s = self.max_duration_s;
            self.fail(RunEnd::TimeLimit { limit_s });
            return None;
        }
        self.pending = Some(Reading {
            measurement,
            true_force_t: self.hardware.true_contact_force_t(),
            probe_centre_t: self.hardware.true_probe_centre_t(),
        });
        Some(measurement)
    }

    /// Reads the next measurement and asks `controller` for its answer: `None` once the run
    /// has ended, or ends now (the hardware failed, the time is up, the controller panicked).
    pub fn decide(&mut self, controller: &mut dyn Controller) -> Option<ControlStep> {
        let measurement = self.read().ok()?;
        match panic::catch_unwind(AssertUnwindSafe(|| controller.update(&measurement))) {
            Ok(step) => Some(step),
            Err(payload) => {
                self.fail(RunEnd::Controller(format!(
                    "panicked at t = {:.3} s: {}",
                    measurement.time_s,
                    panic_message(payload.as_ref())
                )));
                None
            }
        }
    }

    /// Applies `step`, the answer to the last measurement read: checks its command, writes
    /// it to the hardware and records the period. A step whose phase finishes or stops ends
    /// the run after it is recorded; a command the rig cannot apply ends it unapplied.
    pub fn apply(&mut self, step: &ControlStep) -> Result<&TraceRow, &RunEnd> {
        let Some(command) = self.accept(step) else {
            return Err(self.ended());
        };
        let written = self.hardware.write(&command);
        self.complete(written)
    }

    /// The first half of [`Self::apply`], for a driver that carries the command out itself
    /// (several rigs stepped in lockstep): checks `step`, the answer to the last measurement
    /// read, and returns the command to write, holding the step until [`Self::complete`].
    /// `None` when the run has ended, or ends now unapplied.
    pub fn accept(&mut self, step: &ControlStep) -> Option<CartesianCommand> {
        if self.end.is_some() {
            return None;
        }
        let Some(reading) = self.pending.take() else {
            let reason = "applied a step with no measurement read before it".to_owned();
            self.fail(RunEnd::Controller(reason));
            return None;
        };
        if let Err(reason) = check_command(&step.command, self.period_s) {
            let time_s = reading.measurement.time_s;
            let reason = format!("its command at t = {time_s:.3} s {reason}");
            self.fail(RunEnd::Controller(reason));
            return None;
        }
        self.in_flight = Some((reading, *step));
        Some(step.command)
    }

    /// The second half of [`Self::apply`]: how writing the accepted step's command went.
    /// Records the period if it was written; a hardware error ends the run unrecorded.
    pub fn complete(&mut self, written: Result<(), H::Error>) -> Result<&TraceRow, &RunEnd> {
        if self.end.is_some() {
            return Err(self.ended());
        }
        let Some((reading, step)) = self.in_flight.take() else {
            let reason = "completed a step that was never accepted".to_owned();
            self.fail(RunEnd::Controller(reason));
            return Err(self.ended());
        };
        if let Err(error) = written {
            self.fail(RunEnd::Hardware(error.to_string()));
            return Err(self.ended());
        }
        let measurement = &reading.measurement;
        self.rows.push(TraceRow {
            time_s: step.time_s,
            phase: step.phase.kind(),
            tool_centre_t: measurement.tool_centre_t,
            force_t: measurement.force_t(),
            normal_force_n: step.normal_force_n,
            wall_normal_t: step.wall_normal_t,
            error_n: step.error_n,
            normal_step_m: step.normal_step_m,
            feed_m_s: step.feed_m_s,
            friction: step.friction,
            stiffness: step.stiffness,
            true_force_t: reading.true_force_t,
            probe_centre_t: reading.probe_centre_t,
            command_t: Some(step.command.displacement_t),
        });
        match step.phase {
            Phase::Finished(reason) => self.end = Some(RunEnd::Finished(reason)),
            Phase::Stopped(reason) => self.end = Some(RunEnd::Stopped(reason)),
            _ => {}
        }
        Ok(self.rows.last().expect("a recorded step is the last row"))
    }

    /// Ends the run for a reason of the caller's (a controller that failed), unless it has
    /// ended already.
    pub fn fail(&mut self, end: RunEnd) {
        if self.end.is_none() {
            self.end = Some(end);
        }
    }

    /// How the run ended, once it has.
    fn ended(&self) -> &RunEnd {
        self.end
            .as_ref()
            .expect("a session refuses to read or apply only once its run has ended")
    }

    /// How the run ended, or `None` while it goes on.
    pub fn end(&self) -> Option<&RunEnd> {
        self.end.as_ref()
    }

    /// The control period, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// The periods recorded so far.
    pub fn rows(&self) -> &[TraceRow] {
        &self.rows
    }

    /// The hardware the run drives.
    pub fn hardware(&self) -> &H {
        &self.hardware
    }

    /// The hardware the run drives, for a driver that steps it itself between
    /// [`Self::accept`] and [`Self::complete`].
    pub fn hardware_mut(&mut self) -> &mut H {
        &mut self.hardware
    }

    /// The record so far: a run still going is [`RunEnd::Unfinished`] at its last period.
    pub fn record(&self) -> RunRecord {
        RunRecord {
            rows: self.rows.clone(),
            end: self.end.clone().unwrap_or_else(|| self.unfinished()),
            setpoint_n: self.setpoint_n,
            ground_truth: true,
        }
    }

    /// The whole record, the session ended.
    pub fn into_record(self) -> RunRecord {
        let end = self.end.clone().unwrap_or_else(|| self.unfinished());
        RunRecord {
            rows: self.rows,
            end,
            setpoint_n: self.setpoint_n,
            ground_truth: true,
        }
    }

    fn unfinished(&self) -> RunEnd {
        RunEnd::Unfinished {
            at_s: self
                .rows
                .last()
                .map_or(0.0, |row| row.time_s + self.period_s),
        }
    }
}

/// Whether the rig can apply `command` in a period of `period_s`: its numbers finite, its
/// duration the period, its speed within [`MAX_TOOL_SPEED_M_S`]. The error completes the
/// sentence "its command at t = … s …".
pub fn check_command(command: &CartesianCommand, period_s: f64) -> Result<(), String> {
    let displacement = command.displacement_t;
    if !(displacement.iter().all(|x| x.is_finite()) && command.duration_s.is_finite()) {
        return Err(format!(
            "is not finite: displacement [{}, {}, {}] m over {} s",
            displacement.x, displacement.y, displacement.z, command.duration_s
        ));
    }
    if (command.duration_s - period_s).abs() > PERIOD_TOLERANCE * period_s {
        return Err(format!(
            "spans {} s; every command must span the controller's period, {period_s} s",
            command.duration_s
        ));
    }
    let speed_m_s = displacement.norm() / command.duration_s;
    if speed_m_s > MAX_TOOL_SPEED_M_S {
        return Err(format!(
            "moves the tool at {:.1} mm/s, faster than the rig's limit of {:.0} mm/s",
            speed_m_s * 1e3,
            MAX_TOOL_SPEED_M_S * 1e3
        ));
    }
    Ok(())
}

/// The message a panic carried, on one line, or a stand-in when it carried none in words.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".to_owned())
        .replace('\n', " ")
}
