//! The open controller interface: what the rig needs from a controller, whoever wrote it.
//!
//! The rig (the simulator's `run`, `suite`, `check`, `sweep`, the link's `control`, the
//! trace, the metrics, the figures and the recording) drives every controller through
//! [`Controller`] alone, once per control period, the way ros2_control's controller manager
//! calls `update`: it reads a [`Measurement`] from the arm, calls [`Controller::update`], checks
//! and applies the [`ControlStep::command`], and records the step. The paper's
//! [`TrackingController`](crate::TrackingController) is one implementation; a user's law is
//! another, written outside these crates.

use nalgebra::Vector2;

use super::friction::{FrictionCompensation, FrictionEstimate};
use super::interface::{CartesianCommand, Measurement};
use super::phase::Phase;
use super::stiffness::StiffnessEstimate;

/// A controller the rig can drive.
///
/// | call | when | what the rig does with the answer |
/// |---|---|---|
/// | [`name`](Self::name) | once per run | names the run in the trace (`law`), the metrics and the figures |
/// | [`period_s`](Self::period_s) | once per run | reads the arm once per period; every command must span exactly one period |
/// | [`setpoint_n`](Self::setpoint_n) | once per run | scores the contact force against it |
/// | [`update`](Self::update) | every period | applies the step's command, records the step; ends the run when its phase is `Finished` or `Stopped` |
///
/// The rig ends a run on its own, with the outputs written so far and the reason in the
/// metrics, when the controller's command is not finite, does not span one period, or moves
/// the tool faster than the rig allows; when `update` panics; and when the scenario's time
/// limit is reached before the controller finishes.
///
/// The workpiece path is rebuilt by the rig, with the scenario's radius compensation, from
/// the periods whose phase is [`Phase::Tracking`]: each gives the tool centre, the measured
/// force and, where the scenario's compensation takes the controller's normal, the step's
/// [`ControlStep::wall_normal_t`].
///
/// Like the rest of this crate an implementation must not read clocks or files: time comes in
/// with the measurement, so a run is deterministic and the same code drives the real arm.
pub trait Controller {
    /// The law's name, as the trace's `law` column, the metrics and the figures write it
    /// (e.g. `fuzzy`, `pi`).
    fn name(&self) -> &str;

    /// The control period, s: one measurement is read, and one command applied, per period.
    fn period_s(&self) -> f64;

    /// The contact-force set point, N: the force the law holds along the wall normal.
    fn setpoint_n(&self) -> f64;

    /// How the law finds the wall normal under friction, for the metrics' friction figures
    /// (the paper's law reports its own; a law that does nothing about friction, `None`).
    fn friction_compensation(&self) -> FrictionCompensation {
        FrictionCompensation::None
    }

    /// Decides the command for the next period from one measurement.
    fn update(&mut self, measurement: &Measurement) -> ControlStep;
}

/// A controller the rig drives, boxed so that the paper's and a user's are one type; `Send`,
/// so that suites and sweeps can run it on any worker thread.
pub type BoxedController = Box<dyn Controller + Send>;

/// Everything one update decided: the command for the hardware, and for traces what the law
/// saw and did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlStep {
    /// Time stamp of the measurement this step answers, s.
    pub time_s: f64,
    /// Phase after this update.
    pub phase: Phase,
    /// In-plane magnitude of the measured force, N.
    pub force_n: f64,
    /// The controlled force: the measured force's component along the wall normal in use,
    /// N (|F| itself without friction compensation).
    pub normal_force_n: f64,
    /// Force error e = F_set − F_n, N; the paper's law makes it exactly 0 within
    /// [`SETPOINT_MATCH_FRACTION`](crate::SETPOINT_MATCH_FRACTION) of the set point.
    pub error_n: f64,
    /// Signed normal step of this period, m; positive is toward the wall.
    pub normal_step_m: f64,
    /// Tangential feed speed of this period, m/s.
    pub feed_m_s: f64,
    /// Latest wall normal estimate (unit, from the wall into the pocket, task plane), or zero
    /// before the first contact.
    pub wall_normal_t: Vector2<f64>,
    /// Path length travelled in contact so far, m.
    pub travelled_m: f64,
    /// The friction estimate (μ̂ = 0 unless the law estimates friction).
    pub friction: FrictionEstimate,
    /// The contact-stiffness estimate (nothing identified unless the law identifies it).
    pub stiffness: StiffnessEstimate,
    /// The command sent for the next period.
    pub command: CartesianCommand,
}

