//! The `scorbot-sim` binary: commands, outputs and exit codes (0 success, 1 run failed);
//! bad input (exit 2) has its own catalogue in `bad_input.rs`.

use std::process::Output;

use scorbot_sim::controller::{FuzzySets, FuzzyStepLaw};

mod common;
use common::{run_without_recording, scorbot, scorbot_in, scratch};

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Writes `text` as a scenario file and runs `run` on it.
fn run_text(test: &str, text: &str) -> (Output, String) {
    let dir = scratch(test);
    let path = dir.join("scenario.toml");
    std::fs::write(&path, text).unwrap();
    let output = run_without_recording(&path, dir.join("out"));
    (output, path.to_str().unwrap().to_owned())
}

const MINIMAL: &str =
    "name = \"t\"\n[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [420.0, -60.0]\n";

#[test]
fn run_replays_fig08_closes_the_loop_and_writes_every_output() {
    let dir = scratch("fig08").join("out");
    let output = scorbot(&[
        "run",
        "scenarios/fig08_path.toml",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let out = stdout(&output);
    assert_eq!(output.status.code(), Some(0), "{out}{}", stderr(&output));
    assert!(out.contains("completed at t ="), "{out}");
    for feature in ["A", "B", "C", "D", "E"] {
        assert!(out.contains(&format!("feature {feature} ")), "{out}");
    }
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "force.png",
            "metrics.json",
            "path.png",
            "recording.rrd",
            "trace.csv"
        ],
        "every output, and no temporary file left"
    );
}

/// A reader that stops reading (`scorbot-sim run … | head -1`) ends the printing, not the run:
/// no panic, the run's own exit code, every output written.
#[test]
fn a_closed_stdout_ends_the_printing_and_nothing_else() {
    let dir = scratch("closed_stdout").join("out");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_scorbot-sim"))
        .args(["run", "scenarios/fig07_fuzzy_vs_constant.toml", "--no-rrd"])
        .arg("--out")
        .arg(&dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let output = child.wait_with_output().unwrap();
    let err = stderr(&output);
    assert_eq!(output.status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for name in ["trace.csv", "metrics.json", "force.png", "path.png"] {
        assert!(dir.join(name).is_file(), "{name}");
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

/// A scenario written in the user's own folder and run from there: the default arm is the
/// one the binary ships, and a relative `plant.urdf` is the scenario folder's, whatever the
/// working directory.
#[test]
fn a_scenario_written_anywhere_finds_its_urdf() {
    let short = "[controller.loop_closure]\nmax_travel_mm = 5.0\n[run]\nmax_duration_s = 5.0\n";
    let home = scratch("anywhere");
    std::fs::write(home.join("mine.toml"), format!("{MINIMAL}{short}")).unwrap();
    let output = scorbot_in(&home, &["run", "mine.toml", "--no-rrd", "--out", "out"]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    assert!(home.join("out/metrics.json").is_file());

    let arm = home.join("arm");
    std::fs::create_dir_all(&arm).unwrap();
    std::fs::copy(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scorbot_er7.urdf"),
        arm.join("my_arm.urdf"),
    )
    .unwrap();
    let parts = home.join("parts");
    std::fs::create_dir_all(&parts).unwrap();
    let text = format!("{MINIMAL}{short}[plant]\nurdf = \"../arm/my_arm.urdf\"\n");
    std::fs::write(parts.join("relative.toml"), text).unwrap();
    // Run from a third folder: the URDF is found next to the scenario, not the cwd.
    let elsewhere = scratch("anywhere_cwd");
    let scenario = parts.join("relative.toml");
    let out = elsewhere.join("out");
    let output = scorbot_in(
        &elsewhere,
        &[
            "run",
            scenario.to_str().unwrap(),
            "--no-rrd",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
}
