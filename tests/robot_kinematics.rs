//! The arm model built from `assets/scorbot_er7.urdf`: forward kinematics against the
//! manual's dimensions, tool-down inverse kinematics round trips, joint limits, unreachable
//! targets, the Jacobian, and every bad URDF with its one-line error.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use scorbot_sim::robot::{
    ArmModel, ArmPose, Elbow, IkError, JOINT_COUNT, LINK_COUNT, UnreachableReason, UrdfError,
};

/// Random wrist pitch and roll angles stay this far inside their ±90° and ±180° limits.
const PITCH: f64 = FRAC_PI_2 - 1e-3;
const ROLL: f64 = PI - 1e-3;

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scorbot_er7.urdf");

fn arm() -> ArmModel {
    ArmModel::from_urdf_file(URDF).expect("the project's URDF loads")
}

fn urdf_text() -> String {
    std::fs::read_to_string(URDF).expect("the URDF is readable")
}

/// The manual's dimensions in closed form (ARCHITECTURE.md): shoulder 358.5 mm up and 50 mm
/// forward, upper arm 300 mm, forearm 250 mm, wrist pitch axis to tool centre 251 mm.
fn closed_form(q: &[f64; JOINT_COUNT]) -> Point3<f64> {
    let (q2, q23, q234) = (q[1], q[1] + q[2], q[1] + q[2] + q[3]);
    let r = 0.050 + 0.300 * q2.cos() + 0.250 * q23.cos() + 0.251 * q234.cos();
    let z = 0.3585 + 0.300 * q2.sin() + 0.250 * q23.sin() + 0.251 * q234.sin();
    Point3::new(r * q[0].cos(), r * q[0].sin(), z)
}

fn position(pose: &Isometry3<f64>) -> Point3<f64> {
    Point3::from(pose.translation.vector)
}

/// Angle between the tool axis and straight down, rad (atan2 form: exact near zero).
fn tilt_from_down(pose: &ArmPose) -> f64 {
    let axis = pose.tool_axis();
    let down = -Vector3::z();
    axis.cross(&down).norm().atan2(axis.dot(&down))
}

/// Direction of the tool frame's x axis about base +z from base +x, rad.
fn tool_roll(pose: &ArmPose) -> f64 {
    let x = pose.tool_centre.rotation * Vector3::x();
    x.y.atan2(x.x)
}

/// `a − b` wrapped into [−π, π).
fn angle_diff(a: f64, b: f64) -> f64 {
    (a - b + PI).rem_euclid(TAU) - PI
}

fn tool_down_q() -> [f64; JOINT_COUNT] {
    [
        0.0,
        30f64.to_radians(),
        -90f64.to_radians(),
        -30f64.to_radians(),
        0.0,
    ]
}

fn assert_within_limits(arm: &ArmModel, q: &[f64; JOINT_COUNT]) {
    for (angle, joint) in q.iter().zip(arm.joints()) {
        assert!(
            joint.limits.contains(*angle),
            "{}: {angle} outside [{}, {}]",
            joint.name,
            joint.limits.lower,
            joint.limits.upper
        );
    }
}

// ------------------------------------------------------------------------------------------
// Forward kinematics
// ------------------------------------------------------------------------------------------

#[test]
fn fk_at_zero_is_the_manuals_reach_at_shoulder_height() {
    let pose = arm().fk(&[0.0; JOINT_COUNT]);
    let centre = position(&pose.tool_centre);
    assert!(
        (centre - Point3::new(0.851, 0.0, 0.3585)).norm() < 1e-12,
        "{centre}"
    );
    // Stretched forward: the tool axis along +x.
    assert!((pose.tool_axis().into_inner() - Vector3::x()).norm() < 1e-12);
}

