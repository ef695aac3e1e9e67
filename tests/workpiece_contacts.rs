//! `Contour::ball_contacts`: one contact at a tangent junction, two in a sharp concave
//! corner, one radial contact at a sharp convex vertex.

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Point2, Vector2};
use scorbot_sim::workpiece::{BallContact, Contour, Segment, builtin};

fn mm(v: f64) -> f64 {
    v / 1000.0
}

fn pmm(x: f64, y: f64) -> Point2<f64> {
    Point2::new(mm(x), mm(y))
}

fn contacts(c: &Contour, centre: Point2<f64>, radius: f64) -> Vec<BallContact> {
    let mut out = Vec::with_capacity(8);
    c.ball_contacts(centre, radius, &mut out);
    out
}

#[test]
fn one_contact_at_a_tangent_junction() {
    let c = builtin("paper_fig8").expect("built-in");
    // The line x = 120 meets arc B tangentially at (120, 40); the ball sits on the common
    // normal, 0.5 mm deep. Also just either side of the normal, at floating-point distance.
    for dy in [0.0, 1e-13, -1e-13, 1e-9, -1e-9] {
        let found = contacts(&c, pmm(115.5, 40.0 + dy), mm(5.0));
        assert_eq!(found.len(), 1, "dy = {dy}: {found:?}");
        let k = found[0];
        assert!((k.point - pmm(120.0, 40.0 + dy.max(0.0))).norm() < 1e-9);
        assert!((k.normal - Vector2::new(-1.0, 0.0)).norm() < 1e-6);
        assert!((k.depth - mm(0.5)).abs() < 1e-9);
    }
    // Tangent junction with a convex arc: C starts at (85, 50) after the line y = 50.
    let found = contacts(&c, pmm(85.0, 45.5), mm(5.0));
    assert_eq!(found.len(), 1, "{found:?}");
    assert!((found[0].normal - Vector2::new(0.0, -1.0)).norm() < 1e-12);
    assert!((found[0].depth - mm(0.5)).abs() < 1e-12);
}

#[test]
fn two_contacts_in_a_sharp_concave_corner() {
    let c = builtin("paper_fig8").expect("built-in");
    let found = contacts(&c, pmm(115.5, 4.5), mm(5.0));
    assert_eq!(found.len(), 2, "{found:?}");
    let floor = found
        .iter()
        .find(|k| k.normal.y > 0.5)
        .expect("contact on the bottom wall");
    let side = found
        .iter()
        .find(|k| k.normal.x < -0.5)
        .expect("contact on the right wall");
    assert!((floor.point - pmm(115.5, 0.0)).norm() < 1e-12);
    assert!((side.point - pmm(120.0, 4.5)).norm() < 1e-12);
    assert!((floor.depth - mm(0.5)).abs() < 1e-12 && (side.depth - mm(0.5)).abs() < 1e-12);
    // Away from the corner only the bottom wall touches.
    assert_eq!(contacts(&c, pmm(100.0, 4.5), mm(5.0)).len(), 1);
    // Out of reach: no contact at all.
    assert!(contacts(&c, pmm(60.0, 25.0), mm(5.0)).is_empty());
}

#[test]
fn radial_contact_at_a_sharp_convex_vertex() {
    // The Fig. 8 L with a sharp convex inner corner at (70, 50).
    let segments = vec![
        Segment::line(mm(120.0)),
        Segment::corner(FRAC_PI_2),
        Segment::line(mm(50.0)),
        Segment::corner(FRAC_PI_2),
        Segment::line(mm(50.0)),
        Segment::corner(-FRAC_PI_2),
        Segment::line(mm(50.0)),
        Segment::corner(FRAC_PI_2),
        Segment::line(mm(70.0)),
        Segment::corner(FRAC_PI_2),
        Segment::line(mm(100.0)),
        Segment::corner(FRAC_PI_2),
    ];
    let c = Contour::new(Point2::origin(), 0.0, segments).expect("valid");
    // Centre diagonally off the vertex, in the pocket: (67, 47), 3√2 mm away.
    let found = contacts(&c, pmm(67.0, 47.0), mm(5.0));
    assert_eq!(found.len(), 1, "{found:?}");
    let k = found[0];
    assert!((k.point - pmm(70.0, 50.0)).norm() < 1e-12);
    let radial = Vector2::new(-1.0, -1.0).normalize();
    assert!((k.normal - radial).norm() < 1e-12);
    assert!((k.depth - mm(5.0 - 18f64.sqrt())).abs() < 1e-12);
    assert_eq!(k.segment, 5);
    // Below the horizontal wall, right of the vertex: that wall, not the vertex.
    let found = contacts(&c, pmm(73.0, 47.0), mm(5.0));
    assert_eq!(found.len(), 1, "{found:?}");
    assert!((found[0].normal - Vector2::new(0.0, -1.0)).norm() < 1e-12);
}

#[test]
fn contacts_agree_with_the_closest_point_everywhere_they_are_unique() {
    // Every contact is a local minimum, so the nearest contact is the global closest point.
    let c = builtin("paper_fig8").expect("built-in");
    let mut out = Vec::with_capacity(8);
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut checked = 0;
    for _ in 0..20_000 {
        let p = pmm(-5.0 + 130.0 * next(), -5.0 + 110.0 * next());
        let cp = c.closest_point(p);
        if cp.signed_distance >= 0.0 || cp.distance >= mm(5.0) {
            continue;
        }
        c.ball_contacts(p, mm(5.0), &mut out);
        let nearest = out
            .iter()
            .max_by(|a, b| a.depth.total_cmp(&b.depth))
            .expect("a ball overlapping the wall has a contact");
        assert!((nearest.depth - (mm(5.0) - cp.distance)).abs() < 1e-12);
        for k in &out {
            assert!(k.depth > 0.0 && (k.normal.norm() - 1.0).abs() < 1e-12);
            assert!(((p - k.point).norm() - (mm(5.0) - k.depth)).abs() < 1e-12);
        }
        checked += 1;
    }
    assert!(checked > 1000, "only {checked} probes overlapped the wall");
}
