//! The testbed over the whole operating range a user can type, not only at the paper's point:
//! set point 0.2–1.5 kgf, tool radius 2–9.5 mm (the part's tightest concave arc is B, r 10),
//! contact stiffness 2–20 N/mm, feed 2–20 mm/s, control rate 50–500 Hz, both directions.
//!
//! On the ideal plant (F = kX, exact sensor) a property test draws operating points; on the
//! rapier world a small grid runs the corners that stress it most. Every run must close the
//! loop with no contact loss and no safety stop, and its errors stay within bounds derived
//! below from the sensor and the step law.

use std::path::Path;

use proptest::prelude::*;
use scorbot_sim::controller::OperatingPoint;
use scorbot_sim::replay::{LawRun, replay};
use scorbot_sim::runner::RunEnd;
use scorbot_sim::scenario::{DirectionSpec, PlantKind, Scenario, ScenarioSpec};
use scorbot_sim::units::STANDARD_GRAVITY;

/// One operating point of the range.
#[derive(Debug, Clone, Copy)]
struct Point {
    setpoint_kgf: f64,
    radius_mm: f64,
    stiffness_n_per_mm: f64,
    feed_mm_s: f64,
    rate_hz: f64,
    direction: DirectionSpec,
    /// The part's rotation about the base z axis, degrees, and its origin, mm (the ideal
    /// plant works in the part's frame, where neither matters).
    placement: (f64, [f64; 2]),
}

/// fig08's own placement.
const FIG08_PLACEMENT: (f64, [f64; 2]) = (0.0, [420.0, -60.0]);

fn fig08_spec() -> ScenarioSpec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_path.toml");
    Scenario::load(&path).unwrap().spec
}

/// fig08 at `point` on `plant`, its time limit long enough for the slowest feed.
fn scenario(point: Point, plant: PlantKind) -> Scenario {
    let mut spec = fig08_spec();
    spec.tool.radius_mm = point.radius_mm;
    spec.tool.centre_height_mm = point.radius_mm + 5.0;
    spec.controller.setpoint_kgf = point.setpoint_kgf;
    spec.controller.rate_hz = point.rate_hz;
    spec.controller.direction = point.direction;
    spec.controller.feed.max_speed_mm_s = point.feed_mm_s;
    (spec.workpiece.rotation_deg, spec.workpiece.origin_mm) = point.placement;
    spec.plant.kind = plant;
    spec.plant.stiffness_n_per_mm = point.stiffness_n_per_mm;
    spec.run.max_duration_s = 600.0;
    Scenario::from_spec(Path::new("operating_range.toml"), spec).unwrap()
}

fn run(point: Point, plant: PlantKind) -> LawRun {
    let scenario = scenario(point, plant);
    replay(&scenario, &mut ()).unwrap().remove(0)
}

/// The loop closed, with no contact loss and no safety stop.
fn assert_closed(point: Point, run: &LawRun) {
    assert!(
        matches!(run.record.end, RunEnd::Finished(_)),
        "{point:?}: {:?}",
        run.record.end
    );
    assert_eq!(run.metrics.contact_loss.count, 0, "{point:?}");
}

/// The step law's own floor at `point`: the dither of the S set, k·Δ(0⁺), N. With the sets
/// scaled to the operating point it is the paper's 0.0167 N times the set-point scale (and
/// min(1, 100 Hz/rate)).
fn dither_n(point: Point) -> f64 {
    let scenario = scenario(point, PlantKind::Ideal);
    let law = scenario
        .controller
        .law()
        .step_law()
        .expect("fig08 runs a step law");
    point.stiffness_n_per_mm * 1e3 * law.step_m(1e-9).abs()
}

/// What one control period's travel into a wall the controller cannot see yet does to the
/// force: k·v·T, N. It bounds the transients at corners and on the arcs' curvature.
fn travel_force_n(point: Point) -> f64 {
    point.stiffness_n_per_mm * point.feed_mm_s / point.rate_hz
}

/// The ideal plant's force RMS bound over the loop: the dither, plus one period's travel
/// force for the transients at corners and on arcs, plus 0.2 % of the set point for their
/// slow decay where the scaled law's gain is low (a soft contact at a high set point keeps
/// the paper's steps, so its gain drops to k/(s_F·5 kN/m) of the paper's: 0.15 at 1.5 kgf on
/// 2 N/mm). Over 200 drawn points the worst run came to 0.006 % of the set point above the
/// first two terms.
fn ideal_force_rms_bound_n(point: Point) -> f64 {
    dither_n(point) + travel_force_n(point) + 0.002 * point.setpoint_kgf * STANDARD_GRAVITY
}

