//! The run loop a period at a time (`runner::Session`) and scenarios changed through dotted
//! keys (`Scenario::with_changes`): what the Python package's `Rig` and `with_changes` are
//! built on.

use scorbot_sim::controller::{BoxedController, CartesianCommand, ControlStep, Measurement, Phase};
use scorbot_sim::replay;
use scorbot_sim::runner::{self, RunEnd, Session};
use scorbot_sim::scenario::{Scenario, ScenarioError};

fn fig08_ideal() -> Scenario {
    let scenario = Scenario::load("scenarios/fig08_path.toml".as_ref()).unwrap();
    scenario
        .with_changes(&[("plant.kind".into(), toml::Value::String("ideal".into()))])
        .unwrap()
}

/// The run loop's record of `scenario`'s own controller, and a fresh controller with a
/// session of its own on a fresh plant, to step the same run by hand.
fn looped_and_by_hand(
    scenario: &Scenario,
) -> (
    runner::RunRecord,
    BoxedController,
    Session<replay::ScenarioPlant>,
) {
    let mut controller = scenario.controllers().remove(0);
    let looped = runner::run(
        controller.as_mut(),
        &mut replay::plant(scenario).unwrap(),
        scenario.max_duration_s,
        |_, _| {},
    );
    let controller = scenario.controllers().remove(0);
    let session = Session::new(
        replay::plant(scenario).unwrap(),
        controller.period_s(),
        controller.setpoint_n(),
        scenario.max_duration_s,
    );
    (looped, controller, session)
}

#[test]
fn a_session_stepped_by_hand_records_what_the_run_loop_records() {
    let scenario = fig08_ideal();
    let (looped, mut controller, mut session) = looped_and_by_hand(&scenario);
    while let Ok(measurement) = session.read() {
        // Reading again before answering gives the same measurement.
        assert_eq!(session.read().ok(), Some(measurement));
        let step = controller.update(&measurement);
        let _ = session.apply(&step);
    }
    assert_eq!(session.record(), looped);
    assert!(matches!(looped.end, RunEnd::Finished(_)));
    assert_eq!(session.into_record(), looped);
}

#[test]
fn a_session_refuses_what_the_run_loop_refuses_and_says_how_a_run_ended() {
    let scenario = fig08_ideal();
    let period = scenario.period_s();
    let plant = replay::plant(&scenario).unwrap();
    let mut session = Session::new(plant, period, scenario.setpoint_n(), 0.05);
    let hold = |m: &Measurement| {
        ControlStep::from_command(m, 5.0, Phase::Approach, CartesianCommand::hold(period))
    };
    for _ in 0..3 {
        let m = session.read().unwrap();
        session.apply(&hold(&m)).unwrap();
    }
    let unfinished = session.record();
    assert_eq!(unfinished.rows.len(), 3);
    assert_eq!(
        unfinished.end.stop_reason().as_deref(),
        Some("not finished: scored at t = 0.030 s")
    );
    let m = session.read().unwrap();
    let too_long = ControlStep {
        command: CartesianCommand::hold(2.0 * period),
        ..hold(&m)
    };
    let end = session.apply(&too_long).unwrap_err().clone();
    assert_eq!(
        end,
        RunEnd::Controller(
            "its command at t = 0.030 s spans 0.02 s; every command must span the controller's \
             period, 0.01 s"
                .into()
        )
    );
    assert_eq!(
        session.read().unwrap_err(),
        &end,
        "an ended run stays ended"
    );
    assert_eq!(
        session.rows().len(),
        3,
        "the refused command was not recorded"
    );

    // The time limit: 5 periods of 10 ms fit in 0.05 s, the sixth does not start.
    let mut session = Session::new(replay::plant(&scenario).unwrap(), period, 5.0, 0.05);
    while let Ok(m) = session.read() {
        session.apply(&hold(&m)).unwrap();
    }
    assert_eq!(session.rows().len(), 5);
    assert_eq!(session.end(), Some(&RunEnd::TimeLimit { limit_s: 0.05 }));
}

