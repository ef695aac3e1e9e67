//! The report's PNG figures: a fuzzy-vs-constant replay of the `paper_fig8` pocket on the
//! ideal plant draws the force, path and feature figures whole, at the stated size, not blank,
//! with no temporary file left; bad output folders and empty replays are errors naming them.

use std::collections::HashSet;
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use scorbot_sim::controller::PhaseKind;
use scorbot_sim::replay::{LawRun, replay};
use scorbot_sim::report::figures::{
    FIGURE_SIZE_PX, FigureError, PATH_FIGURE_SIZE_PX, draw, force_error_stretches, path_errors,
};
use scorbot_sim::scenario::Scenario;

mod common;
use common::{file_names, scratch};

/// Fig. 8's pocket on the ideal spring plant (no physics: a replay takes well under a
/// second), both laws, every figure, the feature figure at B.
const SCENARIO: &str = r#"
name = "figures_test"
seed = 8

[workpiece]
builtin = "paper_fig8"
origin_mm = [420.0, -60.0]
feature_window_mm = 10.0

[controller]
law = "fuzzy"
setpoint_kgf = 0.55
rate_hz = 100.0
direction = "counter_clockwise"
search_direction = [0.0, -1.0]

[plant]
kind = "ideal"
stiffness_n_per_mm = 5.0

[run]
start_mm = [60.0, 25.0]
max_duration_s = 300.0

[report]
figures = ["force", "path", "feature"]
feature = "B"
compare_laws = true
"#;

fn scenario() -> Scenario {
    Scenario::from_toml(Path::new("figures_test.toml"), SCENARIO).unwrap_or_else(|e| panic!("{e}"))
}

fn replayed(scenario: &Scenario) -> Vec<LawRun> {
    let runs = replay(scenario, &mut ()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        runs.iter().map(|r| r.law.as_str()).collect::<Vec<_>>(),
        ["fuzzy", "constant"]
    );
    runs
}

/// The size a figure is drawn at: the path figure is taller (the plan, and the error along
/// the contour beneath).
fn expected_size(path: &Path) -> (u32, u32) {
    if path.ends_with("path.png") {
        PATH_FIGURE_SIZE_PX
    } else {
        FIGURE_SIZE_PX
    }
}

/// The RGB pixels of the PNG at `path`.
fn pixels(path: &Path) -> Vec<[u8; 3]> {
    let file = File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(BufReader::new(file)).read_info().unwrap();
    let mut buffer = vec![0; reader.output_buffer_size().unwrap()];
    let frame = reader.next_frame(&mut buffer).unwrap();
    buffer[..frame.buffer_size()]
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect()
}

/// Decodes `path` as a PNG: its size and the number of distinct colours.
fn decode(path: &Path) -> ((u32, u32), usize) {
    let file = File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(BufReader::new(file))
        .read_info()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let frame = reader
        .next_frame(&mut pixels)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let channels = frame.color_type.samples();
    let colours: HashSet<&[u8]> = pixels[..frame.buffer_size()]
        .chunks_exact(channels)
        .collect();
    ((frame.width, frame.height), colours.len())
}

#[test]
fn a_compared_replay_draws_the_force_path_and_feature_figures() {
    let scenario = scenario();
    let runs = replayed(&scenario);
    let dir = scratch("a_compared_replay_draws_the_force_path_and_feature_figures");
    let out = dir.join("figures_test");

    let written = draw(&scenario, &runs, &out).unwrap_or_else(|e| panic!("{e}"));

    let expected: Vec<PathBuf> = ["force.png", "path.png", "feature_B.png"]
        .iter()
        .map(|name| out.join(name))
        .collect();
    assert_eq!(written, expected);
    for path in &written {
        let (size, colours) = decode(path);
        assert_eq!(size, expected_size(path), "{}", path.display());
        assert!(
            colours > 16,
            "{}: only {colours} colours, a blank figure",
            path.display()
        );
    }
    assert_eq!(
        file_names(&out),
        ["feature_B.png", "force.png", "path.png"],
        "no temporary file is left behind"
    );
}

