//! The ideal tool-centre path (`Contour::offset_inward`) against closed forms.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::Point2;
use scorbot_sim::workpiece::{Contour, Segment, SegmentKind, WorkpieceError, builtin};

fn mm(v: f64) -> f64 {
    v / 1000.0
}

fn pmm(x: f64, y: f64) -> Point2<f64> {
    Point2::new(mm(x), mm(y))
}

/// A square pocket of side `a_mm` with sharp corners, counter-clockwise from (0,0).
fn square(a_mm: f64) -> Contour {
    let mut segments = Vec::new();
    for _ in 0..4 {
        segments.push(Segment::line(mm(a_mm)));
        segments.push(Segment::corner(FRAC_PI_2));
    }
    Contour::new(Point2::origin(), 0.0, segments).expect("square is valid")
}

#[test]
fn circle_offsets_to_the_smaller_circle() {
    // Circle of radius R = 50 mm centred at (0, 50): R − r = 45 mm for a 5 mm ball.
    let circle =
        Contour::new(Point2::origin(), 0.0, vec![Segment::arc(mm(50.0), TAU)]).expect("valid");
    let path = circle.offset_inward(mm(5.0)).expect("fits");
    assert!((path.perimeter() - TAU * mm(45.0)).abs() < 1e-12);
    let cp = path.closest_point(pmm(0.0, 50.0));
    assert!((cp.distance - mm(45.0)).abs() < 1e-12);
    assert!((path.signed_distance(pmm(0.0, 50.0)) + mm(45.0)).abs() < 1e-12);
    assert!((path.point_at(0.0).position - pmm(0.0, 5.0)).norm() < 1e-12);
    // A ball exactly the size of the circle leaves no path but a point: rejected as a cusp.
    assert!(matches!(
        circle.offset_inward(mm(50.0)),
        Err(WorkpieceError::ToolPathCusp { index: 0, .. })
    ));
}

#[test]
fn square_offsets_to_the_smaller_square_with_sharp_corners() {
    // Side a = 100 mm, r = 5 mm → side a − 2r = 90 mm, corners at (5,5) … (95,95).
    let path = square(100.0).offset_inward(mm(5.0)).expect("fits");
    assert!((path.perimeter() - 4.0 * mm(90.0)).abs() < 1e-12);
    let corners = path
        .segments()
        .iter()
        .filter(|s| match s.kind {
            SegmentKind::Corner { angle } => (angle - FRAC_PI_2).abs() < 1e-12,
            _ => false,
        })
        .count();
    assert_eq!(corners, 4);
    assert!((path.point_at(0.0).position - pmm(5.0, 5.0)).norm() < 1e-12);
    assert!((path.point_at(mm(90.0)).position - pmm(95.0, 5.0)).norm() < 1e-12);
    assert!((path.signed_distance(pmm(50.0, 50.0)) + mm(45.0)).abs() < 1e-12);
    // The corner of the path is 5 mm from both walls: the ball touches both there.
    let wall = square(100.0);
    let corner = path.point_at(mm(90.0)).position;
    assert!((wall.closest_point(corner).distance - mm(5.0)).abs() < 1e-12);
}

#[test]
fn paper_fig8_tool_path_closed_form() {
    let path = builtin("paper_fig8")
        .expect("built-in")
        .offset_inward(mm(5.0))
        .expect("fits");
    // Straights: bottom y=5 from x=20 to the A corner point (115,5): 95; x=115 up to the
    // B arc: 35; y=45 from 110 to 85: 25; x=65 from 65 to 70: 5; y=95 from 40 to 13: 27;
    // x=5 from 87 to 20: 67. Quarter arcs: B 10−5, C 15+5, D 30−5, E 13−5, start 20−5.
    let expected = 95.0
        + 35.0
        + 25.0
        + 5.0
        + 27.0
        + 67.0
        + 0.5 * PI * ((10.0 - 5.0) + (15.0 + 5.0) + (30.0 - 5.0) + (13.0 - 5.0) + (20.0 - 5.0));
    assert!((path.perimeter() - mm(expected)).abs() < 1e-12);
    let names: Vec<&str> = path.features().iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["A", "B", "C", "D", "E"]);
    let a = path.feature("A").expect("A");
    assert!((path.point_at(a.s_start).position - pmm(115.0, 5.0)).norm() < 1e-12);
    // Every path point is exactly one tool radius from the wall.
    let wall = builtin("paper_fig8").expect("built-in");
    for k in 0..2000 {
        let p = path.point_at(path.perimeter() * k as f64 / 2000.0).position;
        let d = wall.closest_point(p);
        assert!(
            (d.distance - mm(5.0)).abs() < 1e-12,
            "k={k}: {}",
            d.distance
        );
        assert!(d.signed_distance < 0.0);
    }
}

