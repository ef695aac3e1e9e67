//! `trace.csv`: one row per control period of every run of a scenario, for spreadsheets,
//! scripts and `scorbot-sim score`, which reads it back (see [`super::read`]).
//!
//! Every number is in SI units (named in its column) and written in the shortest form that
//! reads back to the same `f64`, so a trace scores to exactly the figures of the run that
//! wrote it. Positions and forces are in the task (workpiece) frame T.

use std::io::Write;
use std::path::Path;

use crate::controller::{PhaseKind, Verdict};
use crate::output::{self, OutputError};
use crate::replay::LawRun;
use crate::runner::RunEnd;
use crate::scenario::Scenario;

/// One column of the trace: its name, what it holds, and whether `score` needs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Column {
    /// The header, with its unit as the suffix (`_m`, `_n`, `_s`, `_m_s`).
    pub name: &'static str,
    /// What it holds, with its unit and frame.
    pub meaning: &'static str,
    /// What `score` does with it.
    pub role: Role,
    /// What its cells hold.
    pub kind: CellKind,
}

/// What a column's cells hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellKind {
    /// Words (possibly empty).
    Text,
    /// Numbers in the column's unit (possibly empty).
    Number,
    /// Counts.
    Count,
}

/// What `score` does with a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// It must be there.
    Required,
    /// It may be left out (or left empty on a row); the column's meaning says what stands in.
    Optional,
    /// Ground truth only a simulator has; without it the metrics that need it are left out.
    GroundTruth,
    /// Written by the rig from the rest; `score` recomputes it and ignores what is there.
    Derived,
}

impl Role {
    /// The role in words, for the docs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Required => "required",
            Self::Optional => "optional",
            Self::GroundTruth => "ground truth (optional)",
            Self::Derived => "written by the rig (ignored)",
        }
    }
}

const fn column(name: &'static str, role: Role, meaning: &'static str) -> Column {
    Column {
        name,
        meaning,
        role,
        kind: CellKind::Number,
    }
}

const fn text(name: &'static str, role: Role, meaning: &'static str) -> Column {
    Column {
        kind: CellKind::Text,
        ..column(name, role, meaning)
    }
}

const fn count(name: &'static str, role: Role, meaning: &'static str) -> Column {
    Column {
        kind: CellKind::Count,
        ..column(name, role, meaning)
    }
}

