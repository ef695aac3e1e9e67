//! Folding a link that hangs on a fixed joint into its parent before the URDF goes to rapier
//! (what MuJoCo's `fusestatic` does): the pair moves as one rigid body anyway, and every
//! multibody link costs rapier a share of its mass matrix, Coriolis terms and forward
//! kinematics at every step.

use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3};
use rapier3d_urdf::urdf_rs;

/// Folds the child of the fixed joint `joint_name` into the joint's parent: the child's mass
/// and inertia join the parent's (the combined centre of mass, the tensors rotated into the
/// parent frame and moved there by the parallel-axis theorem), the child's own children hang
/// from the parent through the composed origin, and the joint and the child disappear.
/// Returns the child frame in the parent frame.
///
/// The child must carry no collision shapes (the world keeps only the probe's), so that no
/// geometry is silently dropped. On an error the robot is left as it was.
pub fn fuse_fixed_child(
    robot: &mut urdf_rs::Robot,
    joint_name: &str,
) -> Result<Isometry3<f64>, String> {
    let index = robot
        .joints
        .iter()
        .position(|j| j.name == joint_name)
        .ok_or_else(|| format!("joint `{joint_name}` not found"))?;
    let joint = &robot.joints[index];
    if !matches!(joint.joint_type, urdf_rs::JointType::Fixed) {
        return Err(format!("joint `{joint_name}` is not fixed"));
    }
    let find = |name: &str| {
        robot
            .links
            .iter()
            .position(|l| l.name == name)
            .ok_or_else(|| format!("link `{name}` not found"))
    };
    let child_index = find(&joint.child.link)?;
    let parent_index = find(&joint.parent.link)?;
    if parent_index == child_index {
        return Err(format!("joint `{joint_name}` joins a link to itself"));
    }
    if !robot.links[child_index].collision.is_empty() {
        return Err(format!(
            "link `{}` has collision shapes; fusing would drop them",
            joint.child.link
        ));
    }
    let joint = robot.joints.remove(index);
    let child = robot.links.remove(child_index);
    let parent_to_child = isometry(&joint.origin);
    let parent_index = parent_index - usize::from(parent_index > child_index);
    let parent = &mut robot.links[parent_index];
    parent.inertial = combined_inertial(&parent.inertial, &child.inertial, &parent_to_child);
    for grandchild_joint in robot
        .joints
        .iter_mut()
        .filter(|j| j.parent.link == child.name)
    {
        grandchild_joint.parent.link = joint.parent.link.clone();
        grandchild_joint.origin =
            urdf_pose(&(parent_to_child * isometry(&grandchild_joint.origin)));
    }
    Ok(parent_to_child)
}

/// The inertial of two rigidly joined bodies in the first body's frame; `first_to_second`
/// places the second body's frame in the first's.
fn combined_inertial(
    first: &urdf_rs::Inertial,
    second: &urdf_rs::Inertial,
    first_to_second: &Isometry3<f64>,
) -> urdf_rs::Inertial {
    let parts = [
        (
            first.mass.value,
            isometry(&first.origin),
            tensor(&first.inertia),
        ),
        (
            second.mass.value,
            first_to_second * isometry(&second.origin),
            tensor(&second.inertia),
        ),
    ];
    let mass: f64 = parts.iter().map(|(m, _, _)| m).sum();
    let centre = if mass > 0.0 {
        parts
            .iter()
            .map(|(m, frame, _)| frame.translation.vector * *m)
            .sum::<Vector3<f64>>()
            / mass
    } else {
        Vector3::zeros()
    };
    let inertia: Matrix3<f64> = parts
        .iter()
        .map(|(m, frame, i)| {
            let r = frame.rotation.to_rotation_matrix();
            let d = frame.translation.vector - centre;
            r * i * r.transpose()
                + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * *m
        })
        .sum();
    urdf_rs::Inertial {
        origin: urdf_rs::Pose {
            xyz: urdf_rs::Vec3(centre.into()),
            rpy: urdf_rs::Vec3([0.0; 3]),
        },
        mass: urdf_rs::Mass { value: mass },
        inertia: urdf_rs::Inertia {
            ixx: inertia[(0, 0)],
            ixy: inertia[(0, 1)],
            ixz: inertia[(0, 2)],
            iyy: inertia[(1, 1)],
            iyz: inertia[(1, 2)],
            izz: inertia[(2, 2)],
        },
    }
}

fn tensor(i: &urdf_rs::Inertia) -> Matrix3<f64> {
    Matrix3::new(
        i.ixx, i.ixy, i.ixz, //
        i.ixy, i.iyy, i.iyz, //
        i.ixz, i.iyz, i.izz,
    )
}

