//! Exact contacts of a ball with the wall, for an ideal spring plant `F = k·depth·normal`.

use nalgebra::{Point2, Vector2};

use super::contour::Contour;
use super::piece::{Geometry, left, unit};

/// Overlap of the half-open ownership intervals at tangent junctions, m: a ball centred on
/// the common normal of a junction is then seen by both walls and deduplicated, never missed.
const OWNERSHIP_SLACK: f64 = 1e-12;
/// Two contacts closer than this (m) with normals closer than `1 - SAME_NORMAL_DOT` are one.
const SAME_POINT: f64 = 1e-9;
/// See `SAME_POINT`.
const SAME_NORMAL_DOT: f64 = 1e-9;

/// One contact of a ball with the wall: a local minimum of the distance from the ball centre
/// to the wall that is closer than the ball radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallContact {
    /// The wall point touched, m, workpiece frame.
    pub point: Point2<f64>,
    /// Unit normal at `point` pointing from the wall into the pocket (toward a ball centre
    /// inside the pocket): the direction the wall pushes the ball.
    pub normal: Vector2<f64>,
    /// Penetration, m (> 0): `radius − (centre − point)·normal`; larger than the radius if
    /// the centre has crossed the wall into the material.
    pub depth: f64,
    /// Index of the segment touched (a sharp vertex belongs to its corner segment).
    pub segment: usize,
    /// Arc length of `point`, m.
    pub s: f64,
}

impl Contour {
    /// Fills `out` (after clearing it) with every contact of a ball of `radius` m centred at
    /// `centre` (m, workpiece frame) with the wall.
    ///
    /// A contact is a local minimum over arc length of the distance from `centre` to the wall
    /// that is closer than `radius`. Consequences: a ball at the tangent junction of a line
    /// and an arc gets **one** contact; a ball touching both walls of a sharp concave corner
    /// gets **two** (one per wall, each with its wall normal); near a sharp convex vertex the
    /// vertex itself is the contact, with the radial normal `(centre − vertex)/|…|`.
    /// A ball whose centre is exactly an arc's centre has no distinct minimum on that arc and
    /// gets no contact from it (validation keeps concave arcs at least as wide as the tool).
    ///
    /// Allocation-free once `out` has the capacity (a handful, e.g. `Vec::with_capacity(8)`);
    /// cost linear in the number of segments.
    pub fn ball_contacts(&self, centre: Point2<f64>, radius: f64, out: &mut Vec<BallContact>) {
        out.clear();
        for (index, piece) in self.pieces.iter().enumerate() {
            let start_slack = if piece.sharp_start {
                0.0
            } else {
                OWNERSHIP_SLACK
            };
            let end_slack = if piece.sharp_end {
                0.0
            } else {
                OWNERSHIP_SLACK
            };
            let found = match piece.geometry {
                Geometry::Line { a, dir, length } => {
                    let t = (centre - a).dot(&dir);
                    (t > -start_slack && t < length + end_slack)
                        .then(|| (a + dir * t, left(dir), t))
                }
                Geometry::Arc {
                    centre: o,
                    radius: r,
                    start_angle,
                    sweep,
                } => {
                    let d = centre - o;
                    let norm = d.norm();
                    let along = wrap_around(sweep.signum() * (d.y.atan2(d.x) - start_angle), sweep);
                    let u = along.max(0.0) * r;
                    let inside = along > -start_slack / r && along < sweep.abs() + end_slack / r;
                    (norm > 0.0 && inside).then(|| {
                        let radial = d / norm;
                        let normal = if sweep > 0.0 { -radial } else { radial };
                        (o + radial * r, normal, u)
                    })
                }
                Geometry::Corner {
                    at,
                    heading_in,
                    angle,
                } => {
                    let d = centre - at;
                    let t_in = unit(heading_in);
                    let t_out = unit(heading_in + angle);
                    let bisector = left(unit(heading_in + 0.5 * angle));
                    let is_minimum =
                        d.dot(&t_in) >= -OWNERSHIP_SLACK && d.dot(&t_out) <= OWNERSHIP_SLACK;
                    is_minimum.then(|| {
                        let norm = d.norm();
                        let normal = if norm > 0.0 {
                            d / norm * d.dot(&bisector).signum()
                        } else {
                            bisector
                        };
                        (at, normal, 0.0)
                    })
                }
            };
            let Some((point, normal, u)) = found else {
                continue;
            };
            if (centre - point).norm() >= radius {
                continue;
            }
            let contact = BallContact {
                point,
                normal,
                depth: radius - (centre - point).dot(&normal),
                segment: index,
                s: self.wrap(piece.s0 + u),
            };
            let duplicate = out.iter().any(|c| {
                (c.point - contact.point).norm() < SAME_POINT
                    && c.normal.dot(&contact.normal) > 1.0 - SAME_NORMAL_DOT
            });
            if !duplicate {
                out.push(contact);
            }
        }
    }
}

/// `angle` (rad, measured from an arc start in its sweep direction) mapped so that values
/// just before the start stay slightly negative: into `[-(2π − |sweep|)/2, |sweep| + (2π −
/// |sweep|)/2)`, i.e. split at the middle of the gap the arc does not cover.
fn wrap_around(angle: f64, sweep: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let gap = tau - sweep.abs();
    (angle + 0.5 * gap).rem_euclid(tau) - 0.5 * gap
}
