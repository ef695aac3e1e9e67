//! The scenario file's `[workpiece]` table (paper units in key names) and the validated
//! [`Workpiece`] it builds.

use nalgebra::{
    Isometry3, Point2, Point3, Rotation2, Translation3, UnitQuaternion, Vector2, Vector3,
};
use serde::{Deserialize, Serialize};

use parry3d::shape::SharedShape;

use super::builtin::{BUILTIN_NAMES, builtin};
use super::closing::close_onto_start;
use super::collider::wall_collider_shape;
use super::contour::Contour;
use super::error::WorkpieceError;
use super::segment::Segment;

/// Metres per millimetre.
const M_PER_MM: f64 = 1e-3;

/// Default half-width of the window around a feature's span used to attribute samples to
/// it for per-feature metrics: 10 mm, in metres.
pub const DEFAULT_FEATURE_WINDOW: f64 = 0.010;

/// The `[workpiece]` table of a scenario file: which contour (a built-in or user segments)
/// and where it sits. Keys carry their unit (`_mm`, `_deg`); unknown keys are rejected.
///
/// ```toml
/// [workpiece]
/// builtin = "paper_fig8"        # or start_mm / heading_deg / segments, not both
/// origin_mm = [420.0, -60.0]    # contour (0,0) in the robot base frame (x, y)
/// rotation_deg = 0.0            # about the base z axis
/// wall_height_mm = 20.0
/// floor_z_mm = 0.0              # base-frame z of the pocket floor
/// feature_window_mm = 10.0
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkpieceSpec {
    /// Name of a built-in contour (see [`BUILTIN_NAMES`]); exclusive with `segments`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub builtin: Option<String>,
    /// User contour: start point `[x, y]`, mm, workpiece frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_mm: Option<[f64; 2]>,
    /// User contour: start heading, degrees from +x (counter-clockwise); default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_deg: Option<f64>,
    /// User contour: the segments, traversed counter-clockwise (pocket on the left).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segments: Option<Vec<SegmentSpec>>,
    /// Where the contour's (0, 0) sits in the robot base frame, `[x, y]`, mm.
    pub origin_mm: [f64; 2],
    /// Rotation of the workpiece frame about the base z axis, degrees; default 0.
    #[serde(default)]
    pub rotation_deg: f64,
    /// Wall height above the floor, mm (> 0); default 20.
    #[serde(default = "default_wall_height_mm")]
    pub wall_height_mm: f64,
    /// Base-frame z of the pocket floor, mm; default 0. The tool height is set elsewhere.
    #[serde(default)]
    pub floor_z_mm: f64,
    /// Half-width of the per-feature metrics window around each feature span, mm (≥ 0);
    /// default 10.
    #[serde(default = "default_feature_window_mm")]
    pub feature_window_mm: f64,
    /// Where the part really sits against where the cell believes it (`origin_mm`,
    /// `rotation_deg`, which place the task frame): its walls moved by this, `[x, y]`, mm,
    /// workpiece frame. Default 0: the part sits where it is believed.
    #[serde(default)]
    pub placement_error_mm: [f64; 2],
    /// The part's rotation against its believed placement, about the workpiece origin,
    /// degrees (counter-clockwise). Default 0.
    #[serde(default)]
    pub placement_error_deg: f64,
}

/// Default wall height, mm.
fn default_wall_height_mm() -> f64 {
    20.0
}

/// Default feature window, mm.
fn default_feature_window_mm() -> f64 {
    DEFAULT_FEATURE_WINDOW / M_PER_MM
}

impl Default for WorkpieceSpec {
    /// The paper's Fig. 8 pocket at (420, −60) mm in the base frame, unrotated, floor at
    /// z = 0, 20 mm walls, 10 mm feature window.
    fn default() -> Self {
        Self {
            builtin: Some("paper_fig8".to_owned()),
            start_mm: None,
            heading_deg: None,
            segments: None,
            origin_mm: [420.0, -60.0],
            rotation_deg: 0.0,
            wall_height_mm: default_wall_height_mm(),
            floor_z_mm: 0.0,
            feature_window_mm: default_feature_window_mm(),
            placement_error_mm: [0.0; 2],
            placement_error_deg: 0.0,
        }
    }
}

