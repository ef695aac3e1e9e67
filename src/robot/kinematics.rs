//! Forward kinematics and the tool-centre Jacobian, composing the URDF joint transforms.

use nalgebra::{Isometry3, Matrix3x5, Point3, Unit, UnitQuaternion, Vector3};

use super::chain::{Chain, JOINT_COUNT, LINK_COUNT};

/// Index of the flange link (child of `wrist_roll`) in the chain's link list.
const FLANGE: usize = JOINT_COUNT;
/// Index of the sensor link `ft_sensor` (frame S).
const SENSOR: usize = JOINT_COUNT + 1;
/// Index of the tool-centre link `tool_centre` (frame C).
const TOOL_CENTRE: usize = LINK_COUNT - 1;

/// Where the end of the arm is for one joint configuration; every pose is in the base frame
/// (see [`ArmModel`](super::ArmModel)), translations in m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmPose {
    /// The flange frame (`flange` link, child of `wrist_roll`; z along the tool axis).
    pub flange: Isometry3<f64>,
    /// The sensor frame S (`ft_sensor` link: origin on the measuring face, z along the tool
    /// axis, away from the flange). The wrist wrench is measured in this frame.
    pub sensor: Isometry3<f64>,
    /// The tool-centre frame C (`tool_centre` link: the probe centre, axes = sensor axes).
    pub tool_centre: Isometry3<f64>,
}

impl ArmPose {
    /// The tool (approach) axis: z of frame C in the base frame, pointing from the flange
    /// towards the tool tip.
    pub fn tool_axis(&self) -> Unit<Vector3<f64>> {
        Unit::new_unchecked(self.tool_centre.rotation * Vector3::z())
    }
}

/// The pose of one link frame in the base frame, for rendering.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkPose<'a> {
    /// URDF link name.
    pub name: &'a str,
    /// Pose of the link frame in the base frame (translation in m).
    pub pose: Isometry3<f64>,
}

/// Link frames and world axis lines of the revolute joints at one configuration.
#[derive(Debug, Clone, Copy)]
pub(super) struct ChainState {
    /// Link poses in the base frame: base link, the five revolute children, the three fixed
    /// children.
    pub(super) links: [Isometry3<f64>; LINK_COUNT],
    /// For each revolute joint, a point of its axis and its direction, base frame.
    pub(super) axes: [(Point3<f64>, Unit<Vector3<f64>>); JOINT_COUNT],
}

/// Composes the chain's transforms at joint angles `q` (rad).
pub(super) fn chain_state(chain: &Chain, q: &[f64; JOINT_COUNT]) -> ChainState {
    let mut links = [Isometry3::identity(); LINK_COUNT];
    let mut axes = [(Point3::origin(), Vector3::z_axis()); JOINT_COUNT];
    let mut pose = Isometry3::identity();
    for (i, (joint, &angle)) in chain.joints.iter().zip(q).enumerate() {
        let frame = pose * joint.origin;
        axes[i] = (
            Point3::from(frame.translation.vector),
            frame.rotation * joint.axis,
        );
        pose *= joint.transform(angle);
        links[i + 1] = pose;
    }
    for (i, joint) in chain.fixed.iter().enumerate() {
        pose *= joint.origin;
        links[JOINT_COUNT + 1 + i] = pose;
    }
    ChainState { links, axes }
}

/// The rotation of the tool-centre frame C in the base frame at joint angles `q` (rad): the
/// rotations [`chain_state`] composes, alone and in the same order, so it is
/// `fk(chain, q).tool_centre.rotation` bit for bit without the translations. The inverse
/// kinematics needs it at every physics step.
pub(super) fn tool_centre_rotation(chain: &Chain, q: &[f64; JOINT_COUNT]) -> UnitQuaternion<f64> {
    let mut rotation = UnitQuaternion::identity();
    for (joint, &angle) in chain.joints.iter().zip(q) {
        rotation *= joint.transform(angle).rotation;
    }
    for joint in &chain.fixed {
        rotation *= joint.origin.rotation;
    }
    rotation
}

/// The flange, sensor (S) and tool-centre (C) frames in the base frame at joint angles `q`
/// (rad).
pub(super) fn fk(chain: &Chain, q: &[f64; JOINT_COUNT]) -> ArmPose {
    let links = chain_state(chain, q).links;
    ArmPose {
        flange: links[FLANGE],
        sensor: links[SENSOR],
        tool_centre: links[TOOL_CENTRE],
    }
}

/// ∂p_C/∂q at `q` (rad), m/rad: column `i` is ω_i × (p_C − p_i) for the axis direction ω_i
/// through the point p_i of joint `i`.
pub(super) fn tool_centre_jacobian(chain: &Chain, q: &[f64; JOINT_COUNT]) -> Matrix3x5<f64> {
    let state = chain_state(chain, q);
    let centre = Point3::from(state.links[TOOL_CENTRE].translation.vector);
    let mut jacobian = Matrix3x5::zeros();
    for (i, (point, axis)) in state.axes.iter().enumerate() {
        jacobian.set_column(i, &axis.cross(&(centre - point)));
    }
    jacobian
}
