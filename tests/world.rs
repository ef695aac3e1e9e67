//! The rapier world: the sensor reads what the physics does, in the right frame and sign,
//! the loop closes on the paper's part, runs are deterministic, and a command the arm cannot
//! follow is an error that says why and when.

use std::path::Path;

use nalgebra::{Point2, Point3, Vector3};
use scorbot_sim::controller::{CartesianCommand, HardwareInterface, PhaseKind};
use scorbot_sim::robot::IkError;
use scorbot_sim::scenario::Scenario;
use scorbot_sim::sensor::SensorConfig;
use scorbot_sim::world::{World, WorldConfig, WorldError};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scorbot_er7.urdf");

fn scenario() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_path.toml");
    Scenario::load(&path).unwrap()
}

fn world(scenario: &Scenario, sensor: SensorConfig) -> World {
    let config = WorldConfig {
        sensor,
        seed: 3,
        ..scenario.world_config()
    };
    World::new(config, &scenario.workpiece, scenario.tool_start_t()).unwrap()
}

/// The probe's mass, read from the URDF independently of the loader.
fn tool_mass() -> f64 {
    let robot = urdf_rs::read_file(URDF).unwrap();
    robot
        .links
        .iter()
        .find(|l| l.name == "tool")
        .unwrap()
        .inertial
        .mass
        .value
}

#[test]
fn the_tool_weight_shows_before_the_tare_and_vanishes_after() {
    let scenario = scenario();
    let mut world = world(&scenario, SensorConfig::ideal(1000.0));
    // Tool pointing down: the sensor's z axis is the tool axis, pointing down, so the
    // weight pulls along +z_S.
    let raw = world.raw_wrench_s().force;
    let weight = tool_mass() * 9.81;
    assert!(
        (raw - Vector3::new(0.0, 0.0, weight)).norm() < 0.01 * weight,
        "raw {raw}, weight {weight} N"
    );
    let tared = world.read().unwrap().wrench_s.force;
    assert!(tared.norm() < 0.01 * weight, "after tare {tared}");
}

/// Presses the tool on one wall of the pocket, searching from `start_mm` along `search`,
/// with the feed all but stopped, and returns the mean sensor reading rotated into the task
/// frame and the mean contact force from the solver over the last 100 periods.
fn static_push(start_mm: [f64; 2], search: [f64; 2]) -> (Vector3<f64>, Vector3<f64>) {
    let text = format!(
        "name = \"push\"\n[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [420.0, -60.0]\n\
         [controller]\nsearch_direction = [{}, {}]\n[controller.feed]\nmax_speed_mm_s = 1e-6\n\
         [run]\nstart_mm = [{}, {}]\n",
        search[0], search[1], start_mm[0], start_mm[1]
    );
    let scenario = Scenario::from_toml(Path::new("push.toml"), &text).unwrap();
    let mut world = world(&scenario, SensorConfig::ideal(1000.0));
    let mut controller = scenario.controller.clone();
    let (mut reading, mut contact) = (Vector3::zeros(), Vector3::zeros());
    for period in 0..400 {
        let (measurement, step) = controller.cycle(&mut world).unwrap();
        assert!(!step.phase.is_terminal(), "{:?}", step.phase);
        if period >= 300 {
            reading += measurement.force_t() / 100.0;
            contact += world.contact_force_t() / 100.0;
        }
    }
    (reading, contact)
}

#[test]
fn a_static_push_reads_as_itself_in_the_task_frame_along_each_axis() {
    // Bottom wall pushes +y, left wall +x, right wall -x, the top of the notch -y.
    let cases = [
        ([60.0, 25.0], [0.0, -1.0], Vector3::y()),
        ([60.0, 25.0], [-1.0, 0.0], Vector3::x()),
        ([100.0, 25.0], [1.0, 0.0], -Vector3::x()),
        ([100.0, 25.0], [0.0, 1.0], -Vector3::y()),
    ];
    for (start, search, direction) in cases {
        let (reading, contact) = static_push(start, search);
        assert!(
            contact.dot(&direction) > 5.0,
            "{direction:?}: contact {contact}"
        );
        let error = (reading - contact).norm() / contact.norm();
        assert!(
            error < 0.01,
            "{direction:?}: reading {reading} vs contact {contact}"
        );
        assert!(
            (reading.normalize() - direction).norm() < 0.01,
            "{direction:?}: reading {reading}"
        );
    }
}

