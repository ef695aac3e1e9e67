//! The validated closed contour and its exact ground-truth queries.

use std::f64::consts::TAU;

use nalgebra::{Point2, Vector2};

use super::closing::{self, CLOSE_TOL, LengthChange};
use super::error::WorkpieceError;
use super::feature::Feature;
use super::piece::{
    ANGLE_TOL, Clamp, Geometry, LENGTH_TOL, Piece, left, place, to_deg, to_mm, unit,
};
use super::segment::{Segment, SegmentKind};

/// A validated closed wall contour in the workpiece plane (x right, y up, seen from +z; metres).
///
/// The contour is traversed **counter-clockwise**: the pocket (where the tool runs) is on the
/// left of the direction of travel and the material on the right. It starts at
/// [`Contour::start`] with heading [`Contour::heading`] and is made of [`Segment`]s; arc length
/// `s` runs from 0 at the start to [`Contour::perimeter`] back at the start. All queries are
/// exact and analytic (f64), so the contour is the ground truth for metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct Contour {
    pub(super) start: Point2<f64>,
    pub(super) heading: f64,
    pub(super) segments: Vec<Segment>,
    /// One piece per segment, same index.
    pub(super) pieces: Vec<Piece>,
    pub(super) perimeter: f64,
    pub(super) features: Vec<Feature>,
    pub(super) closing: Closing,
}

/// How a contour was closed onto its start: the gap its segments left, m (0 when they closed
/// exactly, at most [`CLOSE_TOL`]), and the line lengths changed to close it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Closing {
    /// Distance from the end of the segments as given to the start, m.
    pub gap: f64,
    /// The changes to line lengths that closed it (empty when it closed exactly).
    pub changes: Vec<LengthChange>,
}

/// A point on the contour with its local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContourPoint {
    /// Arc length, m, wrapped into `[0, perimeter)`.
    pub s: f64,
    /// Index of the segment the point lies on (at a junction: the segment that starts there).
    pub segment: usize,
    /// Position, m, workpiece frame.
    pub position: Point2<f64>,
    /// Unit tangent in the direction of travel (counter-clockwise around the pocket).
    pub tangent: Vector2<f64>,
    /// Unit normal pointing into the pocket (the tangent turned +90°).
    pub inward_normal: Vector2<f64>,
}

/// The point of the contour closest to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestPoint {
    /// The closest point on the wall, m, workpiece frame.
    pub point: Point2<f64>,
    /// Its arc length, m, in `[0, perimeter)`.
    pub s: f64,
    /// Index of the segment it lies on (a sharp vertex belongs to its corner segment).
    pub segment: usize,
    /// Euclidean distance from the query point, m (≥ 0).
    pub distance: f64,
    /// Signed distance, m: **negative inside the pocket**, positive in the material, zero on
    /// the wall; `|signed_distance| == distance`.
    pub signed_distance: f64,
    /// Unit normal at the closest point pointing into the pocket; at a sharp vertex the
    /// bisector of the inward normals of the two walls meeting there.
    pub inward_normal: Vector2<f64>,
}

