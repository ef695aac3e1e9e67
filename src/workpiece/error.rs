//! Every way a workpiece description can be rejected.

/// Why a contour, a tool-centre path, a placement or a scenario `[workpiece]` table was
/// rejected.
///
/// Each variant carries the offending values in the scenario file's units (millimetres,
/// degrees) and the path of the field inside the `[workpiece]` table, so the scenario
/// loader can print `file.toml: workpiece.segments[3].arc_radius_mm: …`. The `Display` text is
/// one line and starts with that field path ([`WorkpieceError::field_path`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WorkpieceError {
    /// A number that must be positive and finite (a length, a radius, a height) is not.
    #[error("{field}: {what} must be positive and finite, got {value}")]
    NotPositive {
        /// Field path inside `[workpiece]`, e.g. `segments[2].line_mm`.
        field: String,
        /// What the number is, e.g. `line length`.
        what: &'static str,
        /// The offending value in the field's unit.
        value: f64,
    },
    /// A number that must be finite (a coordinate, an angle) is NaN or infinite.
    #[error("{field}: {what} must be finite, got {value}")]
    NotFinite {
        /// Field path inside `[workpiece]`, e.g. `origin_mm[1]`.
        field: String,
        /// What the number is, e.g. `origin y`.
        what: &'static str,
        /// The offending value in the field's unit.
        value: f64,
    },
    /// An angle is zero or outside the range its kind allows.
    #[error("{field}: {what} is {value_deg}°; it must be non-zero and within ±{limit_deg}°")]
    AngleOutOfRange {
        /// Field path inside `[workpiece]`, e.g. `segments[1].corner_deg`.
        field: String,
        /// What the angle is, e.g. `corner angle`.
        what: &'static str,
        /// The offending angle, degrees.
        value_deg: f64,
        /// The magnitude limit, degrees (exclusive for corners, inclusive for arc sweeps).
        limit_deg: f64,
    },
    /// The segment list is empty or contains corners only.
    #[error("segments: a contour needs at least one line or arc")]
    NoWall,
    /// Two corners follow each other (also across the end of the list); they are one turn.
    #[error(
        "segments[{index}]: a corner directly follows the corner segments[{previous}]; merge them into one corner"
    )]
    ConsecutiveCorners {
        /// Index of the second corner.
        index: usize,
        /// Index of the corner before it.
        previous: usize,
    },
    /// Two segments carry the same feature name.
    #[error("segments[{index}].name: feature name {name:?} is already used by segments[{first}]")]
    DuplicateFeatureName {
        /// Index of the second segment with the name.
        index: usize,
        /// The repeated name.
        name: String,
        /// Index of the first segment with the name.
        first: usize,
    },
    /// The end point of the last segment misses the start point by more than
    /// [`CLOSE_TOL`](super::CLOSE_TOL).
    #[error(
        "segments: the contour does not close: it ends at ({end_x_mm:.6}, {end_y_mm:.6}) mm, {gap_mm:.6} mm from the start ({start_x_mm}, {start_y_mm}) mm (up to 0.001 mm closes by itself); {fix}"
    )]
    NotClosed {
        /// End point x, mm, workpiece frame.
        end_x_mm: f64,
        /// End point y, mm, workpiece frame.
        end_y_mm: f64,
        /// Start point x, mm.
        start_x_mm: f64,
        /// Start point y, mm.
        start_y_mm: f64,
        /// Distance between end and start, mm.
        gap_mm: f64,
        /// What to change to close it: which line lengths and by how much, or another way.
        fix: String,
    },
    /// The heading does not turn by exactly +360° over the loop.
    #[error(
        "segments: the headings turn by {turning_deg}° in total; a closed counter-clockwise contour (pocket on the left) turns by +360° (change the corners and sweeps by {missing_deg}° in all, or end the segments with `{{ close = true }}`)"
    )]
    WrongTurning {
        /// Sum of all corner angles and arc sweeps, degrees.
        turning_deg: f64,
        /// What the angles miss +360° by, degrees (360 − `turning_deg`).
        missing_deg: f64,
    },
    /// Two segments of the contour cross or touch away from their shared junction.
    #[error(
        "segments[{first}] and segments[{second}] meet at ({x_mm:.4}, {y_mm:.4}) mm; the contour must not cross or touch itself"
    )]
    SelfIntersecting {
        /// Index of the first segment.
        first: usize,
        /// Index of the second segment.
        second: usize,
        /// Intersection x, mm, workpiece frame.
        x_mm: f64,
        /// Intersection y, mm, workpiece frame.
        y_mm: f64,
    },
    /// A concave arc is tighter than the ball tool, which then cannot reach its wall.
    #[error(
        "segments[{index}].arc_radius_mm: concave arc radius {radius_mm} mm is tighter than the {tool_radius_mm} mm tool; use at least {tool_radius_mm} mm"
    )]
    ConcaveArcTooTight {
        /// Index of the arc segment.
        index: usize,
        /// Its radius, mm.
        radius_mm: f64,
        /// The tool (ball) radius, mm; also the smallest radius that works.
        tool_radius_mm: f64,
    },
    /// A concave arc exactly as tight as the tool turns by 180° or more: its tool-centre path
    /// would be a cusp, which a contour cannot represent.
    #[error(
        "segments[{index}].arc_radius_mm: concave arc radius {radius_mm} mm equals the tool radius and sweeps {sweep_deg}°; use a radius larger than {radius_mm} mm or a sweep below 180°"
    )]
    ToolPathCusp {
        /// Index of the arc segment.
        index: usize,
        /// Its radius, mm.
        radius_mm: f64,
        /// Its sweep, degrees.
        sweep_deg: f64,
    },
    /// A segment's part of the tool-centre path vanishes: the feature is too small for the tool.
    #[error(
        "segments[{index}]: this {what} is too short for the {tool_radius_mm} mm tool: its part of the tool-centre path vanishes ({detail})"
    )]
    ToolPathVanishes {
        /// Index of the segment whose offset vanished.
        index: usize,
        /// What the segment is, e.g. `line`.
        what: &'static str,
        /// The tool (ball) radius, mm.
        tool_radius_mm: f64,
        /// What is left of it, e.g. `trimmed length -2.5 mm`.
        detail: String,
    },
    /// The tool-centre path crosses itself: the pocket has a neck narrower than the tool.
    #[error(
        "segments[{first}] and segments[{second}]: the tool-centre path for the {tool_radius_mm} mm tool crosses itself near ({x_mm:.4}, {y_mm:.4}) mm; the pocket is narrower than the tool there"
    )]
    ToolPathSelfIntersects {
        /// Index of the first original segment.
        first: usize,
        /// Index of the second original segment.
        second: usize,
        /// The tool (ball) radius, mm.
        tool_radius_mm: f64,
        /// Crossing x, mm, workpiece frame.
        x_mm: f64,
        /// Crossing y, mm, workpiece frame.
        y_mm: f64,
    },
    /// The wall `{ close = true }` adds would need a corner of 180° or more (it would run back
    /// along the wall before it, or leave the start against its heading).
    #[error(
        "segments[{index}]: the closing wall needs a corner of {angle_deg}° to meet the walls it joins; a corner turns by less than 180°: add a segment that turns the heading first"
    )]
    CloseTurnsBack {
        /// Index of the `close` segment.
        index: usize,
        /// The corner it would need, degrees.
        angle_deg: f64,
    },
    /// `close` is given on a segment other than the last, or as `false`.
    #[error("segments[{index}].close: {reason}")]
    Close {
        /// Index of the segment.
        index: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// A scenario segment names no kind or more than one.
    #[error(
        "segments[{index}]: a segment needs exactly one of `line_mm`, `arc_radius_mm` (with `sweep_deg`) or `corner_deg`; {found}"
    )]
    SegmentKind {
        /// Index of the segment.
        index: usize,
        /// What was found instead, e.g. `found none` or `found line_mm and corner_deg`.
        found: String,
    },
    /// A scenario arc is missing its radius or its sweep.
    #[error("segments[{index}].{missing}: an arc needs both `arc_radius_mm` and `sweep_deg`")]
    ArcIncomplete {
        /// Index of the segment.
        index: usize,
        /// The missing key.
        missing: &'static str,
    },
    /// `builtin` and a user contour (`start_mm`, `heading_deg`, `segments`) were both given,
    /// or neither.
    #[error("{field}: {reason}")]
    ContourSource {
        /// The key at fault (`builtin`, `start_mm`, `segments`, …).
        field: &'static str,
        /// What is wrong.
        reason: &'static str,
    },
    /// The built-in name is not known.
    #[error("builtin: unknown built-in workpiece {name:?}; known: {known}")]
    UnknownBuiltin {
        /// The name given.
        name: String,
        /// Comma-separated list of the known names.
        known: String,
    },
}