#[test]
fn paper_fig8_closes_the_loop_with_the_force_in_its_band() {
    let scenario = scenario();
    let mut world = world(&scenario, SensorConfig::default());
    let mut controller = scenario.controller.clone();
    // The wall's push on the probe, with where the probe really is, in every tracking period.
    let mut pushes = Vec::new();
    let record = scorbot_sim::runner::run(
        &mut controller,
        &mut world,
        scenario.max_duration_s,
        |row, world| {
            if row.phase == PhaseKind::Tracking {
                pushes.push((world.probe_centre_t().xy(), world.contact_force_t().xy()));
            }
        },
    );
    let path = scorbot_sim::report::judge(&record, &scenario.filter, &scenario.compensation);
    let metrics = scorbot_sim::report::compute(
        &record,
        &path,
        &scenario.workpiece,
        scorbot_sim::replay::rig_setting(&scenario),
    );
    assert!(metrics.completed, "{:?}", metrics.stop_reason);
    // A frictionless wall pushes along its normal at the probe: on straight walls, on the
    // faceted concave arcs (0.8° facets; on the tight arc B the ball rests on several at
    // once, so a push may lean by a facet or two) and on the convex cylinder. Measured: RMS
    // 0.20°, worst 1.5° (on B). With rapier's contact clustering on, the pushes leaned by
    // up to ±4.5° over whole arcs (1.07° RMS over the loop). Only the sharp corner A at
    // (120, 0) mm, where the probe touches both walls, is left out.
    let corner_a = Point2::new(0.120, 0.0);
    let deviations: Vec<f64> = pushes
        .iter()
        .filter(|(centre, push)| push.norm() >= 1.0 && (centre - corner_a).norm() >= 0.010)
        .map(|(centre, push)| {
            let normal = scenario
                .workpiece
                .contour()
                .closest_point(*centre)
                .inward_normal;
            normal.angle(push).to_degrees()
        })
        .collect();
    let rms = (deviations.iter().map(|a| a * a).sum::<f64>() / deviations.len() as f64).sqrt();
    let worst = deviations.iter().copied().fold(0.0, f64::max);
    assert!(deviations.len() > 3000, "{} pushes", deviations.len());
    assert!(
        rms < 0.5,
        "the contact force leaves the wall normal by {rms:.2}° RMS"
    );
    assert!(
        worst < 2.0,
        "the contact force leaves the wall normal by up to {worst:.2}°"
    );
    // Bands: the realistic sensor alone contributes about 0.035 N RMS (0.02 N noise and the
    // 0.098 N quantisation step, whose error is uniform: 0.098 / sqrt(12) = 0.028 N).
    assert!(
        metrics.force.rms_error_n < 0.1,
        "force RMS {}",
        metrics.force.rms_error_n
    );
    assert!(
        metrics.force.max_abs_error_n < 0.5,
        "force max {}",
        metrics.force.max_abs_error_n
    );
    assert!(
        metrics.path.rms_error_mm < 0.05,
        "path RMS {} mm",
        metrics.path.rms_error_mm
    );
    assert!(metrics.contact_loss.count == 0);
    for feature in ["A", "B", "C", "D", "E"] {
        assert!(
            metrics.features.contains_key(feature),
            "feature {feature} not visited"
        );
    }
}

/// F = kX: the compliance between the encoders and the probe is the flexure's and nothing
/// else. Along the wall normal the probe sits F/k from where the encoders put the rigid tool
/// centre, within 1 µm (the locked rotations of the flexure let it tilt 4 µm under the
/// contact's torque at ten solver iterations; 0.8 µm at the default twenty). Straight walls
/// only: the tool centre is read at the start of a period and the probe at its end, 0.1 mm
/// apart along the wall.
#[test]
fn the_probe_sits_f_over_k_from_the_encoder_position() {
    let scenario = scenario();
    let mut world = world(&scenario, SensorConfig::ideal(1000.0));
    let mut controller = scenario.controller.clone();
    let k = scenario.world_config().flexure_stiffness_n_per_m;
    let mut offsets = Vec::new();
    // The bottom wall (normal +y) and the right wall up to B (normal -x) in the first 10 s.
    scorbot_sim::runner::run(&mut controller, &mut world, 10.0, |row, world| {
        let (x, y) = (row.tool_centre_t.x, row.tool_centre_t.y);
        let straight = (y < 0.005 && (0.025..0.095).contains(&x))
            || (x > 0.115 && (0.010..0.030).contains(&y));
        if row.phase == PhaseKind::Tracking && straight {
            let normal = row.force_t.xy().normalize();
            let expected = row.tool_centre_t + row.force_t / k;
            offsets.push((world.probe_centre_t() - expected).xy().dot(&normal));
        }
    });
    assert!(offsets.len() > 500, "{} samples", offsets.len());
    let worst = offsets.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(
        worst < 1e-6,
        "the probe strays {:.2} µm from F/k",
        worst * 1e6
    );
}

