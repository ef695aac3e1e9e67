//! The `[workpiece]` scenario table: the TOML form, placement, and every bad input with its
//! error.

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Point2, Point3};
use scorbot_sim::workpiece::{Contour, Segment, SegmentKind, WorkpieceError, WorkpieceSpec};

const TOOL: f64 = 0.005;

/// How the scenario loader embeds the table.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Scenario {
    workpiece: WorkpieceSpec,
}

fn parse(text: &str) -> Result<WorkpieceSpec, toml::de::Error> {
    toml::from_str::<Scenario>(text).map(|s| s.workpiece)
}

fn build(text: &str) -> Result<scorbot_sim::workpiece::Workpiece, WorkpieceError> {
    parse(text).expect("parses").build(TOOL)
}

/// A user contour with the given segment lines inside `segments = [...]`.
fn user(segments: &str) -> String {
    format!(
        "[workpiece]\norigin_mm = [420.0, -60.0]\nstart_mm = [0.0, 0.0]\nsegments = [\n{segments}\n]\n"
    )
}

/// A 100 mm square of sharp corners with one of its entries replaced.
fn square_with(index: usize, replacement: &str) -> String {
    let mut entries: Vec<String> = (0..4)
        .flat_map(|_| {
            [
                "{ line_mm = 100.0 }".to_owned(),
                "{ corner_deg = 90.0 }".to_owned(),
            ]
        })
        .collect();
    entries[index] = replacement.to_owned();
    user(&entries.join(",\n"))
}

#[test]
fn builtin_with_placement() {
    let text = r#"
[workpiece]
builtin = "paper_fig8"
origin_mm = [420.0, -60.0]
rotation_deg = 90.0
wall_height_mm = 25.0
floor_z_mm = 12.0
feature_window_mm = 8.0
"#;
    let wp = build(text).expect("valid");
    assert!((wp.wall_height() - 0.025).abs() < 1e-15);
    assert!((wp.floor_z() - 0.012).abs() < 1e-15);
    assert!((wp.feature_window() - 0.008).abs() < 1e-15);
    assert!((wp.tool_radius() - TOOL).abs() < 1e-15);
    // Contour (120, 0) mm rotated 90° about z and moved to (420, −60): (420, 60) mm.
    let p = wp.base_from_workpiece() * Point3::new(0.120, 0.0, 0.0);
    assert!((p - Point3::new(0.420, 0.060, 0.012)).norm() < 1e-12);
    let back = wp.to_workpiece_plane(&p);
    assert!((back - Point2::new(0.120, 0.0)).norm() < 1e-12);
    assert!(
        (wp.tool_path().perimeter() - wp.contour().offset_inward(TOOL).expect("fits").perimeter())
            .abs()
            < 1e-15
    );
    assert!(wp.wall_collider_shape().is_ok());
    // Defaults: unrotated, 20 mm walls, floor 0, 10 mm window.
    let wp =
        build("[workpiece]\nbuiltin = \"feature_a\"\norigin_mm = [400.0, 0.0]\n").expect("valid");
    assert!((wp.wall_height() - 0.020).abs() < 1e-15 && wp.floor_z() == 0.0);
    assert!((wp.feature_window() - 0.010).abs() < 1e-15);
    assert!(WorkpieceSpec::default().build(TOOL).is_ok());
}

/// A placement error moves the part's walls rigidly in the workpiece frame and leaves the
/// task frame (`base_from_workpiece`) where the cell believes it: every point keeps its
/// signed distance to the walls once moved with them, by (0.3, −0.2) mm and 0.5° about the
/// workpiece origin.
#[test]
fn a_placement_error_moves_the_walls_not_the_task_frame() {
    let drawn = "[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [420.0, -60.0]\n";
    let moved = format!("{drawn}placement_error_mm = [0.3, -0.2]\nplacement_error_deg = 0.5\n");
    let (drawn, moved) = (build(drawn).expect("valid"), build(&moved).expect("valid"));
    assert_eq!(drawn.base_from_workpiece(), moved.base_from_workpiece());
    let turn = nalgebra::Rotation2::new(0.5f64.to_radians());
    let shift = nalgebra::Vector2::new(0.3e-3, -0.2e-3);
    for k in 0..200 {
        let s = k as f64 / 200.0 * drawn.contour().perimeter();
        let on_wall = drawn.contour().point_at(s).position;
        for inward in [-0.004, 0.0, 0.003] {
            let p = on_wall + Point2::new(inward, 0.7 * inward).coords;
            let q = turn * p + shift;
            let (before, after) = (
                drawn.contour().signed_distance(p),
                moved.contour().signed_distance(q),
            );
            assert!(
                (before - after).abs() < 1e-12,
                "s = {s}: {before} against {after}"
            );
        }
    }
    assert!((drawn.contour().perimeter() - moved.contour().perimeter()).abs() < 1e-12);
}

