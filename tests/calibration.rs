//! Calibration errors: the radius and the stiffness radius compensation assumes, apart from
//! the true ones the plant has. On the ideal plant the rebuilt wall moves by exactly what the
//! error predicts. And the sensor's noise, which radius compensation passes on to the probe
//! centre through the compliance: on the realistic sensor it is what the noise and the ADC's
//! counts predict, and path smoothing keeps the share of it that white noise keeps.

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

/// The variance factor of white noise through a quadratic Savitzky–Golay fit over 2m + 1
/// evenly spaced samples, at its centre: 3(3m² + 3m − 1) / ((2m + 3)(2m + 1)(2m − 1)).
fn savitzky_golay_variance_factor(m: usize) -> f64 {
    let m = m as f64;
    3.0 * (3.0 * m * m + 3.0 * m - 1.0) / ((2.0 * m + 3.0) * (2.0 * m + 1.0) * (2.0 * m - 1.0))
}

#[test]
fn smoothing_the_probe_centre_takes_out_the_sensor_s_white_noise() {
    // fig08_friction on the rapier world with the realistic sensor. The sensor's error on
    // the probe centre p + c·F is c·(F − F_true): white noise σ plus the ADC's quantisation
    // (step Δ, Δ²/12) on each axis, c·√(2(σ² + Δ²/12)) ≈ 9.8 µm in the plane; its low-pass
    // lag and drift only add to it. Smoothed over 2m + 1 samples, white noise keeps √w₀ of
    // its RMS.
    use nalgebra::Vector2;
    use scorbot_sim::controller::{ContactSample, PathSmoothing, RadiusCompensation, Verdict};
    use scorbot_sim::report::judge;

    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_friction.toml");
    let scenario = Scenario::load(&path).unwrap();
    let run = replay(&scenario, &mut ()).unwrap().remove(0);
    assert!(run.metrics.completed);
    let rows = &run.record.rows;
    let force_channel = &scenario.sensor.force;
    let predicted_m = scenario.compensation.compliance_m_per_n
        * (2.0 * (force_channel.noise_std.powi(2) + force_channel.resolution.powi(2) / 12.0))
            .sqrt();

    let raw = judge(&run.record, &scenario.filter, &scenario.compensation);
    let wall_error_rms = |path: &scorbot_sim::report::JudgedPath| {
        let errors: Vec<f64> = path
            .samples
            .iter()
            .filter_map(|s| s.kept_point())
            .map(|p| scenario.workpiece.contour().closest_point(p).distance)
            .collect();
        (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt()
    };
    let rows_of: Vec<usize> = raw.samples.iter().map(|s| s.row).collect();
    let kept: Vec<bool> = raw
        .samples
        .iter()
        .map(|s| s.verdict == Verdict::Kept)
        .collect();
    let times: Vec<f64> = rows_of.iter().map(|&i| rows[i].time_s).collect();
    let centres_with = |force: fn(&scorbot_sim::runner::TraceRow) -> Vector2<f64>| -> Vec<_> {
        rows_of
            .iter()
            .map(|&i| {
                let sample = ContactSample {
                    tool_centre_t: rows[i].tool_centre_t.xy(),
                    force_t: force(&rows[i]),
                    wall_normal_t: None,
                };
                let centre = scenario.compensation.probe_centre(&sample).unwrap();
                centre.coords
            })
            .collect()
    };
    let measured = centres_with(|row| row.force_t.xy());
    let exact = centres_with(|row| row.true_force_t.xy());

    for m in [5, 10] {
        let half_window_s = m as f64 * scenario.period_s();
        let smoothing = PathSmoothing::new(half_window_s).unwrap();
        // The sensor's part of the error, raw and smoothed (the smoothing is linear), over
        // the samples a full window inside their stretch.
        let (measured_s, exact_s) = (
            smoothing.smooth(&times, &measured, &kept),
            smoothing.smooth(&times, &exact, &kept),
        );
        let (mut raw_sq, mut smoothed_sq, mut count) = (0.0, 0.0, 0usize);
        for k in m..rows_of.len().saturating_sub(m) {
            if kept[k - m..=k + m].iter().all(|&k| k) {
                raw_sq += (measured[k] - exact[k]).norm_squared();
                smoothed_sq += (measured_s[k] - exact_s[k]).norm_squared();
                count += 1;
            }
        }
        assert!(
            count > 2000,
            "{count} samples a window inside their stretch"
        );
        let raw_rms = (raw_sq / count as f64).sqrt();
        let ratio = (smoothed_sq / raw_sq).sqrt();
        let expected = savitzky_golay_variance_factor(m).sqrt();
        assert!(
            raw_rms >= predicted_m && raw_rms <= 1.25 * predicted_m,
            "the sensor moves the centre {raw_rms:e} m RMS, its noise predicts {predicted_m:e} m"
        );
        assert!(
            (ratio - expected).abs() <= 0.1 * expected,
            "m = {m}: smoothing keeps {ratio:.3} of the noise, white noise {expected:.3}"
        );

        // The rebuilt wall, with the filter's verdicts unchanged, comes closer to the contour.
        let compensation = RadiusCompensation {
            path_smoothing: smoothing,
            ..scenario.compensation
        };
        let smoothed = judge(&run.record, &scenario.filter, &compensation);
        assert_eq!(smoothed.report, raw.report);
        let (before, after) = (wall_error_rms(&raw), wall_error_rms(&smoothed));
        assert!(
            after < 0.7 * before,
            "m = {m}: {after:e} m RMS against {before:e} m"
        );
    }
}
