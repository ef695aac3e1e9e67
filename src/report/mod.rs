//! Reports of a run: the judged path and metrics against the exact geometry of the part.

pub mod baseline;
pub mod figures;
mod files_error;
mod law_run;
mod metrics;
pub mod path;
mod run_report;

pub use files_error::ReportFilesError;
pub use law_run::{LawRun, RunCost};
pub use metrics::{
    ArmSetting, ContactLoss, FeatureStats, FirstContact, ForceStats, FrictionStats, Metrics,
    NormalStats, PathStats, RigSetting, StiffnessStats, TrueForceStats, compute,
};
pub use path::{JudgedPath, PathSample, judge};
pub use run_report::{LawEntry, RunReport};

/// How a run ended, for a Markdown table's cell: `completed`, or its stop reason with any
/// `|` (a column's edge) turned into `/`.
pub fn table_end(stop_reason: Option<&str>) -> String {
    stop_reason.map_or_else(|| "completed".to_owned(), |reason| reason.replace('|', "/"))
}

/// A number for a Markdown table, to `decimals` places; `-` when there is none (not finite:
/// a run that could not be made, a figure without ground truth).
pub fn table_number(value: f64, decimals: usize) -> String {
    if value.is_finite() {
        format!("{value:.decimals$}")
    } else {
        "-".to_owned()
    }
}
