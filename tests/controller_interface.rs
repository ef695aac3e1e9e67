//! The open controller interface end to end: a user's controller written outside the crates
//! (`examples/pi_controller.rs`) closes Fig. 8 on the rapier world through the same runner
//! and outputs; a deliberately faulty one (`examples/faulty_controller.rs`) ends each run with
//! a one-line reason, exit 1 and its outputs written; `score` gives every scenario's own
//! trace back its metrics exactly, and refuses a bad trace in one line naming the line and
//! the column.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use nalgebra::Vector3;
use scorbot_sim::controller::CartesianCommand;
use scorbot_sim::runner::{MAX_TOOL_SPEED_M_S, check_command};
use scorbot_sim::trace::csv::{COLUMNS, LINK_COLUMNS};
use serde_json::Value;

mod common;
use common::{
    FIG08_OUTPUTS, file_names, ideal_fig08_sweep, run_without_recording, scorbot, scratch,
};

/// The root of the repository.
fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The example program `name`, built by `cargo test` beside the crate's binary.
fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_scorbot-sim"))
        .parent()
        .unwrap()
        .join("examples")
        .join(name)
}

fn text(output: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}

fn metrics(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap()
}

/// What describes the simulation's cost rather than the run: the only keys a scored trace
/// leaves out.
const COST_KEYS: [&str; 3] = ["wall_time_s", "physics_steps", "real_time_factor"];

fn without_cost(value: &Value) -> Value {
    match value {
        Value::Object(map) => Value::Object(
            map.iter()
                .filter(|(key, _)| !COST_KEYS.contains(&key.as_str()))
                .map(|(key, value)| (key.clone(), without_cost(value)))
                .collect(),
        ),
        Value::Array(items) => Value::Array(items.iter().map(without_cost).collect()),
        other => other.clone(),
    }
}

/// [`run_to`], which must complete.
fn run_completed(scenario: &Path, out: &Path) {
    let run = run_without_recording(scenario, out);
    assert_eq!(run.status.code(), Some(0), "{}", text(&run));
}

fn score(trace: &Path, scenario: &Path, out: &Path) -> Output {
    scorbot(&[
        "score",
        trace.to_str().unwrap(),
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-rrd",
    ])
}

#[test]
fn score_gives_every_scenario_its_own_metrics_exactly() {
    let dir = scratch("every_scenario");
    let mut scenarios: Vec<PathBuf> = std::fs::read_dir(root().join("scenarios"))
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .collect();
    scenarios.sort();
    assert!(scenarios.len() >= 10, "{scenarios:?}");
    for scenario in &scenarios {
        let name = scenario.file_stem().unwrap().to_str().unwrap();
        let ran = dir.join(name).join("run");
        let scored = dir.join(name).join("score");
        let run = run_without_recording(scenario, &ran);
        let again = score(&ran.join("trace.csv"), scenario, &scored);
        assert_eq!(
            again.status.code(),
            run.status.code(),
            "{name}: {}",
            text(&again)
        );
        let (ran_metrics, scored_metrics) = (metrics(&ran), metrics(&scored));
        assert_eq!(
            without_cost(&ran_metrics),
            scored_metrics,
            "{name}: the scored metrics are the run's"
        );
        for key in COST_KEYS {
            assert!(ran_metrics.get(key).is_some(), "{name}: run reports {key}");
            assert!(
                scored_metrics.get(key).is_none(),
                "{name}: a trace says no {key}"
            );
        }
        // Every number read back is the one written: the trace is rewritten byte for byte.
        assert_eq!(
            std::fs::read(ran.join("trace.csv")).unwrap(),
            std::fs::read(scored.join("trace.csv")).unwrap(),
            "{name}: trace.csv round-trips"
        );
        assert_eq!(
            file_names(&ran),
            file_names(&scored),
            "{name}: the same figures"
        );
    }
}

/// What a real arm's driver can record: time, phase, tool centre, in-plane force.
const MEASURED: [&str; 6] = [
    "time_s",
    "phase",
    "tool_x_m",
    "tool_y_m",
    "force_x_n",
    "force_y_n",
];

