//! The hardware interface: what the controller reads from and writes to an arm, real or
//! simulated, in the spirit of ros2_control's read → update → write cycle.
//!
//! Frames (Drake-style suffixes name the frame a quantity is expressed in):
//! - `T`, the task frame: the workpiece plane is its xy plane, z points up out of the
//!   workpiece. The controller works in T only.
//! - `S`, the force/torque sensor frame, fixed to the sensor's measuring face.
//! - `C`, the tool-centre frame at the centre of the spherical probe.

use nalgebra::{Isometry3, Point3, Vector3};

/// A force and a torque, both expressed in the same frame, the torque taken about that
/// frame's origin.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3<f64>,
    /// Torque about the frame origin, N·m.
    pub torque: Vector3<f64>,
}

/// One reading of the arm, taken at the start of a control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Time stamp of the reading, s. Must increase from one reading to the next.
    pub time_s: f64,
    /// Position of the tool centre C in the task frame T, m.
    pub tool_centre_t: Point3<f64>,
    /// Pose of the sensor frame S in the task frame T (X_TS): rotates and moves vectors
    /// from S to T.
    pub pose_t_s: Isometry3<f64>,
    /// The sensor reading, expressed in S about S's origin: the wrench the tool applies to
    /// the sensor. In a quasi-static contact, after tare, its force is the force the wall
    /// exerts on the tool, i.e. it points from the wall into the pocket.
    pub wrench_s: Wrench,
}

impl Measurement {
    /// The measured force expressed in the task frame, N.
    pub fn force_t(&self) -> Vector3<f64> {
        self.pose_t_s.rotation * self.wrench_s.force
    }

    /// Whether every number in the reading is finite.
    pub fn is_finite(&self) -> bool {
        let finite3 = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        self.time_s.is_finite()
            && self.tool_centre_t.coords.iter().all(|x| x.is_finite())
            && finite3(&self.pose_t_s.translation.vector)
            && self.pose_t_s.rotation.coords.iter().all(|x| x.is_finite())
            && finite3(&self.wrench_s.force)
            && finite3(&self.wrench_s.torque)
    }
}

/// A Cartesian motion command for the tool centre.
///
/// Move the tool centre by `displacement_t` (expressed in T, m), spread linearly over the next
/// `duration_s` seconds, keeping the tool's orientation. Ramping across the period, the way a
/// servo interpolator does, rather than jumping at its start, keeps the contact force from
/// rippling inside each period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianCommand {
    /// Displacement of the tool centre over the period, in T, m.
    pub displacement_t: Vector3<f64>,
    /// Duration over which to apply it, s (the control period).
    pub duration_s: f64,
}

impl CartesianCommand {
    /// Hold still for `duration_s`.
    pub fn hold(duration_s: f64) -> Self {
        Self {
            displacement_t: Vector3::zeros(),
            duration_s,
        }
    }

    /// The commanded tool-centre velocity, m/s.
    pub fn velocity_t(&self) -> Vector3<f64> {
        self.displacement_t / self.duration_s
    }
}

/// An arm the controller can drive: the simulator implements it, and so would a driver for
/// the real SCORBOT. The implementer owns time and I/O; the controller only sees these two
/// calls, once per control period.
pub trait HardwareInterface {
    /// What can go wrong talking to the hardware (a lost link, a joint limit, a physics
    /// blow-up).
    type Error;

    /// Reads the current state: time, tool pose and sensor wrench.
    fn read(&mut self) -> Result<Measurement, Self::Error>;

    /// Sends the command for the next control period.
    fn write(&mut self, command: &CartesianCommand) -> Result<(), Self::Error>;
}

/// A borrowed arm is an arm: the rig's run loop drives hardware it does not own.
impl<H: HardwareInterface + ?Sized> HardwareInterface for &mut H {
    type Error = H::Error;

    fn read(&mut self) -> Result<Measurement, Self::Error> {
        (**self).read()
    }

    fn write(&mut self, command: &CartesianCommand) -> Result<(), Self::Error> {
        (**self).write(command)
    }
}
