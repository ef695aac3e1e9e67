//! Closing a typed contour onto its start: the gap a user's typed lengths may leave, the line
//! lengths that absorb it, the hint that says which length to change when the gap is too
//! large, and the explicit closing wall (`{ close = true }`).

use nalgebra::{Point2, Vector2};

use super::error::WorkpieceError;
use super::piece::{ANGLE_TOL, Geometry, LENGTH_TOL, Piece, cross, place, to_deg, to_mm, wrap_pi};
use super::segment::{Segment, SegmentKind};

/// The largest gap between a contour's end and its start that closes by itself, m (1 µm,
/// 0.001 mm): lengths typed to three decimals of a millimetre leave gaps below it. The lines'
/// lengths absorb such a gap ([`LengthChange`]) and the contour reports what changed
/// ([`super::Contour::closing`]).
pub const CLOSE_TOL: f64 = 1e-6;

/// A change to one line's length, m: `segments[index]` becomes `delta` longer (shorter when
/// negative).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LengthChange {
    /// Index of the line segment.
    pub index: usize,
    /// The change of its length, m.
    pub delta: f64,
}

/// Two lines whose directions differ by less than this (sine of the angle between them) are
/// too near parallel to close a gap between them: the changes would be huge.
const MIN_PAIR_SINE: f64 = 0.17;

/// The change to one line's length, or else to two lines', that moves the contour's end by
/// `gap` (m), keeping every heading: lengthening a line translates everything after it along
/// the line. One line when one runs along the gap (the last such), else the two most nearly
/// perpendicular lines (the later pair on a tie); `None` when no line, or pair, closes it with
/// positive lengths.
pub(super) fn length_changes(pieces: &[Piece], gap: Vector2<f64>) -> Option<Vec<LengthChange>> {
    let lines: Vec<(usize, Vector2<f64>, f64)> = pieces
        .iter()
        .enumerate()
        .filter_map(|(index, piece)| match piece.geometry {
            Geometry::Line { dir, length, .. } => Some((index, dir, length)),
            _ => None,
        })
        .collect();
    let keeps_positive = |length: f64, delta: f64| length + delta > LENGTH_TOL;
    if let Some(&(index, dir, _)) = lines.iter().rev().find(|&&(_, dir, length)| {
        cross(dir, gap).abs() <= LENGTH_TOL && keeps_positive(length, gap.dot(&dir))
    }) {
        return Some(vec![LengthChange {
            index,
            delta: gap.dot(&dir),
        }]);
    }
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (a, &(_, u, _)) in lines.iter().enumerate() {
        for (b, &(_, v, _)) in lines.iter().enumerate().skip(a + 1) {
            let sine = cross(u, v).abs();
            if sine >= MIN_PAIR_SINE {
                pairs.push((sine, a, b));
            }
        }
    }
    pairs.sort_by(|p, q| q.0.total_cmp(&p.0).then((q.1, q.2).cmp(&(p.1, p.2))));
    pairs.into_iter().find_map(|(_, a, b)| {
        let ((i, u, length_i), (j, v, length_j)) = (lines[a], lines[b]);
        let det = cross(u, v);
        let (delta_i, delta_j) = (cross(gap, v) / det, cross(u, gap) / det);
        (keeps_positive(length_i, delta_i) && keeps_positive(length_j, delta_j)).then(|| {
            vec![
                LengthChange {
                    index: i,
                    delta: delta_i,
                },
                LengthChange {
                    index: j,
                    delta: delta_j,
                },
            ]
        })
    })
}

/// `segments` with `changes` applied to their lengths.
pub(super) fn apply(segments: &[Segment], changes: &[LengthChange]) -> Vec<Segment> {
    let mut segments = segments.to_vec();
    for change in changes {
        if let SegmentKind::Line { length } = &mut segments[change.index].kind {
            *length += change.delta;
        }
    }
    segments
}