/// `trace` with only the columns named in `keep`, in that order.
fn project(trace: &str, keep: &[&str]) -> String {
    let mut reader = csv::Reader::from_reader(trace.as_bytes());
    let header = reader.headers().unwrap().clone();
    let index: Vec<usize> = keep
        .iter()
        .map(|k| header.iter().position(|h| h == *k).unwrap())
        .collect();
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.write_record(keep).unwrap();
    for record in reader.records() {
        let record = record.unwrap();
        writer
            .write_record(index.iter().map(|&i| &record[i]))
            .unwrap();
    }
    String::from_utf8(writer.into_inner().unwrap()).unwrap()
}

#[test]
fn a_trace_of_only_the_required_columns_scores_without_the_ground_truth() {
    // What a real arm's driver can record (MEASURED) and how the run ended. On Fig. 8 (no
    // friction compensation) the controlled force is |F| and the normal is the force's
    // direction, which are the defaults, so every figure but the ground truth's is the run's.
    let dir = scratch("required_only");
    let scenario = root().join("scenarios/fig08_path.toml");
    let ran = dir.join("run");
    run_completed(&scenario, &ran);
    let full = std::fs::read_to_string(ran.join("trace.csv")).unwrap();
    let minimal = dir.join("minimal.csv");
    std::fs::write(
        &minimal,
        project(&full, &[MEASURED.as_slice(), &["end"]].concat()),
    )
    .unwrap();
    let scored = dir.join("score");
    let output = score(&minimal, &scenario, &scored);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output));
    let (expected, got) = (without_cost(&metrics(&ran)), metrics(&scored));
    for (key, value) in expected.as_object().unwrap() {
        match key.as_str() {
            // The one run of a trace without a `law` column is named `trace`.
            "controller" => assert_eq!(got[key], "trace"),
            "normal" | "true_force" => assert_eq!(got[key], Value::Null, "{key}"),
            "controllers" => assert_eq!(got[key].as_array().unwrap().len(), 1),
            _ => assert_eq!(&got[key], value, "{key}"),
        }
    }
}

/// Runs fig08's trace through `edit` and scores the result; returns the outcome and the
/// output folder.
fn score_edited(name: &str, edit: impl FnOnce(String) -> String) -> (Output, PathBuf) {
    let dir = scratch(name);
    let scenario = root().join("scenarios/fig08_path.toml");
    let ran = dir.join("run");
    run_completed(&scenario, &ran);
    let trace = dir.join("edited.csv");
    std::fs::write(
        &trace,
        edit(std::fs::read_to_string(ran.join("trace.csv")).unwrap()),
    )
    .unwrap();
    let out = dir.join("score");
    (score(&trace, &scenario, &out), out)
}

/// Asserts a bad trace was refused: exit 2, one line on stderr holding every one of `words`,
/// no panic, nothing written.
fn assert_refused(output: &Output, out: &Path, words: &[&str]) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{}", text(output));
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(!stderr.contains("panic"), "{stderr}");
    for word in words {
        assert!(stderr.contains(word), "`{word}` in: {stderr}");
    }
    assert!(!out.exists(), "nothing written for a refused trace");
}

#[test]
fn a_bad_trace_is_one_line_naming_the_line_and_the_column() {
    let (output, out) = score_edited("missing_column", |t| t.replacen("force_x_n,", "x,", 1));
    assert_refused(&output, &out, &["edited.csv", "column x"]);

    let (output, out) = score_edited("missing_required", |t| {
        project(
            &t,
            &["time_s", "phase", "tool_x_m", "tool_y_m", "force_y_n"],
        )
    });
    assert_refused(&output, &out, &["edited.csv", "no column force_x_n"]);

    let (output, out) = score_edited("wrong_unit", |t| t.replacen("tool_x_m,", "tool_x_mm,", 1));
    assert_refused(&output, &out, &["column tool_x_mm", "takes tool_x_m"]);

    let (output, out) = score_edited("time_back", |t| {
        let mut lines: Vec<String> = t.lines().map(str::to_owned).collect();
        // The file's lines 11 and 12 (the header is line 1): line 12 goes back in time.
        lines.swap(10, 11);
        lines.join("\n") + "\n"
    });
    assert_refused(
        &output,
        &out,
        &["line 12", "column time_s", "does not increase"],
    );

    let (output, out) = score_edited("not_a_number", |t| {
        let mut lines: Vec<String> = t.lines().map(str::to_owned).collect();
        let mut cells: Vec<&str> = lines[5].split(',').collect();
        assert_eq!(cells[1], "fuzzy", "an approach row, no quoted cell");
        cells[6] = "x1";
        lines[5] = cells.join(",");
        lines.join("\n") + "\n"
    });
    assert_refused(
        &output,
        &out,
        &["line 6", "column tool_x_m", "not a number"],
    );

    let (output, out) = score_edited("ragged", |t| t + "1,2,3\n");
    let fields = format!("fields where the header has {}", COLUMNS.len());
    assert_refused(&output, &out, &[fields.as_str()]);

    let (output, out) = score_edited("empty", |_| String::new());
    assert_refused(&output, &out, &["empty"]);

    let (output, out) = score_edited("header_only", |t| {
        t.lines().next().unwrap().to_owned() + "\n"
    });
    assert_refused(&output, &out, &["no rows"]);
}