#[test]
fn drawing_again_replaces_the_figures_whole() {
    let scenario = scenario();
    let runs = replayed(&scenario);
    let dir = scratch("drawing_again_replaces_the_figures_whole");

    let first = draw(&scenario, &runs[..1], &dir).unwrap_or_else(|e| panic!("{e}"));
    let second = draw(&scenario, &runs, &dir).unwrap_or_else(|e| panic!("{e}"));

    assert_eq!(first, second);
    assert_eq!(file_names(&dir), ["feature_B.png", "force.png", "path.png"]);
    for path in &second {
        assert_eq!(decode(path).0, expected_size(path), "{}", path.display());
    }
}

#[test]
fn a_folder_under_a_regular_file_is_an_error_naming_it() {
    let scenario = scenario();
    let runs = replayed(&scenario);
    let dir = scratch("a_folder_under_a_regular_file_is_an_error_naming_it");
    let file = dir.join("not_a_folder");
    std::fs::write(&file, "a regular file").unwrap();
    let out = file.join("figures");

    let error = draw(&scenario, &runs, &out).expect_err("a folder under a file");

    assert!(matches!(error, FigureError::Folder { .. }), "{error:?}");
    let message = error.to_string();
    assert!(message.starts_with(&out.display().to_string()), "{message}");
    assert!(!message.contains('\n'), "one line: {message}");
}

#[test]
fn no_runs_is_an_error_naming_the_folder() {
    let scenario = scenario();
    let dir = scratch("no_runs_is_an_error_naming_the_folder");
    let out = dir.join("empty");

    let error = draw(&scenario, &[], &out).expect_err("nothing to draw");

    assert!(matches!(error, FigureError::NoRuns { .. }), "{error:?}");
    assert!(
        error.to_string().starts_with(&out.display().to_string()),
        "{error}"
    );
    assert!(!out.exists(), "no folder is made for nothing");
}

#[test]
fn a_run_that_never_touches_still_draws_what_there_is() {
    let text = SCENARIO.replace("max_duration_s = 300.0", "max_duration_s = 0.2");
    let scenario = Scenario::from_toml(Path::new("figures_test.toml"), &text)
        .unwrap_or_else(|e| panic!("{e}"));
    let runs = replay(&scenario, &mut ()).unwrap_or_else(|e| panic!("{e}"));
    assert!(runs.iter().all(|r| r.path.samples.is_empty()), "no contact");
    let dir = scratch("a_run_that_never_touches_still_draws_what_there_is");

    let written = draw(&scenario, &runs, &dir).unwrap_or_else(|e| panic!("{e}"));

    assert_eq!(written.len(), 3);
    for path in &written {
        assert_eq!(decode(path).0, expected_size(path), "{}", path.display());
    }
}

#[test]
fn a_figure_that_cannot_be_renamed_into_place_leaves_no_temporary_file() {
    let scenario = scenario();
    let runs = replayed(&scenario);
    let dir = scratch("a_figure_that_cannot_be_renamed_into_place_leaves_no_temporary_file");
    // A non-empty folder where force.png should go: the rename onto it fails.
    let blocker = dir.join("force.png");
    std::fs::create_dir(&blocker).unwrap();
    std::fs::write(blocker.join("keep"), "").unwrap();

    let error = draw(&scenario, &runs, &dir).expect_err("force.png is a folder");

    assert!(matches!(error, FigureError::Write { .. }), "{error:?}");
    assert!(
        error
            .to_string()
            .starts_with(&blocker.display().to_string()),
        "{error}"
    );
    assert_eq!(file_names(&dir), ["force.png"], "no temporary file");
}

