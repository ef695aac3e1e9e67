//! The tracking law's phases and safety stops, driven by scripted measurements.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use scorbot_control::{
    ConstantStep, FuzzySets, FuzzyStepLaw, Measurement, Phase, StepLaw, StopReason, TrackingConfig,
    TrackingController, Wrench,
};

fn controller() -> TrackingController {
    let law = StepLaw::Fuzzy(FuzzyStepLaw::new(FuzzySets::default()).unwrap());
    TrackingController::new(TrackingConfig::default(), law).unwrap()
}

fn reading(time_s: f64, x: f64, y: f64, force: Vector3<f64>) -> Measurement {
    Measurement {
        time_s,
        tool_centre_t: Point3::new(x, y, 0.0),
        pose_t_s: Isometry3::identity(),
        wrench_s: Wrench {
            force,
            torque: Vector3::zeros(),
        },
    }
}

fn assert_zero_command(step: &scorbot_control::ControlStep) {
    assert_eq!(step.command.displacement_t, Vector3::zeros());
    assert!(step.command.duration_s.is_finite());
}

#[test]
fn approach_ramps_up_along_the_search_direction_toward_the_big_step() {
    let mut c = controller();
    let step = c.update(&reading(0.0, 0.0, 0.0, Vector3::zeros()));
    assert_eq!(step.phase, Phase::Approach);
    let law = FuzzyStepLaw::new(FuzzySets::default()).unwrap();
    let big = law.step_m(TrackingConfig::default().setpoint_n);
    assert!(big > 3e-4, "the approach uses the B set: {big}");
    // The approach speed ramps up through a first-order lag: the first period moves
    // T/(τ + T) of the big step.
    let config = TrackingConfig::default();
    let fraction = config.period_s / (config.approach_smoothing_s + config.period_s);
    let expected = big * fraction;
    let d = step.command.displacement_t;
    assert!(
        (d - Vector3::new(0.0, -expected, 0.0)).norm() < 1e-15,
        "{d}"
    );
}

#[test]
fn contact_turns_the_force_direction_into_the_wall_normal_and_the_feed_along_it() {
    let mut c = controller();
    c.update(&reading(0.00, 0.0, 0.0, Vector3::zeros()));
    // The wall below pushes up (+y) with exactly the set point: no normal step, feed +x
    // for counter-clockwise travel.
    let f = TrackingConfig::default().setpoint_n;
    let step = c.update(&reading(0.01, 0.0, -0.001, Vector3::new(0.0, f, 0.0)));
    assert_eq!(step.phase, Phase::Tracking);
    assert_eq!(step.wall_normal_t, nalgebra::Vector2::new(0.0, 1.0));
    assert_eq!(step.normal_step_m, 0.0);
    assert!(step.command.displacement_t.x > 0.0);
    assert_eq!(step.command.displacement_t.y, 0.0);
    // The sensor may be rotated: the force is taken into the task frame by its pose. With S
    // turned 90° about z, a reading along -x_S is +y_T.
    let mut c = controller();
    c.update(&reading(0.00, 0.0, 0.0, Vector3::zeros()));
    let mut m = reading(0.01, 0.0, -0.001, Vector3::new(f, 0.0, 0.0));
    m.pose_t_s = Isometry3::from_parts(
        Default::default(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2),
    );
    let step = c.update(&m);
    assert!((step.wall_normal_t - nalgebra::Vector2::new(0.0, 1.0)).norm() < 1e-12);
}

/// The reading a quantised sensor gives at the set point's count (0.55 kgf is 55 counts of
/// 0.01 kgf), seen through a sensor turned about z as the arm's wrist is and tilted by
/// `tilt_rad` out of the task plane, one period after a first contact.
fn step_at_the_set_point_count(law: StepLaw, tilt_rad: f64, excess_n: f64) -> f64 {
    let config = TrackingConfig::default();
    let f = config.setpoint_n + excess_n;
    let mut c = TrackingController::new(config, law).unwrap();
    c.update(&reading(0.00, 0.0, 0.0, Vector3::zeros()));
    let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2071);
    let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), tilt_rad);
    let mut m = reading(
        0.01,
        0.0,
        -0.001,
        turn.inverse() * Vector3::new(0.0, f, 0.0),
    );
    m.pose_t_s = Isometry3::from_parts(Default::default(), tilt * turn);
    let step = c.update(&m);
    assert_eq!(step.phase, Phase::Tracking);
    step.normal_step_m
}

#[test]
fn a_reading_at_the_set_point_is_no_error_through_any_small_tilt() {
    let fuzzy = || StepLaw::Fuzzy(FuzzyStepLaw::new(FuzzySets::default()).unwrap());
    let constant = || StepLaw::Constant(ConstantStep::new(2e-5).unwrap());
    // The frame change leaves a residue of F·ε²/2 plus rounding (10⁻¹¹ N at 3 µrad): it is
    // not an error, and neither law steps on it.
    for tilt_rad in [0.0, 3e-6, 3e-5] {
        assert_eq!(step_at_the_set_point_count(fuzzy(), tilt_rad, 0.0), 0.0);
        assert_eq!(step_at_the_set_point_count(constant(), tilt_rad, 0.0), 0.0);
    }
    // A micronewton is an error: each law steps away from the wall on it.
    assert!(step_at_the_set_point_count(fuzzy(), 3e-6, 1e-6) < 0.0);
    assert_eq!(step_at_the_set_point_count(constant(), 3e-6, 1e-6), -2e-5);
}