#[test]
fn a_trace_of_another_scenario_is_refused() {
    let fig07 = root().join("scenarios/fig07_fuzzy_vs_constant.toml");
    let dir = scratch("another_scenario");
    let ran = dir.join("run");
    run_completed(&root().join("scenarios/fig08_path.toml"), &ran);
    // By its name.
    let out = dir.join("by_name");
    let output = score(&ran.join("trace.csv"), &fig07, &out);
    assert_refused(&output, &out, &["column scenario", "fig08_path", "fig07"]);
    // By its geometry, when the trace does not say: Fig. 8's tool goes where Fig. 7's part
    // is solid.
    let full = std::fs::read_to_string(ran.join("trace.csv")).unwrap();
    let anonymous = dir.join("anonymous.csv");
    std::fs::write(&anonymous, project(&full, &MEASURED)).unwrap();
    let out = dir.join("by_geometry");
    let output = score(&anonymous, &fig07, &out);
    assert_refused(&output, &out, &["outside the wall", "another scenario"]);
}

#[test]
fn score_refuses_to_overwrite_the_trace_it_scores() {
    let dir = scratch("overwrite");
    let scenario = root().join("scenarios/fig08_path.toml");
    run_completed(&scenario, &dir);
    let before = std::fs::read(dir.join("trace.csv")).unwrap();
    let output = score(&dir.join("trace.csv"), &scenario, &dir);
    assert_eq!(output.status.code(), Some(2), "{}", text(&output));
    assert!(String::from_utf8_lossy(&output.stderr).contains("would overwrite"));
    assert_eq!(std::fs::read(dir.join("trace.csv")).unwrap(), before);
}

#[test]
fn a_users_pi_controller_closes_fig08_on_the_rapier_world() {
    let dir = scratch("pi");
    let scenario = root().join("scenarios/fig08_path.toml");
    let output = Command::new(example("pi_controller"))
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ])
        .current_dir(root())
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(0), "{}", text(&output));
    // The same outputs as `run`, the recording included.
    for file in FIG08_OUTPUTS {
        assert!(dir.join(file).is_file(), "{file}");
    }
    let m = metrics(&dir);
    assert_eq!(m["controller"], "pi");
    assert_eq!(m["completed"], true, "{m}");
    // Closing the loop means coming back to where the contact first settled: the whole
    // perimeter of Fig. 8's part (its tool-centre path is about 370 mm) at 10 mm/s.
    let sim_time_s = m["sim_time_s"].as_f64().unwrap();
    assert!((37.0..60.0).contains(&sim_time_s), "{sim_time_s} s");
    // A PI force loop holds the set point within a count or two of the sensor (0.098 N),
    // and the rig's radius compensation rebuilds its path as well as the paper's law's.
    assert!(m["force"]["rms_error_n"].as_f64().unwrap() < 0.1, "{m}");
    assert_eq!(m["contact_loss"]["count"], 0);
    assert!(
        m["path"]["max_error_away_from_sharp_corners_mm"]
            .as_f64()
            .unwrap()
            < 0.05,
        "{m}"
    );
    // Scored by the same code as the paper's controller: its trace scores to its metrics.
    let scored = dir.join("scored");
    let output = score(&dir.join("trace.csv"), &scenario, &scored);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output));
    assert_eq!(without_cost(&m), metrics(&scored));
}

