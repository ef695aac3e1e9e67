//! Reading a trace back for `scorbot-sim score`: `trace.csv` as `run` writes it, or a trace
//! recorded anywhere else in the same columns ([`super::csv::COLUMNS`]): the real arm through
//! its own driver, another simulator, the robot side of the link, a controller in another
//! language.
//!
//! Every problem is one line naming the file and the line and column to blame: a missing
//! column, a column in another unit, a cell that is no number, a time that does not increase,
//! a run whose rows are not together, a trace of another scenario.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector2, Vector3};
use thiserror::Error;

use super::csv::{COLUMNS, Column, LINK_COLUMNS, NOT_COMPLETED, Role, STOPPED};
use crate::controller::{FinishReason, FrictionEstimate, PhaseKind, StiffnessEstimate};
use crate::runner::{RunEnd, RunRecord, TraceRow};
use crate::scenario::Scenario;

/// The name of the one run of a trace without a `law` column.
pub const DEFAULT_LAW: &str = "trace";

/// How far outside the scenario's pocket wall a tool centre may be reported, m, before the
/// trace counts as one of another part: the probe can press into the wall by its deflection,
/// never by millimetres.
pub const OUTSIDE_WALL_TOLERANCE_M: f64 = 2e-3;

/// One run read from a trace.
#[derive(Debug, Clone, PartialEq)]
pub struct TracedRun {
    /// The controller's name (`law`).
    pub law: String,
    /// Its periods and how it ended.
    pub record: RunRecord,
}

/// Why a trace cannot be scored, in one line.
#[derive(Debug, Error)]
pub enum TraceError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The trace file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Something is wrong with the file as a whole or with its header.
    #[error("{}: {message}", path.display())]
    File {
        /// The trace file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Something is wrong on one line.
    #[error("{}: line {line}{}: {message}", path.display(), column.as_ref().map_or_else(String::new, |c| format!(", column {c}")))]
    Line {
        /// The trace file.
        path: PathBuf,
        /// The line, counting the header as line 1.
        line: u64,
        /// The column to blame, if one is.
        column: Option<String>,
        /// What is wrong.
        message: String,
    },
}

/// The unit suffixes a column name may end in, longest first, to tell a column written in
/// another unit from one that does not exist.
const UNIT_SUFFIXES: [&str; 10] = [
    "_mm_s", "_m_s", "_kgf", "_mm", "_ms", "_um", "_m", "_n", "_s", "_deg",
];

/// The columns that carry ground truth.
fn ground_truth_columns() -> Vec<&'static str> {
    COLUMNS
        .iter()
        .filter(|c| c.role == Role::GroundTruth)
        .map(|c| c.name)
        .collect()
}

/// Reads the trace at `path` as a trace of `scenario`: its runs, in the order they appear.
pub fn read(path: &Path, scenario: &Scenario) -> Result<Vec<TracedRun>, TraceError> {
    let text = std::fs::read_to_string(path).map_err(|source| TraceError::Read {
        path: path.to_owned(),
        source,
    })?;
    Reader::new(path, scenario).read(&text)
}

/// The state of one reading.
struct Reader<'a> {
    path: &'a Path,
    scenario: &'a Scenario,
}

/// Where each known column stands in the file.
struct Header {
    index: HashMap<&'static str, usize>,
    ground_truth: bool,
    /// Whether the trace gives the phase (otherwise it is inferred from the force).
    phase_given: bool,
}

/// One line's cells, with what is needed to blame one of them.
struct Line<'r> {
    reader: &'r Reader<'r>,
    header: &'r Header,
    record: &'r ::csv::StringRecord,
    line: u64,
}

/// The run being read.
struct OpenRun {
    law: String,
    first_line: u64,
    rows: Vec<TraceRow>,
    setpoint_n: f64,
    /// How the run ended, and the phase of its last row that implies.
    end: Option<(RunEnd, Option<PhaseKind>)>,
}

impl<'a> Reader<'a> {
    fn new(path: &'a Path, scenario: &'a Scenario) -> Self {
        Self { path, scenario }
    }