#[test]
fn user_contour_equals_the_same_segments_in_si() {
    let text = r#"
[workpiece]
origin_mm = [400.0, 0.0]
start_mm = [20.0, 0.0]
heading_deg = 0.0
segments = [
  { line_mm = 80.0 },
  { corner_deg = 90.0, name = "A" },
  { line_mm = 80.0 },
  { arc_radius_mm = 20.0, sweep_deg = 90.0 },
  { line_mm = 60.0 },
  { arc_radius_mm = 20.0, sweep_deg = 90.0 },
  { line_mm = 60.0 },
  { arc_radius_mm = 20.0, sweep_deg = 90.0, name = "corner" },
]
"#;
    let wp = build(text).expect("valid");
    let builtin = scorbot_sim::workpiece::builtin("feature_a").expect("built-in");
    assert!((wp.contour().perimeter() - builtin.perimeter()).abs() < 1e-12);
    assert_eq!(wp.contour().features().len(), 2);
    // The spec round-trips through TOML.
    let spec = parse(text).expect("parses");
    let again: WorkpieceSpec =
        toml::from_str(&toml::to_string(&spec).expect("serialises")).expect("parses back");
    assert_eq!(again, spec);
}

/// Asserts `text` fails to build with an error whose message is `expected`.
fn fails_with(text: &str, expected: &str) -> WorkpieceError {
    let err = build(text).expect_err("must be rejected");
    assert_eq!(err.to_string(), expected);
    assert!(
        expected.starts_with(&err.field_path()),
        "{expected} vs {}",
        err.field_path()
    );
    err
}

#[test]
fn unknown_keys_are_rejected_by_the_parser() {
    let err = parse("[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [0.0, 0.0]\nradius = 3\n")
        .expect_err("unknown key");
    assert!(err.to_string().contains("unknown field `radius`"), "{err}");
    let err = parse(&square_with(0, "{ line_mm = 100.0, length_mm = 3.0 }")).expect_err("unknown");
    assert!(
        err.to_string().contains("unknown field `length_mm`"),
        "{err}"
    );
    let err = parse("[workpiece]\nbuiltin = \"paper_fig8\"\n").expect_err("origin required");
    assert!(err.to_string().contains("origin_mm"), "{err}");
}

#[test]
fn segment_kind_errors_name_the_index() {
    fails_with(
        &square_with(2, "{ name = \"X\" }"),
        "segments[2]: a segment needs exactly one of `line_mm`, `arc_radius_mm` (with `sweep_deg`) or `corner_deg`; found none",
    );
    fails_with(
        &square_with(3, "{ line_mm = 1.0, corner_deg = 90.0 }"),
        "segments[3]: a segment needs exactly one of `line_mm`, `arc_radius_mm` (with `sweep_deg`) or `corner_deg`; found line_mm and corner_deg",
    );
    fails_with(
        &square_with(1, "{ corner_deg = 90.0, sweep_deg = 90.0 }"),
        "segments[1]: a segment needs exactly one of `line_mm`, `arc_radius_mm` (with `sweep_deg`) or `corner_deg`; found corner_deg and sweep_deg",
    );
    fails_with(
        &square_with(1, "{ arc_radius_mm = 5.0 }"),
        "segments[1].sweep_deg: an arc needs both `arc_radius_mm` and `sweep_deg`",
    );
    fails_with(
        &square_with(1, "{ sweep_deg = 90.0 }"),
        "segments[1].arc_radius_mm: an arc needs both `arc_radius_mm` and `sweep_deg`",
    );
}