#[test]
fn a_session_with_no_usable_period_ends_before_it_starts() {
    let scenario = fig08_ideal();
    let mut session = Session::new(replay::plant(&scenario).unwrap(), f64::NAN, 5.0, 1.0);
    assert_eq!(
        session.read().unwrap_err(),
        &RunEnd::Controller("its period NaN s is not a finite number > 0".into())
    );
}

#[test]
fn changed_keys_are_validated_as_a_file_is_and_errors_name_the_file_and_the_key() {
    let scenario = Scenario::load("scenarios/fig08_path.toml".as_ref()).unwrap();
    let changed = scenario
        .with_changes(&[
            ("plant.friction".into(), toml::Value::Float(0.3)),
            ("seed".into(), toml::Value::Integer(9)),
        ])
        .unwrap();
    assert_eq!(changed.spec.plant.friction, 0.3);
    assert_eq!(changed.spec.seed, 9);
    assert_eq!(changed.path, scenario.path);
    let keys = changed.keys();
    assert!(keys.contains(&("plant.friction".into(), toml::Value::Float(0.3))));

    let error = |key: &str, value: toml::Value| match scenario.with_changes(&[(key.into(), value)])
    {
        Err(ScenarioError::Invalid { path, key, message }) => {
            assert_eq!(path, scenario.path);
            (key, message)
        }
        other => panic!("expected an invalid key, got {other:?}"),
    };
    let (key, message) = error("plant.frictoin", toml::Value::Float(0.3));
    assert_eq!(key, "plant.frictoin");
    assert!(message.contains("unknown field `frictoin`"), "{message}");
    let (key, message) = error("plant.friction", toml::Value::String("high".into()));
    assert_eq!(key, "plant.friction");
    assert!(message.contains("invalid type"), "{message}");
    // A range error is the very one the same file gives.
    let (key, message) = error("plant.friction", toml::Value::Float(-0.5));
    let text = std::fs::read_to_string("scenarios/fig08_path.toml").unwrap();
    let file = text.replace("kind = \"rapier\"", "kind = \"rapier\"\nfriction = -0.5");
    match Scenario::from_toml(&scenario.path, &file) {
        Err(ScenarioError::Invalid {
            key: file_key,
            message: file_message,
            ..
        }) => assert_eq!((key, message), (file_key, file_message)),
        other => panic!("expected the file to be refused, got {other:?}"),
    }
}

#[test]
fn a_step_accepted_written_and_completed_by_hand_records_what_apply_records() {
    use scorbot_sim::controller::HardwareInterface;
    let scenario = fig08_ideal();
    let (looped, mut controller, mut session) = looped_and_by_hand(&scenario);
    while let Some(step) = session.decide(controller.as_mut()) {
        let Some(command) = session.accept(&step) else {
            break;
        };
        // Nothing is recorded until the write is completed.
        let rows = session.rows().len();
        let written = session.hardware_mut().write(&command);
        assert_eq!(session.rows().len(), rows);
        let _ = session.complete(written);
    }
    assert_eq!(session.into_record(), looped);
}

#[test]
fn completing_a_step_never_accepted_or_written_wrong_ends_the_run() {
    let scenario = fig08_ideal();
    let period = scenario.period_s();
    let new_session = || {
        let plant = replay::plant(&scenario).unwrap();
        Session::new(plant, period, scenario.setpoint_n(), 1.0)
    };
    let mut session = new_session();
    assert!(session.complete(Ok(())).is_err());
    assert!(
        matches!(session.end(), Some(RunEnd::Controller(reason)) if reason.contains("never accepted")),
        "{:?}",
        session.end()
    );
    assert!(session.rows().is_empty());

    let mut session = new_session();
    let m = session.read().unwrap();
    let hold = ControlStep::from_command(&m, 5.0, Phase::Approach, CartesianCommand::hold(period));
    assert!(session.accept(&hold).is_some());
    let failed = Err(scorbot_sim::world::WorldError::NonFinite { time_s: 0.01 });
    assert!(session.complete(failed).is_err());
    assert!(
        matches!(session.end(), Some(RunEnd::Hardware(message)) if message.contains("not finite")),
        "{:?}",
        session.end()
    );
    assert!(session.rows().is_empty(), "a failed write records nothing");
}
