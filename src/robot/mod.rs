//! The SCORBOT-ER VII arm model: URDF loading, forward and inverse kinematics, dynamics.
//!
//! [`ArmModel`] reads the serial chain from the URDF (`assets/scorbot_er7.urdf`): five
//! revolute joints ([`JOINT_NAMES`]: base, shoulder, elbow, wrist pitch, wrist roll), then the
//! fixed sensor, tool and tool-centre mounts ([`FIXED_JOINT_NAMES`]). Every length the
//! kinematics use comes from the URDF joint origins, so forward and inverse kinematics agree
//! with each other and with anything else built from the same file.
//!
//! Frames: the base frame is `base_link` (floor, centre of the base plate; z up, x forward);
//! S is the sensor frame (`ft_sensor` link, on the sensor's measuring face) and C the
//! tool-centre frame (`tool_centre` link, the probe centre); both have z along the tool axis,
//! pointing away from the flange. Joint angles are rad with the URDF's zero (arm stretched
//! forward) and signs (q2, q3, q4 > 0 raise the links). Units are SI (m, rad).
//!
//! - [`ArmModel::fk`] / [`ArmModel::link_poses`]: poses of S, C and every link frame.
//! - [`ArmModel::ik_tool_down`]: closed-form joint angles with the tool pointing straight
//!   down, for a tool-centre position, a tool roll and an [`Elbow`] choice; never NaN.
//! - [`ArmModel::tool_centre_jacobian`]: ∂p_C/∂q, for velocity feed-forward.
//! - [`ChainDynamics`]: the chain's mass matrix, bias torques (Newton–Euler) and the torques
//!   of a force on the last link, in fixed-size arithmetic, for a plant that steps the arm's
//!   dynamics itself.

mod chain;
mod dynamics;
mod error;
mod ik;
mod kinematics;
mod model;
mod source;

pub use chain::{
    AXIS_UNIT_TOLERANCE, FIXED_JOINT_NAMES, FixedJoint, JOINT_COUNT, JOINT_NAMES, JointLimits,
    LINK_COUNT, RevoluteJoint,
};
pub use dynamics::{ChainDynamics, ChainPose, LinkInertia};
pub use error::{IkError, UnreachableReason, UrdfError};
pub use ik::{Elbow, LIMIT_TOLERANCE, MIN_AXIS_DISTANCE};
pub use kinematics::{ArmPose, LinkPose};
pub use model::ArmModel;
pub use source::UrdfSource;
