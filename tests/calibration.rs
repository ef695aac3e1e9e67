//! Calibration errors: the radius and the stiffness radius compensation assumes, apart from
//! the true ones the plant has. On the ideal plant the rebuilt wall moves by exactly what the
//! error predicts.

use std::path::Path;

use scorbot_sim::replay::replay;
use scorbot_sim::scenario::{PlantKind, Scenario};

fn fig08_ideal(calibrate: impl FnOnce(&mut scorbot_sim::scenario::ScenarioSpec)) -> f64 {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_path.toml");
    let mut spec = Scenario::load(&path).unwrap().spec;
    spec.plant.kind = PlantKind::Ideal;
    calibrate(&mut spec);
    let scenario = Scenario::from_spec(&path, spec).unwrap();
    let run = replay(&scenario, &mut ()).unwrap().remove(0);
    assert!(run.metrics.completed);
    run.metrics.path.rms_error_away_from_sharp_corners_mm
}

#[test]
fn a_radius_calibrated_0_05_mm_large_moves_the_rebuilt_wall_0_05_mm() {
    let exact = fig08_ideal(|_| {});
    assert!(exact < 1e-3, "{exact}");
    let off = fig08_ideal(|spec| spec.tool.calibrated_radius_mm = Some(5.05));
    assert!((off - 0.05).abs() < 1e-3, "{off} mm");
}

#[test]
fn a_stiffness_believed_20_percent_soft_takes_out_a_quarter_more_compliance() {
    // c = 1/(0.8 k): the compensation moves the wall by (1/0.8 − 1)·F/k = 0.25 · 1.0787 mm.
    let off = fig08_ideal(|spec| spec.plant.calibrated_stiffness_n_per_mm = Some(4.0));
    let expected = 0.25 * 5.393_657_5 / 5.0;
    assert!(
        (off - expected).abs() < 0.01,
        "{off} mm, expected {expected} mm"
    );
}
