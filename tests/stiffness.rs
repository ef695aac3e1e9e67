//! The contact stiffness identified online (`controller.stiffness = "estimated"`), on the
//! rapier world with the realistic sensor, against the plant's true stiffness.
//!
//! | what | test |
//! |---|---|
//! | after 20 mm of tracking on the paper's part k̂ is within 2 % of the truth, and sure; the path uses it | `after_20_mm_the_estimate_is_within_2_percent_and_the_path_uses_it` |
//! | a belief 20 % off moves the path; the estimate takes the error out | `the_estimate_takes_out_a_wrong_belief` |
//! | an estimate that never becomes sure never steers the compensation: the believed stiffness, stated | `an_estimate_never_sure_falls_back_to_the_belief` |
//! | a bad key is one line naming it | `a_bad_stiffness_key_is_one_line_naming_it` |
//! | the stick before the first slide (inside the loop once loading holds the feed; the slide found from the true contact force) is left out of the path, not misplaced, and no more | `the_stick_before_the_first_slide_is_left_out_of_the_path` |

use std::path::Path;

use scorbot_sim::controller::{PhaseKind, RejectReason, Verdict};
use scorbot_sim::replay::{LawRun, replay};
use scorbot_sim::report::PathSample;
use scorbot_sim::runner::TraceRow;
use scorbot_sim::scenario::Scenario;
use scorbot_sim::workpiece::Contour;

mod common;
use common::{run_without_recording, scratch};

fn friction_scenario(changes: &[(&str, toml::Value)]) -> Scenario {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_friction.toml");
    let changes: Vec<(String, toml::Value)> = changes
        .iter()
        .map(|(k, v)| ((*k).to_owned(), v.clone()))
        .collect();
    Scenario::load(&file)
        .unwrap()
        .with_changes(&changes)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn run(scenario: &Scenario) -> LawRun {
    replay(scenario, &mut ())
        .unwrap_or_else(|e| panic!("{e}"))
        .remove(0)
}

fn estimated() -> (&'static str, toml::Value) {
    (
        "controller.stiffness",
        toml::Value::String("estimated".into()),
    )
}

#[test]
fn after_20_mm_the_estimate_is_within_2_percent_and_the_path_uses_it() {
    for k_n_per_mm in [2.0, 5.0, 20.0] {
        let scenario = friction_scenario(&[
            estimated(),
            ("plant.stiffness_n_per_mm", toml::Value::Float(k_n_per_mm)),
        ]);
        let run = run(&scenario);
        assert!(run.metrics.completed, "{:?}", run.metrics.stop_reason);
        let truth = k_n_per_mm * 1e3;
        let mut travelled = 0.0;
        let at_20_mm = run
            .record
            .rows
            .windows(2)
            .find_map(|pair| {
                if pair[1].phase == PhaseKind::Tracking {
                    travelled += (pair[1].tool_centre_t - pair[0].tool_centre_t).norm();
                }
                (travelled >= 0.020).then_some(pair[1].stiffness)
            })
            .expect("20 mm of tracking");
        let k = at_20_mm.stiffness_n_per_m.expect("an estimate after 20 mm");
        assert!(at_20_mm.sure, "k = {k_n_per_mm} N/mm: {at_20_mm:?}");
        assert!(
            (k - truth).abs() <= 0.02 * truth,
            "k = {k_n_per_mm} N/mm: k̂ = {k} N/m after 20 mm"
        );
        let stats = &run.metrics.stiffness;
        assert_eq!(stats.source, "estimated");
        assert!(stats.sure);
        let final_k = stats.estimate_n_per_mm.unwrap();
        assert!(
            (final_k - k_n_per_mm).abs() <= 0.02 * k_n_per_mm,
            "{stats:?}"
        );
        assert!(
            (stats.used_n_per_mm - final_k).abs() <= 1e-12 * final_k,
            "the path uses k̂: {stats:?}"
        );
    }
}

#[test]
fn the_estimate_takes_out_a_wrong_belief() {
    // Believed 20 % stiffer than it is: the rebuilt wall lies 0.2·F/k ≈ 0.18 mm off.
    let believed = (
        "plant.calibrated_stiffness_n_per_mm",
        toml::Value::Float(6.0),
    );
    let believing = run(&friction_scenario(std::slice::from_ref(&believed)));
    let estimating = run(&friction_scenario(&[believed, estimated()]));
    let away = |r: &LawRun| r.metrics.path.max_error_away_from_sharp_corners_mm;
    assert!(away(&believing) > 0.1, "believing: {}", away(&believing));
    assert!(
        away(&estimating) <= 0.05,
        "estimating: {}",
        away(&estimating)
    );
    assert_eq!(believing.metrics.stiffness.used_n_per_mm, 6.0);
}

#[test]
fn an_estimate_never_sure_falls_back_to_the_belief() {
    // A standard error of 0.01 % of k̂ is more than the rise can give.
    let scenario = friction_scenario(&[
        estimated(),
        (
            "controller.stiffness_sure_relative_error",
            toml::Value::Float(1e-4),
        ),
        (
            "plant.calibrated_stiffness_n_per_mm",
            toml::Value::Float(6.0),
        ),
    ]);
    let run = run(&scenario);
    let stats = &run.metrics.stiffness;
    assert!(!stats.sure, "{stats:?}");
    assert!(
        stats.estimate_n_per_mm.is_some(),
        "an estimate, not sure: {stats:?}"
    );
    assert_eq!(stats.used_n_per_mm, 6.0, "the believed stiffness");
    assert!(run.record.rows.iter().all(|r| !r.stiffness.sure));
}

#[test]
fn a_bad_stiffness_key_is_one_line_naming_it() {
    let dir = scratch("stiffness_bad_key");
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_path.toml"),
    )
    .unwrap()
    .replace("[controller]\n", "[controller]\nstiffness = \"guessed\"\n");
    let file = dir.join("bad.toml");
    std::fs::write(&file, text).unwrap();
    let output = run_without_recording(&file, dir.join("out"));
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("bad.toml") && stderr.contains("stiffness"),
        "{stderr}"
    );
}

