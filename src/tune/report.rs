//! What a tuning found: the best candidate judged against the hand defaults on the training
//! scenarios and on the held-out ones (a sweep of its own, `judged/`), and the files
//! `best.toml` (the tuned parameters as a scenario fragment), `report.md`, `report.json` and
//! `convergence.png`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::generation::{self, GenerationError, GenerationRecord, Score, best_of};
use super::spec::TuningSpec;
use super::training::TrainingSet;
use crate::output;
use crate::report::figures::{self, Panel, PanelKind};
use crate::report::{ReportFilesError, table_number};
use crate::scenario::{Scenario, keys};
use crate::sweep::{SweepDir, VariantMetrics, VariantResult};

/// The judging sweep as planned: which variant is which.
#[derive(Debug, Clone)]
pub struct Judged {
    /// The sweep (`judged/`).
    pub sweep: SweepDir,
    /// One row per scenario, training first.
    pub rows: Vec<JudgedPlan>,
    /// The best candidate: its generation and index, or `None` when no candidate made a
    /// valid scenario.
    pub best: Option<(usize, usize)>,
}

/// One scenario's pair of judged variants.
#[derive(Debug, Clone)]
pub struct JudgedPlan {
    /// The scenario's name.
    pub scenario: String,
    /// Whether it is a training scenario (else held out).
    pub training: bool,
    /// The variant with the hand defaults.
    pub default: usize,
    /// The variant with the tuned parameters, if there is a valid best candidate.
    pub tuned: Option<usize>,
}

/// The best candidate of the whole history, by generation and index (`None` when the best
/// made no valid scenario: every candidate was invalid).
fn best(history: &[GenerationRecord]) -> Option<(usize, usize)> {
    let scores: Vec<(usize, usize, &Score)> = history
        .iter()
        .flat_map(|r| {
            r.scores
                .iter()
                .enumerate()
                .map(move |(c, s)| (r.generation, c, s))
        })
        .collect();
    let (g, c, _) = scores.get(best_of(scores.iter().map(|(_, _, s)| *s)))?;
    history[*g].candidates[*c]
        .invalid
        .is_none()
        .then_some((*g, *c))
}

/// Plans (or reopens) `judged/`: each training and held-out scenario with the hand defaults
/// and with the best candidate's parameters.
pub fn plan_judged(
    spec: &TuningSpec,
    training: &TrainingSet,
    held_out: &[Scenario],
    history: &[GenerationRecord],
    out: &Path,
    exe: &Path,
) -> Result<Judged, GenerationError> {
    let best = best(history);
    let values = best.map(|(g, c)| history[g].candidates[c].values.clone());
    let dir = out.join("judged");
    let name = format!("{}_judged", spec.name);
    let mut variants = Vec::new();
    let mut rows = Vec::new();
    let sets = training
        .scenarios
        .iter()
        .map(|s| (s, true))
        .chain(held_out.iter().map(|s| (s, false)));
    for (scenario, is_training) in sets {
        let mut add = |values: &BTreeMap<String, f64>, what: &str| {
            let description = format!(
                "tuning {}: {} with the {what} parameters",
                spec.name,
                scenario.name()
            );
            let variant =
                generation::variant(scenario, values, variants.len(), &name, &description)
                    .map_err(GenerationError::from)?;
            let index = variant.index;
            variants.push(variant);
            Ok::<usize, GenerationError>(index)
        };
        let default = add(&BTreeMap::new(), "hand-default")?;
        let tuned = values.as_ref().map(|v| add(v, "tuned")).transpose()?;
        rows.push(JudgedPlan {
            scenario: scenario.name().to_owned(),
            training: is_training,
            default,
            tuned,
        });
    }
    let sweep = generation::sweep_spec(spec, training, name, variants.len());
    let sweep = generation::plan_or_open(&sweep, &variants, &dir, exe)?;
    Ok(Judged { sweep, rows, best })
}

/// One run of the judging: whether it kept the constraints and its figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JudgedRun {
    /// Whether it kept every constraint.
    pub pass: bool,
    /// The constraints it broke.
    pub failures: Vec<String>,
    /// Its figures (absent when the run could not be made).
    pub metrics: Option<VariantMetrics>,
}

/// One scenario judged with the hand defaults and with the tuned parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JudgedRow {
    /// The scenario's name.
    pub scenario: String,
    /// `training` or `held_out`.
    pub set: &'static str,
    /// With the hand defaults.
    pub default: Option<JudgedRun>,
    /// With the tuned parameters.
    pub tuned: Option<JudgedRun>,
}

/// One generation in short.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GenerationSummary {
    /// Its number.
    pub generation: usize,
    /// Its candidates.
    pub candidates: usize,
    /// How many kept every constraint on every training scenario.
    pub feasible: usize,
    /// Its best merit (the objective if feasible; see [`Score::merit`]).
    pub best_merit: f64,
    /// Its best feasible objective, if it had a feasible candidate.
    pub best_feasible_objective: Option<f64>,
}

