//! What an identification found, and its files: `fitted.toml` (the identified keys as a
//! scenario fragment), `report.md`, `report.json` and `fit.png` (recorded against fitted
//! force and path along a run).
//!
//! Every key gets its estimate and standard error, or a flag instead of trust: on a bound
//! (the fit wanted to go further), or not identified (the runs leave it flat, or constrain
//! it to no better than a tenth of its bounds). A key not identified keeps the scenario's
//! belief in `fitted.toml` and in the closed loop. The discrepancy is reported before and
//! after, on the training and the held-out runs, and the scenario's own law is run closed
//! loop on the fitted cell beside `score` of each held-out run on it.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::IdentifyError;
use super::discrepancy::{Discrepancy, Weights};
use super::fit::{
    self, Curvature, IDENTIFIABLE_FRACTION, ON_BOUND, Problem, Refined, Replayed, SearchOutcome,
};
use super::noise::NoiseEstimate;
use super::open_loop::SimulatedRow;
use super::recording::Recording;
use super::spec::{IdentificationSpec, Role};
use crate::output;
use crate::replay;
use crate::report::figures::{self, FigureError, Panel, PanelKind};
use crate::report::{Metrics, ReportFilesError, table_number};
use crate::scenario::{Scenario, keys};
use crate::tune::search::Dimension;

/// Everything the fit found, for the report to judge and tell.
pub struct Found<'a> {
    /// The identification file as read.
    pub spec: &'a IdentificationSpec,
    /// Its path.
    pub path: &'a Path,
    /// The cell as believed.
    pub scenario: &'a Scenario,
    /// Each parameter's role.
    pub roles: &'a [Role],
    /// The searched keys and the training runs.
    pub problem: &'a Problem<'a>,
    /// The fitted point (coordinates of the searched keys).
    pub point: &'a [f64],
    /// The global search and the refinement, if any key was searched.
    pub search: Option<&'a (SearchOutcome, Refined)>,
    /// The curvature at the fit.
    pub curvature: Option<&'a Curvature>,
    /// The noise: its parameter's index and estimate.
    pub noise: Option<(usize, NoiseEstimate)>,
    /// The latency the cross-correlation found.
    pub delay: Option<DelayFound>,
    /// The training runs, replayed at the beliefs and at the fit.
    pub training: Judged<'a>,
    /// The held-out runs (perhaps none), replayed at the beliefs and at the fit.
    pub held_out: Judged<'a>,
}

/// Runs, replayed on the cell as believed and on the fitted cell.
pub struct Judged<'a> {
    /// The runs.
    pub runs: &'a [Recording],
    /// Their replays at the scenario's beliefs.
    pub believed: Replayed,
    /// Their replays at the fit.
    pub fitted: Replayed,
}

impl Judged<'_> {
    /// The discrepancy before and after.
    fn before_after(&self) -> BeforeAfter {
        BeforeAfter {
            before: self.believed.discrepancy(),
            after: self.fitted.discrepancy(),
        }
    }
}

/// The latency the cross-correlation found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DelayFound {
    /// The latency, ms.
    pub lag_ms: f64,
    /// The window the search then moved it in, ms.
    pub window_ms: [f64; 2],
    /// Whether the correlation found a peak (otherwise the window starts at the bound).
    pub correlated: bool,
}

/// Why a key's estimate is not to be trusted as it stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Flag {
    /// It ended on a bound (or the latency on its window's edge): the fit wanted further.
    OnBound,
    /// The runs do not identify it: a flat direction of the discrepancy, or a standard error
    /// above a tenth of its bounds' width. The scenario's belief is kept.
    NotIdentifiable,
}

/// One fitted key.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimate {
    /// The scenario key, in its own unit.
    pub key: String,
    /// How it was found.
    pub role: Role,
    /// The scenario's value (its belief), if it sets one.
    pub belief: Option<f64>,
    /// The estimate (reported whatever its flags; used only without `not_identifiable`).
    pub estimate: f64,
    /// Its standard error, in the key's unit (`None`: infinite, a flat direction).
    pub std_error: Option<f64>,
    /// Where the standard error comes from.
    pub uncertainty_from: &'static str,
    /// The bounds searched.
    pub bounds: [f64; 2],
    /// What is wrong with it, if anything.
    pub flags: Vec<Flag>,
}

