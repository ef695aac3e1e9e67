//! One controller's run of a scenario as the report sees it: the record, the judged path and
//! the metrics.

use super::{JudgedPath, Metrics};
use crate::runner::RunRecord;

/// One controller's run of a scenario.
#[derive(Debug, Clone)]
pub struct LawRun {
    /// The step law's name.
    pub law: &'static str,
    /// Every control period and how it ended.
    pub record: RunRecord,
    /// The rebuilt, judged path.
    pub path: JudgedPath,
    /// The run's figures against the exact contour.
    pub metrics: Metrics,
    /// Physics steps taken (0 on the ideal plant).
    pub physics_steps: u64,
    /// Wall-clock time of the run, s (not deterministic; everything else is).
    pub wall_time_s: f64,
}

impl LawRun {
    /// Simulated time over wall-clock time of the run.
    pub fn real_time_factor(&self) -> f64 {
        self.metrics.sim_time_s / self.wall_time_s.max(f64::MIN_POSITIVE)
    }
}