/// One user segment as an inline table: exactly one of `line_mm`, `arc_radius_mm` +
/// `sweep_deg`, or `corner_deg`, plus an optional feature `name`; or, as the last segment,
/// `close = true`: a straight wall back to the start, with the sharp corners it needs at both
/// ends (as a CAD sketch closes a profile).
///
/// ```toml
/// segments = [
///   { line_mm = 100.0 },
///   { corner_deg = 90.0, name = "A" },                    # > 0 concave, < 0 convex
///   { arc_radius_mm = 10.0, sweep_deg = 90.0, name = "B" }, # > 0 concave, < 0 convex
///   { close = true },                                     # optional, last only
/// ]
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentSpec {
    /// Straight wall length, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line_mm: Option<f64>,
    /// Arc radius, mm (needs `sweep_deg`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arc_radius_mm: Option<f64>,
    /// Arc sweep, degrees: > 0 turns left (concave), < 0 right (convex).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep_deg: Option<f64>,
    /// Sharp corner, degrees: > 0 concave, < 0 convex.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corner_deg: Option<f64>,
    /// `true`: a straight wall from the end of the segments before back to the start, with
    /// the sharp corners it needs; the last segment only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub close: Option<bool>,
    /// Feature name for per-feature metrics, e.g. `"A"` (on a `close` segment: the name of
    /// the closing wall).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
}

impl SegmentSpec {
    /// Checks the last segment, at `index`, when it gives `close`: it must be `close = true`
    /// and carry no other kind's key (a `name` aside).
    fn check_close(&self, index: usize) -> Result<(), WorkpieceError> {
        if self.close != Some(true) {
            return Err(WorkpieceError::Close {
                index,
                reason: "only `close = true` is meaningful (a straight wall back to the start); leave the segment out otherwise",
            });
        }
        let others = [
            self.line_mm,
            self.arc_radius_mm,
            self.sweep_deg,
            self.corner_deg,
        ];
        if others.iter().any(Option::is_some) {
            return Err(WorkpieceError::SegmentKind {
                index,
                found: "found close with another kind's key".to_owned(),
            });
        }
        Ok(())
    }

    /// The SI segment, or an error naming `segments[index]` if the kind is missing or
    /// ambiguous (numbers are validated by [`Contour::new`]).
    pub fn to_segment(&self, index: usize) -> Result<Segment, WorkpieceError> {
        let given: Vec<&str> = [
            ("line_mm", self.line_mm.is_some()),
            ("arc_radius_mm", self.arc_radius_mm.is_some()),
            ("corner_deg", self.corner_deg.is_some()),
            ("close", self.close.is_some()),
        ]
        .into_iter()
        .filter_map(|(key, present)| present.then_some(key))
        .collect();
        if given == ["close"] {
            return Err(WorkpieceError::Close {
                index,
                reason: "`close = true` closes the contour onto its start: it must be the last segment",
            });
        }
        let arc_only_sweep = self.sweep_deg.is_some() && self.arc_radius_mm.is_none();
        if given.len() > 1 || (arc_only_sweep && !given.is_empty()) {
            let mut keys = given;
            if arc_only_sweep {
                keys.push("sweep_deg");
            }
            return Err(WorkpieceError::SegmentKind {
                index,
                found: format!("found {}", keys.join(" and ")),
            });
        }
        let segment = match (self.line_mm, self.arc_radius_mm, self.corner_deg) {
            (Some(mm), None, None) => Segment::line(mm * M_PER_MM),
            (None, Some(radius_mm), None) => {
                let sweep = self.sweep_deg.ok_or(WorkpieceError::ArcIncomplete {
                    index,
                    missing: "sweep_deg",
                })?;
                Segment::arc(radius_mm * M_PER_MM, sweep.to_radians())
            }
            (None, None, Some(deg)) => Segment::corner(deg.to_radians()),
            _ if arc_only_sweep => {
                return Err(WorkpieceError::ArcIncomplete {
                    index,
                    missing: "arc_radius_mm",
                });
            }
            _ => {
                return Err(WorkpieceError::SegmentKind {
                    index,
                    found: "found none".to_owned(),
                });
            }
        };
        Ok(match &self.name {
            Some(name) => segment.named(name.clone()),
            None => segment,
        })
    }
}

