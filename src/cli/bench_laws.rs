//! `scorbot-sim bench-laws`: every normal law on a set of scenarios at a ladder of feeds, judged against
//! one set of constraints: which law follows an unknown contour best, and how fast it can go.
//!
//! A cell is one law on one scenario at one feed: the scenario with `controller.law` and
//! `controller.feed.max_speed_mm_s` replaced (and its comparison run left out), replayed on
//! its own plant and scored by the same metrics as `run`. A law *meets the constraints at a
//! feed* when every scenario's cell completes and keeps within every bound; its *highest feed*
//! is the highest feed of the ladder at which it does (whatever happens at lower ones, which
//! the table shows).

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::stdout::outln;
use crate::output::{self, OutputError};
use crate::replay;
use crate::report::figures::{self, FigureError, Panel, PanelKind, Threshold};
use crate::scenario::{LawKind, Scenario};

/// The laws the bench runs, in the order it reports them.
pub const LAWS: [LawKind; 4] = [
    LawKind::Fuzzy,
    LawKind::Constant,
    LawKind::Pi,
    LawKind::Admittance,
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
    let cells = super::parallel::map(&planned, workers, |p| run_cell(p, &constraints));
    let laws = LAWS
        .iter()
        .map(|&law| {
            let name = law_name(law);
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

/// The name `controller.law` gives `law`.
pub fn law_name(law: LawKind) -> &'static str {
    match law {
        LawKind::Fuzzy => "fuzzy",
        LawKind::Constant => "constant",
        LawKind::Pi => "pi",
        LawKind::Admittance => "admittance",
    }
}

fn run_cell(planned: &Planned, constraints: &Constraints) -> Cell {
    let failed = |reason: String| Cell {
        law: law_name(planned.law),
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
        law: law_name(planned.law),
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

/// Why the bench's files could not be written.
#[derive(Debug, thiserror::Error)]
pub enum BenchWriteError {
    /// A report file.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A figure.
    #[error(transparent)]
    Figure(#[from] FigureError),
}

/// Writes `report.json`, `report.md`, `force_vs_feed.png` and `loop_time_vs_feed.png` into
/// `dir` (created), each whole; returns the files written.
pub fn write(dir: &Path, report: &BenchReport) -> Result<Vec<PathBuf>, BenchWriteError> {
    output::create_dir(dir)?;
    let json = dir.join("report.json");
    output::write_atomically(&json, |out| {
        serde_json::to_writer_pretty(&mut *out, report).map_err(std::io::Error::from)
    })?;
    let markdown = dir.join("report.md");
    let table = table(report);
    output::write_atomically(&markdown, |out| out.write_all(table.as_bytes()))?;
    let worst = |law: &str, feed: f64, metric: fn(&Cell) -> f64| -> f64 {
        report
            .cells
            .iter()
            .filter(|c| c.law == law && c.feed_mm_s == feed)
            .map(metric)
            .fold(f64::NAN, f64::max)
    };
    let lines = |metric: fn(&Cell) -> f64| -> Vec<(String, Vec<(f64, f64)>)> {
        report
            .laws
            .iter()
            .map(|l| {
                let points = FEEDS_MM_S
                    .iter()
                    .map(|&feed| (feed, worst(l.law, feed, metric)))
                    .collect();
                (format!("{} law", l.law), points)
            })
            .collect()
    };
    let c = report.constraints;
    let threshold = |value: f64, unit: &str| {
        Some(Threshold {
            value,
            label: figures::threshold_label(value, unit),
        })
    };
    let force = dir.join("force_vs_feed.png");
    figures::panels(
        &force,
        "Each law against the feed: the worst scenario of the set",
        &[
            Panel {
                title: "force RMS error".to_owned(),
                x_desc: "feed [mm/s]".to_owned(),
                kind: PanelKind::Lines {
                    series: lines(|c| c.force_rms_error_n),
                    y_desc: "force RMS error [N]".to_owned(),
                },
                threshold: threshold(c.max_force_rms_n, "N"),
            },
            Panel {
                title: "largest force error".to_owned(),
                x_desc: "feed [mm/s]".to_owned(),
                kind: PanelKind::Lines {
                    series: lines(|c| c.force_max_abs_error_n),
                    y_desc: "max |e| [N]".to_owned(),
                },
                threshold: threshold(c.max_abs_error_n, "N"),
            },
            Panel {
                title: "path error away from sharp corners".to_owned(),
                x_desc: "feed [mm/s]".to_owned(),
                kind: PanelKind::Lines {
                    series: lines(|c| c.path_away_max_mm),
                    y_desc: "path away, max [mm]".to_owned(),
                },
                threshold: threshold(c.max_path_away_mm, "mm"),
            },
        ],
    )?;
    let first = report.scenarios.first().cloned().unwrap_or_default();
    let loop_time = dir.join("loop_time_vs_feed.png");
    let series = report
        .laws
        .iter()
        .map(|l| {
            let points = report
                .cells
                .iter()
                .filter(|c| c.law == l.law && c.scenario == first)
                .map(|c| (c.feed_mm_s, c.loop_time_s))
                .collect();
            (format!("{} law", l.law), points)
        })
        .collect();
    figures::panels(
        &loop_time,
        &format!("Loop time against the feed, {first}"),
        &[Panel {
            title: format!("simulated time to close {first}"),
            x_desc: "feed [mm/s]".to_owned(),
            kind: PanelKind::Lines {
                series,
                y_desc: "loop time [s]".to_owned(),
            },
            threshold: None,
        }],
    )?;
    Ok(vec![json, markdown, force, loop_time])
}

/// A number for the table, `-` when there is none.
fn cell_number(value: f64, decimals: usize) -> String {
    if value.is_finite() {
        format!("{value:.decimals$}")
    } else {
        "-".to_owned()
    }
}

/// The report as Markdown: each law's highest feed, then one row per cell.
pub fn table(report: &BenchReport) -> String {
    let c = report.constraints;
    let mut out = format!(
        "constraints on every scenario ({}): completed, force RMS ≤ {} N, max |e| ≤ {} N, path away from sharp corners ≤ {} mm, contact losses ≤ {}\n\n",
        report.scenarios.join(", "),
        c.max_force_rms_n,
        c.max_abs_error_n,
        c.max_path_away_mm,
        c.max_contact_losses
    );
    out.push_str("| law | highest feed meeting the constraints |\n|---|---|\n");
    for law in &report.laws {
        let feed = law
            .highest_feed_mm_s
            .map_or("none".to_owned(), |f| format!("{f} mm/s"));
        out.push_str(&format!("| {} | {feed} |\n", law.law));
    }
    out.push_str(
        "\n| law | feed mm/s | scenario | end | force RMS N | max abs error N | true normal RMS N | path away RMS mm | path away max mm | loop time s | contact losses | meets |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for cell in &report.cells {
        let end = match &cell.stop_reason {
            None => "completed".to_owned(),
            Some(reason) => reason.replace('|', "/"),
        };
        out.push_str(&format!(
            "| {} | {} | {} | {end} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            cell.law,
            cell.feed_mm_s,
            cell.scenario,
            cell_number(cell.force_rms_error_n, 4),
            cell_number(cell.force_max_abs_error_n, 3),
            cell.true_normal_rms_n
                .map_or("-".to_owned(), |v| cell_number(v, 4)),
            cell_number(cell.path_away_rms_mm, 4),
            cell_number(cell.path_away_max_mm, 4),
            cell_number(cell.loop_time_s, 2),
            cell.contact_losses,
            if cell.meets { "yes" } else { "no" }
        ));
    }
    out
}

/// The paper's part (run both ways round), the hand-written contour and the paper's part on a
/// wall with friction: the set `bench-laws` runs when given none (relative to the project's
/// root). `fig08_friction_uncompensated` is left out: it switches the friction-aware normal
/// off to show what friction does, and every law then rebuilds the wall 0.3 mm off, which
/// says nothing about the law.
pub const DEFAULT_SET: [&str; 3] = [
    "scenarios/fig08_path.toml",
    "scenarios/user_contour_example.toml",
    "scenarios/fig08_friction.toml",
];

/// `bench-laws`' arguments.
#[derive(Debug, clap::Args)]
pub struct BenchLawsArgs {
    /// Scenario files. Default: fig08_path both ways round, user_contour_example and
    /// fig08_friction.
    scenarios: Vec<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "runs/bench-laws")]
    out: PathBuf,
    /// Worker threads. Default: the available cores.
    #[arg(long)]
    jobs: Option<usize>,
    /// Largest force RMS error a cell may have, N.
    #[arg(long, value_name = "N", default_value_t = Constraints::default().max_force_rms_n)]
    max_force_rms_n: f64,
    /// Largest |e| a cell may have, N.
    #[arg(long, value_name = "N", default_value_t = Constraints::default().max_abs_error_n)]
    max_abs_error_n: f64,
    /// Largest path error away from sharp corners a cell may have, mm.
    #[arg(long, value_name = "MM", default_value_t = Constraints::default().max_path_away_mm)]
    max_path_away_mm: f64,
}

/// The scenarios the bench runs: the files given, or the default set with fig08_path also
/// run clockwise (`fig08_path_cw`).
fn bench_set(files: &[PathBuf]) -> Result<Vec<Scenario>, String> {
    let load = |path: &Path| Scenario::load(path).map_err(|e| e.to_string());
    if !files.is_empty() {
        return files.iter().map(|f| load(f)).collect();
    }
    let mut set = Vec::new();
    for file in DEFAULT_SET {
        let path = Path::new(file);
        if !path.is_file() {
            return Err(format!(
                "{file}: not found in {}; name the scenario files, or run from the project's root",
                std::path::absolute(".").unwrap_or_default().display()
            ));
        }
        let scenario = load(path)?;
        if file.ends_with("fig08_path.toml") {
            let mut spec = scenario.spec.clone();
            spec.name = format!("{}_cw", spec.name);
            spec.controller.direction = crate::scenario::DirectionSpec::Clockwise;
            set.push(scenario);
            set.push(Scenario::from_spec(path, spec).map_err(|e| e.to_string())?);
        } else {
            set.push(scenario);
        }
    }
    Ok(set)
}

/// Runs `bench-laws` on `--jobs` threads (default `cores`): prints each law's highest feed and
/// writes the report.
pub fn bench_laws(args: &BenchLawsArgs, cores: usize) -> Result<(), String> {
    let workers = args.jobs.unwrap_or(cores);
    let constraints = Constraints {
        max_force_rms_n: positive("--max-force-rms-n", args.max_force_rms_n)?,
        max_abs_error_n: positive("--max-abs-error-n", args.max_abs_error_n)?,
        max_path_away_mm: positive("--max-path-away-mm", args.max_path_away_mm)?,
        max_contact_losses: 0,
    };
    let set = bench_set(&args.scenarios)?;
    let report = bench(&set, constraints, workers);
    let files = write(&args.out, &report).map_err(|e| e.to_string())?;
    for law in &report.laws {
        let feed = law
            .highest_feed_mm_s
            .map_or("none".to_owned(), |f| format!("{f} mm/s"));
        outln!(
            "{:<11} highest feed meeting the constraints: {feed}",
            law.law
        );
    }
    outln!("  outputs in {}:", args.out.display());
    for file in files {
        let name = file
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        outln!("    {name}");
    }
    Ok(())
}

fn positive(flag: &str, value: f64) -> Result<f64, String> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(format!("{flag} {value}: must be a finite number > 0"))
    }
}