#[test]
fn fk_at_the_urdf_tool_down_pose_points_the_tool_down_at_the_documented_point() {
    let pose = arm().fk(&tool_down_q());
    let centre = position(&pose.tool_centre);
    assert!(
        (centre - Point3::new(0.434808, 0.0, 0.040994)).norm() < 1e-6,
        "{centre}"
    );
    assert!(tilt_from_down(&pose) < 1e-12);
    // The URDF header: the tool frame is then Rx(π) in the base frame.
    let expected = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
    assert!(pose.tool_centre.rotation.angle_to(&expected) < 1e-12);
    assert!(pose.sensor.rotation.angle_to(&expected) < 1e-12);
    // The sensor's measuring face is 0.145 m above the probe centre, the flange 0.201 m.
    let sensor = position(&pose.sensor);
    assert!((sensor - (centre + Vector3::new(0.0, 0.0, 0.145))).norm() < 1e-12);
    let flange = position(&pose.flange);
    assert!((flange - (centre + Vector3::new(0.0, 0.0, 0.201))).norm() < 1e-12);
}

#[test]
fn sensor_and_tool_centre_relative_to_the_flange_are_the_urdf_mounts() {
    let arm = arm();
    let sensor = arm.flange_to_sensor();
    assert!((sensor.translation.vector - Vector3::new(0.0, 0.0, 0.056)).norm() < 1e-15);
    assert!(sensor.rotation.angle() < 1e-15);
    let centre = arm.flange_to_tool_centre();
    assert!((centre.translation.vector - Vector3::new(0.0, 0.0, 0.201)).norm() < 1e-15);
    assert!(centre.rotation.angle() < 1e-15);
    let q = [0.3, 0.7, -1.1, 0.2, -2.5];
    let pose = arm.fk(&q);
    assert!((pose.flange * sensor).translation.vector == pose.sensor.translation.vector);
    let c = pose.flange * centre;
    assert!((c.translation.vector - pose.tool_centre.translation.vector).norm() < 1e-15);
}

#[test]
fn link_poses_name_every_urdf_link_in_chain_order_and_agree_with_fk() {
    let arm = arm();
    let q = [-0.4, 1.0, -0.6, 0.5, 1.2];
    let links = arm.link_poses(&q);
    let names: Vec<&str> = links.iter().map(|l| l.name).collect();
    assert_eq!(
        names,
        [
            "base_link",
            "body",
            "upper_arm",
            "forearm",
            "wrist",
            "flange",
            "ft_sensor",
            "tool",
            "tool_centre"
        ]
    );
    assert_eq!(links.len(), LINK_COUNT);
    let pose = arm.fk(&q);
    assert_eq!(links[0].pose, Isometry3::identity());
    assert_eq!(links[5].pose, pose.flange);
    assert_eq!(links[6].pose, pose.sensor);
    assert_eq!(links[8].pose, pose.tool_centre);
    // The shoulder axis is 0.3585 m above the floor and 0.050 m forward, turned by q1.
    let upper_arm = position(&links[2].pose);
    let expected = Point3::new(0.050 * q[0].cos(), 0.050 * q[0].sin(), 0.3585);
    assert!((upper_arm - expected).norm() < 1e-12);
}

proptest! {
    #[test]
    fn fk_matches_the_closed_form_of_the_manual(
        q1 in -2.18..2.18f64, q2 in -0.69..2.26f64, q3 in -2.35..1.57f64,
        q4 in -PITCH..PITCH, q5 in -ROLL..ROLL,
    ) {
        let q = [q1, q2, q3, q4, q5];
        let pose = arm().fk(&q);
        let centre = position(&pose.tool_centre);
        prop_assert!((centre - closed_form(&q)).norm() < 1e-12, "{} vs {}", centre, closed_form(&q));
        // Tool axis = (c1 c234, s1 c234, s234); q5 only spins the tool about it.
        let q234 = q2 + q3 + q4;
        let axis = Vector3::new(q1.cos() * q234.cos(), q1.sin() * q234.cos(), q234.sin());
        prop_assert!((pose.tool_axis().into_inner() - axis).norm() < 1e-12);
    }

    #[test]
    fn the_jacobian_matches_central_differences_of_fk(
        q1 in -2.18..2.18f64, q2 in -0.69..2.26f64, q3 in -2.35..1.57f64,
        q4 in -PITCH..PITCH, q5 in -ROLL..ROLL,
    ) {
        let arm = arm();
        let q = [q1, q2, q3, q4, q5];
        let jacobian = arm.tool_centre_jacobian(&q);
        let h = 1e-6;
        for i in 0..JOINT_COUNT {
            let (mut plus, mut minus) = (q, q);
            plus[i] += h;
            minus[i] -= h;
            let difference = (position(&arm.fk(&plus).tool_centre)
                - position(&arm.fk(&minus).tool_centre))
                / (2.0 * h);
            prop_assert!(
                (jacobian.column(i) - difference).norm() < 1e-8,
                "column {}: {} vs {}", i, jacobian.column(i), difference
            );
        }
        // The roll joint does not move the tool centre, which lies on its axis.
        prop_assert!(jacobian.column(4).norm() < 1e-12);
    }
}

