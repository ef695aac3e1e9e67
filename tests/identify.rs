//! `scorbot-sim identify` against cells whose true values it is not told: each cell is the
//! identification's own scenario with keys drawn away from its beliefs, its traces made by
//! the rig closing the scenario's law on it. The fit must give the true values back within
//! the targets (or flag what the traces cannot tell), leave a held-out trace no further from
//! its replay than the true values do, give the beliefs back from a trace of the beliefs,
//! and be the same fit on every run and after a resume.

use std::path::{Path, PathBuf};

use proptest::prelude::*;

mod common;
use common::{float, scratch, shipped_scenario};
use scorbot_sim::identify::report::{Estimate, Flag, IdentifyReport};
use scorbot_sim::identify::{discrepancy, fit, identify, recording};
use scorbot_sim::scenario::Scenario;

/// A fitted key as an identification file gives it: the key, its bounds and any further
/// lines (`scale`, `start`).
type Fitted<'a> = (&'a str, [f64; 2], &'a str);

/// A cell on disk: its believed scenario and its traces.
struct Cell {
    dir: PathBuf,
    belief: Scenario,
}

impl Cell {
    /// The cell believed as `belief` (written as `belief.toml` into a scratch folder).
    fn new(test: &str, belief: Scenario) -> Self {
        let dir = scratch(test);
        let text = toml::to_string(&belief.document()).unwrap();
        std::fs::write(dir.join("belief.toml"), text).unwrap();
        let belief = Scenario::load(&dir.join("belief.toml")).unwrap();
        Self { dir, belief }
    }

    /// The trace `name.csv` of the scenario's law closed on the cell whose truth differs
    /// from the beliefs by `truth`, with the run's `seed`.
    fn trace(&self, name: &str, truth: &[(&str, f64)], seed: i64) -> PathBuf {
        let mut changes = changes(truth);
        changes.push(("seed".to_owned(), toml::Value::Integer(seed)));
        let cell = self.belief.with_changes(&changes).unwrap();
        let path = self.dir.join(format!("{name}.csv"));
        let metrics = record(&cell, &path);
        assert!(metrics.completed, "{name}: {:?}", metrics.stop_reason);
        path
    }

    /// [`Cell::trace`] of a run that may end at its time limit (a part of the loop), with
    /// the beliefs' seed.
    fn trace_allowing_time_limit(&self, name: &str, truth: &[(&str, f64)]) -> PathBuf {
        let path = self.dir.join(format!("{name}.csv"));
        record(&self.belief.with_changes(&changes(truth)).unwrap(), &path);
        path
    }

    /// Writes the identification file `name.toml` of `parameters` (key, bounds, extra
    /// lines) on the traces named, and fits it into `name_out`.
    fn identify(
        &self,
        name: &str,
        training: &[&str],
        held_out: &[&str],
        settings: &str,
        parameters: &[Fitted],
    ) -> (IdentifyReport, PathBuf) {
        let file = self.identification(name, training, held_out, settings, parameters);
        let out = self.dir.join(format!("{name}_out"));
        (fit_into(&file, &out), out)
    }

    /// Writes the identification file `name.toml` and returns it.
    fn identification(
        &self,
        name: &str,
        training: &[&str],
        held_out: &[&str],
        settings: &str,
        parameters: &[Fitted],
    ) -> PathBuf {
        let list = |names: &[&str]| {
            names
                .iter()
                .map(|n| format!("\"{n}.csv\""))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut text = format!(
            "name = \"{name}\"\nscenario = \"belief.toml\"\ntraining = [{}]\nheld_out = [{}]\n{settings}\n",
            list(training),
            list(held_out)
        );
        for (key, [low, high], extra) in parameters {
            text.push_str(&format!(
                "[[parameter]]\nkey = \"{key}\"\nbounds = [{low:?}, {high:?}]\n{extra}\n"
            ));
        }
        let file = self.dir.join(format!("{name}.toml"));
        std::fs::write(&file, text).unwrap();
        file
    }
}

/// `scenario`'s own law closed on it, its trace written to `path`; the run's metrics.
fn record(scenario: &Scenario, path: &Path) -> scorbot_sim::report::Metrics {
    let runs = scorbot_sim::replay::replay(scenario, &mut ()).unwrap();
    scorbot_sim::trace::csv::write(path, scenario, &runs).unwrap();
    runs[0].metrics.clone()
}

fn changes(values: &[(&str, f64)]) -> Vec<(String, toml::Value)> {
    values
        .iter()
        .map(|(key, value)| ((*key).to_owned(), float(*value)))
        .collect()
}

/// Fits the identification `file` into `out`.
fn fit_into(file: &Path, out: &Path) -> IdentifyReport {
    identify(file, out, jobs(), &mut |_| {}).unwrap().0
}

fn jobs() -> usize {
    std::thread::available_parallelism().map_or(1, usize::from)
}

fn estimate<'a>(report: &'a IdentifyReport, key: &str) -> &'a Estimate {
    report
        .parameters
        .iter()
        .find(|e| e.key == key)
        .unwrap_or_else(|| panic!("{key} not in the report"))
}

