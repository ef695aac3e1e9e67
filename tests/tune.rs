//! `scorbot-sim tune` end to end, on the ideal plant so a tuning takes a second: the best it
//! reports is the best of every candidate's runs recomputed from the generations' own
//! results; its `best.toml`, pasted into the training scenario, replays the judged tuned
//! figures exactly; a tuning stopped anywhere (runs deleted, generations left to a cluster
//! with `--plan-only`) carries on to the same result as one that ran straight through; bad
//! tuning files are one-line errors naming the key; and every shipped tuning plans.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod common;
use common::{run_without_recording, scorbot, scratch, toml_files};
use scorbot_sim::sweep::VariantResult;

/// A PI tuning on Fig. 8's part (trained) and the hand-written contour (held out), both on
/// the ideal plant, written into `dir` with its scenarios. Returns the tuning file.
fn pi_tuning(dir: &Path, generations: usize) -> PathBuf {
    for (from, to) in [
        ("fig08_path.toml", "fig08_ideal.toml"),
        ("user_contour_example.toml", "contour_ideal.toml"),
    ] {
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("scenarios")
                .join(from),
        )
        .unwrap()
        .replace("kind = \"rapier\"", "kind = \"ideal\"");
        std::fs::write(dir.join(to), text).unwrap();
    }
    let file = dir.join("pi.toml");
    std::fs::write(
        &file,
        format!(
            "name = \"pi_ideal\"\nlaw = \"pi\"\nseed = 5\ngenerations = {generations}\npopulation = 4\n\
             training = [\"fig08_ideal.toml\", {{ scenario = \"fig08_ideal.toml\", name = \"fig08_cw\", set = {{ \"controller.direction\" = \"clockwise\" }} }}]\n\
             held_out = [\"contour_ideal.toml\"]\n\
             [set]\n\"controller.feed.max_speed_mm_s\" = 30.0\n\
             [[parameter]]\nkey = \"controller.pi.kp_mm_s_per_n\"\nbounds = [1.0, 30.0]\nscale = \"log\"\n\
             [[parameter]]\nkey = \"controller.pi.ki_mm_s2_per_n\"\nbounds = [0.0, 600.0]\n\
             [objective]\nminimise = \"force_rms_error_n\"\nover = \"max\"\n\
             [constraints]\nmax_force_max_error_n = 0.35\nmax_path_away_mm = 0.02\n"
        ),
    )
    .unwrap();
    file
}

