//! The arm model read from the URDF: the serial chain of five revolute joints and the three
//! fixed mounts (sensor, tool, tool centre), with their origins, axes and limits.

use std::path::Path;

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use super::error::UrdfError;
use super::ik::ToolDownGeometry;
use super::kinematics::chain_state;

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

/// The SCORBOT-ER VII kinematic chain from the URDF: base link → five revolute joints →
/// flange → sensor frame S (`ft_sensor`) → `tool` → tool-centre frame C (`tool_centre`).
///
/// The base frame is the parent link of the `base` joint (`base_link`: origin on the floor
/// at the centre of the base plate, z up, x forward). Joint angles are `q = [q1 … q5]` in
/// rad in the order of [`JOINT_NAMES`], with the URDF's signs and zero (arm stretched
/// forward along +x). Immutable once built.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    base_link: String,
    joints: [RevoluteJoint; JOINT_COUNT],
    fixed: [FixedJoint; 3],
    tool_down: ToolDownGeometry,
}

impl ArmModel {
    /// Reads the URDF file at `path`. Errors name the file.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Self, UrdfError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| UrdfError::Unreadable {
            file: file.clone(),
            message: one_line(&e.to_string()),
        })?;
        Self::from_urdf_str(&text, &file)
    }

    /// Parses URDF `text`; `source_name` (e.g. a path, or `"inline"`) names it in errors.
    pub fn from_urdf_str(text: &str, source_name: &str) -> Result<Self, UrdfError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| UrdfError::InvalidXml {
            file: source_name.to_owned(),
            message: one_line(&e.to_string()),
        })?;
        Self::from_robot(&robot, source_name)
    }

    fn from_robot(robot: &urdf_rs::Robot, file: &str) -> Result<Self, UrdfError> {
        let mut reader = ChainReader {
            robot,
            file,
            previous: None,
        };
        let base_link = reader.joint(JOINT_NAMES[0])?.parent.link.clone();
        let joints = [
            reader.next_revolute(JOINT_NAMES[0])?,
            reader.next_revolute(JOINT_NAMES[1])?,
            reader.next_revolute(JOINT_NAMES[2])?,
            reader.next_revolute(JOINT_NAMES[3])?,
            reader.next_revolute(JOINT_NAMES[4])?,
        ];
        let fixed = [
            reader.next_fixed(FIXED_JOINT_NAMES[0])?,
            reader.next_fixed(FIXED_JOINT_NAMES[1])?,
            reader.next_fixed(FIXED_JOINT_NAMES[2])?,
        ];

        let zero = chain_state(&joints, &fixed, &[0.0; JOINT_COUNT]);
        let tool_down =
            ToolDownGeometry::derive(&zero).map_err(|reason| UrdfError::UnsupportedGeometry {
                file: file.to_owned(),
                reason,
            })?;
        Ok(Self {
            base_link,
            joints,
            fixed,
            tool_down,
        })
    }

    /// URDF name of the base link, whose frame is the base frame of every pose returned.
    pub fn base_link(&self) -> &str {
        &self.base_link
    }

    /// The five revolute joints, base to wrist roll.
    pub fn joints(&self) -> &[RevoluteJoint; JOINT_COUNT] {
        &self.joints
    }

    /// The three fixed joints after the wrist roll, in [`FIXED_JOINT_NAMES`] order.
    pub fn fixed_joints(&self) -> &[FixedJoint; 3] {
        &self.fixed
    }

    /// Pose of the sensor frame S (`ft_sensor` link: origin on the sensor's measuring face,
    /// z along the tool axis away from the flange) in the flange frame (`flange` link, the
    /// child of `wrist_roll`).
    pub fn flange_to_sensor(&self) -> Isometry3<f64> {
        self.fixed[0].origin
    }

    /// Pose of the tool-centre frame C (`tool_centre` link: the probe centre, z along the
    /// tool axis) in the flange frame.
    pub fn flange_to_tool_centre(&self) -> Isometry3<f64> {
        self.fixed[0].origin * self.fixed[1].origin * self.fixed[2].origin
    }

    pub(super) fn tool_down_geometry(&self) -> &ToolDownGeometry {
        &self.tool_down
    }
}

/// Walks the chain through a parsed URDF joint by joint, checking that each joint hangs from
/// the previous one's child link, and converts the joints; errors name `file`.
struct ChainReader<'a> {
    robot: &'a urdf_rs::Robot,
    file: &'a str,
    /// The previous joint of the walk and its child link.
    previous: Option<(&'static str, &'a str)>,
}

