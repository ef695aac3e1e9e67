//! Closed-form inverse kinematics with the tool pointing straight down.
//!
//! The geometry is read off the URDF chain at zero (all joints 0) when the model is built, so
//! the solution always agrees with [`ArmModel::fk`](super::ArmModel::fk): the base axis (vertical), the shoulder
//! axis position (height and forward offset), the upper arm and forearm vectors in the arm
//! plane, the lateral offset of the tool centre from the base axis, the wrist-pitch-axis →
//! tool-centre vector, and the signs of the axes.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::{Point3, Rotation2, Vector2, Vector3};

use super::chain::{Chain, JOINT_COUNT, LINK_COUNT, RevoluteJoint};
use super::error::{IkError, UnreachableReason};
use super::kinematics::{ChainState, tool_centre_rotation};

/// Closest horizontal distance of a target from the base axis (beyond the arm's lateral
/// offset) that [`ArmModel::ik_tool_down`](super::ArmModel::ik_tool_down) accepts, m. Nearer, the waist angle is undefined
/// or arbitrarily sensitive to the target.
pub const MIN_AXIS_DISTANCE: f64 = 1e-6;

/// How far beyond its URDF limit an inverse-kinematics joint angle may fall from rounding
/// alone, rad; such angles are clamped onto the limit.
pub const LIMIT_TOLERANCE: f64 = 1e-9;

/// Tolerance of the structural checks on the URDF geometry (unit vectors, m).
const GEOMETRY_TOLERANCE: f64 = 1e-9;

/// Shortest upper arm or forearm the planar solution accepts, m.
const MIN_LINK_LENGTH: f64 = 1e-6;

/// Rounding allowance on the cosine of the elbow bend at full stretch or full fold.
const COS_TOLERANCE: f64 = 1e-12;

/// Which of the two tool-down solutions to take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Elbow {
    /// The elbow above the line from the shoulder axis to the wrist pitch axis: the forearm
    /// bends down at the elbow (q3 < 0 with this project's URDF). The SCORBOT's working
    /// posture over a table.
    Up,
    /// The elbow below that line: the forearm bends up at the elbow (q3 > 0 here).
    Down,
}

/// The arm's geometry in its vertical plane, derived from the URDF at zero.
///
/// Arm-plane coordinates are (u, h): u horizontal, forward, in the plane of the arm (the
/// base frame's x-z plane when q1 = 0), measured from the base axis; h = base z. Angles in
/// that plane are counter-clockwise seen from −y of the arm (positive = raising).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct ToolDownGeometry {
    /// (x, y) of the base axis in the base frame, m.
    base_axis: Vector2<f64>,
    /// +1 if the base joint turns counter-clockwise seen from above for q1 > 0, else −1.
    base_sign: f64,
    /// Offset of the tool centre from the arm plane through the base axis, along the arm
    /// frame's y (left), m; unchanged by q2 … q5.
    lateral: f64,
    /// Shoulder axis, arm plane, m.
    shoulder: Vector2<f64>,
    /// Length of the shoulder axis → elbow axis, arm plane, m.
    upper_arm_length: f64,
    /// Length of the elbow axis → wrist pitch axis, arm plane, m.
    forearm_length: f64,
    /// Elevation of the shoulder axis → elbow axis at zero, rad.
    upper_arm_offset: f64,
    /// Elevation of the elbow axis → wrist pitch axis at zero, rad.
    forearm_offset: f64,
    /// For the shoulder, elbow and wrist pitch: +1 if q > 0 raises the link, else −1.
    pitch_signs: [f64; 3],
    /// +1 if the roll axis points along the tool axis, else −1.
    roll_sign: f64,
    /// Sum of the three pitch elevations that points the tool axis straight down, rad.
    tool_elevation: f64,
    /// Wrist pitch axis → tool centre with the tool pointing down, arm plane, m.
    wrist_to_centre: Vector2<f64>,
}