/// Asserts `key` was identified, unflagged, within `tolerance` of `truth`.
fn assert_recovered(report: &IdentifyReport, key: &str, truth: f64, tolerance: f64) {
    let e = estimate(report, key);
    assert!(e.flags.is_empty(), "{key}: flagged {:?}: {e:?}", e.flags);
    assert!(
        (e.estimate - truth).abs() <= tolerance,
        "{key}: {} against the true {truth} (tolerance {tolerance})",
        e.estimate
    );
}

/// The shipped identification `identifications/<name>.toml` fitted in the scratch folder
/// `dir` on traces of its stand-ins recorded there: `training` and `held_out` name the
/// stand-ins (`identifications/<name>/<stand-in>.toml`) whose loops stand in for the traces
/// the file names. Returns the report, the fit's folder and the first stand-in.
fn shipped_fit(
    name: &str,
    training: &[&str],
    held_out: &[&str],
) -> (IdentifyReport, PathBuf, Scenario) {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("identifications");
    let dir = scratch(name);
    let record = |stand_ins: &[&str]| -> toml::Value {
        toml::Value::Array(
            stand_ins
                .iter()
                .map(|stand_in| {
                    let cell =
                        Scenario::load(&shipped.join(format!("{name}/{stand_in}.toml"))).unwrap();
                    let trace = dir.join(format!("{stand_in}.csv"));
                    let metrics = record(&cell, &trace);
                    assert!(metrics.completed, "{stand_in}: {:?}", metrics.stop_reason);
                    common::text(trace.to_str().unwrap())
                })
                .collect(),
        )
    };
    let mut file: toml::Value =
        toml::from_str(&std::fs::read_to_string(shipped.join(format!("{name}.toml"))).unwrap())
            .unwrap();
    let belief = shipped.join(format!("{name}/cell.toml"));
    let table = file.as_table_mut().unwrap();
    table.insert(
        "scenario".to_owned(),
        common::text(belief.to_str().unwrap()),
    );
    table.insert("training".to_owned(), record(training));
    table.insert("held_out".to_owned(), record(held_out));
    let identification = dir.join(format!("{name}.toml"));
    std::fs::write(&identification, toml::to_string(&file).unwrap()).unwrap();
    let out = dir.join("out");
    let report = fit_into(&identification, &out);
    let stand_in = Scenario::load(&shipped.join(format!("{name}/{}.toml", training[0]))).unwrap();
    (report, out, stand_in)
}

/// Asserts every key of `report` recovered within its tolerance of `stand_in`'s value, and
/// that the tolerances cover every key fitted.
fn assert_all_recovered(report: &IdentifyReport, stand_in: &Scenario, tolerances: &[(&str, f64)]) {
    assert_eq!(
        report.parameters.len(),
        tolerances.len(),
        "every fitted key is checked"
    );
    for (key, tolerance) in tolerances {
        assert_recovered(report, key, true_value(stand_in, key), *tolerance);
    }
}

/// `key`'s value in `scenario`.
fn true_value(scenario: &Scenario, key: &str) -> f64 {
    scorbot_sim::scenario::keys::get_number(&scenario.document(), key).unwrap()
}

