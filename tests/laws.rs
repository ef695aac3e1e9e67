//! The classical laws beside the paper's (`law = "pi"`, `law = "admittance"`,
//! `law = "curvature"`) and the benchmark of all five (`bench-laws`).
//!
//! | what | test |
//! |---|---|
//! | each classical law, default gains, on every scenario of the repository: completes, the true contact force never past the safety limit | `each_classical_law_completes_every_scenario_within_the_safety_limit` |
//! | each shipped tuning's parameters (`tunings/tuned/`) on every scenario: completes, never past the safety limit | `every_tuned_law_completes_every_scenario_within_the_safety_limit` |
//! | the curvature law's feed-forward takes out the steady error a P loop keeps on an arc, Δs²/(2ρ·Kp·T) | `feeding_the_curvature_forward_takes_out_the_arc_s_steady_error` |
//! | on the ideal plant each settles on the set point as its closed-loop recursion says | `on_the_ideal_plant_each_law_settles_on_the_set_point` |
//! | bench-laws: every law × feed × scenario cell, each law's highest feed recomputed from the cells | `bench_laws_reports_every_cell_and_each_laws_highest_feed` |
//! | a dynamic law has no step curve: controller-curve says so in one line | `controller_curve_of_a_dynamic_law_is_one_line_of_bad_input` |

use std::path::Path;

use scorbot_sim::replay::replay;
use scorbot_sim::scenario::{LawKind, Scenario, keys};
use serde_json::Value;

mod common;
use common::{scorbot, scratch, toml_files};

const CLASSICAL: [LawKind; 3] = [LawKind::Pi, LawKind::Admittance, LawKind::Curvature];

/// `base` with `law` and no comparison run.
fn with_law(base: &Scenario, law: LawKind) -> Scenario {
    let mut spec = base.spec.clone();
    spec.controller.law = law;
    spec.report.compare_laws = false;
    Scenario::from_spec(&base.path, spec).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs `scenario` and asserts it completes with the true contact force below its safety
/// limit, naming the run `name`.
fn completes_within_the_safety_limit(scenario: &Scenario, name: &str) {
    let limit_n = scenario.controller.config().max_force_n;
    let runs = replay(scenario, &mut ()).unwrap_or_else(|e| panic!("{name}: {e}"));
    let run = &runs[0];
    assert!(
        run.metrics.completed,
        "{name}: {:?}",
        run.metrics.stop_reason
    );
    let peak = run
        .record
        .rows
        .iter()
        .map(|r| r.true_force_t.norm())
        .fold(0.0, f64::max);
    assert!(
        peak < limit_n,
        "{name}: true contact force {peak} N ≥ {limit_n} N"
    );
}

#[test]
fn each_classical_law_completes_every_scenario_within_the_safety_limit() {
    for file in toml_files("scenarios") {
        let base = Scenario::load(&file).unwrap();
        for law in CLASSICAL {
            let name = format!("{} with {}", base.name(), law.name());
            completes_within_the_safety_limit(&with_law(&base, law), &name);
        }
    }
}

#[test]
fn every_tuned_law_completes_every_scenario_within_the_safety_limit() {
    let fragments = toml_files("tunings/tuned");
    assert!(fragments.len() >= 5, "{fragments:?}");
    for fragment in fragments {
        let text = std::fs::read_to_string(&fragment).unwrap();
        let mut changes = keys::flatten(&toml::from_str::<toml::Value>(&text).unwrap());
        changes.push((
            "report.compare_laws".to_owned(),
            toml::Value::Boolean(false),
        ));
        let tuning = fragment.file_stem().unwrap().to_string_lossy();
        for file in toml_files("scenarios") {
            let base = Scenario::load(&file).unwrap();
            let name = format!("{} tuned by {tuning}", base.name());
            let scenario = base
                .with_changes(&changes)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            completes_within_the_safety_limit(&scenario, &name);
        }
    }
}

#[test]
fn on_the_ideal_plant_each_law_settles_on_the_set_point() {
    // Fig. 7's straight wall on the ideal spring plant: contact is F = k·x exactly, so once
    // the tool tracks the straight wall the force must sit on the set point; the two
    // classical laws integrate the error, so without offset.
    let base = Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig07_fuzzy_vs_constant.toml"),
    )
    .unwrap();
    let mut spec = base.spec.clone();
    spec.plant.kind = scorbot_sim::scenario::PlantKind::Ideal;
    let ideal = Scenario::from_spec(&base.path, spec).unwrap();
    for law in CLASSICAL {
        let scenario = with_law(&ideal, law);
        let run = &replay(&scenario, &mut ()).unwrap()[0];
        assert!(run.metrics.completed, "{}", run.law);
        let setpoint = run.record.setpoint_n;
        let last: Vec<f64> = run
            .record
            .rows
            .iter()
            .rev()
            .take(100)
            .map(|r| r.contact_force_n())
            .collect();
        for force in last {
            assert!(
                (force - setpoint).abs() < 1e-6 * setpoint,
                "{}: {force} N against {setpoint} N",
                run.law
            );
        }
    }
}

