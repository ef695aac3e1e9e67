//! Replaying one scenario into its output folder: `trace.csv`, `metrics.json`, the figures
//! and (optionally) `recording.rrd` or a live viewer. Shared by `run` and `suite`.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use indicatif::ProgressBar;
use nalgebra::Isometry3;
use thiserror::Error;

use crate::output::{self, OutputError};
use crate::replay::{self, ControllerSource, LawRun, Observer, SharedReplays};
use crate::report::RunReport;
use crate::report::figures::{self, FigureError};
use crate::runner::TraceRow;
use crate::scenario::Scenario;
use crate::trace::csv as trace_csv;
use crate::trace::recording::{Recorder, RecordingError, RecordingTarget};
use crate::world::WorldError;

/// Where the run's recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Viewer {
    /// `recording.rrd` in the output folder.
    File,
    /// Spawn a viewer and stream to it live.
    Spawn,
    /// Stream to a running viewer at this URL.
    Connect(String),
    /// No recording.
    None,
}

/// Why a replay could not produce its outputs. Every variant is bad input or an unusable
/// environment (exit code 2); a run that merely misses its goal is not an error.
#[derive(Debug, Error)]
pub enum ReplayError {
    /// The world could not be built or broke down.
    #[error("{}: {}{source}", scenario.display(), scenario_key(source).map_or_else(String::new, |k| format!("{k}: ")))]
    World {
        /// The scenario file.
        scenario: PathBuf,
        /// What went wrong.
        source: Arc<WorldError>,
    },
    /// An output file could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A figure could not be drawn.
    #[error(transparent)]
    Figure(#[from] FigureError),
    /// The link to the robot side could not be opened (one line, naming the flag).
    #[error("{0}")]
    Link(String),
    /// The controllers could not be made for the scenario (a user's controller refusing its
    /// parameters).
    #[error("{}: {message}", scenario.display())]
    Controller {
        /// The scenario file.
        scenario: PathBuf,
        /// Why, in one line.
        message: String,
    },
    /// The recording could not be opened or written.
    #[error("{}: {}{source}", scenario.display(), if matches!(**source, RecordingError::Urdf(_)) { "plant.urdf: " } else { "" })]
    Recording {
        /// The scenario file.
        scenario: PathBuf,
        /// What went wrong.
        source: Box<RecordingError>,
    },
}

/// The scenario key behind a world error, where one is to blame.
fn scenario_key(error: &WorldError) -> Option<&'static str> {
    match error {
        WorldError::Urdf(_) | WorldError::RapierUrdf { .. } => Some("plant.urdf"),
        WorldError::PathOutOfReach { .. } => Some("workpiece.origin_mm"),
        WorldError::Unreachable { time_s, .. } if *time_s == 0.0 => Some("run.start_mm"),
        WorldError::Sensor(_) => Some("sensor"),
        WorldError::DrivesNeedChain => Some("drive"),
        WorldError::FollowingError { time_s, .. } if *time_s == 0.0 => Some("drive"),
        WorldError::Workpiece(_)
        | WorldError::FollowingError { .. }
        | WorldError::Unreachable { .. }
        | WorldError::NonFinite { .. }
        | WorldError::MotionUnderWay { .. } => None,
    }
}

/// What a replay wrote.
#[derive(Debug)]
pub struct Replayed {
    /// Every controller's run.
    pub runs: Vec<LawRun>,
    /// The files written, in the order written.
    pub files: Vec<PathBuf>,
}

/// Replays `scenario` with the controllers `source` makes into `dir` (created if needed),
/// showing progress on `progress`. Without a recording the built-in controllers' runs may
/// come from `shared`, replayed once for every scenario that simulates the same thing.
pub fn replay_into(
    scenario: &Scenario,
    source: &dyn ControllerSource,
    dir: &Path,
    viewer: &Viewer,
    progress: &ProgressBar,
    shared: Option<&SharedReplays>,
) -> Result<Replayed, ReplayError> {
    let world_error = |source| ReplayError::World {
        scenario: scenario.path.clone(),
        source,
    };
    let shared = shared.filter(|_| source.is_built_in());
    runs_into(
        scenario,
        dir,
        viewer,
        progress,
        |observer, recording| match shared {
            Some(shared) if !recording => {
                progress.set_message("replaying (shared with scenarios that simulate the same)");
                Ok(Vec::clone(&*shared.replay(scenario).map_err(world_error)?))
            }
            _ => {
                let controllers =
                    source
                        .controllers(scenario)
                        .map_err(|message| ReplayError::Controller {
                            scenario: scenario.path.clone(),
                            message,
                        })?;
                replay::replay_with(scenario, controllers, observer)
                    .map_err(|source| world_error(Arc::new(source)))
            }
        },
    )
}

