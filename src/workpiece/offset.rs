//! The ideal tool-centre path: the contour offset into the pocket by the ball radius.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::{Point2, Vector2};

use super::contour::Contour;
use super::error::WorkpieceError;
use super::piece::{
    ANGLE_TOL, Geometry, LENGTH_TOL, cross, heading_of, left, to_deg, to_mm, wrap_pi,
};
use super::segment::{Segment, SegmentKind};

/// One element of the offset path while it is being built.
#[derive(Debug, Clone)]
enum Item {
    /// A wall of the centre path (line or arc), from original segment `source`.
    Wall {
        geometry: Geometry,
        source: usize,
        name: Option<String>,
    },
    /// A sharp turn of the centre path from original segment `source`: a concave corner whose
    /// neighbours still have to be trimmed to meet (`trim`), or a concave arc exactly as tight
    /// as the tool, which shrinks to a point.
    Joint {
        trim: bool,
        source: usize,
        name: Option<String>,
    },
}

impl Contour {
    /// The ideal centre path of a ball of radius `tool_radius` m rolling along the inside of
    /// the wall, as a closed contour with the same queries (closest point, perimeter, …).
    ///
    /// Per segment: lines shift inward by the radius (trimmed where they meet at concave
    /// corners, which stay sharp corners of the same angle between lines — the ball touches
    /// both walls there); concave arcs of radius R become arcs of R − r (a sharp corner at
    /// the arc centre when R = r); convex arcs become R + r; convex corners become arcs of
    /// radius r around the vertex. Each piece keeps its segment's feature name.
    ///
    /// Errors: the tool is too big for a concave arc ([`Contour::check_tool_fits`]), a
    /// segment's part vanishes under trimming (feature too small for the tool), or the path
    /// crosses itself (a neck narrower than the tool); the error names the original segment.
    pub fn offset_inward(&self, tool_radius: f64) -> Result<Contour, WorkpieceError> {
        self.check_tool_fits(tool_radius)?;
        let r = tool_radius;
        let mut items = Vec::with_capacity(self.segments.len());
        for (source, (segment, piece)) in self.segments.iter().zip(&self.pieces).enumerate() {
            let name = segment.name.clone();
            let item = match (segment.kind, piece.geometry) {
                (SegmentKind::Line { .. }, Geometry::Line { a, dir, length }) => Item::Wall {
                    geometry: Geometry::Line {
                        a: a + left(dir) * r,
                        dir,
                        length,
                    },
                    source,
                    name,
                },
                (
                    SegmentKind::Arc { .. },
                    Geometry::Arc {
                        centre,
                        radius,
                        start_angle,
                        sweep,
                    },
                ) => {
                    let new_radius = if sweep > 0.0 { radius - r } else { radius + r };
                    if new_radius <= LENGTH_TOL {
                        if sweep.abs() >= PI {
                            return Err(WorkpieceError::ToolPathCusp {
                                index: source,
                                radius_mm: to_mm(radius),
                                sweep_deg: to_deg(sweep),
                            });
                        }
                        Item::Joint {
                            trim: false,
                            source,
                            name,
                        }
                    } else {
                        Item::Wall {
                            geometry: Geometry::Arc {
                                centre,
                                radius: new_radius,
                                start_angle,
                                sweep,
                            },
                            source,
                            name,
                        }
                    }
                }
                (SegmentKind::Corner { angle }, Geometry::Corner { at, heading_in, .. }) => {
                    if angle > 0.0 {
                        Item::Joint {
                            trim: true,
                            source,
                            name,
                        }
                    } else {
                        Item::Wall {
                            geometry: Geometry::Arc {
                                centre: at,
                                radius: r,
                                start_angle: heading_in + FRAC_PI_2,
                                sweep: angle,
                            },
                            source,
                            name,
                        }
                    }
                }
                _ => continue,
            };
            items.push(item);
        }
        trim_concave_corners(&mut items, r)?;
        let (start, heading, segments, sources) = to_segments(&items);
        Contour::new(start, heading, segments).map_err(|e| match e {
            WorkpieceError::SelfIntersecting {
                first,
                second,
                x_mm,
                y_mm,
            } => WorkpieceError::ToolPathSelfIntersects {
                first: sources.get(first).copied().unwrap_or(first),
                second: sources.get(second).copied().unwrap_or(second),
                tool_radius_mm: to_mm(r),
                x_mm,
                y_mm,
            },
            other => other,
        })
    }
}

