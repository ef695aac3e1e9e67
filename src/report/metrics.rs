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

use nalgebra::Vector2;
use serde::Serialize;

use super::path::{JudgedPath, PathSample, first_contact, loop_start};
use crate::controller::{FrictionCompensation, PhaseKind, RejectReason, StiffnessSource};
use crate::runner::{RunRecord, TraceRow};
use crate::workpiece::Workpiece;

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
    /// The wall's friction and the controller's estimate of it.
    pub friction: FrictionStats,
    /// The contact stiffness: true, believed, identified, and the one the path used.
    pub stiffness: StiffnessStats,
    /// The controller's wall normal against the exact one at the true contact, away from
    /// sharp corners (`None` without the ground truth: a trace recorded without it).
    pub normal: Option<NormalStats>,
    /// The force the part felt (the plant's ground truth), not the sensor's reading (`None`
    /// without the ground truth).
    pub true_force: Option<TrueForceStats>,
    /// The real arm the run was made on (`[drive]`): its latency and whether its joints had
    /// drives; left out on the ideal arm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arm: Option<ArmSetting>,
}

/// The real arm of a run (`[drive]`), as the metrics state it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ArmSetting {
    /// The `drive.preset` the values came from, if one.
    pub preset: Option<&'static str>,
    /// From a command's write to its effect, ms (plus up to the jitter).
    pub command_delay_ms: f64,
    /// The command's jitter, ms.
    pub command_jitter_ms: f64,
    /// The age of the sensor reading a read hands over, ms (plus up to the jitter).
    pub sensor_delay_ms: f64,
    /// The reading's jitter, ms.
    pub sensor_jitter_ms: f64,
    /// Whether the joints had drives (servo tuning, encoder counts, D/A, backlash, give)
    /// rather than the ideal arm's.
    pub joint_drives: bool,
}

/// The wall's friction and its estimate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrictionStats {
    /// μ of the plant.
    pub mu: f64,
    /// The controller's compensation: `none`, `velocity` or `estimated`.
    pub compensation: &'static str,
    /// μ̂ at the end of the run (0 unless `estimated`).
    pub mu_estimate_final: f64,
    /// Path travelled in contact before μ̂ came within 0.02 of μ for good, mm (`None` if it
    /// never did, or without the estimate).
    pub mu_estimate_settle_mm: Option<f64>,
}

/// The contact stiffness and its online estimate, N/mm.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct StiffnessStats {
    /// Where radius compensation took it from: `believed` or `estimated`.
    pub source: &'static str,
    /// The plant's stiffness, N/mm.
    pub true_n_per_mm: f64,
    /// The stiffness the scenario believes, N/mm.
    pub believed_n_per_mm: f64,
    /// The controller's final estimate k̂, N/mm (`None` if it identified none).
    pub estimate_n_per_mm: Option<f64>,
    /// k̂'s standard error, N/mm.
    pub estimate_std_error_n_per_mm: Option<f64>,
    /// (k̂ − k)/k, %.
    pub estimate_error_percent: Option<f64>,
    /// Whether k̂ became sure.
    pub sure: bool,
    /// From first contact to the period k̂ became sure, s.
    pub time_to_sure_s: Option<f64>,
    /// The stiffness the path was rebuilt with, N/mm: with `estimated` once sure, k̂ (or k̂
    /// and a qualified belief weighted by their variances); the believed one otherwise (the
    /// stated fallback when k̂ never became sure); infinite (`null` in JSON) when the
    /// positions are the probe's own and no compliance was taken out.
    pub used_n_per_mm: f64,
}

/// How far the controller's wall normal was from the exact one.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct NormalStats {
    /// RMS of the angle between the two, degrees.
    pub angle_error_rms_deg: f64,
    /// Largest angle, degrees.
    pub angle_error_max_deg: f64,
}

/// The true contact force along the exact normal at the true contact, against the set point,
/// over the loop's in-contact periods away from sharp corners (where the probe touches two
/// walls and no single normal force exists).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TrueForceStats {
    /// RMS of F_set − F_n,true, N.
    pub normal_rms_error_n: f64,
    /// Largest |F_set − F_n,true|, N.
    pub normal_max_abs_error_n: f64,
    /// Mean true normal force, N.
    pub normal_mean_n: f64,
}

/// μ̂ counts as settled once within this of μ for the rest of the run.
const MU_SETTLED_BAND: f64 = 0.02;

