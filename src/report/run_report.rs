//! `metrics.json`: a scenario's result as one document — the scenario's own run flattened at
//! the top, then one entry per controller it ran (two when laws are compared, the paper's
//! Fig. 7).

use std::path::Path;

use serde::Serialize;

use super::{LawRun, Metrics};
use crate::output::{self, OutputError};
use crate::scenario::Scenario;

/// The whole document.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport<'a> {
    /// The scenario's name.
    pub scenario: &'a str,
    /// `rapier` or `ideal`.
    pub plant: &'static str,
    /// The seed of the run's random streams.
    pub seed: u64,
    /// The scenario's own controller's run, flattened at the top level.
    #[serde(flatten)]
    pub primary: LawEntry<'a>,
    /// Every controller's run, the scenario's own first.
    pub controllers: Vec<LawEntry<'a>>,
}

/// One controller's run.
#[derive(Debug, Clone, Serialize)]
pub struct LawEntry<'a> {
    /// The controller's name: the paper's step law (`fuzzy` or `constant`), or a user's.
    pub controller: &'a str,
    /// Wall-clock time of the run, s (the only figure that differs between identical runs;
    /// left out for a run scored from a trace, as are the next two).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_time_s: Option<f64>,
    /// Physics steps taken (0 on the ideal plant).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub physics_steps: Option<u64>,
    /// Simulated time over wall-clock time.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub real_time_factor: Option<f64>,
    /// From the start to the first period whose force is within 5 % of the set point, s.
    pub time_to_stable_contact_s: Option<f64>,
    /// Overshoot of the first contact's peak above the set point, N.
    pub overshoot_n: Option<f64>,
    /// Every metric of the run.
    #[serde(flatten)]
    pub metrics: &'a Metrics,
}

impl<'a> LawEntry<'a> {
    fn new(run: &'a LawRun) -> Self {
        let first = run.metrics.first_contact.as_ref();
        Self {
            controller: &run.law,
            wall_time_s: run.cost.map(|c| c.wall_time_s),
            physics_steps: run.cost.map(|c| c.physics_steps),
            real_time_factor: run.real_time_factor(),
            time_to_stable_contact_s: first.and_then(|f| f.settled_s),
            overshoot_n: first.map(|f| f.overshoot_n),
            metrics: &run.metrics,
        }
    }
}

impl<'a> RunReport<'a> {
    /// The report of `runs`, the runs of `scenario` in its controllers' order; `None` if
    /// there are none.
    pub fn new(scenario: &'a Scenario, runs: &'a [LawRun]) -> Option<Self> {
        let primary = LawEntry::new(runs.first()?);
        Some(Self {
            scenario: scenario.name(),
            plant: scenario.spec.plant.kind.key(),
            seed: scenario.spec.seed,
            primary,
            controllers: runs.iter().map(LawEntry::new).collect(),
        })
    }

    /// Writes the report to `path` as pretty JSON, atomically.
    pub fn write(&self, path: &Path) -> Result<(), OutputError> {
        output::write_json(path, self)
    }
}
