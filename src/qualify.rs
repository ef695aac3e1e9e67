//! Probe qualification on the simulated rig: the scenario's own rig (tool, plant, sensor,
//! controller, seed) traces the ring gauge of its `[qualification]` table once at each of
//! the table's forces, and [`fit_ring_gauge`] turns the tool-centre samples into the
//! effective tool radius and the contact stiffness, with their standard errors.

use nalgebra::Point2;
use thiserror::Error;

use crate::controller::{GaugeSample, PhaseKind, fit_ring_gauge};
use crate::replay;
use crate::report::path::loop_start;
use crate::scenario::{
    QUALIFICATION_FORMAT, QualificationRecord, QualificationSpec, QualificationTruth, Scenario,
    ScenarioError, rig_name,
};
use crate::units::STANDARD_GRAVITY;
use crate::workpiece::{SegmentSpec, WorkpieceSpec};

/// The gauge's radius must exceed the believed tool radius by at least this much, mm: room
/// for the approach from the gauge's centre.
const MIN_CLEARANCE_MM: f64 = 1.0;

/// Why a qualification could not be made; each names the scenario file and the key.
#[derive(Debug, Error)]
pub enum QualifyError {
    /// The scenario has no gauge, or its gauge is wrong for the tool.
    #[error("{path}: {key}: {message}")]
    Gauge {
        /// The scenario file.
        path: String,
        /// The key at fault.
        key: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A gauge scenario did not build (e.g. out of the arm's reach).
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// The input was good and the qualification failed: the probe did not go round the
    /// gauge, or its samples do not fit a probe in it.
    #[error("{path}: qualification: {message}")]
    Failed {
        /// The scenario file.
        path: String,
        /// What failed.
        message: String,
    },
}

impl QualifyError {
    /// Whether the input was at fault (exit 2) rather than the qualification itself (exit 1).
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, Self::Failed { .. })
    }
}

/// Traces the scenario's gauge at each force and fits it.
pub fn qualify(scenario: &Scenario) -> Result<QualificationRecord, QualifyError> {
    let gauge_error = |key: &'static str, message: String| QualifyError::Gauge {
        path: scenario.path.display().to_string(),
        key,
        message,
    };
    let Some(spec) = &scenario.spec.qualification else {
        return Err(gauge_error(
            "qualification",
            "the scenario has no [qualification] table: no ring gauge to qualify the probe on"
                .into(),
        ));
    };
    let gauge_radius_mm = spec.ring_gauge_diameter_mm / 2.0;
    let believed_radius_mm = scenario.compensation.tool_radius_m * 1e3;
    if !(gauge_radius_mm.is_finite() && gauge_radius_mm >= believed_radius_mm + MIN_CLEARANCE_MM) {
        return Err(gauge_error(
            "qualification.ring_gauge_diameter_mm",
            format!(
                "{} mm is too small for the {believed_radius_mm} mm tool: the gauge needs a diameter of at least {} mm",
                spec.ring_gauge_diameter_mm,
                2.0 * (believed_radius_mm + MIN_CLEARANCE_MM)
            ),
        ));
    }
    let setpoints_kgf = setpoints_kgf(scenario, spec);
    let distinct = setpoints_kgf
        .iter()
        .any(|&f| (f - setpoints_kgf[0]).abs() > 1e-9);
    if setpoints_kgf.len() < 2 || !distinct {
        return Err(gauge_error(
            "qualification.setpoints_kgf",
            "needs at least two different forces: one force cannot tell the stiffness from the radius".into(),
        ));
    }
    let mut samples = Vec::new();
    for &setpoint_kgf in &setpoints_kgf {
        let gauge = gauge_scenario(scenario, spec, setpoint_kgf).map_err(|error| match error {
            // The gauge scenario is the scenario's rig on the table's gauge: what is wrong with
            // its pocket or its force is the table's key to mend.
            ScenarioError::Invalid { key, message, .. } => {
                let table_key = if key.starts_with("workpiece.") || key.starts_with("run.") {
                    "qualification.gauge_origin_mm"
                } else if key == "controller.setpoint_kgf" {
                    "qualification.setpoints_kgf"
                } else {
                    "qualification"
                };
                gauge_error(
                    table_key,
                    format!("{message} (the gauge at {setpoint_kgf} kgf)"),
                )
            }
            other => QualifyError::Scenario(other),
        })?;
        let runs = replay::replay(&gauge, &mut ()).map_err(|e| {
            gauge_error(
                "qualification.gauge_origin_mm",
                format!("the probe cannot trace the gauge there: {e}"),
            )
        })?;
        let run = &runs[0];
        if !run.metrics.completed {
            return Err(QualifyError::Failed {
                path: scenario.path.display().to_string(),
                message: format!(
                    "the probe did not go round the gauge at {setpoint_kgf} kgf: {}",
                    run.metrics
                        .stop_reason
                        .as_deref()
                        .unwrap_or("not completed")
                ),
            });
        }
        let rows = &run.record.rows;
        let start = loop_start(rows, run.record.setpoint_n).unwrap_or(rows.len());
        samples.extend(
            rows[start..]
                .iter()
                .filter(|r| r.phase == PhaseKind::Tracking)
                .map(|r| GaugeSample {
                    tool_centre_t: Point2::from(r.tool_centre_t.xy().coords),
                    force_t: r.force_t.xy(),
                }),
        );
    }
    let fit =
        fit_ring_gauge(&samples, gauge_radius_mm * 1e-3).map_err(|e| QualifyError::Failed {
            path: scenario.path.display().to_string(),
            message: e.to_string(),
        })?;
    let tool_radius_mm = fit.tool_radius_m * 1e3;
    let stiffness_n_per_mm = fit.stiffness_n_per_m * 1e-3;
    let true_radius_mm = scenario.tool_radius_m * 1e3;
    let true_stiffness_n_per_mm = scenario.stiffness_n_per_m * 1e-3;
    Ok(QualificationRecord {
        format: QUALIFICATION_FORMAT.to_owned(),
        scenario: scenario.name().to_owned(),
        rig: rig_name(&scenario.spec.plant),
        believed_radius_mm,
        ring_gauge_diameter_mm: spec.ring_gauge_diameter_mm,
        setpoints_kgf,
        tool_radius_mm,
        tool_radius_std_error_mm: fit.tool_radius_std_error_m * 1e3,
        stiffness_n_per_mm,
        stiffness_std_error_n_per_mm: fit.stiffness_std_error_n_per_m * 1e-3,
        residual_rms_mm: fit.residual_rms_m * 1e3,
        samples: fit.samples,
        truth: Some(QualificationTruth {
            tool_radius_mm: true_radius_mm,
            stiffness_n_per_mm: true_stiffness_n_per_mm,
            tool_radius_error_um: (tool_radius_mm - true_radius_mm) * 1e3,
            stiffness_error_percent: (stiffness_n_per_mm - true_stiffness_n_per_mm)
                / true_stiffness_n_per_mm
                * 100.0,
        }),
    })
}

