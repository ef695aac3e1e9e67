//! The parry3d wall collider against the exact contour: parry's own `query::contact` between
//! the compound and a 5 mm ball at random pocket probes, compared with `closest_point`.
//!
//! Run with `--nocapture` to see the measured deviations.

use nalgebra::{Point2, Vector2};
use parry3d::math::{Pose, Vec3};
use parry3d::query;
use parry3d::shape::Ball;
use scorbot_sim::workpiece::{BUILTIN_NAMES, Contour, SegmentKind, builtin, wall_collider_shape};

const TOOL: f64 = 0.005;
const HEIGHT: f64 = 0.020;

/// Deterministic uniform numbers in [0, 1) (xorshift64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Sharp corner vertices of a contour.
fn sharp_vertices(c: &Contour) -> Vec<Point2<f64>> {
    (0..c.segments().len())
        .filter(|&i| matches!(c.segments()[i].kind, SegmentKind::Corner { .. }))
        .filter_map(|i| c.segment_span(i).map(|(s, _)| c.point_at(s).position))
        .collect()
}

#[test]
fn collider_matches_exact_contour() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let ball = Ball::new(TOOL as f32);
    let (mut worst_gap_mm, mut worst_normal_deg, mut probes) = (0.0f64, 0.0f64, 0);
    for name in BUILTIN_NAMES {
        let c = builtin(name).expect("built-in");
        let shape = wall_collider_shape(&c, HEIGHT).expect("collider");
        let corners = sharp_vertices(&c);
        let (mut gap_mm, mut normal_deg) = (0.0f64, 0.0f64);
        for _ in 0..4000 {
            // A probe near the wall: a random wall point pushed into the pocket so that the
            // ball is between 1 mm into the wall and 2 mm clear of it.
            let on = c.point_at(c.perimeter() * rng.next());
            let centre = on.position + on.inward_normal * (TOOL - 0.001 + 0.003 * rng.next());
            let exact = c.closest_point(centre);
            if exact.signed_distance >= 0.0 {
                continue;
            }
            let ball_pose = Pose::from_translation(Vec3::new(
                centre.x as f32,
                centre.y as f32,
                (0.5 * HEIGHT) as f32,
            ));
            let contact = query::contact(&Pose::IDENTITY, &*shape, &ball_pose, &ball, 0.01)
                .expect("supported")
                .expect("within prediction");
            let exact_gap = exact.distance - TOOL;
            let gap = f64::from(contact.dist) - exact_gap;
            gap_mm = gap_mm.max(gap.abs() * 1000.0);
            let away_from_corners = corners.iter().all(|v| (centre - v).norm() > TOOL + 0.003);
            if away_from_corners {
                let n = Vector2::new(f64::from(contact.normal1.x), f64::from(contact.normal1.y));
                let exact_n = (centre - exact.point) / exact.distance;
                let angle = n.dot(&exact_n).clamp(-1.0, 1.0).acos().to_degrees();
                assert!(
                    contact.normal1.z.abs() < 1e-4,
                    "{name}: normal leaves the plane"
                );
                normal_deg = normal_deg.max(angle);
            }
            probes += 1;
        }
        println!("{name}: surface deviation {gap_mm:.5} mm, normal deviation {normal_deg:.4}°");
        worst_gap_mm = worst_gap_mm.max(gap_mm);
        worst_normal_deg = worst_normal_deg.max(normal_deg);
    }
    println!(
        "all built-ins, {probes} probes: surface deviation ≤ {worst_gap_mm:.5} mm, normal deviation ≤ {worst_normal_deg:.4}°"
    );
    assert!(probes > 20_000, "{probes}");
    assert!(worst_gap_mm <= 0.005, "surface deviation {worst_gap_mm} mm");
    assert!(
        worst_normal_deg <= 0.5,
        "normal deviation {worst_normal_deg}°"
    );
}

#[test]
fn collider_spans_floor_to_wall_top() {
    let c = builtin("paper_fig8").expect("built-in");
    let shape = wall_collider_shape(&c, HEIGHT).expect("collider");
    let aabb = shape.compute_local_aabb();
    assert!(aabb.mins.z.abs() < 1e-7 && (aabb.maxs.z - HEIGHT as f32).abs() < 1e-7);
    // Material behind the walls: the bounding box reaches beyond the pocket (0..120, 0..100).
    assert!(aabb.mins.x < -0.002 && aabb.maxs.x > 0.122 && aabb.maxs.y > 0.102);
    assert!(wall_collider_shape(&c, 0.0).is_err());
    assert!(wall_collider_shape(&c, f64::NAN).is_err());
}

#[test]
fn collision_groups_are_distinct_single_bits() {
    use scorbot_sim::workpiece::{TOOL_COLLISION_GROUP, WORKPIECE_COLLISION_GROUP};
    assert_eq!(WORKPIECE_COLLISION_GROUP.count_ones(), 1);
    assert_eq!(TOOL_COLLISION_GROUP.count_ones(), 1);
    assert_eq!(WORKPIECE_COLLISION_GROUP & TOOL_COLLISION_GROUP, 0);
}