#[test]
fn bad_numbers_name_their_field() {
    fails_with(
        &square_with(2, "{ line_mm = 0.0 }"),
        "segments[2].line_mm: line length must be positive and finite, got 0",
    );
    fails_with(
        &square_with(2, "{ line_mm = -5.0 }"),
        "segments[2].line_mm: line length must be positive and finite, got -5",
    );
    fails_with(
        &square_with(2, "{ line_mm = nan }"),
        "segments[2].line_mm: line length must be positive and finite, got NaN",
    );
    fails_with(
        &square_with(2, "{ line_mm = inf }"),
        "segments[2].line_mm: line length must be positive and finite, got inf",
    );
    fails_with(
        &square_with(1, "{ arc_radius_mm = -1.0, sweep_deg = 90.0 }"),
        "segments[1].arc_radius_mm: arc radius must be positive and finite, got -1",
    );
    fails_with(
        &square_with(1, "{ arc_radius_mm = nan, sweep_deg = 90.0 }"),
        "segments[1].arc_radius_mm: arc radius must be positive and finite, got NaN",
    );
    fails_with(
        &square_with(1, "{ arc_radius_mm = 1.0, sweep_deg = nan }"),
        "segments[1].sweep_deg: arc sweep is NaN°; it must be non-zero and within ±360°",
    );
    fails_with(
        &square_with(1, "{ corner_deg = 180.0 }"),
        "segments[1].corner_deg: corner angle is 180°; it must be non-zero and within ±180°",
    );
    fails_with(
        &square_with(1, "{ corner_deg = 0.0 }"),
        "segments[1].corner_deg: corner angle is 0°; it must be non-zero and within ±180°",
    );
    let text = "[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [nan, 0.0]\n";
    fails_with(text, "origin_mm[0]: origin x must be finite, got NaN");
    let text =
        "[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [0.0, 0.0]\nwall_height_mm = 0.0\n";
    fails_with(
        text,
        "wall_height_mm: wall height must be positive and finite, got 0",
    );
    let text =
        "[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [0.0, 0.0]\nrotation_deg = inf\n";
    fails_with(text, "rotation_deg: rotation must be finite, got inf");
}

#[test]
fn contour_shape_errors() {
    // Not closed: the last side is 1 mm short.
    fails_with(
        &square_with(6, "{ line_mm = 99.0 }"),
        "segments: the contour does not close: it ends at (0.000000, 1.000000) mm, 1.000000 mm from the start (0, 0) mm (up to 0.001 mm closes by itself); lengthen segments[6].line_mm by 1.000000 mm (to 100.000000 mm); or end the segments with `{ close = true }` for a straight wall back to the start",
    );
    // Clockwise: the same square turning right (and walking down the left side).
    let cw = user(
        &(0..4)
            .flat_map(|_| ["{ line_mm = 100.0 }", "{ corner_deg = -90.0 }"])
            .collect::<Vec<_>>()
            .join(",\n"),
    );
    fails_with(
        &cw,
        "segments: the headings turn by -360° in total; a closed counter-clockwise contour (pocket on the left) turns by +360° (change the corners and sweeps by 720° in all, or end the segments with `{ close = true }`)",
    );
    // Self-intersecting: a notch that dips below the bottom wall (total turning +360°).
    // (0,0) (100,0) (100,100) (60,100) (60,-20) (40,-20) (40,100) (0,100).
    let notch = user(
        "{ line_mm = 100.0 }, { corner_deg = 90.0 }, { line_mm = 100.0 }, { corner_deg = 90.0 },
         { line_mm = 40.0 }, { corner_deg = 90.0 }, { line_mm = 120.0 }, { corner_deg = -90.0 },
         { line_mm = 20.0 }, { corner_deg = -90.0 }, { line_mm = 120.0 }, { corner_deg = 90.0 },
         { line_mm = 40.0 }, { corner_deg = 90.0 }, { line_mm = 100.0 }, { corner_deg = 90.0 }",
    );
    let err = build(&notch).expect_err("self-intersecting");
    match err {
        WorkpieceError::SelfIntersecting {
            first,
            second,
            x_mm,
            y_mm,
        } => {
            assert_eq!(first, 0);
            assert_eq!(second, 6);
            assert!(
                (x_mm - 60.0).abs() < 1e-6 && y_mm.abs() < 1e-6,
                "{x_mm} {y_mm}"
            );
        }
        other => panic!("expected SelfIntersecting, got {other}"),
    }
    // Two corners in a row; duplicate names.
    fails_with(
        &square_with(2, "{ corner_deg = 10.0 }"),
        "segments[2]: a corner directly follows the corner segments[1]; merge them into one corner",
    );
    let named = square_with(1, "{ corner_deg = 90.0, name = \"A\" }").replace(
        "{ corner_deg = 90.0 }\n]",
        "{ corner_deg = 90.0, name = \"A\" }\n]",
    );
    fails_with(
        &named,
        "segments[7].name: feature name \"A\" is already used by segments[1]",
    );
}