impl Estimate {
    /// Whether the runs identified it (it may still sit on a bound).
    pub fn identified(&self) -> bool {
        !self.flags.contains(&Flag::NotIdentifiable)
    }
}

/// The discrepancy before (the beliefs) and after (the fit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BeforeAfter {
    /// At the scenario's beliefs.
    pub before: Discrepancy,
    /// At the fit.
    pub after: Discrepancy,
}

/// A closed-loop run's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopFigures {
    /// What ran: the fitted cell's closed loop, or a held-out trace scored.
    pub label: String,
    /// Whether it met its goal.
    pub completed: bool,
    /// Why not.
    pub stop_reason: Option<String>,
    /// Force RMS error over the loop, N.
    pub force_rms_error_n: f64,
    /// Largest force error, N.
    pub force_max_error_n: f64,
    /// Compensated path RMS error away from sharp corners, mm (against the fitted part).
    pub path_away_rms_mm: f64,
    /// Largest path error, mm.
    pub path_max_mm: f64,
    /// Contact losses.
    pub contact_losses: usize,
}

impl LoopFigures {
    fn of(label: String, metrics: &Metrics) -> Self {
        Self {
            label,
            completed: metrics.completed,
            stop_reason: metrics.stop_reason.clone(),
            force_rms_error_n: metrics.force.rms_error_n,
            force_max_error_n: metrics.force.max_abs_error_n,
            path_away_rms_mm: metrics.path.rms_error_away_from_sharp_corners_mm,
            path_max_mm: metrics.path.max_error_mm,
            contact_losses: metrics.contact_loss.count,
        }
    }
}

/// The optimiser's course.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Course {
    /// CMA-ES generations run.
    pub generations: usize,
    /// Why CMA-ES stopped before its budget, if it did.
    pub converged: Option<String>,
    /// Candidates CMA-ES scored.
    pub evaluations: usize,
    /// Its best training discrepancy (without CMA-ES, the start's).
    pub search_discrepancy: f64,
    /// Levenberg–Marquardt iterations that lowered it.
    pub refinements: usize,
    /// The training discrepancy after them.
    pub refined_discrepancy: f64,
    /// The residual variance s² the standard errors were scaled by (at least 1).
    pub residual_variance: Option<f64>,
}

/// What an identification found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IdentifyReport {
    /// The identification's name.
    pub name: String,
    /// The identification file.
    pub file: String,
    /// The cell's scenario.
    pub scenario: String,
    /// The optimiser's seed.
    pub seed: u64,
    /// The training runs.
    pub training: Vec<String>,
    /// The held-out runs.
    pub held_out: Vec<String>,
    /// What each residual was divided by.
    pub weights: Weights,
    /// The latency the cross-correlation found, if it is fitted.
    pub delay: Option<DelayFound>,
    /// The optimiser's course, if any key was searched.
    pub course: Option<Course>,
    /// Each fitted key.
    pub parameters: Vec<Estimate>,
    /// On the training runs.
    pub training_discrepancy: BeforeAfter,
    /// On the held-out runs (none without any).
    pub held_out_discrepancy: Option<BeforeAfter>,
    /// The scenario's law closed loop on the fitted cell.
    pub closed_loop: Option<LoopFigures>,
    /// Why the closed loop could not run, if it could not.
    pub closed_loop_error: Option<String>,
    /// Each held-out run scored on the fitted cell's geometry.
    pub scored: Vec<LoopFigures>,
    /// `fitted.toml`'s text.
    #[serde(skip)]
    pub fragment: String,
}

const CURVATURE: &str =
    "the discrepancy's Gauss–Newton curvature at the fit, scaled by max(1, Σr²/(m − p))";
const LIKELIHOOD: &str = "the noise likelihood's curvature at its peak";