// ------------------------------------------------------------------------------------------
// Inverse kinematics, tool down
// ------------------------------------------------------------------------------------------

/// fk(ik(target, roll)): position error (m), tool-axis tilt (rad), roll error (rad).
fn round_trip(arm: &ArmModel, target: Point3<f64>, roll: f64, elbow: Elbow) -> (f64, f64, f64) {
    let q = arm
        .ik_tool_down(target, roll, elbow)
        .unwrap_or_else(|e| panic!("{target}: {e}"));
    assert_within_limits(arm, &q);
    let pose = arm.fk(&q);
    (
        (position(&pose.tool_centre) - target).norm(),
        tilt_from_down(&pose),
        angle_diff(tool_roll(&pose), roll).abs(),
    )
}

proptest! {
    #[test]
    fn fk_of_ik_reproduces_targets_in_the_work_box(
        x in 0.30..0.55f64, y in -0.15..0.15f64, z in 0.0..0.15f64, roll in -PI..PI,
    ) {
        let arm = arm();
        let (position_error, tilt, roll_error) =
            round_trip(&arm, Point3::new(x, y, z), roll, Elbow::Up);
        prop_assert!(position_error < 1e-9, "position error {}", position_error);
        prop_assert!(tilt < 1e-9, "tilt {}", tilt);
        prop_assert!(roll_error < 1e-9, "roll error {}", roll_error);
    }

    #[test]
    fn either_elbow_gives_a_solution_within_the_limits_or_a_limit_error(
        x in 0.30..0.55f64, y in -0.15..0.15f64, z in 0.0..0.15f64, roll in -10.0..10.0f64,
        down in any::<bool>(),
    ) {
        let arm = arm();
        let elbow = if down { Elbow::Down } else { Elbow::Up };
        let target = Point3::new(x, y, z);
        match arm.ik_tool_down(target, roll, elbow) {
            Ok(q) => {
                assert_within_limits(&arm, &q);
                let pose = arm.fk(&q);
                prop_assert!((position(&pose.tool_centre) - target).norm() < 1e-9);
                prop_assert!(angle_diff(tool_roll(&pose), roll).abs() < 1e-9);
                prop_assert_eq!(q[2] < 0.0, elbow == Elbow::Up);
            }
            Err(IkError::JointLimit { value_rad, lower, upper, .. }) => {
                prop_assert!(value_rad < lower || value_rad > upper);
            }
            Err(other) => prop_assert!(false, "{}", other),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, max_global_rejects: 100_000, ..ProptestConfig::default() })]

    #[test]
    fn ik_of_fk_returns_the_tool_down_configuration(
        q1 in -2.18..2.18f64, q2 in -0.69..2.26f64, q3 in -2.35..1.57f64, q5 in -ROLL..ROLL,
    ) {
        let arm = arm();
        let q4 = -FRAC_PI_2 - q2 - q3;
        prop_assume!(q4.abs() < PITCH);
        // Clear of the stretched singularity, with the tool centre in front of the base axis.
        prop_assume!(q3.abs() > 0.05);
        let radial = 0.050 + 0.300 * q2.cos() + 0.250 * (q2 + q3).cos();
        prop_assume!(radial > 0.01);
        let q = [q1, q2, q3, q4, q5];
        let pose = arm.fk(&q);
        let elbow = if q3 < 0.0 { Elbow::Up } else { Elbow::Down };
        let solved = arm
            .ik_tool_down(position(&pose.tool_centre), tool_roll(&pose), elbow)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        for i in 0..JOINT_COUNT {
            prop_assert!((solved[i] - q[i]).abs() < 1e-9, "q{}: {} vs {}", i + 1, solved[i], q[i]);
        }
    }
}

