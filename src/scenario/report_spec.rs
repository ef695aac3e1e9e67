//! The `[report]` table: what a run of the scenario shows besides its metrics.

use serde::{Deserialize, Serialize};

/// A figure a run can draw (PNG, in the run's output folder).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FigureKind {
    /// `force.png`: measured contact force against time with the set point, one line per
    /// law (the paper's Fig. 7 when laws are compared).
    Force,
    /// `path.png`: the exact contour, the inner tool-centre path and the outer compensated
    /// path, features marked (the paper's Fig. 8).
    Path,
    /// `feature_<name>.png`: the contact force while the tool passes the named feature, with
    /// the set point (the paper's Fig. 9–13).
    Feature,
}

impl FigureKind {
    /// The name as written in a scenario.
    pub fn name(self) -> &'static str {
        match self {
            Self::Force => "force",
            Self::Path => "path",
            Self::Feature => "feature",
        }
    }
}

/// `[report]`: every field is optional.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportSpec {
    /// Figures to draw. Default `["force", "path"]`.
    pub figures: Vec<FigureKind>,
    /// The feature the `feature` figure shows (a name of the workpiece's features, e.g. `A`).
    pub feature: Option<String>,
    /// Time shown before and after the feature's window in the `feature` figure, s.
    /// Default 0.5.
    pub feature_margin_s: f64,
    /// Run the scenario once with each law, `controller.law` first, and overlay their forces
    /// (the paper's Fig. 7). Default false.
    pub compare_laws: bool,
}

impl Default for ReportSpec {
    fn default() -> Self {
        Self {
            figures: vec![FigureKind::Force, FigureKind::Path],
            feature: None,
            feature_margin_s: 0.5,
            compare_laws: false,
        }
    }
}