/// The tuned parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Best {
    /// Its generation.
    pub generation: usize,
    /// Its index in the generation.
    pub candidate: usize,
    /// Its parameter values, by key, in the keys' units.
    pub values: BTreeMap<String, f64>,
    /// Its score on the training set.
    pub score: Score,
}

/// Everything a tuning found (`report.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TuneReport {
    /// The tuning's name.
    pub name: String,
    /// The tuning file.
    pub tuning_file: PathBuf,
    /// The law tuned.
    pub law: &'static str,
    /// The optimiser's seed.
    pub seed: u64,
    /// The objective: its figure and how the training scenarios combine.
    pub objective: String,
    /// The generations run.
    pub generations: Vec<GenerationSummary>,
    /// Why the search stopped before its last generation, if it converged.
    pub converged: Option<String>,
    /// Runs made in the search (candidates × training scenarios).
    pub runs: usize,
    /// The best candidate (`None` when no candidate made a valid scenario).
    pub best: Option<Best>,
    /// The training and held-out scenarios, each judged both ways.
    pub judged: Vec<JudgedRow>,
    /// `best.toml`'s text (`None` without a best candidate).
    #[serde(skip)]
    pub fragment: Option<String>,
}

/// The report from the history and the judging's results.
pub fn build(
    spec: &TuningSpec,
    path: &Path,
    history: &[GenerationRecord],
    converged: Option<String>,
    judged: &Judged,
    results: &BTreeMap<usize, VariantResult>,
) -> TuneReport {
    let run = |index: usize| {
        results.get(&index).map(|r| JudgedRun {
            pass: r.pass,
            failures: r
                .failures
                .iter()
                .cloned()
                .chain(r.error.iter().cloned())
                .collect(),
            metrics: r.metrics.clone(),
        })
    };
    let best = judged.best.map(|(g, c)| Best {
        generation: g,
        candidate: c,
        values: history[g].candidates[c].values.clone(),
        score: history[g].scores[c].clone(),
    });
    TuneReport {
        name: spec.name.clone(),
        tuning_file: path.to_owned(),
        law: spec.law.name(),
        seed: spec.seed,
        objective: format!(
            "{} of {} over the training scenarios",
            match spec.objective.over {
                super::spec::Aggregate::Mean => "mean",
                super::spec::Aggregate::Max => "max",
            },
            spec.objective.minimise
        ),
        generations: history
            .iter()
            .map(|r| GenerationSummary {
                generation: r.generation,
                candidates: r.candidates.len(),
                feasible: r.scores.iter().filter(|s| s.feasible).count(),
                best_merit: r.scores[r.best()].merit,
                best_feasible_objective: r
                    .scores
                    .iter()
                    .filter(|s| s.feasible)
                    .filter_map(|s| s.objective)
                    .reduce(f64::min),
            })
            .collect(),
        converged,
        runs: history
            .iter()
            .flat_map(|r| &r.candidates)
            .map(|c| c.variants.len())
            .sum(),
        fragment: best.as_ref().and_then(|best| {
            let tuned = judged.rows.first()?.tuned?;
            let doc = toml::Value::try_from(&judged.sweep.variants.get(tuned)?.scenario).ok()?;
            Some(fragment(spec, path, best, &doc))
        }),
        best,
        judged: judged
            .rows
            .iter()
            .map(|row| JudgedRow {
                scenario: row.scenario.clone(),
                set: if row.training { "training" } else { "held_out" },
                default: run(row.default),
                tuned: row.tuned.and_then(run),
            })
            .collect(),
    }
}

/// Writes `best.toml`, `report.json`, `report.md` and `convergence.png` into `out`, each
/// whole; returns the files written.
pub fn write(out: &Path, report: &TuneReport) -> Result<Vec<PathBuf>, ReportFilesError> {
    let mut files = Vec::new();
    if let Some(text) = &report.fragment {
        let file = out.join("best.toml");
        output::write_atomically(&file, |f| f.write_all(text.as_bytes()))?;
        files.push(file);
    }
    let json = out.join("report.json");
    output::write_json(&json, report)?;
    files.push(json);
    let markdown = out.join("report.md");
    let text = table(report);
    output::write_atomically(&markdown, |f| f.write_all(text.as_bytes()))?;
    files.push(markdown);
    let plot = out.join("convergence.png");
    convergence(&plot, report)?;
    files.push(plot);
    Ok(files)
}