impl WorkpieceError {
    /// The path of the offending field inside the `[workpiece]` table, e.g.
    /// `segments[3].arc_radius_mm`, `origin_mm[0]` or `segments` for whole-contour errors.
    pub fn field_path(&self) -> String {
        match self {
            Self::NotPositive { field, .. }
            | Self::NotFinite { field, .. }
            | Self::AngleOutOfRange { field, .. } => field.clone(),
            Self::NoWall
            | Self::NotClosed { .. }
            | Self::WrongTurning { .. }
            | Self::SelfIntersecting { .. } => "segments".to_owned(),
            Self::ConsecutiveCorners { index, .. }
            | Self::ToolPathVanishes { index, .. }
            | Self::SegmentKind { index, .. }
            | Self::CloseTurnsBack { index, .. } => format!("segments[{index}]"),
            Self::Close { index, .. } => format!("segments[{index}].close"),
            Self::ToolPathSelfIntersects { first, .. } => format!("segments[{first}]"),
            Self::DuplicateFeatureName { index, .. } => format!("segments[{index}].name"),
            Self::ConcaveArcTooTight { index, .. } | Self::ToolPathCusp { index, .. } => {
                format!("segments[{index}].arc_radius_mm")
            }
            Self::ArcIncomplete { index, missing } => format!("segments[{index}].{missing}"),
            Self::ContourSource { field, .. } => (*field).to_owned(),
            Self::UnknownBuiltin { .. } => "builtin".to_owned(),
        }
    }
}