impl ToolDownGeometry {
    /// Reads the geometry from the chain at zero, or says which assumption it breaks.
    pub(super) fn derive(zero: &ChainState) -> Result<Self, String> {
        let [base, shoulder, elbow, pitch, roll] = zero.axes;
        let centre = zero.links[LINK_COUNT - 1];
        let tool_axis = centre.rotation * Vector3::z();
        let centre = centre.translation.vector;

        if base.1.x.abs() > GEOMETRY_TOLERANCE || base.1.y.abs() > GEOMETRY_TOLERANCE {
            return Err(format!("the `base` axis {} is not vertical", show(&base.1)));
        }
        let mut pitch_signs = [0.0; 3];
        for (sign, (name, (_, axis))) in pitch_signs.iter_mut().zip(
            ["shoulder", "elbow", "wrist_pitch"]
                .into_iter()
                .zip([shoulder, elbow, pitch]),
        ) {
            if axis.x.abs() > GEOMETRY_TOLERANCE || axis.z.abs() > GEOMETRY_TOLERANCE {
                return Err(format!(
                    "the `{name}` axis {} is not along the base y axis at zero",
                    show(&axis)
                ));
            }
            *sign = -axis.y.signum();
        }
        if tool_axis.y.abs() > GEOMETRY_TOLERANCE {
            return Err("the tool axis at zero is not in the base x-z plane".to_owned());
        }
        if roll.1.cross(&tool_axis).norm() > GEOMETRY_TOLERANCE {
            return Err("the `wrist_roll` axis is not the tool axis".to_owned());
        }
        if (centre - roll.0.coords).cross(&roll.1).norm() > GEOMETRY_TOLERANCE {
            return Err("the tool centre is not on the `wrist_roll` axis".to_owned());
        }

        let planar = |p: Vector3<f64>| Vector2::new(p.x - base.0.x, p.z);
        let shoulder_point = planar(shoulder.0.coords);
        let elbow_point = planar(elbow.0.coords);
        let wrist_point = planar(pitch.0.coords);
        let upper_arm = elbow_point - shoulder_point;
        let forearm = wrist_point - elbow_point;
        if upper_arm.norm() < MIN_LINK_LENGTH || forearm.norm() < MIN_LINK_LENGTH {
            return Err("the upper arm or the forearm has no length in the arm plane".to_owned());
        }
        let tool_elevation = -FRAC_PI_2 - tool_axis.z.atan2(tool_axis.x);
        Ok(Self {
            base_axis: Vector2::new(base.0.x, base.0.y),
            base_sign: base.1.z.signum(),
            lateral: centre.y - base.0.y,
            shoulder: shoulder_point,
            upper_arm_length: upper_arm.norm(),
            forearm_length: forearm.norm(),
            upper_arm_offset: upper_arm.y.atan2(upper_arm.x),
            forearm_offset: forearm.y.atan2(forearm.x),
            pitch_signs,
            roll_sign: roll.1.dot(&tool_axis).signum(),
            tool_elevation,
            wrist_to_centre: Rotation2::new(tool_elevation) * (planar(centre) - wrist_point),
        })
    }
}

