//! Metrics of a run, computed from the recorded trace and the exact contour only.
//!
//! - The **contact transient** runs from first contact until the force error first falls
//!   within 5 % of the set point; its peak is reported on its own (`first_contact`), and the
//!   force and path figures cover the rest of the run (the loop), as the paper's figures do.
//! - **Force** figures use the in-contact periods of the loop (phase `tracking`).
//! - **Path** figures: each in-contact period gives a sample (tool centre, force); the
//!   rejection filter judges them; each kept sample's compensated point is scored by its
//!   distance to the exact wall.
//! - **Features**: a period belongs to feature A–E when the tool centre's closest wall point
//!   lies within the scenario's feature window of the feature's span.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::controller::{
    ContactSample, Phase, RadiusCompensation, RejectReason, RejectionFilter, Verdict,
};
use crate::runner::RunRecord;
use crate::workpiece::{SegmentKind, Workpiece};

/// Fraction of the set point within which the contact transient counts as settled.
const SETTLED_FRACTION: f64 = 0.05;

/// Every figure of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Whether the run met its goal (loop closed, or path length done).
    pub completed: bool,
    /// Why it ended otherwise.
    pub stop_reason: Option<String>,
    /// Simulated time at the last period, s.
    pub sim_time_s: f64,
    /// Control periods run.
    pub control_periods: usize,
    /// Force set point, N.
    pub force_setpoint_n: f64,
    /// The approach and the contact transient.
    pub first_contact: Option<FirstContact>,
    /// Force figures over the loop.
    pub force: ForceStats,
    /// Force figures over the loop away from every named feature (the plain walls).
    pub walls: ForceStats,
    /// Losses of contact during the loop.
    pub contact_loss: ContactLoss,
    /// Compensated path against the exact contour.
    pub path: PathStats,
    /// Per named feature (A–E …).
    pub features: BTreeMap<String, FeatureStats>,
}

/// The approach and the first contact.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FirstContact {
    /// Time of first contact, s.
    pub time_s: f64,
    /// Time when the error first fell within 5 % of the set point, s.
    pub settled_s: Option<f64>,
    /// Largest force during the transient, N.
    pub peak_force_n: f64,
    /// Overshoot of that peak above the set point, N (0 if none).
    pub overshoot_n: f64,
}

/// Force error statistics, N.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct ForceStats {
    /// RMS of e = F_set − |F|, N.
    pub rms_error_n: f64,
    /// Largest |e|, N.
    pub max_abs_error_n: f64,
    /// Mean |F|, N.
    pub mean_n: f64,
    /// Periods counted.
    pub samples: usize,
}

impl ForceStats {
    fn from_forces(setpoint_n: f64, forces: impl Iterator<Item = f64>) -> Self {
        let (mut sum, mut sum_sq, mut max, mut count) = (0.0, 0.0, 0.0f64, 0usize);
        for force in forces {
            let error = setpoint_n - force;
            sum += force;
            sum_sq += error * error;
            max = max.max(error.abs());
            count += 1;
        }
        if count == 0 {
            return Self::default();
        }
        Self {
            rms_error_n: (sum_sq / count as f64).sqrt(),
            max_abs_error_n: max,
            mean_n: sum / count as f64,
            samples: count,
        }
    }
}

/// Losses of contact.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct ContactLoss {
    /// Times the controller entered recovery.
    pub count: usize,
    /// Time spent recovering, s.
    pub total_s: f64,
}

/// Compensated path statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct PathStats {
    /// RMS distance of the kept compensated points to the exact wall, mm.
    pub rms_error_mm: f64,
    /// Largest such distance, mm.
    pub max_error_mm: f64,
    /// RMS distance away from sharp corners (a feature window around every sharp corner,
    /// named or not, excluded), mm.
    pub rms_error_away_from_sharp_corners_mm: f64,
    /// Largest distance away from sharp corners, mm.
    pub max_error_away_from_sharp_corners_mm: f64,
    /// In-contact samples of the loop given to the filter.
    pub samples: usize,
    /// Samples the filter rejected.
    pub rejected: usize,
    /// Rejections by reason.
    pub rejected_by_reason: BTreeMap<&'static str, usize>,
}

/// Figures of one named feature.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct FeatureStats {
    /// Largest force in the window, N.
    pub peak_force_n: f64,
    /// Smallest force in the window, N.
    pub min_force_n: f64,
    /// RMS force error in the window, N.
    pub rms_error_n: f64,
    /// Largest compensated-path error of the kept samples in the window, mm.
    pub path_max_error_mm: f64,
    /// Periods in the window.
    pub samples: usize,
}