/// Writes the runs `produce` makes of `scenario` into `dir` (created if needed): the
/// trace, the metrics, the figures and the recording. `produce` gets the observer that
/// records and shows progress, and whether a recording is being made; `run` replays the
/// scenario in-process, `control` drives it across the link.
pub fn runs_into(
    scenario: &Scenario,
    dir: &Path,
    viewer: &Viewer,
    progress: &ProgressBar,
    produce: impl FnOnce(&mut dyn Observer, bool) -> Result<Vec<LawRun>, ReplayError>,
) -> Result<Replayed, ReplayError> {
    output::create_dir(dir)?;
    let recording_path = dir.join("recording.rrd");
    let recording_error = |source| ReplayError::Recording {
        scenario: scenario.path.clone(),
        source: Box::new(source),
    };
    let file = || RecordingTarget::File(recording_path.clone());
    let instead = |why: &str| {
        warn(&format!(
            "{why}: writing {} instead",
            recording_path.display()
        ));
        file()
    };
    let target = match viewer {
        Viewer::File => Some(file()),
        Viewer::Spawn => Some(match no_display() {
            Some(why) => instead(why),
            None => RecordingTarget::Spawn,
        }),
        Viewer::Connect(url) => Some(RecordingTarget::Connect(url.clone())),
        Viewer::None => None,
    };
    let writes_file = matches!(target, Some(RecordingTarget::File(_)));
    let (recorder, writes_file) = match target.map(|target| Recorder::new(scenario, target)) {
        None => (None, false),
        Some(Ok(recorder)) => (Some(recorder), writes_file),
        // A viewer that cannot be reached is no reason to lose the run: record to the file.
        Some(Err(error)) if !writes_file => {
            let target = instead(&format!("the viewer could not be reached ({error})"));
            let recorder = Recorder::new(scenario, target).map_err(recording_error)?;
            (Some(recorder), true)
        }
        Some(Err(error)) => return Err(recording_error(error)),
    };
    let mut observer = Observers {
        recorder,
        progress,
        law: String::new(),
        periods: 0,
    };
    let recording = observer.recorder.is_some();
    let runs = produce(&mut observer, recording)?;
    let mut files = Vec::new();
    let trace = dir.join("trace.csv");
    trace_csv::write(&trace, scenario, &runs)?;
    files.push(trace);
    if let Some(report) = RunReport::new(scenario, &runs) {
        let metrics = dir.join("metrics.json");
        report.write(&metrics)?;
        files.push(metrics);
    }
    files.extend(figures::draw(scenario, &runs, dir)?);
    if let Some(recorder) = observer.recorder {
        match recorder.finish(&runs) {
            Ok(()) if writes_file => files.push(recording_path),
            Ok(()) => {}
            // The viewer went away mid-run: every other output is written; say so and end.
            Err(error) if !writes_file => warn(&format!(
                "the viewer did not take the whole recording ({error}); the other outputs are written"
            )),
            Err(error) => return Err(recording_error(error)),
        }
    }
    Ok(Replayed { runs, files })
}

/// Why a viewer cannot open a window here, if it cannot: on Linux and the BSDs, neither an X
/// nor a Wayland display is set (a viewer started then exits at once, and a stream to it
/// would wait for it).
fn no_display() -> Option<&'static str> {
    let set = |name: &str| std::env::var_os(name).is_some_and(|v| !v.is_empty());
    let unix_desktop = cfg!(all(unix, not(target_os = "macos")));
    (unix_desktop
        && !["DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"]
            .into_iter()
            .any(set))
    .then_some("no display to open the viewer on (DISPLAY and WAYLAND_DISPLAY are not set)")
}

/// One warning line on stderr.
fn warn(message: &str) {
    eprintln!("scorbot-sim: warning: {message}");
}

/// The recorder (if any) and the progress line, seeing the replay together.
struct Observers<'a> {
    recorder: Option<Recorder>,
    progress: &'a ProgressBar,
    law: String,
    periods: u64,
}

/// Periods between two progress updates.
const PROGRESS_EVERY: u64 = 25;

impl Observer for Observers<'_> {
    fn start_run(&mut self, index: usize, law: &str) {
        self.law = law.to_owned();
        self.periods = 0;
        if let Some(recorder) = &mut self.recorder {
            recorder.start_run(index, law);
        }
    }

    fn period(&mut self, row: &TraceRow, links_b: &[(&str, Isometry3<f64>)]) {
        if let Some(recorder) = &mut self.recorder {
            recorder.period(row, links_b);
        }
        if self.periods.is_multiple_of(PROGRESS_EVERY) {
            self.progress.set_message(format!(
                "{} law: t = {:.1} s, {}, {:.3} N",
                self.law,
                row.time_s,
                row.phase.name(),
                row.contact_force_n()
            ));
            self.progress.tick();
        }
        self.periods += 1;
    }
}
