//! The benchmark of the normal laws (`scorbot-sim bench-laws`): every law on a set of scenarios at a ladder of feeds, judged against
//! one set of constraints: which law follows an unknown contour best, and how fast it can go.
//!
//! A cell is one law on one scenario at one feed: the scenario with `controller.law` and
//! `controller.feed.max_speed_mm_s` replaced (and its comparison run left out), replayed on
//! its own plant and scored by the same metrics as `run`. A law *meets the constraints at a
//! feed* when every scenario's cell completes and keeps within every bound; its *highest feed*
//! is the highest feed of the ladder at which it does (whatever happens at lower ones, which
//! the table shows).

use serde::Serialize;

mod report;

use crate::replay;
use crate::scenario::{LawKind, Scenario};

pub use report::{table, write};

/// The laws the bench runs, in the order it reports them.
pub const LAWS: [LawKind; 5] = [
    LawKind::Fuzzy,
    LawKind::Constant,
    LawKind::Pi,
    LawKind::Admittance,
    LawKind::Curvature,
];

/// The feeds the bench runs each law at, mm/s.
pub const FEEDS_MM_S: [f64; 6] = [5.0, 10.0, 20.0, 30.0, 40.0, 50.0];

/// What a cell must keep within to count.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Constraints {
    /// Force RMS error over the loop, N.
    pub max_force_rms_n: f64,
    /// Largest |e| over the loop, N.
    pub max_abs_error_n: f64,
    /// Largest path error away from sharp corners, mm.
    pub max_path_away_mm: f64,
    /// Contact losses.
    pub max_contact_losses: usize,
}

impl Default for Constraints {
    /// Force RMS ≤ 0.1 N, |e| ≤ 2 N, path away from sharp corners ≤ 0.05 mm (the robustness
    /// sweep's bound), no contact loss.
    fn default() -> Self {
        Self {
            max_force_rms_n: 0.1,
            max_abs_error_n: 2.0,
            max_path_away_mm: 0.05,
            max_contact_losses: 0,
        }
    }
}

/// One law on one scenario at one feed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    /// The law, as `controller.law` names it.
    pub law: &'static str,
    /// The scenario's name.
    pub scenario: String,
    /// The feed, mm/s (`controller.feed.max_speed_mm_s`).
    pub feed_mm_s: f64,
    /// Whether the run met its goal.
    pub completed: bool,
    /// Why not, if it did not (or why the cell could not run).
    pub stop_reason: Option<String>,
    /// Force RMS error over the loop, N.
    pub force_rms_error_n: f64,
    /// Largest |e| over the loop, N.
    pub force_max_abs_error_n: f64,
    /// RMS error of the true normal contact force, N (`None` without ground truth).
    pub true_normal_rms_n: Option<f64>,
    /// Path RMS error away from sharp corners, mm.
    pub path_away_rms_mm: f64,
    /// Largest path error away from sharp corners, mm.
    pub path_away_max_mm: f64,
    /// Simulated time of the run, s.
    pub loop_time_s: f64,
    /// Contact losses.
    pub contact_losses: usize,
    /// Whether the cell meets the constraints.
    pub meets: bool,
}

/// One law over the whole bench.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LawSummary {
    /// The law.
    pub law: &'static str,
    /// The highest feed of the ladder at which every scenario meets the constraints, mm/s.
    pub highest_feed_mm_s: Option<f64>,
}

/// Everything `bench-laws` found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchReport {
    /// The bounds every cell was judged against.
    pub constraints: Constraints,
    /// The feeds, mm/s.
    pub feeds_mm_s: Vec<f64>,
    /// The scenarios, by name, in order.
    pub scenarios: Vec<String>,
    /// Every cell, law by law, feed by feed, scenario by scenario.
    pub cells: Vec<Cell>,
    /// Each law's highest feed.
    pub laws: Vec<LawSummary>,
}

/// A cell to run: the scenario as changed, or why it cannot be.
struct Planned {
    law: LawKind,
    scenario: String,
    feed_mm_s: f64,
    variant: Result<Scenario, String>,
}