#[test]
fn round_trip_errors_over_a_grid_of_the_work_box_stay_below_a_nanometre() {
    let arm = arm();
    let (mut worst_position, mut worst_tilt, mut worst_roll) = (0.0f64, 0.0f64, 0.0f64);
    let mut count = 0;
    for i in 0..=25 {
        for j in 0..=30 {
            for k in 0..=15 {
                let target = Point3::new(
                    0.30 + 0.01 * f64::from(i),
                    -0.15 + 0.01 * f64::from(j),
                    0.01 * f64::from(k),
                );
                let roll = -PI + 0.37 * f64::from(i + j + k);
                let (p, t, r) = round_trip(&arm, target, roll, Elbow::Up);
                worst_position = worst_position.max(p);
                worst_tilt = worst_tilt.max(t);
                worst_roll = worst_roll.max(r);
                count += 1;
            }
        }
    }
    eprintln!(
        "{count} targets: worst position error {worst_position:.3e} m, \
         tool-axis tilt {worst_tilt:.3e} rad, roll error {worst_roll:.3e} rad"
    );
    assert!(worst_position < 1e-9 && worst_tilt < 1e-9 && worst_roll < 1e-9);
}

#[test]
fn ik_solves_the_documented_tool_down_pose() {
    let arm = arm();
    let target = position(&arm.fk(&tool_down_q()).tool_centre);
    let q = arm.ik_tool_down(target, 0.0, Elbow::Up).expect("reachable");
    for (solved, expected) in q.iter().zip(tool_down_q()) {
        assert!((solved - expected).abs() < 1e-12, "{q:?}");
    }
}

#[test]
fn roll_is_the_tool_x_direction_about_base_z_whatever_the_waist_angle() {
    let arm = arm();
    // Roll 0: tool frame = Rx(π) in the base frame, also with the arm turned to the side.
    let q = arm
        .ik_tool_down(Point3::new(0.35, 0.12, 0.05), 0.0, Elbow::Up)
        .expect("reachable");
    assert!(q[0] > 0.3, "the waist turns towards +y: {q:?}");
    let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
    assert!(arm.fk(&q).tool_centre.rotation.angle_to(&down) < 1e-12);
    // Roll 0.3: tool x turned 0.3 rad counter-clockwise seen from above.
    let q = arm
        .ik_tool_down(Point3::new(0.35, 0.12, 0.05), 0.3, Elbow::Up)
        .expect("reachable");
    let x = arm.fk(&q).tool_centre.rotation * Vector3::x();
    assert!((x - Vector3::new(0.3f64.cos(), 0.3f64.sin(), 0.0)).norm() < 1e-12);
}

#[test]
fn roll_angles_are_wrapped_into_the_roll_joints_range() {
    let arm = arm();
    let target = Point3::new(0.45, -0.05, 0.02);
    let base = arm.ik_tool_down(target, 0.1, Elbow::Up).expect("reachable");
    for roll in [0.1 + TAU, 0.1 - 2.0 * TAU, 0.1 + 7.0 * TAU] {
        let q = arm
            .ik_tool_down(target, roll, Elbow::Up)
            .expect("reachable");
        for (a, b) in q.iter().zip(base) {
            assert!((a - b).abs() < 1e-9, "roll {roll}: {q:?} vs {base:?}");
        }
    }
    // Every roll in a full turn and beyond has a solution inside ±180°.
    for step in -40..=40 {
        let roll = 0.25 * f64::from(step);
        let q = arm
            .ik_tool_down(target, roll, Elbow::Up)
            .expect("reachable");
        assert_within_limits(&arm, &q);
    }
}

