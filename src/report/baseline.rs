//! Regression baselines: the contact force and the key metrics of every run of a scenario,
//! stored as JSON (`baselines/<scenario>.json`) and compared with a fresh replay within
//! documented bands.
//!
//! The simulation is deterministic, so on the machine that wrote a baseline a replay matches
//! it exactly; the bands only absorb floating-point differences between machines and
//! toolchains. They are:
//! - the contact force, resampled every [`GRID_S`], within [`FORCE_BAND_KGF`] (0.01 kgf, the
//!   sensor's resolution, inclusive: a reading one count off passes, two counts fail) at
//!   every grid point;
//! - each scalar metric within [`RELATIVE_BAND`] (3 %) of its baseline value, or within its
//!   absolute floor when the value is near zero;
//! - whether the run completed and why it stopped, exactly.

use std::path::Path;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::LawRun;
use crate::output::{self, OutputError};
use crate::runner::TraceRow;
use crate::units::STANDARD_GRAVITY;

/// Spacing of the resampled force trace, s.
pub const GRID_S: f64 = 0.02;
/// Largest allowed difference of the force trace at any grid point, kgf.
pub const FORCE_BAND_KGF: f64 = 0.01;
/// Out-of-band stretches of the force closer than this are reported as one, s.
pub const MERGE_GAP_S: f64 = 0.5;
/// Largest allowed relative change of a scalar metric.
pub const RELATIVE_BAND: f64 = 0.03;

/// One scalar metric: its name, its absolute floor, and how to read it from a run.
struct MetricDef {
    name: &'static str,
    floor: f64,
    read: fn(&LawRun) -> f64,
}

/// The metrics a baseline holds, with their absolute floors (in the metric's unit).
const METRICS: [MetricDef; 10] = [
    MetricDef {
        name: "sim_time_s",
        floor: 0.05,
        read: |r| r.metrics.sim_time_s,
    },
    MetricDef {
        name: "force.rms_error_n",
        floor: 0.002,
        read: |r| r.metrics.force.rms_error_n,
    },
    MetricDef {
        name: "force.max_abs_error_n",
        floor: 0.01,
        read: |r| r.metrics.force.max_abs_error_n,
    },
    MetricDef {
        name: "force.mean_n",
        floor: 0.01,
        read: |r| r.metrics.force.mean_n,
    },
    MetricDef {
        name: "walls.rms_error_n",
        floor: 0.002,
        read: |r| r.metrics.walls.rms_error_n,
    },
    MetricDef {
        name: "first_contact.peak_force_n",
        floor: 0.01,
        read: |r| {
            r.metrics
                .first_contact
                .as_ref()
                .map_or(0.0, |f| f.peak_force_n)
        },
    },
    MetricDef {
        name: "path.rms_error_mm",
        floor: 0.001,
        read: |r| r.metrics.path.rms_error_mm,
    },
    MetricDef {
        name: "path.max_error_mm",
        floor: 0.002,
        read: |r| r.metrics.path.max_error_mm,
    },
    MetricDef {
        name: "path.max_error_away_from_sharp_corners_mm",
        floor: 0.002,
        read: |r| r.metrics.path.max_error_away_from_sharp_corners_mm,
    },
    MetricDef {
        name: "contact_loss.count",
        floor: 0.5,
        read: |r| r.metrics.contact_loss.count as f64,
    },
];

/// A scenario's baseline, as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Baseline {
    /// The scenario's name.
    pub scenario: String,
    /// Spacing of every force trace, s.
    pub grid_s: f64,
    /// One entry per controller run, in the scenario's order.
    pub runs: Vec<RunBaseline>,
}

/// One controller run's baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunBaseline {
    /// The step law.
    pub controller: String,
    /// Whether the run met its goal.
    pub completed: bool,
    /// Why it stopped otherwise.
    pub stop_reason: Option<String>,
    /// The scalar metrics by name.
    pub metrics: std::collections::BTreeMap<String, f64>,
    /// The contact force every `grid_s` from t = 0, kgf.
    pub force_kgf: Vec<f64>,
}