#[test]
fn sharp_convex_vertex_becomes_an_arc_of_the_tool_radius() {
    // The Fig. 8 L with all corners sharp: (0,0) (120,0) (120,50) (70,50) (70,100) (0,100).
    let segments = vec![
        Segment::line(mm(120.0)),
        Segment::corner(FRAC_PI_2),
        Segment::line(mm(50.0)),
        Segment::corner(FRAC_PI_2),
        Segment::line(mm(50.0)),
        Segment::corner(-FRAC_PI_2).named("C"),
        Segment::line(mm(50.0)),
        Segment::corner(FRAC_PI_2),
        Segment::line(mm(70.0)),
        Segment::corner(FRAC_PI_2),
        Segment::line(mm(100.0)),
        Segment::corner(FRAC_PI_2),
    ];
    let wall = Contour::new(Point2::origin(), 0.0, segments).expect("valid");
    let path = wall.offset_inward(mm(5.0)).expect("fits");
    // Straights 110 + 40 + 45 + 45 + 60 + 90 and a quarter circle of r 5 round (70,50).
    let expected = 110.0 + 40.0 + 45.0 + 45.0 + 60.0 + 90.0 + 0.5 * PI * 5.0;
    assert!((path.perimeter() - mm(expected)).abs() < 1e-12);
    let c = path.feature("C").expect("C is kept");
    let seg = &path.segments()[c.segment];
    match seg.kind {
        SegmentKind::Arc { radius, sweep } => {
            assert!((radius - mm(5.0)).abs() < 1e-15);
            assert!((sweep + FRAC_PI_2).abs() < 1e-12);
        }
        other => panic!("C should be an arc, got {other:?}"),
    }
    let mid = path.point_at(0.5 * (c.s_start + c.s_end)).position;
    assert!(((mid - pmm(70.0, 50.0)).norm() - mm(5.0)).abs() < 1e-12);
}

#[test]
fn concave_arc_as_tight_as_the_tool_becomes_a_corner() {
    // feature_b's B has r 10; with a 10 mm ball its centre path has a sharp 90° corner.
    let path = builtin("feature_b")
        .expect("built-in")
        .offset_inward(mm(10.0))
        .expect("fits");
    let b = path.feature("B").expect("B is kept");
    match path.segments()[b.segment].kind {
        SegmentKind::Corner { angle } => assert!((angle - FRAC_PI_2).abs() < 1e-9),
        other => panic!("B should be a corner, got {other:?}"),
    }
    assert!((path.point_at(b.s_start).position - pmm(90.0, 10.0)).norm() < 1e-12);
}

#[test]
fn too_small_features_are_named() {
    // Concave arc r 4 with a 5 mm tool.
    let mut segments = vec![Segment::line(mm(96.0)), Segment::arc(mm(4.0), FRAC_PI_2)];
    for _ in 0..3 {
        segments.push(Segment::line(mm(96.0)));
        segments.push(Segment::arc(mm(4.0), FRAC_PI_2));
    }
    let tight = Contour::new(Point2::origin(), 0.0, segments).expect("valid geometry");
    let err = tight.offset_inward(mm(5.0)).expect_err("too tight");
    assert!(matches!(
        err,
        WorkpieceError::ConcaveArcTooTight { index: 1, .. }
    ));
    assert_eq!(
        err.to_string(),
        "segments[1].arc_radius_mm: concave arc radius 4 mm is tighter than the 5 mm tool; use at least 5 mm"
    );
    assert_eq!(err.field_path(), "segments[1].arc_radius_mm");
    // An 8 mm wide slot with sharp corners: its 8 mm ends vanish for a 10 mm ball.
    let mut segments = Vec::new();
    for side in [8.0, 50.0, 8.0, 50.0] {
        segments.push(Segment::line(mm(side)));
        segments.push(Segment::corner(FRAC_PI_2));
    }
    let slot = Contour::new(Point2::origin(), 0.0, segments).expect("valid geometry");
    let err = slot.offset_inward(mm(5.0)).expect_err("vanishes");
    assert!(
        matches!(
            err,
            WorkpieceError::ToolPathVanishes {
                index: 0 | 4,
                what: "line",
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().starts_with("segments["), "{err}");
}

#[test]
fn a_neck_narrower_than_the_tool_is_reported() {
    // Dumbbell: two 40 mm squares joined by a 6 mm wide, 30 mm long channel, all sharp.
    // Vertices counter-clockwise from (0,0).
    let verts = [
        (0.0, 0.0),
        (40.0, 0.0),
        (40.0, 17.0),
        (70.0, 17.0),
        (70.0, 0.0),
        (110.0, 0.0),
        (110.0, 40.0),
        (70.0, 40.0),
        (70.0, 23.0),
        (40.0, 23.0),
        (40.0, 40.0),
        (0.0, 40.0),
    ];
    let wall = polygon(&verts);
    let err = wall.offset_inward(mm(5.0)).expect_err("neck");
    assert!(
        matches!(
            err,
            WorkpieceError::ToolPathSelfIntersects { .. } | WorkpieceError::ToolPathVanishes { .. }
        ),
        "{err}"
    );
    assert!(wall.offset_inward(mm(2.0)).is_ok());
}

/// A sharp-cornered polygon pocket through the vertices (mm), counter-clockwise.
fn polygon(verts: &[(f64, f64)]) -> Contour {
    let n = verts.len();
    let dir = |i: usize| {
        let (a, b) = (verts[i], verts[(i + 1) % n]);
        (b.1 - a.1).atan2(b.0 - a.0)
    };
    let mut segments = Vec::new();
    for i in 0..n {
        let (a, b) = (verts[i], verts[(i + 1) % n]);
        segments.push(Segment::line(mm((b.0 - a.0).hypot(b.1 - a.1))));
        let turn = (dir((i + 1) % n) - dir(i) + 3.0 * PI).rem_euclid(TAU) - PI;
        segments.push(Segment::corner(turn));
    }
    Contour::new(pmm(verts[0].0, verts[0].1), dir(0), segments).expect("valid polygon")
}