/// The wall's friction in [`the_stick_before_the_first_slide_is_left_out_of_the_path`].
const STICKING_MU: f64 = 0.35;

/// Whether the wall's true push on the probe is on the edge of its friction cone,
/// |F_t| ≥ 0.99·μ·F_n along the true wall normal at the true probe centre: Coulomb's law
/// for a sliding contact. Sticking, the push stays inside the cone (0.91 of its edge in the
/// period before the first slide below); sliding, rapier holds it on the edge (0.99999 at
/// the first slide, never below 0.988 along the bottom wall after it).
fn on_the_friction_cone(row: &TraceRow, contour: &Contour) -> bool {
    let normal = contour.closest_point(row.probe_centre_t.xy()).inward_normal;
    let force = row.true_force_t.xy();
    let normal_n = force.dot(&normal);
    let tangential_n = (force - normal * normal_n).norm();
    normal_n > 0.0 && tangential_n >= 0.99 * STICKING_MU * normal_n
}

#[test]
fn the_stick_before_the_first_slide_is_left_out_of_the_path() {
    // Loading gently holds the feed until contact settles, so the loop starts with the probe
    // sticking while the flexure's shear builds up: μ = 0.35 on a 4 N/mm flexure, where F̂
    // turned by the full atan μ̂ put those samples 0.18 mm off the wall.
    let scenario = friction_scenario(&[
        estimated(),
        ("plant.friction", toml::Value::Float(STICKING_MU)),
        ("plant.stiffness_n_per_mm", toml::Value::Float(4.0)),
    ]);
    let run = run(&scenario);
    let unslid = run.metrics.path.rejected_by_reason["before_sliding"];
    assert!(unslid > 0, "{:?}", run.metrics.path.rejected_by_reason);
    // The first slide as it truly happened, from the ground truth rather than from the
    // controller's friction estimate the path rebuild goes by: the first tracking period
    // whose true contact force is on the friction cone.
    let rows = &run.record.rows;
    let contour = scenario.workpiece.contour();
    let first_slide = rows
        .iter()
        .position(|r| r.phase == PhaseKind::Tracking && on_the_friction_cone(r, contour))
        .expect("the tool slides");
    let slid_at_s = rows[first_slide].time_s;
    // No sample from before it is in the path, and there are such samples in the loop.
    let before =
        |sample: &PathSample| sample.verdict == Verdict::Rejected(RejectReason::BeforeSliding);
    let sticking: Vec<&PathSample> = run
        .path
        .samples
        .iter()
        .filter(|s| s.row < first_slide)
        .collect();
    assert!(!sticking.is_empty(), "the loop starts at the first slide");
    for sample in sticking {
        assert!(
            before(sample),
            "row {} sticks, yet {:?}",
            sample.row,
            sample.verdict
        );
    }
    // The samples left out come first, and end within 0.1 s of the slide, the time the
    // onset reading takes to read μ off it (docs of `sliding_onset`; 60 ms measured).
    let left_out = run.path.samples.iter().take_while(|s| before(s)).count();
    let judged = &run.path.samples[left_out..];
    for sample in judged {
        assert!(
            !before(sample),
            "row {} left out among judged ones",
            sample.row
        );
    }
    let first_judged = judged.first().expect("samples judged after the slide");
    let lag_s = rows[first_judged.row].time_s - slid_at_s;
    assert!(
        lag_s <= 0.1 + 1e-9,
        "the path starts {lag_s:.3} s after the first slide (row {first_slide})"
    );
    let away = run.metrics.path.max_error_away_from_sharp_corners_mm;
    assert!(away <= 0.05, "path away from sharp corners {away} mm");
}
