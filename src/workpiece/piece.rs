//! Placed geometry of one segment (absolute position in the workpiece plane), the placing of
//! a segment list, and the exact primitive queries the contour is built from: closest point,
//! tangent and normal, and intersection of two pieces.

use std::f64::consts::TAU;

use nalgebra::{Point2, Vector2};

use super::segment::{Segment, SegmentKind};

/// Two points closer than this are the same point, m (1e-6 mm).
pub(super) const LENGTH_TOL: f64 = 1e-9;
/// Two headings closer than this are the same heading, rad.
pub(super) const ANGLE_TOL: f64 = 1e-9;

/// One segment placed in the plane.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Piece {
    /// Arc length at the piece start, m.
    pub(super) s0: f64,
    /// Placed geometry.
    pub(super) geometry: Geometry,
    /// The piece is a line or arc preceded by a sharp corner.
    pub(super) sharp_start: bool,
    /// The piece is a line or arc followed by a sharp corner.
    pub(super) sharp_end: bool,
}

/// Places every segment in the plane (validated numbers assumed).
pub(super) fn place(start: Point2<f64>, heading: f64, segments: &[Segment]) -> Vec<Piece> {
    let mut pieces = Vec::with_capacity(segments.len());
    let (mut p, mut theta, mut s) = (start, heading, 0.0);
    for segment in segments {
        let geometry = match segment.kind {
            SegmentKind::Line { length } => Geometry::Line {
                a: p,
                dir: unit(theta),
                length,
            },
            SegmentKind::Arc { radius, sweep } => {
                let centre = p + left(unit(theta)) * (radius * sweep.signum());
                let d = p - centre;
                Geometry::Arc {
                    centre,
                    radius,
                    start_angle: d.y.atan2(d.x),
                    sweep,
                }
            }
            SegmentKind::Corner { angle } => Geometry::Corner {
                at: p,
                heading_in: theta,
                angle,
            },
        };
        pieces.push(Piece {
            s0: s,
            geometry,
            sharp_start: false,
            sharp_end: false,
        });
        p = geometry.end();
        theta += segment.turning();
        s += segment.length();
    }
    let corners: Vec<bool> = pieces
        .iter()
        .map(|p| matches!(p.geometry, Geometry::Corner { .. }))
        .collect();
    let n = pieces.len();
    for (i, piece) in pieces.iter_mut().enumerate() {
        if !corners[i] {
            piece.sharp_start = corners[(i + n - 1) % n];
            piece.sharp_end = corners[(i + 1) % n];
        }
    }
    pieces
}

/// Intersections closer than this to a junction two adjacent pieces share are that
/// junction, m (1e-4 mm): tangent junctions yield numerically split double roots there.
const JUNCTION_TOL: f64 = 1e-7;

/// `m` metres in millimetres, rounded to 1e-9 mm so messages print `13`, not
/// `12.999999999999998`.
pub(super) fn to_mm(m: f64) -> f64 {
    (m * 1e12).round() / 1e9 + 0.0
}

/// `rad` radians in degrees, rounded to 1e-9° for messages.
pub(super) fn to_deg(rad: f64) -> f64 {
    (rad.to_degrees() * 1e9).round() / 1e9 + 0.0
}

/// Unit vector at `angle` rad from +x.
pub(super) fn unit(angle: f64) -> Vector2<f64> {
    Vector2::new(angle.cos(), angle.sin())
}

