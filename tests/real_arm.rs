//! The real arm's imperfections (`[drive]`) against what each one must do, by an independent
//! expectation each:
//!
//! | effect | expectation | test |
//! |---|---|---|
//! | command delay | a P loop x[k+1] = x[k] + g·e[k−d] is stable iff g < 2·sin(π/(2(2d+1))) | `a_p_loop_with_d_periods_of_delay_is_stable_just_below_its_bound_and_not_above` |
//! | sensor delay | a read hands over the reading of its age, to the physics step | `a_delayed_sensor_hands_over_the_reading_of_its_age` |
//! | servo bandwidth | each joint's sine response falls to 1/√2 at its bandwidth (±10 %) | `each_joint_servo_has_its_bandwidth` |
//! | following-error trip | a joint pushed faster than its motor trips at its angle | `a_joint_lagging_past_its_trip_angle_stops_the_arm` |
//! | encoders | the measured tool centre is the motors' within J·½ count per joint, for any counts (a property test), and comes near it | `the_measured_tool_centre_is_the_motors_within_half_a_count_per_joint`, `the_encoders_half_count_bound_is_reached` |
//! | backlash | after a reversal the link stays until the motor has crossed the dead band | `after_a_reversal_the_link_waits_for_the_motor_to_cross_the_dead_band` |
//! | joint give | a static load F moves the tool by J·K⁻¹·Jᵀ·F, unseen by the encoders | `a_static_load_moves_the_tool_by_the_joints_compliance_unseen_by_the_encoders` |
//! | off | a scenario without `[drive]` steps as before | the baselines (`scorbot-sim check`) and `tests/lockstep.rs` |

mod common;

use common::{float, text};

use std::f64::consts::{FRAC_1_SQRT_2, PI, TAU};

use nalgebra::{Matrix5, Vector3};
use scorbot_sim::controller::{CartesianCommand, HardwareInterface, PhaseKind};
use scorbot_sim::replay::{self, LawRun};
use scorbot_sim::robot::{Elbow, JOINT_COUNT};
use scorbot_sim::scenario::Scenario;
use scorbot_sim::world::{
    DriveConfig, JointDrives, ServoTuning, WorldConfig, WorldError, joint_response,
};

fn scenario(name: &str, changes: &[(&str, toml::Value)]) -> Scenario {
    common::shipped_scenario(name, changes)
}

/// The largest |force error| over the last `count` periods of tracking, N.
fn late_error_n(run: &LawRun, count: usize) -> f64 {
    run.record
        .rows
        .iter()
        .filter(|r| r.phase == PhaseKind::Tracking)
        .rev()
        .take(count)
        .map(|r| r.error_n.abs())
        .fold(0.0, f64::max)
}

/// Fig. 7's straight wall on the ideal plant (k = 5 N/mm, T = 10 ms), a P law of loop gain
/// `gain` = Kp·k·T, commands reaching the mount `delay` whole periods late.
fn delayed_p_loop(delay: usize, gain: f64) -> LawRun {
    let kp_mm_s_per_n = gain / (5.0 * 0.01);
    let s = scenario(
        "fig07_fuzzy_vs_constant",
        &[
            ("plant.kind", text("ideal")),
            ("controller.law", text("pi")),
            ("controller.pi.kp_mm_s_per_n", float(kp_mm_s_per_n)),
            ("controller.pi.ki_mm_s2_per_n", float(0.0)),
            ("controller.pi.max_speed_mm_s", float(5.0)),
            ("controller.loop_closure.max_travel_mm", float(120.0)),
            ("drive.command_delay_ms", float(10.0 * delay as f64)),
        ],
    );
    replay::replay(&s, &mut ()).unwrap().remove(0)
}

