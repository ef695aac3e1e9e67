//! Errors of the arm model: loading it from a URDF, and solving its inverse kinematics.

use std::fmt;

use nalgebra::Point3;
use thiserror::Error;

/// Why an [`ArmModel`](super::ArmModel) could not be built from a URDF.
///
/// Every variant names the source (the file path, or the name given with the text) and the
/// joint, link or field at fault; the message is one line.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum UrdfError {
    /// The file could not be read (missing, unreadable, not UTF-8).
    #[error("{file}: cannot read the URDF: {message}")]
    Unreadable {
        /// Path of the file.
        file: String,
        /// What the operating system said.
        message: String,
    },
    /// The text is not well-formed XML, or not a URDF document urdf-rs can parse.
    #[error("{file}: not a valid URDF document: {message}")]
    InvalidXml {
        /// Path of the file, or the name given with the text.
        file: String,
        /// What the parser said, on one line.
        message: String,
    },
    /// The `tool` link's probe is not one collision sphere.
    #[error("{file}: link `tool`: {message}")]
    Probe {
        /// Path of the file, or the name given with the text.
        file: String,
        /// What is wrong with it.
        message: String,
    },
    /// A joint of the chain is not in the document.
    #[error("{file}: no joint named `{joint}`")]
    MissingJoint {
        /// Path of the file, or the name given with the text.
        file: String,
        /// Name of the missing joint.
        joint: &'static str,
    },
    /// A joint of the chain is defined more than once.
    #[error("{file}: joint `{joint}` is defined {count} times")]
    DuplicateJoint {
        /// Path of the file, or the name given with the text.
        file: String,
        /// Name of the joint.
        joint: &'static str,
        /// How many `<joint>` elements carry that name.
        count: usize,
    },
    /// A joint names a parent or child link that has no `<link>` element.
    #[error("{file}: joint `{joint}` names {role} link `{link}`, which is not defined")]
    MissingLink {
        /// Path of the file, or the name given with the text.
        file: String,
        /// The joint that refers to the link.
        joint: &'static str,
        /// `"parent"` or `"child"`.
        role: &'static str,
        /// Name of the missing link.
        link: String,
    },
    /// Two consecutive joints of the chain are not connected through the same link.
    #[error(
        "{file}: joint `{joint}` has parent link `{parent}`, but the chain needs `{expected}` \
         (the child of `{previous}`)"
    )]
    BrokenChain {
        /// Path of the file, or the name given with the text.
        file: String,
        /// The joint whose parent is wrong.
        joint: &'static str,
        /// Its parent link as written.
        parent: String,
        /// The child link of the previous joint.
        expected: String,
        /// The previous joint of the chain.
        previous: &'static str,
    },
    /// A joint has the wrong type (the five axes must be `revolute`, the mounts `fixed`).
    #[error("{file}: joint `{joint}` is of type {found}, expected {expected}")]
    WrongJointType {
        /// Path of the file, or the name given with the text.
        file: String,
        /// Name of the joint.
        joint: &'static str,
        /// The type required.
        expected: &'static str,
        /// The type written, as urdf-rs reads it.
        found: String,
    },
    /// A revolute joint's axis is zero or not of unit length.
    #[error("{file}: joint `{joint}` axis ({} {} {}) is not a unit vector", axis[0], axis[1], axis[2])]
    BadAxis {
        /// Path of the file, or the name given with the text.
        file: String,
        /// Name of the joint.
        joint: &'static str,
        /// The axis as written (joint frame).
        axis: [f64; 3],
    },
    /// A revolute joint's lower limit is above its upper limit.
    #[error("{file}: joint `{joint}` limits are inverted: lower {lower} > upper {upper}")]
    InvertedLimits {
        /// Path of the file, or the name given with the text.
        file: String,
        /// Name of the joint.
        joint: &'static str,
        /// Lower limit as written, rad.
        lower: f64,
        /// Upper limit as written, rad.
        upper: f64,
    },
    /// A number the kinematics use is NaN or infinite.
    #[error("{file}: joint `{joint}` {field} is not a finite number")]
    NonFinite {
        /// Path of the file, or the name given with the text.
        file: String,
        /// Name of the joint.
        joint: &'static str,
        /// The field, e.g. `origin xyz` or `limit lower`.
        field: &'static str,
    },
    /// The chain is valid but lacks the geometry the closed-form tool-down inverse kinematics
    /// relies on (vertical base axis, parallel horizontal pitch axes, tool centre on the roll
    /// axis, ...).
    #[error("{file}: unsupported arm geometry: {reason}")]
    UnsupportedGeometry {
        /// Path of the file, or the name given with the text.
        file: String,
        /// Which assumption fails.
        reason: String,
    },
}

/// Why [`ArmModel::ik_tool_down`](super::ArmModel::ik_tool_down) found no joint angles.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IkError {
    /// The target or the roll angle is NaN or infinite.
    #[error("inverse kinematics: {input} is not finite")]
    NonFinite {
        /// `"target"` or `"roll"`.
        input: &'static str,
    },
    /// No tool-down pose of the arm puts the tool centre at the target.
    #[error(
        "target ({:.6}, {:.6}, {:.6}) m is unreachable with the tool pointing down: {reason}",
        target.x, target.y, target.z
    )]
    Unreachable {
        /// The requested tool-centre position, base frame, m.
        target: Point3<f64>,
        /// Why it cannot be reached.
        reason: UnreachableReason,
    },
    /// The pose exists but needs a joint outside its URDF limits (after wrapping by 2π
    /// where that brings it inside).
    #[error(
        "joint `{joint}` would be at {value_rad:.6} rad, outside its limits [{lower:.6}, {upper:.6}] rad"
    )]
    JointLimit {
        /// Name of the joint (URDF), e.g. `"elbow"`.
        joint: &'static str,
        /// The angle the pose needs, rad.
        value_rad: f64,
        /// Lower limit, rad.
        lower: f64,
        /// Upper limit, rad.
        upper: f64,
    },
}

/// The geometric reason of an [`IkError::Unreachable`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UnreachableReason {
    /// The target is (almost) on the base axis, where the waist angle is undefined.
    NearBaseAxis {
        /// Horizontal distance of the target from the base axis, m.
        distance: f64,
    },
    /// The wrist pitch axis would be farther from the shoulder axis than the stretched
    /// upper arm and forearm reach (target too far or too high).
    BeyondReach {
        /// Distance from the shoulder axis to the wrist pitch axis the target needs, m.
        distance: f64,
        /// Upper arm + forearm, m.
        reach: f64,
    },
    /// The wrist pitch axis would be closer to the shoulder axis than the folded upper arm
    /// and forearm allow (target too close to the shoulder).
    InsideInnerReach {
        /// Distance from the shoulder axis to the wrist pitch axis the target needs, m.
        distance: f64,
        /// |upper arm − forearm|, m.
        inner: f64,
    },
}

impl fmt::Display for UnreachableReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NearBaseAxis { distance } => write!(
                f,
                "{distance:.6} m from the base axis, where the waist angle is undefined"
            ),
            Self::BeyondReach { distance, reach } => write!(
                f,
                "the wrist pitch axis would be {distance:.6} m from the shoulder axis, \
                 beyond the arm's reach of {reach:.6} m"
            ),
            Self::InsideInnerReach { distance, inner } => write!(
                f,
                "the wrist pitch axis would be {distance:.6} m from the shoulder axis, \
                 inside the folded arm's {inner:.6} m"
            ),
        }
    }
}