/// Trims the walls on both sides of every concave-corner joint so that they end and start
/// at their intersection.
fn trim_concave_corners(items: &mut [Item], r: f64) -> Result<(), WorkpieceError> {
    let n = items.len();
    for k in 0..n {
        let Item::Joint {
            trim: true, source, ..
        } = items[k]
        else {
            continue;
        };
        let (before, after) = ((k + n - 1) % n, (k + 1) % n);
        let (Item::Wall { geometry: p, .. }, Item::Wall { geometry: q, .. }) =
            (&items[before], &items[after])
        else {
            return Err(WorkpieceError::ToolPathVanishes {
                index: source,
                what: "corner",
                tool_radius_mm: to_mm(r),
                detail: "a neighbouring arc shrinks to a point".to_owned(),
            });
        };
        let near = Point2::from((p.end().coords + q.start().coords) * 0.5);
        let meet = meeting_point(p, q, near).ok_or_else(|| WorkpieceError::ToolPathVanishes {
            index: source,
            what: "corner",
            tool_radius_mm: to_mm(r),
            detail: "the offset walls on both sides no longer meet".to_owned(),
        })?;
        if let Item::Wall {
            geometry, source, ..
        } = &mut items[before]
        {
            *geometry = trimmed(geometry, meet, false, *source, r)?;
        }
        if let Item::Wall {
            geometry, source, ..
        } = &mut items[after]
        {
            *geometry = trimmed(geometry, meet, true, *source, r)?;
        }
    }
    Ok(())
}

/// Intersection of the full line / circle carrying `p` with the one carrying `q`, nearest to
/// `near`.
fn meeting_point(p: &Geometry, q: &Geometry, near: Point2<f64>) -> Option<Point2<f64>> {
    let carrier = |g: &Geometry| match *g {
        Geometry::Line { a, dir, .. } => Some(Carrier::Line(a, dir)),
        Geometry::Arc { centre, radius, .. } => Some(Carrier::Circle(centre, radius)),
        Geometry::Corner { .. } => None,
    };
    let (cp, cq) = (carrier(p)?, carrier(q)?);
    let mut candidates = [None, None];
    match (cp, cq) {
        (Carrier::Line(a1, d1), Carrier::Line(a2, d2)) => {
            let denom = cross(d1, d2);
            if denom.abs() > 1e-15 {
                let t = cross(a2 - a1, d2) / denom;
                candidates[0] = Some(a1 + d1 * t);
            }
        }
        (Carrier::Line(a, d), Carrier::Circle(o, radius))
        | (Carrier::Circle(o, radius), Carrier::Line(a, d)) => {
            let f = a - o;
            let b = d.dot(&f);
            let disc = b * b - (f.norm_squared() - radius * radius);
            if disc >= 0.0 {
                let s = disc.sqrt();
                candidates = [Some(a + d * (-b - s)), Some(a + d * (-b + s))];
            }
        }
        (Carrier::Circle(o1, r1), Carrier::Circle(o2, r2)) => {
            let e = o2 - o1;
            let dist = e.norm();
            if dist > 0.0 && dist <= r1 + r2 && dist >= (r1 - r2).abs() {
                let along = (dist * dist + r1 * r1 - r2 * r2) / (2.0 * dist);
                let h = (r1 * r1 - along * along).max(0.0).sqrt();
                let ex = e / dist;
                let base = o1 + ex * along;
                candidates = [Some(base + left(ex) * h), Some(base - left(ex) * h)];
            }
        }
    }
    candidates
        .into_iter()
        .flatten()
        .min_by(|x, y| (x - near).norm().total_cmp(&(y - near).norm()))
}

/// The full curve a wall lies on.
#[derive(Debug, Clone, Copy)]
enum Carrier {
    Line(Point2<f64>, Vector2<f64>),
    Circle(Point2<f64>, f64),
}

/// `g` with its start (`at_start`) or end moved to the point `meet` on its carrier; an
/// error naming `source` if nothing of it is left.
fn trimmed(
    g: &Geometry,
    meet: Point2<f64>,
    at_start: bool,
    source: usize,
    r: f64,
) -> Result<Geometry, WorkpieceError> {
    let (new, remaining, what) = match *g {
        Geometry::Line { a, dir, length } => {
            let t = (meet - a).dot(&dir);
            let remaining = if at_start { length - t } else { t };
            let a = if at_start { meet } else { a };
            (
                Geometry::Line {
                    a,
                    dir,
                    length: remaining,
                },
                remaining,
                "line",
            )
        }
        Geometry::Arc {
            centre,
            radius,
            start_angle,
            sweep,
        } => {
            let sign = sweep.signum();
            let phi = heading_of(meet - centre);
            // Angle from the start in the sweep direction, split in the uncovered gap.
            let gap = TAU - sweep.abs();
            let along = (sign * (phi - start_angle) + 0.5 * gap).rem_euclid(TAU) - 0.5 * gap;
            let remaining = if at_start { sweep.abs() - along } else { along };
            let start_angle = if at_start { phi } else { start_angle };
            (
                Geometry::Arc {
                    centre,
                    radius,
                    start_angle,
                    sweep: sign * remaining,
                },
                radius * remaining,
                "arc",
            )
        }
        Geometry::Corner { .. } => return Ok(*g),
    };
    if remaining <= LENGTH_TOL {
        return Err(WorkpieceError::ToolPathVanishes {
            index: source,
            what,
            tool_radius_mm: to_mm(r),
            detail: format!("trimmed length {:.6} mm", to_mm(remaining)),
        });
    }
    Ok(new)
}