/// Runs the faulty controller with `fault` on a copy of Fig. 8 limited to `max_duration_s`.
fn faulty(fault: &str, max_duration_s: f64) -> (Output, PathBuf) {
    let dir = scratch(&format!("faulty_{fault}"));
    let scenario = dir.join("fig08_short.toml");
    std::fs::write(
        &scenario,
        std::fs::read_to_string(root().join("scenarios/fig08_path.toml"))
            .unwrap()
            .replace(
                "max_duration_s = 300.0",
                &format!("max_duration_s = {max_duration_s:?}"),
            ),
    )
    .unwrap();
    let out = dir.join("out");
    let output = Command::new(example("faulty_controller"))
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .env("FAULT", fault)
        .current_dir(root())
        .output()
        .unwrap();
    (output, out)
}

#[test]
fn a_faulty_controller_ends_its_run_with_a_reason_and_its_outputs() {
    for (fault, max_duration_s, reason) in [
        (
            "nan",
            300.0,
            "controller: its command at t = 0.500 s is not finite",
        ),
        (
            "fast",
            300.0,
            "controller: its command at t = 0.500 s moves the tool at 2000.0 mm/s, faster than the rig's limit of 1000 mm/s",
        ),
        (
            "panic",
            300.0,
            "controller: panicked at t = 0.500 s: the faulty controller panics, as asked",
        ),
        ("never", 2.0, "time limit of 2 s reached"),
    ] {
        let (output, out) = faulty(fault, max_duration_s);
        assert_eq!(output.status.code(), Some(1), "{fault}: {}", text(&output));
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(stderr.lines().count() <= 1, "{fault}: {stderr}");
        let m = metrics(&out);
        assert_eq!(m["completed"], false, "{fault}");
        let stop_reason = m["stop_reason"].as_str().unwrap();
        assert!(stop_reason.starts_with(reason), "{fault}: {stop_reason}");
        // Nothing lost: every period up to the fault is in the trace, its end stated.
        for file in FIG08_OUTPUTS {
            assert!(out.join(file).is_file(), "{fault}: {file}");
        }
        let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
        let last_time_s: f64 = trace
            .lines()
            .last()
            .unwrap()
            .split(',')
            .nth(2)
            .unwrap()
            .parse()
            .unwrap();
        // The fault comes at the first period from 0.5 s; a run that never finishes is cut
        // at its time limit.
        let (from, to) = if fault == "never" {
            (1.98, 2.0)
        } else {
            (0.48, 0.5)
        };
        assert!(
            (from..to).contains(&last_time_s),
            "{fault}: last row at {last_time_s} s"
        );
        assert!(
            trace
                .lines()
                .last()
                .unwrap()
                .contains(&format!("not completed: {stop_reason}")),
            "{fault}"
        );
    }
}

#[test]
fn the_rig_refuses_commands_it_cannot_apply() {
    let period = 0.01;
    let at = |speed_m_s: f64| CartesianCommand {
        displacement_t: Vector3::new(0.6, 0.8, 0.0) * speed_m_s * period,
        duration_s: period,
    };
    assert_eq!(
        check_command(&at(MAX_TOOL_SPEED_M_S * 0.999), period),
        Ok(())
    );
    assert!(check_command(&at(MAX_TOOL_SPEED_M_S * 1.001), period).is_err());
    assert!(check_command(&CartesianCommand::hold(period), period).is_ok());
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut command = CartesianCommand::hold(period);
        command.displacement_t.z = bad;
        assert!(check_command(&command, period).is_err(), "{bad}");
        assert!(
            check_command(&CartesianCommand::hold(bad), period).is_err(),
            "{bad}"
        );
    }
    for duration in [0.0, -period, period * 2.0, period * (1.0 + 1e-6)] {
        let error = check_command(&CartesianCommand::hold(duration), period).unwrap_err();
        assert!(
            error.contains("must span the controller's period"),
            "{error}"
        );
    }
    assert!(check_command(&CartesianCommand::hold(period * (1.0 + 1e-12)), period).is_ok());
}

#[test]
fn the_trace_format_page_lists_every_column_as_the_code_reads_it() {
    let page = std::fs::read_to_string(root().join("docs/trace-format.md")).unwrap();
    let documented: Vec<(String, String, String)> = page
        .lines()
        .filter_map(|line| {
            let cells: Vec<&str> = line.strip_prefix("| `")?.splitn(3, " | ").collect();
            let [name, role, meaning] = cells[..] else {
                return None;
            };
            Some((
                name.trim_end_matches('`').to_owned(),
                role.to_owned(),
                meaning.trim_end_matches(" |").to_owned(),
            ))
        })
        .collect();
    let code: Vec<(String, String, String)> = COLUMNS
        .iter()
        .chain(&LINK_COLUMNS)
        .map(|c| {
            (
                c.name.to_owned(),
                c.role.name().to_owned(),
                c.meaning.to_owned(),
            )
        })
        .collect();
    assert_eq!(documented, code);
}