/// Joint angles (rad) that put the tool centre C at `target_c` (base frame, m) with the tool
/// axis pointing straight down, the tool turned to `roll` (rad), for the chosen `elbow`;
/// `g` is the geometry derived from `chain` at zero. The errors and the roll convention are
/// [`ArmModel::ik_tool_down`](super::ArmModel::ik_tool_down)'s.
///
/// Closed form: q1 faces the arm plane to the target (allowing for the lateral offset), the
/// wrist pitch axis sits a fixed vector above C, a planar two-link solution gives q2, q3 for
/// the chosen `elbow`, q4 completes the elevation that points the tool down, and q5 sets the
/// roll. Each angle is wrapped by 2π into its limits where that helps.
pub(super) fn ik_tool_down(
    chain: &Chain,
    g: &ToolDownGeometry,
    target_c: Point3<f64>,
    roll: f64,
    elbow: Elbow,
) -> Result<[f64; JOINT_COUNT], IkError> {
    if !target_c.iter().all(|v| v.is_finite()) {
        return Err(IkError::NonFinite { input: "target" });
    }
    if !roll.is_finite() {
        return Err(IkError::NonFinite { input: "roll" });
    }
    let unreachable = |reason| IkError::Unreachable {
        target: target_c,
        reason,
    };

    // Waist: turn the arm plane, offset sideways by `lateral`, through the target.
    let horizontal = target_c.xy().coords - g.base_axis;
    let distance = horizontal.norm();
    let lateral = g.lateral;
    if distance - lateral.abs() < MIN_AXIS_DISTANCE {
        return Err(unreachable(UnreachableReason::NearBaseAxis { distance }));
    }
    let forward = ((distance - lateral) * (distance + lateral)).sqrt();
    let waist = horizontal.y.atan2(horizontal.x) - lateral.atan2(forward);

    // Arm plane: the wrist pitch axis above C, then the shoulder–elbow–wrist triangle.
    let wrist = Vector2::new(forward, target_c.z) - g.wrist_to_centre;
    let reach = wrist - g.shoulder;
    let span = reach.norm();
    let (a, b) = (g.upper_arm_length, g.forearm_length);
    let cos_bend = (span * span - a * a - b * b) / (2.0 * a * b);
    if cos_bend > 1.0 + COS_TOLERANCE {
        return Err(unreachable(UnreachableReason::BeyondReach {
            distance: span,
            reach: a + b,
        }));
    }
    if cos_bend < -1.0 - COS_TOLERANCE {
        return Err(unreachable(UnreachableReason::InsideInnerReach {
            distance: span,
            inner: (a - b).abs(),
        }));
    }
    let bend_magnitude = cos_bend.clamp(-1.0, 1.0).acos();
    // `bend` = forearm direction − upper arm direction; negative bends the forearm down.
    let bend = match elbow {
        Elbow::Up => -bend_magnitude,
        Elbow::Down => bend_magnitude,
    };
    let upper_arm_direction = reach.y.atan2(reach.x) - (b * bend.sin()).atan2(a + b * bend.cos());
    let shoulder = upper_arm_direction - g.upper_arm_offset;
    let elbow_angle = bend + g.upper_arm_offset - g.forearm_offset;
    let pitch = g.tool_elevation - shoulder - elbow_angle;

    let mut q = [
        g.base_sign * waist,
        g.pitch_signs[0] * shoulder,
        g.pitch_signs[1] * elbow_angle,
        g.pitch_signs[2] * pitch,
        0.0,
    ];
    // Roll: the tool x azimuth at q5 = 0, turned to `roll` about the (vertical) roll axis.
    let tool_x = tool_centre_rotation(chain, &q) * Vector3::x();
    q[4] = g.roll_sign * (tool_x.y.atan2(tool_x.x) - roll);

    for (angle, joint) in q.iter_mut().zip(&chain.joints) {
        *angle = fit_limits(joint, *angle)?;
    }
    Ok(q)
}

/// A direction as `(x, y, z)` for messages.
fn show(v: &Vector3<f64>) -> String {
    format!("({:.6}, {:.6}, {:.6})", v.x, v.y, v.z)
}

/// `angle` or an equivalent `angle + 2πk` inside the joint's limits (within
/// [`LIMIT_TOLERANCE`], then clamped), or the limit error.
fn fit_limits(joint: &RevoluteJoint, angle: f64) -> Result<f64, IkError> {
    let (lower, upper) = (joint.limits.lower, joint.limits.upper);
    let wrapped = lower + (angle - lower).rem_euclid(TAU);
    [angle, wrapped, wrapped - TAU]
        .into_iter()
        .find(|c| (lower - LIMIT_TOLERANCE..=upper + LIMIT_TOLERANCE).contains(c))
        .map(|c| c.clamp(lower, upper))
        .ok_or_else(|| {
            let middle = 0.5 * (lower + upper);
            IkError::JointLimit {
                joint: joint.name,
                value_rad: middle + (angle - middle + PI).rem_euclid(TAU) - PI,
                lower,
                upper,
            }
        })
}