/// Judges what `found` holds: the estimates and their flags, the discrepancies, the closed
/// loop.
pub fn build(found: &Found) -> Result<IdentifyReport, IdentifyError> {
    let parameters = estimates(found);
    let training_discrepancy = found.training.before_after();
    let held_out_discrepancy =
        (!found.held_out.runs.is_empty()).then(|| found.held_out.before_after());
    let changes: Vec<(String, toml::Value)> = parameters
        .iter()
        .filter(|e| e.identified())
        .map(|e| (e.key.clone(), toml::Value::Float(e.estimate)))
        .collect();
    let fitted = found.scenario.with_changes(&changes)?;
    let closed_loop = replay::replay(&fitted, &mut ())
        .map_err(|e| e.to_string())
        .and_then(|runs| {
            runs.first()
                .map(|run| LoopFigures::of(format!("{} closed loop", run.law), &run.metrics))
                .ok_or_else(|| "the scenario ran no law".to_owned())
        });
    let compensation = replay::rig_setting(&fitted).compensation;
    let scored = found
        .held_out
        .runs
        .iter()
        .map(|run| {
            let scored = replay::law_run(
                &fitted,
                run.law.clone(),
                compensation,
                run.record.clone(),
                None,
            );
            LoopFigures::of(format!("{} scored", run.label()), &scored.metrics)
        })
        .collect();
    let mut report = IdentifyReport {
        name: found.spec.name.clone(),
        file: found.path.display().to_string(),
        scenario: found.scenario.path.display().to_string(),
        seed: found.spec.seed,
        training: found.training.runs.iter().map(Recording::label).collect(),
        held_out: found.held_out.runs.iter().map(Recording::label).collect(),
        weights: found.problem.weights,
        delay: found.delay,
        course: found.search.map(|(search, refined)| Course {
            generations: search.generations.len(),
            converged: search.converged.clone(),
            evaluations: search.evaluations,
            search_discrepancy: search.cost,
            refinements: refined.accepted,
            refined_discrepancy: refined.cost,
            residual_variance: found.curvature.map(|c| c.scale),
        }),
        parameters,
        training_discrepancy,
        held_out_discrepancy,
        closed_loop_error: closed_loop.as_ref().err().cloned(),
        closed_loop: closed_loop.ok(),
        scored,
        fragment: String::new(),
    };
    report.fragment = fragment(found, &report, &fitted);
    Ok(report)
}

/// Each parameter's estimate, standard error and flags, in the file's order.
fn estimates(found: &Found) -> Vec<Estimate> {
    let mut searched = 0;
    found
        .spec
        .parameters
        .iter()
        .zip(found.roles)
        .enumerate()
        .map(|(i, (parameter, role))| {
            let bounds = Dimension::of(parameter);
            let belief = fit::belief(found.scenario, &parameter.key);
            let (estimate, std_error, uncertainty_from, at_edge) = match role {
                Role::Noise => {
                    let noise = found.noise.filter(|(index, _)| *index == i).map(|(_, n)| n);
                    let (sigma, se) =
                        noise.map_or((f64::NAN, f64::INFINITY), |n| (n.sigma_n, n.std_error_n));
                    (sigma, se, LIKELIHOOD, false)
                }
                Role::Searched | Role::Delay => {
                    let k = searched;
                    searched += 1;
                    let key = &found.problem.keys[k];
                    let u = found.point[k];
                    let se_u = found.curvature.map_or(f64::INFINITY, |c| c.std_error[k]);
                    let at_window_edge =
                        *role == Role::Delay && !(ON_BOUND..=1.0 - ON_BOUND).contains(&u);
                    (
                        key.window.value(u),
                        se_u * key.window.slope(u),
                        CURVATURE,
                        at_window_edge,
                    )
                }
            };
            let mut flags = Vec::new();
            let u = bounds.coordinate(estimate);
            if at_edge || !(ON_BOUND..=1.0 - ON_BOUND).contains(&u) {
                flags.push(Flag::OnBound);
            }
            let fraction = std_error / bounds.slope(u.clamp(0.0, 1.0)).abs();
            if !(fraction.is_finite() && fraction <= IDENTIFIABLE_FRACTION) {
                flags.push(Flag::NotIdentifiable);
            }
            Estimate {
                key: parameter.key.clone(),
                role: *role,
                belief,
                estimate,
                std_error: std_error.is_finite().then_some(std_error),
                uncertainty_from,
                bounds: parameter.bounds,
                flags,
            }
        })
        .collect()
}

