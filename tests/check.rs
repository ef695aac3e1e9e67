//! The regression check: the committed baselines pass, a perturbed controller fails with a
//! report of what moved and a figure, `--update` writes a baseline that then passes, and a
//! missing baseline is bad input.

use std::path::Path;
use std::process::Output;

use nalgebra::{Point3, Vector2, Vector3};
use scorbot_sim::controller::PhaseKind;
use scorbot_sim::report::baseline::resample_kgf;
use scorbot_sim::runner::TraceRow;

mod common;
use common::{scorbot, scratch};

fn text(output: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}

const FIG07: &str = "scenarios/fig07_fuzzy_vs_constant.toml";

#[test]
fn the_committed_baseline_of_fig07_passes() {
    let out = scratch("pass");
    let output = scorbot(&["check", FIG07, "--out", out.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0), "{}", text(&output));
    assert!(text(&output).contains("ok"), "{}", text(&output));
}

#[test]
fn a_set_point_five_per_cent_higher_fails_the_check() {
    let dir = scratch("perturbed");
    let original =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(FIG07)).unwrap();
    let perturbed = original.replace("setpoint_kgf = 0.55", "setpoint_kgf = 0.5775");
    assert_ne!(perturbed, original, "the set point line is in the scenario");
    let file = dir.join("fig07_fuzzy_vs_constant.toml");
    std::fs::write(&file, perturbed).unwrap();
    let out = dir.join("out");
    let output = scorbot(&[
        "check",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let report = text(&output);
    assert_eq!(output.status.code(), Some(1), "{report}");
    assert!(report.contains("REGRESSED"), "{report}");
    assert!(report.contains("[fuzzy] force.mean_n moved"), "{report}");
    assert!(report.contains("contact force moved by up to"), "{report}");
    assert!(
        out.join("fig07_fuzzy_vs_constant/force_vs_baseline.png")
            .is_file(),
        "{report}"
    );
}

#[test]
fn an_updated_baseline_passes_and_a_missing_one_is_bad_input() {
    let dir = scratch("update");
    let baselines = dir.join("baselines");
    let missing = scorbot(&["check", FIG07, "--baselines", baselines.to_str().unwrap()]);
    assert_eq!(missing.status.code(), Some(2), "{}", text(&missing));
    assert!(
        text(&missing).contains("check --update"),
        "{}",
        text(&missing)
    );

    let update = scorbot(&[
        "check",
        "--update",
        FIG07,
        "--baselines",
        baselines.to_str().unwrap(),
    ]);
    assert_eq!(update.status.code(), Some(0), "{}", text(&update));
    let written = baselines.join("fig07_fuzzy_vs_constant.json");
    let committed =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("baselines/fig07_fuzzy_vs_constant.json");
    assert_eq!(
        std::fs::read_to_string(&written).unwrap(),
        std::fs::read_to_string(committed).unwrap(),
        "deterministic: today's baseline is the committed one"
    );
    let again = scorbot(&["check", FIG07, "--baselines", baselines.to_str().unwrap()]);
    assert_eq!(again.status.code(), Some(0), "{}", text(&again));
}

fn row(time_s: f64, force_n: f64) -> TraceRow {
    TraceRow {
        time_s,
        phase: PhaseKind::Tracking,
        tool_centre_t: Point3::origin(),
        force_t: Vector3::new(0.0, force_n, 0.0),
        normal_force_n: force_n,
        wall_normal_t: Vector2::new(0.0, 1.0),
        error_n: 0.0,
        normal_step_m: 0.0,
        feed_m_s: 0.0,
        friction: Default::default(),
        stiffness: Default::default(),
        true_force_t: Vector3::new(0.0, force_n, 0.0),
        probe_centre_t: Point3::origin(),
        command_t: None,
    }
}

#[test]
fn the_force_trace_is_resampled_by_linear_interpolation_in_kgf() {
    // A force ramp of 1 N/s sampled every 30 ms, resampled every 20 ms: the ramp itself.
    let rows: Vec<TraceRow> = (0..=10)
        .map(|i| row(0.03 * i as f64, 0.03 * i as f64))
        .collect();
    let grid = resample_kgf(&rows, 0.02);
    assert_eq!(grid.len(), 16, "0 … 0.30 s every 20 ms");
    for (k, value) in grid.iter().enumerate() {
        let expected = 0.02 * k as f64 / 9.806_65;
        assert!(
            (value - expected).abs() < 1e-12,
            "{k}: {value} vs {expected}"
        );
    }
}