/// With d periods of pure delay, x[k+1] = x[k] + g·e[k−d] has the characteristic polynomial
/// z^(d+1) − z^d + g, whose roots leave the unit circle at g = 2·sin(π/(2(2d+1))): at 0.9 of
/// it the error decays (spectral radius 0.80 at d = 0, 0.986 at d = 5: over the run's
/// thousand periods of contact to under a micronewton), at 1.1 it grows until the speed limit
/// holds it in a limit cycle, or the contact is lost.
#[test]
fn a_p_loop_with_d_periods_of_delay_is_stable_just_below_its_bound_and_not_above() {
    for delay in 0..=5 {
        let bound = 2.0 * (PI / (2.0 * (2 * delay + 1) as f64)).sin();
        let stable = delayed_p_loop(delay, 0.9 * bound);
        assert!(
            stable.metrics.completed,
            "d = {delay}, g = 0.9 × {bound:.3}: {:?}",
            stable.metrics.stop_reason
        );
        let decayed = late_error_n(&stable, 100);
        assert!(
            decayed < 1e-3,
            "d = {delay}, g = 0.9 × {bound:.3}: the error is still {decayed} N at the end"
        );
        let unstable = delayed_p_loop(delay, 1.1 * bound);
        let grown = late_error_n(&unstable, 100);
        assert!(
            !unstable.metrics.completed || grown > 0.1,
            "d = {delay}, g = 1.1 × {bound:.3}: completed with a late error of only {grown} N"
        );
    }
}

/// The ideal plant's read with a sensor delay of 30 ms hands over the force of three periods
/// before: the delayed plant's readings are the undelayed plant's of three reads before,
/// bit for bit, under the same commands (into the wall, then pressing and easing off).
#[test]
fn a_delayed_sensor_hands_over_the_reading_of_its_age() {
    let ideal = [("plant.kind", text("ideal"))];
    let delayed_scenario = scenario(
        "fig07_fuzzy_vs_constant",
        &[ideal[0].clone(), ("drive.sensor_delay_ms", float(30.0))],
    );
    let mut delayed = replay::ideal_plant(&delayed_scenario);
    let mut exact = replay::ideal_plant(&scenario("fig07_fuzzy_vs_constant", &ideal));
    // Fig. 7's start is 25 mm above its wall (20 mm above the probe's path), whose normal is
    // +y: ten periods take the probe 0.5 mm into it.
    let mut forces = Vec::new();
    for k in 0..200_usize {
        let dy = if k < 10 {
            -2.05e-3
        } else {
            -0.05e-3 * ((k as f64) * 0.3).sin()
        };
        let command = CartesianCommand {
            displacement_t: Vector3::new(0.0, dy, 0.0),
            duration_s: 0.01,
        };
        let now = exact.read().unwrap();
        let late = delayed.read().unwrap();
        forces.push(now.wrench_s.force);
        assert_eq!(
            late.wrench_s.force,
            forces[k.saturating_sub(3)],
            "period {k}"
        );
        exact.write(&command).unwrap();
        delayed.write(&command).unwrap();
    }
    assert!(forces.iter().filter(|f| f.norm() > 1.0).count() > 150);
}

/// The fig08 arm at its start, its world's config with `drives`.
fn drive_config(drives: JointDrives) -> (WorldConfig, [f64; JOINT_COUNT]) {
    let s = scenario("fig08_path", &[("plant.sensor", text("ideal"))]);
    let config = WorldConfig {
        drive: DriveConfig {
            joints: Some(drives),
            ..DriveConfig::IDEAL
        },
        ..s.world_config()
    };
    let model = s.urdf.model().unwrap();
    let start_b = s.workpiece.base_from_workpiece() * s.tool_start_t();
    let q0 = model.ik_tool_down(start_b, 0.0, Elbow::Up).unwrap();
    (config, q0)
}