impl<'a> ChainReader<'a> {
    /// The next joint of the chain, `name`, connected to the previous one.
    fn next(&mut self, name: &'static str) -> Result<&'a urdf_rs::Joint, UrdfError> {
        let joint = self.joint(name)?;
        if let Some((previous, expected)) = self.previous
            && joint.parent.link != expected
        {
            return Err(UrdfError::BrokenChain {
                file: self.file.to_owned(),
                joint: name,
                parent: joint.parent.link.clone(),
                expected: expected.to_owned(),
                previous,
            });
        }
        self.previous = Some((name, joint.child.link.as_str()));
        Ok(joint)
    }

    fn next_revolute(&mut self, name: &'static str) -> Result<RevoluteJoint, UrdfError> {
        let joint = self.next(name)?;
        self.revolute(joint, name)
    }

    fn next_fixed(&mut self, name: &'static str) -> Result<FixedJoint, UrdfError> {
        let joint = self.next(name)?;
        self.fixed(joint, name)
    }

    /// The unique joint called `name`, whose parent and child links exist.
    fn joint(&self, name: &'static str) -> Result<&'a urdf_rs::Joint, UrdfError> {
        let mut found = self.robot.joints.iter().filter(|j| j.name == name);
        let joint = found.next().ok_or_else(|| UrdfError::MissingJoint {
            file: self.file.to_owned(),
            joint: name,
        })?;
        let count = 1 + found.count();
        if count > 1 {
            return Err(UrdfError::DuplicateJoint {
                file: self.file.to_owned(),
                joint: name,
                count,
            });
        }
        for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
            if !self.robot.links.iter().any(|l| &l.name == link) {
                return Err(UrdfError::MissingLink {
                    file: self.file.to_owned(),
                    joint: name,
                    role,
                    link: link.clone(),
                });
            }
        }
        Ok(joint)
    }

    fn revolute(
        &self,
        joint: &urdf_rs::Joint,
        name: &'static str,
    ) -> Result<RevoluteJoint, UrdfError> {
        self.expect_type(joint, name, urdf_rs::JointType::Revolute, "revolute")?;
        let origin = self.origin(joint, name)?;
        let raw = *joint.axis.xyz;
        self.finite(name, "axis xyz", &raw)?;
        let axis = Vector3::from(raw);
        if (axis.norm() - 1.0).abs() > AXIS_UNIT_TOLERANCE {
            return Err(UrdfError::BadAxis {
                file: self.file.to_owned(),
                joint: name,
                axis: raw,
            });
        }
        let limit = &joint.limit;
        self.finite(name, "limit lower/upper", &[limit.lower, limit.upper])?;
        if limit.lower > limit.upper {
            return Err(UrdfError::InvertedLimits {
                file: self.file.to_owned(),
                joint: name,
                lower: limit.lower,
                upper: limit.upper,
            });
        }
        Ok(RevoluteJoint {
            name,
            child_link: joint.child.link.clone(),
            origin,
            axis: Unit::new_normalize(axis),
            limits: JointLimits {
                lower: limit.lower,
                upper: limit.upper,
                effort: limit.effort,
                velocity: limit.velocity,
            },
        })
    }

    fn fixed(&self, joint: &urdf_rs::Joint, name: &'static str) -> Result<FixedJoint, UrdfError> {
        self.expect_type(joint, name, urdf_rs::JointType::Fixed, "fixed")?;
        Ok(FixedJoint {
            name,
            child_link: joint.child.link.clone(),
            origin: self.origin(joint, name)?,
        })
    }

    fn expect_type(
        &self,
        joint: &urdf_rs::Joint,
        name: &'static str,
        wanted: urdf_rs::JointType,
        expected: &'static str,
    ) -> Result<(), UrdfError> {
        if joint.joint_type == wanted {
            Ok(())
        } else {
            Err(UrdfError::WrongJointType {
                file: self.file.to_owned(),
                joint: name,
                expected,
                found: format!("{:?}", joint.joint_type).to_lowercase(),
            })
        }
    }

    /// The joint's `<origin>` as an isometry (URDF rpy = fixed-axis x, y, z rotations).
    fn origin(
        &self,
        joint: &urdf_rs::Joint,
        name: &'static str,
    ) -> Result<Isometry3<f64>, UrdfError> {
        let [x, y, z] = *joint.origin.xyz;
        let [roll, pitch, yaw] = *joint.origin.rpy;
        self.finite(name, "origin xyz", &[x, y, z])?;
        self.finite(name, "origin rpy", &[roll, pitch, yaw])?;
        Ok(Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(roll, pitch, yaw),
        ))
    }

    fn finite(
        &self,
        joint: &'static str,
        field: &'static str,
        values: &[f64],
    ) -> Result<(), UrdfError> {
        if values.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(UrdfError::NonFinite {
                file: self.file.to_owned(),
                joint,
                field,
            })
        }
    }
}

/// Joins the lines of a parser or OS message, so that every error prints on one line.
fn one_line(message: &str) -> String {
    message.split_whitespace().collect::<Vec<_>>().join(" ")
}
