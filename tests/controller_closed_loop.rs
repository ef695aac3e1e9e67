//! The tracking law closed around the ideal spring plant (F = k·penetration) against exact,
//! analytic pockets defined here: a circle, a square with sharp corners, and a square with a
//! convex half-disc bump. No physics engine, no workpiece module: the geometry below is the
//! independent expectation.

use nalgebra::{Point2, Vector2};
use scorbot_sim::controller::{
    ControlStep, FinishReason, FuzzySets, FuzzyStepLaw, LoopClosure, Phase, StepLaw,
    TrackingConfig, TrackingController, TravelDirection,
};
use scorbot_sim::plant::{SpringWallPlant, Wall};

const TOOL_RADIUS: f64 = 0.005;
const STIFFNESS: f64 = 5000.0;

/// A circular pocket.
struct Circle {
    centre: Point2<f64>,
    radius: f64,
}

impl Wall for Circle {
    fn penetration(&self, p: Point2<f64>, r: f64) -> Vector2<f64> {
        let outward = p - self.centre;
        let depth = r - (self.radius - outward.norm());
        if depth > 0.0 {
            -outward.normalize() * depth
        } else {
            Vector2::zeros()
        }
    }
}

/// An axis-aligned square pocket of half-side `half` centred on the origin, sharp corners.
struct Square {
    half: f64,
}

impl Wall for Square {
    fn penetration(&self, p: Point2<f64>, r: f64) -> Vector2<f64> {
        // Each wall is a plane; a ball in a corner touches two of them.
        let walls = [
            (p.x - -self.half, Vector2::x()),
            (self.half - p.x, -Vector2::x()),
            (p.y - -self.half, Vector2::y()),
            (self.half - p.y, -Vector2::y()),
        ];
        walls
            .iter()
            .filter(|(distance, _)| *distance < r)
            .map(|(distance, normal)| normal * (r - distance))
            .sum()
    }
}

/// The square pocket with a solid half-disc of radius `bump` standing on the middle of its
/// bottom wall: a convex arc for the tool, met at right angles by the wall on both sides.
struct SquareWithBump {
    square: Square,
    bump: f64,
}

impl Wall for SquareWithBump {
    fn penetration(&self, p: Point2<f64>, r: f64) -> Vector2<f64> {
        let half = self.square.half;
        let mut total = Vector2::zeros();
        // Left, right and top walls as in the square.
        for (distance, normal) in [
            (p.x + half, Vector2::x()),
            (half - p.x, -Vector2::x()),
            (half - p.y, -Vector2::y()),
        ] {
            if distance < r {
                total += normal * (r - distance);
            }
        }
        // The bottom wall exists only beside the bump; its closest point must be inside it.
        if p.x.abs() > self.bump && p.y + half < r {
            total += Vector2::y() * (r - (p.y + half));
        }
        // The bump: closest point on the upper half circle.
        let centre = Point2::new(0.0, -half);
        let from_centre = p - centre;
        let distance = from_centre.norm() - self.bump;
        if from_centre.y >= 0.0 && distance < r {
            total += from_centre.normalize() * (r - distance);
        }
        total
    }
}

struct Run {
    steps: Vec<ControlStep>,
    positions: Vec<Point2<f64>>,
}

fn run<W: Wall>(wall: W, start: Point2<f64>, config: TrackingConfig, max_steps: usize) -> Run {
    let law = StepLaw::Fuzzy(FuzzyStepLaw::new(FuzzySets::default()).unwrap());
    let mut controller = TrackingController::new(config, law).unwrap();
    let mut plant = SpringWallPlant::new(wall, STIFFNESS, TOOL_RADIUS, start);
    let mut steps = Vec::new();
    let mut positions = Vec::new();
    for _ in 0..max_steps {
        positions.push(plant.tool_centre_t());
        let (_, step) = controller.cycle(&mut plant).unwrap();
        steps.push(step);
        if step.phase.is_terminal() {
            break;
        }
    }
    Run { steps, positions }
}

fn config(direction: TravelDirection, search: Vector2<f64>) -> TrackingConfig {
    TrackingConfig {
        direction,
        search_direction_t: search,
        loop_closure: LoopClosure {
            close_distance_m: 0.001,
            arm_distance_m: 0.010,
            ..LoopClosure::default()
        },
        ..TrackingConfig::default()
    }
}

/// Path length after first contact within which the contact transient has settled, m.
const TRANSIENT_M: f64 = 0.005;

/// RMS of the force error over the settled tracking steps that `keep` selects by tool
/// position.
fn rms_error(run: &Run, keep: impl Fn(Point2<f64>) -> bool) -> (f64, usize) {
    let errors: Vec<f64> = run
        .steps
        .iter()
        .zip(&run.positions)
        .filter(|(s, p)| s.phase == Phase::Tracking && s.travelled_m > TRANSIENT_M && keep(**p))
        .map(|(s, _)| s.error_n)
        .collect();
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    (rms, errors.len())
}

fn assert_closed(run: &Run, expected_perimeter: f64) {
    let last = run.steps.last().unwrap();
    assert_eq!(
        last.phase,
        Phase::Finished(FinishReason::LoopClosed),
        "ended {:?} at t = {} s",
        last.phase,
        last.time_s
    );
    // The tool-centre path length must match the exact offset path within 2 %.
    let travelled = last.travelled_m;
    assert!(
        (travelled - expected_perimeter).abs() < 0.02 * expected_perimeter,
        "travelled {travelled} m, offset perimeter {expected_perimeter} m"
    );
}