/// The amplitude ratio of joint `joint`'s encoder to a sine of `frequency_hz` and amplitude
/// 1 mrad on its command, fitted over whole cycles after one second of settling and two
/// cycles of transient.
fn sine_gain(
    config: &WorldConfig,
    q0: &[f64; JOINT_COUNT],
    joint: usize,
    frequency_hz: f64,
) -> f64 {
    let dt = config.physics_step_s;
    let amplitude = 1e-3;
    let settle = (1.0 / dt) as usize;
    let cycle = 1.0 / frequency_hz;
    let transient = (2.0 * cycle / dt).round() as usize;
    let measured = (4.0 * cycle / dt).round() as usize;
    let omega = TAU * frequency_hz;
    let offsets: Vec<f64> = (0..settle + transient + measured)
        .map(|k| {
            let t = (k as f64 - settle as f64 + 1.0) * dt;
            if k < settle {
                0.0
            } else {
                amplitude * (omega * t).sin()
            }
        })
        .collect();
    let response = joint_response(config, q0, joint, &offsets).unwrap();
    // Least squares of the response on sin, cos and a constant over the measured cycles.
    let mut normal = nalgebra::Matrix3::<f64>::zeros();
    let mut rhs = nalgebra::Vector3::<f64>::zeros();
    for k in settle + transient..offsets.len() {
        let t = (k as f64 - settle as f64 + 1.0) * dt;
        let basis = nalgebra::Vector3::new((omega * t).sin(), (omega * t).cos(), 1.0);
        normal += basis * basis.transpose();
        rhs += basis * (response.encoder_rad[k] - q0[joint]);
    }
    let fit = normal.lu().solve(&rhs).unwrap();
    (fit[0] * fit[0] + fit[1] * fit[1]).sqrt() / amplitude
}

/// Each position loop, tuned from its bandwidth on the joint's own inertia (the arm's mass
/// matrix and the motor's), falls to 1/√2 of a small sine command at that bandwidth, within
/// 10 %: the −3 dB frequency is found by bisection on the measured gain, the other joints
/// held by their own servos.
#[test]
fn each_joint_servo_has_its_bandwidth() {
    let bandwidth_hz = [4.0, 6.0, 8.0, 12.0, 16.0];
    let drives = JointDrives {
        servo: Some(std::array::from_fn(|i| ServoTuning {
            bandwidth_hz: bandwidth_hz[i],
            damping_ratio: 0.7,
        })),
        motor_inertia_kg_m2: [0.23, 0.30, 0.23, 0.16, 0.05],
        ..JointDrives::NONE
    };
    let (config, q0) = drive_config(drives);
    for (joint, &configured) in bandwidth_hz.iter().enumerate() {
        let (mut low, mut high) = (configured / 3.0, configured * 3.0);
        assert!(
            sine_gain(&config, &q0, joint, low) > FRAC_1_SQRT_2,
            "joint {joint}"
        );
        assert!(
            sine_gain(&config, &q0, joint, high) < FRAC_1_SQRT_2,
            "joint {joint}"
        );
        for _ in 0..12 {
            let mid = (low * high).sqrt();
            if sine_gain(&config, &q0, joint, mid) > FRAC_1_SQRT_2 {
                low = mid;
            } else {
                high = mid;
            }
        }
        let measured = (low * high).sqrt();
        assert!(
            (measured / configured - 1.0).abs() <= 0.10,
            "joint {joint}: −3 dB at {measured:.2} Hz, configured {configured} Hz"
        );
    }
}

/// A joint whose motor tops out at 5°/s, commanded at 20°/s, lags by 15°/s: past a 0.5° trip
/// after about 33 ms; the drives stop the arm with that joint, its lag just past the trip.
#[test]
fn a_joint_lagging_past_its_trip_angle_stops_the_arm() {
    let trip_deg: f64 = 0.5;
    let drives = JointDrives {
        max_rate_rad_s: [5f64.to_radians(); JOINT_COUNT],
        following_error_trip_rad: [trip_deg.to_radians(); JOINT_COUNT],
        ..JointDrives::NONE
    };
    let (config, q0) = drive_config(drives);
    let dt = config.physics_step_s;
    let rate = 20f64.to_radians();
    let offsets: Vec<f64> = (0..1000).map(|k| rate * (k + 1) as f64 * dt).collect();
    match joint_response(&config, &q0, 0, &offsets) {
        Err(WorldError::FollowingError { time_s, error }) => {
            assert_eq!(error.joint, 0);
            assert!(error.lag_rad.abs() > error.trip_rad);
            assert!(error.lag_rad.abs() < error.trip_rad + rate * dt * 1.01);
            let expected_s = trip_deg / 15.0;
            assert!(
                (time_s - expected_s).abs() < 0.01,
                "tripped at {time_s} s, expected about {expected_s} s"
            );
        }
        other => panic!("no following error: {other:?}"),
    }
}