/// A baseline file that cannot be used.
#[derive(Debug, Error)]
pub enum BaselineError {
    /// Missing or unreadable: run `check --update` to create it.
    #[error("{}: cannot read the baseline ({source}); `scorbot-sim check --update` writes it", path.display())]
    Read {
        /// The file.
        path: std::path::PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not a baseline.
    #[error("{}: not a baseline: {message}", path.display())]
    Parse {
        /// The file.
        path: std::path::PathBuf,
        /// serde_json's message, with its line and column.
        message: String,
    },
    /// It could not be written.
    #[error(transparent)]
    Write(#[from] OutputError),
}

impl Baseline {
    /// The baseline of a scenario's runs.
    pub fn of(scenario: &str, runs: &[LawRun]) -> Self {
        Self {
            scenario: scenario.to_owned(),
            grid_s: GRID_S,
            runs: runs
                .iter()
                .map(|run| RunBaseline {
                    controller: run.law.to_owned(),
                    completed: run.metrics.completed,
                    stop_reason: run.metrics.stop_reason.clone(),
                    metrics: METRICS
                        .iter()
                        .map(|m| (m.name.to_owned(), (m.read)(run)))
                        .collect(),
                    force_kgf: resample_kgf(&run.record.rows, GRID_S),
                })
                .collect(),
        }
    }

    /// Reads a baseline file.
    pub fn load(path: &Path) -> Result<Self, BaselineError> {
        let text = std::fs::read_to_string(path).map_err(|source| BaselineError::Read {
            path: path.to_owned(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|e| BaselineError::Parse {
            path: path.to_owned(),
            message: e.to_string(),
        })
    }

    /// Writes the baseline as pretty JSON, atomically.
    pub fn write(&self, path: &Path) -> Result<(), BaselineError> {
        output::write_json(path, self)?;
        Ok(())
    }

    /// Every way `runs` differ from this baseline beyond the bands; empty if they match.
    pub fn compare(&self, runs: &[LawRun]) -> Vec<Regression> {
        let mut found = Vec::new();
        if self.runs.len() != runs.len() {
            found.push(Regression::Runs {
                baseline: self.runs.len(),
                now: runs.len(),
            });
        }
        let fresh = Self::of(&self.scenario, runs);
        for (base, now) in self.runs.iter().zip(&fresh.runs) {
            let law = now.controller.clone();
            if base.controller != now.controller
                || base.completed != now.completed
                || base.stop_reason != now.stop_reason
            {
                found.push(Regression::Outcome {
                    law: law.clone(),
                    baseline: outcome(base),
                    now: outcome(now),
                });
            }
            for def in &METRICS {
                let (Some(&b), Some(&n)) = (base.metrics.get(def.name), now.metrics.get(def.name))
                else {
                    continue;
                };
                let band = (RELATIVE_BAND * b.abs()).max(def.floor);
                // NaN today (or in the baseline) is out of band too.
                if (n - b).abs() <= band {
                    continue;
                }
                found.push(Regression::Metric {
                    law: law.clone(),
                    name: def.name,
                    baseline: b,
                    now: n,
                    band,
                });
            }
            found.extend(
                stretches(&base.force_kgf, &now.force_kgf, self.grid_s)
                    .into_iter()
                    .map(|s| Regression::Force {
                        law: law.clone(),
                        stretch: s,
                    }),
            );
        }
        found
    }
}

fn outcome(run: &RunBaseline) -> String {
    match (&run.stop_reason, run.completed) {
        (_, true) => format!("{} completed", run.controller),
        (Some(reason), false) => format!("{} stopped: {reason}", run.controller),
        (None, false) => format!("{} not completed", run.controller),
    }
}

/// A stretch of time where the force trace left its band.
#[derive(Debug, Clone, PartialEq)]
pub struct Stretch {
    /// First grid time out of band, s.
    pub from_s: f64,
    /// Last grid time out of band, s.
    pub to_s: f64,
    /// Largest |difference| in the stretch, kgf.
    pub max_kgf: f64,
    /// The time of that largest difference, s.
    pub at_s: f64,
}

/// One way a replay differs from its baseline.
#[derive(Debug, Clone, PartialEq)]
pub enum Regression {
    /// A different number of controller runs.
    Runs {
        /// In the baseline.
        baseline: usize,
        /// Now.
        now: usize,
    },
    /// A different outcome.
    Outcome {
        /// The law.
        law: String,
        /// The baseline's outcome.
        baseline: String,
        /// Today's.
        now: String,
    },
    /// A metric out of its band.
    Metric {
        /// The law.
        law: String,
        /// The metric.
        name: &'static str,
        /// Baseline value.
        baseline: f64,
        /// Today's value.
        now: f64,
        /// The allowed |difference|.
        band: f64,
    },
    /// The force trace out of its band over a stretch of time (or one trace ran longer).
    Force {
        /// The law.
        law: String,
        /// Where and by how much.
        stretch: Stretch,
    },
}

impl std::fmt::Display for Regression {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Runs { baseline, now } => {
                write!(f, "{now} controller runs, the baseline has {baseline}")
            }
            Self::Outcome { law, baseline, now } => {
                write!(f, "[{law}] outcome changed: was `{baseline}`, now `{now}`")
            }
            Self::Metric {
                law,
                name,
                baseline,
                now,
                band,
            } => {
                let relative = if *baseline != 0.0 {
                    format!(" ({:+.1} %)", (now - baseline) / baseline.abs() * 100.0)
                } else {
                    String::new()
                };
                write!(
                    f,
                    "[{law}] {name} moved from {baseline:.6} to {now:.6}{relative}, band ±{band:.6}"
                )
            }
            Self::Force { law, stretch } => write!(
                f,
                "[{law}] contact force moved by up to {:.4} kgf (at t = {:.2} s) over t = {:.2}–{:.2} s, band ±{FORCE_BAND_KGF} kgf",
                stretch.max_kgf, stretch.at_s, stretch.from_s, stretch.to_s
            ),
        }
    }
}

/// The contact force of `rows` every `grid_s` from t = 0 to the last row, kgf: linear
/// interpolation between the periods around each grid time (0 before the first period).
pub fn resample_kgf(rows: &[TraceRow], grid_s: f64) -> Vec<f64> {
    let Some(last) = rows.last() else {
        return Vec::new();
    };
    let count = (last.time_s / grid_s).floor() as usize + 1;
    let mut next = 0;
    (0..count)
        .map(|k| {
            let t = k as f64 * grid_s;
            while next < rows.len() && rows[next].time_s < t {
                next += 1;
            }
            let force = match (next.checked_sub(1).map(|i| &rows[i]), rows.get(next)) {
                (_, Some(after)) if after.time_s == t => after.contact_force_n(),
                (Some(before), Some(after)) => {
                    let w = (t - before.time_s) / (after.time_s - before.time_s);
                    before.contact_force_n() * (1.0 - w) + after.contact_force_n() * w
                }
                (Some(before), None) => before.contact_force_n(),
                (None, Some(_)) | (None, None) => 0.0,
            };
            force / STANDARD_GRAVITY
        })
        .collect()
}

/// The stretches where `now` leaves `FORCE_BAND_KGF` around `baseline`, over the time both
/// cover (a run that got longer or shorter shows in `sim_time_s`); stretches less than
/// [`MERGE_GAP_S`] apart are one.
fn stretches(baseline: &[f64], now: &[f64], grid_s: f64) -> Vec<Stretch> {
    let mut found: Vec<Stretch> = Vec::new();
    for (k, (b, n)) in baseline.iter().zip(now).enumerate() {
        let difference = (n - b).abs();
        let t = k as f64 * grid_s;
        // One count is 0.01 kgf up to the rounding of its conversion to newtons and back.
        if difference <= FORCE_BAND_KGF * (1.0 + 1e-9) {
            continue;
        }
        match found.last_mut() {
            Some(stretch) if t - stretch.to_s < MERGE_GAP_S => {
                stretch.to_s = t;
                if difference > stretch.max_kgf {
                    stretch.max_kgf = difference;
                    stretch.at_s = t;
                }
            }
            _ => found.push(Stretch {
                from_s: t,
                to_s: t,
                max_kgf: difference,
                at_s: t,
            }),
        }
    }
    found
}