impl Contour {
    /// Validates and places a contour starting at `start` (m) with heading `heading` (rad
    /// from +x) and made of `segments`.
    ///
    /// Rejected: no line or arc; non-finite start or heading; lengths and radii that are not
    /// positive and finite; corner angles outside `0 < |angle| < π`; arc sweeps outside
    /// `0 < |sweep| ≤ 2π`; two corners in a row; duplicate feature names; a total turning
    /// other than +2π (counter-clockwise, closing the heading); an end point more than
    /// [`CLOSE_TOL`] (1 µm) from the start, with the line lengths that would close it in the
    /// error; walls that cross or touch away from their shared junctions. An end within
    /// [`CLOSE_TOL`] of the start is closed by changing one or two lines' lengths by the gap
    /// ([`Contour::closing`] says which). Whether a tool fits is checked by
    /// [`Contour::check_tool_fits`].
    pub fn new(
        start: Point2<f64>,
        heading: f64,
        segments: Vec<Segment>,
    ) -> Result<Self, WorkpieceError> {
        check_inputs(start, heading, &segments)?;
        let turning: f64 = segments.iter().map(Segment::turning).sum();
        if (turning - TAU).abs() > ANGLE_TOL * segments.len() as f64 {
            return Err(WorkpieceError::WrongTurning {
                turning_deg: to_deg(turning),
                missing_deg: to_deg(TAU - turning),
            });
        }
        let placed = place(start, heading, &segments);
        let end = placed.last().map_or(start, |p| p.geometry.end());
        let gap = start - end;
        let (segments, pieces, closing) = if gap.norm() <= LENGTH_TOL {
            (segments, placed, Closing::default())
        } else if gap.norm() <= CLOSE_TOL
            && let Some(changes) = closing::length_changes(&placed, gap)
        {
            let segments = closing::apply(&segments, &changes);
            let pieces = place(start, heading, &segments);
            let closing = Closing {
                gap: gap.norm(),
                changes,
            };
            (segments, pieces, closing)
        } else {
            return Err(WorkpieceError::NotClosed {
                end_x_mm: to_mm(end.x),
                end_y_mm: to_mm(end.y),
                start_x_mm: to_mm(start.x),
                start_y_mm: to_mm(start.y),
                gap_mm: to_mm(gap.norm()),
                fix: closing::hint(&segments, &placed, gap),
            });
        };
        check_simple(&pieces)?;
        let perimeter = segments.iter().map(Segment::length).sum();
        let features = super::feature::collect(&segments, &pieces);
        Ok(Self {
            start,
            heading,
            segments,
            pieces,
            perimeter,
            features,
            closing,
        })
    }

    /// How the segments were closed onto the start: the gap they left and the line lengths
    /// changed to close it.
    pub fn closing(&self) -> &Closing {
        &self.closing
    }

    /// Start point, m, workpiece frame.
    pub fn start(&self) -> Point2<f64> {
        self.start
    }

    /// Heading at the start, rad from +x (counter-clockwise positive).
    pub fn heading(&self) -> f64 {
        self.heading
    }

    /// The segments, in traversal order.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Total wall length, m.
    pub fn perimeter(&self) -> f64 {
        self.perimeter
    }

    /// Arc-length span `[s_start, s_end]` of segment `index`, m (equal ends for a corner), or
    /// `None` if there is no such segment.
    pub fn segment_span(&self, index: usize) -> Option<(f64, f64)> {
        self.pieces
            .get(index)
            .map(|p| (p.s0, p.s0 + p.geometry.length()))
    }

    /// The arc length of every sharp corner, named or not, m, in traversal order.
    pub fn sharp_corners(&self) -> Vec<f64> {
        self.segments
            .iter()
            .zip(&self.pieces)
            .filter(|(segment, _)| matches!(segment.kind, SegmentKind::Corner { .. }))
            .map(|(_, piece)| piece.s0)
            .collect()
    }

    /// The named features, in traversal order.
    pub fn features(&self) -> &[Feature] {
        &self.features
    }

    /// The feature called `name`, if any.
    pub fn feature(&self, name: &str) -> Option<&Feature> {
        self.features.iter().find(|f| f.name == name)
    }