    fn file_error(&self, message: impl Into<String>) -> TraceError {
        TraceError::File {
            path: self.path.to_owned(),
            message: message.into(),
        }
    }

    fn line_error(
        &self,
        line: u64,
        column: Option<&str>,
        message: impl Into<String>,
    ) -> TraceError {
        TraceError::Line {
            path: self.path.to_owned(),
            line,
            column: column.map(str::to_owned),
            message: message.into(),
        }
    }

    fn read(&self, text: &str) -> Result<Vec<TracedRun>, TraceError> {
        let mut csv = ::csv::ReaderBuilder::new()
            .has_headers(true)
            .from_reader(text.as_bytes());
        let names = csv
            .headers()
            .map_err(|e| self.file_error(format!("cannot read the header: {e}")))?
            .clone();
        if names.iter().all(str::is_empty) {
            return Err(self.file_error("the trace is empty: no header line"));
        }
        let header = self.header(&names)?;
        let mut runs: Vec<TracedRun> = Vec::new();
        let mut open: Option<OpenRun> = None;
        let mut ended: HashSet<String> = HashSet::new();
        for (index, record) in csv.records().enumerate() {
            let line = index as u64 + 2;
            let record = record.map_err(|e| {
                let line = e.position().map_or(line, |p| p.line());
                self.line_error(line, None, csv_error_message(&e))
            })?;
            let cells = Line {
                reader: self,
                header: &header,
                record: &record,
                line,
            };
            let law = cells.text("law").unwrap_or(DEFAULT_LAW).to_owned();
            if open.as_ref().is_none_or(|run| run.law != law) {
                if ended.contains(&law) {
                    return Err(self.line_error(
                        line,
                        Some("law"),
                        format!("run `{law}` already ended; a run's rows must stand together"),
                    ));
                }
                if let Some(run) = open.take() {
                    ended.insert(run.law.clone());
                    runs.push(self.close(run, &header)?);
                }
                open = Some(OpenRun {
                    law: law.clone(),
                    first_line: line,
                    rows: Vec::new(),
                    setpoint_n: cells.number_or("setpoint_n", self.scenario.setpoint_n())?,
                    end: None,
                });
            }
            let Some(run) = open.as_mut() else {
                unreachable!("a run was opened above")
            };
            self.add_row(run, &cells)?;
        }
        match open {
            Some(run) => runs.push(self.close(run, &header)?),
            None => return Err(self.file_error("the trace has a header but no rows")),
        }
        Ok(runs)
    }

    /// Checks the header: no unknown or repeated column, every required one, ground truth
    /// whole or absent.
    fn header(&self, names: &::csv::StringRecord) -> Result<Header, TraceError> {
        let mut index = HashMap::new();
        for (position, name) in names.iter().enumerate() {
            let Some(column) = known_columns().find(|c| c.name == name) else {
                return Err(self.file_error(unknown_column_message(name)));
            };
            if index.insert(column.name, position).is_some() {
                return Err(self.file_error(format!("column {name} appears twice")));
            }
        }
        let missing: Vec<&str> = COLUMNS
            .iter()
            .filter(|c| c.role == Role::Required && !index.contains_key(c.name))
            .map(|c| c.name)
            .collect();
        if !missing.is_empty() {
            return Err(self.file_error(format!(
                "no column {} (required: {})",
                missing.join(", "),
                required_columns().join(", ")
            )));
        }
        let all_truth = ground_truth_columns();
        let (truth, absent): (Vec<&str>, Vec<&str>) =
            all_truth.iter().partition(|name| index.contains_key(*name));
        if !truth.is_empty() && !absent.is_empty() {
            return Err(self.file_error(format!(
                "ground truth needs all of {}; {} missing",
                all_truth.join(", "),
                absent.join(", ")
            )));
        }
        Ok(Header {
            ground_truth: !truth.is_empty(),
            phase_given: index.contains_key("phase"),
            index,
        })
    }

