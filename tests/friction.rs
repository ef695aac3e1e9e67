//! Friction at the wall: the rapier contact against Coulomb's law, and the controller's
//! compensation against the bias friction puts into the paper's law, on the ideal plant.

use std::path::Path;

use nalgebra::Vector2;
use scorbot_sim::controller::PhaseKind;
use scorbot_sim::replay::{LawRun, replay};
use scorbot_sim::scenario::{FrictionCompensationSpec, PlantKind, Scenario, SensorKind};

const FIG07: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/scenarios/fig07_fuzzy_vs_constant.toml"
);

/// The Fig. 7 pocket's bottom wall (y = 0, from x = 0 to 160 mm), tracked by the fuzzy law for
/// `travel_mm`, with friction `mu` and the compensation `compensation`.
fn straight_wall(
    mu: f64,
    compensation: FrictionCompensationSpec,
    plant: PlantKind,
    travel_mm: f64,
) -> LawRun {
    let mut spec = Scenario::load(Path::new(FIG07)).unwrap().spec;
    spec.report.compare_laws = false;
    spec.plant.kind = plant;
    spec.plant.sensor = SensorKind::Ideal;
    spec.plant.friction = mu;
    spec.controller.friction_compensation = compensation;
    spec.controller.loop_closure.max_travel_mm = Some(travel_mm);
    let scenario = Scenario::from_spec(Path::new(FIG07), spec).unwrap();
    replay(&scenario, &mut ()).unwrap().remove(0)
}

/// A probe dragged along a straight wall at constant normal load feels Coulomb's law: the
/// wall's tangential push over its normal push is μ, and it points against the probe's
/// sliding. Ground truth from rapier's solver (normal impulses along the manifold normals
/// plus every contact point's friction impulse, over the step), the probe's sliding from its
/// true centre, on the steady middle 60 mm of a 100 mm drag.
#[test]
fn a_probe_dragged_along_a_wall_feels_mu_against_its_sliding() {
    for mu in [0.1, 0.3, 0.6] {
        let run = straight_wall(mu, FrictionCompensationSpec::None, PlantKind::Rapier, 100.0);
        let rows: Vec<_> = run
            .record
            .rows
            .iter()
            .filter(|r| r.phase == PhaseKind::Tracking)
            .collect();
        let (mut normal, mut tangential, mut worst_angle) = (0.0, 0.0, 0.0f64);
        let mut count = 0;
        for pair in rows.windows(2) {
            let x_mm = pair[1].probe_centre_t.x * 1e3;
            if !(40.0..100.0).contains(&x_mm) {
                continue;
            }
            let force = pair[1].true_force_t.xy();
            let sliding = (pair[1].probe_centre_t - pair[0].probe_centre_t).xy();
            // The wall is y = 0: its normal is +y, its tangent x.
            normal += force.y;
            tangential += force.x.abs();
            let against = -sliding.normalize();
            let friction = Vector2::new(force.x, 0.0).normalize();
            worst_angle = worst_angle.max(friction.angle(&against).to_degrees());
            count += 1;
        }
        assert!(count > 500, "{mu}: {count} samples");
        let ratio = tangential / normal;
        assert!(
            (ratio - mu).abs() <= 0.02 * mu,
            "{mu}: tangential / normal = {ratio}"
        );
        assert!(
            worst_angle <= 1.0,
            "{mu}: friction {worst_angle}° off the sliding"
        );
    }
}