/// A URDF `<origin>` as an isometry (rpy = fixed-axis x, y, z rotations).
fn isometry(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [roll, pitch, yaw] = pose.rpy.0;
    Isometry3::from_parts(
        Vector3::from(pose.xyz.0).into(),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

fn urdf_pose(isometry: &Isometry3<f64>) -> urdf_rs::Pose {
    let (roll, pitch, yaw) = isometry.rotation.euler_angles();
    urdf_rs::Pose {
        xyz: urdf_rs::Vec3(isometry.translation.vector.into()),
        rpy: urdf_rs::Vec3([roll, pitch, yaw]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two point-like masses of a dumbbell: the combined inertia about the common centre is
    /// Σ m d² across the axis, 0 along it.
    #[test]
    fn two_point_masses_make_a_dumbbell() {
        let point = |mass: f64, x: f64| urdf_rs::Inertial {
            origin: urdf_rs::Pose {
                xyz: urdf_rs::Vec3([x, 0.0, 0.0]),
                rpy: urdf_rs::Vec3([0.0; 3]),
            },
            mass: urdf_rs::Mass { value: mass },
            inertia: urdf_rs::Inertia::default(),
        };
        let joined = combined_inertial(
            &point(1.0, 0.0),
            &point(3.0, 0.0),
            &Isometry3::translation(0.4, 0.0, 0.0),
        );
        assert_eq!(joined.mass.value, 4.0);
        assert!((joined.origin.xyz.0[0] - 0.3).abs() < 1e-15);
        // 1 kg at 0.3 m and 3 kg at 0.1 m from the centre: 0.09 + 0.03 = 0.12 kg·m².
        assert!((joined.inertia.iyy - 0.12).abs() < 1e-15);
        assert!((joined.inertia.izz - 0.12).abs() < 1e-15);
        assert!(joined.inertia.ixx.abs() < 1e-15);
    }

    const CHAIN: &str = r#"<robot name="chain">
  <link name="a"/>
  <joint name="a_to_b" type="fixed">
    <parent link="a"/><child link="b"/>
    <origin xyz="0.1 0 0" rpy="0 0 1.5707963267948966"/>
  </joint>
  <link name="b"><inertial><mass value="2"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <joint name="b_to_c" type="fixed">
    <parent link="b"/><child link="c"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
  </joint>
  <link name="c"><collision><geometry><sphere radius="0.01"/></geometry></collision></link>
</robot>"#;

    /// The child's children hang from the parent through the composed origin: `c` sits 0.2 m
    /// along `b`'s x, which is turned 90° about z and 0.1 m along `a`'s x.
    #[test]
    fn grandchildren_are_moved_to_the_parent() {
        let mut robot = urdf_rs::read_from_string(CHAIN).unwrap();
        let a_to_b = fuse_fixed_child(&mut robot, "a_to_b").unwrap();
        assert!((a_to_b.translation.vector - Vector3::new(0.1, 0.0, 0.0)).norm() < 1e-15);
        assert_eq!(robot.links.len(), 2);
        assert_eq!(robot.links[0].inertial.mass.value, 2.0);
        let joint = &robot.joints[0];
        assert_eq!(joint.parent.link, "a");
        let [x, y, z] = joint.origin.xyz.0;
        assert!((x - 0.1).abs() < 1e-12 && (y - 0.2).abs() < 1e-12 && z.abs() < 1e-12);
        assert!((joint.origin.rpy.0[2] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    /// Fusing a child with collision shapes would drop them: an error naming the link.
    #[test]
    fn a_child_with_collision_shapes_is_refused() {
        let mut robot = urdf_rs::read_from_string(CHAIN).unwrap();
        let error = fuse_fixed_child(&mut robot, "b_to_c").unwrap_err();
        assert!(error.contains("`c`"), "{error}");
        assert_eq!((robot.links.len(), robot.joints.len()), (3, 2));
        assert!(fuse_fixed_child(&mut robot, "no_such_joint").is_err());
    }

    /// A rotated child's tensor turns with it: a rod along the child's x, turned 90° about z,
    /// lies along the parent's y.
    #[test]
    fn a_rotated_child_tensor_is_turned_into_the_parent_frame() {
        let rod = urdf_rs::Inertial {
            origin: urdf_rs::Pose::default(),
            mass: urdf_rs::Mass { value: 2.0 },
            inertia: urdf_rs::Inertia {
                ixx: 0.0,
                iyy: 0.5,
                izz: 0.5,
                ..urdf_rs::Inertia::default()
            },
        };
        let nothing = urdf_rs::Inertial::default();
        let turned = Isometry3::rotation(Vector3::z() * std::f64::consts::FRAC_PI_2);
        let joined = combined_inertial(&nothing, &rod, &turned);
        assert!((joined.inertia.ixx - 0.5).abs() < 1e-12);
        assert!(joined.inertia.iyy.abs() < 1e-12);
        assert!((joined.inertia.izz - 0.5).abs() < 1e-12);
        assert!(joined.inertia.ixy.abs() < 1e-12);
    }
}
