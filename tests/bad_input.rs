//! The catalogue of broken inputs: each gets one line on stderr naming the file and the field
//! (or line), exit code 2, no panic, and no output file (not even a temporary one).
//!
//! | input | test |
//! |---|---|
//! | missing scenario file | `a_missing_scenario_file` |
//! | missing URDF file | `a_missing_urdf_file` |
//! | URDF with a missing joint, a missing link, or not XML | `a_broken_urdf` |
//! | malformed TOML | `malformed_toml_names_the_line` |
//! | unknown key; a key without its unit | `an_unknown_key_or_a_missing_unit` |
//! | wrong type | `a_wrong_type_names_the_line` |
//! | wrong unit (a value outside its unit's range) | `a_value_in_the_wrong_unit` |
//! | negative or zero radius | `a_negative_or_zero_radius` |
//! | bad controller values | `a_bad_controller_value_names_its_key` |
//! | bad sensor values | `a_bad_sensor_value_names_its_key` |
//! | solver substeps or iterations outside 1–64 | `a_bad_solver_setting_names_its_key` |
//! | a concave arc tighter than the tool | `a_concave_arc_tighter_than_the_tool` |
//! | an open contour | `an_open_contour` |
//! | a self-intersecting contour | `a_self_intersecting_contour` |
//! | a workpiece out of the arm's reach | `a_workpiece_out_of_reach` |
//! | a tool above the wall, a start outside the pocket | `a_tool_above_the_wall`, `a_start_outside_the_pocket` |
//! | NaN or infinite numbers | `nan_and_infinite_numbers` |
//! | an unknown report feature | `a_report_feature_the_workpiece_lacks` |
//! | an unwritable output folder | `an_unwritable_output_folder` |
//! | any numeric key outside its documented range (both sides of every range) | `every_key_outside_its_range_is_named` |
//! | a length that would allocate terabytes; a run that would take days | `a_run_too_long_to_record_or_to_step` |
//! | a scenario name that is empty, a path, or hidden | `a_name_that_is_not_a_safe_file_name` |
//! | a relative URDF is the scenario folder's; the default is the built-in arm | `a_scenario_written_anywhere_finds_its_urdf` (tests/cli.rs) |
//! | fuzzy sets that overshoot against the scenario's contact | `fuzzy_sets_that_overshoot_the_contact` |
//! | a probe the URDF does not model as one sphere | `a_urdf_whose_probe_is_not_a_sphere` |
//! | an identification: a trace of another scenario, without commands or too short; a key that does not exist, has no range, is not the cell's; bounds outside the key's range | `every_bad_identification_is_one_line_naming_the_field` (tests/identify.rs) |
//! | `serve`/`control` flags: a bad address, a fault fraction of 1.5 or NaN, a negative or infinite delay, `--pace 0`, `--watchdog-periods 0`, an unreachable robot side | `bad_link_flags_name_the_flag` (tests/link.rs) |

use std::path::Path;
use std::process::Output;

mod common;
use common::{scorbot, scratch};

const MINIMAL: &str =
    "name = \"t\"\n[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [420.0, -60.0]\n";