/// What to type to close a contour that misses its start by `gap` (m): the length changes,
/// in mm with the new lengths, or what else to do.
pub(super) fn hint(segments: &[Segment], pieces: &[Piece], gap: Vector2<f64>) -> String {
    let close = "or end the segments with `{ close = true }` for a straight wall back to the start";
    let Some(changes) = length_changes(pieces, gap) else {
        return format!(
            "no change to one or two lines' lengths closes it (check the arcs); {close}"
        );
    };
    let changes: Vec<String> = changes
        .iter()
        .map(|change| {
            let length = segments[change.index].length() + change.delta;
            let verb = if change.delta >= 0.0 {
                "lengthen"
            } else {
                "shorten"
            };
            format!(
                "{verb} segments[{}].line_mm by {:.6} mm (to {:.6} mm)",
                change.index,
                to_mm(change.delta.abs()),
                to_mm(length)
            )
        })
        .collect();
    format!("{}; {close}", changes.join(" and "))
}

/// `segments` (the user's, the last of which, at `close_index`, is `{ close = true }` and
/// left out) with the closing wall appended: the sharp corner onto a straight wall (named
/// `name`) from their end to `start`, and the sharp corner back onto `heading`. A corner is
/// merged into a corner it meets (the user's last segment, or the first). An end already
/// within [`CLOSE_TOL`] of the start gets no wall, only the corner onto the heading.
pub(super) fn close_onto_start(
    start: Point2<f64>,
    heading: f64,
    segments: Vec<Segment>,
    name: Option<String>,
    close_index: usize,
) -> Result<Vec<Segment>, WorkpieceError> {
    let mut segments = segments;
    let pieces = place(start, heading, &segments);
    let end = pieces.last().map_or(start, |p| p.geometry.end());
    let end_heading = heading + segments.iter().map(Segment::turning).sum::<f64>();
    let to_start = start - end;
    let mut arrive = end_heading;
    if to_start.norm() > CLOSE_TOL {
        let wall_heading = to_start.y.atan2(to_start.x);
        turn(&mut segments, wall_heading - end_heading, close_index)?;
        let wall = Segment::line(to_start.norm());
        segments.push(match name {
            Some(name) => wall.named(name),
            None => wall,
        });
        arrive = wall_heading;
    }
    let back = wrap_pi(heading - arrive);
    if back.abs() > ANGLE_TOL {
        match segments.first_mut().map(|s| &mut s.kind) {
            Some(SegmentKind::Corner { angle }) => {
                let merged = *angle + back;
                check_corner(merged, close_index)?;
                if merged.abs() > ANGLE_TOL {
                    *angle = merged;
                } else {
                    segments.remove(0);
                }
            }
            _ => {
                check_corner(back, close_index)?;
                segments.push(Segment::corner(back));
            }
        }
    }
    Ok(segments)
}

/// Appends a sharp turn of `angle` (rad, wrapped into (−π, π]) to `segments`, merged into the
/// last segment if it is a corner.
fn turn(segments: &mut Vec<Segment>, angle: f64, close_index: usize) -> Result<(), WorkpieceError> {
    let angle = wrap_pi(angle);
    if let Some(SegmentKind::Corner { angle: last }) = segments.last_mut().map(|s| &mut s.kind) {
        let merged = *last + angle;
        check_corner(merged, close_index)?;
        if merged.abs() > ANGLE_TOL {
            *last = merged;
        } else {
            segments.pop();
        }
        return Ok(());
    }
    if angle.abs() > ANGLE_TOL {
        check_corner(angle, close_index)?;
        segments.push(Segment::corner(angle));
    }
    Ok(())
}

/// A corner the closing wall needs must turn by less than 180°: the wall would otherwise run
/// back along the wall it leaves.
fn check_corner(angle: f64, close_index: usize) -> Result<(), WorkpieceError> {
    if angle.abs() < std::f64::consts::PI - ANGLE_TOL {
        Ok(())
    } else {
        Err(WorkpieceError::CloseTurnsBack {
            index: close_index,
            angle_deg: to_deg(angle),
        })
    }
}
