//! The traces an identification fits on and judges with: each run of each file, read as a
//! trace of the cell's scenario, with the commands the open-loop replay sends again.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use super::IdentifyError;
use crate::runner::{RunRecord, TraceRow};
use crate::scenario::Scenario;
use crate::trace::read;

/// The fewest control periods a trace must hold: enough rows for the residuals to outnumber
/// any set of fitted keys many times over.
pub const MIN_PERIODS: usize = 50;

/// One recorded run.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The trace file.
    pub file: PathBuf,
    /// The run's law, as its `law` column names it.
    pub law: String,
    /// Its periods, each with its command, and how it ended.
    pub record: RunRecord,
}

impl Recording {
    /// What the report calls it: the file, and the law when the file holds several runs.
    pub fn label(&self) -> String {
        format!("{} ({})", self.file.display(), self.law)
    }

    /// Its periods.
    pub fn rows(&self) -> &[TraceRow] {
        &self.record.rows
    }

    /// Each period's commanded tool displacement, task frame, m.
    pub fn commands(&self) -> Vec<Vector3<f64>> {
        self.rows()
            .iter()
            .map(|row| row.command_t.unwrap_or_else(Vector3::zeros))
            .collect()
    }
}

/// Every run of the trace `path` as a trace of `scenario`; `field` is the identification
/// file's field that names it (`training[0]`), for errors.
pub fn load(
    spec_path: &Path,
    field: &str,
    path: &Path,
    scenario: &Scenario,
) -> Result<Vec<Recording>, IdentifyError> {
    let bad = |message: String| IdentifyError::Trace {
        spec: spec_path.to_owned(),
        field: field.to_owned(),
        message,
    };
    let runs = read::read(path, scenario).map_err(|error| bad(error.to_string()))?;
    runs.into_iter()
        .map(|run| {
            let rows = &run.record.rows;
            if rows.iter().any(|row| row.command_t.is_none()) {
                return Err(bad(format!(
                    "{}: no command columns (command_x_m, command_y_m, command_z_m): identify \
                     replays what was asked of the arm",
                    path.display()
                )));
            }
            if rows.len() < MIN_PERIODS {
                return Err(bad(format!(
                    "{}: run `{}` holds {} control periods; identify needs at least {MIN_PERIODS}",
                    path.display(),
                    run.law,
                    rows.len()
                )));
            }
            Ok(Recording {
                file: path.to_owned(),
                law: run.law,
                record: run.record,
            })
        })
        .collect()
}