/// First contact must come from free space: a stretch of approach, then tracking.
fn assert_approached(run: &Run) {
    assert_eq!(run.steps[0].phase, Phase::Approach);
    assert!(run.steps.iter().any(|s| s.phase == Phase::Tracking));
}

#[test]
fn circle_pocket_is_traced_both_ways_at_the_set_point() {
    let circle = || Circle {
        centre: Point2::new(0.0, 0.0),
        radius: 0.030,
    };
    for direction in [
        TravelDirection::CounterClockwise,
        TravelDirection::Clockwise,
    ] {
        let run = run(
            circle(),
            Point2::origin(),
            config(direction, -Vector2::y()),
            20_000,
        );
        assert_approached(&run);
        // Ideal offset path: a circle of radius R - r, minus the deflection F/k.
        let deflection = TrackingConfig::default().setpoint_n / STIFFNESS;
        assert_closed(
            &run,
            std::f64::consts::TAU * (0.030 - TOOL_RADIUS + deflection),
        );
        let (rms, _) = rms_error(&run, |_| true);
        // At the set point the law dithers by one S centroid (3.3 µm) each period: ±0.017 N
        // at 5 kN/m. 0.048 N is the MuJoCo bar.
        assert!(rms < 0.048, "{direction:?}: force RMS error {rms} N");
        // The tool really went round the right way: the signed swept angle is ±2π.
        let swept: f64 = run
            .positions
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0].coords, w[1].coords);
                if a.norm() < 1e-3 || b.norm() < 1e-3 {
                    0.0
                } else {
                    a.perp(&b).atan2(a.dot(&b))
                }
            })
            .sum();
        let expected = match direction {
            TravelDirection::CounterClockwise => std::f64::consts::TAU,
            TravelDirection::Clockwise => -std::f64::consts::TAU,
        };
        assert!(
            (swept - expected).abs() < 0.05,
            "{direction:?}: swept {swept} rad"
        );
    }
}

#[test]
fn square_pocket_with_sharp_corners_is_traced_both_ways() {
    let half = 0.040;
    for direction in [
        TravelDirection::CounterClockwise,
        TravelDirection::Clockwise,
    ] {
        let run = run(
            Square { half },
            Point2::new(0.01, 0.0),
            config(direction, -Vector2::y()),
            40_000,
        );
        assert_approached(&run);
        // The centre runs on a square of half-side half - r + F/k, sharp corners.
        let inset = half - TOOL_RADIUS + TrackingConfig::default().setpoint_n / STIFFNESS;
        assert_closed(&run, 8.0 * inset);
        // On the walls, away from the corners (5 mm clear), the force holds the set point.
        let (rms, count) = rms_error(&run, |p| {
            p.x.abs() < inset - 0.005 || p.y.abs() < inset - 0.005
        });
        assert!(count > 1000, "{count} samples on the walls");
        assert!(
            rms < 0.048,
            "{direction:?}: force RMS error on the walls {rms} N"
        );
        // The corners are survived: contact is never lost for long and the force stays far
        // below the safety limit.
        let peak = run.steps.iter().map(|s| s.force_n).fold(0.0, f64::max);
        assert!(peak < 12.0, "{direction:?}: peak force {peak} N");
    }
}

#[test]
fn pocket_with_a_convex_bump_is_traced_both_ways() {
    let (half, bump) = (0.040, 0.015);
    for direction in [
        TravelDirection::CounterClockwise,
        TravelDirection::Clockwise,
    ] {
        let wall = SquareWithBump {
            square: Square { half },
            bump,
        };
        // Start above the bump's left flank and search straight down to the bottom wall.
        let run = run(
            wall,
            Point2::new(-0.028, 0.0),
            config(direction, -Vector2::y()),
            40_000,
        );
        assert_approached(&run);
        let deflection = TrackingConfig::default().setpoint_n / STIFFNESS;
        let inset = half - TOOL_RADIUS + deflection;
        // Exact offset path: the square's, with the stretch of the bottom offset line that
        // passes the bump replaced by the arc of radius rho = bump + r' it meets at
        // x = ±sqrt(rho² - r'²), from angle asin(r'/rho) to π - asin(r'/rho); r' = r - F/k.
        let r_eff = TOOL_RADIUS - deflection;
        let rho = bump + r_eff;
        let theta0 = (r_eff / rho).asin();
        let perimeter = 8.0 * inset - 2.0 * (rho * rho - r_eff * r_eff).sqrt()
            + rho * (std::f64::consts::PI - 2.0 * theta0);
        assert_closed(&run, perimeter);
        // On the bump, away from where it meets the wall, the force holds the set point.
        let centre = Point2::new(0.0, -half);
        let (rms, count) = rms_error(&run, |p| {
            let v = p - centre;
            v.norm() < bump + 0.008 && v.y > 0.006
        });
        assert!(count > 200, "{count} samples on the bump");
        assert!(
            rms < 0.048,
            "{direction:?}: force RMS error on the bump {rms} N"
        );
    }
}

#[test]
fn no_wall_within_reach_is_a_safety_stop_not_a_hang() {
    let circle = Circle {
        centre: Point2::new(0.0, 0.0),
        radius: 0.5,
    };
    let run = run(
        circle,
        Point2::origin(),
        config(TravelDirection::CounterClockwise, -Vector2::y()),
        100_000,
    );
    let last = run.steps.last().unwrap();
    assert!(
        matches!(
            last.phase,
            Phase::Stopped(scorbot_sim::controller::StopReason::NoContactFound { .. })
        ),
        "{:?}",
        last.phase
    );
    assert_eq!(last.command.displacement_t, nalgebra::Vector3::zeros());
}
