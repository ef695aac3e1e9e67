//! Probe qualification in a scenario: the `[qualification]` table (the ring gauge the rig
//! qualifies its probe on, and the forces it traces it at), and `qualification.json`, the
//! small file a qualification writes and a scenario reads in place of its beliefs
//! (`tool.qualification`).

use std::path::Path;

use serde::{Deserialize, Serialize};

/// The file's `format`, so that no other JSON is taken for a qualification.
pub const QUALIFICATION_FORMAT: &str = "scorbot-sim qualification 1";

/// A qualified radius this far from the radius the scenario believes is another tool's, mm:
/// wear and re-grinding take off tenths of a millimetre, not more.
pub const OTHER_TOOL_MM: f64 = 0.5;

/// `[qualification]`: a ring gauge of certified size placed on the rig.
///
/// ```toml
/// [qualification]
/// ring_gauge_diameter_mm = 40.0    # certified inner diameter
/// gauge_origin_mm = [400.0, 120.0] # the ring's centre in the robot base frame (x, y)
/// setpoints_kgf = [0.275, 0.825]   # the forces it is traced at; default ½ and 1½ × the set point
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QualificationSpec {
    /// The gauge's certified inner diameter, mm.
    pub ring_gauge_diameter_mm: f64,
    /// The gauge's centre in the robot base frame, `[x, y]`, mm; on the workpiece's floor.
    pub gauge_origin_mm: [f64; 2],
    /// The contact forces the gauge is traced at, kgf, at least two different ones. Default
    /// half and one and a half times `controller.setpoint_kgf`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub setpoints_kgf: Option<Vec<f64>>,
}

/// What a qualification found, as `qualification.json` holds it (paper units in the names).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QualificationRecord {
    /// Always [`QUALIFICATION_FORMAT`].
    pub format: String,
    /// The scenario that qualified the probe.
    pub scenario: String,
    /// The rig it was qualified on: `<plant kind>/<arm>/<sensor>` (e.g. `rapier/chain/realistic`).
    pub rig: String,
    /// The radius the rig believed before, mm: names the tool.
    pub believed_radius_mm: f64,
    /// The gauge's certified inner diameter, mm.
    pub ring_gauge_diameter_mm: f64,
    /// The forces it was traced at, kgf.
    pub setpoints_kgf: Vec<f64>,
    /// The effective tool radius, mm.
    pub tool_radius_mm: f64,
    /// Its standard error, mm.
    pub tool_radius_std_error_mm: f64,
    /// The contact stiffness, N/mm.
    pub stiffness_n_per_mm: f64,
    /// Its standard error, N/mm.
    pub stiffness_std_error_n_per_mm: f64,
    /// RMS of the fit's residuals, mm.
    pub residual_rms_mm: f64,
    /// Samples fitted.
    pub samples: usize,
    /// The simulator's truth, for the record (a real rig has none): the probe's radius and
    /// the plant's stiffness.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<QualificationTruth>,
}

/// The simulated rig's true probe, against which a qualification is judged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QualificationTruth {
    /// The probe's true radius, mm.
    pub tool_radius_mm: f64,
    /// The plant's true stiffness, N/mm.
    pub stiffness_n_per_mm: f64,
    /// Qualified − true radius, µm.
    pub tool_radius_error_um: f64,
    /// (qualified − true)/true stiffness, %.
    pub stiffness_error_percent: f64,
}

impl QualificationRecord {
    /// Reads `path` as a qualification file; the error is one line naming the file and, where
    /// there is one, the field.
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let record: Self = serde_json::from_str(&text)
            .map_err(|e| format!("{}: not a qualification file: {e}", path.display()))?;
        if record.format != QUALIFICATION_FORMAT {
            return Err(format!(
                "{}: format: `{}` is not `{QUALIFICATION_FORMAT}`",
                path.display(),
                record.format
            ));
        }
        // The radius and stiffness must be > 0; their standard errors, which weigh the
        // stiffness against the online estimate, >= 0 (a negative one would pass for an
        // exact calibration).
        let checks = [
            ("tool_radius_mm", record.tool_radius_mm, false),
            ("stiffness_n_per_mm", record.stiffness_n_per_mm, false),
            (
                "tool_radius_std_error_mm",
                record.tool_radius_std_error_mm,
                true,
            ),
            (
                "stiffness_std_error_n_per_mm",
                record.stiffness_std_error_n_per_mm,
                true,
            ),
        ];
        for (field, value, zero_allowed) in checks {
            let (ok, bound) = if zero_allowed {
                (value >= 0.0, ">= 0")
            } else {
                (value > 0.0, "> 0")
            };
            if !(value.is_finite() && ok) {
                return Err(format!(
                    "{}: {field}: {value} must be a finite number {bound}",
                    path.display()
                ));
            }
        }
        Ok(record)
    }

    /// Checks that the record qualifies this rig and this tool: the same `rig`, and a
    /// radius within [`OTHER_TOOL_MM`] of the one the scenario believes.
    pub fn check_fits(
        &self,
        path: &Path,
        rig: &str,
        believed_radius_mm: f64,
    ) -> Result<(), String> {
        if self.rig != rig {
            return Err(format!(
                "{}: rig: qualified on `{}`, but this scenario's rig is `{rig}`: a file from another rig",
                path.display(),
                self.rig
            ));
        }
        if (self.tool_radius_mm - believed_radius_mm).abs() > OTHER_TOOL_MM {
            return Err(format!(
                "{}: tool_radius_mm: {} mm is more than {OTHER_TOOL_MM} mm from this scenario's {believed_radius_mm} mm tool: a file from another tool",
                path.display(),
                self.tool_radius_mm
            ));
        }
        Ok(())
    }
}