/// Relative segment description of the built items, plus the original segment index of
/// every output segment.
fn to_segments(items: &[Item]) -> (Point2<f64>, f64, Vec<Segment>, Vec<usize>) {
    let walls: Vec<(usize, &Geometry, usize, &Option<String>)> = items
        .iter()
        .enumerate()
        .filter_map(|(k, item)| match item {
            Item::Wall {
                geometry,
                source,
                name,
            } => Some((k, geometry, *source, name)),
            Item::Joint { .. } => None,
        })
        .collect();
    let mut segments = Vec::with_capacity(items.len());
    let mut sources = Vec::with_capacity(items.len());
    let Some(&(_, first, _, _)) = walls.first() else {
        return (Point2::origin(), 0.0, segments, sources);
    };
    let start = first.start();
    let heading = heading_of(first.start_tangent());
    for (w, &(k, geometry, source, name)) in walls.iter().enumerate() {
        let kind = match *geometry {
            Geometry::Line { length, .. } => SegmentKind::Line { length },
            Geometry::Arc { radius, sweep, .. } => SegmentKind::Arc { radius, sweep },
            Geometry::Corner { angle, .. } => SegmentKind::Corner { angle },
        };
        segments.push(Segment {
            kind,
            name: name.clone(),
        });
        sources.push(source);
        let (next_k, next, _, _) = walls[(w + 1) % walls.len()];
        let turn = wrap_pi(heading_of(next.start_tangent()) - heading_of(geometry.end_tangent()));
        if turn.abs() > ANGLE_TOL {
            let joint = items
                .iter()
                .cycle()
                .skip(k + 1)
                .take((next_k + items.len() - k - 1) % items.len())
                .find_map(|item| match item {
                    Item::Joint { source, name, .. } => Some((*source, name.clone())),
                    Item::Wall { .. } => None,
                });
            let (joint_source, joint_name) = joint.unwrap_or((source, None));
            segments.push(Segment {
                kind: SegmentKind::Corner { angle: turn },
                name: joint_name,
            });
            sources.push(joint_source);
        }
    }
    (start, heading, segments, sources)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 100 mm square of sharp corners whose list starts with a corner at (0, 0), reached
    /// heading −y.
    fn square_starting_with_a_corner() -> Contour {
        let mut segments = Vec::new();
        for _ in 0..4 {
            segments.push(Segment::corner(FRAC_PI_2).named(format!("v{}", segments.len())));
            segments.push(Segment::line(0.1));
        }
        Contour::new(Point2::origin(), -FRAC_PI_2, segments).expect("valid square")
    }

    #[test]
    fn offset_of_a_list_that_starts_with_a_corner() {
        let path = square_starting_with_a_corner()
            .offset_inward(0.005)
            .expect("fits");
        assert!((path.perimeter() - 0.36).abs() < 1e-12);
        // The first corner's name is carried over to a corner of the path at (5, 5) mm.
        let v0 = path.feature("v0").expect("kept");
        assert!((path.point_at(v0.s_start).position - Point2::new(0.005, 0.005)).norm() < 1e-12);
        assert!(matches!(
            path.segments()[v0.segment].kind,
            SegmentKind::Corner { angle } if (angle - FRAC_PI_2).abs() < 1e-12
        ));
    }

    #[test]
    fn meeting_point_picks_the_intersection_near_the_corner() {
        let line = Geometry::Line {
            a: Point2::new(-1.0, 0.5),
            dir: Vector2::new(1.0, 0.0),
            length: 2.0,
        };
        let circle = Geometry::Arc {
            centre: Point2::origin(),
            radius: 1.0,
            start_angle: 0.0,
            sweep: PI,
        };
        let near = Point2::new(0.8, 0.6);
        let q = meeting_point(&line, &circle, near).expect("they meet");
        assert!((q - Point2::new(0.75f64.sqrt(), 0.5)).norm() < 1e-12);
    }
}
