//! The rerun recording: a replay written to an `.rrd` file that the rerun CLI accepts, with
//! every entity docs/outputs.md names, and no file at all when the recording is not finished.
//!
//! Needs the `rerun` CLI (`pip install rerun-sdk==0.36.3`, done by
//! `scripts/install-test-tools`); the test fails without it.

use std::path::Path;
use std::process::{Command, Output};

use scorbot_sim::replay::replay;
use scorbot_sim::scenario::{PlantKind, Scenario};
use scorbot_sim::trace::{Recorder, RecordingError, RecordingTarget};

mod common;
use common::{file_names, scratch};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scorbot_er7.urdf");

/// The Fig. 8 scenario cut to `duration_s` of simulated time on `plant`.
fn fig08(duration_s: f64, plant: PlantKind) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_path.toml");
    let mut spec = Scenario::load(&path).unwrap().spec;
    spec.run.max_duration_s = duration_s;
    spec.plant.kind = plant;
    Scenario::from_spec(&path, spec).unwrap()
}

/// Fails the test: the rerun CLI is not there.
fn missing_rerun(why: &str) -> ! {
    panic!(
        "the rerun CLI is not available ({why}): run ./scripts/install-test-tools \
         (pip install rerun-sdk==0.36.3)"
    )
}

/// Runs the rerun CLI; fails the test if it is not installed.
fn rerun(args: &[&str]) -> Output {
    let output = Command::new("rerun")
        .args(args)
        .output()
        .unwrap_or_else(|e| missing_rerun(&e.to_string()));
    if output.status.code() == Some(127) {
        missing_rerun(String::from_utf8_lossy(&output.stderr).trim());
    }
    output
}

#[test]
fn rapier_replay_records_every_entity_in_a_valid_file() {
    let scenario = fig08(5.0, PlantKind::Rapier);
    let dir = scratch("recording_rapier");
    let file = dir.join("recording.rrd");
    let mut recorder = Recorder::new(&scenario, RecordingTarget::File(file.clone())).unwrap();
    let runs = replay(&scenario, &mut recorder).unwrap();
    assert!(
        runs[0]
            .path
            .samples
            .iter()
            .any(|s| s.kept_point().is_some()),
        "the run must reach tracking for compensated points to exist"
    );
    recorder.finish(&runs).unwrap();

    assert_eq!(
        file_names(&dir),
        ["recording.rrd"],
        "no temporary file remains"
    );
    let file = file.to_str().unwrap();

    let verify = rerun(&["rrd", "verify", file]);
    assert!(
        verify.status.success(),
        "rerun rrd verify failed:\n{}{}",
        String::from_utf8_lossy(&verify.stdout),
        String::from_utf8_lossy(&verify.stderr)
    );

    let print = rerun(&["rrd", "print", "-v", file]);
    let listing = String::from_utf8_lossy(&print.stdout);
    assert!(
        print.status.success(),
        "rerun rrd print failed:\n{listing}{}",
        String::from_utf8_lossy(&print.stderr)
    );
    // Every URDF link moves: a transform per period (rapier drops the empty `tool_centre`
    // link; it is placed on `tool` by its fixed joint).
    let robot = urdf_rs::read_file(URDF).unwrap();
    for link in &robot.links {
        let column = format!("/world/robot/{}@Transform3D:translation", link.name);
        assert!(listing.contains(&column), "{column} missing:\n{listing}");
    }
    for entity in [
        "world/robot/tool/visual_2",
        "world/tool",
        "world/force",
        "world/workpiece/wall",
        "world/workpiece/contour",
        "world/workpiece/features",
        "world/paths/tool_centre",
        "world/paths/tool_centre/live/0",
        "world/paths/compensated",
        "plots/force/fuzzy",
        "plots/setpoint",
        "plots/error/fuzzy",
        "plots/step/fuzzy",
        "world/friction",
        "world/normal",
        "plots/friction/fuzzy",
        "plots/friction/fuzzy/steering",
        "plots/stiffness/fuzzy",
        "part/contour",
        "part/tool_centre",
        "part/tool_centre/live/0",
        "part/compensated",
        "part/compensated/live/0",
    ] {
        assert!(
            listing.contains(&format!(" - /{entity} - ")),
            "{entity} missing from `rerun rrd print -v`:\n{listing}"
        );
    }

    let stats = rerun(&["rrd", "stats", file]);
    let stats = String::from_utf8_lossy(&stats.stdout);
    assert!(
        stats.contains("sim_time:"),
        "the sim_time timeline:\n{stats}"
    );
}

#[test]
fn an_unfinished_recording_leaves_no_file() {
    let scenario = fig08(1.0, PlantKind::Ideal);
    let dir = scratch("recording_unfinished");
    let recorder =
        Recorder::new(&scenario, RecordingTarget::File(dir.join("recording.rrd"))).unwrap();
    assert_eq!(
        file_names(&dir).len(),
        1,
        "the temporary file while recording"
    );
    drop(recorder);
    assert!(file_names(&dir).is_empty(), "left: {:?}", file_names(&dir));
}

#[test]
fn a_file_in_a_missing_folder_is_one_line_naming_it() {
    let scenario = fig08(1.0, PlantKind::Ideal);
    let file = scratch("recording_missing").join("no/such/folder/recording.rrd");
    let error = Recorder::new(&scenario, RecordingTarget::File(file.clone()))
        .err()
        .unwrap();
    assert!(matches!(error, RecordingError::Open { .. }), "{error:?}");
    let message = error.to_string();
    assert!(message.contains(file.to_str().unwrap()), "{message}");
    assert_eq!(message.lines().count(), 1, "{message}");
}

/// The viewer opens the recording and draws it: rerun's headless viewer (software-rendered
/// through lavapipe, which the test tools install) takes a screenshot of the blueprint's
/// views, and the picture holds the scene, the part from above and the plots, not a blank
/// window.
#[test]
fn the_viewer_draws_the_recording_headless() {
    let scenario = fig08(6.0, PlantKind::Rapier);
    let dir = scratch("recording_screenshot");
    let file = dir.join("recording.rrd");
    let mut recorder = Recorder::new(&scenario, RecordingTarget::File(file.clone())).unwrap();
    let runs = replay(&scenario, &mut recorder).unwrap();
    recorder.finish(&runs).unwrap();
    let shot = dir.join("shot.png");
    let output = Command::new("timeout")
        .args([
            "300",
            "rerun",
            "--headless",
            "--window-size",
            "1280x720",
            "--screenshot-to",
        ])
        .arg(&shot)
        .arg(&file)
        .current_dir(&dir)
        .output()
        .expect("timeout and rerun run");
    assert!(
        output.status.success(),
        "rerun --headless --screenshot-to failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut pixels).unwrap();
    assert!(
        info.width >= 1280 && info.height >= 720,
        "{}x{}",
        info.width,
        info.height
    );
    let channels = info.line_size / info.width as usize;
    let colours: std::collections::HashSet<&[u8]> =
        pixels[..info.buffer_size()].chunks(channels).collect();
    assert!(
        colours.len() > 1000,
        "{} colours: a blank window",
        colours.len()
    );
}