/// The tuned parameters as a scenario fragment: the law, the operating point it was tuned
/// for (the tuning's `[set]`) and the parameters, each read from the tuned scenario `tuned`
/// (a key into an array, a fuzzy set's breakpoint say, brings its whole array), to paste
/// into a scenario.
fn fragment(spec: &TuningSpec, path: &Path, best: &Best, tuned: &toml::Value) -> String {
    let keys_written = std::iter::once("controller.law")
        .chain(spec.set.keys().map(String::as_str))
        .chain(best.values.keys().map(String::as_str));
    let doc = keys::excerpt(tuned, keys_written);
    let feasible = if best.score.feasible {
        "kept every constraint on every training scenario"
    } else {
        "did NOT keep the constraints on the training scenarios (see report.md)"
    };
    format!(
        "# Tuned by `scorbot-sim tune {}` (seed {}): generation {}, candidate {}; it {feasible}.\n\
         # The law, the operating point it was tuned for and its parameters: paste into a scenario.\n\
         {}",
        path.display(),
        spec.seed,
        best.generation,
        best.candidate,
        toml::to_string(&doc)
            .map_or_else(|_| String::new(), |text| format!("{}\n", text.trim_end()))
    )
}

/// The report as Markdown: the best parameters, each scenario judged both ways, and the
/// generations.
pub fn table(report: &TuneReport) -> String {
    let mut out = format!(
        "tuning {} of the {} law (seed {}): minimise the {}; {} generations, {} runs{}\n\n",
        report.name,
        report.law,
        report.seed,
        report.objective,
        report.generations.len(),
        report.runs,
        report
            .converged
            .as_ref()
            .map_or(String::new(), |r| format!(", converged ({r})"))
    );
    match &report.best {
        Some(best) => {
            out.push_str(&format!(
                "best: generation {}, candidate {}, merit {:.6}, {}\n\n| parameter | value |\n|---|---|\n",
                best.generation,
                best.candidate,
                best.score.merit,
                if best.score.feasible {
                    "feasible on every training scenario"
                } else {
                    "NOT feasible on the training scenarios"
                }
            ));
            for (key, value) in &best.values {
                out.push_str(&format!("| {key} | {value:.6} |\n"));
            }
        }
        None => out.push_str("no candidate made a valid scenario\n"),
    }
    out.push_str(
        "\n| scenario | set | parameters | meets | loop time s | force RMS N | max abs error N | path away max mm | contact losses |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for row in &report.judged {
        for (what, run) in [("default", &row.default), ("tuned", &row.tuned)] {
            let Some(run) = run else { continue };
            let m = run.metrics.as_ref();
            out.push_str(&format!(
                "| {} | {} | {what} | {} | {} | {} | {} | {} | {} |\n",
                row.scenario,
                row.set,
                if run.pass { "yes" } else { "no" },
                table_number(m.map_or(f64::NAN, |m| m.sim_time_s), 2),
                table_number(m.map_or(f64::NAN, |m| m.force_rms_error_n), 4),
                table_number(m.map_or(f64::NAN, |m| m.force_max_error_n), 3),
                table_number(m.map_or(f64::NAN, |m| m.path_away_max_mm), 4),
                m.map_or("-".to_owned(), |m| m.contact_losses.to_string()),
            ));
        }
    }
    out.push_str("\n| generation | candidates | feasible | best merit | best feasible objective |\n|---|---|---|---|---|\n");
    for g in &report.generations {
        out.push_str(&format!(
            "| {} | {} | {} | {:.6} | {} |\n",
            g.generation,
            g.candidates,
            g.feasible,
            g.best_merit,
            table_number(g.best_feasible_objective.unwrap_or(f64::NAN), 6)
        ));
    }
    out
}

/// `convergence.png`: the best feasible objective so far and each generation's, and how many
/// candidates were feasible, against the generation.
fn convergence(path: &Path, report: &TuneReport) -> Result<(), ReportFilesError> {
    let mut so_far = f64::INFINITY;
    let mut best_so_far = Vec::new();
    let mut generation_best = Vec::new();
    let mut feasible = Vec::new();
    for g in &report.generations {
        let x = g.generation as f64;
        if let Some(value) = g.best_feasible_objective {
            so_far = so_far.min(value);
            generation_best.push((x, value));
        }
        if so_far.is_finite() {
            best_so_far.push((x, so_far));
        }
        feasible.push((x, g.feasible as f64 / g.candidates.max(1) as f64));
    }
    figures::panels(
        path,
        &format!("tuning {}: the {} law", report.name, report.law),
        &[
            Panel {
                title: format!("objective: {}", report.objective),
                x_desc: "generation".to_owned(),
                kind: PanelKind::Lines {
                    series: vec![
                        ("best feasible so far".to_owned(), best_so_far),
                        ("generation's best feasible".to_owned(), generation_best),
                    ],
                    y_desc: "objective".to_owned(),
                },
                threshold: None,
            },
            Panel {
                title: "candidates keeping every constraint".to_owned(),
                x_desc: "generation".to_owned(),
                kind: PanelKind::Lines {
                    series: vec![("feasible fraction".to_owned(), feasible)],
                    y_desc: "fraction of the generation".to_owned(),
                },
                threshold: None,
            },
        ],
    )?;
    Ok(())
}