/// What the metrics need of the rig beyond the record: the plant's friction and stiffness,
/// what the scenario believes, and how the controller compensates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigSetting {
    /// μ of the plant.
    pub mu: f64,
    /// The controller's friction compensation.
    pub compensation: FrictionCompensation,
    /// The plant's contact stiffness, N/m.
    pub stiffness_n_per_m: f64,
    /// The stiffness the scenario believes, N/m.
    pub believed_stiffness_n_per_m: f64,
    /// Where radius compensation takes the stiffness from.
    pub stiffness_source: StiffnessSource,
    /// The real arm, or `None` for the ideal one.
    pub arm: Option<ArmSetting>,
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

/// Scores `record` and its judged path (see [`super::path::judge`]) against the exact
/// geometry of `workpiece`.
pub fn compute(
    record: &RunRecord,
    path: &JudgedPath,
    workpiece: &Workpiece,
    rig: RigSetting,
) -> Metrics {
    let rows = &record.rows;
    let setpoint = record.setpoint_n;
    let contour = workpiece.contour();
    let window = workpiece.feature_window();

    let settled_index = loop_start(rows, setpoint);
    let first_contact = first_contact(rows).map(|first| {
        let end = settled_index.unwrap_or(rows.len() - 1);
        let peak = rows[first..=end]
            .iter()
            .map(TraceRow::contact_force_n)
            .fold(0.0, f64::max);
        FirstContact {
            time_s: rows[first].time_s,
            settled_s: settled_index.map(|i| rows[i].time_s),
            peak_force_n: peak,
            overshoot_n: (peak - setpoint).max(0.0),
        }
    });

    let loop_rows = settled_index.map_or(&rows[rows.len()..], |i| &rows[i..]);
    // Where each in-contact period is along the wall: the arc length of the tool centre's
    // closest wall point, computed once and used for every per-feature and corner test.
    let arc_lengths: Vec<f64> = path
        .samples
        .iter()
        .map(|p| contour.closest_point(rows[p.row].tool_centre_t.xy()).s)
        .collect();
    let feature_at = |s| contour.feature_at(s, window);
    let force_of = |p: &PathSample| rows[p.row].contact_force_n();

    let force = ForceStats::from_forces(setpoint, path.samples.iter().map(force_of));
    let walls = ForceStats::from_forces(
        setpoint,
        path.samples
            .iter()
            .zip(&arc_lengths)
            .filter(|(_, s)| feature_at(**s).is_none())
            .map(|(p, _)| force_of(p)),
    );

    let mut contact_loss = ContactLoss::default();
    for pair in loop_rows.windows(2) {
        if pair[1].phase == PhaseKind::Recovering {
            if pair[0].phase != PhaseKind::Recovering {
                contact_loss.count += 1;
            }
            contact_loss.total_s += pair[1].time_s - pair[0].time_s;
        }
    }

    // Arc lengths of every sharp corner, named or not.
    let sharp_corners = contour.sharp_corners();
    let perimeter = contour.perimeter();
    let near_sharp_corner = |s: f64| {
        sharp_corners.iter().any(|&corner| {
            let d = (s - corner).rem_euclid(perimeter);
            d.min(perimeter - d) <= window
        })
    };

    let report = &path.report;
    let mut stats = PathStats {
        samples: path.samples.len(),
        rejected: report.rejected(),
        rejected_by_reason: [
            (RejectReason::NoContact, report.no_contact),
            (RejectReason::NormalJump, report.normal_jump),
            (RejectReason::BackwardStep, report.backward_step),
            (RejectReason::Unconfirmed, report.unconfirmed),
            (RejectReason::BeforeSliding, report.before_sliding),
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
    let mut normal = NormalStats::default();
    let mut true_force = TrueForceStats::default();
    let (mut angle_sq, mut angle_count) = (0.0, 0usize);
    let (mut true_sq, mut true_sum, mut true_count) = (0.0, 0.0, 0usize);
    for (sample, &s) in path.samples.iter().zip(&arc_lengths) {
        let row = &rows[sample.row];
        // The exact normal where the probe really touches: at the wall point closest to its
        // true centre.
        if near_sharp_corner(s) {
            continue;
        }
        let exact = contour.closest_point(row.probe_centre_t.xy()).inward_normal;
        let true_normal_n = row.true_force_t.xy().dot(&exact);
        let error = setpoint - true_normal_n;
        true_sq += error * error;
        true_sum += true_normal_n;
        true_count += 1;
        true_force.normal_max_abs_error_n = true_force.normal_max_abs_error_n.max(error.abs());
        if row.wall_normal_t != Vector2::zeros() {
            let angle = row.wall_normal_t.angle(&exact).to_degrees();
            angle_sq += angle * angle;
            angle_count += 1;
            normal.angle_error_max_deg = normal.angle_error_max_deg.max(angle);
        }
    }
    if true_count > 0 {
        let n = true_count as f64;
        true_force.normal_rms_error_n = (true_sq / n).sqrt();
        true_force.normal_mean_n = true_sum / n;
    }
    if angle_count > 0 {
        normal.angle_error_rms_deg = (angle_sq / angle_count as f64).sqrt();
    }

    let (mut sum_sq, mut count, mut sum_sq_away, mut count_away) = (0.0, 0usize, 0.0, 0usize);
    for (sample, &s) in path.samples.iter().zip(&arc_lengths) {
        let error_mm = sample
            .kept_point()
            .map(|point| contour.closest_point(point).distance * 1e3);
        if let Some(feature) = feature_at(s)
            && let Some(entry) = features.get_mut(&feature.name)
        {
            entry.0.push(force_of(sample));
            if let Some(e) = error_mm {
                entry.1 = f64::max(entry.1, e);
            }
        }
        let Some(e) = error_mm else { continue };
        sum_sq += e * e;
        count += 1;
        stats.max_error_mm = stats.max_error_mm.max(e);
        if !near_sharp_corner(s) {
            sum_sq_away += e * e;
            count_away += 1;
            stats.max_error_away_from_sharp_corners_mm =
                stats.max_error_away_from_sharp_corners_mm.max(e);
        }
    }
    if count > 0 {
        stats.rms_error_mm = (sum_sq / count as f64).sqrt();
    }
    if count_away > 0 {
        stats.rms_error_away_from_sharp_corners_mm = (sum_sq_away / count_away as f64).sqrt();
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
        path: stats,
        features,
        friction: friction_stats(loop_rows, rig),
        stiffness: stiffness_stats(rows, path, rig),
        normal: record.ground_truth.then_some(normal),
        true_force: record.ground_truth.then_some(true_force),
        arm: rig.arm,
    }
}

/// μ̂ at the end and the in-contact path travelled before it settled within
/// [`MU_SETTLED_BAND`] of μ for good.
fn friction_stats(rows: &[TraceRow], setting: RigSetting) -> FrictionStats {
    let estimated = setting.compensation == FrictionCompensation::Estimated;
    let mut travelled = 0.0;
    let mut settled_at = None;
    for pair in rows.windows(2) {
        if pair[1].phase == PhaseKind::Tracking {
            travelled += (pair[1].tool_centre_t - pair[0].tool_centre_t).xy().norm();
        }
        let within = (pair[1].friction.mu - setting.mu).abs() <= MU_SETTLED_BAND;
        settled_at = match (within, settled_at) {
            (true, None) => Some(travelled),
            (true, kept) => kept,
            (false, _) => None,
        };
    }
    FrictionStats {
        mu: setting.mu,
        compensation: setting.compensation.name(),
        mu_estimate_final: rows.last().map_or(0.0, |r| r.friction.mu),
        mu_estimate_settle_mm: settled_at.filter(|_| estimated).map(|m| m * 1e3),
    }
}

/// The final stiffness estimate against the truth, when it became sure, and the stiffness
/// `path` was rebuilt with.
fn stiffness_stats(rows: &[TraceRow], path: &JudgedPath, rig: RigSetting) -> StiffnessStats {
    const N_PER_MM: f64 = 1e3;
    let last = rows.last().map(|r| r.stiffness).unwrap_or_default();
    let first_contact_s = first_contact(rows).map(|i| rows[i].time_s);
    let sure_at_s = rows.iter().find(|r| r.stiffness.sure).map(|r| r.time_s);
    StiffnessStats {
        source: rig.stiffness_source.name(),
        true_n_per_mm: rig.stiffness_n_per_m / N_PER_MM,
        believed_n_per_mm: rig.believed_stiffness_n_per_m / N_PER_MM,
        estimate_n_per_mm: last.stiffness_n_per_m.map(|k| k / N_PER_MM),
        estimate_std_error_n_per_mm: last.std_error_n_per_m.map(|e| e / N_PER_MM),
        estimate_error_percent: last
            .stiffness_n_per_m
            .map(|k| (k - rig.stiffness_n_per_m) / rig.stiffness_n_per_m * 100.0),
        sure: last.sure,
        time_to_sure_s: sure_at_s
            .zip(first_contact_s)
            .map(|(sure, first)| sure - first),
        used_n_per_mm: 1.0 / path.compliance_m_per_n / N_PER_MM,
    }
}