/// The columns, in the order `run` writes them. A trace made elsewhere may hold them in any
/// order, and leave out every one that is not [`Role::Required`].
pub const COLUMNS: [Column; 40] = [
    text(
        "scenario",
        Role::Optional,
        "the scenario's name; `score` refuses a trace of another scenario",
    ),
    text(
        "law",
        Role::Optional,
        "the controller's name; consecutive rows of one name are one run (default: one run named `trace`)",
    ),
    column(
        "time_s",
        Role::Required,
        "time stamp of the measurement, s; increasing within a run",
    ),
    text(
        "phase",
        Role::Optional,
        "the controller's phase after the update: approach, tracking, recovering, finished or stopped; the path is rebuilt from the tracking rows (default: the paper's rule on the in-plane |F|, tracking from the scenario's contact_threshold_n until it falls below contact_lost_n, the last row finished or stopped as `end` says)",
    ),
    text(
        "end",
        Role::Optional,
        "on a run's last row, how it ended: `loop closed`, `travel done` or `completed`, `stopped: <reason>` (the controller's safety stop), `not completed: <reason>` (any other end); empty elsewhere (default: completed if the last phase is finished)",
    ),
    column(
        "setpoint_n",
        Role::Optional,
        "the contact-force set point, N (default: the scenario's)",
    ),
    column(
        "tool_x_m",
        Role::Required,
        "measured tool-centre position, x, m, T",
    ),
    column(
        "tool_y_m",
        Role::Required,
        "measured tool-centre position, y, m, T",
    ),
    column(
        "tool_z_m",
        Role::Optional,
        "measured tool-centre position, z, m, T (default: the scenario's tool-centre height)",
    ),
    column(
        "force_x_n",
        Role::Required,
        "measured force on the tool, x, N, T",
    ),
    column(
        "force_y_n",
        Role::Required,
        "measured force on the tool, y, N, T",
    ),
    column(
        "force_z_n",
        Role::Optional,
        "measured force on the tool, z, N, T (default 0)",
    ),
    column(
        "normal_force_n",
        Role::Optional,
        "the controlled force F·n̂ along the wall normal the controller used, N (default: the in-plane |F|)",
    ),
    column(
        "normal_x",
        Role::Optional,
        "the wall normal the controller used, x (unit, from the wall into the pocket, T; zero before contact; default: the force's direction)",
    ),
    column(
        "normal_y",
        Role::Optional,
        "the wall normal the controller used, y (as normal_x)",
    ),
    column(
        "error_n",
        Role::Optional,
        "force error e = F_set − F_n, N (default: setpoint_n − normal_force_n)",
    ),
    column(
        "step_m",
        Role::Optional,
        "the normal step of the period, m, positive toward the wall (default 0)",
    ),
    column(
        "feed_m_s",
        Role::Optional,
        "the tangential feed of the period, m/s (default 0)",
    ),
    column(
        "command_x_m",
        Role::Optional,
        "the tool displacement commanded over the period that starts at this row, x, m, T: what was asked of the arm (give all three or none; default empty: not recorded)",
    ),
    column(
        "command_y_m",
        Role::Optional,
        "the commanded displacement, y, m, T (as command_x_m)",
    ),
    column(
        "command_z_m",
        Role::Optional,
        "the commanded displacement, z, m, T (as command_x_m)",
    ),
    column(
        "mu_estimate",
        Role::Optional,
        "the controller's friction estimate μ̂ (default 0)",
    ),
    column(
        "mu_std_error",
        Role::Optional,
        "μ̂'s standard error; empty before two sliding samples (default empty)",
    ),
    count(
        "mu_samples",
        Role::Optional,
        "sliding samples behind μ̂ (default 0)",
    ),
    column(
        "mu_steering",
        Role::Optional,
        "the μ that turned the normal: μ̂ once sure, the reading off the first slide's start before, 0 before either (default 0)",
    ),
    column(
        "stiffness_n_per_m",
        Role::Optional,
        "the controller's contact-stiffness estimate k̂, N/m; empty before any stretch of wall has counted (default empty)",
    ),
    column(
        "stiffness_std_error_n_per_m",
        Role::Optional,
        "k̂'s standard error, N/m (default empty)",
    ),
    count(
        "stiffness_samples",
        Role::Optional,
        "samples behind k̂ (default 0)",
    ),
    count(
        "stiffness_sure",
        Role::Optional,
        "1 from the period k̂ became sure on, else 0 (default 0); the last row's k̂, if sure, is the stiffness `estimated` compensation uses",
    ),
    column(
        "compensated_x_m",
        Role::Derived,
        "the rebuilt wall point of a tracking row of the loop, x, m, T",
    ),
    column(
        "compensated_y_m",
        Role::Derived,
        "the rebuilt wall point of a tracking row of the loop, y, m, T",
    ),
    text(
        "path_sample",
        Role::Derived,
        "the rejection filter's verdict on that point: kept, rejected:<reason>, or empty outside the loop's contact",
    ),
    column(
        "true_force_x_n",
        Role::GroundTruth,
        "the force the wall exerted on the probe, x, N, T",
    ),
    column(
        "true_force_y_n",
        Role::GroundTruth,
        "the force the wall exerted on the probe, y, N, T",
    ),
    column(
        "true_force_z_n",
        Role::GroundTruth,
        "the force the wall exerted on the probe, z, N, T",
    ),
    column(
        "probe_x_m",
        Role::GroundTruth,
        "where the probe's centre really was, x, m, T",
    ),
    column(
        "probe_y_m",
        Role::GroundTruth,
        "where the probe's centre really was, y, m, T",
    ),
    column(
        "probe_z_m",
        Role::GroundTruth,
        "where the probe's centre really was, z, m, T",
    ),
    column(
        "force_n",
        Role::Derived,
        "the in-plane magnitude |F| of the measured force, N",
    ),
    column(
        "path_error_m",
        Role::Derived,
        "the kept rebuilt point's distance to the exact wall, m (empty where no point was kept)",
    ),
];

/// The columns the robot side of the link (`serve`) writes into `robot_trace.csv` besides
/// the trace's own (scenario, law, time, end, the measured tool centre and force, the ground
/// truth, the command it applied): what it did each period. `score` reads a robot trace and
/// ignores these.
pub const LINK_COLUMNS: [Column; 6] = [
    count(
        "run",
        Role::Derived,
        "the run's index among the scenario's controllers",
    ),
    count(
        "period",
        Role::Derived,
        "the period, the sequence number of its state",
    ),
    text(
        "applied",
        Role::Derived,
        "whether a command was applied (`false`: the arm held)",
    ),
    count(
        "answered",
        Role::Derived,
        "the state the applied command answered (empty when the arm held)",
    ),
    count(
        "missed_periods",
        Role::Derived,
        "periods in a row without a valid command, this one included",
    ),
    text(
        "slipped",
        Role::Derived,
        "whether the paced schedule slipped this period because the robot side ran late",
    ),
];

/// The `end` cell of a run's last row: `loop closed` or `travel done` (`completed` where the
/// trace it was read from did not say which), `stopped: <reason>` after the controller's
/// safety stop, `not completed: <reason>` for any other end (the time limit, the hardware, a
/// controller the rig stopped).
pub fn end_cell(run: &LawRun) -> String {
    end_text(&run.record.end, run.record.rows.last().map(|row| row.phase))
}

/// The `end` cell of a run that ended with `end`, its last row in phase `last_phase`.
pub fn end_text(end: &RunEnd, last_phase: Option<PhaseKind>) -> String {
    match end.stop_reason() {
        None => end.finish_name().unwrap_or("completed").to_owned(),
        Some(reason) if last_phase == Some(PhaseKind::Stopped) => format!("{STOPPED}{reason}"),
        Some(reason) => format!("{NOT_COMPLETED}{reason}"),
    }
}