/// A validated workpiece: the wall contour, the ideal tool-centre path for the tool it was
/// built for, and its placement (SI units).
///
/// Frames: the *workpiece frame* has its origin at the contour's (0, 0) on the pocket floor,
/// z up (walls from z = 0 to z = [`Workpiece::wall_height`]); `base_from_workpiece` maps it
/// into the robot base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Workpiece {
    contour: Contour,
    tool_path: Contour,
    tool_radius: f64,
    base_from_workpiece: Isometry3<f64>,
    wall_height: f64,
    feature_window: f64,
}

impl Workpiece {
    /// The wall contour, workpiece frame, m.
    pub fn contour(&self) -> &Contour {
        &self.contour
    }

    /// The ideal tool-centre path ([`Contour::offset_inward`] by the tool radius),
    /// workpiece frame, m.
    pub fn tool_path(&self) -> &Contour {
        &self.tool_path
    }

    /// The tool (ball) radius the tool path was built for, m.
    pub fn tool_radius(&self) -> f64 {
        self.tool_radius
    }

    /// Pose of the workpiece frame in the robot base frame (translation m: origin x, y and
    /// floor z; rotation about base z).
    pub fn base_from_workpiece(&self) -> Isometry3<f64> {
        self.base_from_workpiece
    }

    /// Base-frame z of the pocket floor, m.
    pub fn floor_z(&self) -> f64 {
        self.base_from_workpiece.translation.z
    }

    /// Wall height above the floor, m.
    pub fn wall_height(&self) -> f64 {
        self.wall_height
    }

    /// Half-width of the per-feature metrics window, m.
    pub fn feature_window(&self) -> f64 {
        self.feature_window
    }

    /// The wall collider in the workpiece frame ([`wall_collider_shape`]); place the
    /// collider at [`Workpiece::base_from_workpiece`].
    pub fn wall_collider_shape(&self) -> Result<SharedShape, WorkpieceError> {
        wall_collider_shape(&self.contour, self.wall_height)
    }

    /// The point `p` given in the base frame (m), expressed in the workpiece plane
    /// (the z coordinate is dropped).
    pub fn to_workpiece_plane(&self, p_base: &Point3<f64>) -> Point2<f64> {
        let p = self.base_from_workpiece.inverse_transform_point(p_base);
        Point2::new(p.x, p.y)
    }
}

