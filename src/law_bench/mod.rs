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

/// The command delays the delay axis ([`delay_axis`]) climbs, ms: 0 to 100 in steps of 5.
pub const DELAYS_MS: [f64; 21] = [
    0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0, 65.0, 70.0, 75.0,
    80.0, 85.0, 90.0, 95.0, 100.0,
];

/// The feed of the delay axis and of the preset arm's cells, mm/s: the paper's.
pub const DELAY_FEED_MM_S: f64 = 10.0;

/// The arm the delay axis also runs every entrant on: the paper's.
pub const PRESET_ARM: crate::scenario::DrivePreset = crate::scenario::DrivePreset::ScorbotEr7Pc;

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

impl Constraints {
    /// Whether `cell` completed and kept every bound but the path's: the force and the
    /// contact, what the law itself holds.
    pub fn force_met(&self, cell: &Cell) -> bool {
        cell.completed
            && cell.force_rms_error_n <= self.max_force_rms_n
            && cell.force_max_abs_error_n <= self.max_abs_error_n
            && cell.contact_losses <= self.max_contact_losses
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

/// One rung of the delay axis: every entrant still meeting the constraints, on every
/// scenario, with commands `delay_ms` late.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DelayRung {
    /// The command delay, ms (`drive.command_delay_ms`).
    pub delay_ms: f64,
    /// The cells of the rung.
    pub cells: Vec<Cell>,
}

/// An entrant on the delay axis and on the preset arm.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DelaySummary {
    /// The entrant's label.
    pub law: String,
    /// The largest delay up to which it meets the constraints at every rung, ms (`None`:
    /// not even without delay).
    pub margin_ms: Option<f64>,
    /// The first delay at which it does not, ms (`None`: it meets them up to the top rung).
    pub fails_at_ms: Option<f64>,
    /// Whether it meets the constraints on the preset arm, on every scenario.
    pub meets_on_preset: bool,
    /// Whether it meets every constraint but the path's on the preset arm, on every
    /// scenario: the path rebuilt from motor encoders errs by the arm's give, whatever the
    /// law does.
    pub meets_force_on_preset: bool,
    /// Its worst force RMS error on the preset arm, N.
    pub preset_force_rms_n: f64,
    /// Its worst path error away from sharp corners on the preset arm, mm.
    pub preset_path_away_max_mm: f64,
}

/// What the delay axis found (`bench-laws --delays`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DelayReport {
    /// The feed of every cell, mm/s.
    pub feed_mm_s: f64,
    /// The rungs run, from no delay up: each holds the entrants that had met the
    /// constraints at every rung below.
    pub rungs: Vec<DelayRung>,
    /// The preset arm, by its `drive.preset` name.
    pub preset: String,
    /// Every entrant on the preset arm.
    pub preset_cells: Vec<Cell>,
    /// Each entrant's margin and its preset results.
    pub laws: Vec<DelaySummary>,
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
    /// The delay axis and the preset arm, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delay: Option<DelayReport>,
}

/// A cell to run: the scenario as changed, or why it cannot be.
struct Planned {
    label: String,
    scenario: String,
    feed_mm_s: f64,
    variant: Result<Scenario, String>,
}

impl Planned {
    /// `entrant` at `feed_mm_s` on each of `bases`, with `arm`'s keys set too.
    fn cells<'a>(
        entrant: &'a Entrant,
        bases: &'a [Scenario],
        feed_mm_s: f64,
        arm: &'a [(String, toml::Value)],
    ) -> impl Iterator<Item = Self> + 'a {
        bases.iter().map(move |base| Self {
            label: entrant.label.clone(),
            scenario: base.name().to_owned(),
            feed_mm_s,
            variant: variant_with(base, entrant, feed_mm_s, arm),
        })
    }
}

/// `base` with `entrant`'s law and parameters at `feed_mm_s`, its comparison run left out,
/// validated as a scenario.
pub fn variant(base: &Scenario, entrant: &Entrant, feed_mm_s: f64) -> Result<Scenario, String> {
    variant_with(base, entrant, feed_mm_s, &[])
}

