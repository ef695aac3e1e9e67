//! The arm's serial chain as data: five revolute joints and the three fixed mounts after
//! them (sensor, tool, tool centre), with their origins, axes and limits. Kinematics and
//! inverse kinematics compute on it; [`super::model`] reads it from the URDF.

use nalgebra::{Isometry3, Unit, UnitQuaternion, Vector3};

/// Number of revolute joints (base, shoulder, elbow, wrist pitch, wrist roll).
pub const JOINT_COUNT: usize = 5;

/// URDF names of the revolute joints, base to tool; index `i` is `q[i]`.
pub const JOINT_NAMES: [&str; JOINT_COUNT] =
    ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll"];

/// URDF names of the fixed joints after the wrist roll: flange → `ft_sensor` link (sensor
/// frame S), sensor → `tool` link, tool → `tool_centre` link (frame C).
pub const FIXED_JOINT_NAMES: [&str; 3] = ["ft_sensor_mount", "tool_mount", "tool_centre_joint"];

/// Number of link frames along the chain: the base link, one per revolute joint and one per
/// fixed joint.
pub const LINK_COUNT: usize = 1 + JOINT_COUNT + FIXED_JOINT_NAMES.len();

/// Largest accepted deviation of a URDF joint axis from unit length.
pub const AXIS_UNIT_TOLERANCE: f64 = 1e-6;

/// Position limits of a revolute joint, and the effort and velocity bounds the URDF gives
/// for the servo model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lowest joint angle, rad.
    pub lower: f64,
    /// Highest joint angle, rad (`lower <= upper`).
    pub upper: f64,
    /// Largest joint torque, N·m (an estimate in this project's URDF).
    pub effort: f64,
    /// Largest joint speed, rad/s (an estimate in this project's URDF).
    pub velocity: f64,
}

impl JointLimits {
    /// Whether `angle` (rad) lies within `[lower, upper]`.
    pub fn contains(&self, angle: f64) -> bool {
        (self.lower..=self.upper).contains(&angle)
    }
}

/// A revolute joint of the chain, as the URDF defines it.
#[derive(Debug, Clone, PartialEq)]
pub struct RevoluteJoint {
    /// URDF joint name, one of [`JOINT_NAMES`].
    pub name: &'static str,
    /// URDF name of the link this joint moves.
    pub child_link: String,
    /// Pose of the joint frame in the parent link frame (URDF `<origin>`: xyz in m, rpy as
    /// fixed-axis roll, pitch, yaw in rad, i.e. R = Rz(yaw)·Ry(pitch)·Rx(roll)).
    pub origin: Isometry3<f64>,
    /// Rotation axis in the joint frame, unit length; a positive angle turns the child
    /// right-handed about it.
    pub axis: Unit<Vector3<f64>>,
    /// Limits from the URDF `<limit>`.
    pub limits: JointLimits,
}

impl RevoluteJoint {
    /// Pose of the child link frame in the parent link frame at joint angle `angle` (rad):
    /// the origin followed by the rotation about the axis.
    pub fn transform(&self, angle: f64) -> Isometry3<f64> {
        self.origin * UnitQuaternion::from_axis_angle(&self.axis, angle)
    }
}

/// A fixed joint of the chain (the sensor and tool mounts).
#[derive(Debug, Clone, PartialEq)]
pub struct FixedJoint {
    /// URDF joint name, one of [`FIXED_JOINT_NAMES`].
    pub name: &'static str,
    /// URDF name of the child link.
    pub child_link: String,
    /// Pose of the child link frame in the parent link frame (URDF `<origin>`).
    pub origin: Isometry3<f64>,
}

/// The chain itself: the revolute joints base to wrist roll, then the fixed joints in
/// [`FIXED_JOINT_NAMES`] order.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Chain {
    pub(super) joints: [RevoluteJoint; JOINT_COUNT],
    pub(super) fixed: [FixedJoint; 3],
}
