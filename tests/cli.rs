//! The `scorbot-sim` binary: commands, outputs and exit codes (0 success, 1 run failed,
//! 2 bad input), with bad input reported on one line naming the file and the key or line.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use scorbot_sim::controller::{FuzzySets, FuzzyStepLaw};

fn scorbot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_scorbot-sim"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs")
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// A scratch directory for one test, emptied first.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes `text` as a scenario file and runs `run` on it.
fn run_text(test: &str, text: &str) -> (Output, String) {
    let path = scratch(test).join("scenario.toml");
    std::fs::write(&path, text).unwrap();
    let path = path.to_str().unwrap().to_owned();
    (scorbot(&["run", &path]), path)
}

fn assert_bad_input(output: &Output, file: &str, needle: &str) {
    let err = stderr(output);
    assert_eq!(output.status.code(), Some(2), "stderr: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "one line expected: {err}"
    );
    assert!(err.contains(file), "names the file: {err}");
    assert!(err.contains(needle), "names {needle:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

const MINIMAL: &str =
    "name = \"t\"\n[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [420.0, -60.0]\n";

#[test]
fn run_replays_fig08_and_closes_the_loop() {
    let output = scorbot(&["run", "scenarios/fig08_path.toml"]);
    let out = stdout(&output);
    assert_eq!(output.status.code(), Some(0), "{out}{}", stderr(&output));
    assert!(out.contains("completed at t ="), "{out}");
    for feature in ["A", "B", "C", "D", "E"] {
        assert!(out.contains(&format!("feature {feature} ")), "{out}");
    }
}

#[test]
fn a_run_that_misses_its_goal_exits_with_1() {
    // Two simulated seconds are far too few to go round the pocket.
    let text = format!("{MINIMAL}[run]\nmax_duration_s = 2.0\n");
    let (output, _) = run_text("time_limit", &text);
    assert_eq!(output.status.code(), Some(1), "{}", stdout(&output));
    assert!(
        stdout(&output).contains("NOT completed: time limit"),
        "{}",
        stdout(&output)
    );
}

#[test]
fn controller_curve_csv_is_the_step_law() {
    let output = scorbot(&["controller-curve", "--format", "csv"]);
    assert_eq!(output.status.code(), Some(0));
    let text = stdout(&output);
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("error_n,step_m"));
    let law = FuzzyStepLaw::new(FuzzySets::default()).unwrap();
    let rows: Vec<(f64, f64)> = lines
        .map(|l| {
            let (e, d) = l.split_once(',').unwrap();
            (e.parse().unwrap(), d.parse().unwrap())
        })
        .collect();
    assert!(rows.len() > 4000, "{} rows", rows.len());
    assert!(
        rows.windows(2).all(|w| w[0].0 < w[1].0),
        "sorted, no duplicates"
    );
    for &(e, step) in &rows {
        assert_eq!(step, law.step_m(e), "at e = {e}");
    }
    // Every breakpoint of the error sets is on the grid.
    for set in &law.sets().error_sets_n {
        for x in set.breakpoints_x() {
            assert!(rows.iter().any(|&(e, _)| e == x), "breakpoint {x} missing");
        }
    }
}

#[test]
fn controller_curve_json_has_sets_rules_and_curve() {
    let output = scorbot(&["controller-curve", "--format", "json"]);
    assert_eq!(output.status.code(), Some(0));
    let doc: serde_json::Value = serde_json::from_str(&stdout(&output)).unwrap();
    assert_eq!(doc["rules"]["NB"], "B");
    assert_eq!(doc["rules"]["ZO"], "S");
    assert_eq!(doc["rules"]["PM"], "M");
    let zo = doc["error_sets"]["ZO"].as_array().unwrap();
    let zo: Vec<[f64; 2]> = zo
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect();
    assert_eq!(zo, vec![[-0.3, 0.0], [0.0, 1.0], [0.3, 0.0]]);
    assert_eq!(doc["step_sets"].as_object().unwrap().len(), 3);
    assert!(doc["curve"].as_array().unwrap().len() > 4000);
}

#[test]
fn controller_curve_follows_the_scenarios_law() {
    let text = format!("{MINIMAL}[controller]\nlaw = \"constant\"\nconstant_step_mm = 0.05\n");
    let path = scratch("curve_constant").join("s.toml");
    std::fs::write(&path, text).unwrap();
    let output = scorbot(&["controller-curve", "--scenario", path.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    for line in stdout(&output).lines().skip(1) {
        let (e, d) = line.split_once(',').unwrap();
        let (e, d): (f64, f64) = (e.parse().unwrap(), d.parse().unwrap());
        let expected = if e == 0.0 { 0.0 } else { 0.05e-3 * e.signum() };
        assert_eq!(d, expected, "at e = {e}");
    }
}

#[test]
fn a_missing_scenario_file_is_bad_input() {
    let output = scorbot(&["run", "scenarios/no_such_file.toml"]);
    assert_bad_input(&output, "scenarios/no_such_file.toml", "cannot read");
}

#[test]
fn malformed_toml_names_the_line() {
    let (output, path) = run_text("malformed", "name = \"t\"\n[workpiece\n");
    assert_bad_input(&output, &path, ":2:");
}

#[test]
fn an_unknown_key_is_named() {
    let text = format!("{MINIMAL}[controller]\nsetpoint_n = 5.0\n");
    let (output, path) = run_text("unknown_key", &text);
    assert_bad_input(&output, &path, "setpoint_n");
}

#[test]
fn a_bad_controller_value_names_its_key() {
    let text = format!("{MINIMAL}[controller.feed]\nmax_speed_mm_s = -3.0\n");
    let (output, path) = run_text("bad_feed", &text);
    assert_bad_input(&output, &path, "controller.feed.max_speed_mm_s");
    let text = format!("{MINIMAL}[controller.fuzzy]\nzo_n = [0.3, 0.0, 0.0, -0.3]\n");
    let (output, path) = run_text("bad_set", &text);
    assert_bad_input(&output, &path, "controller.fuzzy.zo_n");
}

#[test]
fn a_concave_arc_tighter_than_the_tool_names_the_segment() {
    let text = "name = \"t\"\n[workpiece]\norigin_mm = [400.0, 0.0]\nstart_mm = [0.0, 0.0]\nsegments = [\n  { line_mm = 50.0 },\n  { arc_radius_mm = 4.0, sweep_deg = 180.0 },\n  { line_mm = 50.0 },\n  { arc_radius_mm = 4.0, sweep_deg = 180.0 },\n]\n[run]\nstart_mm = [25.0, 4.0]\n";
    let (output, path) = run_text("tight_arc", text);
    assert_bad_input(&output, &path, "workpiece.segments[1].arc_radius_mm");
    assert!(
        stderr(&output).contains("use at least 5 mm"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn a_tool_running_above_the_wall_is_bad_input() {
    let text = format!("{MINIMAL}[tool]\ncentre_height_mm = 25.0\n");
    let (output, path) = run_text("tool_height", &text);
    assert_bad_input(&output, &path, "tool.centre_height_mm");
}

#[test]
fn a_start_outside_the_pocket_is_bad_input() {
    let text = format!("{MINIMAL}[run]\nstart_mm = [100.0, 80.0]\n");
    let (output, path) = run_text("start_outside", &text);
    assert_bad_input(&output, &path, "run.start_mm");
}