#[test]
fn a_trace_without_phases_scores_as_the_paper_law_ran() {
    // What a driver that never sees the controller's phase records: the rig infers it with
    // the paper's contact rule, which is the paper's law's own phase, row for row.
    for name in [
        "fig07_fuzzy_vs_constant",
        "fig08_path",
        "user_contour_example",
    ] {
        let dir = scratch(&format!("no_phase_{name}"));
        let scenario = root().join(format!("scenarios/{name}.toml"));
        let ran = dir.join("run");
        run_completed(&scenario, &ran);
        let full = std::fs::read_to_string(ran.join("trace.csv")).unwrap();
        let kept: Vec<&str> = COLUMNS
            .iter()
            .map(|c| c.name)
            .filter(|&c| c != "phase")
            .collect();
        let phaseless = dir.join("phaseless.csv");
        std::fs::write(&phaseless, project(&full, &kept)).unwrap();
        let scored = dir.join("score");
        let output = score(&phaseless, &scenario, &scored);
        assert_eq!(output.status.code(), Some(0), "{name}: {}", text(&output));
        assert_eq!(without_cost(&metrics(&ran)), metrics(&scored), "{name}");
    }
}

#[test]
fn a_sweep_counts_a_panicking_controller_as_could_not_run_and_carries_on() {
    let dir = scratch("sweep_panic");
    ideal_fig08_sweep(&dir, "panics", 3, 1);
    let faulty = |args: &[&str]| {
        Command::new(example("faulty_controller"))
            .args(args)
            .env("FAULT", "panic")
            .current_dir(&dir)
            .output()
            .unwrap()
    };
    let plan = faulty(&["sweep", "plan", "panics.toml", "--out", "planned"]);
    assert_eq!(plan.status.code(), Some(0), "{}", text(&plan));
    // The job files launch the user's program, so a cluster sweep runs the user's law.
    let sbatch = std::fs::read_to_string(dir.join("planned/slurm.sbatch")).unwrap();
    assert!(sbatch.contains("faulty_controller"), "{sbatch}");
    let run = faulty(&["sweep", "run", "planned", "--jobs", "2"]);
    assert_eq!(run.status.code(), Some(1), "{}", text(&run));
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        stdout.contains("done 0 (passed 0, did not pass 0), could not run 3, missing 0"),
        "{stdout}"
    );
    for index in 0..3 {
        let result: Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("planned/results/{index}.json"))).unwrap(),
        )
        .unwrap();
        let error = result["error"].as_str().unwrap_or_default();
        assert!(
            error.contains("panicked at t = 0.500 s: the faulty controller panics"),
            "{result}"
        );
        assert_eq!(result["pass"], false);
    }
}