    /// The feature whose arc-length span, widened by `window` m on both sides (cyclically),
    /// contains `s`; the nearest one if several do. Use it to attribute a sample to a
    /// feature for per-feature metrics (see [`super::DEFAULT_FEATURE_WINDOW`]).
    pub fn feature_at(&self, s: f64, window: f64) -> Option<&Feature> {
        let s = self.wrap(s);
        self.features
            .iter()
            .map(|f| (f, f.cyclic_distance(s, self.perimeter)))
            .filter(|&(_, d)| d <= window)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(f, _)| f)
    }

    /// The feature the point `p` (m) belongs to: [`Contour::feature_at`] of its closest
    /// point's arc length.
    pub fn feature_near(&self, p: Point2<f64>, window: f64) -> Option<&Feature> {
        self.feature_at(self.closest_point(p).s, window)
    }

    /// `s` wrapped into `[0, perimeter)`.
    pub(super) fn wrap(&self, s: f64) -> f64 {
        let w = s.rem_euclid(self.perimeter);
        if w >= self.perimeter { 0.0 } else { w }
    }

    /// The point at arc length `s` m (any value; wrapped around the loop) with its tangent
    /// and inward normal. At a sharp corner it returns the vertex with the tangent of the
    /// wall that starts there.
    pub fn point_at(&self, s: f64) -> ContourPoint {
        let s = self.wrap(s);
        let index = self.pieces.partition_point(|p| p.s0 <= s).saturating_sub(1);
        let piece = &self.pieces[index];
        let (position, tangent) = piece.geometry.frame_at(s - piece.s0);
        ContourPoint {
            s,
            segment: index,
            position,
            tangent,
            inward_normal: left(tangent),
        }
    }

    /// The contour as a closed polyline, workpiece frame, m: every junction and corner vertex
    /// exactly, arcs cut into chords of at most `max_chord_m`; the start point closes it.
    pub fn polyline(&self, max_chord_m: f64) -> Vec<Point2<f64>> {
        let mut points = Vec::new();
        for (index, segment) in self.segments().iter().enumerate() {
            let Some((s0, s1)) = self.segment_span(index) else {
                continue;
            };
            let chords = match segment.kind {
                SegmentKind::Arc { .. } => ((s1 - s0) / max_chord_m).ceil().max(1.0) as usize,
                SegmentKind::Line { .. } => 1,
                // A corner's vertex is the end of the segment before it.
                SegmentKind::Corner { .. } => 0,
            };
            points.extend((0..chords).map(|k| {
                self.point_at(s0 + (s1 - s0) * k as f64 / chords as f64)
                    .position
            }));
        }
        points.push(self.start());
        points
    }

    /// The wall point closest to `p` (m, workpiece frame), exactly.
    pub fn closest_point(&self, p: Point2<f64>) -> ClosestPoint {
        let mut best: Option<ClosestPoint> = None;
        for (index, piece) in self.pieces.iter().enumerate() {
            let (q, u, normal, clamp) = piece.geometry.closest(p);
            let covered_by_corner = (clamp == Clamp::Start && piece.sharp_start)
                || (clamp == Clamp::End && piece.sharp_end);
            if covered_by_corner {
                continue;
            }
            let distance = (p - q).norm();
            if best.is_none_or(|b| distance < b.distance) {
                let inside = (p - q).dot(&normal) >= 0.0;
                best = Some(ClosestPoint {
                    point: q,
                    s: self.wrap(piece.s0 + u),
                    segment: index,
                    distance,
                    signed_distance: if inside { -distance } else { distance },
                    inward_normal: normal,
                });
            }
        }
        best.unwrap_or(ClosestPoint {
            point: self.start,
            s: 0.0,
            segment: 0,
            distance: (p - self.start).norm(),
            signed_distance: (p - self.start).norm(),
            inward_normal: left(unit(self.heading)),
        })
    }

    /// Signed distance from `p` (m) to the wall, m: negative inside the pocket, positive in
    /// the material.
    pub fn signed_distance(&self, p: Point2<f64>) -> f64 {
        self.closest_point(p).signed_distance
    }

    /// Checks that a ball tool of radius `tool_radius` m can reach every wall: every concave
    /// arc must have a radius of at least `tool_radius`.
    pub fn check_tool_fits(&self, tool_radius: f64) -> Result<(), WorkpieceError> {
        if !(tool_radius.is_finite() && tool_radius > 0.0) {
            return Err(WorkpieceError::NotPositive {
                field: "tool_radius_mm".to_owned(),
                what: "tool radius",
                value: to_mm(tool_radius),
            });
        }
        for (index, segment) in self.segments.iter().enumerate() {
            if let SegmentKind::Arc { radius, sweep } = segment.kind
                && sweep > 0.0
                && radius < tool_radius - LENGTH_TOL
            {
                return Err(WorkpieceError::ConcaveArcTooTight {
                    index,
                    radius_mm: to_mm(radius),
                    tool_radius_mm: to_mm(tool_radius),
                });
            }
        }
        Ok(())
    }
}