/// The forces the gauge is traced at, kgf: the table's, or half and one and a half times the
/// scenario's set point.
fn setpoints_kgf(scenario: &Scenario, spec: &QualificationSpec) -> Vec<f64> {
    spec.setpoints_kgf.clone().unwrap_or_else(|| {
        let setpoint_kgf = scenario.setpoint_n() / STANDARD_GRAVITY;
        vec![0.5 * setpoint_kgf, 1.5 * setpoint_kgf]
    })
}

/// The scenario's rig on the gauge at one force: the pocket is the ring (a full concave
/// circle about the gauge's centre, at the workpiece's floor and wall height), the tool
/// starts at the centre and searches along −y, traces the ring once at `setpoint_kgf`, and
/// the run draws no figures.
fn gauge_scenario(
    scenario: &Scenario,
    spec: &QualificationSpec,
    setpoint_kgf: f64,
) -> Result<Scenario, ScenarioError> {
    let radius_mm = spec.ring_gauge_diameter_mm / 2.0;
    let mut gauge = scenario.spec.clone();
    gauge.name = format!("{}_qualification", scenario.name());
    gauge.workpiece = WorkpieceSpec {
        builtin: None,
        start_mm: Some([0.0, -radius_mm]),
        heading_deg: Some(0.0),
        segments: Some(vec![SegmentSpec {
            arc_radius_mm: Some(radius_mm),
            sweep_deg: Some(360.0),
            name: Some("ring".to_owned()),
            ..SegmentSpec::default()
        }]),
        origin_mm: spec.gauge_origin_mm,
        rotation_deg: 0.0,
        placement_error_mm: [0.0; 2],
        placement_error_deg: 0.0,
        ..scenario.spec.workpiece.clone()
    };
    gauge.run.start_mm = [0.0, 0.0];
    gauge.controller.setpoint_kgf = setpoint_kgf;
    gauge.controller.search_direction = [0.0, -1.0];
    gauge.controller.loop_closure.min_travel_mm = 0.0;
    gauge.controller.loop_closure.max_travel_mm = None;
    gauge.report.figures.clear();
    gauge.report.compare_laws = false;
    gauge.report.feature = None;
    Scenario::from_spec(&scenario.path, gauge)
}