#[test]
fn over_force_stops_with_a_zero_command_and_stays_stopped() {
    let mut c = controller();
    c.update(&reading(0.00, 0.0, 0.0, Vector3::zeros()));
    let step = c.update(&reading(0.01, 0.0, 0.0, Vector3::new(0.0, 25.0, 0.0)));
    assert!(
        matches!(step.phase, Phase::Stopped(StopReason::OverForce { force_n }) if force_n == 25.0)
    );
    assert_zero_command(&step);
    // Latched: a harmless reading afterwards does not restart the arm.
    let step = c.update(&reading(0.02, 0.0, 0.0, Vector3::new(0.0, 5.0, 0.0)));
    assert!(matches!(
        step.phase,
        Phase::Stopped(StopReason::OverForce { .. })
    ));
    assert_zero_command(&step);
}

#[test]
fn non_finite_input_stops_without_producing_a_nan() {
    for bad in [
        reading(0.01, f64::NAN, 0.0, Vector3::zeros()),
        reading(0.01, 0.0, 0.0, Vector3::new(0.0, f64::INFINITY, 0.0)),
        reading(f64::NAN, 0.0, 0.0, Vector3::zeros()),
    ] {
        let mut c = controller();
        c.update(&reading(0.0, 0.0, 0.0, Vector3::zeros()));
        let step = c.update(&bad);
        assert_eq!(step.phase, Phase::Stopped(StopReason::NonFiniteInput));
        assert_zero_command(&step);
        assert!(step.time_s.is_finite() && step.error_n.is_finite() && step.force_n.is_finite());
    }
}

#[test]
fn time_going_backwards_is_a_stop() {
    let mut c = controller();
    c.update(&reading(1.0, 0.0, 0.0, Vector3::zeros()));
    let step = c.update(&reading(1.0, 0.0, 0.0, Vector3::zeros()));
    assert_eq!(
        step.phase,
        Phase::Stopped(StopReason::TimeNotIncreasing { time_s: 1.0 })
    );
}

#[test]
fn a_wild_pose_is_a_stop() {
    let mut c = controller();
    c.update(&reading(0.0, 0.0, 0.0, Vector3::zeros()));
    let step = c.update(&reading(0.01, 3.0, 0.0, Vector3::zeros()));
    assert!(matches!(
        step.phase,
        Phase::Stopped(StopReason::OutOfWorkspace { .. })
    ));
}

#[test]
fn lost_contact_recovers_toward_the_last_wall_then_stops_after_the_timeout() {
    let mut c = controller();
    let f = TrackingConfig::default().setpoint_n;
    c.update(&reading(0.00, 0.0, 0.0, Vector3::zeros()));
    c.update(&reading(0.01, 0.0, -0.01, Vector3::new(0.0, f, 0.0)));
    // Contact gone: move back along -n (toward the wall, -y) with no feed.
    let step = c.update(&reading(0.02, 0.0001, -0.01, Vector3::zeros()));
    assert_eq!(step.phase, Phase::Recovering { since_s: 0.02 });
    assert_eq!(step.feed_m_s, 0.0);
    assert!(step.command.displacement_t.y < 0.0 && step.command.displacement_t.x == 0.0);
    // Contact back: tracking resumes.
    let step = c.update(&reading(0.03, 0.0001, -0.0104, Vector3::new(0.0, f, 0.0)));
    assert_eq!(step.phase, Phase::Tracking);
    // Lost again for longer than max_contact_loss_s (1 s): a stop with the duration.
    c.update(&reading(0.04, 0.0001, -0.0104, Vector3::zeros()));
    let step = c.update(&reading(1.10, 0.0001, -0.0104, Vector3::zeros()));
    assert!(
        matches!(step.phase, Phase::Stopped(StopReason::ContactLost { duration_s }) if (duration_s - 1.06).abs() < 1e-9),
        "{:?}",
        step.phase
    );
}

#[test]
fn invalid_parameters_name_themselves() {
    let law = || StepLaw::Constant(ConstantStep::new(1e-5).unwrap());
    type Mutation = fn(&mut TrackingConfig);
    let cases: [(Mutation, &str); 4] = [
        (|c| c.setpoint_n = -1.0, "setpoint_n"),
        (|c| c.period_s = f64::NAN, "period_s"),
        (|c| c.contact_threshold_n = 100.0, "contact_threshold_n"),
        (
            |c| c.search_direction_t = nalgebra::Vector2::zeros(),
            "search_direction_t",
        ),
    ];
    for (mutate, name) in cases {
        let mut config = TrackingConfig::default();
        mutate(&mut config);
        let err = TrackingController::new(config, law()).unwrap_err();
        assert!(err.to_string().starts_with(name), "{err}");
    }
}