    fn add_row(&self, run: &mut OpenRun, cells: &Line<'_>) -> Result<(), TraceError> {
        let line = cells.line;
        if let Some(name) = cells.text("scenario")
            && name != self.scenario.name()
        {
            return Err(self.line_error(
                line,
                Some("scenario"),
                format!(
                    "the trace is of scenario `{name}`, not `{}`",
                    self.scenario.name()
                ),
            ));
        }
        if run.end.is_some() {
            return Err(self.line_error(
                line,
                Some("end"),
                format!("run `{}` already ended on the line before", run.law),
            ));
        }
        if let Some(last) = run.rows.last()
            && last.phase.is_terminal()
        {
            return Err(self.line_error(
                line,
                Some("phase"),
                format!(
                    "run `{}` was already {} on the line before",
                    run.law,
                    last.phase.name()
                ),
            ));
        }
        let time_s = cells.number("time_s")?;
        if let Some(last) = run.rows.last()
            && time_s <= last.time_s
        {
            return Err(self.line_error(
                line,
                Some("time_s"),
                format!(
                    "{time_s} s does not increase (the line before: {} s)",
                    last.time_s
                ),
            ));
        }
        let tool_centre_t = Point3::new(
            cells.number("tool_x_m")?,
            cells.number("tool_y_m")?,
            cells.number_or("tool_z_m", self.scenario.tool_centre_height_m)?,
        );
        let outside_m = self
            .scenario
            .workpiece
            .contour()
            .signed_distance(tool_centre_t.xy());
        if outside_m > OUTSIDE_WALL_TOLERANCE_M {
            return Err(self.line_error(
                line,
                Some("tool_x_m"),
                format!(
                    "the tool centre ({:.3}, {:.3}) mm lies {:.3} mm outside the wall of scenario `{}`: is this a trace of another scenario?",
                    tool_centre_t.x * 1e3,
                    tool_centre_t.y * 1e3,
                    outside_m * 1e3,
                    self.scenario.name()
                ),
            ));
        }
        let force_t = Vector3::new(
            cells.number("force_x_n")?,
            cells.number("force_y_n")?,
            cells.number_or("force_z_n", 0.0)?,
        );
        let in_plane_n = force_t.xy().norm();
        let phase = if cells.header.phase_given {
            let text = cells.text("phase").unwrap_or("");
            PhaseKind::from_name(text).ok_or_else(|| {
                self.line_error(
                    line,
                    Some("phase"),
                    format!(
                        "`{text}` is not a phase (one of: {})",
                        PhaseKind::ALL.map(PhaseKind::name).join(", ")
                    ),
                )
            })?
        } else {
            self.inferred_phase(run.rows.last().map(|r| r.phase), in_plane_n)
        };
        let normal_force_n = cells.number_or("normal_force_n", in_plane_n)?;
        let force_direction = if in_plane_n > 0.0 {
            force_t.xy() / in_plane_n
        } else {
            Vector2::zeros()
        };
        let wall_normal_t = Vector2::new(
            cells.number_or("normal_x", force_direction.x)?,
            cells.number_or("normal_y", force_direction.y)?,
        );
        let (true_force_t, probe_centre_t) = if cells.header.ground_truth {
            (
                Vector3::new(
                    cells.number("true_force_x_n")?,
                    cells.number("true_force_y_n")?,
                    cells.number("true_force_z_n")?,
                ),
                Point3::new(
                    cells.number("probe_x_m")?,
                    cells.number("probe_y_m")?,
                    cells.number("probe_z_m")?,
                ),
            )
        } else {
            (Vector3::zeros(), Point3::origin())
        };
        let command_t = cells.command()?;
        let row = TraceRow {
            time_s,
            phase,
            tool_centre_t,
            force_t,
            normal_force_n,
            wall_normal_t,
            error_n: cells.number_or("error_n", run.setpoint_n - normal_force_n)?,
            normal_step_m: cells.number_or("step_m", 0.0)?,
            feed_m_s: cells.number_or("feed_m_s", 0.0)?,
            friction: FrictionEstimate {
                mu: cells.number_or("mu_estimate", 0.0)?,
                std_error: cells.optional_number("mu_std_error")?,
                samples: cells.count_or("mu_samples", 0)?,
                steering_mu: cells.number_or("mu_steering", 0.0)?,
            },
            stiffness: StiffnessEstimate {
                stiffness_n_per_m: cells.optional_number("stiffness_n_per_m")?,
                std_error_n_per_m: cells.optional_number("stiffness_std_error_n_per_m")?,
                samples: cells.count_or("stiffness_samples", 0)?,
                sure: cells.flag_or("stiffness_sure", false)?,
            },
            true_force_t,
            probe_centre_t,
            command_t,
        };
        run.rows.push(row);
        if let Some(end) = cells.text("end") {
            run.end = Some(parse_end(end).ok_or_else(|| {
                self.line_error(
                    line,
                    Some("end"),
                    format!(
                        "`{end}` is no run end (`loop closed`, `travel done`, `completed`, `{STOPPED}<reason>` or `{NOT_COMPLETED}<reason>`)"
                    ),
                )
            })?);
        }
        Ok(())
    }