/// The shipped identification `identifications/fig08_cell.toml`: Fig. 8 on the rapier world
/// with the realistic sensor, logged raw (not tared), its traces made on the stand-ins of
/// `identifications/fig08_cell/`. Every fitted key comes back within the targets of
/// the stand-in's value: stiffness within 2 %, μ within 0.02, probe radius within 5 µm, the
/// part's offset within 10 µm and rotation within 0.01°, the latency within one physics
/// step, the in-plane bias within 0.01 N and the noise σ within 10 %; and the held-out
/// trace is no further from its fitted replay than 1.2 × its distance from the stand-in's.
#[test]
fn the_shipped_cell_is_recovered_from_its_fig08_traces() {
    let (report, out, stand_in) = shipped_fit("fig08_cell", &["stand_in_a"], &["stand_in_b"]);
    let tolerances = [
        (
            "plant.stiffness_n_per_mm",
            0.02 * true_value(&stand_in, "plant.stiffness_n_per_mm"),
        ),
        ("plant.friction", 0.02),
        ("tool.radius_mm", 0.005),
        ("workpiece.placement_error_mm[0]", 0.010),
        ("workpiece.placement_error_mm[1]", 0.010),
        ("workpiece.placement_error_deg", 0.01),
        (
            "drive.command_delay_ms",
            stand_in.spec.plant.physics_step_ms,
        ),
        ("sensor.force_bias_n[0]", 0.01),
        ("sensor.force_bias_n[1]", 0.01),
        (
            "sensor.force_noise_n",
            0.1 * true_value(&stand_in, "sensor.force_noise_n"),
        ),
    ];
    assert_all_recovered(&report, &stand_in, &tolerances);

    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("identifications");
    let belief_path = shipped.join("fig08_cell/cell.toml");
    let belief = Scenario::load(&belief_path).unwrap();
    let truth: Vec<(String, toml::Value)> = tolerances
        .iter()
        .map(|(key, _)| ((*key).to_owned(), float(true_value(&stand_in, key))))
        .collect();
    let held_trace = out.with_file_name("stand_in_b.csv");
    let held_runs = recording::load(Path::new("truth"), "held_out", &held_trace, &belief).unwrap();
    let weights = discrepancy::Weights::of(&belief);
    let floor = fit::replayed(&belief, &truth, &held_runs, &weights)
        .unwrap()
        .discrepancy()
        .total;
    let held = report.held_out_discrepancy.expect("a held-out run");
    assert!(
        held.after.total <= 1.2 * floor,
        "held-out discrepancy {} against the stand-in's {floor}",
        held.after.total
    );
    assert!(
        held.before.total > 10.0 * floor,
        "the beliefs were close already"
    );

    // fitted.toml holds the identified keys as the fitted scenario does.
    let fragment: toml::Value =
        toml::from_str(&std::fs::read_to_string(out.join("fitted.toml")).unwrap()).unwrap();
    assert_eq!(
        fragment["plant"]["stiffness_n_per_mm"].as_float().unwrap(),
        estimate(&report, "plant.stiffness_n_per_mm").estimate
    );
    assert!(report.closed_loop.as_ref().is_some_and(|l| l.completed));
    assert_eq!(report.scored.len(), 1);
    for file in ["report.md", "report.json", "fit.png", "search.json"] {
        assert!(out.join(file).is_file(), "{file} written");
    }
}

/// The shipped real-arm identification `identifications/fig08_real_cell.toml` on its
/// stand-in's loop: the latency within one physics step (against a true 12 ms with up to
/// 1 ms of jitter the replay does not draw), the shoulder's joint stiffness and the contact
/// stiffness within 2 %, the waist's and shoulder's servo bandwidths within 5 %.
#[test]
fn the_shipped_real_arm_is_recovered_from_its_trace() {
    let (report, _, stand_in) = shipped_fit("fig08_real_cell", &["stand_in"], &[]);
    let relative = |key: &'static str, fraction: f64| (key, fraction * true_value(&stand_in, key));
    let tolerances = [
        (
            "drive.command_delay_ms",
            stand_in.spec.plant.physics_step_ms,
        ),
        relative("drive.servo_bandwidth_hz[0]", 0.05),
        relative("drive.servo_bandwidth_hz[1]", 0.05),
        relative("drive.joint_stiffness_n_m_per_rad[1]", 0.02),
        relative("plant.stiffness_n_per_mm", 0.02),
    ];
    assert_all_recovered(&report, &stand_in, &tolerances);
}

