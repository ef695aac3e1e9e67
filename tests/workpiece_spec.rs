//! The `[workpiece]` scenario table: the TOML form, placement, and every bad input with its
//! error.

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Point2, Point3};
use scorbot_sim::workpiece::{Contour, Segment, WorkpieceError, WorkpieceSpec};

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
        "segments: the contour does not close: it ends at (0.000000, 1.000000) mm, 1.000000 mm from the start (0, 0) mm (at most 1e-6 mm allowed)",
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
        "segments: the headings turn by -360° in total; a closed counter-clockwise contour (pocket on the left) turns by +360°",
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