/// On the ideal plant with μ = 0.3 the paper's law rebuilds a wall r(1 − cos φ) = 0.21 mm too
/// close (φ = atan 0.3, r = 5 mm) and the part feels |F| cos φ of the force the law holds
/// (which, fighting the drift of its tilted tangent, sits below the set point); with the
/// estimated compensation the rebuilt wall is exact to 5 µm (the ideal plant's force is
/// exactly F_n (n̂ − μ ŝ), so what is left is the estimate's own error) and the true normal
/// force within 2 % of the set point in RMS.
#[test]
fn the_estimated_compensation_removes_the_friction_bias_on_a_straight_wall() {
    let setpoint = 0.55 * 9.806_65;
    let phi = 0.3f64.atan();
    let none = straight_wall(0.3, FrictionCompensationSpec::None, PlantKind::Ideal, 100.0);
    let bias = 5.0 * (1.0 - phi.cos());
    let path = &none.metrics.path;
    assert!(
        (path.rms_error_mm - bias).abs() < 0.02,
        "uncompensated path RMS {} mm, expected about {bias} mm",
        path.rms_error_mm
    );
    let true_mean = none.metrics.true_force.as_ref().unwrap().normal_mean_n;
    let held = none.metrics.force.mean_n;
    assert!(
        (true_mean - held * phi.cos()).abs() < 0.01,
        "uncompensated normal force {true_mean} N, expected |F| cos φ = {}",
        held * phi.cos()
    );

    let estimated = straight_wall(
        0.3,
        FrictionCompensationSpec::Estimated,
        PlantKind::Ideal,
        100.0,
    );
    assert!(estimated.metrics.completed);
    let path = &estimated.metrics.path;
    assert!(
        path.max_error_mm <= 0.005,
        "compensated path max {} mm",
        path.max_error_mm
    );
    let true_rms = estimated
        .metrics
        .true_force
        .as_ref()
        .unwrap()
        .normal_rms_error_n;
    assert!(
        true_rms <= 0.02 * setpoint,
        "true normal force RMS error {true_rms} N"
    );
    let mu_hat = estimated.metrics.friction.mu_estimate_final;
    assert!((mu_hat - 0.3).abs() <= 0.01, "μ̂ = {mu_hat}");
}

/// A feed that never stops (a slowdown error far above any error the loop sees) gives the
/// start of the slide no rest to read μ from, so the sliding estimate must learn it with the
/// contact loaded but off its set point: until μ̂ is known the tangent leans off the wall by
/// atan μ and, at 40 mm/s round the Fig. 8 part (rapier, μ = 0.3), holds the error near a
/// quarter of the set point. The estimate must still reach μ, and the rebuilt wall lose the
/// r(1 − cos φ) = 0.21 mm bias of a normal that never learned it.
#[test]
fn a_feed_that_never_stops_still_learns_mu_from_the_slide() {
    let setpoint = 0.55 * 9.806_65;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/fig08_friction.toml");
    let mut spec = Scenario::load(Path::new(path)).unwrap().spec;
    spec.report.compare_laws = false;
    spec.plant.sensor = SensorKind::Ideal;
    assert_eq!(spec.plant.friction, 0.3);
    spec.controller.feed.max_speed_mm_s = 40.0;
    spec.controller.feed.slowdown_error_n = Some(100.0);
    let scenario = Scenario::from_spec(Path::new(path), spec).unwrap();
    let run = replay(&scenario, &mut ()).unwrap().remove(0);
    assert!(run.metrics.completed, "{:?}", run.metrics.stop_reason);
    let mu_hat = run.metrics.friction.mu_estimate_final;
    assert!((mu_hat - 0.3).abs() <= 0.01, "μ̂ = {mu_hat}");
    let away = run.metrics.path.max_error_away_from_sharp_corners_mm;
    assert!(away <= 0.01, "path away from sharp corners, max {away} mm");
    let true_rms = run.metrics.true_force.as_ref().unwrap().normal_rms_error_n;
    assert!(
        true_rms <= 0.05 * setpoint,
        "true normal force RMS error {true_rms} N"
    );
}