/// Writes `text` as a scenario, runs it (with a recording), and checks the failure: exit 2,
/// one line naming the scenario file and `needle`, no panic, and nothing in the output folder.
fn assert_rejected(test: &str, text: &str, needle: &str) -> String {
    let dir = scratch(test);
    let path = dir.join("scenario.toml");
    std::fs::write(&path, text).unwrap();
    let out = dir.join("out");
    let output = scorbot(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_failure_line(&output, path.to_str().unwrap(), needle);
    let left: Vec<_> = std::fs::read_dir(&out)
        .map(|entries| entries.map(|e| e.unwrap().file_name()).collect())
        .unwrap_or_default();
    assert!(left.is_empty(), "{test}: output left behind: {left:?}");
    String::from_utf8_lossy(&output.stderr).into_owned()
}

fn assert_failure_line(output: &Output, file: &str, needle: &str) {
    let err = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "stderr: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "one line expected: {err}"
    );
    assert!(err.contains(file), "names the file {file}: {err}");
    assert!(err.contains(needle), "names {needle:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_missing_scenario_file() {
    let output = scorbot(&["run", "scenarios/no_such_file.toml"]);
    assert_failure_line(&output, "scenarios/no_such_file.toml", "cannot read");
}

#[test]
fn a_missing_urdf_file() {
    let text = format!("{MINIMAL}[plant]\nurdf = \"assets/no_such.urdf\"\n");
    let err = assert_rejected("urdf_missing", &text, "plant.urdf");
    assert!(err.contains("assets/no_such.urdf"), "{err}");
}

#[test]
fn a_broken_urdf() {
    let urdf = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scorbot_er7.urdf"),
    )
    .unwrap();
    let cut = |from: &str, to: &str| {
        let start = urdf.find(from).unwrap();
        let end = start + urdf[start..].find(to).unwrap() + to.len();
        format!("{}{}", &urdf[..start], &urdf[end..])
    };
    let cases = [
        (
            "no_elbow",
            cut("<joint name=\"elbow\"", "</joint>"),
            "elbow",
        ),
        (
            "no_sensor_link",
            cut("<link name=\"ft_sensor\"", "</link>"),
            "ft_sensor",
        ),
        (
            "not_xml",
            "<robot name=\"x\"><link name=\"a\"></robot".to_owned(),
            "URDF",
        ),
    ];
    for (name, text, needle) in cases {
        let dir = scratch(&format!("urdf_{name}"));
        let urdf_path = dir.join("robot.urdf");
        std::fs::write(&urdf_path, text).unwrap();
        let scenario = format!("{MINIMAL}[plant]\nurdf = \"{}\"\n", urdf_path.display());
        let err = assert_rejected(&format!("urdf_{name}_run"), &scenario, "plant.urdf");
        assert!(err.contains(needle), "{name}: {err}");
        assert!(err.contains("robot.urdf"), "{name} names the URDF: {err}");
    }
}

#[test]
fn malformed_toml_names_the_line() {
    assert_rejected("malformed", "name = \"t\"\n[workpiece\n", ":2:");
}

#[test]
fn an_unknown_key_or_a_missing_unit() {
    let text = format!("{MINIMAL}[controller]\nsetpoint_n = 5.0\n");
    assert_rejected("unknown_key", &text, "setpoint_n");
    let text = format!("{MINIMAL}[tool]\nradius = 5.0\n");
    let err = assert_rejected("missing_unit", &text, "unknown field `radius`");
    assert!(
        err.contains("radius_mm"),
        "suggests the key with its unit: {err}"
    );
}

#[test]
fn a_wrong_type_names_the_line() {
    let text = format!("{MINIMAL}[tool]\nradius_mm = \"five\"\n");
    assert_rejected("wrong_type", &text, ":6:13:");
}

#[test]
fn a_value_in_the_wrong_unit() {
    // The set point in newtons written into the kgf key: 5.39 kgf = 52.9 N, beyond the
    // set points a contour-tracking rig uses.
    let text = format!("{MINIMAL}[controller]\nsetpoint_kgf = 5.39\n");
    let err = assert_rejected("wrong_unit", &text, "controller.setpoint_kgf");
    assert!(err.contains("between 0.05 and 3"), "{err}");
    // A safety limit written below the set point contradicts it.
    let text = format!("{MINIMAL}[controller]\nsetpoint_kgf = 1.0\nmax_force_n = 5.0\n");
    let err = assert_rejected("limit_below_setpoint", &text, "controller.max_force_n");
    assert!(err.contains("set point"), "{err}");
    // A key with another unit than the schema's: named, with the key the schema has.
    let text = format!("{MINIMAL}[tool]\nradius_m = 0.005\n");
    let err = assert_rejected("wrong_unit_key", &text, "unknown field `radius_m`");
    assert!(err.contains("radius_mm"), "{err}");
}