/// A tared trace carries no bias (the tare took it out, in the cell and in the replay
/// alike): the bias is flagged as not identified, kept at its belief in `fitted.toml`, while
/// the stiffness the same trace holds is found.
#[test]
fn after_a_tare_the_bias_is_flagged_not_identified() {
    let belief = shipped_scenario("fig08_path", &[("run.max_duration_s", float(8.0))]);
    let cell = Cell::new("tared", belief);
    let truth = [
        ("plant.stiffness_n_per_mm", 5.3),
        ("sensor.force_bias_n[0]", 0.4),
    ];
    cell.trace_allowing_time_limit("train", &truth);
    let (report, out) = cell.identify(
        "tared",
        &["train"],
        &[],
        "generations = 0",
        &[
            ("plant.stiffness_n_per_mm", [3.0, 8.0], ""),
            ("sensor.force_bias_n[0]", [-1.0, 1.0], ""),
        ],
    );
    let bias = estimate(&report, "sensor.force_bias_n[0]");
    assert!(bias.flags.contains(&Flag::NotIdentifiable), "{bias:?}");
    assert_recovered(&report, "plant.stiffness_n_per_mm", 5.3, 0.02 * 5.3);
    let fitted = std::fs::read_to_string(out.join("fitted.toml")).unwrap();
    assert!(
        fitted.contains("# sensor.force_bias_n[0]: not identified"),
        "{fitted}"
    );
    let fragment: toml::Value = toml::from_str(&fitted).unwrap();
    assert!(fragment.get("sensor").is_none(), "{fitted}");
}

/// The ideal plant's Fig. 8, its law run for `duration_s`.
fn ideal_fig08(duration_s: f64) -> Scenario {
    shipped_scenario(
        "fig08_path",
        &[
            ("plant.kind", common::text("ideal")),
            ("run.max_duration_s", float(duration_s)),
        ],
    )
}

/// A law that presses the probe straight onto the wall below it and holds it there: its
/// trace never slides.
struct Press;

impl scorbot_sim::controller::Controller for Press {
    fn name(&self) -> &str {
        "press"
    }

    fn period_s(&self) -> f64 {
        0.01
    }

    fn setpoint_n(&self) -> f64 {
        5.0
    }

    fn update(
        &mut self,
        measurement: &scorbot_sim::controller::Measurement,
    ) -> scorbot_sim::controller::ControlStep {
        use scorbot_sim::controller::{CartesianCommand, ControlStep, Phase};
        let pressing = measurement.force_t().xy().norm() >= self.setpoint_n();
        let command = CartesianCommand {
            displacement_t: nalgebra::Vector3::new(0.0, if pressing { 0.0 } else { -1e-4 }, 0.0),
            duration_s: self.period_s(),
        };
        let phase = if pressing {
            Phase::Tracking
        } else {
            Phase::Approach
        };
        ControlStep::from_command(measurement, self.setpoint_n(), phase, command)
    }
}

/// A trace whose probe presses the wall and never slides along it leaves μ flat: flagged,
/// not reported as found, while the stiffness the same trace holds is found.
#[test]
fn friction_from_a_trace_that_never_slides_is_flagged() {
    let cell = Cell::new("never_slides", ideal_fig08(3.0));
    let truth = cell
        .belief
        .with_changes(&changes(&[
            ("plant.stiffness_n_per_mm", 6.0),
            ("plant.friction", 0.3),
        ]))
        .unwrap();
    let run = scorbot_sim::replay::alone(&truth, Box::new(Press)).unwrap();
    assert!(
        run.record.rows.iter().any(|r| r.force_t.norm() > 5.0),
        "it pressed"
    );
    scorbot_sim::trace::csv::write(&cell.dir.join("train.csv"), &truth, &[run]).unwrap();
    let (report, _) = cell.identify(
        "never_slides",
        &["train"],
        &[],
        "generations = 0",
        &[
            ("plant.stiffness_n_per_mm", [3.0, 8.0], ""),
            ("plant.friction", [0.0, 0.6], ""),
        ],
    );
    let friction = estimate(&report, "plant.friction");
    assert!(
        friction.flags.contains(&Flag::NotIdentifiable),
        "{friction:?}"
    );
    assert_recovered(&report, "plant.stiffness_n_per_mm", 6.0, 1e-3);
}