/// The distance of every read's tool centre from the motors' own over `periods` periods of
/// fig08 with encoders of `counts` a joint revolution, each as a share of its bound: the
/// forward kinematics of whole counts is at most Σⱼ |Jⱼ|·π/countsⱼ from the motors' (half a
/// count on every joint through the tool-centre Jacobian). Panics if a read is out of its
/// bound or an encoder reads no whole count.
fn encoder_error_shares(counts: [f64; JOINT_COUNT], wobble: f64, periods: usize) -> Vec<f64> {
    let s = scenario(
        "fig08_path",
        &[(
            "drive.encoder_counts",
            toml::Value::try_from(counts).unwrap(),
        )],
    );
    let model = s.urdf.model().unwrap();
    let mut world = replay::world(&s).unwrap();
    let task_from_base = world.base_from_task().inverse();
    (0..periods)
        .map(|k| {
            let measured = world.read().unwrap();
            let motors = world.motor_angles();
            let encoders = world.joint_angles();
            for j in 0..JOINT_COUNT {
                let count = TAU / counts[j];
                let whole = (encoders[j] / count).round() * count;
                assert_eq!(encoders[j], whole, "joint {j} reads no whole count");
            }
            let exact = task_from_base
                * nalgebra::Point3::from(model.fk(&motors).tool_centre.translation.vector);
            let jacobian = model.tool_centre_jacobian(&motors);
            let bound: f64 = (0..JOINT_COUNT)
                .map(|j| jacobian.column(j).norm() * PI / counts[j])
                .sum();
            let distance = (measured.tool_centre_t - exact).norm();
            assert!(
                distance <= bound * (1.0 + 1e-6) + 1e-12,
                "counts {counts:?}, period {k}: {distance} m off, bound {bound} m"
            );
            let dy = wobble * 1e-3 * ((k as f64) * 0.07).sin();
            world
                .write(&CartesianCommand {
                    displacement_t: Vector3::new(0.03e-3, dy, 0.0),
                    duration_s: 0.01,
                })
                .unwrap();
            distance / bound
        })
        .collect()
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 12, ..Default::default() })]

    /// Any encoders of 1 024 to 200 000 counts a joint revolution, under any small wobble
    /// of the commands: every read's tool centre is the forward kinematics of whole counts,
    /// within half a count a joint of the motors' own.
    #[test]
    fn the_measured_tool_centre_is_the_motors_within_half_a_count_per_joint(
        counts in proptest::array::uniform5(1024u32..200_000),
        wobble in 0.0..0.1f64,
    ) {
        encoder_error_shares(counts.map(f64::from), wobble, 60);
    }
}

/// The bound is tight: on the paper's encoders and on coarse ones, a run comes within a
/// tenth of it somewhere (the quantisation is really in the reads).
#[test]
fn the_encoders_half_count_bound_is_reached() {
    for counts in [
        [46080.0, 46080.0, 46080.0, 19200.0, 9600.0],
        [4096.0, 3000.0, 5000.0, 2048.0, 1024.0],
    ] {
        let largest = encoder_error_shares(counts, 0.05, 300)
            .into_iter()
            .fold(0.0, f64::max);
        assert!(
            largest > 0.1,
            "{counts:?}: never more than {largest} of the bound"
        );
    }
}

