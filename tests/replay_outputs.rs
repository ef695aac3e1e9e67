//! What a replay writes: `trace.csv` (one row per control period, the documented columns),
//! `metrics.json` (every documented field), the law comparison of Fig. 7, and the suite's
//! table over every scenario; a typed contour closed by itself is reported in one line.

use std::path::{Path, PathBuf};
use std::process::Output;

use scorbot_sim::controller::SETPOINT_MATCH_FRACTION;
use scorbot_sim::trace::csv::COLUMNS;
use serde_json::Value;

mod common;
use common::{run_without_recording, scorbot, scratch};

/// Runs `scenario` (a path relative to the crate) into a scratch folder without a recording.
fn run(scenario: &str, test: &str) -> (Output, PathBuf) {
    let dir = scratch(test);
    let output = run_without_recording(scenario, &dir);
    (output, dir)
}

fn metrics(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap()
}

/// The value at a dotted path, e.g. `force.rms_error_n`.
fn at<'a>(value: &'a Value, path: &str) -> &'a Value {
    path.split('.').fold(value, |v, key| &v[key])
}

#[test]
fn metrics_json_has_every_documented_field_and_trace_csv_every_period() {
    let (output, dir) = run("scenarios/fig08_path.toml", "fig08");
    assert_eq!(output.status.code(), Some(0), "{output:?}");
    let m = metrics(&dir);
    for field in [
        "scenario",
        "controller",
        "completed",
        "stop_reason",
        "sim_time_s",
        "wall_time_s",
        "physics_steps",
        "force_setpoint_n",
        "force.rms_error_n",
        "force.max_abs_error_n",
        "force.mean_n",
        "contact_loss.count",
        "contact_loss.total_s",
        "path.rms_error_mm",
        "path.max_error_mm",
        "path.samples",
        "path.rejected",
    ] {
        let value = at(&m, field);
        assert!(
            !value.is_null() || field == "stop_reason",
            "metrics.json lacks {field}: {m}"
        );
    }
    assert_eq!(m["scenario"], "fig08_path");
    assert_eq!(m["controller"], "fuzzy");
    assert_eq!(m["completed"], true);
    for feature in ["A", "B", "C", "D", "E"] {
        for field in [
            "peak_force_n",
            "min_force_n",
            "rms_error_n",
            "path_max_error_mm",
        ] {
            assert!(
                m["features"][feature][field].is_number(),
                "features.{feature}.{field}: {m}"
            );
        }
    }
    // Every period reads, updates and writes one 10 ms command, run as ten 1 ms physics
    // steps (the last period's zero command included).
    let periods = m["control_periods"].as_u64().unwrap();
    let steps = m["physics_steps"].as_u64().unwrap();
    assert_eq!(steps, periods * 10, "{periods} periods, {steps} steps");

    let mut reader = csv::Reader::from_path(dir.join("trace.csv")).unwrap();
    assert_eq!(
        reader.headers().unwrap().iter().collect::<Vec<_>>(),
        COLUMNS.map(|c| c.name)
    );
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len() as u64, periods);
    let number = |row: &csv::StringRecord, column: &str| -> f64 {
        let index = COLUMNS.iter().position(|c| c.name == column).unwrap();
        row[index].parse().unwrap()
    };
    let text = |row: &csv::StringRecord, column: &str| -> String {
        row[COLUMNS.iter().position(|c| c.name == column).unwrap()].to_owned()
    };
    let mut kept = 0;
    let mut judged = 0;
    // Period k is at k × 10 ms, written as its decimal (0.07, not 0.07000000000000001).
    for (k, row) in rows.iter().enumerate() {
        let time = text(row, "time_s");
        let (whole, hundredths) = (k / 100, k % 100);
        let decimal: f64 = format!("{whole}.{hundredths:02}").parse().unwrap();
        assert_eq!(time, decimal.to_string(), "period {k}");
    }
    for row in &rows {
        let (fx, fy) = (number(row, "force_x_n"), number(row, "force_y_n"));
        assert!((fx.hypot(fy) - number(row, "force_n")).abs() < 1e-12);
        let setpoint = number(row, "setpoint_n");
        // e = F_set − F_n, and exactly 0 where F_n is at the set point to a part per billion.
        let difference = setpoint - number(row, "normal_force_n");
        if difference.abs() <= SETPOINT_MATCH_FRACTION * setpoint {
            assert_eq!(number(row, "error_n"), 0.0);
        } else {
            assert!((difference - number(row, "error_n")).abs() < 1e-9);
        }
        let verdict = text(row, "path_sample");
        if !verdict.is_empty() {
            judged += 1;
            assert_eq!(text(row, "phase"), "tracking");
        }
        if verdict == "kept" {
            kept += 1;
            assert!(!text(row, "compensated_x_m").is_empty());
        }
    }
    assert_eq!(judged, m["path"]["samples"].as_u64().unwrap());
    assert_eq!(
        kept,
        judged - m["path"]["rejected"].as_u64().unwrap(),
        "kept = samples - rejected"
    );
}

