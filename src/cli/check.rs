//! `scorbot-sim check`: the regression on the simulated contact force. Replays scenarios and
//! compares each with its committed baseline (`baselines/<scenario>.json`) within the bands
//! of [`crate::report::baseline`]; `--update` rewrites the baselines instead.

use std::path::{Path, PathBuf};

use super::stdout::outln;
use crate::parallel;
use crate::replay;
use crate::report::baseline::{Baseline, Regression};
use crate::report::figures;
use crate::scenario::Scenario;

/// Out-of-band stretches of the force printed per scenario (the figure shows them all).
const FORCE_STRETCHES_SHOWN: usize = 6;

/// What `check` was asked to do.
#[derive(Debug, Clone)]
pub struct CheckRequest {
    /// The scenario files.
    pub scenarios: Vec<PathBuf>,
    /// The folder of baselines.
    pub baselines: PathBuf,
    /// Where figures of regressions go (`<out>/<scenario>/force_vs_baseline.png`).
    pub out: PathBuf,
    /// Rewrite the baselines from today's replays instead of comparing.
    pub update: bool,
    /// Worker threads.
    pub jobs: usize,
}

/// How the check ended, for the exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CheckOutcome {
    /// Every scenario matched its baseline (or every baseline was written).
    Passed,
    /// Some scenario moved beyond its bands.
    Regressed,
    /// Some scenario or baseline could not be used.
    BadInput,
}

/// One scenario's result.
enum Verdict {
    Matched {
        runs: usize,
    },
    Updated(PathBuf),
    Regressed {
        regressions: Vec<Regression>,
        figure: Option<PathBuf>,
    },
    BadInput(String),
}

/// Runs the check and prints one line per scenario, then every regression.
pub fn check(request: &CheckRequest) -> CheckOutcome {
    let shared = replay::SharedReplays::default();
    let verdicts = parallel::map(&request.scenarios, request.jobs, |file| {
        check_one(file, request, &shared)
    });
    let mut outcome = CheckOutcome::Passed;
    for (file, verdict) in request.scenarios.iter().zip(&verdicts) {
        let name = file.file_stem().map_or_else(
            || file.display().to_string(),
            |s| s.to_string_lossy().into_owned(),
        );
        match verdict {
            Verdict::Matched { runs } => {
                outln!("{name:<26} ok ({runs} run(s) within their bands)");
            }
            Verdict::Updated(path) => outln!("{name:<26} baseline written: {}", path.display()),
            Verdict::Regressed {
                regressions,
                figure,
            } => {
                outln!("{name:<26} REGRESSED ({} finding(s))", regressions.len());
                let (force, other): (Vec<_>, Vec<_>) = regressions
                    .iter()
                    .partition(|r| matches!(r, Regression::Force { .. }));
                for regression in other.iter().chain(force.iter().take(FORCE_STRETCHES_SHOWN)) {
                    outln!("  {name}: {regression}");
                }
                if force.len() > FORCE_STRETCHES_SHOWN {
                    outln!(
                        "  {name}: … and {} more stretches of the force out of band",
                        force.len() - FORCE_STRETCHES_SHOWN
                    );
                }
                if let Some(figure) = figure {
                    outln!("  {name}: baseline and new force: {}", figure.display());
                }
                if outcome == CheckOutcome::Passed {
                    outcome = CheckOutcome::Regressed;
                }
            }
            Verdict::BadInput(reason) => {
                outln!("{name:<26} bad input: {reason}");
                outcome = CheckOutcome::BadInput;
            }
        }
    }
    outcome
}

fn check_one(file: &Path, request: &CheckRequest, shared: &replay::SharedReplays) -> Verdict {
    let scenario = match Scenario::load(file) {
        Ok(scenario) => scenario,
        Err(error) => return Verdict::BadInput(error.to_string()),
    };
    let path = request.baselines.join(format!("{}.json", scenario.name()));
    let baseline = if request.update {
        None
    } else if !request.baselines.is_dir() {
        let place =
            std::path::absolute(&request.baselines).unwrap_or_else(|_| request.baselines.clone());
        return Verdict::BadInput(format!(
            "{}: no baselines folder at {}; run from the project's root, give --baselines DIR, or write them with `scorbot-sim check --update`",
            request.baselines.display(),
            place.display()
        ));
    } else {
        match Baseline::load(&path) {
            Ok(baseline) => Some(baseline),
            Err(error) => return Verdict::BadInput(error.to_string()),
        }
    };
    let runs = match shared.replay(&scenario) {
        Ok(runs) => runs,
        Err(error) => return Verdict::BadInput(format!("{}: {error}", file.display())),
    };
    let Some(baseline) = baseline else {
        let written = crate::output::create_dir(&request.baselines)
            .map_err(|e| e.to_string())
            .and_then(|()| {
                Baseline::of(scenario.name(), &runs)
                    .write(&path)
                    .map_err(|e| e.to_string())
            });
        return match written {
            Ok(()) => Verdict::Updated(path),
            Err(reason) => Verdict::BadInput(reason),
        };
    };
    let regressions = baseline.compare(&runs);
    if regressions.is_empty() {
        return Verdict::Matched { runs: runs.len() };
    }
    let dir = request.out.join(scenario.name());
    let figure = crate::output::create_dir(&dir)
        .ok()
        .and_then(|()| figures::baseline_overlay(&dir, &baseline, &runs).ok());
    Verdict::Regressed {
        regressions,
        figure,
    }
}
