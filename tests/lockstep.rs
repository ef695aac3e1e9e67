//! Runs stepped in lockstep in one shared rapier world are, bit for bit, the runs made alone:
//! on every built-in contour kind (a sharp corner, concave and convex arcs, a hand-written
//! contour), with and without friction, a part placed off, a run cut short by its time limit
//! (its slot refilled mid-way), a controller whose period splits into physics steps of
//! another length (dropped from the batch and made alone), a world that steps otherwise (a
//! second batch), the reference and the ideal plant (alone), the real arm's drives; and the
//! first twelve variants of `sweeps/fig08_robustness.toml`, three to a world as `sweep run`
//! steps them.

mod common;

use common::{float, text};

use std::collections::BTreeMap;
use std::path::Path;

use scorbot_sim::lockstep;
use scorbot_sim::replay::{BuiltIn, LawRun, run_first};
use scorbot_sim::scenario::Scenario;

fn scenario(name: &str, changes: &[(&str, toml::Value)]) -> Scenario {
    common::shipped_scenario(name, changes)
}

/// Everything a run recorded, every number in its shortest round-trip form: equal texts are
/// equal bits.
fn fingerprint(run: &LawRun) -> String {
    format!(
        "{:?}\n{:?}\n{:?}",
        run.record,
        run.metrics.force,
        run.cost.map(|cost| cost.physics_steps)
    )
}

/// Where `alone` and `shared` part, with what comes before.
fn first_difference(alone: &str, shared: &str) -> String {
    let at = alone
        .char_indices()
        .zip(shared.chars())
        .find(|((_, a), b)| a != b)
        .map_or(alone.len().min(shared.len()), |((i, _), _)| i);
    let from = alone.floor_char_boundary(at.saturating_sub(200));
    format!(
        "alone …{}… shared …{}…",
        &alone[from..alone.ceil_char_boundary((at + 100).min(alone.len()))],
        &shared[from..shared.ceil_char_boundary((at + 100).min(shared.len()))]
    )
}

#[test]
fn every_run_in_a_shared_world_is_the_run_alone_bit_for_bit() {
    let short = |name: &str, seconds: f64, mut changes: Vec<(&'static str, toml::Value)>| {
        changes.push(("run.max_duration_s", float(seconds)));
        scenario(name, &changes)
    };
    let scenarios = vec![
        // Fig. 8's part: a sharp corner and concave arcs of 10, 13 and 30 mm.
        scenario("fig08_path", &[]),
        // The part placed off and turned, with friction, another noise seed.
        scenario(
            "fig08_friction",
            &[
                ("workpiece.rotation_deg", float(1.5)),
                ("plant.friction", float(0.35)),
                ("seed", toml::Value::Integer(11)),
            ],
        ),
        // A hand-written contour: a convex bump between sharp corners, rounded corners.
        short("user_contour_example", 25.0, Vec::new()),
        // Fig. 7: the corner, two laws (the first one runs).
        scenario("fig07_fuzzy_vs_constant", &[]),
        // Cut short by its time limit while the others run on: its slot is taken again.
        short("fig08_path", 2.5, vec![("seed", toml::Value::Integer(5))]),
        // A period of 10.53 ms splits into steps of 0.957 ms: not the world's 1 ms.
        short("fig08_path", 6.0, vec![("controller.rate_hz", float(95.0))]),
        // A world that steps at 0.5 ms: a batch of its own.
        short(
            "fig08_path",
            3.0,
            vec![("plant.physics_step_ms", float(0.5))],
        ),
        // The reference plant: alone.
        short("fig08_path", 2.0, vec![("plant.arm", text("multibody"))]),
        short(
            "fig08_path",
            2.0,
            vec![
                ("plant.arm", text("multibody")),
                ("seed", toml::Value::Integer(8)),
            ],
        ),
        // The ideal plant: alone.
        short("fig08_path", 60.0, vec![("plant.kind", text("ideal"))]),
        // The real arm: jittered latency, tuned servos on counted encoders, D/A steps,
        // backlash and give, all in the rig a shared world steps.
        short("fig08_real_arm", 8.0, Vec::new()),
    ];
    let alone: Vec<String> = scenarios
        .iter()
        .map(|s| fingerprint(&run_first(s, &BuiltIn).unwrap()))
        .collect();
    // Three slots for eleven runs: slots are freed and taken again as runs end.
    let mut shared = BTreeMap::new();
    lockstep::replay_first(&scenarios, &BuiltIn, 3, |index, run| {
        assert!(
            shared.insert(index, fingerprint(&run.unwrap())).is_none(),
            "run {index} ended twice"
        );
    });
    assert_eq!(shared.len(), scenarios.len(), "every run ends once");
    for (index, alone) in alone.iter().enumerate() {
        assert!(
            shared[&index] == *alone,
            "run {index} ({}) differs in the shared world: {}",
            scenarios[index].spec.name,
            first_difference(alone, &shared[&index])
        );
    }
}