/// Wrist roll (no gravity load about its vertical axis with the tool down), a dead band of
/// 0.5° behind a stiff transmission: after the motor turns forwards and reverses, the link
/// does not move until the motor has crossed the band; then it follows.
#[test]
fn after_a_reversal_the_link_waits_for_the_motor_to_cross_the_dead_band() {
    let band = 0.5f64.to_radians();
    let roll = 4;
    let mut drives = JointDrives {
        motor_inertia_kg_m2: [0.05; JOINT_COUNT],
        ..JointDrives::NONE
    };
    drives.backlash_rad[roll] = band;
    drives.joint_stiffness_n_m_per_rad[roll] = 2.0e3;
    let (config, q0) = drive_config(drives);
    let dt = config.physics_step_s;
    // Forwards 2° in 1 s, then back 2° in 1 s.
    let ramp = 2f64.to_radians();
    let steps = (1.0 / dt) as usize;
    let offsets: Vec<f64> = (0..2 * steps)
        .map(|k| {
            if k < steps {
                ramp * (k + 1) as f64 / steps as f64
            } else {
                ramp * (2 * steps - k - 1) as f64 / steps as f64
            }
        })
        .collect();
    let r = joint_response(&config, &q0, roll, &offsets).unwrap();
    let turn = steps - 1;
    let (motor_at_turn, link_at_turn) = (r.motor_rad[turn], r.link_rad[turn]);
    // Forwards the link trails the motor by half the band.
    assert!(
        (motor_at_turn - link_at_turn - band / 2.0).abs() < 0.05 * band,
        "forwards the link trails by {}°",
        (motor_at_turn - link_at_turn).to_degrees()
    );
    for k in turn..2 * steps {
        let motor_back = motor_at_turn - r.motor_rad[k];
        let link_back = link_at_turn - r.link_rad[k];
        if motor_back < 0.9 * band {
            assert!(
                link_back.abs() < 0.02 * band,
                "the motor is {}° back, the link already {}°",
                motor_back.to_degrees(),
                link_back.to_degrees()
            );
        }
        if motor_back > 1.2 * band {
            assert!(
                (link_back - (motor_back - band)).abs() < 0.1 * band,
                "the motor is {}° back, the link only {}°",
                motor_back.to_degrees(),
                link_back.to_degrees()
            );
        }
    }
}

