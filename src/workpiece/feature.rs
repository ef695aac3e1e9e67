//! Named features of a contour (the paper's positions A–E) and their arc-length spans.

use super::piece::Piece;
use super::segment::{Segment, SegmentKind};

/// How a feature's wall bends, as seen by a tool inside the pocket.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Turn {
    /// Turns left while travelling counter-clockwise: an inside corner or a concave arc (the
    /// tool can touch two walls at once in a sharp one).
    Concave,
    /// Turns right: an outside vertex or a convex arc (material bulging into the pocket).
    Convex,
    /// A straight wall.
    Straight,
}

/// A named segment of a contour with its arc-length span, for per-feature metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct Feature {
    /// The segment's feature name, e.g. `"A"`.
    pub name: String,
    /// Index of the named segment in [`super::Contour::segments`].
    pub segment: usize,
    /// Arc length where the feature starts, m.
    pub s_start: f64,
    /// Arc length where it ends, m (equal to `s_start` for a sharp corner; may exceed the
    /// perimeter only by rounding for the last segment).
    pub s_end: f64,
    /// Concave, convex or straight.
    pub turn: Turn,
}

impl Feature {
    /// Distance along the contour from `s` to the span `[s_start, s_end]`, m, going either
    /// way around a loop of length `perimeter` (0 inside the span).
    pub fn cyclic_distance(&self, s: f64, perimeter: f64) -> f64 {
        let ahead = (self.s_start - s).rem_euclid(perimeter);
        let behind = (s - self.s_end).rem_euclid(perimeter);
        let span = self.s_end - self.s_start;
        if (s - self.s_start).rem_euclid(perimeter) <= span {
            0.0
        } else {
            ahead.min(behind)
        }
    }
}

/// The features of a placed segment list, in traversal order.
pub(super) fn collect(segments: &[Segment], pieces: &[Piece]) -> Vec<Feature> {
    segments
        .iter()
        .zip(pieces)
        .enumerate()
        .filter_map(|(segment, (seg, piece))| {
            let name = seg.name.clone()?;
            let turn =
                match seg.kind {
                    SegmentKind::Line { .. } => Turn::Straight,
                    SegmentKind::Arc { sweep: t, .. } | SegmentKind::Corner { angle: t } => {
                        if t > 0.0 { Turn::Concave } else { Turn::Convex }
                    }
                };
            Some(Feature {
                name,
                segment,
                s_start: piece.s0,
                s_end: piece.s0 + piece.geometry.length(),
                turn,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cyclic_distance_wraps_around_the_start() {
        let f = Feature {
            name: "X".to_owned(),
            segment: 0,
            s_start: 0.95,
            s_end: 0.99,
            turn: Turn::Concave,
        };
        assert!((f.cyclic_distance(0.01, 1.0) - 0.02).abs() < 1e-12);
        assert_eq!(f.cyclic_distance(0.97, 1.0), 0.0);
        assert!((f.cyclic_distance(0.90, 1.0) - 0.05).abs() < 1e-12);
    }
}
