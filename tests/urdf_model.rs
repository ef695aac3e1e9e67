//! The SCORBOT-ER VII URDF in `assets/`: valid for other tools (`check_urdf`), and its
//! geometry and ranges are the manual's (ARCHITECTURE.md, "SCORBOT-ER VII facts").

use std::path::Path;
use std::process::Command;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scorbot_er7.urdf");

#[test]
fn check_urdf_accepts_the_model() {
    // `scripts/install-test-tools` installs check_urdf (Debian liburdfdom-tools).
    let output = Command::new("check_urdf")
        .arg(URDF)
        .output()
        .expect("check_urdf is not installed: run scripts/install-test-tools");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "check_urdf failed:\n{stdout}{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(stdout.contains("root Link: base_link"), "{stdout}");
}

fn robot() -> urdf_rs::Robot {
    urdf_rs::read_file(Path::new(URDF)).expect("the URDF parses")
}

fn joint<'a>(robot: &'a urdf_rs::Robot, name: &str) -> &'a urdf_rs::Joint {
    robot
        .joints
        .iter()
        .find(|j| j.name == name)
        .unwrap_or_else(|| panic!("joint {name} missing"))
}

fn origin(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = *pose.xyz;
    let [roll, pitch, yaw] = *pose.rpy;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

/// Pose of the `tool_centre` link in the base frame for joint angles `q` (base … roll),
/// composing the URDF's joint origins and axes along the chain.
fn tool_centre(robot: &urdf_rs::Robot, q: [f64; 5]) -> Isometry3<f64> {
    let chain = [
        ("base", Some(q[0])),
        ("shoulder", Some(q[1])),
        ("elbow", Some(q[2])),
        ("wrist_pitch", Some(q[3])),
        ("wrist_roll", Some(q[4])),
        ("ft_sensor_mount", None),
        ("tool_mount", None),
        ("tool_centre_joint", None),
    ];
    chain
        .iter()
        .fold(Isometry3::identity(), |pose, (name, angle)| {
            let j = joint(robot, name);
            let motion = match angle {
                Some(a) => {
                    let [x, y, z] = *j.axis.xyz;
                    let axis = nalgebra::Unit::new_normalize(Vector3::new(x, y, z));
                    UnitQuaternion::from_axis_angle(&axis, *a)
                }
                None => UnitQuaternion::identity(),
            };
            pose * origin(&j.origin) * motion
        })
}

#[test]
fn the_chain_has_the_manuals_five_revolute_axes_then_sensor_and_tool() {
    let robot = robot();
    let revolute: Vec<&str> = robot
        .joints
        .iter()
        .filter(|j| matches!(j.joint_type, urdf_rs::JointType::Revolute))
        .map(|j| j.name.as_str())
        .collect();
    assert_eq!(
        revolute,
        ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll"]
    );
    for link in ["ft_sensor", "tool", "tool_centre"] {
        assert!(
            robot.links.iter().any(|l| l.name == link),
            "link {link} missing"
        );
    }
    // Axis ranges from the manual: 250°, 170°, 225°, 180°, 360°.
    let ranges = [
        ("base", 250.0),
        ("shoulder", 170.0),
        ("elbow", 225.0),
        ("wrist_pitch", 180.0),
        ("wrist_roll", 360.0),
    ];
    for (name, degrees) in ranges {
        let limit = &joint(&robot, name).limit;
        let span = (limit.upper - limit.lower).to_degrees();
        assert!(
            (span - degrees).abs() < 1e-4,
            "{name}: {span}° instead of {degrees}°"
        );
    }
}

/// The manual's dimensions in closed form: shoulder 358.5 mm up and 50 mm forward, upper arm
/// 300 mm, forearm 250 mm, wrist pitch axis to tool centre 251 mm.
fn closed_form(q: [f64; 5]) -> Vector3<f64> {
    let (q2, q23, q234) = (q[1], q[1] + q[2], q[1] + q[2] + q[3]);
    let r = 0.050 + 0.300 * q2.cos() + 0.250 * q23.cos() + 0.251 * q234.cos();
    let z = 0.3585 + 0.300 * q2.sin() + 0.250 * q23.sin() + 0.251 * q234.sin();
    Vector3::new(r * q[0].cos(), r * q[0].sin(), z)
}

#[test]
fn forward_kinematics_matches_the_manuals_dimensions() {
    let robot = robot();
    // Fully stretched: the manual's 851 mm reach at shoulder height.
    let stretched = tool_centre(&robot, [0.0; 5]).translation.vector;
    assert!(
        (stretched - Vector3::new(0.851, 0.0, 0.3585)).norm() < 1e-9,
        "{stretched}"
    );
    for q in [
        [
            0.0,
            30f64.to_radians(),
            -90f64.to_radians(),
            -30f64.to_radians(),
            0.0,
        ],
        [0.4, 0.9, -1.7, -0.8, 1.0],
        [-1.2, 0.2, -0.5, 0.6, -2.0],
    ] {
        let pose = tool_centre(&robot, q);
        assert!(
            (pose.translation.vector - closed_form(q)).norm() < 1e-9,
            "q = {q:?}"
        );
    }
    // With q2 + q3 + q4 = -90° the tool axis (z of the tool frames) points straight down.
    let q = [
        0.3,
        0.5,
        -1.6,
        -std::f64::consts::FRAC_PI_2 - 0.5 + 1.6,
        0.7,
    ];
    let axis = tool_centre(&robot, q).rotation * Vector3::z();
    assert!((axis + Vector3::z()).norm() < 1e-12, "tool axis {axis}");
}
