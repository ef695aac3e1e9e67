//! The report's PNG figures: a fuzzy-vs-constant replay of the `paper_fig8` pocket on the
//! ideal plant draws the force, path and feature figures whole, at the stated size, not blank,
//! with no temporary file left; bad output folders and empty replays are errors naming them.

use std::collections::HashSet;
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use scorbot_sim::replay::{LawRun, replay};
use scorbot_sim::report::figures::{FIGURE_SIZE_PX, FigureError, draw};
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
        assert_eq!(size, FIGURE_SIZE_PX, "{}", path.display());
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
        assert_eq!(decode(path).0, FIGURE_SIZE_PX, "{}", path.display());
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
        assert_eq!(decode(path).0, FIGURE_SIZE_PX, "{}", path.display());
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