#[test]
fn unreachable_targets_give_the_matching_reason() {
    let arm = arm();
    let reason = |target: Point3<f64>| match arm.ik_tool_down(target, 0.0, Elbow::Up) {
        Err(IkError::Unreachable { target: t, reason }) => {
            assert_eq!(t, target);
            reason
        }
        other => panic!("{target}: expected Unreachable, got {other:?}"),
    };
    // Too far: beyond upper arm + forearm from the shoulder.
    assert!(matches!(
        reason(Point3::new(0.9, 0.0, 0.1)),
        UnreachableReason::BeyondReach { reach, .. } if (reach - 0.55).abs() < 1e-12
    ));
    // Too high above a reachable footprint.
    assert!(matches!(
        reason(Point3::new(0.3, 0.0, 0.8)),
        UnreachableReason::BeyondReach { .. }
    ));
    // Too close to the shoulder: inside the folded arm.
    assert!(matches!(
        reason(Point3::new(0.01, 0.0, 0.1)),
        UnreachableReason::InsideInnerReach { inner, .. } if (inner - 0.05).abs() < 1e-12
    ));
    // On the base axis: no waist angle.
    assert!(matches!(
        reason(Point3::new(0.0, 0.0, 0.1)),
        UnreachableReason::NearBaseAxis { .. }
    ));
    // Huge but finite coordinates are plain unreachable, not NaN.
    assert!(matches!(
        reason(Point3::new(1e300, -1e300, 1e300)),
        UnreachableReason::BeyondReach { .. }
    ));
}

#[test]
fn targets_needing_a_joint_beyond_its_limit_name_that_joint() {
    let arm = arm();
    let limit = |target: Point3<f64>, elbow| match arm.ik_tool_down(target, 0.0, elbow) {
        Err(IkError::JointLimit {
            joint,
            value_rad,
            lower,
            upper,
        }) => {
            assert!(value_rad < lower || value_rad > upper);
            joint
        }
        other => panic!("{target}: expected JointLimit, got {other:?}"),
    };
    // 0.2 m from the base axis the elbow would fold to about −146° (limit −135°).
    assert_eq!(limit(Point3::new(0.2, 0.0, 0.04), Elbow::Up), "elbow");
    // Behind the arm the waist would turn 180° (limit ±125°).
    assert_eq!(limit(Point3::new(-0.4, 0.0, 0.05), Elbow::Up), "base");
    // Elbow down over the table: the wrist cannot bend far enough to point the tool down.
    assert_eq!(
        limit(Point3::new(0.55, 0.0, 0.1), Elbow::Down),
        "wrist_pitch"
    );
}

#[test]
fn non_finite_inputs_are_errors() {
    let arm = arm();
    for target in [
        Point3::new(f64::NAN, 0.0, 0.05),
        Point3::new(0.4, f64::INFINITY, 0.05),
        Point3::new(0.4, 0.0, f64::NEG_INFINITY),
    ] {
        assert_eq!(
            arm.ik_tool_down(target, 0.0, Elbow::Up),
            Err(IkError::NonFinite { input: "target" })
        );
    }
    assert_eq!(
        arm.ik_tool_down(Point3::new(0.4, 0.0, 0.05), f64::NAN, Elbow::Up),
        Err(IkError::NonFinite { input: "roll" })
    );
}