/// `fitted.toml`: the identified keys as the fitted scenario holds them (whole arrays), and
/// a comment for each key flagged.
fn fragment(found: &Found, report: &IdentifyReport, fitted: &Scenario) -> String {
    let doc = keys::excerpt(
        &fitted.document(),
        report
            .parameters
            .iter()
            .filter(|e| e.identified())
            .map(|e| e.key.as_str()),
    );
    let mut notes = String::new();
    for estimate in &report.parameters {
        if estimate.flags.contains(&Flag::NotIdentifiable) {
            notes.push_str(&format!(
                "# {}: not identified by these traces; the scenario's belief is kept.\n",
                estimate.key
            ));
        } else if estimate.flags.contains(&Flag::OnBound) {
            notes.push_str(&format!(
                "# {}: on its bound {:?}; widen the bounds and identify again.\n",
                estimate.key, estimate.bounds
            ));
        }
    }
    let held = report.held_out_discrepancy.map_or_else(
        || "no held-out runs".to_owned(),
        |d| {
            format!(
                "held-out discrepancy {:.4} at the beliefs, {:.4} fitted",
                d.before.total, d.after.total
            )
        },
    );
    format!(
        "# Fitted by `scorbot-sim identify {}` (seed {}) to {} training run(s); {held}.\n\
         # The cell's keys as identified: paste into the scenario of the cell.\n{notes}{}",
        found.path.display(),
        found.spec.seed,
        found.training.runs.len(),
        toml::to_string(&doc)
            .map_or_else(|_| String::new(), |text| format!("{}\n", text.trim_end()))
    )
}

/// Writes `fitted.toml`, `report.json`, `report.md` and `fit.png` into `out`, each whole;
/// returns the files written.
pub fn write(
    out: &Path,
    report: &IdentifyReport,
    found: &Found,
) -> Result<Vec<PathBuf>, IdentifyError> {
    let mut files = Vec::new();
    let fitted = out.join("fitted.toml");
    output::write_atomically(&fitted, |f| f.write_all(report.fragment.as_bytes()))?;
    files.push(fitted);
    let json = out.join("report.json");
    output::write_json(&json, report)?;
    files.push(json);
    let markdown = out.join("report.md");
    let text = table(report);
    output::write_atomically(&markdown, |f| f.write_all(text.as_bytes()))?;
    files.push(markdown);
    let plot = out.join("fit.png");
    figure(&plot, found).map_err(ReportFilesError::Figure)?;
    files.push(plot);
    Ok(files)
}

/// Seconds of the run the first panel shows from just before the first contact: the
/// approach's last periods, the impact and the settling onto the set point.
const CONTACT_WINDOW_S: (f64, f64) = (0.2, 1.5);

