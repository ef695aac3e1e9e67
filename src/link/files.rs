//! The link's own output files, each written atomically:
//! - robot side: `serve.json` (how serving ended, each session's summary and link counts)
//!   and `robot_trace.csv` (one row per period served: what was applied, or that the arm
//!   held, and what the state reported, in the trace format so that `score` reads it);
//! - controller side: `link.json` (each run's end and link counts), beside the outputs `run`
//!   writes.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use super::robot_side::{SessionEnd, SessionSummary};
use super::serving::ServeRecord;
use super::stats::LinkStats;
use crate::output::{self, OutputError};
use crate::trace::csv::NOT_COMPLETED;

/// `serve.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ServeReport<'a> {
    /// The scenario served.
    pub scenario: &'a str,
    /// The protocol version spoken.
    pub protocol_version: u16,
    /// The address served on.
    pub listen: String,
    /// `lockstep` or `real time ×pace`.
    pub pacing: String,
    /// The watchdog's periods.
    pub watchdog_periods: u32,
    /// Whether every run was served to its controller's bye.
    pub completed: bool,
    /// Why serving ended, one line.
    pub end: &'a str,
    /// Hellos refused.
    pub refused: &'a [String],
    /// Each session.
    pub sessions: Vec<SessionSummary>,
}

/// The columns of `robot_trace.csv`: the link's own ([`crate::trace::csv::LINK_COLUMNS`]:
/// what the robot side did), then the trace columns ([`crate::trace::csv::COLUMNS`]) of what
/// it measured, knows and applied, so that `score` scores the robot side's view of a run as
/// `run` scores its own. Its `command_*` is the displacement the robot side applied to the
/// arm: the controller's command, or while it held the decaying rest of the last one.
pub const ROBOT_TRACE_COLUMNS: [&str; 25] = [
    "run",
    "period",
    "applied",
    "answered",
    "missed_periods",
    "slipped",
    "scenario",
    "law",
    "time_s",
    "end",
    "tool_x_m",
    "tool_y_m",
    "tool_z_m",
    "force_x_n",
    "force_y_n",
    "force_z_n",
    "true_force_x_n",
    "true_force_y_n",
    "true_force_z_n",
    "probe_x_m",
    "probe_y_m",
    "probe_z_m",
    "command_x_m",
    "command_y_m",
    "command_z_m",
];

/// Writes `serve.json` and `robot_trace.csv` into `dir`.
pub fn write_serve(
    dir: &Path,
    report: &ServeReport<'_>,
    record: &ServeRecord,
) -> Result<(), OutputError> {
    output::write_atomically(&dir.join("robot_trace.csv"), |out| {
        write_robot_trace(out, report.scenario, record)
    })?;
    output::write_json(&dir.join("serve.json"), report)
}

/// The run's name in the robot trace: the robot side knows its index, not its law.
pub fn robot_run_law(run_index: u32) -> String {
    format!("run{run_index}")
}

/// The `end` cell of a session's last row: the controller's own words (its bye carries the
/// trace's `end` text), or why the robot side ended it.
fn robot_end_cell(end: &SessionEnd) -> String {
    match end {
        SessionEnd::Bye { reason, .. } => reason.clone(),
        other => format!("{NOT_COMPLETED}{}", other.describe()),
    }
}

fn write_robot_trace(
    out: &mut dyn Write,
    scenario: &str,
    record: &ServeRecord,
) -> std::io::Result<()> {
    let mut writer = ::csv::Writer::from_writer(out);
    writer.write_record(ROBOT_TRACE_COLUMNS)?;
    for session in &record.sessions {
        let last = session.rows.len().saturating_sub(1);
        for (index, row) in session.rows.iter().enumerate() {
            let end = if index == last {
                robot_end_cell(&session.end)
            } else {
                String::new()
            };
            let [tx, ty, tz] = row.truth.contact_force_t;
            let [px, py, pz] = row.truth.probe_centre_t;
            writer.write_record([
                session.run_index.to_string(),
                row.period.to_string(),
                row.answered.is_some().to_string(),
                row.answered.map_or_else(String::new, |a| a.to_string()),
                row.missed_periods.to_string(),
                row.slipped.to_string(),
                scenario.to_owned(),
                robot_run_law(session.run_index),
                row.time_s.to_string(),
                end,
                row.tool_centre_t.x.to_string(),
                row.tool_centre_t.y.to_string(),
                row.tool_centre_t.z.to_string(),
                row.force_t.x.to_string(),
                row.force_t.y.to_string(),
                row.force_t.z.to_string(),
                tx.to_string(),
                ty.to_string(),
                tz.to_string(),
                px.to_string(),
                py.to_string(),
                pz.to_string(),
                row.displacement_t.x.to_string(),
                row.displacement_t.y.to_string(),
                row.displacement_t.z.to_string(),
            ])?;
        }
    }
    writer.flush()
}

/// One run as `link.json` reports it.
#[derive(Debug, Clone, Serialize)]
pub struct LinkRun {
    /// The controller's name.
    pub controller: String,
    /// How the run ended, one line (`completed`, or the stop reason).
    pub end: String,
    /// Control periods run.
    pub periods: u64,
    /// The link's counts on the controller side.
    pub link: LinkStats,
}

/// `link.json`.
#[derive(Debug, Clone, Serialize)]
pub struct LinkReport<'a> {
    /// The scenario.
    pub scenario: &'a str,
    /// The protocol version spoken.
    pub protocol_version: u16,
    /// The robot side's address.
    pub connect: String,
    /// The controller side's watchdog periods.
    pub watchdog_periods: u32,
    /// Each run.
    pub runs: &'a [LinkRun],
}

/// Writes `link.json` at `path`.
pub fn write_link(path: &Path, report: &LinkReport<'_>) -> Result<(), OutputError> {
    output::write_json(path, report)
}