#[test]
fn ik_follows_the_urdf_geometry_not_fixed_numbers() {
    // Forearm 0.350 m instead of 0.250, and the elbow shifted 20 mm to the left.
    let text = urdf_text().replace(
        r#"<origin xyz="0.250 0 0" rpy="0 0 0"/>         <!-- forearm length"#,
        r#"<origin xyz="0.350 0 0" rpy="0 0 0"/>         <!-- forearm length"#,
    );
    let text = text.replace(
        r#"<origin xyz="0.300 0 0" rpy="0 0 0"/>         <!-- upper arm length"#,
        r#"<origin xyz="0.300 0.020 0" rpy="0 0 0"/>         <!-- upper arm length"#,
    );
    let arm = ArmModel::from_urdf_str(&text, "modified").expect("loads");
    let stretched = position(&arm.fk(&[0.0; JOINT_COUNT]).tool_centre);
    assert!((stretched - Point3::new(0.951, 0.020, 0.3585)).norm() < 1e-12);
    for (target, roll) in [
        (Point3::new(0.40, 0.0, 0.05), 0.0),
        (Point3::new(0.55, 0.12, 0.0), 1.0),
        (Point3::new(0.30, -0.15, 0.15), -2.0),
    ] {
        let (p, t, r) = round_trip(&arm, target, roll, Elbow::Up);
        assert!(p < 1e-9 && t < 1e-9 && r < 1e-9, "{target}: {p} {t} {r}");
    }
}

// ------------------------------------------------------------------------------------------
// Bad URDFs
// ------------------------------------------------------------------------------------------

/// `text` without the element that starts at `start` and ends with the next `end`.
fn without(text: &str, start: &str, end: &str) -> String {
    let from = text.find(start).expect("start marker present");
    let to = from + text[from..].find(end).expect("end marker present") + end.len();
    format!("{}{}", &text[..from], &text[to..])
}

/// `text` with `old` replaced by `new` inside the element starting at `start` only.
fn edit_element(text: &str, start: &str, old: &str, new: &str) -> String {
    let from = text.find(start).expect("start marker present");
    let at = from + text[from..].find(old).expect("old text present");
    format!("{}{}{}", &text[..at], new, &text[at + old.len()..])
}

fn load_error(text: &str) -> UrdfError {
    let error = ArmModel::from_urdf_str(text, "bad.urdf").expect_err("must be rejected");
    let message = error.to_string();
    assert!(message.starts_with("bad.urdf: "), "{message}");
    assert!(!message.contains('\n'), "{message}");
    error
}