impl ControlStep {
    /// The step of a law that reports nothing beyond its phase and its command: the
    /// controlled force is the in-plane force's magnitude |F| (task frame), e = F_set − |F|,
    /// the wall normal is the force's direction (zero without force), the normal step and
    /// the feed are the command's parts along −n̂ and across it, and there is no friction
    /// or stiffness estimate and no travelled length. Override any field the law knows
    /// better.
    pub fn from_command(
        measurement: &Measurement,
        setpoint_n: f64,
        phase: Phase,
        command: CartesianCommand,
    ) -> Self {
        let force_t = measurement.force_t().xy();
        let force_n = force_t.norm();
        let wall_normal_t = if force_n > 0.0 {
            force_t / force_n
        } else {
            Vector2::zeros()
        };
        let displacement_t = command.displacement_t.xy();
        let normal_step_m = -displacement_t.dot(&wall_normal_t);
        let along_wall_m = displacement_t + wall_normal_t * normal_step_m;
        Self {
            time_s: measurement.time_s,
            phase,
            force_n,
            normal_force_n: force_n,
            error_n: setpoint_n - force_n,
            normal_step_m,
            feed_m_s: along_wall_m.norm() / command.duration_s,
            wall_normal_t,
            travelled_m: 0.0,
            friction: FrictionEstimate::default(),
            stiffness: StiffnessEstimate::default(),
            command,
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Point3, Vector3};

    use super::*;
    use crate::interface::Wrench;

    /// A reading of `force_t` (task frame, the sensor aligned with it) at the origin.
    fn reading(force_t: Vector3<f64>) -> Measurement {
        Measurement {
            time_s: 1.0,
            tool_centre_t: Point3::origin(),
            pose_t_s: Isometry3::identity(),
            wrench_s: Wrench {
                force: force_t,
                torque: Vector3::zeros(),
            },
        }
    }

    #[test]
    fn from_command_splits_the_command_along_the_force() {
        // The wall pushes along +y with 3 N; the command moves 2 µm toward the wall (−y) and
        // 50 µm along it (+x) over 10 ms.
        let command = CartesianCommand {
            displacement_t: Vector3::new(50e-6, -2e-6, 0.0),
            duration_s: 0.01,
        };
        let step = ControlStep::from_command(
            &reading(Vector3::new(0.0, 3.0, 0.4)),
            5.0,
            Phase::Tracking,
            command,
        );
        assert_eq!(step.force_n, 3.0);
        assert_eq!(step.normal_force_n, 3.0);
        assert_eq!(step.error_n, 2.0);
        assert_eq!(step.wall_normal_t, Vector2::new(0.0, 1.0));
        assert!((step.normal_step_m - 2e-6).abs() < 1e-18);
        assert!((step.feed_m_s - 5e-3).abs() < 1e-15);
        assert_eq!(step.time_s, 1.0);
        assert_eq!(step.command, command);
    }

    #[test]
    fn from_command_without_force_has_no_normal() {
        let step = ControlStep::from_command(
            &reading(Vector3::zeros()),
            5.0,
            Phase::Approach,
            CartesianCommand {
                displacement_t: Vector3::new(0.0, -1e-4, 0.0),
                duration_s: 0.01,
            },
        );
        assert_eq!(step.wall_normal_t, Vector2::zeros());
        assert_eq!(step.normal_step_m, 0.0);
        assert!((step.feed_m_s - 1e-2).abs() < 1e-15);
        assert_eq!(step.error_n, 5.0);
    }
}