/// Pressed against the wall by a held command, the probe stands off the encoders' tool
/// centre by the flexure's F/k and the arm's J·K⁻¹·Jᵀ·F (J the tool-centre Jacobian at the
/// links' angles, K the joints' stiffness, F the wall's force on the tool), within 1 % of the
/// arm's share. The same commands on a twin whose wall stands 5 mm further off give the free
/// arm at the same pose: its stand-off (the gravity sag through the same joints) is taken
/// out. The encoders do not see the give: their tool centre is where the commands put it.
#[test]
fn a_static_load_moves_the_tool_by_the_joints_compliance_unseen_by_the_encoders() {
    let stiffness = [2.0e4, 2.0e4, 1.0e4, 5.0e3, 3.0e3];
    let compliant = [
        ("plant.sensor", text("ideal")),
        (
            "drive.joint_stiffness_n_m_per_rad",
            toml::Value::try_from(stiffness).unwrap(),
        ),
        (
            "drive.motor_inertia_kg_m2",
            toml::Value::try_from([0.2; 5]).unwrap(),
        ),
    ];
    let pressed_scenario = scenario("fig07_fuzzy_vs_constant", &compliant);
    let mut far = compliant.to_vec();
    far.push((
        "workpiece.origin_mm",
        toml::Value::try_from([380.0, -85.0]).unwrap(),
    ));
    far.push(("run.start_mm", toml::Value::try_from([30.0, 30.0]).unwrap()));
    let free_scenario = scenario("fig07_fuzzy_vs_constant", &far);
    let model = pressed_scenario.urdf.model().unwrap();
    // Fig. 7's start is 25 mm off its wall (20 mm off the probe's path): 1 mm past it.
    let press = Vector3::new(0.0, -21.0e-3, 0.0);
    let held = |s: &Scenario| {
        let mut world = replay::world(s).unwrap();
        let start = world.read().unwrap().tool_centre_t;
        world
            .write(&CartesianCommand {
                displacement_t: press,
                duration_s: 2.0,
            })
            .unwrap();
        for _ in 0..300 {
            world.write(&CartesianCommand::hold(0.01)).unwrap();
        }
        let measured = world.read().unwrap();
        (world, start, measured.tool_centre_t)
    };
    let (pressed, start, encoder_centre) = held(&pressed_scenario);
    let (free, free_start, free_encoder_centre) = held(&free_scenario);
    // The twins' task frames are 5 mm apart; their arms stand at one place in the base frame.
    let start_b = pressed.base_from_task() * start;
    let free_start_b = free.base_from_task() * free_start;
    assert!(
        (start_b - free_start_b).norm() < 1e-9,
        "{start_b} against {free_start_b}"
    );
    assert_eq!(
        free.contact_force_t().norm(),
        0.0,
        "the twin touched its wall"
    );
    let force_t = pressed.contact_force_t();
    assert!(
        force_t.norm() > 3.0,
        "pressed with only {} N",
        force_t.norm()
    );
    let flexure_t = force_t / pressed_scenario.stiffness_n_per_m;
    let base_from_task = pressed.base_from_task();
    let jacobian = model.tool_centre_jacobian(&pressed.link_angles());
    let compliance = Matrix5::from_diagonal(&nalgebra::Vector5::from(stiffness.map(|k| 1.0 / k)));
    let force_b = base_from_task.transform_vector(&force_t);
    let arm_t = base_from_task
        .inverse_transform_vector(&(jacobian * compliance * jacobian.transpose() * force_b));
    let measured_arm = (pressed.probe_centre_t() - encoder_centre)
        - (free.probe_centre_t() - free_encoder_centre)
        - flexure_t;
    assert!(
        arm_t.norm() > 5e-6,
        "the arm's give {} m is too small to test",
        arm_t.norm()
    );
    assert!(
        (measured_arm - arm_t).norm() <= 0.01 * arm_t.norm(),
        "the arm gave {:?} µm, J·K⁻¹·Jᵀ·F is {:?} µm",
        measured_arm * 1e6,
        arm_t * 1e6
    );
    let commanded = start + press;
    assert!(
        (encoder_centre - commanded).norm() < 1e-6,
        "the encoders moved {} µm off the command",
        (encoder_centre - commanded).norm() * 1e6
    );
}

/// Every shipped scenario runs on the paper's arm as it is (`drive.preset`): each of its laws
/// completes its run, with no safety stop, no following-error trip and no contact loss, and
/// the arm it ran on is stated in its metrics. (How well each law holds the force there is
/// what `bench-laws --delays` measures.)
#[test]
fn the_preset_arm_runs_every_shipped_scenario() {
    let names: Vec<String> = common::toml_files("scenarios")
        .iter()
        .map(|path| path.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    assert!(names.len() >= 11, "{names:?}");
    let shared = replay::SharedReplays::default();
    for name in names {
        let s = scenario(&name, &[("drive.preset", text("scorbot_er7_pc"))]);
        let runs = shared.replay(&s).unwrap_or_else(|e| panic!("{name}: {e}"));
        for run in runs.iter() {
            let m = &run.metrics;
            assert!(m.completed, "{name}, {}: {:?}", run.law, m.stop_reason);
            assert_eq!(m.contact_loss.count, 0, "{name}, {}", run.law);
            let arm = m.arm.expect("the metrics state the arm");
            assert_eq!(arm.preset, Some("scorbot_er7_pc"));
            assert!(
                arm.joint_drives && arm.command_delay_ms == 10.0,
                "{name}: {arm:?}"
            );
        }
    }
}
