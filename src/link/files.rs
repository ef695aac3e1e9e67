//! The link's own output files, each written atomically:
//! - robot side: `serve.json` (how serving ended, each session's summary and link counts)
//!   and `robot_trace.csv` (one row per period served: what was applied, or that the arm
//!   held);
//! - controller side: `link.json` (each run's end and link counts), beside the outputs `run`
//!   writes.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use super::robot_side::SessionSummary;
use super::serving::ServeRecord;
use super::stats::LinkStats;
use crate::output::{self, OutputError};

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

/// The columns of `robot_trace.csv`.
pub const ROBOT_TRACE_COLUMNS: [&str; 9] = [
    "run",
    "period",
    "time_s",
    "applied",
    "answered",
    "missed_periods",
    "slipped",
    "dx_mm",
    "dy_mm",
];

/// Writes `serve.json` and `robot_trace.csv` into `dir`.
pub fn write_serve(
    dir: &Path,
    report: &ServeReport<'_>,
    record: &ServeRecord,
) -> Result<(), OutputError> {
    output::write_atomically(&dir.join("robot_trace.csv"), |out| {
        write_robot_trace(out, record)
    })?;
    write_json(&dir.join("serve.json"), report)
}

fn write_robot_trace(out: &mut dyn Write, record: &ServeRecord) -> std::io::Result<()> {
    let mut writer = ::csv::Writer::from_writer(out);
    writer.write_record(ROBOT_TRACE_COLUMNS)?;
    for session in &record.sessions {
        for row in &session.rows {
            writer.write_record([
                session.run_index.to_string(),
                row.period.to_string(),
                row.time_s.to_string(),
                row.answered.is_some().to_string(),
                row.answered.map_or_else(String::new, |a| a.to_string()),
                row.missed_periods.to_string(),
                row.slipped.to_string(),
                (row.displacement_t.x * 1e3).to_string(),
                (row.displacement_t.y * 1e3).to_string(),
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
    write_json(path, report)
}

fn write_json(path: &Path, value: &impl Serialize) -> Result<(), OutputError> {
    output::write_atomically(path, |out| {
        serde_json::to_writer_pretty(&mut *out, value).map_err(std::io::Error::other)?;
        writeln!(out)
    })
}
