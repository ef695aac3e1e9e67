//! Ground truth of the workpiece contours against independent expectations: hand-computed
//! perimeters and closest points, and brute-force dense sampling.

use std::f64::consts::PI;

use nalgebra::Point2;
use proptest::prelude::*;
use scorbot_sim::workpiece::{BUILTIN_NAMES, Contour, Turn, builtin};

/// Millimetres to metres.
fn mm(v: f64) -> f64 {
    v / 1000.0
}

/// A point given in millimetres.
fn pmm(x: f64, y: f64) -> Point2<f64> {
    Point2::new(mm(x), mm(y))
}

fn contour(name: &str) -> Contour {
    builtin(name).unwrap_or_else(|| panic!("built-in {name} must build"))
}

#[test]
fn every_builtin_builds_and_fits_the_paper_tool() {
    for name in BUILTIN_NAMES {
        let c = contour(name);
        c.offset_inward(mm(5.0))
            .unwrap_or_else(|e| panic!("{name}: 5 mm tool path: {e}"));
    }
    assert!(builtin("no_such_part").is_none());
}

#[test]
fn perimeters_match_hand_computation() {
    let quarter = |r: f64| 0.5 * PI * r;
    // paper_fig8: straights 100 (bottom, from x=20 to A) + 40 (A up to B) + 25 (B to C)
    // + 5 (C to D) + 27 (D to E) + 67 (E down to the r 20 start corner), plus quarter arcs
    // B r10, C r15, D r30, E r13 and the start corner r20.
    let fig8 = 100.0
        + 40.0
        + 25.0
        + 5.0
        + 27.0
        + 67.0
        + quarter(10.0)
        + quarter(15.0)
        + quarter(30.0)
        + quarter(13.0)
        + quarter(20.0);
    // The 100 mm square parts: the feature at (100,0), three r20 corners, and straights
    // (two runs next to the feature, plus 60 + 60 between the r20 corners).
    let square_top = 60.0 + 60.0 + 3.0 * quarter(20.0);
    let feature_a = 80.0 + 80.0 + square_top;
    let feature_b = 70.0 + quarter(10.0) + 70.0 + square_top;
    let feature_d = 50.0 + quarter(30.0) + 50.0 + square_top;
    let feature_e = 67.0 + quarter(13.0) + 67.0 + square_top;
    // feature_c: L pocket 140 x 140 with 60 wide arms: straights 100 + 20 + 45 + 45 + 20 + 100,
    // five r20 concave quarters and the r15 convex quarter C.
    let feature_c = 100.0 + 20.0 + 45.0 + 45.0 + 20.0 + 100.0 + 5.0 * quarter(20.0) + quarter(15.0);
    for (name, expected_mm) in [
        ("paper_fig8", fig8),
        ("feature_a", feature_a),
        ("feature_b", feature_b),
        ("feature_c", feature_c),
        ("feature_d", feature_d),
        ("feature_e", feature_e),
    ] {
        let got = contour(name).perimeter();
        assert!(
            (got - mm(expected_mm)).abs() < 1e-12,
            "{name}: perimeter {got} m, hand computation {expected_mm} mm"
        );
    }
    assert!((fig8 - (264.0 + 44.0 * PI)).abs() < 1e-12);
}

#[test]
fn paper_fig8_features_in_order_with_their_turns() {
    let c = contour("paper_fig8");
    let names: Vec<&str> = c.features().iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["A", "B", "C", "D", "E"]);
    let turns: Vec<Turn> = c.features().iter().map(|f| f.turn).collect();
    assert_eq!(
        turns,
        [
            Turn::Concave,
            Turn::Concave,
            Turn::Convex,
            Turn::Concave,
            Turn::Concave
        ]
    );
    let a = c.feature("A").expect("A exists");
    assert!((a.s_start - mm(100.0)).abs() < 1e-12 && a.s_start == a.s_end);
    let b = c.feature("B").expect("B exists");
    assert!((b.s_start - mm(140.0)).abs() < 1e-12);
    assert!((b.s_end - mm(140.0 + 5.0 * PI)).abs() < 1e-12);
    // Window: 9 mm after A is A; 20 mm after A is 20 mm from both A and B: none at 10 mm.
    let w = mm(10.0);
    assert_eq!(
        c.feature_at(mm(109.0), w).map(|f| f.name.as_str()),
        Some("A")
    );
    assert_eq!(c.feature_at(mm(120.0), w), None);
    assert_eq!(
        c.feature_at(mm(131.0), w).map(|f| f.name.as_str()),
        Some("B")
    );
    assert_eq!(
        c.feature_near(pmm(119.0, 2.0), w).map(|f| f.name.as_str()),
        Some("A")
    );
    // Across the start: E ends at s = 140+5π+25+7.5π+5+15π+27+6.5π; the start is 67+10π later.
    assert_eq!(c.feature_at(mm(-1.0), w), None);
    for name in ["a", "b", "c", "d", "e"] {
        let part = contour(&format!("feature_{name}"));
        assert_eq!(part.features().len(), 1, "feature_{name} has one feature");
        assert_eq!(part.features()[0].name, name.to_uppercase());
    }
}

/// (probe, closest point if unique, distance, signed distance), all in mm.
type Probe = ((f64, f64), Option<(f64, f64)>, f64, f64);