    /// The phase the paper's law is in after a period with in-plane force `force_n`, N,
    /// following `previous`: in contact from the scenario's contact threshold on, until the
    /// force falls below its contact-lost level.
    fn inferred_phase(&self, previous: Option<PhaseKind>, force_n: f64) -> PhaseKind {
        let config = self.scenario.controller.config();
        match previous {
            Some(PhaseKind::Tracking) if force_n >= config.contact_lost_n => PhaseKind::Tracking,
            Some(PhaseKind::Tracking | PhaseKind::Recovering) => {
                if force_n >= config.contact_threshold_n {
                    PhaseKind::Tracking
                } else {
                    PhaseKind::Recovering
                }
            }
            _ if force_n >= config.contact_threshold_n => PhaseKind::Tracking,
            _ => PhaseKind::Approach,
        }
    }

    /// The run as read, its end as the trace states it or as its last phase implies.
    fn close(&self, mut run: OpenRun, header: &Header) -> Result<TracedRun, TraceError> {
        let (stated_end, implied_phase) = match run.end.take() {
            Some((end, phase)) => (Some(end), phase),
            None => (None, None),
        };
        if let (false, Some(phase), Some(last)) =
            (header.phase_given, implied_phase, run.rows.last_mut())
        {
            last.phase = phase;
        }
        let last = run
            .rows
            .last()
            .ok_or_else(|| self.line_error(run.first_line, None, "a run with no rows"))?;
        let end = stated_end.unwrap_or_else(|| match last.phase {
            PhaseKind::Finished => RunEnd::Recorded {
                completed: true,
                reason: None,
            },
            phase => RunEnd::Recorded {
                completed: false,
                reason: Some(format!(
                    "the trace ends in phase {} at t = {} s",
                    phase.name(),
                    last.time_s
                )),
            },
        });
        Ok(TracedRun {
            law: run.law,
            record: RunRecord {
                rows: run.rows,
                end,
                setpoint_n: run.setpoint_n,
                ground_truth: header.ground_truth,
            },
        })
    }
}