/// In the sharp corner A the probe touches both walls and the summed force swings the
/// normal while the centre creeps: compensated, those samples lie up to 1.5 mm off the wall.
/// With seed 5 such a swing once slipped through the rejection filter (0.87 mm); every
/// sample the filter keeps must lie within the sensor's noise band of the exact contour.
#[test]
fn the_double_contact_in_corner_a_never_passes_the_filter() {
    let scenario = scenario();
    for seed in [5, 8] {
        let config = WorldConfig {
            seed,
            ..scenario.world_config()
        };
        let mut world = World::new(config, &scenario.workpiece, scenario.tool_start_t()).unwrap();
        let mut controller = scenario.controller.clone();
        // Past A (100 mm of wall at up to 10 mm/s after the first contact) and onto B.
        let record = scorbot_sim::runner::run(&mut controller, &mut world, 16.0, |_, _| {});
        let path = scorbot_sim::report::judge(&record, &scenario.filter, &scenario.compensation);
        let metrics = scorbot_sim::report::compute(
            &record,
            &path,
            &scenario.workpiece,
            scorbot_sim::replay::rig_setting(&scenario),
        );
        assert!(
            metrics.features.contains_key("A"),
            "seed {seed}: A not reached"
        );
        assert!(
            metrics.path.max_error_mm < 0.1,
            "seed {seed}: a kept sample {} mm off the contour",
            metrics.path.max_error_mm
        );
    }
}

#[test]
fn the_same_scenario_and_seed_give_the_same_trace_bit_for_bit() {
    let scenario = scenario();
    let trace = || {
        let mut world = world(&scenario, SensorConfig::default());
        let mut controller = scenario.controller.clone();
        scorbot_sim::runner::run(&mut controller, &mut world, 3.0, |_, _| {}).rows
    };
    let (a, b) = (trace(), trace());
    assert!(a.len() > 250);
    assert_eq!(a, b);
}

/// Writes one 10 ms command moving the tool by `displacement_t` (task frame, m).
fn command(world: &mut World, displacement_t: Vector3<f64>) -> Result<(), WorldError> {
    world.write(&CartesianCommand {
        displacement_t,
        duration_s: 0.01,
    })
}

#[test]
fn a_target_out_of_reach_mid_run_is_an_error_with_its_time() {
    let scenario = scenario();
    let mut world = world(&scenario, SensorConfig::default());
    command(&mut world, Vector3::zeros()).unwrap();
    let error = command(&mut world, Vector3::new(1.0, 0.0, 0.0)).unwrap_err();
    match &error {
        WorldError::Unreachable { time_s, error } => {
            // Within the failing period: its ramp leaves the reach part-way through.
            assert!(*time_s > 0.01 - 1e-9 && *time_s < 0.02, "{time_s}");
            assert!(matches!(error, IkError::Unreachable { .. }), "{error}");
        }
        other => panic!("expected Unreachable, got {other}"),
    }
    assert!(error.to_string().contains("out of reach"), "{error}");
}

/// The lower and upper limits of the revolute joint `name`, rad, read from the URDF
/// independently of the loader.
fn urdf_joint_limits(name: &str) -> (f64, f64) {
    let robot = urdf_rs::read_file(URDF).unwrap();
    let joint = robot.joints.iter().find(|j| j.name == name).unwrap();
    (joint.limit.lower, joint.limit.upper)
}