/// `fit.png`, along the first held-out run (else the first training run): the in-plane force
/// through the first contact recorded, replayed at the beliefs and replayed fitted; what each
/// replay leaves of the force and of the tool-centre position along the whole run; and the
/// tool-centre path recorded and fitted.
fn figure(path: &Path, found: &Found) -> Result<(), FigureError> {
    let shown = if found.held_out.runs.is_empty() {
        &found.training
    } else {
        &found.held_out
    };
    // Every trace holds a run, and the identification at least one training trace.
    let run = &shown.runs[0];
    let (believed, fitted) = (&shown.believed.simulated[0], &shown.fitted.simulated[0]);
    let rows = run.rows();
    let in_plane = |force: &nalgebra::Vector3<f64>| force.xy().norm();
    let along = |value: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
        rows.iter()
            .enumerate()
            .map(|(k, row)| (row.time_s, value(k)))
            .collect()
    };
    let contact_s = rows
        .iter()
        .find(|row| in_plane(&row.force_t) >= found.problem.weights.contact_threshold_n)
        .map_or(0.0, |row| row.time_s);
    let window = |series: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
        series
            .into_iter()
            .filter(|(t, _)| {
                (contact_s - CONTACT_WINDOW_S.0..=contact_s + CONTACT_WINDOW_S.1).contains(t)
            })
            .collect()
    };
    let force_left = |replay: &[SimulatedRow]| {
        along(&|k| in_plane(&rows[k].force_t) - in_plane(&replay[k].force_t))
    };
    let position_left = |replay: &[SimulatedRow]| {
        along(&|k| (rows[k].tool_centre_t - replay[k].tool_centre_t).norm() * 1e6)
    };
    let path_mm = |points: &mut dyn Iterator<Item = nalgebra::Point3<f64>>| -> Vec<(f64, f64)> {
        points.map(|p| (p.x * 1e3, p.y * 1e3)).collect()
    };
    let lines = |series: Vec<(String, Vec<(f64, f64)>)>, y_desc: &str| PanelKind::Lines {
        series,
        y_desc: y_desc.to_owned(),
    };
    let panels = [
        Panel {
            title: "In-plane force through the first contact".to_owned(),
            x_desc: "time, s".to_owned(),
            kind: lines(
                vec![
                    (
                        "recorded".to_owned(),
                        window(along(&|k| in_plane(&rows[k].force_t))),
                    ),
                    (
                        "replayed at the beliefs".to_owned(),
                        window(along(&|k| in_plane(&believed[k].force_t))),
                    ),
                    (
                        "replayed fitted".to_owned(),
                        window(along(&|k| in_plane(&fitted[k].force_t))),
                    ),
                ],
                "|F| in plane, N",
            ),
            threshold: None,
        },
        Panel {
            title: "What each replay leaves of the force: recorded − replayed".to_owned(),
            x_desc: "time, s".to_owned(),
            kind: lines(
                vec![
                    ("at the beliefs".to_owned(), force_left(believed)),
                    ("fitted".to_owned(), force_left(fitted)),
                ],
                "Δ|F| in plane, N",
            ),
            threshold: None,
        },
        Panel {
            title: "What each replay leaves of the tool centre: |recorded − replayed|".to_owned(),
            x_desc: "time, s".to_owned(),
            kind: lines(
                vec![
                    ("at the beliefs".to_owned(), position_left(believed)),
                    ("fitted".to_owned(), position_left(fitted)),
                ],
                "distance, µm",
            ),
            threshold: None,
        },
        Panel {
            title: "Tool-centre path, task frame".to_owned(),
            x_desc: "x, mm".to_owned(),
            kind: lines(
                vec![
                    (
                        "recorded".to_owned(),
                        path_mm(&mut rows.iter().map(|r| r.tool_centre_t)),
                    ),
                    (
                        "replayed fitted".to_owned(),
                        path_mm(&mut fitted.iter().map(|r| r.tool_centre_t)),
                    ),
                ],
                "y, mm",
            ),
            threshold: None,
        },
    ];
    figures::panels(
        path,
        &format!(
            "Identification {}: {} recorded against replayed",
            found.spec.name,
            short_label(run)
        ),
        &panels,
    )
}

/// `run`'s file by its last two path components, and its law.
fn short_label(run: &Recording) -> String {
    let parts: Vec<_> = run.file.components().rev().take(2).collect();
    let file: PathBuf = parts.into_iter().rev().collect();
    format!("{} ({})", file.display(), run.law)
}