/// A trace made with the scenario's own beliefs gives the beliefs back, from a search
/// started away from them (stiffness 7 N/mm, radius 5.08 mm) through CMA-ES and
/// Levenberg–Marquardt.
#[test]
fn a_trace_of_the_beliefs_fits_the_beliefs() {
    let cell = Cell::new("beliefs", ideal_fig08(300.0));
    cell.trace("train", &[], 8);
    let (report, _) = cell.identify(
        "beliefs",
        &["train"],
        &[],
        "generations = 3\npopulation = 6\nseed = 4",
        &[
            ("plant.stiffness_n_per_mm", [3.0, 8.0], "start = 7.0"),
            ("tool.radius_mm", [4.9, 5.1], "start = 5.08"),
            (
                "workpiece.placement_error_mm[0]",
                [-0.5, 0.5],
                "start = 0.2",
            ),
        ],
    );
    assert_recovered(&report, "plant.stiffness_n_per_mm", 5.0, 1e-4);
    assert_recovered(&report, "tool.radius_mm", 5.0, 1e-5);
    assert_recovered(&report, "workpiece.placement_error_mm[0]", 0.0, 1e-5);
    assert!(report.training_discrepancy.after.total < 1e-6);
}

/// The same file and traces give the same fit, bit for bit, in a fresh folder and when run
/// again in its own folder (which replays the generations it kept instead of rerunning
/// them).
#[test]
fn a_fit_is_the_same_on_every_run_and_after_a_resume() {
    let cell = Cell::new("deterministic", ideal_fig08(300.0));
    cell.trace("train", &[("plant.stiffness_n_per_mm", 5.5)], 8);
    let file = cell.identification(
        "deterministic",
        &["train"],
        &[],
        "generations = 2\npopulation = 4\nseed = 9",
        &[("plant.stiffness_n_per_mm", [3.0, 8.0], "scale = \"log\"")],
    );
    let (first, second) = (cell.dir.join("first"), cell.dir.join("second"));
    fit_into(&file, &first);
    fit_into(&file, &second);
    let read = |dir: &Path, name: &str| std::fs::read_to_string(dir.join(name)).unwrap();
    for name in ["report.json", "fitted.toml", "search.json"] {
        assert_eq!(read(&first, name), read(&second, name), "{name}");
    }
    let kept = read(&first, "search.json");
    std::fs::remove_file(first.join("report.json")).unwrap();
    fit_into(&file, &first);
    assert_eq!(read(&first, "report.json"), read(&second, "report.json"));
    assert_eq!(read(&first, "search.json"), kept);

    // The folder of this fit refuses a fit of another seed rather than mixing the two.
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(&file, text.replace("seed = 9", "seed = 10")).unwrap();
    let error = identify(&file, &first, jobs(), &mut |_| {}).unwrap_err();
    assert!(
        matches!(
            error,
            scorbot_sim::identify::IdentifyError::OtherIdentification { .. }
        ),
        "{error}"
    );
    assert_eq!(read(&first, "search.json"), kept);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4, .. ProptestConfig::default() })]

    /// Any cell of the ideal plant within the bounds is found: stiffness within 2 %, μ within
    /// 0.02, radius within 5 µm, offset within 10 µm, rotation within 0.01°.
    #[test]
    fn any_ideal_cell_within_the_bounds_is_found(
        stiffness in 3.5..7.5f64,
        friction in 0.05..0.3f64,
        radius in 4.95..5.05f64,
        offset_x in -0.05..0.05f64,
        offset_y in -0.05..0.05f64,
        rotation in -0.05..0.05f64,
    ) {
        let cell = Cell::new("property", ideal_fig08(300.0));
        let truth = [
            ("plant.stiffness_n_per_mm", stiffness),
            ("plant.friction", friction),
            ("tool.radius_mm", radius),
            ("workpiece.placement_error_mm[0]", offset_x),
            ("workpiece.placement_error_mm[1]", offset_y),
            ("workpiece.placement_error_deg", rotation),
        ];
        cell.trace("train", &truth, 8);
        let (report, _) = cell.identify(
            "property",
            &["train"],
            &[],
            "generations = 0",
            &[
                ("plant.stiffness_n_per_mm", [3.0, 8.0], "scale = \"log\""),
                ("plant.friction", [0.0, 0.6], ""),
                ("tool.radius_mm", [4.9, 5.1], ""),
                ("workpiece.placement_error_mm[0]", [-0.2, 0.2], ""),
                ("workpiece.placement_error_mm[1]", [-0.2, 0.2], ""),
                ("workpiece.placement_error_deg", [-0.2, 0.2], ""),
            ],
        );
        assert_recovered(&report, "plant.stiffness_n_per_mm", stiffness, 0.02 * stiffness);
        assert_recovered(&report, "plant.friction", friction, 0.02);
        assert_recovered(&report, "tool.radius_mm", radius, 0.005);
        assert_recovered(&report, "workpiece.placement_error_mm[0]", offset_x, 0.010);
        assert_recovered(&report, "workpiece.placement_error_mm[1]", offset_y, 0.010);
        assert_recovered(&report, "workpiece.placement_error_deg", rotation, 0.01);
    }
}