#[test]
fn a_target_beyond_a_joint_limit_is_an_error_naming_the_joint() {
    // Lift the probe clear of the pocket's 20 mm walls (it starts 10 mm up; left in, it jams
    // against them and the arm never swings), then swing the tool round the base axis at its
    // start radius, 0.5° per period (0.87 rad/s, within the waist's 1.5 rad/s; at 2° per
    // period the waist overshot its command by 0.16 rad): every target is within the arm's
    // reach, until the waist passes its lower limit. The waist angle a target needs is its
    // azimuth about the base axis.
    let (lower, upper) = urdf_joint_limits("base");
    let swing = 0.5f64.to_radians();
    let scenario = scenario();
    let mut world = world(&scenario, SensorConfig::default());
    for _ in 0..30 {
        command(&mut world, Vector3::new(0.0, 0.0, 1e-3)).unwrap();
    }
    let base_from_task = scenario.workpiece.base_from_workpiece();
    let start_b = base_from_task * world.read().unwrap().tool_centre_t;
    let radius = start_b.coords.xy().norm();
    let mut angle = start_b.y.atan2(start_b.x);
    let mut previous_b = start_b;
    let error = loop {
        angle -= swing;
        assert!(angle > -std::f64::consts::PI, "no joint limit met");
        let target_b = Point3::new(radius * angle.cos(), radius * angle.sin(), start_b.z);
        let displacement_t = base_from_task.inverse_transform_vector(&(target_b - previous_b));
        previous_b = target_b;
        if let Err(error) = command(&mut world, displacement_t) {
            break error;
        }
    };
    let WorldError::Unreachable {
        error:
            IkError::JointLimit {
                joint,
                value_rad,
                lower: named_lower,
                upper: named_upper,
            },
        ..
    } = &error
    else {
        panic!("expected a joint limit, got {error}");
    };
    assert_eq!(*joint, "base", "{error}");
    assert_eq!((*named_lower, *named_upper), (lower, upper), "{error}");
    // The swing before the failing one ended within the limits; the failing one, from
    // there to `angle`, was refused just past the lower limit (its end reached, to rounding,
    // at the most).
    let last_accepted = angle + swing;
    assert!(
        lower <= last_accepted && last_accepted <= upper,
        "the last swing ended at {last_accepted} rad, limits [{lower}, {upper}] rad"
    );
    assert!(
        angle - 1e-9 <= *value_rad && *value_rad < lower,
        "refused at {value_rad} rad, the failing swing runs from {last_accepted} to {angle} rad \
         across the lower limit {lower} rad"
    );
    // The arm really swung to the limit, and stopped within the failing swing.
    let waist = world.joint_angles()[0];
    assert!(
        angle <= waist && waist <= last_accepted,
        "waist at {waist} rad, the failing swing runs from {last_accepted} to {angle} rad"
    );
}

/// Everything the world shows of its state, bit for bit: the joints as encoders, motors and
/// links read them, every link's pose, the probe's true centre and contact force, the raw
/// sensor, the physics steps taken, and the next reading.
fn state_bits(world: &mut World) -> Vec<u64> {
    let mut numbers: Vec<f64> = [
        world.joint_angles(),
        world.motor_angles(),
        world.link_angles(),
    ]
    .concat();
    for (_, pose) in world.link_poses_b() {
        numbers.extend(pose.translation.vector.iter());
        numbers.extend(pose.rotation.coords.iter());
    }
    numbers.extend(world.probe_centre_t().coords.iter());
    numbers.extend(world.contact_force_t().iter());
    let raw = world.raw_wrench_s();
    numbers.extend(raw.force.iter().chain(raw.torque.iter()));
    let reading = world.read().unwrap();
    numbers.push(reading.time_s);
    numbers.extend(reading.tool_centre_t.coords.iter());
    numbers.extend(reading.pose_t_s.translation.vector.iter());
    numbers.extend(reading.pose_t_s.rotation.coords.iter());
    numbers.extend(reading.wrench_s.force.iter());
    numbers.extend(reading.wrench_s.torque.iter());
    let mut bits: Vec<u64> = numbers.iter().map(|v| v.to_bits()).collect();
    bits.push(world.physics_steps());
    bits
}

#[test]
fn a_non_finite_command_is_an_error_not_a_panic() {
    let scenario = scenario();
    let mut world = world(&scenario, SensorConfig::default());
    // A period of motion first, so the state is not the settled start's.
    command(&mut world, Vector3::new(1e-4, 0.0, 0.0)).unwrap();
    let before = state_bits(&mut world);
    let error = command(&mut world, Vector3::new(f64::NAN, 0.0, 0.0)).unwrap_err();
    assert!(
        matches!(
            error,
            WorldError::Unreachable {
                error: IkError::NonFinite { .. },
                ..
            }
        ),
        "{error}"
    );
    // The refused command moved nothing: the world is as it was, bit for bit.
    assert_eq!(state_bits(&mut world), before);
    // Nor did it leave anything behind: the next command runs as it does in a twin world that
    // never got the refused one.
    let mut twin = self::world(&scenario, SensorConfig::default());
    command(&mut twin, Vector3::new(1e-4, 0.0, 0.0)).unwrap();
    assert_eq!(state_bits(&mut twin), before);
    let next = Vector3::new(0.0, 1e-4, 0.0);
    command(&mut world, next).unwrap();
    command(&mut twin, next).unwrap();
    assert_eq!(state_bits(&mut world), state_bits(&mut twin));
}