#[test]
fn fig07_runs_both_laws_and_reports_each() {
    let (output, dir) = run("scenarios/fig07_fuzzy_vs_constant.toml", "fig07");
    assert!(output.status.code().is_some_and(|c| c <= 1), "{output:?}");
    let m = metrics(&dir);
    let laws: Vec<&str> = m["controllers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["controller"].as_str().unwrap())
        .collect();
    assert_eq!(laws, ["fuzzy", "constant"]);
    for entry in m["controllers"].as_array().unwrap() {
        assert!(entry["overshoot_n"].is_number(), "{entry}");
        assert!(entry["time_to_stable_contact_s"].is_number(), "{entry}");
        assert!(entry["force"]["rms_error_n"].is_number(), "{entry}");
    }
    let trace = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    for law in ["fuzzy", "constant"] {
        assert!(
            trace
                .lines()
                .any(|l| l.starts_with(&format!("fig07_fuzzy_vs_constant,{law},"))),
            "trace.csv has {law} rows"
        );
    }
}

#[test]
fn suite_runs_every_scenario_and_prints_one_table() {
    let out = scratch("suite");
    let output = scorbot(&["suite", "--no-rrd", "--out", out.to_str().unwrap()]);
    let table = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.code().is_some_and(|c| c <= 1),
        "{table}{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let scenarios = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    for entry in std::fs::read_dir(scenarios).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_str().unwrap().to_owned();
        assert!(
            table.lines().any(|l| l.starts_with(&format!("{name} "))),
            "{name} in the table:\n{table}"
        );
        assert!(out.join(&name).join("metrics.json").is_file(), "{name}");
    }
    assert!(table.lines().next().unwrap().starts_with("scenario"));
}

#[test]
fn suite_reports_a_bad_scenario_in_its_table_and_exits_with_2() {
    let dir = scratch("suite_bad");
    let scenarios = dir.join("scenarios");
    std::fs::create_dir_all(&scenarios).unwrap();
    std::fs::write(
        scenarios.join("broken.toml"),
        "name = \"broken\"\n[workpiece\n",
    )
    .unwrap();
    std::fs::write(
        scenarios.join("ideal.toml"),
        "name = \"ideal\"\n[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [420.0, -60.0]\n\
         [plant]\nkind = \"ideal\"\n",
    )
    .unwrap();
    let out = dir.join("out");
    let output = scorbot(&[
        "suite",
        scenarios.to_str().unwrap(),
        "--no-rrd",
        "--out",
        out.to_str().unwrap(),
    ]);
    let table = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(2), "{table}");
    assert!(
        table.contains("broken") && table.contains("bad input"),
        "{table}"
    );
    assert!(table.contains("broken.toml:"), "names the file: {table}");
    assert!(
        table
            .lines()
            .any(|l| l.starts_with("ideal ") && l.contains("completed")),
        "{table}"
    );
}

#[test]
fn a_seed_on_the_command_line_replaces_the_scenarios_and_only_the_noise_changes() {
    let scenario = "scenarios/user_contour_example.toml";
    let trace = |seed: Option<&str>, test: &str| {
        let dir = scratch(test);
        let mut args = vec!["run", scenario, "--no-rrd", "--out", dir.to_str().unwrap()];
        if let Some(seed) = seed {
            args.extend(["--seed", seed]);
        }
        let output = scorbot(&args);
        assert_eq!(output.status.code(), Some(0), "{output:?}");
        let text = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
        (text, metrics(&dir))
    };
    let (default, default_metrics) = trace(None, "seed_default");
    let (zero, zero_metrics) = trace(Some("0"), "seed_zero");
    let (other, other_metrics) = trace(Some("12345"), "seed_other");
    assert_eq!(
        default_metrics["seed"], 0,
        "the example's seed is the default, 0"
    );
    assert_eq!(
        zero, default,
        "--seed 0 is the scenario's own seed: the same trace"
    );
    assert_eq!(zero_metrics["seed"], 0);
    assert_eq!(other_metrics["seed"], 12345);
    assert_ne!(other, default, "another seed draws other sensor noise");
    assert_eq!(other_metrics["completed"], true);
}

/// Fig. 9–13 window Fig. 8's run: shared replays run it once and hand the same runs to each,
/// and a scenario that simulates something else gets its own.
#[test]
fn scenarios_that_window_one_run_share_its_replay() {
    use scorbot_sim::replay::SharedReplays;
    use scorbot_sim::scenario::{PlantKind, Scenario};
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    // On the ideal plant and cut short, alike: they still differ only in their report.
    let load = |name: &str, seed_offset: u64| {
        let path = root.join(name);
        let mut spec = Scenario::load(&path).unwrap().spec;
        spec.plant.kind = PlantKind::Ideal;
        spec.run.max_duration_s = 5.0;
        spec.seed += seed_offset;
        Scenario::from_spec(&path, spec).unwrap()
    };
    let shared = SharedReplays::default();
    let a = shared.replay(&load("fig08_path.toml", 0)).unwrap();
    let b = shared.replay(&load("fig10_point_b.toml", 0)).unwrap();
    assert!(std::sync::Arc::ptr_eq(&a, &b), "one replay for both");
    let c = shared.replay(&load("fig08_path.toml", 1)).unwrap();
    assert!(
        !std::sync::Arc::ptr_eq(&a, &c),
        "another seed is another simulation"
    );
}

/// A contour typed with a line 0.4 µm too long closes by itself, and `run` says what it
/// changed in one line before the summary.
#[test]
fn run_reports_how_a_typed_contour_was_closed() {
    let dir = scratch("typed_contour");
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/user_contour_example.toml"),
    )
    .unwrap()
    .replace("{ line_mm = 80.0 }", "{ line_mm = 80.0004 }")
    .replace("[run]", "[plant]\nkind = \"ideal\"\n\n[run]");
    let file = dir.join("typed.toml");
    std::fs::write(&file, text).unwrap();
    let output = run_without_recording(&file, dir.join("out"));
    assert_eq!(output.status.code(), Some(0), "{output:?}");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let note = stdout
        .lines()
        .find(|line| line.starts_with("note: "))
        .unwrap_or_else(|| panic!("no note: {stdout}"));
    // 80.0004 mm along +x: the last line along x (segments[8], 15 mm along −x) takes the
    // 0.4 µm back.
    assert!(
        note.ends_with(
            "workpiece.segments end 0.4000 µm from the start; closed by segments[8].line_mm +0.4000 µm"
        ),
        "{note}"
    );
}
