//! Workpieces: parametric closed wall contours with exact ground truth, and their collider.
//!
//! A pocket wall is described in the workpiece plane (x right, y up, seen from +z) as a
//! start point, a start heading and a list of [`Segment`]s (lines, arcs, sharp corners),
//! traversed counter-clockwise so that the pocket, where the ball tool runs, is on the left.
//! [`Contour`] validates it and answers exact, analytic queries in f64 (arc length, closest
//! point, signed distance, features, ball contacts, the ideal tool-centre path), which the
//! metrics use as ground truth. [`wall_collider_shape`] turns it into a parry3d shape for the
//! rapier world; [`WorkpieceSpec`] is the scenario file's `[workpiece]` table.
//!
//! Units are SI inside (metres, radians); the scenario table speaks millimetres and degrees
//! with the unit in every key. Sign conventions: positive turns (arc sweeps, corner angles)
//! are left turns = concave walls as seen from the pocket; signed distances are negative
//! inside the pocket; normals point from the wall into the pocket.

mod builtin;
mod closing;
mod collider;
mod contact;
mod contour;
mod error;
mod feature;
mod offset;
mod piece;
mod segment;
mod spec;

pub use builtin::{BUILTIN_NAMES, builtin};
pub use closing::{CLOSE_TOL, LengthChange};
pub use collider::{
    FACET_MAX_ANGLE, FACET_MAX_SAGITTA, TOOL_COLLISION_GROUP, WALL_BACKING,
    WORKPIECE_COLLISION_GROUP, wall_collider_shape,
};
pub use contact::BallContact;
pub use contour::{ClosestPoint, Closing, Contour, ContourPoint};
pub use error::WorkpieceError;
pub use feature::{Feature, Turn};
pub use segment::{Segment, SegmentKind};
pub use spec::{DEFAULT_FEATURE_WINDOW, SegmentSpec, Workpiece, WorkpieceSpec};
