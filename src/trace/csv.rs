//! `trace.csv`: one row per control period of every run of a scenario, for spreadsheets and
//! scripts. Forces in N, positions and steps in mm (the paper's unit, named in each column).

use std::io::Write;
use std::path::Path;

use crate::controller::Verdict;
use crate::output::{self, OutputError};
use crate::replay::LawRun;

/// The columns, in order.
pub const COLUMNS: [&str; 17] = [
    "law",
    "time_s",
    "phase",
    "force_x_n",
    "force_y_n",
    "force_z_n",
    "force_n",
    "setpoint_n",
    "error_n",
    "step_mm",
    "feed_mm_s",
    "tool_x_mm",
    "tool_y_mm",
    "tool_z_mm",
    "compensated_x_mm",
    "compensated_y_mm",
    "path_sample",
];

/// Writes every period of `runs` to `path` (atomically). Forces and positions are in the
/// workpiece (task) frame; `force_n` is the controlled in-plane magnitude; `step_mm` is the
/// normal step law's output (positive toward the wall); `compensated_*` is the rebuilt wall
/// point of in-contact periods of the loop, and `path_sample` the rejection filter's verdict
/// on it (`kept`, `rejected:<reason>`, or empty outside the loop's contact).
pub fn write(path: &Path, runs: &[LawRun]) -> Result<(), OutputError> {
    output::write_atomically(path, |out| write_rows(out, runs))
}

fn write_rows(out: &mut dyn Write, runs: &[LawRun]) -> std::io::Result<()> {
    let mut writer = ::csv::Writer::from_writer(out);
    writer.write_record(COLUMNS)?;
    for run in runs {
        let mut samples = run.path.samples.iter().peekable();
        for (index, row) in run.record.rows.iter().enumerate() {
            let sample = samples.next_if(|s| s.row == index);
            let (compensated_x, compensated_y) = sample
                .and_then(|s| s.compensated_t)
                .map_or((String::new(), String::new()), |p| (mm(p.x), mm(p.y)));
            let verdict = sample.map_or(String::new(), |s| match s.verdict {
                Verdict::Kept => "kept".to_owned(),
                Verdict::Rejected(reason) => format!("rejected:{}", reason.name()),
            });
            writer.write_record([
                run.law.to_owned(),
                row.time_s.to_string(),
                row.phase.name().to_owned(),
                row.force_t.x.to_string(),
                row.force_t.y.to_string(),
                row.force_t.z.to_string(),
                row.contact_force_n().to_string(),
                run.record.setpoint_n.to_string(),
                row.error_n.to_string(),
                mm(row.normal_step_m),
                mm(row.feed_m_s),
                mm(row.tool_centre_t.x),
                mm(row.tool_centre_t.y),
                mm(row.tool_centre_t.z),
                compensated_x,
                compensated_y,
                verdict,
            ])?;
        }
    }
    writer.flush()
}

/// Metres as a millimetre string, shortest exact decimal of the scaled value.
fn mm(metres: f64) -> String {
    (metres * 1e3).to_string()
}