#[test]
fn a_bound_another_key_sets_names_the_value_it_needs_and_those_keys() {
    // The user wrote only the rate: at 10 Hz and 10 mm/s one period's travel is 1 mm, and the
    // closing distance (0.9 mm here) must exceed it.
    let text = format!(
        "{MINIMAL}[controller]\nrate_hz = 10.0\n[controller.loop_closure]\nclose_distance_mm = 0.9\n"
    );
    let err = assert_rejected(
        "close_distance_per_period",
        &text,
        "controller.loop_closure.close_distance_mm",
    );
    assert!(
        err.contains("0.9 must be above 1 (one period's travel"),
        "{err}"
    );
    assert!(
        err.contains("set by controller.feed.max_speed_mm_s and controller.rate_hz"),
        "{err}"
    );
    // The safety limit against the set point: the set point's value, in newtons, and its key.
    let text = format!("{MINIMAL}[controller]\nsetpoint_kgf = 1.0\nmax_force_n = 5.0\n");
    let err = assert_rejected("limit_against_setpoint", &text, "controller.max_force_n");
    assert!(
        err.contains("5 must be above 9.80665 (the set point, set by controller.setpoint_kgf)"),
        "{err}"
    );
}

#[test]
fn a_negative_or_zero_radius() {
    for (name, value) in [("negative", "-5.0"), ("zero", "0.0")] {
        let text = format!("{MINIMAL}[tool]\nradius_mm = {value}\n");
        assert_rejected(&format!("radius_{name}"), &text, "tool.radius_mm");
    }
}

#[test]
fn a_bad_controller_value_names_its_key() {
    let text = format!("{MINIMAL}[controller.feed]\nmax_speed_mm_s = -3.0\n");
    assert_rejected("bad_feed", &text, "controller.feed.max_speed_mm_s");
    let text = format!("{MINIMAL}[controller.fuzzy]\nzo_n = [0.3, 0.0, 0.0, -0.3]\n");
    assert_rejected("bad_set", &text, "controller.fuzzy.zo_n");
}

#[test]
fn a_bad_sensor_value_names_its_key() {
    let text = format!("{MINIMAL}[sensor]\nforce_noise_n = -0.1\n");
    assert_rejected("bad_noise", &text, "sensor.force_noise_n");
    let text = format!("{MINIMAL}[sensor]\nsample_rate_hz = 0.0\n");
    assert_rejected("bad_rate", &text, "sensor.sample_rate_hz");
}

#[test]
fn a_bad_solver_setting_names_its_key() {
    let text = format!("{MINIMAL}[plant]\nsolver_iterations = 0\n");
    let err = assert_rejected("no_iterations", &text, "plant.solver_iterations");
    assert!(err.contains("between 1 and 64"), "{err}");
    let text = format!("{MINIMAL}[plant]\nsolver_substeps = 65\n");
    assert_rejected("many_substeps", &text, "plant.solver_substeps");
}

#[test]
fn a_concave_arc_tighter_than_the_tool() {
    let text = "name = \"t\"\n[workpiece]\norigin_mm = [400.0, 0.0]\nstart_mm = [0.0, 0.0]\nsegments = [\n  { line_mm = 50.0 },\n  { arc_radius_mm = 4.0, sweep_deg = 180.0 },\n  { line_mm = 50.0 },\n  { arc_radius_mm = 4.0, sweep_deg = 180.0 },\n]\n[run]\nstart_mm = [25.0, 4.0]\n";
    let err = assert_rejected("tight_arc", text, "workpiece.segments[1].arc_radius_mm");
    assert!(err.contains("use at least 5 mm"), "{err}");
}

/// A user contour from its segments, placed within reach.
fn contour(segments: &str) -> String {
    format!(
        "name = \"t\"\n[workpiece]\norigin_mm = [400.0, -50.0]\nstart_mm = [0.0, 0.0]\nheading_deg = 0.0\nsegments = [{segments}]\n[run]\nstart_mm = [30.0, 20.0]\n"
    )
}