/// [`variant`] with `arm`'s keys set too (the `[drive]` of a delay rung or of the preset).
fn variant_with(
    base: &Scenario,
    entrant: &Entrant,
    feed_mm_s: f64,
    arm: &[(String, toml::Value)],
) -> Result<Scenario, String> {
    let mut changes = entrant.changes.clone();
    changes.extend_from_slice(arm);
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
            FEEDS_MM_S
                .iter()
                .flat_map(move |&feed_mm_s| Planned::cells(entrant, bases, feed_mm_s, &[]))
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
        delay: None,
    }
}

/// Every entrant at [`DELAY_FEED_MM_S`] on every scenario of `bases`, its commands delayed
/// by each of [`DELAYS_MS`] in turn until it fails the constraints (a rung runs the entrants
/// that met them at every rung below, on `workers` threads), then on the [`PRESET_ARM`].
pub fn delay_axis(
    bases: &[Scenario],
    entrants: &[Entrant],
    constraints: Constraints,
    workers: usize,
) -> DelayReport {
    let arm_cells = |indices: &[usize], arm: &[(String, toml::Value)]| {
        let planned: Vec<Planned> = indices
            .iter()
            .flat_map(|&e| Planned::cells(&entrants[e], bases, DELAY_FEED_MM_S, arm))
            .collect();
        crate::parallel::map(&planned, workers, |p| run_cell(p, &constraints))
    };
    let meets =
        |cells: &[Cell], label: &str| cells.iter().filter(|c| c.law == label).all(|c| c.meets);
    let mut alive: Vec<usize> = (0..entrants.len()).collect();
    let mut margin_ms = vec![None; entrants.len()];
    let mut fails_at_ms = vec![None; entrants.len()];
    let mut rungs = Vec::new();
    for delay_ms in DELAYS_MS {
        if alive.is_empty() {
            break;
        }
        let arm = [(
            "drive.command_delay_ms".to_owned(),
            toml::Value::Float(delay_ms),
        )];
        let cells = arm_cells(&alive, &arm);
        for &e in &alive {
            if meets(&cells, &entrants[e].label) {
                margin_ms[e] = Some(delay_ms);
            } else {
                fails_at_ms[e] = Some(delay_ms);
            }
        }
        alive.retain(|&e| fails_at_ms[e].is_none());
        rungs.push(DelayRung { delay_ms, cells });
    }
    let everyone: Vec<usize> = (0..entrants.len()).collect();
    let preset = [(
        "drive.preset".to_owned(),
        toml::Value::String(PRESET_ARM.key().to_owned()),
    )];
    let preset_cells = arm_cells(&everyone, &preset);
    let worst = |label: &str, metric: fn(&Cell) -> f64| {
        worst_of(preset_cells.iter().filter(|c| c.law == label).map(metric))
    };
    let laws = entrants
        .iter()
        .enumerate()
        .map(|(e, entrant)| DelaySummary {
            law: entrant.label.clone(),
            margin_ms: margin_ms[e],
            fails_at_ms: fails_at_ms[e],
            meets_on_preset: meets(&preset_cells, &entrant.label),
            meets_force_on_preset: preset_cells
                .iter()
                .filter(|c| c.law == entrant.label)
                .all(|c| constraints.force_met(c)),
            preset_force_rms_n: worst(&entrant.label, |c| c.force_rms_error_n),
            preset_path_away_max_mm: worst(&entrant.label, |c| c.path_away_max_mm),
        })
        .collect();
    DelayReport {
        feed_mm_s: DELAY_FEED_MM_S,
        rungs,
        preset: PRESET_ARM.key().to_owned(),
        preset_cells,
        laws,
    }
}

/// The largest of `values`, or NaN when one has no figure (its cell could not run): a law
/// must not look better for a scenario it left out.
fn worst_of(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(f64::NEG_INFINITY, |worst, value| {
        if worst.is_nan() || value.is_nan() {
            f64::NAN
        } else {
            worst.max(value)
        }
    })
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
    cell.meets =
        constraints.force_met(&cell) && cell.path_away_max_mm <= constraints.max_path_away_mm;
    cell
}
