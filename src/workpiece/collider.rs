//! The wall as a parry3d (hence rapier3d) collision shape, and the collision groups.

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Point2, Vector2};
use parry3d::math::{Pose, Rot3, Vec3};
use parry3d::shape::SharedShape;

use super::contour::Contour;
use super::error::WorkpieceError;
use super::piece::{Geometry, heading_of, left, to_mm};

/// Collision-group bit of the workpiece wall (membership of the wall collider; put it in
/// the tool collider's filter). Wrap it as `Group::from_bits_truncate(…)` in rapier.
pub const WORKPIECE_COLLISION_GROUP: u32 = 1 << 0;
/// Collision-group bit of the tool ball (membership of the tool collider; put it in the
/// wall collider's filter). Every other robot collider should leave both bits out of its
/// filter so that only the tool touches the workpiece.
pub const TOOL_COLLISION_GROUP: u32 = 1 << 1;

/// Thickness of the solid backing behind every wall, into the material, m (3 mm).
///
/// Assumes the material behind each wall is at least this thick (no part of the pocket lies
/// within 3 mm behind a wall — true for every built-in); thinner tongues of material would
/// let the backing poke into the pocket on their far side.
pub const WALL_BACKING: f64 = 0.003;

/// Largest angle one facet of a curved wall spans, rad (0.8°). A ball on a facet gets that
/// facet's normal, so the contact normal deviates from the exact one by at most half of
/// this: 0.4° (measured: see [`wall_collider_shape`]).
pub const FACET_MAX_ANGLE: f64 = 0.8 * std::f64::consts::PI / 180.0;

/// Largest sagitta (chord-to-arc gap) of a facet, m (0.002 mm); facets of large arcs are
/// made shorter to keep within it.
pub const FACET_MAX_SAGITTA: f64 = 2e-6;

/// The wall of `contour` as one compound shape in the **workpiece frame** (x, y as the
/// contour, z up, from the floor z = 0 to the wall top z = `wall_height` m), made only of
/// convex parts so rapier treats it exactly:
///
/// * lines: a cuboid behind the wall, [`WALL_BACKING`] thick into the material, extended by
///   the backing past sharp concave corners so that no gap opens behind them;
/// * convex arcs: a solid cylinder of the arc's radius about its centre (in the material) —
///   exact; if that disc would reach into the pocket elsewhere, facets as below instead;
/// * concave arcs: chordal facets, each a cuboid behind its chord, with at most
///   [`FACET_MAX_ANGLE`] per facet and at most [`FACET_MAX_SAGITTA`] sagitta.
///
/// Why not a `TriMesh` with `FIX_INTERNAL_EDGES` for concave arcs: parry's `Compound::new`
/// panics on composite parts (a `TriMesh` is one), and one shape is simpler to hand to
/// rapier. Faceting concave walls with convex parts has no ghost edges because every facet
/// junction is a concave edge as seen from the pocket.
///
/// Accuracy against the exact contour, measured by the test
/// `collider_matches_exact_contour` in `tests/workpiece_collider.rs` (parry
/// `query::contact` with a 5 mm ball at 24 000 random pocket probes between 1 mm into and
/// 2 mm clear of the walls of `paper_fig8` and all single-feature parts): surface deviation
/// at most **0.00073 mm** (the facet sagitta on the r 30 arc of D; lines and cylinders are
/// exact up to f32 rounding); contact-normal deviation at most **0.40°** away from sharp
/// corners (half the facet angle, reached on concave arcs and where a ball next to one
/// already touches its first facet).
///
/// Errors if `wall_height` is not positive and finite.
pub fn wall_collider_shape(
    contour: &Contour,
    wall_height: f64,
) -> Result<SharedShape, WorkpieceError> {
    if !(wall_height.is_finite() && wall_height > 0.0) {
        return Err(WorkpieceError::NotPositive {
            field: "wall_height_mm".to_owned(),
            what: "wall height",
            value: to_mm(wall_height),
        });
    }
    let mut parts = Vec::new();
    let n = contour.pieces.len();
    for (i, piece) in contour.pieces.iter().enumerate() {
        match piece.geometry {
            Geometry::Line { a, dir, length } => {
                let concave_corner = |k: usize| match contour.pieces[k].geometry {
                    Geometry::Corner { angle, .. } => angle > 0.0,
                    _ => false,
                };
                let before = if concave_corner((i + n - 1) % n) {
                    WALL_BACKING
                } else {
                    0.0
                };
                let after = if concave_corner((i + 1) % n) {
                    WALL_BACKING
                } else {
                    0.0
                };
                parts.push(backing_box(
                    a - dir * before,
                    dir,
                    length + before + after,
                    WALL_BACKING,
                    wall_height,
                ));
            }
            Geometry::Arc {
                centre,
                radius,
                sweep,
                ..
            } => {
                let disc_clear =
                    sweep < 0.0 && contour.closest_point(centre).distance >= radius * (1.0 - 1e-9);
                if disc_clear {
                    let pose = Pose::from_parts(
                        Vec3::new(centre.x as f32, centre.y as f32, (0.5 * wall_height) as f32),
                        Rot3::from_rotation_x(FRAC_PI_2 as f32),
                    );
                    let cylinder = SharedShape::cylinder((0.5 * wall_height) as f32, radius as f32);
                    parts.push((pose, cylinder));
                } else {
                    facets(&piece.geometry, wall_height, &mut parts);
                }
            }
            Geometry::Corner { .. } => {}
        }
    }
    Ok(SharedShape::compound(parts))
}

/// The pose and cuboid of a wall block whose pocket-side face starts at `a`, runs along
/// the unit `dir` for `length` m and reaches `thickness` m behind it (to the right of `dir`),
/// from z = 0 to `height`.
fn backing_box(
    a: Point2<f64>,
    dir: Vector2<f64>,
    length: f64,
    thickness: f64,
    height: f64,
) -> (Pose, SharedShape) {
    let centre = a + dir * (0.5 * length) - left(dir) * (0.5 * thickness);
    let pose = Pose::from_parts(
        Vec3::new(centre.x as f32, centre.y as f32, (0.5 * height) as f32),
        Rot3::from_rotation_z(heading_of(dir) as f32),
    );
    let cuboid = SharedShape::cuboid(
        (0.5 * length) as f32,
        (0.5 * thickness) as f32,
        (0.5 * height) as f32,
    );
    (pose, cuboid)
}

/// Appends chordal facet blocks approximating the arc `arc` to `parts`.
fn facets(arc: &Geometry, height: f64, parts: &mut Vec<(Pose, SharedShape)>) {
    let Geometry::Arc { radius, sweep, .. } = *arc else {
        return;
    };
    let by_sagitta = 2.0 * (1.0 - FACET_MAX_SAGITTA / radius).clamp(-1.0, 1.0).acos();
    let step = FACET_MAX_ANGLE.min(by_sagitta);
    let count = (sweep.abs() / step).ceil().max(1.0) as usize;
    let length = arc.length();
    // Behind a convex arc the material is the disc, so the block must not reach across it.
    let thickness = if sweep > 0.0 {
        WALL_BACKING
    } else {
        WALL_BACKING.min(radius)
    };
    for k in 0..count {
        let p = arc.frame_at(length * k as f64 / count as f64).0;
        let q = arc.frame_at(length * (k + 1) as f64 / count as f64).0;
        let chord = q - p;
        let chord_length = chord.norm();
        parts.push(backing_box(
            p,
            chord / chord_length,
            chord_length,
            thickness,
            height,
        ));
    }
}