#[test]
fn an_open_contour() {
    let text = contour(
        "{ line_mm = 100.0 }, { corner_deg = 90.0 }, { line_mm = 50.0 }, { corner_deg = 90.0 }, \
         { line_mm = 100.0 }, { corner_deg = 90.0 }, { line_mm = 40.0 }, { corner_deg = 90.0 }",
    );
    let err = assert_rejected("open", &text, "workpiece.segments");
    assert!(err.contains("does not close"), "{err}");
}

#[test]
fn a_self_intersecting_contour() {
    let diagonal = 50.0 * std::f64::consts::SQRT_2;
    let text = contour(&format!(
        "{{ line_mm = 100.0 }}, {{ corner_deg = 90.0 }}, {{ line_mm = 50.0 }}, \
         {{ corner_deg = 135.0 }}, {{ line_mm = {diagonal} }}, {{ corner_deg = -90.0 }}, \
         {{ line_mm = {diagonal} }}, {{ corner_deg = 135.0 }}, {{ line_mm = 50.0 }}, \
         {{ corner_deg = 90.0 }}"
    ));
    let err = assert_rejected("self_intersecting", &text, "workpiece.segments");
    assert!(err.contains("must not cross or touch itself"), "{err}");
}

#[test]
fn a_workpiece_out_of_reach() {
    // The pocket's near edge is reachable (start in reach), its far side is not.
    let text = "name = \"t\"\n[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [540.0, -60.0]\n[run]\nstart_mm = [20.0, 25.0]\n";
    let err = assert_rejected("out_of_reach", text, "workpiece.origin_mm");
    assert!(err.contains("leaves the arm's reach"), "{err}");
}

#[test]
fn a_tool_above_the_wall() {
    let text = format!("{MINIMAL}[tool]\ncentre_height_mm = 25.0\n");
    assert_rejected("tool_height", &text, "tool.centre_height_mm");
}

#[test]
fn a_start_outside_the_pocket() {
    let text = format!("{MINIMAL}[run]\nstart_mm = [100.0, 80.0]\n");
    assert_rejected("start_outside", &text, "run.start_mm");
}

#[test]
fn nan_and_infinite_numbers() {
    let text = format!("{MINIMAL}[controller]\nsetpoint_kgf = nan\n");
    assert_rejected("nan", &text, "controller.setpoint_kgf");
    let text = format!("{MINIMAL}[plant]\nstiffness_n_per_mm = inf\n");
    assert_rejected("inf", &text, "plant.stiffness_n_per_mm");
    let text = format!("{MINIMAL}[run]\nstart_mm = [nan, 20.0]\n");
    assert_rejected("nan_start", &text, "run.start_mm");
    let text = "name = \"t\"\n[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [inf, -60.0]\n";
    assert_rejected("inf_origin", text, "workpiece.origin_mm");
}

#[test]
fn a_report_feature_the_workpiece_lacks() {
    let text = format!("{MINIMAL}[report]\nfigures = [\"feature\"]\nfeature = \"Z\"\n");
    let err = assert_rejected("feature", &text, "report.feature");
    assert!(err.contains("A, B, C, D, E"), "lists the features: {err}");
}

