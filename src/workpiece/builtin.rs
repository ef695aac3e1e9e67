//! Built-in workpieces: the paper's Fig. 8 pocket and one single-feature pocket per feature.
//!
//! All are described in millimetres and degrees here (as in the paper) and converted to SI.

use nalgebra::Point2;

use super::contour::Contour;
use super::segment::Segment;

/// Names accepted by [`builtin`], in a stable order.
pub const BUILTIN_NAMES: [&str; 6] = [
    "paper_fig8",
    "feature_a",
    "feature_b",
    "feature_c",
    "feature_d",
    "feature_e",
];

/// Line of `mm` millimetres.
fn line(mm: f64) -> Segment {
    Segment::line(mm / 1000.0)
}

/// Arc of radius `mm` millimetres sweeping `deg` degrees (> 0 concave).
fn arc(mm: f64, deg: f64) -> Segment {
    Segment::arc(mm / 1000.0, deg.to_radians())
}

/// Sharp corner of `deg` degrees (> 0 concave).
fn corner(deg: f64) -> Segment {
    Segment::corner(deg.to_radians())
}

/// The segments of the built-in `name` (all start at (20, 0) mm with heading +x), or `None`.
fn description(name: &str) -> Option<Vec<Segment>> {
    // A feature at (100, 0) of the 100 mm square, between its bottom and right straights,
    // followed by the rest of the square: (100, 80) → r 20 → (80, 100) → (20, 100) → r 20 →
    // (0, 80) → (0, 20) → r 20 → back to (20, 0).
    let square = |run: f64, feature: Segment| {
        vec![
            line(run),
            feature,
            line(run),
            arc(20.0, 90.0),
            line(60.0),
            arc(20.0, 90.0),
            line(60.0),
            arc(20.0, 90.0),
        ]
    };
    Some(match name {
        "paper_fig8" => vec![
            line(100.0),
            corner(90.0).named("A"),
            line(40.0),
            arc(10.0, 90.0).named("B"),
            line(25.0),
            arc(15.0, -90.0).named("C"),
            line(5.0),
            arc(30.0, 90.0).named("D"),
            line(27.0),
            arc(13.0, 90.0).named("E"),
            line(67.0),
            arc(20.0, 90.0),
        ],
        "feature_a" => square(80.0, corner(90.0).named("A")),
        "feature_b" => square(70.0, arc(10.0, 90.0).named("B")),
        "feature_d" => square(50.0, arc(30.0, 90.0).named("D")),
        "feature_e" => square(67.0, arc(13.0, 90.0).named("E")),
        "feature_c" => vec![
            line(100.0),
            arc(20.0, 90.0),
            line(20.0),
            arc(20.0, 90.0),
            line(45.0),
            arc(15.0, -90.0).named("C"),
            line(45.0),
            arc(20.0, 90.0),
            line(20.0),
            arc(20.0, 90.0),
            line(100.0),
            arc(20.0, 90.0),
        ],
        _ => return None,
    })
}

/// The built-in contour `name` (one of [`BUILTIN_NAMES`]), or `None` for an unknown name.
///
/// Coordinates in mm, workpiece frame, all traversed counter-clockwise from `(20, 0)` with
/// heading +x; the tool runs inside. Perimeters are exact sums of lines and quarter arcs.
///
/// * `paper_fig8` — the paper's Fig. 8 L-shaped pocket with corners (0,0) → (120,0) →
///   (120,50) → (70,50) → (70,100) → (0,100): **A** sharp 90° concave corner at (120,0);
///   **B** concave arc r 10 at (120,50) (from (120,40) to (110,50)); **C** convex arc r 15 at
///   the inner corner (70,50) (from (85,50) to (70,65)); **D** concave arc r 30 at (70,100)
///   (from (70,70) to (40,100)); **E** concave arc r 13 at (0,100) (from (13,100) to (0,87));
///   the start corner (0,0) rounded r 20 (unnamed). Straights 100, 40, 25, 5 (between C and
///   D), 27 and 67 mm. Perimeter 264 + 44π ≈ 402.230 mm.
/// * `feature_a` — 100 × 100 square pocket (0,0)–(100,100): **A** sharp 90° concave corner
///   at (100,0) between straights of 80 mm; the other three corners r 20. Perimeter
///   280 + 30π ≈ 374.248 mm.
/// * `feature_b` — the same square with **B**, a concave arc r 10 at (100,0) (from (90,0) to
///   (100,10)) between straights of 70 mm. Perimeter 260 + 35π ≈ 369.956 mm.
/// * `feature_c` — L-shaped pocket (0,0) → (140,0) → (140,60) → (60,60) → (60,140) →
///   (0,140), all concave corners r 20, with **C**, a convex arc r 15 at the inner corner
///   (60,60) (from (75,60) to (60,75)) between straights of 45 mm. Perimeter 330 + 57.5π ≈
///   510.642 mm.
/// * `feature_d` — the square with **D**, a concave arc r 30 at (100,0) (from (70,0) to
///   (100,30)) between straights of 50 mm. Perimeter 220 + 45π ≈ 361.372 mm.
/// * `feature_e` — the square with **E**, a concave arc r 13 at (100,0) (from (87,0) to
///   (100,13)) between straights of 67 mm. Perimeter 254 + 36.5π ≈ 368.668 mm.
pub fn builtin(name: &str) -> Option<Contour> {
    Contour::new(Point2::new(0.020, 0.0), 0.0, description(name)?).ok()
}