/// `scenarios/fig08_path.toml` with `[plant] tool_position = "probe"`, written into `dir`.
fn fig08_measuring_the_probe(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/fig08_path.toml")).unwrap();
    let text = text.replace("[plant]\n", "[plant]\ntool_position = \"probe\"\n");
    let path = dir.join("fig08_probe.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// A trace whose positions are the probe's own (another simulator's, a cell that tracks the
/// probe): fig08's run with its tool columns replaced by the true probe centre. Scored on a
/// scenario that says so, radius compensation takes no compliance out and the wall is
/// rebuilt as well as from the run itself (path RMS within 0.01 mm); scored as if they were
/// the encoders', the flexure's F/k is taken out once too many: the wall comes out F_set/k
/// = 1.079 mm off.
#[test]
fn a_trace_of_the_probes_own_positions_is_scored_with_no_compliance_to_take_out() {
    let dir = scratch("probe_positions");
    let scenario = root().join("scenarios/fig08_path.toml");
    let ran = dir.join("run");
    run_completed(&scenario, &ran);
    let full = std::fs::read_to_string(ran.join("trace.csv")).unwrap();
    let columns = [
        "time_s",
        "phase",
        "probe_x_m",
        "probe_y_m",
        "force_x_n",
        "force_y_n",
        "end",
    ];
    let probe_trace =
        project(&full, &columns).replacen("probe_x_m,probe_y_m", "tool_x_m,tool_y_m", 1);
    let trace = dir.join("probe.csv");
    std::fs::write(&trace, probe_trace).unwrap();
    let path_rms_mm = |scenario: &Path, out: &str| {
        let output = score(&trace, scenario, &dir.join(out));
        assert_eq!(output.status.code(), Some(0), "{}", text(&output));
        metrics(&dir.join(out))["path"]["rms_error_mm"]
            .as_f64()
            .unwrap()
    };
    let as_probe = path_rms_mm(&fig08_measuring_the_probe(&dir), "as_probe");
    assert!(as_probe < 0.01, "path RMS {as_probe} mm");
    let as_encoders = path_rms_mm(&scenario, "as_encoders");
    let setpoint_over_k_mm = 0.55 * 9.806_65 / 5.0;
    assert!(
        (as_encoders - setpoint_over_k_mm).abs() < 0.05,
        "path RMS {as_encoders} mm, F_set/k {setpoint_over_k_mm} mm"
    );
}

/// On the rapier world, `tool_position = "probe"` makes every read's tool centre the
/// probe's true centre (the trace's ground-truth columns, to the bit), and the loop still
/// closes.
#[test]
fn the_rig_reports_the_probes_own_position_when_told_to() {
    let dir = scratch("probe_rig");
    let ran = dir.join("run");
    run_completed(&fig08_measuring_the_probe(&dir), &ran);
    let trace = std::fs::read_to_string(ran.join("trace.csv")).unwrap();
    let mut reader = csv::Reader::from_reader(trace.as_bytes());
    let header = reader.headers().unwrap().clone();
    let column = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (tool_x, tool_y, probe_x, probe_y) = (
        column("tool_x_m"),
        column("tool_y_m"),
        column("probe_x_m"),
        column("probe_y_m"),
    );
    let mut rows = 0;
    for record in reader.records() {
        let record = record.unwrap();
        assert_eq!(record[tool_x], record[probe_x]);
        assert_eq!(record[tool_y], record[probe_y]);
        rows += 1;
    }
    assert!(rows > 3000, "{rows} rows");
}

/// The trace states what was asked of the arm: on the ideal plant, whose mount moves exactly
/// as commanded, every row's `command_*` is the next row's tool centre less its own (to
/// rounding); a trace that gives one command cell of a row but not the others is refused,
/// naming the line and the missing column.
#[test]
fn the_trace_states_each_periods_command() {
    let dir = scratch("commands");
    let text = std::fs::read_to_string(root().join("scenarios/fig08_path.toml")).unwrap();
    let scenario = dir.join("fig08_ideal.toml");
    std::fs::write(
        &scenario,
        text.replace("kind = \"rapier\"", "kind = \"ideal\""),
    )
    .unwrap();
    let ran = dir.join("run");
    run_completed(&scenario, &ran);
    let trace = std::fs::read_to_string(ran.join("trace.csv")).unwrap();
    let mut reader = csv::Reader::from_reader(trace.as_bytes());
    let header = reader.headers().unwrap().clone();
    let column = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<[f64; 4]> = reader
        .records()
        .map(|record| {
            let record = record.unwrap();
            ["tool_x_m", "tool_y_m", "command_x_m", "command_y_m"]
                .map(|name| record[column(name)].parse().unwrap())
        })
        .collect();
    assert!(rows.len() > 3000);
    for pair in rows.windows(2) {
        let ([x, y, dx, dy], [next_x, next_y, _, _]) = (pair[0], pair[1]);
        assert!((next_x - x - dx).abs() < 1e-15 && (next_y - y - dy).abs() < 1e-15);
    }
    let moved = rows.iter().filter(|r| r[2] != 0.0 || r[3] != 0.0).count();
    assert!(moved > 3000, "{moved} rows command a motion");
    // One command cell left empty on one row.
    let (output, out) = score_edited("half_a_command", |trace| {
        let mut lines: Vec<String> = trace.lines().map(str::to_owned).collect();
        let header: Vec<&str> = lines[0].split(',').collect();
        let y = header.iter().position(|h| *h == "command_y_m").unwrap();
        let mut cells: Vec<String> = lines[5].split(',').map(str::to_owned).collect();
        cells[y].clear();
        lines[5] = cells.join(",");
        lines.join("\n") + "\n"
    });
    assert_refused(
        &output,
        &out,
        &[
            "line 6",
            "command_y_m",
            "is empty while command_x_m is given",
        ],
    );
}