fn point_strategy() -> impl Strategy<Value = Point> {
    (
        0.2f64..1.5,
        2.0f64..9.5,
        2.0f64..20.0,
        2.0f64..20.0,
        50.0f64..500.0,
        any::<bool>(),
    )
        .prop_map(
            |(setpoint_kgf, radius_mm, stiffness, feed, rate, ccw)| Point {
                setpoint_kgf,
                radius_mm,
                stiffness_n_per_mm: stiffness,
                feed_mm_s: feed,
                rate_hz: rate,
                direction: if ccw {
                    DirectionSpec::CounterClockwise
                } else {
                    DirectionSpec::Clockwise
                },
                placement: FIG08_PLACEMENT,
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// The ideal plant's force is exactly k·depth along the exact wall normal, so every kept
    /// sample compensates onto the exact wall up to rounding: 1 µm away from sharp corners
    /// (where the probe touches two walls at once) is a bound with nothing to absorb.
    #[test]
    fn the_ideal_plant_closes_every_loop_of_the_range(point in point_strategy()) {
        let run = run(point, PlantKind::Ideal);
        assert_closed(point, &run);
        let force_rms = run.metrics.force.rms_error_n;
        prop_assert!(force_rms <= ideal_force_rms_bound_n(point),
            "{point:?}: force RMS {force_rms} N > {} N", ideal_force_rms_bound_n(point));
        let path_max = run.metrics.path.max_error_away_from_sharp_corners_mm;
        prop_assert!(path_max <= 1e-3, "{point:?}: path max {path_max} mm");
    }

    /// The scaled fuzzy sets regulate the contact without overshoot over the whole range:
    /// k·Δ(e)/|e| within (0, 1) for |e| above the scaled floor.
    #[test]
    fn the_scaled_sets_never_overshoot(point in point_strategy()) {
        let scenario = scenario(point, PlantKind::Ideal);
        let Some(scorbot_sim::controller::StepLaw::Fuzzy(law)) = scenario.controller.law().step_law() else {
            panic!("fig08 runs the fuzzy law");
        };
        let operating = OperatingPoint {
            setpoint_n: point.setpoint_kgf * STANDARD_GRAVITY,
            stiffness_n_per_m: point.stiffness_n_per_mm * 1e3,
            rate_hz: point.rate_hz,
        };
        let gain = law.gain_range(operating.stiffness_n_per_m, operating.gain_floor_n());
        prop_assert!(gain.is_overshoot_free(), "{point:?}: {gain:?}");
    }
}

/// Defect of the old loop closure: the settled tool sits F/k deeper than where the force first
/// crossed the threshold; at 1.5 kgf on a 2 N/mm contact that is 7 mm, and the loop never
/// closed within 1 mm of the first-contact point. Both plants must close it now.
#[test]
fn a_high_set_point_on_a_soft_contact_closes_the_loop_on_both_plants() {
    let point = Point {
        setpoint_kgf: 1.5,
        radius_mm: 5.0,
        stiffness_n_per_mm: 2.0,
        feed_mm_s: 10.0,
        rate_hz: 100.0,
        direction: DirectionSpec::CounterClockwise,
        placement: FIG08_PLACEMENT,
    };
    for plant in [PlantKind::Ideal, PlantKind::Rapier] {
        let run = run(point, plant);
        assert_closed(point, &run);
        // One lap: the tool-centre path at the set-point depth is about 370 mm, at most
        // 10 mm/s; a second lap would take 37 s more.
        assert!(
            run.metrics.sim_time_s < 60.0,
            "{plant:?}: {}",
            run.metrics.sim_time_s
        );
    }
}

/// The rapier world at the corners of the range that stress it most. Bounds (realistic
/// sensor): the force RMS error stays within the sensor floor (0.01 kgf quantisation,
/// 0.028 N RMS, and 0.02 N of noise: 0.035 N), plus the ideal plant's bound for the same
/// point (dither and travel force), plus 2 % of the set point for the arm's own dynamics
/// (servo lag and the flexure's mode, which scale with the force held). The path away from
/// sharp corners: a kept sample's reading is off by at most half a count (0.049 N) plus four
/// standard deviations of noise (0.08 N), which the compensation turns into (0.049 +
/// 0.08) N / k of radius, plus 10 µm for the solver (the probe's penetration, about 1 µm;
/// its tilt under the contact torque, under 1 µm per 5 N; the faceted arcs).
#[test]
fn the_rapier_world_holds_at_the_corners_of_the_range() {
    let base = Point {
        setpoint_kgf: 0.55,
        radius_mm: 5.0,
        stiffness_n_per_mm: 5.0,
        feed_mm_s: 10.0,
        rate_hz: 100.0,
        direction: DirectionSpec::CounterClockwise,
        placement: FIG08_PLACEMENT,
    };
    let grid = [
        Point {
            radius_mm: 3.0,
            ..base
        },
        Point {
            radius_mm: 8.0,
            direction: DirectionSpec::Clockwise,
            ..base
        },
        Point {
            setpoint_kgf: 0.2,
            stiffness_n_per_mm: 20.0,
            ..base
        },
        Point {
            setpoint_kgf: 1.5,
            feed_mm_s: 20.0,
            rate_hz: 50.0,
            ..base
        },
        Point {
            stiffness_n_per_mm: 2.0,
            rate_hz: 500.0,
            feed_mm_s: 20.0,
            ..base
        },
        Point {
            placement: (90.0, [480.0, -60.0]),
            rate_hz: 300.0,
            ..base
        },
        Point {
            placement: (225.0, [520.0, 70.0]),
            direction: DirectionSpec::Clockwise,
            ..base
        },
    ];
    for point in grid {
        let run = run(point, PlantKind::Rapier);
        assert_closed(point, &run);
        let setpoint_n = point.setpoint_kgf * STANDARD_GRAVITY;
        let bound = 0.035 + ideal_force_rms_bound_n(point) + 0.02 * setpoint_n;
        let force_rms = run.metrics.force.rms_error_n;
        assert!(
            force_rms <= bound,
            "{point:?}: force RMS {force_rms} N > {bound} N"
        );
        let path_bound_mm = (0.049 + 0.08) / point.stiffness_n_per_mm + 0.01;
        let path_max = run.metrics.path.max_error_away_from_sharp_corners_mm;
        assert!(
            path_max <= path_bound_mm,
            "{point:?}: path max {path_max} mm > {path_bound_mm} mm"
        );
        println!(
            "{point:?}: {:.2} s, force RMS {force_rms:.4} N (bound {bound:.4}), path max {path_max:.4} mm (bound {path_bound_mm:.4})",
            run.metrics.sim_time_s
        );
    }
}