#[test]
fn source_and_tool_errors() {
    let both =
        "[workpiece]\nbuiltin = \"paper_fig8\"\norigin_mm = [0.0, 0.0]\nstart_mm = [0.0, 0.0]\n";
    fails_with(
        both,
        "builtin: give either `builtin` or `start_mm`/`heading_deg`/`segments`, not both",
    );
    fails_with(
        "[workpiece]\norigin_mm = [0.0, 0.0]\n",
        "builtin: give `builtin` or a user contour (`start_mm`, `segments`)",
    );
    fails_with(
        "[workpiece]\nbuiltin = \"fig9\"\norigin_mm = [0.0, 0.0]\n",
        "builtin: unknown built-in workpiece \"fig9\"; known: paper_fig8, feature_a, feature_b, feature_c, feature_d, feature_e",
    );
    // A concave arc tighter than the 5 mm tool: the rounded square of feature_b with r 4.
    let text = r#"
[workpiece]
origin_mm = [400.0, 0.0]
start_mm = [20.0, 0.0]
segments = [
  { line_mm = 76.0 },
  { arc_radius_mm = 4.0, sweep_deg = 90.0, name = "B" },
  { line_mm = 76.0 },
  { arc_radius_mm = 20.0, sweep_deg = 90.0 },
  { line_mm = 60.0 },
  { arc_radius_mm = 20.0, sweep_deg = 90.0 },
  { line_mm = 60.0 },
  { arc_radius_mm = 20.0, sweep_deg = 90.0 },
]
"#;
    fails_with(
        text,
        "segments[1].arc_radius_mm: concave arc radius 4 mm is tighter than the 5 mm tool; use at least 5 mm",
    );
}

#[test]
fn contour_new_rejects_empty_and_corner_only_lists() {
    let err = Contour::new(Point2::origin(), 0.0, vec![]).expect_err("empty");
    assert_eq!(err, WorkpieceError::NoWall);
    let err = Contour::new(Point2::origin(), 0.0, vec![Segment::corner(FRAC_PI_2)])
        .expect_err("corners only");
    assert_eq!(err, WorkpieceError::NoWall);
    let err = Contour::new(Point2::new(f64::NAN, 0.0), 0.0, vec![Segment::line(1.0)])
        .expect_err("NaN start");
    assert_eq!(err.field_path(), "start_mm[0]");
}

/// Where a walk along `segments` from `start` (m) with `heading` (rad) ends, by the test's own
/// arithmetic: lines move along the heading, arcs by their chord, corners turn in place.
fn walk_end(start: Point2<f64>, heading: f64, segments: &[Segment]) -> Point2<f64> {
    let (mut p, mut theta) = (start, heading);
    for segment in segments {
        match segment.kind {
            SegmentKind::Line { length } => {
                p += nalgebra::Vector2::new(theta.cos(), theta.sin()) * length;
            }
            SegmentKind::Arc { radius, sweep } => {
                let chord = 2.0 * radius * (sweep.abs() / 2.0).sin();
                let along = theta + sweep / 2.0;
                p += nalgebra::Vector2::new(along.cos(), along.sin()) * chord;
                theta += sweep;
            }
            SegmentKind::Corner { angle } => theta += angle,
        }
    }
    p
}

/// The contour alone of a `[workpiece]` table, without the tool's checks.
fn contour_of(text: &str) -> Result<Contour, WorkpieceError> {
    parse(text).expect("parses").contour()
}

/// The 30-60-90 triangle with legs 10√3 and 10 mm and hypotenuse 20 mm, its long leg typed
/// as `long_leg_mm`.
fn triangle(long_leg_mm: &str) -> String {
    user(&format!(
        "{{ line_mm = {long_leg_mm} }}, {{ corner_deg = 90.0 }}, {{ line_mm = 10.0 }},
         {{ corner_deg = 120.0 }}, {{ line_mm = 20.0 }}, {{ corner_deg = 150.0 }}"
    ))
}