/// The report as Markdown.
pub fn table(report: &IdentifyReport) -> String {
    let mut out = format!(
        "identification {} of {} (seed {}) from {} training and {} held-out run(s)\n\n",
        report.name,
        report.scenario,
        report.seed,
        report.training.len(),
        report.held_out.len()
    );
    if let Some(delay) = &report.delay {
        out.push_str(&format!(
            "command latency by cross-correlation: {:.2} ms{}; searched within [{:.2}, {:.2}] ms\n\n",
            delay.lag_ms,
            if delay.correlated { "" } else { " (no motion to correlate: the bound)" },
            delay.window_ms[0],
            delay.window_ms[1]
        ));
    }
    if let Some(course) = &report.course {
        let search = if course.evaluations == 0 {
            format!(
                "no CMA-ES (generations = 0): discrepancy {:.6} at the start",
                course.search_discrepancy
            )
        } else {
            format!(
                "CMA-ES: {} generations, {} candidates{}, best discrepancy {:.6}",
                course.generations,
                course.evaluations,
                course
                    .converged
                    .as_ref()
                    .map_or_else(String::new, |r| format!(" (converged: {r})")),
                course.search_discrepancy
            )
        };
        out.push_str(&format!(
            "{search}; Levenberg–Marquardt: {} steps, {:.6}\n\n",
            course.refinements, course.refined_discrepancy
        ));
    }
    out.push_str(
        "| key | belief | estimate | std error | bounds | flags |\n|---|---:|---:|---:|---|---|\n",
    );
    for e in &report.parameters {
        let flags: Vec<&str> = e
            .flags
            .iter()
            .map(|f| match f {
                Flag::OnBound => "on its bound",
                Flag::NotIdentifiable => "NOT IDENTIFIED (belief kept)",
            })
            .collect();
        out.push_str(&format!(
            "| {} | {} | {} | {} | [{}, {}] | {} |\n",
            e.key,
            e.belief
                .map_or_else(|| "-".to_owned(), |b| format!("{b:.6}")),
            table_number(e.estimate, 6),
            e.std_error
                .map_or_else(|| "flat".to_owned(), |s| format!("{s:.2e}")),
            e.bounds[0],
            e.bounds[1],
            flags.join(", ")
        ));
    }
    let scale = report
        .course
        .as_ref()
        .and_then(|c| c.residual_variance)
        .map_or_else(String::new, |s| format!(" (here {s:.4})"));
    out.push_str(&format!(
        "\nstandard errors: {CURVATURE}{scale} (searched keys); {LIKELIHOOD} (the force noise)\n\n"
    ));
    out.push_str(&format!(
        "discrepancy: the mean squared residual, each residual over its σ (force {:.4} N, \
         position {:.1} µm, first contact {:.1} ms)\n\n",
        report.weights.force_n,
        report.weights.position_m * 1e6,
        report.weights.onset_s * 1e3
    ));
    out.push_str(
        "| runs | at | total | force | position | first contact |\n|---|---|---:|---:|---:|---:|\n",
    );
    let mut row = |runs: &str, at: &str, d: &Discrepancy| {
        out.push_str(&format!(
            "| {runs} | {at} | {:.4} | {:.4} | {:.4} | {:.4} |\n",
            d.total, d.force, d.position, d.onset
        ));
    };
    row("training", "beliefs", &report.training_discrepancy.before);
    row("training", "fitted", &report.training_discrepancy.after);
    if let Some(held) = &report.held_out_discrepancy {
        row("held out", "beliefs", &held.before);
        row("held out", "fitted", &held.after);
    }
    out.push_str("\n| closed loop on the fitted cell | completed | force RMS, N | force max, N | path RMS away, mm | path max, mm | contact losses |\n|---|---|---:|---:|---:|---:|---:|\n");
    let loops = report.closed_loop.iter().chain(&report.scored);
    for figures in loops {
        out.push_str(&format!(
            "| {} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {} |\n",
            figures.label,
            if figures.completed { "yes" } else { "no" },
            figures.force_rms_error_n,
            figures.force_max_error_n,
            figures.path_away_rms_mm,
            figures.path_max_mm,
            figures.contact_losses
        ));
    }
    if let Some(reason) = &report.closed_loop_error {
        out.push_str(&format!(
            "\nthe closed loop on the fitted cell could not run: {reason}\n"
        ));
    }
    out
}