impl WorkpieceSpec {
    /// Validates the table and builds the workpiece for a ball tool of radius
    /// `tool_radius_m` (m): the contour, the tool-centre path (so a tool too large for a
    /// feature is rejected here) and the placement (finite numbers, wall height > 0,
    /// feature window ≥ 0). Reachability by the arm is checked elsewhere.
    pub fn build(&self, tool_radius_m: f64) -> Result<Workpiece, WorkpieceError> {
        let contour = self.contour()?;
        let tool_path = contour
            .offset_inward(tool_radius_m)
            .map_err(|e| e.map_segment_indices(|i| self.user_segment_index(i)))?;
        for (field, what, value) in [
            ("origin_mm[0]", "origin x", self.origin_mm[0]),
            ("origin_mm[1]", "origin y", self.origin_mm[1]),
            ("rotation_deg", "rotation", self.rotation_deg),
            ("floor_z_mm", "floor z", self.floor_z_mm),
            (
                "placement_error_mm[0]",
                "placement error x",
                self.placement_error_mm[0],
            ),
            (
                "placement_error_mm[1]",
                "placement error y",
                self.placement_error_mm[1],
            ),
            (
                "placement_error_deg",
                "placement error rotation",
                self.placement_error_deg,
            ),
        ] {
            if !value.is_finite() {
                return Err(WorkpieceError::NotFinite {
                    field: field.to_owned(),
                    what,
                    value,
                });
            }
        }
        if !(self.wall_height_mm.is_finite() && self.wall_height_mm > 0.0) {
            return Err(WorkpieceError::NotPositive {
                field: "wall_height_mm".to_owned(),
                what: "wall height",
                value: self.wall_height_mm,
            });
        }
        if !(self.feature_window_mm.is_finite() && self.feature_window_mm >= 0.0) {
            return Err(WorkpieceError::NotFinite {
                field: "feature_window_mm".to_owned(),
                what: "non-negative feature window",
                value: self.feature_window_mm,
            });
        }
        let base_from_workpiece = Isometry3::from_parts(
            Translation3::new(
                self.origin_mm[0] * M_PER_MM,
                self.origin_mm[1] * M_PER_MM,
                self.floor_z_mm * M_PER_MM,
            ),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.rotation_deg.to_radians()),
        );
        Ok(Workpiece {
            contour,
            tool_path,
            tool_radius: tool_radius_m,
            base_from_workpiece,
            wall_height: self.wall_height_mm * M_PER_MM,
            feature_window: self.feature_window_mm * M_PER_MM,
        })
    }

    /// The index among the user's segments of the contour's segment `index`: the segments a
    /// last `{ close = true }` adds are that segment.
    fn user_segment_index(&self, index: usize) -> usize {
        match self.segments.as_deref() {
            Some([.., last]) if last.close.is_some() => {
                index.min(self.segments.as_ref().map_or(0, |s| s.len() - 1))
            }
            _ => index,
        }
    }

    /// The validated contour alone (built-in or user segments) where the part really sits
    /// (moved by the placement error), without tool or placement checks.
    pub fn contour(&self) -> Result<Contour, WorkpieceError> {
        let drawn = self.drawn_contour()?;
        let [dx, dy] = self.placement_error_mm;
        if dx == 0.0 && dy == 0.0 && self.placement_error_deg == 0.0 {
            return Ok(drawn);
        }
        let turn = self.placement_error_deg.to_radians();
        let moved =
            Rotation2::new(turn) * drawn.start() + Vector2::new(dx * M_PER_MM, dy * M_PER_MM);
        Contour::new(moved, drawn.heading() + turn, drawn.segments().to_vec())
    }

    /// The contour as its table draws it, in the workpiece frame.
    fn drawn_contour(&self) -> Result<Contour, WorkpieceError> {
        let user = self.start_mm.is_some() || self.heading_deg.is_some() || self.segments.is_some();
        match (&self.builtin, user) {
            (Some(_), true) => Err(WorkpieceError::ContourSource {
                field: "builtin",
                reason: "give either `builtin` or `start_mm`/`heading_deg`/`segments`, not both",
            }),
            (Some(name), false) => builtin(name).ok_or_else(|| WorkpieceError::UnknownBuiltin {
                name: name.clone(),
                known: BUILTIN_NAMES.join(", "),
            }),
            (None, false) => Err(WorkpieceError::ContourSource {
                field: "builtin",
                reason: "give `builtin` or a user contour (`start_mm`, `segments`)",
            }),
            (None, true) => {
                let start = self.start_mm.ok_or(WorkpieceError::ContourSource {
                    field: "start_mm",
                    reason: "a user contour needs `start_mm = [x, y]`",
                })?;
                let specs = self
                    .segments
                    .as_deref()
                    .ok_or(WorkpieceError::ContourSource {
                        field: "segments",
                        reason: "a user contour needs `segments = [...]`",
                    })?;
                let (close, typed) = match specs.split_last() {
                    Some((last, before)) if last.close.is_some() => (Some(last), before),
                    _ => (None, specs),
                };
                let segments = typed
                    .iter()
                    .enumerate()
                    .map(|(i, s)| s.to_segment(i))
                    .collect::<Result<Vec<_>, _>>()?;
                let start = Point2::new(start[0] * M_PER_MM, start[1] * M_PER_MM);
                let heading = self.heading_deg.unwrap_or(0.0).to_radians();
                let segments = match close {
                    None => segments,
                    Some(close) => {
                        close.check_close(typed.len())?;
                        close_onto_start(start, heading, segments, close.name.clone(), typed.len())?
                    }
                };
                Contour::new(start, heading, segments)
                    .map_err(|e| e.map_segment_indices(|i| self.user_segment_index(i)))
            }
        }
    }
}
