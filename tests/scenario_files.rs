//! Every scenario in `scenarios/` parses and validates, and a scenario can describe its own
//! contour.

use std::path::Path;

use scorbot_sim::scenario::Scenario;

#[test]
fn every_scenario_file_loads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let scenario = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(
                path.file_stem().unwrap().to_str().unwrap(),
                scenario.name(),
                "the file is named after its scenario"
            );
            count += 1;
        }
    }
    assert!(count >= 8, "{count} scenarios");
}

#[test]
fn every_paper_figure_has_its_scenario() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    for name in [
        "fig07_fuzzy_vs_constant",
        "fig08_path",
        "fig09_point_a",
        "fig10_point_b",
        "fig11_point_c",
        "fig12_point_d",
        "fig13_point_e",
    ] {
        let scenario = Scenario::load(&dir.join(format!("{name}.toml")))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(scenario.name(), name);
    }
}

#[test]
fn figures_nine_to_thirteen_window_the_figure_eight_run() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let fig08 = Scenario::load(&dir.join("fig08_path.toml")).unwrap();
    for (name, feature) in [
        ("fig09_point_a", "A"),
        ("fig10_point_b", "B"),
        ("fig11_point_c", "C"),
        ("fig12_point_d", "D"),
        ("fig13_point_e", "E"),
    ] {
        let scenario = Scenario::load(&dir.join(format!("{name}.toml"))).unwrap();
        assert_eq!(scenario.spec.report.feature.as_deref(), Some(feature));
        let mut same = scenario.spec.clone();
        same.name = fig08.spec.name.clone();
        same.description = fig08.spec.description.clone();
        same.report = fig08.spec.report.clone();
        assert_eq!(same, fig08.spec, "{name} replays the fig08 run");
    }
}

#[test]
fn a_user_contour_in_a_scenario_is_the_contour_it_describes() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/user_contour_example.toml");
    let scenario = Scenario::load(&path).unwrap();
    let contour = scenario.workpiece.contour();
    // Hand sum of the file's segments (mm): lines 80 + 40 + 25 + 15 + 20, three quarter
    // circles of r 20, a half circle of r 10; corners add no length.
    let pi = std::f64::consts::PI;
    let expected_mm = 80.0 + 40.0 + 25.0 + 15.0 + 20.0 + 3.0 * (pi / 2.0 * 20.0) + pi * 10.0;
    assert!(
        (contour.perimeter() * 1e3 - expected_mm).abs() < 1e-9,
        "{}",
        contour.perimeter()
    );
    let names: Vec<&str> = contour.features().iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["A", "bump"]);
}

#[test]
fn defaults_fill_every_optional_table() {
    let text =
        "name = \"minimal\"\n[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [420.0, -60.0]\n";
    let scenario = Scenario::from_toml(Path::new("minimal.toml"), text).unwrap();
    let config = scenario.controller.config();
    assert!((config.setpoint_n - 0.55 * 9.80665).abs() < 1e-12);
    assert_eq!(config.period_s, 0.01);
    assert_eq!(scenario.tool_radius_m, 0.005);
    assert_eq!(scenario.tool_centre_height_m, 0.010);
    assert_eq!(scenario.stiffness_n_per_m, 5000.0);
    assert_eq!(scenario.max_duration_s, 300.0);
    assert_eq!(scenario.workpiece.contour().features().len(), 5);
}