#[test]
fn a_run_that_cannot_be_made_says_why_in_its_place() {
    let good = scenario("fig08_path", &[("run.max_duration_s", float(1.0))]);
    let source = |s: &Scenario| {
        if s.spec.seed == 99 {
            Err("no controller for seed 99".to_owned())
        } else {
            Ok(s.controllers())
        }
    };
    let bad = scenario(
        "fig08_path",
        &[
            ("run.max_duration_s", float(1.0)),
            ("seed", toml::Value::Integer(99)),
        ],
    );
    let mut results = BTreeMap::new();
    lockstep::replay_first(&[good, bad], &source, 16, |index, run| {
        results.insert(index, run.map(|run| run.record.rows.len()));
    });
    assert!(matches!(results[&0], Ok(rows) if rows > 0));
    assert_eq!(results[&1], Err("no controller for seed 99".to_owned()));
}

#[test]
fn a_world_takes_three_chain_rigs_that_step_alike() {
    use scorbot_sim::world::{ArmPlant, BatchError, WorldBatch};
    let fig08 = scenario("fig08_path", &[]);
    let add =
        |batch: &mut WorldBatch, config| batch.add(config, &fig08.workpiece, fig08.tool_start_t());
    let mut batch = WorldBatch::new();
    let multibody = fig08.world_config_on(ArmPlant::Multibody);
    assert!(matches!(add(&mut batch, multibody), Err(BatchError::Plant)));
    let rigs: Vec<_> = (0..WorldBatch::CAPACITY)
        .map(|_| add(&mut batch, fig08.world_config()).unwrap())
        .collect();
    assert_eq!(batch.len(), 3);
    assert!(
        rigs.iter().all(|rig| batch.can_step(rig)),
        "settling, 1 ms steps"
    );
    assert!(matches!(
        add(&mut batch, fig08.world_config()),
        Err(BatchError::Full)
    ));
    batch.remove(&rigs[1]);
    let mut finer = fig08.world_config();
    finer.physics_step_s = 0.5e-3;
    assert!(matches!(
        add(&mut batch, finer),
        Err(BatchError::OtherParameters)
    ));
    assert!(
        add(&mut batch, fig08.world_config()).is_ok(),
        "the freed slot"
    );
}

#[test]
fn the_robustness_sweeps_first_variants_three_to_a_world_are_their_runs_alone() {
    use scorbot_sim::sweep::{SweepSpec, plan};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/fig08_robustness.toml");
    let mut sweep = SweepSpec::load(&path).unwrap();
    sweep.count = 12;
    let dir = std::env::temp_dir().join("scorbot-lockstep-variants");
    let scenarios: Vec<Scenario> = plan::variants(&sweep, &path, &dir)
        .unwrap()
        .into_iter()
        .map(|variant| Scenario::from_spec(&dir.join(&variant.scenario_file), variant.scenario))
        .collect::<Result<_, _>>()
        .unwrap();
    let alone: Vec<String> = scenarios
        .iter()
        .map(|s| fingerprint(&run_first(s, &BuiltIn).unwrap()))
        .collect();
    let mut shared = BTreeMap::new();
    lockstep::replay_first(&scenarios, &BuiltIn, lockstep::MAX_BATCH, |index, run| {
        shared.insert(index, fingerprint(&run.unwrap()));
    });
    for (index, alone) in alone.iter().enumerate() {
        assert!(
            shared[&index] == *alone,
            "variant {index} differs in the shared world: {}",
            first_difference(alone, &shared[&index])
        );
    }
}
