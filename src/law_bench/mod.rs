//! The benchmark of the normal laws (`scorbot-sim bench-laws`): every law on a set of scenarios at a ladder of feeds, judged against
//! one set of constraints: which law follows an unknown contour best, and how fast it can go.
//!
//! An entrant is a law with its hand defaults, or a law with tuned parameters (a `best.toml`
//! that `tune` wrote, [`Entrant::tuned`]). A cell is one entrant on one scenario at one feed:
//! the scenario with `controller.law`, the entrant's parameters and
//! `controller.feed.max_speed_mm_s` replaced (and its comparison run left out), replayed on
//! its own plant and scored by the same metrics as `run`. A law *meets the constraints at a
//! feed* when every scenario's cell completes and keeps within every bound; its *highest feed*
//! is the highest feed of the ladder at which it does (whatever happens at lower ones, which
//! the table shows).

use serde::Serialize;

mod report;

use std::path::Path;

use crate::replay;
use crate::scenario::{LawKind, Scenario, ScenarioError, keys};

pub use report::{table, write};

/// The laws the bench runs, in the order it reports them.
pub const LAWS: [LawKind; 5] = [
    LawKind::Fuzzy,
    LawKind::Constant,
    LawKind::Pi,
    LawKind::Admittance,
    LawKind::Curvature,
];

/// A law as the bench runs it: with its hand defaults or with tuned parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Entrant {
    /// How the report names it: the law's name, or `<law> tuned (<file stem>)`.
    pub label: String,
    /// The law.
    pub law: LawKind,
    /// The scenario keys it sets beside the law (none for the hand defaults). The feed is
    /// the bench's, whatever these say.
    pub changes: Vec<(String, toml::Value)>,
}

impl Entrant {
    /// `law` with its hand defaults.
    pub fn default_of(law: LawKind) -> Self {
        Self {
            label: law.name().to_owned(),
            law,
            changes: Vec::new(),
        }
    }

    /// The tuned law of the scenario fragment `path` (what `tune` writes as `best.toml`):
    /// its `controller.law` and every other key it sets but the feed. Errors name the file
    /// and the key.
    pub fn tuned(path: &Path) -> Result<Self, ScenarioError> {
        let doc: toml::Value = crate::scenario::read_toml(path)?;
        let invalid = |key: &str, message: String| ScenarioError::Invalid {
            path: path.to_owned(),
            key: key.to_owned(),
            message,
        };
        let law: LawKind = keys::get(&doc, "controller.law")
            .cloned()
            .ok_or_else(|| {
                invalid(
                    "controller.law",
                    "a tuned fragment names its law".to_owned(),
                )
            })?
            .try_into()
            .map_err(|e: toml::de::Error| invalid("controller.law", e.message().to_owned()))?;
        let changes = keys::flatten(&doc)
            .into_iter()
            .filter(|(key, _)| key != "controller.law" && key != FEED_KEY)
            .collect();
        let stem = path.file_stem().unwrap_or_default().to_string_lossy();
        Ok(Self {
            label: format!("{} tuned ({stem})", law.name()),
            law,
            changes,
        })
    }
}

/// The key of the feed the bench sets on every cell.
const FEED_KEY: &str = "controller.feed.max_speed_mm_s";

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

/// One entrant on one scenario at one feed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    /// The entrant's label: the law as `controller.law` names it, or `<law> tuned (<file>)`.
    pub law: String,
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

/// One entrant over the whole bench.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LawSummary {
    /// The entrant's label.
    pub law: String,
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
    /// Every cell, entrant by entrant, feed by feed, scenario by scenario.
    pub cells: Vec<Cell>,
    /// Each entrant's highest feed.
    pub laws: Vec<LawSummary>,
}

/// A cell to run: the scenario as changed, or why it cannot be.
struct Planned {
    label: String,
    scenario: String,
    feed_mm_s: f64,
    variant: Result<Scenario, String>,
}

/// `base` with `entrant`'s law and parameters at `feed_mm_s`, its comparison run left out,
/// validated as a scenario.
pub fn variant(base: &Scenario, entrant: &Entrant, feed_mm_s: f64) -> Result<Scenario, String> {
    let mut changes = entrant.changes.clone();
    changes.extend([
        (
            "controller.law".to_owned(),
            toml::Value::String(entrant.law.name().to_owned()),
        ),
        (FEED_KEY.to_owned(), toml::Value::Float(feed_mm_s)),
        (
            "report.compare_laws".to_owned(),
            toml::Value::Boolean(false),
        ),
    ]);
    base.with_changes(&changes).map_err(|e| e.to_string())
}

/// Runs every entrant at every feed on every scenario of `bases` on `workers` threads.
pub fn bench(
    bases: &[Scenario],
    entrants: &[Entrant],
    constraints: Constraints,
    workers: usize,
) -> BenchReport {
    let planned: Vec<Planned> = entrants
        .iter()
        .flat_map(|entrant| {
            FEEDS_MM_S.iter().flat_map(move |&feed_mm_s| {
                bases.iter().map(move |base| Planned {
                    label: entrant.label.clone(),
                    scenario: base.name().to_owned(),
                    feed_mm_s,
                    variant: variant(base, entrant, feed_mm_s),
                })
            })
        })
        .collect();
    let cells = crate::parallel::map(&planned, workers, |p| run_cell(p, &constraints));
    let laws = entrants
        .iter()
        .map(|entrant| {
            let meets_at = |feed: f64| {
                cells
                    .iter()
                    .filter(|c| c.law == entrant.label && c.feed_mm_s == feed)
                    .all(|c| c.meets)
            };
            LawSummary {
                law: entrant.label.clone(),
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
        law: planned.label.clone(),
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
        law: planned.label.clone(),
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