/// Validates every number and the segment sequence, before any geometry is placed.
fn check_inputs(
    start: Point2<f64>,
    heading: f64,
    segments: &[Segment],
) -> Result<(), WorkpieceError> {
    for (axis, value) in [("start_mm[0]", start.x), ("start_mm[1]", start.y)] {
        if !value.is_finite() {
            return Err(WorkpieceError::NotFinite {
                field: axis.to_owned(),
                what: "start coordinate",
                value: to_mm(value),
            });
        }
    }
    if !heading.is_finite() {
        return Err(WorkpieceError::NotFinite {
            field: "heading_deg".to_owned(),
            what: "start heading",
            value: to_deg(heading),
        });
    }
    if !segments
        .iter()
        .any(|s| !matches!(s.kind, SegmentKind::Corner { .. }))
    {
        return Err(WorkpieceError::NoWall);
    }
    for (index, segment) in segments.iter().enumerate() {
        check_segment(index, segment)?;
        let previous = (index + segments.len() - 1) % segments.len();
        if previous != index
            && matches!(segment.kind, SegmentKind::Corner { .. })
            && matches!(segments[previous].kind, SegmentKind::Corner { .. })
        {
            return Err(WorkpieceError::ConsecutiveCorners { index, previous });
        }
        if let Some(name) = &segment.name
            && let Some(first) = segments[..index]
                .iter()
                .position(|s| s.name.as_ref() == Some(name))
        {
            return Err(WorkpieceError::DuplicateFeatureName {
                index,
                name: name.clone(),
                first,
            });
        }
    }
    Ok(())
}

/// Validates the numbers of one segment.
fn check_segment(index: usize, segment: &Segment) -> Result<(), WorkpieceError> {
    let positive = |key: &str, what: &'static str, value: f64| {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(WorkpieceError::NotPositive {
                field: format!("segments[{index}].{key}"),
                what,
                value: to_mm(value),
            })
        }
    };
    let angle = |key: &str, what: &'static str, value: f64, limit: f64, inclusive: bool| {
        let inside = if inclusive {
            value.abs() <= limit + ANGLE_TOL
        } else {
            value.abs() < limit - ANGLE_TOL
        };
        if value.is_finite() && value != 0.0 && inside {
            Ok(())
        } else {
            Err(WorkpieceError::AngleOutOfRange {
                field: format!("segments[{index}].{key}"),
                what,
                value_deg: to_deg(value),
                limit_deg: to_deg(limit),
            })
        }
    };
    match segment.kind {
        SegmentKind::Line { length } => positive("line_mm", "line length", length),
        SegmentKind::Arc { radius, sweep } => {
            positive("arc_radius_mm", "arc radius", radius)?;
            angle("sweep_deg", "arc sweep", sweep, TAU, true)
        }
        SegmentKind::Corner { angle: a } => {
            angle("corner_deg", "corner angle", a, std::f64::consts::PI, false)
        }
    }
}

/// Rejects walls that cross or touch away from the junctions adjacent walls share.
fn check_simple(pieces: &[Piece]) -> Result<(), WorkpieceError> {
    let walls: Vec<usize> = (0..pieces.len())
        .filter(|&i| !matches!(pieces[i].geometry, Geometry::Corner { .. }))
        .collect();
    let m = walls.len();
    for a in 0..m {
        for b in a + 1..m {
            let (ga, gb) = (&pieces[walls[a]].geometry, &pieces[walls[b]].geometry);
            let mut junctions = [Point2::origin(); 2];
            let mut n = 0;
            if b == a + 1 {
                junctions[n] = ga.end();
                n += 1;
            }
            if a == 0 && b == m - 1 {
                junctions[n] = gb.end();
                n += 1;
            }
            if let Some(q) = ga.crossing(gb, &junctions[..n]) {
                return Err(WorkpieceError::SelfIntersecting {
                    first: walls[a],
                    second: walls[b],
                    x_mm: to_mm(q.x),
                    y_mm: to_mm(q.y),
                });
            }
        }
    }
    Ok(())
}
