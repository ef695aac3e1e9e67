//! The arm model read from the URDF: the chain ([`super::chain`]) checked joint by joint,
//! the tool-down geometry derived from it, and the kinematics on it.

use std::path::Path;

use nalgebra::{Isometry3, Matrix3x5, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use super::chain::{
    AXIS_UNIT_TOLERANCE, Chain, FIXED_JOINT_NAMES, FixedJoint, JOINT_COUNT, JOINT_NAMES,
    JointLimits, LINK_COUNT, RevoluteJoint,
};
use super::error::{IkError, UrdfError};
use super::ik::{Elbow, ToolDownGeometry, ik_tool_down};
use super::kinematics::{ArmPose, LinkPose, chain_state, fk, tool_centre_jacobian};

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
    chain: Chain,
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

        let chain = Chain { joints, fixed };
        let zero = chain_state(&chain, &[0.0; JOINT_COUNT]);
        let tool_down =
            ToolDownGeometry::derive(&zero).map_err(|reason| UrdfError::UnsupportedGeometry {
                file: file.to_owned(),
                reason,
            })?;
        Ok(Self {
            base_link,
            chain,
            tool_down,
        })
    }

    /// URDF name of the base link, whose frame is the base frame of every pose returned.
    pub fn base_link(&self) -> &str {
        &self.base_link
    }

    /// The five revolute joints, base to wrist roll.
    pub fn joints(&self) -> &[RevoluteJoint; JOINT_COUNT] {
        &self.chain.joints
    }

    /// The three fixed joints after the wrist roll, in [`FIXED_JOINT_NAMES`] order.
    pub fn fixed_joints(&self) -> &[FixedJoint; 3] {
        &self.chain.fixed
    }

    /// Pose of the sensor frame S (`ft_sensor` link: origin on the sensor's measuring face,
    /// z along the tool axis away from the flange) in the flange frame (`flange` link, the
    /// child of `wrist_roll`).
    pub fn flange_to_sensor(&self) -> Isometry3<f64> {
        self.chain.fixed[0].origin
    }

    /// Pose of the tool-centre frame C (`tool_centre` link: the probe centre, z along the
    /// tool axis) in the flange frame.
    pub fn flange_to_tool_centre(&self) -> Isometry3<f64> {
        let fixed = &self.chain.fixed;
        fixed[0].origin * fixed[1].origin * fixed[2].origin
    }

    /// Forward kinematics: the flange, sensor (S) and tool-centre (C) frames in the base frame
    /// at joint angles `q` (rad, [`JOINT_NAMES`] order). Angles outside the joint limits are
    /// composed all the same; non-finite angles give non-finite poses.
    pub fn fk(&self, q: &[f64; JOINT_COUNT]) -> ArmPose {
        fk(&self.chain, q)
    }

    /// Every link frame of the chain in the base frame at joint angles `q` (rad), base link
    /// first, then the child of each joint in chain order (`body`, `upper_arm`, `forearm`,
    /// `wrist`, `flange`, `ft_sensor`, `tool`, `tool_centre` in this project's URDF).
    pub fn link_poses(&self, q: &[f64; JOINT_COUNT]) -> [LinkPose<'_>; LINK_COUNT] {
        let links = chain_state(&self.chain, q).links;
        let names = std::iter::once(self.base_link())
            .chain(self.joints().iter().map(|j| j.child_link.as_str()))
            .chain(self.fixed_joints().iter().map(|j| j.child_link.as_str()));
        let mut out = [LinkPose {
            name: self.base_link(),
            pose: Isometry3::identity(),
        }; LINK_COUNT];
        for ((slot, name), pose) in out.iter_mut().zip(names).zip(links) {
            *slot = LinkPose { name, pose };
        }
        out
    }

    /// Linear velocity of the tool centre C in the base frame per unit joint rate, at `q`
    /// (rad): column `i` is ∂p_C/∂q_i in m/rad, so v_C = J · q̇. Analytic: column `i` is
    /// ω_i × (p_C − p_i) for the axis direction ω_i through the point p_i of joint `i`.
    pub fn tool_centre_jacobian(&self, q: &[f64; JOINT_COUNT]) -> Matrix3x5<f64> {
        tool_centre_jacobian(&self.chain, q)
    }

    /// Joint angles (rad) that put the tool centre C at `target_c` (base frame, m) with the
    /// tool axis pointing straight down (−z of the base) and the tool turned to `roll`.
    ///
    /// `roll` (rad) is the direction of the tool frame's x axis: the angle from base +x to
    /// tool x, counter-clockwise about base +z (seen from above), whatever q1. At roll 0 the
    /// tool frame (and sensor frame S) is Rx(π) in the base frame: x = +x, y = −y, z = −z.
    /// The closed form is [`super::ik`]'s.
    ///
    /// # Errors
    /// [`IkError::NonFinite`] for a NaN or infinite input; [`IkError::Unreachable`] when no
    /// tool-down pose reaches the target (too far, too high, too close to the shoulder or to
    /// the base axis); [`IkError::JointLimit`] for the first joint, base to roll, that the pose
    /// would drive outside its URDF limits.
    pub fn ik_tool_down(
        &self,
        target_c: Point3<f64>,
        roll: f64,
        elbow: Elbow,
    ) -> Result<[f64; JOINT_COUNT], IkError> {
        ik_tool_down(&self.chain, &self.tool_down, target_c, roll, elbow)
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

#[cfg(test)]
mod tests {
    use super::super::kinematics::{fk, tool_centre_rotation};
    use crate::robot::UrdfSource;

    /// The rotation alone is the full forward kinematics' rotation, to the last bit, over
    /// configurations across the joints' ranges.
    #[test]
    fn the_tool_centre_rotation_is_the_forward_kinematics_rotation_exactly() {
        let model = UrdfSource::Bundled.model().unwrap();
        let chain = &model.chain;
        for i in 0..200 {
            let t = f64::from(i);
            let q = std::array::from_fn(|j| {
                let limits = &chain.joints[j].limits;
                let phase = (t * (0.37 + 0.11 * j as f64)).sin() * 0.5 + 0.5;
                limits.lower + phase * (limits.upper - limits.lower)
            });
            let bits = |r: nalgebra::UnitQuaternion<f64>| r.coords.map(f64::to_bits);
            let full = fk(chain, &q).tool_centre.rotation;
            assert_eq!(
                bits(tool_centre_rotation(chain, &q)),
                bits(full),
                "q = {q:?}"
            );
        }
    }
}