#[test]
fn the_path_errors_are_each_rebuilt_points_distance_to_the_wall_found_by_brute_force() {
    let scenario = scenario();
    let runs = replayed(&scenario);
    let contour = scenario.workpiece.contour();
    // The wall sampled every 20 µm, the nearest sample then refined by ternary search along
    // the arc length (the distance is unimodal within a sample's spacing of its minimum).
    let step = 20e-6;
    let wall: Vec<(f64, nalgebra::Point2<f64>)> = (0..(contour.perimeter() / step) as usize)
        .map(|i| {
            let s = i as f64 * step;
            (s, contour.point_at(s).position)
        })
        .collect();
    let nearest = |point: nalgebra::Point2<f64>| -> (f64, f64) {
        let (s0, _) = wall
            .iter()
            .map(|&(s, q)| (s, (q - point).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        let distance = |s: f64| (contour.point_at(s).position - point).norm();
        let (mut low, mut high) = (s0 - step, s0 + step);
        for _ in 0..100 {
            let (a, b) = (low + (high - low) / 3.0, high - (high - low) / 3.0);
            if distance(a) < distance(b) {
                high = b;
            } else {
                low = a;
            }
        }
        let s = (low + high) / 2.0;
        (s.rem_euclid(contour.perimeter()), distance(s))
    };
    for run in &runs {
        let errors = path_errors(contour, run);
        let kept = errors.iter().filter(|e| e.kept).count();
        assert_eq!(
            kept,
            run.path
                .samples
                .iter()
                .filter(|s| s.kept_point().is_some())
                .count()
        );
        let with_points = run
            .path
            .samples
            .iter()
            .filter(|s| s.compensated_t.is_some());
        assert_eq!(errors.len(), with_points.clone().count());
        for (error, sample) in errors.iter().zip(with_points).step_by(25) {
            let (s, distance) = nearest(sample.compensated_t.unwrap());
            assert!(
                (error.error_mm.abs() - distance * 1e3).abs() < 1e-9,
                "{error:?} against {distance} m"
            );
            let along = (error.s_mm - s * 1e3).abs();
            let wrapped = along.min(contour.perimeter() * 1e3 - along);
            assert!(
                wrapped < 0.02 || error.error_mm.abs() > 0.5,
                "{error:?} against s = {s}"
            );
        }
    }
}

#[test]
fn the_force_error_panel_draws_e_of_k_in_contact_only() {
    let scenario = scenario();
    for run in replayed(&scenario) {
        let rows = &run.record.rows;
        let stretches = force_error_stretches(rows);
        let tracking: Vec<_> = rows
            .iter()
            .filter(|r| r.phase == PhaseKind::Tracking)
            .collect();
        assert_eq!(
            stretches.iter().map(Vec::len).sum::<usize>(),
            tracking.len()
        );
        for (point, row) in stretches.iter().flatten().zip(&tracking) {
            assert_eq!(point.0, row.time_s);
            // e = F_set − F_n, exactly 0 within a part per billion of the set point.
            let error = run.record.setpoint_n - row.contact_force_n();
            assert!(
                point.1 == error || (point.1 == 0.0 && error.abs() <= 1e-9 * run.record.setpoint_n)
            );
        }
    }
}

#[test]
fn fig07s_path_figure_shows_both_laws() {
    let scenario = scenario();
    let runs = replayed(&scenario);
    let dir = scratch("fig07s_path_figure_shows_both_laws");
    draw(&scenario, &runs, &dir).unwrap_or_else(|e| panic!("{e}"));
    let path = pixels(&dir.join("path.png"));
    // The second law's rebuilt wall points and tool-centre line, in their own colours.
    let count =
        |pixels: &[[u8; 3]], colour: [u8; 3]| pixels.iter().filter(|p| **p == colour).count();
    // The constant law's rebuilt wall points, far more than its two legend entries' 300.
    assert!(
        count(&path, [140, 86, 75]) > 1000,
        "{}",
        count(&path, [140, 86, 75])
    );
    draw(&scenario, &runs[..1], &dir).unwrap_or_else(|e| panic!("{e}"));
    let alone = pixels(&dir.join("path.png"));
    assert_eq!(count(&alone, [140, 86, 75]), 0);
}