/// `base` with `law` at `feed_mm_s`, its comparison run left out, validated as a scenario.
pub fn variant(base: &Scenario, law: LawKind, feed_mm_s: f64) -> Result<Scenario, String> {
    let mut spec = base.spec.clone();
    spec.controller.law = law;
    spec.controller.feed.max_speed_mm_s = feed_mm_s;
    spec.report.compare_laws = false;
    Scenario::from_spec(&base.path, spec).map_err(|e| e.to_string())
}

/// Runs every law at every feed on every scenario of `bases` on `workers` threads.
pub fn bench(bases: &[Scenario], constraints: Constraints, workers: usize) -> BenchReport {
    let planned: Vec<Planned> = LAWS
        .iter()
        .flat_map(|&law| {
            FEEDS_MM_S.iter().flat_map(move |&feed_mm_s| {
                bases.iter().map(move |base| Planned {
                    law,
                    scenario: base.name().to_owned(),
                    feed_mm_s,
                    variant: variant(base, law, feed_mm_s),
                })
            })
        })
        .collect();
    let cells = crate::parallel::map(&planned, workers, |p| run_cell(p, &constraints));
    let laws = LAWS
        .iter()
        .map(|&law| {
            let name = law.name();
            let meets_at = |feed: f64| {
                cells
                    .iter()
                    .filter(|c| c.law == name && c.feed_mm_s == feed)
                    .all(|c| c.meets)
            };
            LawSummary {
                law: name,
                highest_feed_mm_s: FEEDS_MM_S.iter().rev().copied().find(|&f| meets_at(f)),
            }
        })
        .collect();
    BenchReport {
        constraints,
        feeds_mm_s: FEEDS_MM_S.to_vec(),
        scenarios: bases.iter().map(|b| b.name().to_owned()).collect(),
        cells,
        laws,
    }
}

fn run_cell(planned: &Planned, constraints: &Constraints) -> Cell {
    let failed = |reason: String| Cell {
        law: planned.law.name(),
        scenario: planned.scenario.clone(),
        feed_mm_s: planned.feed_mm_s,
        completed: false,
        stop_reason: Some(reason),
        force_rms_error_n: f64::NAN,
        force_max_abs_error_n: f64::NAN,
        true_normal_rms_n: None,
        path_away_rms_mm: f64::NAN,
        path_away_max_mm: f64::NAN,
        loop_time_s: f64::NAN,
        contact_losses: 0,
        meets: false,
    };
    let scenario = match &planned.variant {
        Ok(scenario) => scenario,
        Err(reason) => return failed(format!("could not run: {reason}")),
    };
    let runs = match replay::replay(scenario, &mut ()) {
        Ok(runs) => runs,
        Err(error) => return failed(format!("could not run: {error}")),
    };
    let Some(run) = runs.first() else {
        return failed("could not run: no controller".to_owned());
    };
    let m = &run.metrics;
    let mut cell = Cell {
        law: planned.law.name(),
        scenario: planned.scenario.clone(),
        feed_mm_s: planned.feed_mm_s,
        completed: m.completed,
        stop_reason: m.stop_reason.clone(),
        force_rms_error_n: m.force.rms_error_n,
        force_max_abs_error_n: m.force.max_abs_error_n,
        true_normal_rms_n: m.true_force.as_ref().map(|t| t.normal_rms_error_n),
        path_away_rms_mm: m.path.rms_error_away_from_sharp_corners_mm,
        path_away_max_mm: m.path.max_error_away_from_sharp_corners_mm,
        loop_time_s: m.sim_time_s,
        contact_losses: m.contact_loss.count,
        meets: false,
    };
    cell.meets = cell.completed
        && cell.force_rms_error_n <= constraints.max_force_rms_n
        && cell.force_max_abs_error_n <= constraints.max_abs_error_n
        && cell.path_away_max_mm <= constraints.max_path_away_mm
        && cell.contact_losses <= constraints.max_contact_losses;
    cell
}