fn tune(file: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "tune",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    scorbot(&args)
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// `report.json` without the runs' wall-clock times, the one thing two runs may differ in.
fn without_wall_times(mut value: serde_json::Value) -> serde_json::Value {
    match &mut value {
        serde_json::Value::Object(map) => {
            map.remove("wall_time_s");
            for child in map.values_mut() {
                *child = without_wall_times(child.take());
            }
        }
        serde_json::Value::Array(items) => {
            for child in items {
                *child = without_wall_times(child.take());
            }
        }
        _ => {}
    }
    value
}

/// `fragment` merged into `base`, table by table.
fn merged(base: toml::Value, fragment: toml::Value) -> toml::Value {
    match (base, fragment) {
        (toml::Value::Table(mut base), toml::Value::Table(fragment)) => {
            for (key, value) in fragment {
                let merged_value = match base.remove(&key) {
                    Some(old) => merged(old, value),
                    None => value,
                };
                base.insert(key, merged_value);
            }
            toml::Value::Table(base)
        }
        (_, fragment) => fragment,
    }
}

#[test]
fn the_best_is_the_best_of_every_run_and_its_fragment_replays_the_judged_figures() {
    let dir = scratch("best");
    let file = pi_tuning(&dir, 4);
    let out = dir.join("out");
    let output = tune(&file, &out, &[]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{output:?}");
    let report = json(&out.join("report.json"));

    // Brute force over the generations' own files: each candidate's worst force RMS over the
    // two training scenarios, counted only when both its runs passed.
    let mut best: Option<(f64, BTreeMap<String, f64>)> = None;
    let mut candidates_seen = 0;
    for g in 0..4 {
        let folder = out.join("generations").join(g.to_string());
        let candidates = json(&folder.join("candidates.json"));
        for candidate in candidates.as_array().unwrap() {
            candidates_seen += 1;
            let runs: Vec<VariantResult> = candidate["variants"]
                .as_array()
                .unwrap()
                .iter()
                .map(|i| {
                    let path = folder.join(format!("results/{}.json", i.as_u64().unwrap()));
                    serde_json::from_value(json(&path)).unwrap()
                })
                .collect();
            assert_eq!(runs.len(), 2);
            if runs.iter().all(|r| r.pass) {
                let worst = runs
                    .iter()
                    .map(|r| r.metrics.as_ref().unwrap().force_rms_error_n)
                    .fold(f64::NEG_INFINITY, f64::max);
                let values: BTreeMap<String, f64> =
                    serde_json::from_value(candidate["values"].clone()).unwrap();
                if best.as_ref().is_none_or(|(b, _)| worst < *b) {
                    best = Some((worst, values));
                }
            }
        }
    }
    assert_eq!(candidates_seen, 16);
    let (objective, values) = best.expect("a feasible candidate");
    assert_eq!(
        report["best"]["score"]["objective"].as_f64(),
        Some(objective)
    );
    assert_eq!(report["best"]["score"]["feasible"], true);
    let reported: BTreeMap<String, f64> =
        serde_json::from_value(report["best"]["values"].clone()).unwrap();
    assert_eq!(reported, values);
    assert!(
        stdout.contains("| fig08_path | training | tuned | yes |"),
        "{stdout}"
    );
    assert!(
        stdout.contains("| user_contour_example | held_out | default |"),
        "{stdout}"
    );

    // best.toml pasted into the training scenario replays the judged tuned row exactly.
    let fragment: toml::Value =
        toml::from_str(&std::fs::read_to_string(out.join("best.toml")).unwrap()).unwrap();
    assert_eq!(fragment["controller"]["law"].as_str(), Some("pi"));
    let base: toml::Value =
        toml::from_str(&std::fs::read_to_string(dir.join("fig08_ideal.toml")).unwrap()).unwrap();
    let tuned = dir.join("fig08_tuned.toml");
    std::fs::write(&tuned, toml::to_string(&merged(base, fragment)).unwrap()).unwrap();
    let run = run_without_recording(&tuned, dir.join("run"));
    assert!(run.status.success(), "{run:?}");
    let metrics = json(&dir.join("run/metrics.json"));
    let judged = report["judged"]
        .as_array()
        .unwrap()
        .iter()
        .find(|row| row["scenario"] == "fig08_path")
        .unwrap();
    let tuned_metrics = &judged["tuned"]["metrics"];
    assert_eq!(metrics["sim_time_s"], tuned_metrics["sim_time_s"]);
    assert_eq!(
        metrics["force"]["rms_error_n"],
        tuned_metrics["force_rms_error_n"]
    );
    assert_eq!(
        metrics["path"]["max_error_away_from_sharp_corners_mm"],
        tuned_metrics["path_away_max_mm"]
    );
}

#[test]
fn a_tuning_stopped_anywhere_carries_on_to_the_same_result() {
    let dir = scratch("resume");
    let file = pi_tuning(&dir, 3);
    let straight = dir.join("straight");
    assert!(tune(&file, &straight, &[]).status.success());

    // Left to a cluster: each call plans the next sweep and stops; `sweep run` stands in for
    // the engine.
    let stopped = dir.join("stopped");
    for g in 0..2 {
        let output = tune(&file, &stopped, &["--plan-only"]);
        assert!(output.status.success(), "{output:?}");
        let folder = stopped.join("generations").join(g.to_string());
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert!(
            stdout.contains(&format!("planned {} (8 variants to run)", folder.display())),
            "{stdout}"
        );
        assert!(folder.join("slurm.sbatch").is_file());
        let ran = scorbot(&["sweep", "run", folder.to_str().unwrap()]);
        assert!(ran.status.success(), "{ran:?}");
    }
    // A run lost half-way through generation 1, then carried on here.
    std::fs::remove_file(stopped.join("generations/1/results/5.json")).unwrap();
    let output = tune(&file, &stopped, &[]);
    assert!(output.status.success(), "{output:?}");
    assert_eq!(
        without_wall_times(json(&stopped.join("report.json"))),
        without_wall_times(json(&straight.join("report.json")))
    );
    assert_eq!(
        std::fs::read_to_string(stopped.join("best.toml")).unwrap(),
        std::fs::read_to_string(straight.join("best.toml")).unwrap()
    );

    // The same folder with a changed tuning file is refused, naming the folder.
    let text = std::fs::read_to_string(&file)
        .unwrap()
        .replace("seed = 5", "seed = 6");
    std::fs::write(&file, text).unwrap();
    let output = tune(&file, &stopped, &[]);
    assert_eq!(output.status.code(), Some(2), "{output:?}");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("holds the tuning of another file"),
        "{stderr}"
    );
}

#[test]
fn every_bad_tuning_file_is_one_line_naming_the_key() {
    let dir = scratch("bad");
    let file = pi_tuning(&dir, 2);
    let good = std::fs::read_to_string(&file).unwrap();
    let cases: [(&str, &str, &str); 10] = [
        ("generations = 2", "generations = 0", "generations"),
        ("population = 4", "population = 1", "population"),
        (
            "bounds = [1.0, 30.0]",
            "bounds = [30.0, 1.0]",
            "parameter[0].bounds",
        ),
        (
            "bounds = [0.0, 600.0]",
            "bounds = [0.0, 600.0]\nscale = \"log\"",
            "parameter[1].bounds",
        ),
        (
            "key = \"controller.pi.kp_mm_s_per_n\"",
            "key = \"controller.pi.kp\"",
            "parameter[0].key",
        ),
        (
            "minimise = \"force_rms_error_n\"",
            "minimise = \"speed\"",
            "objective.minimise",
        ),
        (
            "max_path_away_mm = 0.02",
            "max_path_away_mm = -0.02",
            "constraints.max_path_away_mm",
        ),
        (
            "held_out = [\"contour_ideal.toml\"]",
            "held_out = [\"fig08_ideal.toml\"]",
            "held_out[0]",
        ),
        (
            "held_out = [\"contour_ideal.toml\"]",
            "held_out = [\"missing.toml\"]",
            "held_out[0]",
        ),
        (
            "[set]\n\"controller.feed.max_speed_mm_s\" = 30.0",
            "[set]\n\"controller.feed.max_speed_mm_s\" = -3.0",
            "controller.feed.max_speed_mm_s",
        ),
    ];
    for (from, to, key) in cases {
        assert!(good.contains(from), "{from}");
        std::fs::write(&file, good.replace(from, to)).unwrap();
        let output = tune(&file, &dir.join("out"), &[]);
        assert_eq!(output.status.code(), Some(2), "{to}: {output:?}");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(stderr.lines().count(), 1, "{to}: {stderr}");
        assert!(stderr.contains(key), "{to}: {stderr}");
        assert!(!stderr.contains("panic"), "{to}: {stderr}");
    }
}

#[test]
fn every_shipped_tuning_plans_its_first_generation() {
    let dir = scratch("shipped");
    let files = toml_files("tunings");
    assert!(files.len() >= 4, "{files:?}");
    for file in files {
        let name = file.file_stem().unwrap().to_str().unwrap().to_owned();
        let out = dir.join(&name);
        let output = tune(&file, &out, &["--plan-only"]);
        assert!(output.status.success(), "{name}: {output:?}");
        let candidates = json(&out.join("generations/0/candidates.json"));
        let planned = candidates.as_array().unwrap();
        assert!(!planned.is_empty(), "{name}");
        // A search that starts where no scenario is valid cannot learn where to go.
        assert!(
            planned.iter().any(|c| c["invalid"].is_null()),
            "{name}: {candidates}"
        );
        assert!(json(&out.join("tuning.json"))["name"] == name.as_str());
    }
}