#[test]
fn a_contour_typed_to_three_decimals_closes_within_a_micrometre_and_says_how() {
    // 17.321 mm for 10√3 = 17.3205081 mm leaves the end 0.49 µm past the start along x.
    let contour = contour_of(&triangle("17.321")).expect("closes within 1 µm");
    let contour = &contour;
    let exact_leg = 0.010 * 3f64.sqrt();
    let closing = contour.closing();
    assert!(
        (closing.gap - (0.017321 - exact_leg)).abs() < 1e-12,
        "{closing:?}"
    );
    assert_eq!(closing.changes.len(), 1, "{closing:?}");
    assert_eq!(closing.changes[0].index, 0);
    assert!((closing.changes[0].delta - (exact_leg - 0.017321)).abs() < 1e-12);
    let end = walk_end(contour.start(), contour.heading(), contour.segments());
    assert!((end - contour.start()).norm() < 1e-12, "{end}");
    assert!((contour.perimeter() - (exact_leg + 0.030)).abs() < 1e-12);
    // An exact contour reports nothing.
    let square = build(&square_with(0, "{ line_mm = 100.0 }")).unwrap();
    assert_eq!(square.contour().closing().changes, vec![]);
    // 17.322 mm misses by 1.49 µm: the error says which length to type.
    fails_with(
        &triangle("17.322"),
        "segments: the contour does not close: it ends at (0.001492, 0.000000) mm, 0.001492 mm from the start (0, 0) mm (up to 0.001 mm closes by itself); shorten segments[0].line_mm by 0.001492 mm (to 17.320508 mm); or end the segments with `{ close = true }` for a straight wall back to the start",
    );
}

/// The new lengths a not-closed error suggests (`segments[I].line_mm … (to L mm)`).
fn suggested_lengths(message: &str) -> Vec<(usize, f64)> {
    message
        .split("segments[")
        .skip(1)
        .filter_map(|part| {
            let (index, rest) = part.split_once("].line_mm by ")?;
            let (_, to) = rest.split_once("(to ")?;
            let (length, _) = to.split_once(" mm)")?;
            Some((index.parse().ok()?, length.parse().ok()?))
        })
        .collect()
}

/// A hexagon turning 60° at each sharp corner: four sides as drawn, the last two solved for
/// closure, every side typed to `decimals` decimals of a millimetre.
fn hexagon(sides_mm: [f64; 4], decimals: usize) -> Option<(Vec<f64>, String)> {
    let u = |i: usize| {
        let a = (i as f64) * std::f64::consts::FRAC_PI_3;
        nalgebra::Vector2::new(a.cos(), a.sin())
    };
    let sum: nalgebra::Vector2<f64> = (0..4).map(|i| u(i) * sides_mm[i]).sum();
    // s4·u4 + s5·u5 = −sum.
    let (a, b) = (u(4), u(5));
    let det = a.x * b.y - a.y * b.x;
    let s4 = (-sum.x * b.y + sum.y * b.x) / det;
    let s5 = (a.x * -sum.y - a.y * -sum.x) / det;
    if s4 < 1.0 || s5 < 1.0 {
        return None;
    }
    let sides = [sides_mm[0], sides_mm[1], sides_mm[2], sides_mm[3], s4, s5];
    let typed: Vec<f64> = sides
        .iter()
        .map(|s| format!("{s:.decimals$}").parse().unwrap())
        .collect();
    let entries: Vec<String> = typed
        .iter()
        .map(|s| format!("{{ line_mm = {s} }}, {{ corner_deg = 60.0 }}"))
        .collect();
    Some((typed, user(&entries.join(",\n"))))
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(200))]

    /// Sides typed to 3 or 4 decimals either close within 1 µm (exactly, once closed, by
    /// changes no larger than the gap calls for), or the error's suggested lengths, typed
    /// back, close the contour.
    #[test]
    fn a_typed_contour_closes_or_its_error_says_what_closes_it(
        sides in proptest::array::uniform4(20.0..80.0f64),
        decimals in 2usize..=4,
    ) {
        let Some((typed, text)) = hexagon(sides, decimals) else { return Ok(()); };
        match contour_of(&text) {
            Ok(contour) => {
                let closing = contour.closing();
                proptest::prop_assert!(closing.gap <= 1e-6);
                for change in &closing.changes {
                    proptest::prop_assert!(change.delta.abs() <= closing.gap / 0.17 + 1e-15);
                }
                let end = walk_end(contour.start(), contour.heading(), contour.segments());
                proptest::prop_assert!((end - contour.start()).norm() < 1e-12);
            }
            Err(error) => {
                let message = error.to_string();
                proptest::prop_assert!(message.contains("does not close"), "{}", message);
                let fixes = suggested_lengths(&message);
                proptest::prop_assert!(!fixes.is_empty(), "{}", message);
                let mut fixed = typed.clone();
                for (index, length) in fixes {
                    // Segment 2k is side k.
                    fixed[index / 2] = length;
                }
                let entries: Vec<String> = fixed
                    .iter()
                    .map(|s| format!("{{ line_mm = {s} }}, {{ corner_deg = 60.0 }}"))
                    .collect();
                let again = contour_of(&user(&entries.join(",\n")));
                proptest::prop_assert!(again.is_ok(), "{} then {:?}", message, again.err());
            }
        }
    }
}