#[test]
fn bench_laws_reports_every_cell_and_each_laws_highest_feed() {
    let dir = scratch("bench");
    let base = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig07_fuzzy_vs_constant.toml"),
    )
    .unwrap()
    .replace("kind = \"rapier\"", "kind = \"ideal\"");
    let file = dir.join("straight.toml");
    std::fs::write(&file, base).unwrap();
    // A tuned PI beside the hand defaults: its gains from a fragment as `tune` writes it.
    let tuned = dir.join("pi_stiff.toml");
    std::fs::write(
        &tuned,
        "[controller]\nlaw = \"pi\"\n[controller.feed]\nmax_speed_mm_s = 30.0\n\
         [controller.pi]\nkp_mm_s_per_n = 12.0\n",
    )
    .unwrap();
    let out = dir.join("report");
    let output = scorbot(&[
        "bench-laws",
        file.to_str().unwrap(),
        "--tuned",
        tuned.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(0), "{output:?}");
    for name in [
        "report.json",
        "report.md",
        "force_vs_feed.png",
        "loop_time_vs_feed.png",
    ] {
        assert!(out.join(name).is_file(), "{name}");
    }
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let cells = report["cells"].as_array().unwrap();
    let feeds = [5.0, 10.0, 20.0, 30.0, 40.0, 50.0];
    let laws = [
        "fuzzy",
        "constant",
        "pi",
        "admittance",
        "curvature",
        "pi tuned (pi_stiff)",
    ];
    assert_eq!(cells.len(), laws.len() * feeds.len());
    let c = &report["constraints"];
    for cell in cells {
        // A cell meets the constraints exactly when its own numbers say so.
        let number = |key: &str| cell[key].as_f64().unwrap_or(f64::NAN);
        let meets = cell["completed"] == true
            && number("force_rms_error_n") <= c["max_force_rms_n"].as_f64().unwrap()
            && number("force_max_abs_error_n") <= c["max_abs_error_n"].as_f64().unwrap()
            && number("path_away_max_mm") <= c["max_path_away_mm"].as_f64().unwrap()
            && cell["contact_losses"] == 0;
        assert_eq!(cell["meets"], meets, "{cell}");
    }
    let stdout = String::from_utf8_lossy(&output.stdout);
    for (law, summary) in laws.iter().zip(report["laws"].as_array().unwrap()) {
        assert_eq!(summary["law"], *law);
        let highest = feeds.iter().rev().copied().find(|&feed| {
            cells
                .iter()
                .filter(|c| c["law"] == *law && c["feed_mm_s"].as_f64() == Some(feed))
                .all(|c| c["meets"] == true)
        });
        assert_eq!(summary["highest_feed_mm_s"].as_f64(), highest, "{law}");
        let said = highest.map_or("none".to_owned(), |f| format!("{f} mm/s"));
        assert!(
            stdout.contains(&format!("highest feed meeting the constraints: {said}")),
            "{stdout}"
        );
    }
    // The tuned cells ran the fragment's gains at the bench's feed, not the fragment's own:
    // the cell at 20 mm/s is the scenario with Kp = 12 mm/s/N replayed at 20 mm/s.
    let direct = Scenario::load(&file)
        .unwrap()
        .with_changes(&[
            (
                "controller.law".to_owned(),
                toml::Value::String("pi".to_owned()),
            ),
            (
                "controller.pi.kp_mm_s_per_n".to_owned(),
                toml::Value::Float(12.0),
            ),
            (
                "controller.feed.max_speed_mm_s".to_owned(),
                toml::Value::Float(20.0),
            ),
            (
                "report.compare_laws".to_owned(),
                toml::Value::Boolean(false),
            ),
        ])
        .unwrap();
    let direct_rms = replay(&direct, &mut ()).unwrap()[0]
        .metrics
        .force
        .rms_error_n;
    let cell_rms = |law: &str| {
        cells
            .iter()
            .find(|c| c["law"] == law && c["feed_mm_s"] == 20.0)
            .unwrap()["force_rms_error_n"]
            .as_f64()
            .unwrap()
    };
    assert_eq!(cell_rms("pi tuned (pi_stiff)"), direct_rms);
    assert_ne!(cell_rms("pi"), direct_rms);
    // The fuzzy law closes the straight wall at the paper's feed on the ideal plant.
    assert!(
        cells
            .iter()
            .any(|c| c["law"] == "fuzzy" && c["feed_mm_s"] == 10.0 && c["meets"] == true),
        "{report}"
    );
}