/// Scores `record` against the exact geometry of `workpiece`, judging the path samples with
/// `filter` and rebuilding the wall points with `compensation`.
pub fn compute(
    record: &RunRecord,
    workpiece: &Workpiece,
    filter: &RejectionFilter,
    compensation: &RadiusCompensation,
) -> Metrics {
    let rows = &record.rows;
    let setpoint = record.setpoint_n;
    let contour = workpiece.contour();
    let window = workpiece.feature_window();

    let first_contact_index = rows.iter().position(|r| r.phase == Phase::Tracking);
    let settled_index = first_contact_index.and_then(|first| {
        rows[first..]
            .iter()
            .position(|r| (setpoint - r.force_t.norm()).abs() <= SETTLED_FRACTION * setpoint)
            .map(|offset| first + offset)
    });
    let first_contact = first_contact_index.map(|first| {
        let end = settled_index.unwrap_or(rows.len() - 1);
        let peak = rows[first..=end]
            .iter()
            .map(|r| r.force_t.norm())
            .fold(0.0, f64::max);
        FirstContact {
            time_s: rows[first].time_s,
            settled_s: settled_index.map(|i| rows[i].time_s),
            peak_force_n: peak,
            overshoot_n: (peak - setpoint).max(0.0),
        }
    });

    let loop_rows = settled_index.map_or(&rows[rows.len()..], |i| &rows[i..]);
    let tracking: Vec<_> = loop_rows
        .iter()
        .filter(|r| r.phase == Phase::Tracking)
        .collect();
    // Where each in-contact period is along the wall: the arc length of the tool centre's
    // closest wall point, computed once and used for every per-feature and corner test.
    let arc_lengths: Vec<f64> = tracking
        .iter()
        .map(|r| contour.closest_point(r.tool_centre_t).s)
        .collect();
    let feature_at = |s| contour.feature_at(s, window);

    let force = ForceStats::from_forces(setpoint, tracking.iter().map(|r| r.force_t.norm()));
    let walls = ForceStats::from_forces(
        setpoint,
        tracking
            .iter()
            .zip(&arc_lengths)
            .filter(|(_, s)| feature_at(**s).is_none())
            .map(|(r, _)| r.force_t.norm()),
    );

    let mut contact_loss = ContactLoss::default();
    for pair in loop_rows.windows(2) {
        if let Phase::Recovering { .. } = pair[1].phase {
            if !matches!(pair[0].phase, Phase::Recovering { .. }) {
                contact_loss.count += 1;
            }
            contact_loss.total_s += pair[1].time_s - pair[0].time_s;
        }
    }

    let samples: Vec<ContactSample> = tracking
        .iter()
        .map(|r| ContactSample {
            tool_centre_t: r.tool_centre_t,
            force_t: r.force_t,
        })
        .collect();
    let report = filter.apply(&samples);
    // Arc lengths of every sharp corner, named or not.
    let sharp_corners: Vec<f64> = contour
        .segments()
        .iter()
        .enumerate()
        .filter(|(_, segment)| matches!(segment.kind, SegmentKind::Corner { .. }))
        .filter_map(|(index, _)| contour.segment_span(index).map(|(start, _)| start))
        .collect();
    let perimeter = contour.perimeter();
    let near_sharp_corner = |s: f64| {
        sharp_corners.iter().any(|&corner| {
            let d = (s - corner).rem_euclid(perimeter);
            d.min(perimeter - d) <= window
        })
    };

    let mut path = PathStats {
        samples: samples.len(),
        rejected: report.rejected(),
        rejected_by_reason: [
            (RejectReason::NoContact, report.no_contact),
            (RejectReason::NormalJump, report.normal_jump),
            (RejectReason::BackwardStep, report.backward_step),
            (RejectReason::Unconfirmed, report.unconfirmed),
        ]
        .into_iter()
        .map(|(reason, count)| (reason.name(), count))
        .collect(),
        ..PathStats::default()
    };
    let mut features: BTreeMap<String, (Vec<f64>, f64)> = contour
        .features()
        .iter()
        .map(|f| (f.name.clone(), (Vec::new(), 0.0)))
        .collect();
    let (mut sum_sq, mut count, mut sum_sq_away, mut count_away) = (0.0, 0usize, 0.0, 0usize);
    for (((sample, verdict), row), &s) in samples
        .iter()
        .zip(&report.verdicts)
        .zip(&tracking)
        .zip(&arc_lengths)
    {
        let feature = feature_at(s);
        let error_mm = match (verdict, compensation.contact_point(sample)) {
            (Verdict::Kept, Some(point)) => Some(contour.closest_point(point).distance * 1e3),
            _ => None,
        };
        if let Some(feature) = feature
            && let Some(entry) = features.get_mut(&feature.name)
        {
            entry.0.push(row.force_t.norm());
            if let Some(e) = error_mm {
                entry.1 = f64::max(entry.1, e);
            }
        }
        let Some(e) = error_mm else { continue };
        sum_sq += e * e;
        count += 1;
        path.max_error_mm = path.max_error_mm.max(e);
        if !near_sharp_corner(s) {
            sum_sq_away += e * e;
            count_away += 1;
            path.max_error_away_from_sharp_corners_mm =
                path.max_error_away_from_sharp_corners_mm.max(e);
        }
    }
    if count > 0 {
        path.rms_error_mm = (sum_sq / count as f64).sqrt();
    }
    if count_away > 0 {
        path.rms_error_away_from_sharp_corners_mm = (sum_sq_away / count_away as f64).sqrt();
    }

    let features = features
        .into_iter()
        .filter(|(_, (forces, _))| !forces.is_empty())
        .map(|(name, (forces, path_max))| {
            let stats = ForceStats::from_forces(setpoint, forces.iter().copied());
            let feature = FeatureStats {
                peak_force_n: forces.iter().copied().fold(f64::MIN, f64::max),
                min_force_n: forces.iter().copied().fold(f64::MAX, f64::min),
                rms_error_n: stats.rms_error_n,
                path_max_error_mm: path_max,
                samples: forces.len(),
            };
            (name, feature)
        })
        .collect();

    Metrics {
        completed: record.end.completed(),
        stop_reason: record.end.stop_reason(),
        sim_time_s: rows.last().map_or(0.0, |r| r.time_s),
        control_periods: rows.len(),
        force_setpoint_n: setpoint,
        first_contact,
        force,
        walls,
        contact_loss,
        path,
        features,
    }
}