#[test]
fn close_true_adds_the_straight_wall_back_to_the_start_with_its_corners() {
    // A 30-40-50 right triangle from its two legs.
    let legs = "{ line_mm = 30.0 }, { corner_deg = 90.0 }, { line_mm = 40.0 }";
    let wp = build(&user(&format!(
        "{legs}, {{ close = true, name = \"hyp\" }}"
    )))
    .unwrap();
    let contour = wp.contour();
    assert!((contour.perimeter() - 0.120).abs() < 1e-12);
    let hyp = contour
        .feature("hyp")
        .expect("the closing wall carries the name");
    assert!((hyp.s_end - hyp.s_start - 0.050).abs() < 1e-12, "{hyp:?}");
    let turns: Vec<f64> = contour
        .segments()
        .iter()
        .filter_map(|s| match s.kind {
            SegmentKind::Corner { angle } => Some(angle.to_degrees()),
            _ => None,
        })
        .collect();
    let (at_top, at_start) = (180.0 - 36.869_897_645_844_02, 180.0 - 53.130_102_354_155_98);
    assert_eq!(turns.len(), 3, "{turns:?}");
    assert!(
        (turns[1] - at_top).abs() < 1e-9 && (turns[2] - at_start).abs() < 1e-9,
        "{turns:?}"
    );
    // A corner the user already typed at the end is merged with the one the wall needs.
    let merged = build(&user(&format!(
        "{legs}, {{ corner_deg = 90.0 }}, {{ close = true }}"
    )))
    .unwrap();
    assert!((merged.contour().perimeter() - 0.120).abs() < 1e-12);
    assert_eq!(merged.contour().segments().len(), 6);
    // On a contour that closes already, it adds nothing.
    let square = square_with(7, "{ corner_deg = 90.0 }").replace("\n]", ",\n{ close = true }\n]");
    let closed = build(&square).unwrap();
    assert_eq!(closed.contour().segments().len(), 8);
    assert!((closed.contour().perimeter() - 0.400).abs() < 1e-12);
}

#[test]
fn close_errors_name_the_segment() {
    fails_with(
        &user("{ line_mm = 30.0 }, { close = true }, { corner_deg = 90.0 }, { line_mm = 40.0 }"),
        "segments[1].close: `close = true` closes the contour onto its start: it must be the last segment",
    );
    fails_with(
        &user("{ line_mm = 30.0 }, { corner_deg = 90.0 }, { line_mm = 40.0 }, { close = false }"),
        "segments[3].close: only `close = true` is meaningful (a straight wall back to the start); leave the segment out otherwise",
    );
    fails_with(
        &user("{ line_mm = 30.0 }, { corner_deg = 90.0 }, { close = true, line_mm = 40.0 }"),
        "segments[2]: a segment needs exactly one of `line_mm`, `arc_radius_mm` (with `sweep_deg`) or `corner_deg`; found close with another kind's key",
    );
    // A name the closing wall repeats is reported at the `close` segment.
    fails_with(
        &user(
            "{ line_mm = 30.0, name = \"A\" }, { corner_deg = 90.0 }, { line_mm = 40.0 }, { close = true, name = \"A\" }",
        ),
        "segments[3].name: feature name \"A\" is already used by segments[0]",
    );
    // Walking right and up, then closing: the wall back runs clockwise.
    fails_with(
        &user("{ line_mm = 30.0 }, { corner_deg = -90.0 }, { line_mm = 40.0 }, { close = true }"),
        "segments: the headings turn by -360° in total; a closed counter-clockwise contour (pocket on the left) turns by +360° (change the corners and sweeps by 720° in all, or end the segments with `{ close = true }`)",
    );
}
