//! `scorbot-sim score`: a trace recorded anywhere (the real arm through its own driver,
//! another simulator, the robot side of the link, a controller in another language) scored
//! against the scenario's exact geometry with the same metrics, figures and recording as
//! `run`, into a folder of its own.

use std::path::{Path, PathBuf};

use indicatif::ProgressBar;

use super::outputs::{self, ReplayError};
use super::run::print_replayed;
use crate::replay::{self, LawRun};
use crate::scenario::Scenario;
use crate::trace::read::{self, TracedRun};

/// What `score` is asked to do.
#[derive(Debug, clap::Args)]
pub struct ScoreArgs {
    /// The trace (CSV, the columns of `trace.csv`; see docs/trace-format.md).
    pub trace: PathBuf,
    /// The scenario the trace was recorded on: its exact geometry scores it.
    #[arg(long)]
    pub scenario: PathBuf,
    /// Output folder. Default: runs/<scenario name>_scored/.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub viewer: super::ViewerArgs,
}

/// Why a trace could not be scored (bad input, exit 2).
#[derive(Debug, thiserror::Error)]
pub enum ScoreError {
    /// The trace cannot be read as a trace of the scenario.
    #[error(transparent)]
    Trace(#[from] read::TraceError),
    /// The outputs would overwrite the trace itself.
    #[error("--out {}: would overwrite the trace being scored; choose another folder", dir.display())]
    WouldOverwrite {
        /// The output folder.
        dir: PathBuf,
    },
    /// The outputs could not be written.
    #[error(transparent)]
    Outputs(#[from] ReplayError),
}

/// Scores the trace of `args` on `scenario` into its output folder, prints each run's summary
/// and the files written, and returns whether every run met its goal.
pub fn score(args: &ScoreArgs, scenario: &Scenario) -> Result<bool, ScoreError> {
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(format!("{}_scored", scenario.name())));
    if same_file(&dir.join("trace.csv"), &args.trace) {
        return Err(ScoreError::WouldOverwrite { dir });
    }
    let traced = read::read(&args.trace, scenario)?;
    let compensation = replay::rig_setting(scenario).compensation;
    let progress = ProgressBar::hidden();
    let replayed = outputs::runs_into(
        scenario,
        &dir,
        &args.viewer.viewer(),
        &progress,
        |observer, _| {
            Ok(traced
                .into_iter()
                .enumerate()
                .map(|(index, TracedRun { law, record })| {
                    observer.start_run(index, &law);
                    for row in &record.rows {
                        observer.period(row, &[]);
                    }
                    replay::law_run(scenario, law, compensation, record, None)
                })
                .collect::<Vec<LawRun>>())
        },
    )?;
    print_replayed(scenario, &dir, &replayed);
    Ok(replayed.runs.iter().all(|r| r.metrics.completed))
}

/// Whether `a` and `b` name the same existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}