#[test]
fn controller_curve_of_a_dynamic_law_is_one_line_of_bad_input() {
    let dir = scratch("curve");
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_path.toml"),
    )
    .unwrap()
    .replace("law = \"fuzzy\"", "law = \"pi\"");
    let file = dir.join("pi.toml");
    std::fs::write(&file, text).unwrap();
    let output = scorbot(&["controller-curve", "--scenario", file.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2), "{output:?}");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("controller.law: the pi law has a state"),
        "{stderr}"
    );
}

/// A circular pocket of radius 20 mm (the probe centre's path ρ = 15 mm) on the ideal plant,
/// traced at 30 mm/s by `law` with Kp at its default and no integral.
fn circle_at_30(law: &str, direction: &str) -> Scenario {
    let text = format!(
        "name = \"circle\"\n[workpiece]\norigin_mm = [420.0, 0.0]\nstart_mm = [0.0, -20.0]\n\
         segments = [{{ arc_radius_mm = 20.0, sweep_deg = 360.0 }}]\n\
         [controller]\nlaw = \"{law}\"\ndirection = \"{direction}\"\n\
         [controller.feed]\nmax_speed_mm_s = 30.0\nslowdown_error_n = 100.0\n\
         [controller.pi]\nki_mm_s2_per_n = 0.0\n\
         [plant]\nkind = \"ideal\"\n[run]\nstart_mm = [0.0, -10.0]\n"
    );
    Scenario::from_toml(Path::new("circle.toml"), &text).unwrap_or_else(|e| panic!("{e}"))
}

/// Travelling Δs = v·T a period along the tangent where the tool stands takes it Δs²/(2ρ)
/// off an arc of radius ρ, into a pocket's wall; a P loop (Kp, no integral) steps back
/// Kp·T·e a period, so it holds e = −Δs²/(2ρ·Kp·T). The tool's arc on the ideal plant is
/// the wall's less the probe radius plus the spring's give, ρ = 20 − 5 + F/k mm (16.08 mm),
/// so at 30 mm/s and 100 Hz with Kp = 6 mm/s/N, e = −0.0466 N. The curvature law turns the
/// tangent ahead by κ̂·Δs/2, so the chord ends on the arc: the steady error goes. Both
/// measured as the mean error over the second half of the loop, on the ideal plant (no
/// noise), both ways round.
#[test]
fn feeding_the_curvature_forward_takes_out_the_arc_s_steady_error() {
    let setpoint = 0.55 * 9.806_65;
    let (v, t, kp) = (0.030, 0.01, 0.006);
    let rho = 0.020 - 0.005 + setpoint / 5000.0;
    let ds = v * t;
    let expected = -ds * ds / (2.0 * rho * kp * t);
    let mean_error = |law: &str, direction: &str| {
        let runs = replay(&circle_at_30(law, direction), &mut ()).unwrap();
        let run = &runs[0];
        assert!(
            run.metrics.completed,
            "{law} {direction}: {:?}",
            run.metrics.stop_reason
        );
        let tracking: Vec<f64> = run
            .record
            .rows
            .iter()
            .filter(|r| r.phase == scorbot_sim::controller::PhaseKind::Tracking)
            .map(|r| r.error_n)
            .collect();
        let half = &tracking[tracking.len() / 2..];
        half.iter().sum::<f64>() / half.len() as f64
    };
    for direction in ["counter_clockwise", "clockwise"] {
        let p = mean_error("pi", direction);
        assert!(
            (p - expected).abs() <= 0.02 * expected.abs(),
            "{direction}: P loop's steady error {p} N, expected {expected} N"
        );
        let fed = mean_error("curvature", direction);
        assert!(
            fed.abs() <= 0.05 * expected.abs(),
            "{direction}: with the curvature fed forward {fed} N (P alone {p} N)"
        );
    }
}