#[test]
fn a_missing_joint_is_named() {
    let text = without(&urdf_text(), r#"<joint name="elbow""#, "</joint>");
    let error = load_error(&text);
    assert!(
        matches!(&error, UrdfError::MissingJoint { joint: "elbow", .. }),
        "{error}"
    );
    assert_eq!(error.to_string(), "bad.urdf: no joint named `elbow`");
}

#[test]
fn a_missing_link_is_named_with_the_joint_that_needs_it() {
    let text = without(&urdf_text(), r#"<link name="forearm">"#, "</link>");
    let error = load_error(&text);
    assert!(
        matches!(&error, UrdfError::MissingLink { joint: "elbow", role: "child", link, .. } if link == "forearm"),
        "{error}"
    );
    assert!(error.to_string().contains("`forearm`"));
}

#[test]
fn malformed_xml_is_an_invalid_document() {
    let text = urdf_text();
    for broken in [
        &text[..text.len() / 2],
        "<robot name=\"x\"><link name=\"a\"></robot>",
        "not xml at all",
    ] {
        assert!(matches!(load_error(broken), UrdfError::InvalidXml { .. }));
    }
}

#[test]
fn an_unreadable_file_names_the_path() {
    let error = ArmModel::from_urdf_file("/nonexistent/arm.urdf").expect_err("no such file");
    assert!(matches!(error, UrdfError::Unreadable { .. }));
    let message = error.to_string();
    assert!(
        message.starts_with("/nonexistent/arm.urdf: cannot read"),
        "{message}"
    );
    assert!(!message.contains('\n'));
}

#[test]
fn a_joint_of_the_wrong_type_is_rejected() {
    let text = urdf_text().replace(
        r#"<joint name="elbow" type="revolute">"#,
        r#"<joint name="elbow" type="fixed">"#,
    );
    let error = load_error(&text);
    assert!(
        matches!(&error, UrdfError::WrongJointType { joint: "elbow", expected: "revolute", found, .. } if found == "fixed"),
        "{error}"
    );
    let text = urdf_text().replace(
        r#"<joint name="tool_mount" type="fixed">"#,
        r#"<joint name="tool_mount" type="continuous">"#,
    );
    assert!(matches!(
        load_error(&text),
        UrdfError::WrongJointType {
            joint: "tool_mount",
            expected: "fixed",
            ..
        }
    ));
}

#[test]
fn zero_and_non_unit_axes_are_rejected() {
    for axis in ["0 0 0", "0 -2 0", "0 -0.9 0"] {
        let text = edit_element(
            &urdf_text(),
            r#"<joint name="elbow""#,
            r#"<axis xyz="0 -1 0"/>"#,
            &format!(r#"<axis xyz="{axis}"/>"#),
        );
        let error = load_error(&text);
        assert!(
            matches!(error, UrdfError::BadAxis { joint: "elbow", .. }),
            "{error}"
        );
    }
}

#[test]
fn inverted_limits_are_rejected() {
    let text = urdf_text().replace(
        r#"lower="-2.356194" upper="1.570796""#,
        r#"lower="1.6" upper="1.5""#,
    );
    let error = load_error(&text);
    assert!(
        matches!(error, UrdfError::InvertedLimits { joint: "elbow", lower, upper, .. } if lower == 1.6 && upper == 1.5),
        "{error}"
    );
}

#[test]
fn a_chain_that_skips_a_link_is_broken() {
    // The wrist pitch hangs from the upper arm instead of the forearm.
    let text = edit_element(
        &urdf_text(),
        r#"<joint name="wrist_pitch""#,
        r#"<parent link="forearm"/>"#,
        r#"<parent link="upper_arm"/>"#,
    );
    let error = load_error(&text);
    assert!(
        matches!(
            error,
            UrdfError::BrokenChain {
                joint: "wrist_pitch",
                ..
            }
        ),
        "{error}"
    );
}

#[test]
fn a_duplicated_joint_is_rejected() {
    let text = urdf_text();
    let from = text.find(r#"<joint name="elbow""#).expect("elbow joint");
    let to = from + text[from..].find("</joint>").expect("end") + "</joint>".len();
    let doubled = format!("{}{}", &text[..to], &text[from..]);
    assert!(matches!(
        load_error(&doubled),
        UrdfError::DuplicateJoint {
            joint: "elbow",
            count: 2,
            ..
        }
    ));
}

#[test]
fn a_geometry_the_closed_form_cannot_solve_is_rejected_at_load() {
    // A tilted base axis.
    let text = edit_element(
        &urdf_text(),
        r#"<joint name="base""#,
        r#"<axis xyz="0 0 1"/>"#,
        r#"<axis xyz="0.6 0 0.8"/>"#,
    );
    let error = load_error(&text);
    assert!(
        matches!(error, UrdfError::UnsupportedGeometry { .. }),
        "{error}"
    );
    // The probe off the roll axis.
    let text = edit_element(
        &urdf_text(),
        r#"<joint name="tool_centre_joint""#,
        r#"<origin xyz="0 0 0.145" rpy="0 0 0"/>"#,
        r#"<origin xyz="0.01 0 0.145" rpy="0 0 0"/>"#,
    );
    assert!(matches!(
        load_error(&text),
        UrdfError::UnsupportedGeometry { .. }
    ));
}

#[test]
fn non_finite_urdf_numbers_are_rejected() {
    let text = edit_element(
        &urdf_text(),
        r#"<joint name="elbow""#,
        r#"<origin xyz="0.300 0 0""#,
        r#"<origin xyz="NaN 0 0""#,
    );
    assert!(matches!(
        load_error(&text),
        UrdfError::NonFinite {
            joint: "elbow",
            field: "origin xyz",
            ..
        }
    ));
}