#[test]
fn an_unwritable_output_folder() {
    let dir = scratch("unwritable");
    let blocker = dir.join("a_file");
    std::fs::write(&blocker, "").unwrap();
    let out = blocker.join("out");
    let output = scorbot(&[
        "run",
        "scenarios/fig08_path.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_failure_line(&output, out.to_str().unwrap(), "cannot write");
}

/// Every range of `RANGES`, both sides: a value just outside it, written into a complete
/// scenario (a user contour, so the segment keys exist), is rejected naming the key, with the
/// index of the element or segment.
#[test]
fn every_key_outside_its_range_is_named() {
    use scorbot_sim::scenario::{DrivePreset, DriveSpec, FuzzySetsSpec, RANGES, Scenario};
    let base_path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/user_contour_example.toml");
    let base = Scenario::load(&base_path).unwrap().spec;
    let mut doc = toml::Value::try_from(&base).unwrap();
    doc["controller"].as_table_mut().unwrap().insert(
        "fuzzy".into(),
        toml::Value::try_from(FuzzySetsSpec::default()).unwrap(),
    );
    // Every [drive] key written out, so that each array has its elements.
    let drive = DriveSpec {
        max_torque_n_m: Some([10.0; 5]),
        ..DrivePreset::ScorbotEr7Pc.spec()
    };
    doc.as_table_mut()
        .unwrap()
        .insert("drive".into(), toml::Value::try_from(drive).unwrap());
    assert!(Scenario::from_toml(&base_path, &toml::to_string(&doc).unwrap()).is_ok());
    for range in RANGES {
        let integer = range.key.starts_with("plant.solver_") || range.key == "drive.dac_bits";
        let outside = [(range.min, -1.0), (range.max, 1.0)].map(|(bound, side)| {
            if integer {
                toml::Value::Integer(bound as i64 + side as i64)
            } else {
                toml::Value::Float(bound + side * (1e-3 * bound.abs()).max(1e-3))
            }
        });
        for value in outside {
            let mut doc = doc.clone();
            let expected = set_key(&mut doc, range.key, value.clone());
            let text = toml::to_string(&doc).unwrap();
            let error = Scenario::from_toml(Path::new("range.toml"), &text)
                .expect_err(&format!("{} = {value} must be rejected", range.key))
                .to_string();
            assert!(
                error.starts_with(&format!("range.toml: {expected}: ")),
                "{} = {value}: {error}",
                range.key
            );
            assert!(error.contains("must be between"), "{error}");
        }
    }
}

/// Writes `value` at the dotted `key` of `doc` (`[]`: the first element of an array, or the
/// first workpiece segment that has the field), returning the key with its index.
fn set_key(doc: &mut toml::Value, key: &str, value: toml::Value) -> String {
    if let Some(field) = key.strip_prefix("workpiece.segments[].") {
        let segments = doc["workpiece"]["segments"].as_array_mut().unwrap();
        let index = segments
            .iter()
            .position(|s| s.get(field).is_some())
            .unwrap_or_else(|| panic!("no segment has {field}"));
        segments[index]
            .as_table_mut()
            .unwrap()
            .insert(field.into(), value);
        return format!("workpiece.segments[{index}].{field}");
    }
    let (path, leaf) = key.rsplit_once('.').unwrap();
    let mut table = &mut *doc;
    for part in path.split('.') {
        table = table
            .as_table_mut()
            .unwrap()
            .entry(part)
            .or_insert_with(|| toml::Value::Table(Default::default()));
    }
    let table = table.as_table_mut().unwrap();
    match leaf.strip_suffix("[]") {
        Some(array) => {
            table.get_mut(array).unwrap().as_array_mut().unwrap()[0] = value;
            format!("{path}.{array}[0]")
        }
        None => {
            table.insert(leaf.into(), value);
            key.to_owned()
        }
    }
}

#[test]
fn a_run_too_long_to_record_or_to_step() {
    // Each within its own range, together too many periods to record, or physics steps to
    // run in a working day: refused before anything is allocated or run.
    let text = format!("{MINIMAL}[controller]\nrate_hz = 2000.0\n[run]\nmax_duration_s = 3600.0\n");
    let err = assert_rejected("too_many_periods", &text, "run.max_duration_s");
    assert!(err.contains("7200000 control periods"), "{err}");
    let text = format!("{MINIMAL}[plant]\nphysics_step_ms = 0.1\n[run]\nmax_duration_s = 3600.0\n");
    let err = assert_rejected("too_many_steps", &text, "run.max_duration_s");
    assert!(err.contains("36000000 physics steps"), "{err}");
}

#[test]
fn a_name_that_is_not_a_safe_file_name() {
    let body = "[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [420.0, -60.0]\n";
    for (case, name) in [
        ("empty", ""),
        ("parent", "../escape"),
        ("slash", "runs/x"),
        ("absolute", "/tmp/x"),
        ("hidden", ".hidden"),
        ("space", "a b"),
    ] {
        let text = format!("name = \"{name}\"\n{body}");
        assert_rejected(&format!("name_{case}"), &text, "name:");
    }
    // Without --out the output folder is runs/<name>/: nothing may be written for a bad name.
    let dir = scratch("name_escape_default_out");
    let path = dir.join("scenario.toml");
    std::fs::write(&path, format!("name = \"../../escaped_run\"\n{body}")).unwrap();
    let output = scorbot(&["run", path.to_str().unwrap(), "--no-rrd"]);
    assert_failure_line(&output, path.to_str().unwrap(), "name:");
    assert!(
        !Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../escaped_run")
            .exists()
    );
}

#[test]
fn fuzzy_sets_that_overshoot_the_contact() {
    // The paper's sets, written out, against a 20 N/mm contact: k·Δ(e)/|e| reaches 3.7.
    let text = format!(
        "{MINIMAL}[controller.fuzzy]\nerror_universe_n = 5.3936575\n[plant]\nstiffness_n_per_mm = 20.0\n"
    );
    let err = assert_rejected("fuzzy_overshoot", &text, "controller.fuzzy");
    assert!(err.contains("overshoots"), "{err}");
    // Without the table the same contact gets the sets scaled to it, and is accepted.
    let text = format!("{MINIMAL}[plant]\nstiffness_n_per_mm = 20.0\n");
    assert!(scorbot_sim::scenario::Scenario::from_toml(Path::new("s.toml"), &text).is_ok());
}

#[test]
fn a_urdf_whose_probe_is_not_a_sphere() {
    let urdf = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scorbot_er7.urdf"),
    )
    .unwrap();
    let probe = "<collision>\n      <!-- the ONLY tool collider";
    assert!(urdf.contains(probe));
    let boxed = urdf.replacen(
        "<geometry><sphere radius=\"0.005\"/></geometry>\n    </collision>",
        "<geometry><box size=\"0.01 0.01 0.01\"/></geometry>\n    </collision>",
        1,
    );
    assert_ne!(boxed, urdf);
    let dir = scratch("urdf_box_probe");
    let urdf_path = dir.join("robot.urdf");
    std::fs::write(&urdf_path, boxed).unwrap();
    let text = format!("{MINIMAL}[plant]\nurdf = \"{}\"\n", urdf_path.display());
    let err = assert_rejected("urdf_box_probe_run", &text, "plant.urdf");
    assert!(
        err.contains("link `tool`") && err.contains("sphere"),
        "{err}"
    );
}

/// The scenario key table (docs/scenarios.md) shows every range: each key's leaf name and
/// its `[min, max]` on one line.
#[test]
fn the_docs_document_every_range() {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/scenarios.md"))
            .unwrap();
    for range in scorbot_sim::scenario::RANGES {
        let leaf = range.key.rsplit('.').next().unwrap().trim_end_matches("[]");
        let range_text = range.describe();
        assert!(
            readme
                .lines()
                .any(|line| line.contains(leaf) && line.contains(&range_text)),
            "docs/scenarios.md: no line shows {} {range_text}",
            range.key
        );
    }
}

/// A `[drive]` that cannot be: joint drives on a plant without them, the preset there too,
/// backlash with no stiffness to close on, give on a motor without inertia, a damping ratio
/// with no bandwidth to tune, a fraction of an encoder count, an unknown preset, an array not
/// of one value per joint, a following error in the first settling; each one line naming
/// the key (the line, for a value of the wrong shape), exit 2, nothing written.
#[test]
fn a_drive_that_cannot_be_is_named() {
    let ideal = format!("{MINIMAL}[plant]\nkind = \"ideal\"\n");
    let multibody = format!("{MINIMAL}[plant]\narm = \"multibody\"\n");
    for (case, text, key, words) in [
        (
            "drive_ideal_joints",
            format!("{ideal}[drive]\nencoder_counts = [4096.0, 4096.0, 4096.0, 4096.0, 4096.0]\n"),
            "drive.encoder_counts",
            "the ideal plant has no joint drives",
        ),
        (
            "drive_ideal_preset",
            format!("{ideal}[drive]\npreset = \"scorbot_er7_pc\"\n"),
            "drive.preset",
            "only the latency keys",
        ),
        (
            "drive_multibody_dac",
            format!("{multibody}[drive]\ndac_bits = 12\n"),
            "drive.dac_bits",
            "multibody reference",
        ),
        (
            "drive_backlash_rigid",
            format!(
                "{MINIMAL}[drive]\nbacklash_deg = [0.0, 0.1, 0.0, 0.0, 0.0]\nmotor_inertia_kg_m2 = [0.1, 0.1, 0.1, 0.1, 0.1]\n"
            ),
            "drive.backlash_deg[1]",
            "joint_stiffness_n_m_per_rad",
        ),
        (
            "drive_give_without_motor",
            format!("{MINIMAL}[drive]\njoint_stiffness_n_m_per_rad = [1e4, 1e4, 1e4, 1e4, 1e4]\n"),
            "drive.motor_inertia_kg_m2[0]",
            "must be > 0",
        ),
        (
            "drive_damping_alone",
            format!("{MINIMAL}[drive]\nservo_damping_ratio = [0.7, 0.7, 0.7, 0.7, 0.7]\n"),
            "drive.servo_damping_ratio",
            "needs drive.servo_bandwidth_hz",
        ),
        (
            "drive_fractional_count",
            format!(
                "{MINIMAL}[drive]\nencoder_counts = [4096.0, 4096.5, 4096.0, 4096.0, 4096.0]\n"
            ),
            "drive.encoder_counts[1]",
            "whole number",
        ),
        (
            "drive_unknown_preset",
            format!("{MINIMAL}[drive]\npreset = \"puma_560\"\n"),
            "preset",
            "scorbot_er7_pc",
        ),
        (
            // A parse error names the line, as every wrong type does.
            "drive_four_joints",
            format!("{MINIMAL}[drive]\nbacklash_deg = [0.0, 0.0, 0.0, 0.0]\n"),
            "scenario.toml:6:",
            "expected an array of length 5",
        ),
    ] {
        let err = assert_rejected(case, &text, key);
        assert!(err.contains(words), "{case}: {err}");
    }
    // A trip the arm's own settling passes: the drives stop it before the run starts, and
    // the one line names the drive.
    let text = format!(
        "{MINIMAL}[drive]\nfollowing_error_trip_deg = [0.001, 0.001, 0.001, 0.001, 0.001]\nservo_bandwidth_hz = [1.0, 1.0, 1.0, 1.0, 1.0]\n"
    );
    let err = assert_rejected("drive_trip_at_settling", &text, "drive");
    assert!(err.contains("following error"), "{err}");
}

/// The probe's own positions carry no give for the online stiffness to read, and a position
/// that is neither the encoders' nor the probe's is no position: each one line, exit 2.
#[test]
fn a_tool_position_that_cannot_be() {
    let text = format!(
        "{MINIMAL}[plant]\ntool_position = \"probe\"\n[controller]\nstiffness = \"estimated\"\n"
    );
    let err = assert_rejected("probe_estimated", &text, "controller.stiffness");
    assert!(err.contains("tool_position"), "{err}");
    let text = format!("{MINIMAL}[plant]\ntool_position = \"laser\"\n");
    let err = assert_rejected("tool_position_unknown", &text, "scenario.toml:");
    assert!(err.contains("encoders") && err.contains("probe"), "{err}");
}
