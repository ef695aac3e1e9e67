//! The recording's top-down view of the part, in the workpiece frame and in mm, as the
//! paper's Fig. 8 draws it: the exact contour, the tool-centre path growing during the run,
//! and the radius-compensated wall points (every in-contact period's while the run goes, the
//! filter's kept ones once it has finished).
//!
//! A 2D view draws y downward, as images do; the part's y is logged negated so that the view
//! shows the workpiece frame with y up, as the paper's figure does.
//!
//! | entity | what | logged |
//! |---|---|---|
//! | `part/contour` | the exact contour, workpiece frame, mm | static |
//! | `part/tool_centre` | the measured tool-centre path | whole at finish; growing every 10 periods in `part/tool_centre/live/<k>` |
//! | `part/compensated` | the compensated wall points | the kept ones at finish; growing every 10 periods in `part/compensated/live/<k>` |
//!
//! While the run goes, both grow piece by piece ([`GrowingPath`]); at finish the pieces are
//! cleared and the whole path and the kept points replace them.

use nalgebra::Point2;
use rerun::{Color, LineStrips2D, Points2D, RecordingStream, RecordingStreamResult};

use super::growing::GrowingPath;

use crate::controller::{ContactSample, NormalSource, PhaseKind, RadiusCompensation};
use crate::report::PathSample;
use crate::runner::TraceRow;

/// The view's root entity.
pub const PART_ROOT: &str = "part";

const CONTOUR: &str = "part/contour";
const TOOL_CENTRE: &str = "part/tool_centre";
const COMPENSATED: &str = "part/compensated";

/// Drawn sizes, mm.
const LINE_MM: f32 = 0.15;
const POINT_MM: f32 = 0.25;

/// The growing paths of the first run.
#[derive(Debug)]
pub struct PartView {
    compensation: RadiusCompensation,
    /// The colours of the tool-centre path and of the compensated points.
    colours: (Color, Color),
    tool_centre_mm: GrowingPath<[f32; 2]>,
    compensated_mm: GrowingPath<[f32; 2]>,
}

/// A workpiece-frame point (m) as the view draws it: mm, y negated (see the module doc).
fn mm(p: Point2<f64>) -> [f32; 2] {
    [(p.x * 1e3) as f32, (-p.y * 1e3) as f32]
}

impl PartView {
    /// Logs the contour (`outline_t`: points of the exact contour, workpiece frame, m) and
    /// the paths' styles; `compensation` rebuilds the live wall points, and the growing paths
    /// are stamped on `timeline`.
    pub fn new(
        rec: &RecordingStream,
        outline_t: &[Point2<f64>],
        compensation: RadiusCompensation,
        colours: (Color, Color, Color),
        timeline: &'static str,
    ) -> RecordingStreamResult<Self> {
        let (contour, path, compensated) = colours;
        let outline: Vec<[f32; 2]> = outline_t.iter().map(|p| mm(*p)).collect();
        rec.log_static(
            CONTOUR,
            &LineStrips2D::new([outline])
                .with_colors([contour])
                .with_radii([LINE_MM]),
        )?;
        rec.log_static(
            TOOL_CENTRE,
            &LineStrips2D::update_fields()
                .with_colors([path])
                .with_radii([LINE_MM]),
        )?;
        rec.log_static(
            COMPENSATED,
            &Points2D::update_fields()
                .with_colors([compensated])
                .with_radii([POINT_MM]),
        )?;
        Ok(Self {
            compensation,
            colours: (path, compensated),
            tool_centre_mm: GrowingPath::new(TOOL_CENTRE, timeline),
            compensated_mm: GrowingPath::new(COMPENSATED, timeline),
        })
    }

    /// Adds one period; with `grow_path` the tool-centre path takes its point and both
    /// growing paths an update at the period's time (sent by [`Self::send`]).
    pub fn period(&mut self, row: &TraceRow, grow_path: bool) {
        if row.phase == PhaseKind::Tracking {
            let sample = ContactSample {
                tool_centre_t: row.tool_centre_t.xy(),
                force_t: row.force_t.xy(),
                wall_normal_t: (self.compensation.normal != NormalSource::Force)
                    .then_some(row.wall_normal_t),
            };
            if let Some(point) = self.compensation.contact_point(&sample) {
                self.compensated_mm.push(mm(point));
            }
        }
        if grow_path {
            self.tool_centre_mm.push(mm(row.tool_centre_t.xy()));
            self.tool_centre_mm.update(row.time_s);
            self.compensated_mm.update(row.time_s);
        }
    }

    /// Sends the growing paths' buffered updates.
    pub fn send(&mut self, rec: &RecordingStream) -> RecordingStreamResult<()> {
        let (path, compensated) = self.colours;
        self.tool_centre_mm.send(
            rec,
            &LineStrips2D::update_fields()
                .with_colors([path])
                .with_radii([LINE_MM]),
            |pieces| {
                LineStrips2D::update_fields()
                    .with_strips(pieces.into_iter().map(<[[f32; 2]]>::to_vec))
                    .columns_of_unit_batches()
            },
        )?;
        self.compensated_mm.send(
            rec,
            &Points2D::update_fields()
                .with_colors([compensated])
                .with_radii([POINT_MM]),
            |pieces| {
                let lengths: Vec<usize> = pieces.iter().map(|piece| piece.len()).collect();
                Points2D::update_fields()
                    .with_positions(pieces.concat())
                    .columns(lengths)
            },
        )
    }

    /// The finished run: its whole tool-centre path and the filter's kept points.
    pub fn finish(
        &self,
        rec: &RecordingStream,
        rows: &[TraceRow],
        samples: &[PathSample],
    ) -> RecordingStreamResult<()> {
        self.tool_centre_mm.clear(rec)?;
        self.compensated_mm.clear(rec)?;
        let path: Vec<[f32; 2]> = rows.iter().map(|r| mm(r.tool_centre_t.xy())).collect();
        rec.log(TOOL_CENTRE, &LineStrips2D::new([path]))?;
        let kept = samples.iter().filter_map(PathSample::kept_point).map(mm);
        rec.log(COMPENSATED, &Points2D::new(kept))
    }
}
