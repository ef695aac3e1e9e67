//! One controller's run of a scenario as the report sees it: the record, the judged path and
//! the metrics.

use super::{JudgedPath, Metrics};
use crate::runner::RunRecord;

/// One controller's run of a scenario.
#[derive(Debug, Clone)]
pub struct LawRun {
    /// The controller's name ([`Controller::name`](crate::controller::Controller::name)).
    pub law: String,
    /// Every control period and how it ended.
    pub record: RunRecord,
    /// The rebuilt, judged path.
    pub path: JudgedPath,
    /// The run's figures against the exact contour.
    pub metrics: Metrics,
    /// What the run cost to simulate (`None` for a run scored from a trace).
    pub cost: Option<RunCost>,
}

/// What a simulated run cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunCost {
    /// Physics steps taken (0 on the ideal plant).
    pub physics_steps: u64,
    /// Wall-clock time of the run, s (not deterministic; everything else is).
    pub wall_time_s: f64,
}

impl LawRun {
    /// Physics steps taken: 0 on the ideal plant and for a run scored from a trace.
    pub fn physics_steps(&self) -> u64 {
        self.cost.map_or(0, |c| c.physics_steps)
    }

    /// Wall-clock time of the run, s: 0 for a run scored from a trace.
    pub fn wall_time_s(&self) -> f64 {
        self.cost.map_or(0.0, |c| c.wall_time_s)
    }

    /// Simulated time over wall-clock time of the run (`None` for a run scored from a trace).
    pub fn real_time_factor(&self) -> Option<f64> {
        self.cost
            .map(|c| self.metrics.sim_time_s / c.wall_time_s.max(f64::MIN_POSITIVE))
    }
}