/// Every bad identification is one line on stderr naming the identification file and the
/// field (and the trace file where a trace is to blame), exit 2, and nothing written.
#[test]
fn every_bad_identification_is_one_line_naming_the_field() {
    let cell = Cell::new("bad", ideal_fig08(300.0));
    cell.trace("good", &[], 8);
    let other = cell
        .belief
        .with_changes(&[("name".to_owned(), common::text("another_part"))])
        .unwrap();
    record(&other, &cell.dir.join("other.csv"));
    let good = std::fs::read_to_string(cell.dir.join("good.csv")).unwrap();
    let without_commands: String = good
        .lines()
        .map(|line| {
            let cells: Vec<&str> = line.split(',').collect();
            let header: Vec<&str> = good.lines().next().unwrap().split(',').collect();
            cells
                .iter()
                .zip(&header)
                .filter(|(_, name)| !name.starts_with("command_"))
                .map(|(cell, _)| *cell)
                .collect::<Vec<_>>()
                .join(",")
                + "\n"
        })
        .collect();
    std::fs::write(cell.dir.join("no_commands.csv"), without_commands).unwrap();
    let short: String = good.lines().take(11).map(|l| format!("{l}\n")).collect();
    std::fs::write(cell.dir.join("short.csv"), short).unwrap();

    let stiffness: Fitted = ("plant.stiffness_n_per_mm", [3.0, 8.0], "");
    let cases: [(&str, &str, Fitted, &str); 7] = [
        ("another_scenario", "other", stiffness, "training[0]"),
        (
            "no_commands",
            "no_commands",
            stiffness,
            "no command columns",
        ),
        ("short", "short", stiffness, "at least 50"),
        (
            "unknown_key",
            "good",
            ("plant.frictoin", [0.0, 0.5], ""),
            "parameter[0].key",
        ),
        (
            "no_range",
            "good",
            ("sensor.tare", [0.0, 1.0], ""),
            "parameter[0].key",
        ),
        (
            "outside_range",
            "good",
            ("plant.stiffness_n_per_mm", [0.001, 8.0], ""),
            "parameter[0].bounds",
        ),
        (
            "not_the_cell",
            "good",
            ("controller.pi.kp_mm_s_per_n", [1.0, 8.0], ""),
            "parameter[0].key",
        ),
    ];
    for (name, trace, parameter, needle) in cases {
        let file = cell.identification(name, &[trace], &[], "", &[parameter]);
        let out = cell.dir.join(format!("{name}_out"));
        let output = common::scorbot(&[
            "identify",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{name}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: one line: {err}");
        assert!(
            err.contains(file.to_str().unwrap()),
            "{name}: names the file: {err}"
        );
        assert!(err.contains(needle), "{name}: names {needle:?}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(!out.exists(), "{name}: wrote {}", out.display());
    }
}
