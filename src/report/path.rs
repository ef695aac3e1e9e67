//! The rebuilt workpiece path of a run: which periods belong to the loop, and each in-contact
//! period's compensated wall point with the rejection filter's verdict. Metrics, traces,
//! figures and the viewer all read the path from here, so they agree sample for sample.

use nalgebra::Point2;

use crate::controller::{
    ContactSample, FilterReport, NormalSource, PhaseKind, RadiusCompensation, RejectionFilter,
    SETTLED_FRACTION, Verdict, normal_under_friction,
};
use crate::runner::{RunRecord, TraceRow};

/// Index of the first period after first contact whose force error is within
/// [`SETTLED_FRACTION`] of the set point: where the loop (as the paper's figures show it)
/// begins. `None` if the run never touched or never settled.
pub fn loop_start(rows: &[TraceRow], setpoint_n: f64) -> Option<usize> {
    let first = first_contact(rows)?;
    rows[first..]
        .iter()
        .position(|r| (setpoint_n - r.contact_force_n()).abs() <= SETTLED_FRACTION * setpoint_n)
        .map(|offset| first + offset)
}

/// Index of the first period in contact (phase `tracking`), if any.
pub fn first_contact(rows: &[TraceRow]) -> Option<usize> {
    rows.iter().position(|r| r.phase == PhaseKind::Tracking)
}

/// One in-contact period of the loop as the path rebuilding sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathSample {
    /// Index of the period in the run's rows.
    pub row: usize,
    /// The radius-compensated wall point, task plane, m (`None` without force).
    pub compensated_t: Option<Point2<f64>>,
    /// The rejection filter's verdict.
    pub verdict: Verdict,
}

impl PathSample {
    /// The compensated point if the filter kept it.
    pub fn kept_point(&self) -> Option<Point2<f64>> {
        match self.verdict {
            Verdict::Kept => self.compensated_t,
            Verdict::Rejected(_) => None,
        }
    }
}

/// The judged path of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct JudgedPath {
    /// In-contact periods of the loop, in time order.
    pub samples: Vec<PathSample>,
    /// The filter's counts.
    pub report: FilterReport,
    /// The compliance the points were rebuilt with, m/N (the run's identified stiffness's,
    /// where the compensation takes it).
    pub compliance_m_per_n: f64,
}

/// Rebuilds the wall points of the loop's in-contact periods with `compensation` (its
/// compliance replaced by the run's identified stiffness where it says so) and judges them
/// with `filter`: the filter sees each sample as measured, and the probe centres of the kept
/// ones are smoothed over their stretch as the compensation says before the radius is added.
pub fn judge(
    record: &RunRecord,
    filter: &RejectionFilter,
    compensation: &RadiusCompensation,
) -> JudgedPath {
    let rows = &record.rows;
    let identified_mu = rows.last().map_or(0.0, |r| r.friction.mu);
    let compensation = &rows.last().map_or(*compensation, |r| {
        compensation.with_identified_stiffness(&r.stiffness)
    });
    let start = loop_start(rows, record.setpoint_n).unwrap_or(rows.len());
    let indices: Vec<usize> = (start..rows.len())
        .filter(|&i| rows[i].phase == PhaseKind::Tracking)
        .collect();
    let contact: Vec<ContactSample> = indices
        .iter()
        .map(|&i| ContactSample {
            tool_centre_t: rows[i].tool_centre_t.xy(),
            force_t: rows[i].force_t.xy(),
            wall_normal_t: match compensation.normal {
                NormalSource::Force => None,
                NormalSource::Controller => Some(rows[i].wall_normal_t),
                NormalSource::IdentifiedFriction { direction } => {
                    let force = rows[i].force_t.xy();
                    let magnitude = force.norm();
                    (magnitude > 0.0)
                        .then(|| normal_under_friction(force / magnitude, identified_mu, direction))
                }
            },
        })
        .collect();
    // With the identified friction, the samples before the tool first slid have no known
    // normal (the controller counts a slide once its μ estimate takes a sample or it reads μ
    // off the slide's start); a run that never slid keeps them all.
    let unslid = match compensation.normal {
        NormalSource::IdentifiedFriction { .. } => indices
            .iter()
            .position(|&i| rows[i].friction.samples > 0 || rows[i].friction.steering_mu != 0.0)
            .unwrap_or(0),
        NormalSource::Force | NormalSource::Controller => 0,
    };
    let report = filter.apply(&contact[unslid..]).after_unslid(unslid);
    // The filter judges each sample as measured; the compensation may smooth the kept ones.
    let times: Vec<f64> = indices.iter().map(|&i| rows[i].time_s).collect();
    let kept: Vec<bool> = report
        .verdicts
        .iter()
        .map(|v| *v == Verdict::Kept)
        .collect();
    let points = compensation.contact_points(&times, &contact, &kept);
    let samples = indices
        .iter()
        .zip(points)
        .zip(&report.verdicts)
        .map(|((&row, compensated_t), &verdict)| PathSample {
            row,
            compensated_t,
            verdict,
        })
        .collect();
    JudgedPath {
        samples,
        report,
        compliance_m_per_n: compensation.compliance_m_per_n,
    }
}