impl Line<'_> {
    /// The cell of `column`, unless the column is absent or the cell empty.
    fn text(&self, column: &str) -> Option<&str> {
        let position = *self.header.index.get(column)?;
        self.record
            .get(position)
            .map(str::trim)
            .filter(|s| !s.is_empty())
    }

    fn error(&self, column: &str, message: String) -> TraceError {
        self.reader.line_error(self.line, Some(column), message)
    }

    /// The finite number in `column`, or `None` if the column is absent or the cell empty.
    fn optional_number(&self, column: &str) -> Result<Option<f64>, TraceError> {
        let Some(text) = self.text(column) else {
            return Ok(None);
        };
        match text.parse::<f64>() {
            Ok(value) if value.is_finite() => Ok(Some(value)),
            Ok(_) => Err(self.error(column, format!("`{text}` is not a finite number"))),
            Err(_) => Err(self.error(column, format!("`{text}` is not a number"))),
        }
    }

    /// The commanded displacement of the row: all three of its cells, or none.
    fn command(&self) -> Result<Option<Vector3<f64>>, TraceError> {
        const AXES: [&str; 3] = ["command_x_m", "command_y_m", "command_z_m"];
        let cells = [
            self.optional_number(AXES[0])?,
            self.optional_number(AXES[1])?,
            self.optional_number(AXES[2])?,
        ];
        match cells {
            [Some(x), Some(y), Some(z)] => Ok(Some(Vector3::new(x, y, z))),
            [None, None, None] => Ok(None),
            _ => {
                let (given, missing): (Vec<_>, Vec<_>) =
                    AXES.iter().zip(cells).partition(|(_, cell)| cell.is_some());
                Err(self.error(
                    missing[0].0,
                    format!(
                        "is empty while {} is given: a command needs all of {}",
                        given[0].0,
                        AXES.join(", ")
                    ),
                ))
            }
        }
    }

    /// The finite number in `column`, which must be there.
    fn number(&self, column: &str) -> Result<f64, TraceError> {
        self.optional_number(column)?
            .ok_or_else(|| self.error(column, "is empty; it needs a number".to_owned()))
    }

    /// The finite number in `column`, or `default` if the column is absent or the cell empty.
    fn number_or(&self, column: &str, default: f64) -> Result<f64, TraceError> {
        Ok(self.optional_number(column)?.unwrap_or(default))
    }

    /// A 0/1 cell as a bool, `default` when absent.
    fn flag_or(&self, column: &str, default: bool) -> Result<bool, TraceError> {
        match self.text(column) {
            None => Ok(default),
            Some("0") => Ok(false),
            Some("1") => Ok(true),
            Some(text) => Err(self.error(column, format!("`{text}` is not 0 or 1"))),
        }
    }

    /// The whole number in `column`, or `default` if the column is absent or the cell empty.
    fn count_or(&self, column: &str, default: usize) -> Result<usize, TraceError> {
        let Some(text) = self.text(column) else {
            return Ok(default);
        };
        text.parse()
            .map_err(|_| self.error(column, format!("`{text}` is not a whole number >= 0")))
    }
}

/// The run end an `end` cell states, and the phase it implies for the run's last row (none
/// for an end that is not the controller's).
fn parse_end(cell: &str) -> Option<(RunEnd, Option<PhaseKind>)> {
    if let Some(reason) = FinishReason::ALL.into_iter().find(|r| r.name() == cell) {
        return Some((RunEnd::Finished(reason), Some(PhaseKind::Finished)));
    }
    let not_completed = |reason: &str| RunEnd::Recorded {
        completed: false,
        reason: Some(reason.to_owned()),
    };
    if cell == "completed" {
        let end = RunEnd::Recorded {
            completed: true,
            reason: None,
        };
        Some((end, Some(PhaseKind::Finished)))
    } else if let Some(reason) = cell.strip_prefix(STOPPED) {
        Some((not_completed(reason), Some(PhaseKind::Stopped)))
    } else {
        let reason = cell.strip_prefix(NOT_COMPLETED)?;
        Some((not_completed(reason), None))
    }
}

/// Every column a trace may hold: the trace's own, then the link's robot side's.
fn known_columns() -> impl Iterator<Item = &'static Column> {
    COLUMNS.iter().chain(&LINK_COLUMNS)
}

/// The required columns' names.
fn required_columns() -> Vec<&'static str> {
    COLUMNS
        .iter()
        .filter(|c| c.role == Role::Required)
        .map(|c| c.name)
        .collect()
}

/// Why `name` is not a column: another unit of a known one, or nothing known.
fn unknown_column_message(name: &str) -> String {
    let stem = |n: &str| {
        UNIT_SUFFIXES
            .iter()
            .find_map(|suffix| n.strip_suffix(suffix))
            .unwrap_or(n)
            .to_owned()
    };
    let wanted = stem(name);
    match known_columns().find(|c| stem(c.name) == wanted) {
        Some(known) => format!(
            "column {name}: this format takes {} (SI units: m, N, s); convert the column",
            known.name
        ),
        None => format!(
            "column {name} is not a trace column (the columns: {})",
            known_columns()
                .map(|c| c.name)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A CSV error's message without its position (the line is reported apart).
fn csv_error_message(error: &::csv::Error) -> String {
    match error.kind() {
        ::csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("{len} fields where the header has {expected_len}"),
        ::csv::ErrorKind::Utf8 { .. } => "not UTF-8 text".to_owned(),
        _ => error.to_string(),
    }
}
