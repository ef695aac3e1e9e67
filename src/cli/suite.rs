//! `scorbot-sim suite`: every scenario of a folder, replayed in parallel over the available
//! cores, each into its own output folder, then one table of results.

use std::path::{Path, PathBuf};

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};

use super::outputs::{self, Viewer};
use super::stdout::out;
use crate::parallel;
use crate::replay::{ControllerSource, LawRun, SharedReplays};
use crate::scenario::Scenario;

/// How one scenario of the suite ended.
enum Entry {
    /// It ran (whether or not it met its goal).
    Ran(Vec<LawRun>),
    /// It could not be loaded or run: the one-line reason.
    BadInput(String),
}

/// The suite's outcome, for the exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SuiteOutcome {
    /// Every run of every scenario met its goal.
    AllCompleted,
    /// Some run ended in a safety stop or missed its goal.
    SomeFailed,
    /// Some scenario was bad input.
    SomeBadInput,
    /// The folder holds no scenario.
    NoScenarios,
}

/// Runs every `*.toml` in `dir` (sorted by name) into `out/<scenario name>/` with `jobs`
/// worker threads, and prints the table. An error if `dir` cannot be listed.
pub fn suite(
    dir: &Path,
    out: &Path,
    viewer: &Viewer,
    jobs: usize,
    source: &dyn ControllerSource,
) -> Result<SuiteOutcome, std::io::Error> {
    let files = scenario_files(dir)?;
    if files.is_empty() {
        return Ok(SuiteOutcome::NoScenarios);
    }
    let progress = MultiProgress::new();
    let style = ProgressStyle::with_template("{spinner} {prefix:24} {msg} [{elapsed}]")
        .unwrap_or_else(|_| ProgressStyle::default_spinner());
    let shared = SharedReplays::default();
    let entries = parallel::map(&files, jobs, |file| {
        let bar = progress.add(ProgressBar::new_spinner().with_style(style.clone()));
        bar.set_prefix(
            file.file_stem()
                .map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
        );
        let entry = replay_one(file, source, out, viewer, &bar, &shared);
        bar.finish_and_clear();
        entry
    });
    out!("{}", table(&files, &entries));
    Ok(outcome(&entries))
}

/// The scenario files of `dir`, sorted.
pub fn scenario_files(dir: &Path) -> Result<Vec<PathBuf>, std::io::Error> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(Result::ok)
        .map(|entry| entry.path())
        .filter(|path| path.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    Ok(files)
}

fn replay_one(
    file: &Path,
    source: &dyn ControllerSource,
    out: &Path,
    viewer: &Viewer,
    bar: &ProgressBar,
    shared: &SharedReplays,
) -> Entry {
    let scenario = match Scenario::load(file) {
        Ok(scenario) => scenario,
        Err(error) => return Entry::BadInput(error.to_string()),
    };
    match outputs::replay_into(
        &scenario,
        source,
        &out.join(scenario.name()),
        viewer,
        bar,
        Some(shared),
    ) {
        Ok(replayed) => Entry::Ran(replayed.runs),
        Err(error) => Entry::BadInput(error.to_string()),
    }
}

fn outcome(entries: &[Entry]) -> SuiteOutcome {
    if entries.iter().any(|e| matches!(e, Entry::BadInput(_))) {
        SuiteOutcome::SomeBadInput
    } else if entries.iter().all(|e| match e {
        Entry::Ran(runs) => runs.iter().all(|r| r.metrics.completed),
        Entry::BadInput(_) => false,
    }) {
        SuiteOutcome::AllCompleted
    } else {
        SuiteOutcome::SomeFailed
    }
}

/// One line per run: the scenario, its law, the outcome and the key figures.
fn table(files: &[PathBuf], entries: &[Entry]) -> String {
    let mut text = format!(
        "{:<26} {:<8} {:<9} {:>7} {:>9} {:>9} {:>11} {:>11} {:>11} {:>11} {:>7}\n",
        "scenario",
        "law",
        "result",
        "sim_s",
        "F_rms_N",
        "F_max_N",
        "walls_rms_N",
        "path_rms_mm",
        "path_max_mm",
        "away_max_mm",
        "wall_s"
    );
    for (file, entry) in files.iter().zip(entries) {
        let name = file
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        match entry {
            Entry::BadInput(reason) => text += &format!("{name:<26} bad input: {reason}\n"),
            Entry::Ran(runs) => {
                for run in runs {
                    let m = &run.metrics;
                    text += &format!(
                        "{name:<26} {:<8} {:<9} {:>7.2} {:>9.4} {:>9.4} {:>11.4} {:>11.4} {:>11.4} {:>11.4} {:>7.2}\n",
                        run.law,
                        if m.completed { "completed" } else { "FAILED" },
                        m.sim_time_s,
                        m.force.rms_error_n,
                        m.force.max_abs_error_n,
                        m.walls.rms_error_n,
                        m.path.rms_error_mm,
                        m.path.max_error_mm,
                        m.path.max_error_away_from_sharp_corners_mm,
                        run.wall_time_s()
                    );
                }
            }
        }
    }
    text
}