/// `v` turned by +90° (to the left).
pub(super) fn left(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

/// z component of the cross product `a × b`.
pub(super) fn cross(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Heading of `v`, rad.
pub(super) fn heading_of(v: Vector2<f64>) -> f64 {
    v.y.atan2(v.x)
}

/// `angle` wrapped into (−π, π].
pub(super) fn wrap_pi(angle: f64) -> f64 {
    let a = angle.rem_euclid(TAU);
    if a > std::f64::consts::PI { a - TAU } else { a }
}

/// Where along a piece a closest point fell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Clamp {
    /// Strictly inside the piece.
    Interior,
    /// At the start point.
    Start,
    /// At the end point.
    End,
}

/// The placed geometry of one segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Geometry {
    /// Straight wall from `a` along the unit vector `dir` for `length` m.
    Line {
        /// Start point, m.
        a: Point2<f64>,
        /// Unit direction of travel.
        dir: Vector2<f64>,
        /// Length, m.
        length: f64,
    },
    /// Circular wall around `centre`, starting at polar angle `start_angle` (rad, from +x
    /// about `centre`) and sweeping `sweep` rad (> 0 counter-clockwise about the centre).
    Arc {
        /// Centre, m.
        centre: Point2<f64>,
        /// Radius, m.
        radius: f64,
        /// Polar angle of the start point about the centre, rad.
        start_angle: f64,
        /// Signed sweep, rad.
        sweep: f64,
    },
    /// Sharp turn at `at` from heading `heading_in` by `angle` rad.
    Corner {
        /// Vertex, m.
        at: Point2<f64>,
        /// Heading arriving at the vertex, rad.
        heading_in: f64,
        /// Signed turn, rad.
        angle: f64,
    },
}

impl Geometry {
    /// Arc length, m.
    pub(super) fn length(&self) -> f64 {
        match *self {
            Self::Line { length, .. } => length,
            Self::Arc { radius, sweep, .. } => radius * sweep.abs(),
            Self::Corner { .. } => 0.0,
        }
    }

    /// Point, unit tangent (direction of travel) at arc length `u` from the piece start.
    pub(super) fn frame_at(&self, u: f64) -> (Point2<f64>, Vector2<f64>) {
        match *self {
            Self::Line { a, dir, .. } => (a + dir * u, dir),
            Self::Arc {
                centre,
                radius,
                start_angle,
                sweep,
            } => {
                let phi = start_angle + sweep.signum() * u / radius;
                let radial = unit(phi);
                (centre + radial * radius, left(radial) * sweep.signum())
            }
            Self::Corner {
                at,
                heading_in,
                angle,
            } => (at, unit(heading_in + angle)),
        }
    }

    /// Start point.
    pub(super) fn start(&self) -> Point2<f64> {
        self.frame_at(0.0).0
    }

    /// End point.
    pub(super) fn end(&self) -> Point2<f64> {
        self.frame_at(self.length()).0
    }

    /// Unit tangent arriving at the end.
    pub(super) fn end_tangent(&self) -> Vector2<f64> {
        match *self {
            Self::Corner { heading_in, .. } => unit(heading_in),
            _ => self.frame_at(self.length()).1,
        }
    }

    /// Unit tangent leaving the start.
    pub(super) fn start_tangent(&self) -> Vector2<f64> {
        self.frame_at(0.0).1
    }

    /// Closest point of the piece to `p`: the point, its arc length from the piece start, the
    /// unit inward normal used for the inside/outside sign there, and where it fell.
    ///
    /// For a corner the point is the vertex and the normal the bisector of the inward
    /// normals before and after it.
    pub(super) fn closest(&self, p: Point2<f64>) -> (Point2<f64>, f64, Vector2<f64>, Clamp) {
        match *self {
            Self::Line { a, dir, length } => {
                let t = (p - a).dot(&dir);
                let (u, clamp) = if t <= 0.0 {
                    (0.0, Clamp::Start)
                } else if t >= length {
                    (length, Clamp::End)
                } else {
                    (t, Clamp::Interior)
                };
                (a + dir * u, u, left(dir), clamp)
            }
            Self::Arc {
                centre,
                radius,
                start_angle,
                sweep,
            } => {
                let d = p - centre;
                let phi = heading_of(d);
                let delta = (sweep.signum() * (phi - start_angle)).rem_euclid(TAU);
                if delta <= sweep.abs() && d.norm_squared() > 0.0 {
                    let u = delta * radius;
                    let (q, t) = self.frame_at(u);
                    (q, u, left(t), Clamp::Interior)
                } else {
                    let (qs, ts) = self.frame_at(0.0);
                    let (qe, te) = self.frame_at(self.length());
                    if (p - qs).norm_squared() <= (p - qe).norm_squared() {
                        (qs, 0.0, left(ts), Clamp::Start)
                    } else {
                        (qe, self.length(), left(te), Clamp::End)
                    }
                }
            }
            Self::Corner {
                at,
                heading_in,
                angle,
            } => (
                at,
                0.0,
                left(unit(heading_in + 0.5 * angle)),
                Clamp::Interior,
            ),
        }
    }