impl WorkpieceError {
    /// The same error with every segment index `i` it names replaced by `map(i)`: the
    /// segments a scenario's `{ close = true }` adds are reported as that segment.
    pub(super) fn map_segment_indices(self, map: impl Fn(usize) -> usize) -> Self {
        match self {
            Self::ConsecutiveCorners { index, previous } => Self::ConsecutiveCorners {
                index: map(index),
                previous: map(previous),
            },
            Self::DuplicateFeatureName { index, name, first } => Self::DuplicateFeatureName {
                index: map(index),
                name,
                first: map(first),
            },
            Self::SelfIntersecting {
                first,
                second,
                x_mm,
                y_mm,
            } => Self::SelfIntersecting {
                first: map(first),
                second: map(second),
                x_mm,
                y_mm,
            },
            Self::ToolPathSelfIntersects {
                first,
                second,
                tool_radius_mm,
                x_mm,
                y_mm,
            } => Self::ToolPathSelfIntersects {
                first: map(first),
                second: map(second),
                tool_radius_mm,
                x_mm,
                y_mm,
            },
            Self::ConcaveArcTooTight {
                index,
                radius_mm,
                tool_radius_mm,
            } => Self::ConcaveArcTooTight {
                index: map(index),
                radius_mm,
                tool_radius_mm,
            },
            Self::ToolPathCusp {
                index,
                radius_mm,
                sweep_deg,
            } => Self::ToolPathCusp {
                index: map(index),
                radius_mm,
                sweep_deg,
            },
            Self::ToolPathVanishes {
                index,
                what,
                tool_radius_mm,
                detail,
            } => Self::ToolPathVanishes {
                index: map(index),
                what,
                tool_radius_mm,
                detail,
            },
            other => other,
        }
    }
}