/// How the `end` cell of a run the controller stopped begins.
pub const STOPPED: &str = "stopped: ";

/// How the `end` cell of a run that missed its goal otherwise begins.
pub const NOT_COMPLETED: &str = "not completed: ";

/// Writes every period of `runs` of `scenario` to `path` (atomically).
pub fn write(path: &Path, scenario: &Scenario, runs: &[LawRun]) -> Result<(), OutputError> {
    output::write_atomically(path, |out| write_rows(out, scenario, runs))
}

fn write_rows(out: &mut dyn Write, scenario: &Scenario, runs: &[LawRun]) -> std::io::Result<()> {
    let mut writer = ::csv::Writer::from_writer(out);
    writer.write_record(COLUMNS.iter().map(|c| c.name))?;
    for row in rows(scenario, runs) {
        writer.write_record(row.iter().map(Cell::text))?;
    }
    writer.flush()
}

/// One cell of the trace, typed: what `trace.csv` writes as text, and what the Python
/// package hands over as arrays.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// Words: a name, a phase, an end, a verdict (possibly empty).
    Text(String),
    /// A number in its column's unit.
    Number(f64),
    /// A count.
    Count(u64),
    /// No value on this row (no kept point, no ground truth, no standard error yet).
    Empty,
}

impl Cell {
    /// The cell as `trace.csv` writes it: numbers in the shortest form that reads back to
    /// the same `f64`, an empty cell as nothing.
    pub fn text(&self) -> String {
        match self {
            Self::Text(text) => text.clone(),
            Self::Number(value) => value.to_string(),
            Self::Count(count) => count.to_string(),
            Self::Empty => String::new(),
        }
    }
}

/// Every period of `runs` of `scenario` as the trace's rows, one cell per column of
/// [`COLUMNS`], in order.
pub fn rows(scenario: &Scenario, runs: &[LawRun]) -> Vec<[Cell; COLUMNS.len()]> {
    let contour = scenario.workpiece.contour();
    let mut rows = Vec::with_capacity(runs.iter().map(|r| r.record.rows.len()).sum());
    for run in runs {
        let mut samples = run.path.samples.iter().peekable();
        let truth = run.record.ground_truth;
        let last = run.record.rows.len().saturating_sub(1);
        for (index, row) in run.record.rows.iter().enumerate() {
            let sample = samples.next_if(|s| s.row == index);
            let compensated = sample.and_then(|s| s.compensated_t);
            let verdict = sample.map_or(String::new(), |s| match s.verdict {
                Verdict::Kept => "kept".to_owned(),
                Verdict::Rejected(reason) => format!("rejected:{}", reason.name()),
            });
            let kept = sample.and_then(|s| s.kept_point());
            let path_error = kept.map(|p| contour.closest_point(p).distance);
            let end = if index == last {
                end_cell(run)
            } else {
                String::new()
            };
            let number = Cell::Number;
            let optional = |value: Option<f64>| value.map_or(Cell::Empty, Cell::Number);
            let truth_cell = |value: f64| optional(truth.then_some(value));
            rows.push([
                Cell::Text(scenario.name().to_owned()),
                Cell::Text(run.law.clone()),
                number(row.time_s),
                Cell::Text(row.phase.name().to_owned()),
                Cell::Text(end),
                number(run.record.setpoint_n),
                number(row.tool_centre_t.x),
                number(row.tool_centre_t.y),
                number(row.tool_centre_t.z),
                number(row.force_t.x),
                number(row.force_t.y),
                number(row.force_t.z),
                number(row.normal_force_n),
                number(row.wall_normal_t.x),
                number(row.wall_normal_t.y),
                number(row.error_n),
                number(row.normal_step_m),
                number(row.feed_m_s),
                optional(row.command_t.map(|c| c.x)),
                optional(row.command_t.map(|c| c.y)),
                optional(row.command_t.map(|c| c.z)),
                number(row.friction.mu),
                optional(row.friction.std_error),
                Cell::Count(row.friction.samples as u64),
                number(row.friction.steering_mu),
                optional(row.stiffness.stiffness_n_per_m),
                optional(row.stiffness.std_error_n_per_m),
                Cell::Count(row.stiffness.samples as u64),
                Cell::Count(u64::from(row.stiffness.sure)),
                optional(compensated.map(|p| p.x)),
                optional(compensated.map(|p| p.y)),
                Cell::Text(verdict),
                truth_cell(row.true_force_t.x),
                truth_cell(row.true_force_t.y),
                truth_cell(row.true_force_t.z),
                truth_cell(row.probe_centre_t.x),
                truth_cell(row.probe_centre_t.y),
                truth_cell(row.probe_centre_t.z),
                number(row.force_t.xy().norm()),
                optional(path_error),
            ]);
        }
    }
    rows
}
