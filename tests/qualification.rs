//! Probe qualification on the ring gauge (`scorbot-sim qualify`, `tool.qualification`, a
//! sweep's `qualify`), against the simulator's true probe.
//!
//! | what | test |
//! |---|---|
//! | on the rapier world with the realistic sensor, across radius 2–9.5 mm and stiffness 2–20 N/mm: radius within 5 µm, stiffness within 2 % | `qualification_finds_the_true_probe_on_the_rapier_world` |
//! | on the ideal plant, any radius and stiffness of the range: the same (property test) | `qualification_finds_the_true_probe_on_the_ideal_plant` |
//! | `qualify` writes qualification.json; `tool.qualification` reads it in place of the beliefs | `qualify_writes_the_file_a_scenario_believes` |
//! | a gauge too small, no gauge, a gauge out of reach, one force, a file from another rig or another tool, a missing file, both a file and a calibration: one line each, exit 2 | `every_bad_qualification_is_one_line` |

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use scorbot_sim::qualify::qualify;
use scorbot_sim::scenario::{QualificationRecord, Scenario};

mod common;
use common::{scorbot, scratch};

fn scenario_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name)
}

fn changed(name: &str, changes: &[(&str, toml::Value)]) -> Scenario {
    let changes: Vec<(String, toml::Value)> = changes
        .iter()
        .map(|(k, v)| ((*k).to_owned(), v.clone()))
        .collect();
    Scenario::load(&scenario_file(name))
        .unwrap()
        .with_changes(&changes)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn probe(radius_mm: f64, stiffness_n_per_mm: f64) -> Vec<(&'static str, toml::Value)> {
    vec![
        ("tool.radius_mm", toml::Value::Float(radius_mm)),
        (
            "tool.centre_height_mm",
            toml::Value::Float(10.0_f64.max(radius_mm + 1.0)),
        ),
        (
            "plant.stiffness_n_per_mm",
            toml::Value::Float(stiffness_n_per_mm),
        ),
    ]
}

fn assert_qualifies(record: &QualificationRecord, what: &str) {
    let truth = record.truth.as_ref().expect("the simulator's truth");
    assert!(
        truth.tool_radius_error_um.abs() <= 5.0,
        "{what}: radius off by {} µm ({record:?})",
        truth.tool_radius_error_um
    );
    assert!(
        truth.stiffness_error_percent.abs() <= 2.0,
        "{what}: stiffness off by {} % ({record:?})",
        truth.stiffness_error_percent
    );
}

#[test]
fn qualification_finds_the_true_probe_on_the_rapier_world() {
    for (radius_mm, stiffness) in [(2.0, 2.0), (2.0, 20.0), (5.0, 5.0), (9.5, 2.0), (9.5, 20.0)] {
        let scenario = changed("fig08_friction.toml", &probe(radius_mm, stiffness));
        let record = qualify(&scenario).unwrap_or_else(|e| panic!("{e}"));
        assert_qualifies(
            &record,
            &format!("r = {radius_mm} mm, k = {stiffness} N/mm"),
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(8))]
    #[test]
    fn qualification_finds_the_true_probe_on_the_ideal_plant(
        radius_mm in 2.0..9.5f64,
        stiffness in 2.0..20.0f64,
        seed in 0u64..1000,
    ) {
        let mut changes = probe(radius_mm, stiffness);
        changes.push(("plant.kind", toml::Value::String("ideal".into())));
        // Without friction: the ideal plant takes its force from the commanded centre's
        // penetration and shears the probe along the wall only to first order, so on a ring
        // under friction its probe sits (μ·N/k)²/2(R − r) inside the wall (41 µm at μ = 0.3,
        // 8.1 N, 2 N/mm), which no probe does; the rapier world, whose flexure carries the
        // whole force, is the test with friction above.
        changes.push(("plant.friction", toml::Value::Float(0.0)));
        changes.push(("seed", toml::Value::Integer(seed as i64)));
        let scenario = changed("fig08_friction.toml", &changes);
        let record = qualify(&scenario).unwrap_or_else(|e| panic!("{e}"));
        assert_qualifies(&record, &format!("ideal, r = {radius_mm} mm, k = {stiffness} N/mm"));
    }
}

#[test]
fn qualify_writes_the_file_a_scenario_believes() {
    let dir = scratch("qualify_writes");
    let out = scorbot(&[
        "qualify",
        scenario_file("fig08_friction.toml").to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = dir.join("qualification.json");
    let record = QualificationRecord::read(&file).unwrap();
    assert_qualifies(&record, "fig08_friction");
    // A scenario beside the file believes it.
    let text = std::fs::read_to_string(scenario_file("fig08_friction.toml"))
        .unwrap()
        .replace(
            "[tool]\n",
            "[tool]\nqualification = \"qualification.json\"\n",
        );
    let believing = dir.join("believing.toml");
    std::fs::write(&believing, text).unwrap();
    let scenario = Scenario::load(&believing).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        scenario.compensation.tool_radius_m,
        record.tool_radius_mm * 1e-3
    );
    assert_eq!(
        1.0 / scenario.compensation.compliance_m_per_n,
        record.stiffness_n_per_mm * 1e3
    );
}

#[test]
fn every_bad_qualification_is_one_line() {
    let dir = scratch("qualify_bad");
    let base = std::fs::read_to_string(scenario_file("fig08_friction.toml")).unwrap();
    let record = QualificationRecord {
        format: scorbot_sim::scenario::QUALIFICATION_FORMAT.to_owned(),
        scenario: "fig08_friction".into(),
        rig: "rapier/chain/realistic".into(),
        believed_radius_mm: 5.0,
        ring_gauge_diameter_mm: 40.0,
        setpoints_kgf: vec![0.275, 0.825],
        tool_radius_mm: 5.01,
        tool_radius_std_error_mm: 0.001,
        stiffness_n_per_mm: 5.05,
        stiffness_std_error_n_per_mm: 0.01,
        residual_rms_mm: 0.002,
        samples: 2000,
        truth: None,
    };
    let write_record = |name: &str, record: &QualificationRecord| {
        std::fs::write(dir.join(name), serde_json::to_string(record).unwrap()).unwrap();
    };
    write_record(
        "other_rig.json",
        &QualificationRecord {
            rig: "rapier/multibody/realistic".into(),
            ..record.clone()
        },
    );
    write_record(
        "other_tool.json",
        &QualificationRecord {
            tool_radius_mm: 3.0,
            ..record.clone()
        },
    );
    write_record(
        "negative_error.json",
        &QualificationRecord {
            stiffness_std_error_n_per_mm: -0.01,
            ..record.clone()
        },
    );
    write_record("good.json", &record);
    let uses =
        |file: &str| base.replace("[tool]\n", &format!("[tool]\nqualification = \"{file}\"\n"));
    let cases: Vec<(&str, String, &str, &str)> = vec![
        (
            "small.toml",
            base.replace(
                "ring_gauge_diameter_mm = 40.0",
                "ring_gauge_diameter_mm = 11.0",
            ),
            "qualify",
            "qualification.ring_gauge_diameter_mm",
        ),
        (
            "none.toml",
            base[..base.find("# The ring gauge").unwrap()].to_owned(),
            "qualify",
            "[qualification]",
        ),
        (
            "far.toml",
            base.replace(
                "gauge_origin_mm = [440.0, 110.0]",
                "gauge_origin_mm = [2000.0, 0.0]",
            ),
            "qualify",
            "qualification.gauge_origin_mm",
        ),
        (
            "one_force.toml",
            base.replace(
                "gauge_origin_mm = [440.0, 110.0]",
                "gauge_origin_mm = [440.0, 110.0]\nsetpoints_kgf = [0.5, 0.5]",
            ),
            "qualify",
            "qualification.setpoints_kgf",
        ),
        ("rig.toml", uses("other_rig.json"), "run", "another rig"),
        ("tool.toml", uses("other_tool.json"), "run", "another tool"),
        ("missing.toml", uses("missing.json"), "run", "missing.json"),
        (
            "negative_error.toml",
            uses("negative_error.json"),
            "run",
            "stiffness_std_error_n_per_mm",
        ),
        (
            "both.toml",
            uses("good.json").replace("[tool]\n", "[tool]\ncalibrated_radius_mm = 5.0\n"),
            "run",
            "not both",
        ),
    ];
    for (name, text, command, expected) in cases {
        let file = dir.join(name);
        std::fs::write(&file, text).unwrap();
        let out_dir = dir.join(format!("{name}.out"));
        let mut args = vec![
            command,
            file.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ];
        if command == "run" {
            args.push("--no-rrd");
        }
        let out = scorbot(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{name}: {stderr}");
        assert!(stderr.contains(name), "{name}: names the file: {stderr}");
        assert!(
            stderr.contains(expected),
            "{name}: says {expected}: {stderr}"
        );
        assert!(!out_dir.join("qualification.json").exists());
    }
}
