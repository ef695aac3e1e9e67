//! One step of a contour description: a straight run, an arc or a sharp corner.

/// What a [`Segment`] does to the travelling point, in SI units (metres, radians).
///
/// Signs follow the counter-clockwise traversal of the pocket (pocket interior on the left,
/// seen from +z): a positive turn is a left turn, which a tool inside the pocket sees as a
/// **concave** wall; a negative turn is a right turn, seen as **convex**.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SegmentKind {
    /// A straight wall of `length` metres along the current heading (`length > 0`).
    Line {
        /// Length, m (> 0).
        length: f64,
    },
    /// A circular wall of `radius` metres turning the heading by `sweep` radians while
    /// moving (`radius > 0`, `0 < |sweep| ≤ 2π`); `sweep > 0` is concave, `< 0` convex.
    Arc {
        /// Radius, m (> 0).
        radius: f64,
        /// Signed turn of the heading, rad: > 0 left (concave), < 0 right (convex).
        sweep: f64,
    },
    /// A sharp turn of the heading in place by `angle` radians (`0 < |angle| < π`);
    /// `angle > 0` is a concave corner, `< 0` a convex vertex.
    Corner {
        /// Signed turn of the heading, rad: > 0 left (concave), < 0 right (convex).
        angle: f64,
    },
}

/// One step of a contour: its geometry and an optional feature name (e.g. `"A"`) under which
/// per-feature metrics are reported.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// The geometry of the step.
    pub kind: SegmentKind,
    /// Feature name, unique within a contour, or `None` for an unnamed segment.
    pub name: Option<String>,
}

impl Segment {
    /// A straight wall of `length` metres.
    pub fn line(length: f64) -> Self {
        Self {
            kind: SegmentKind::Line { length },
            name: None,
        }
    }

    /// A circular wall of `radius` metres turning the heading by `sweep` radians
    /// (> 0 concave, < 0 convex).
    pub fn arc(radius: f64, sweep: f64) -> Self {
        Self {
            kind: SegmentKind::Arc { radius, sweep },
            name: None,
        }
    }

    /// A sharp corner turning the heading by `angle` radians (> 0 concave, < 0 convex).
    pub fn corner(angle: f64) -> Self {
        Self {
            kind: SegmentKind::Corner { angle },
            name: None,
        }
    }

    /// The same segment carrying the feature name `name`.
    pub fn named(self, name: impl Into<String>) -> Self {
        Self {
            name: Some(name.into()),
            ..self
        }
    }

    /// Arc length of the wall this segment contributes, m (0 for a corner).
    pub fn length(&self) -> f64 {
        match self.kind {
            SegmentKind::Line { length } => length,
            SegmentKind::Arc { radius, sweep } => radius * sweep.abs(),
            SegmentKind::Corner { .. } => 0.0,
        }
    }

    /// Signed change of heading over this segment, rad (> 0 left / concave).
    pub fn turning(&self) -> f64 {
        match self.kind {
            SegmentKind::Line { .. } => 0.0,
            SegmentKind::Arc { sweep, .. } => sweep,
            SegmentKind::Corner { angle } => angle,
        }
    }
}