    /// A point where `self` and `other` cross or touch, ignoring points within
    /// `JUNCTION_TOL` of any point in `junctions` (the junctions the two pieces share).
    pub(super) fn crossing(&self, other: &Self, junctions: &[Point2<f64>]) -> Option<Point2<f64>> {
        let mut found = [Point2::origin(); 2];
        let n = match (*self, *other) {
            (Self::Line { .. }, Self::Line { .. }) => line_line(self, other, &mut found),
            (Self::Line { .. }, Self::Arc { .. }) => line_arc(self, other, &mut found),
            (Self::Arc { .. }, Self::Line { .. }) => line_arc(other, self, &mut found),
            (Self::Arc { .. }, Self::Arc { .. }) => arc_arc(self, other, &mut found),
            _ => 0,
        };
        found[..n]
            .iter()
            .copied()
            .find(|q| junctions.iter().all(|j| (q - j).norm() > JUNCTION_TOL))
    }

    /// Whether the polar angle `phi` (about an arc's centre) lies on the arc, with an
    /// angular tolerance `tol` rad. Always false for lines and corners.
    fn arc_contains(&self, phi: f64, tol: f64) -> bool {
        match *self {
            Self::Arc {
                start_angle, sweep, ..
            } => {
                let delta = (sweep.signum() * (phi - start_angle)).rem_euclid(TAU);
                delta <= sweep.abs() + tol || delta >= TAU - tol
            }
            _ => false,
        }
    }
}

/// Crossings of two lines; returns how many points were written to `out`.
fn line_line(l1: &Geometry, l2: &Geometry, out: &mut [Point2<f64>; 2]) -> usize {
    let (
        Geometry::Line {
            a: a1,
            dir: d1,
            length: len1,
        },
        Geometry::Line {
            a: a2,
            dir: d2,
            length: len2,
        },
    ) = (*l1, *l2)
    else {
        return 0;
    };
    let r = a2 - a1;
    let denom = cross(d1, d2);
    if denom.abs() < 1e-12 {
        if cross(d1, r).abs() > LENGTH_TOL {
            return 0;
        }
        let t_a = r.dot(&d1);
        let t_b = t_a + len2 * d2.dot(&d1);
        let lo = t_a.min(t_b).max(0.0);
        let hi = t_a.max(t_b).min(len1);
        if hi < lo - LENGTH_TOL {
            return 0;
        }
        out[0] = a1 + d1 * lo;
        out[1] = a1 + d1 * (0.5 * (lo + hi));
        return 2;
    }
    let t = cross(r, d2) / denom;
    let u = cross(r, d1) / denom;
    if (-LENGTH_TOL..=len1 + LENGTH_TOL).contains(&t)
        && (-LENGTH_TOL..=len2 + LENGTH_TOL).contains(&u)
    {
        out[0] = a1 + d1 * t;
        1
    } else {
        0
    }
}

/// Crossings of a line and an arc; returns how many points were written to `out`.
fn line_arc(line: &Geometry, arc: &Geometry, out: &mut [Point2<f64>; 2]) -> usize {
    let (Geometry::Line { a, dir, length }, Geometry::Arc { centre, radius, .. }) = (*line, *arc)
    else {
        return 0;
    };
    let f = a - centre;
    let b = dir.dot(&f);
    let disc = b * b - (f.norm_squared() - radius * radius);
    let roots = if disc >= 0.0 {
        let s = disc.sqrt();
        [-b - s, -b + s]
    } else if disc > -2.0 * radius * LENGTH_TOL {
        [-b, -b]
    } else {
        return 0;
    };
    let mut n = 0;
    for t in roots {
        if (-LENGTH_TOL..=length + LENGTH_TOL).contains(&t) {
            let q = a + dir * t;
            if arc.arc_contains(heading_of(q - centre), LENGTH_TOL / radius) {
                out[n] = q;
                n += 1;
            }
        }
    }
    n
}