#[test]
fn closest_points_of_paper_fig8_at_hand_picked_probes() {
    let c = contour("paper_fig8");
    // |(75,45) − C centre (85,65)| = √500; |(80,55) − C centre| = √125.
    let probes: [Probe; 8] = [
        ((60.0, 10.0), Some((60.0, 0.0)), 10.0, -10.0),
        (
            (130.0, -10.0),
            Some((120.0, 0.0)),
            200f64.sqrt(),
            200f64.sqrt(),
        ),
        ((110.0, 40.0), None, 10.0, -10.0),
        ((85.0, 65.0), None, 15.0, 15.0),
        ((13.0, 87.0), None, 13.0, -13.0),
        ((40.0, 70.0), None, 30.0, -30.0),
        (
            (75.0, 45.0),
            None,
            500f64.sqrt() - 15.0,
            -(500f64.sqrt() - 15.0),
        ),
        (
            (80.0, 55.0),
            None,
            15.0 - 125f64.sqrt(),
            15.0 - 125f64.sqrt(),
        ),
    ];
    for ((px, py), point, distance, signed) in probes {
        let cp = c.closest_point(pmm(px, py));
        assert!(
            (cp.distance - mm(distance)).abs() < 1e-12,
            "({px}, {py}): distance {} mm, expected {distance}",
            cp.distance * 1000.0
        );
        assert!(
            (cp.signed_distance - mm(signed)).abs() < 1e-12,
            "({px}, {py}) sign"
        );
        if let Some((qx, qy)) = point {
            assert!(
                (cp.point - pmm(qx, qy)).norm() < 1e-12,
                "({px}, {py}) point"
            );
        }
        let on = c.point_at(cp.s).position;
        assert!(
            (on - cp.point).norm() < 1e-12,
            "({px}, {py}): s maps back to the point"
        );
    }
    // Beyond A the vertex is the closest point and belongs to the corner segment 1.
    let cp = c.closest_point(pmm(130.0, -10.0));
    assert_eq!(cp.segment, 1);
    assert!((cp.s - mm(100.0)).abs() < 1e-12);
    // Closest point of (80,55) (in the material, inside C's disc) lies on C radially.
    let cp = c.closest_point(pmm(80.0, 55.0));
    let centre = pmm(85.0, 65.0);
    assert!(((cp.point - centre).norm() - mm(15.0)).abs() < 1e-12);
    assert_eq!(c.segments()[cp.segment].name.as_deref(), Some("C"));
}

#[test]
fn point_at_walks_the_paper_fig8_vertices() {
    let c = contour("paper_fig8");
    let p = c.point_at(0.0);
    assert!((p.position - pmm(20.0, 0.0)).norm() < 1e-15);
    assert!((p.inward_normal - nalgebra::Vector2::new(0.0, 1.0)).norm() < 1e-15);
    let at_b_end = c.point_at(mm(140.0 + 5.0 * PI));
    assert!((at_b_end.position - pmm(110.0, 50.0)).norm() < 1e-12);
    assert!((at_b_end.tangent - nalgebra::Vector2::new(-1.0, 0.0)).norm() < 1e-12);
    let wrapped = c.point_at(c.perimeter() + mm(1.0));
    assert!((wrapped.position - pmm(21.0, 0.0)).norm() < 1e-12);
}

/// Dense sampling of the contour every `step` m, plus the segment ends.
fn dense_samples(c: &Contour, step: f64) -> Vec<Point2<f64>> {
    let n = (c.perimeter() / step).ceil() as usize;
    let mut out: Vec<Point2<f64>> = (0..n)
        .map(|k| c.point_at(c.perimeter() * k as f64 / n as f64).position)
        .collect();
    for i in 0..c.segments().len() {
        if let Some((s0, _)) = c.segment_span(i) {
            out.push(c.point_at(s0).position);
        }
    }
    out
}

/// Inside test by the winding of the sampled polygon (even-odd crossing count).
fn inside_polygon(poly: &[Point2<f64>], p: Point2<f64>) -> bool {
    let mut inside = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if x > p.x {
                inside = !inside;
            }
        }
    }
    inside
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// The exact closest distance equals the brute-force minimum over samples every
    /// 0.01 mm to within the sampling error (≤ half the step), never above it; the sign
    /// agrees with a point-in-polygon test of the sampled contour.
    #[test]
    fn closest_point_matches_brute_force(
        which in 0usize..BUILTIN_NAMES.len(),
        x_mm in -20.0f64..160.0,
        y_mm in -20.0f64..160.0,
    ) {
        let c = contour(BUILTIN_NAMES[which]);
        let step = mm(0.01);
        let ordered: Vec<Point2<f64>> = {
            let n = (c.perimeter() / step).ceil() as usize;
            (0..n).map(|k| c.point_at(c.perimeter() * k as f64 / n as f64).position).collect()
        };
        let samples = dense_samples(&c, step);
        let p = pmm(x_mm, y_mm);
        let brute = samples.iter().map(|q| (p - q).norm()).fold(f64::INFINITY, f64::min);
        let cp = c.closest_point(p);
        prop_assert!(cp.distance <= brute + 1e-12, "exact {} > brute {}", cp.distance, brute);
        prop_assert!(brute - cp.distance <= 0.5 * step, "exact {} brute {}", cp.distance, brute);
        prop_assert!((c.point_at(cp.s).position - cp.point).norm() < 1e-9);
        prop_assert!(((p - cp.point).norm() - cp.distance).abs() < 1e-12);
        prop_assert_eq!(cp.signed_distance.abs(), cp.distance);
        prop_assert_eq!(c.signed_distance(p), cp.signed_distance);
        if cp.distance > step {
            prop_assert_eq!(cp.signed_distance < 0.0, inside_polygon(&ordered, p));
        }
    }
}