/// The same on a circular pocket (r 40 mm, traced all round, both directions): the bias of
/// the paper's law does not depend on the wall's curvature, and neither does the
/// compensation's removal of it.
#[test]
fn the_estimated_compensation_removes_the_friction_bias_on_a_circle() {
    let text = |direction: &str, compensation: &str| {
        format!(
            "name = \"circle\"\n[workpiece]\norigin_mm = [420.0, 0.0]\nstart_mm = [0.0, -40.0]\n\
             segments = [{{ arc_radius_mm = 40.0, sweep_deg = 360.0 }}]\n\
             [controller]\ndirection = \"{direction}\"\nfriction_compensation = \"{compensation}\"\n\
             [plant]\nkind = \"ideal\"\nfriction = 0.3\n[run]\nstart_mm = [0.0, -20.0]\n"
        )
    };
    let run = |direction: &str, compensation: &str| {
        let scenario =
            Scenario::from_toml(Path::new("circle.toml"), &text(direction, compensation)).unwrap();
        replay(&scenario, &mut ()).unwrap().remove(0)
    };
    let bias = 5.0 * (1.0 - 0.3f64.atan().cos());
    for direction in ["counter_clockwise", "clockwise"] {
        let none = run(direction, "none");
        assert!(none.metrics.completed, "{direction}");
        assert!(
            (none.metrics.path.rms_error_mm - bias).abs() < 0.02,
            "{direction}: uncompensated path RMS {} mm",
            none.metrics.path.rms_error_mm
        );
        let estimated = run(direction, "estimated");
        assert!(estimated.metrics.completed, "{direction}");
        let path = &estimated.metrics.path;
        assert!(
            path.max_error_mm <= 0.005,
            "{direction}: path max {} mm",
            path.max_error_mm
        );
        let mu_hat = estimated.metrics.friction.mu_estimate_final;
        assert!((mu_hat - 0.3).abs() <= 0.01, "{direction}: μ̂ = {mu_hat}");
    }
}

/// Before the sliding estimate is sure (20 samples after two smoothing time constants,
/// about 0.4 s), the normal is already turned by the μ read off the start of the slide: at
/// rest the force is normal to the wall, and once sliding it has turned by atan μ. On
/// rapier's contact, where friction builds over the flexure's slip (about 0.1 s while the
/// feed ramps up), the reading holds for 50 ms and the normal turns onto it at 600°/s (31° at
/// μ = 0.6 in 50 ms), the controller's normal is within 2° of the wall's (+y) from 2 mm after
/// the first contact on, for μ from 0.1 to 0.6, and the μ that steers before the estimate
/// could be sure is within 0.02 of μ. The paper's normal is atan μ off for the first 3–4 mm.
#[test]
fn the_start_of_the_slide_turns_the_normal_before_the_estimate_is_sure() {
    for mu in [0.1, 0.3, 0.6] {
        let run = straight_wall(
            mu,
            FrictionCompensationSpec::Estimated,
            PlantKind::Rapier,
            20.0,
        );
        assert!(run.metrics.completed, "{mu}");
        let rows = &run.record.rows;
        let first = rows
            .iter()
            .find(|r| r.phase == PhaseKind::Tracking)
            .expect("contact");
        let steered = rows
            .iter()
            .find(|r| r.friction.steering_mu > 0.0)
            .expect("steered");
        assert!(
            steered.friction.samples < 20,
            "{mu}: first steered by the sliding estimate ({} samples)",
            steered.friction.samples
        );
        // The steering turns onto the onset reading at a bounded rate; the last period before
        // the sliding estimate could be sure shows the reading itself.
        let onset = rows
            .iter()
            .rfind(|r| r.friction.samples < 20 && r.phase == PhaseKind::Tracking)
            .expect("tracked");
        assert!(
            (onset.friction.steering_mu - mu).abs() <= 0.02,
            "{mu}: onset reading {}",
            onset.friction.steering_mu
        );
        let wall_normal = Vector2::new(0.0, 1.0);
        let mut checked = 0;
        for row in rows.iter().filter(|r| r.phase == PhaseKind::Tracking) {
            let slid_mm = (row.tool_centre_t.x - first.tool_centre_t.x).abs() * 1e3;
            if slid_mm < 2.0 {
                continue;
            }
            let angle = row.wall_normal_t.angle(&wall_normal).to_degrees();
            assert!(
                angle <= 2.0,
                "{mu}: normal {angle}° off at {slid_mm} mm from contact"
            );
            checked += 1;
        }
        assert!(checked > 100, "{mu}: {checked} periods checked");
    }
}