/// Crossings of two arcs; returns how many points were written to `out`.
fn arc_arc(g1: &Geometry, g2: &Geometry, out: &mut [Point2<f64>; 2]) -> usize {
    let (
        Geometry::Arc {
            centre: o1,
            radius: r1,
            start_angle: s1,
            sweep: w1,
        },
        Geometry::Arc {
            centre: o2,
            radius: r2,
            start_angle: s2,
            sweep: w2,
        },
    ) = (*g1, *g2)
    else {
        return 0;
    };
    let e = o2 - o1;
    let d = e.norm();
    if d < LENGTH_TOL {
        if (r1 - r2).abs() > LENGTH_TOL {
            return 0;
        }
        // Same circle: do the angular spans overlap by more than a point?
        let (lo1, len1) = (if w1 > 0.0 { s1 } else { s1 + w1 }, w1.abs());
        let (lo2, len2) = (if w2 > 0.0 { s2 } else { s2 + w2 }, w2.abs());
        let tol = LENGTH_TOL / r1;
        let d12 = (lo2 - lo1).rem_euclid(TAU);
        let d21 = (lo1 - lo2).rem_euclid(TAU);
        let mid = if d12 < len1 - tol {
            lo2 + 0.5 * (len1 - d12).min(len2)
        } else if d21 < len2 - tol {
            lo1 + 0.5 * (len2 - d21).min(len1)
        } else {
            return 0;
        };
        out[0] = o1 + unit(mid) * r1;
        return 1;
    }
    if d > r1 + r2 + LENGTH_TOL || d < (r1 - r2).abs() - LENGTH_TOL {
        return 0;
    }
    let along = (d * d + r1 * r1 - r2 * r2) / (2.0 * d);
    let h = (r1 * r1 - along * along).max(0.0).sqrt();
    let ex = e / d;
    let base = o1 + ex * along;
    let mut n = 0;
    for q in [base + left(ex) * h, base - left(ex) * h] {
        let on1 = g1.arc_contains(heading_of(q - o1), LENGTH_TOL / r1);
        let on2 = g2.arc_contains(heading_of(q - o2), LENGTH_TOL / r2);
        if on1 && on2 {
            out[n] = q;
            n += 1;
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn arc_frame_turns_left_for_positive_sweep() {
        let arc = Geometry::Arc {
            centre: Point2::new(0.0, 1.0),
            radius: 1.0,
            start_angle: -FRAC_PI_2,
            sweep: FRAC_PI_2,
        };
        let (p, t) = arc.frame_at(FRAC_PI_2);
        assert!((p - Point2::new(1.0, 1.0)).norm() < 1e-15);
        assert!((t - Vector2::new(0.0, 1.0)).norm() < 1e-15);
        assert!((arc.start_tangent() - Vector2::new(1.0, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn crossing_lines_and_circles() {
        let l1 = Geometry::Line {
            a: Point2::new(-1.0, 0.0),
            dir: Vector2::new(1.0, 0.0),
            length: 2.0,
        };
        let l2 = Geometry::Line {
            a: Point2::new(0.0, -1.0),
            dir: Vector2::new(0.0, 1.0),
            length: 2.0,
        };
        let q = l1.crossing(&l2, &[]).expect("they cross");
        assert!(q.coords.norm() < 1e-15);
        let circle = Geometry::Arc {
            centre: Point2::origin(),
            radius: 0.5,
            start_angle: 0.0,
            sweep: PI,
        };
        let q = l2.crossing(&circle, &[]).expect("the upper half is hit");
        assert!((q - Point2::new(0.0, 0.5)).norm() < 1e-15);
        let lower = Geometry::Arc {
            centre: Point2::new(0.0, 0.6),
            radius: 0.5,
            start_angle: PI,
            sweep: PI,
        };
        assert!(circle.crossing(&lower, &[]).is_some());
        assert_eq!(l1.crossing(&l2, &[Point2::origin()]), None);
    }

    #[test]
    fn wrap_pi_range() {
        assert!((wrap_pi(3.0 * PI / 2.0) + FRAC_PI_2).abs() < 1e-15);
        assert!((wrap_pi(PI) - PI).abs() < 1e-15);
    }
}
