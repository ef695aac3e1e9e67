//! `trace.csv`: one row per control period of every run of a scenario, for spreadsheets and
//! scripts. Forces in N, positions and steps in mm (the paper's unit, named in each column).

use std::io::Write;
use std::path::Path;

use crate::controller::Verdict;
use crate::output::{self, OutputError};
use crate::replay::LawRun;

/// The columns, in order.
pub const COLUMNS: [&str; 27] = [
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
    "normal_force_n",
    "normal_x",
    "normal_y",
    "mu_estimate",
    "mu_std_error",
    "mu_steering",
    "true_force_x_n",
    "true_force_y_n",
    "probe_x_mm",
    "probe_y_mm",
];

/// Writes every period of `runs` to `path` (atomically). Forces and positions are in the
/// workpiece (task) frame; `force_n` is the controlled in-plane magnitude; `step_mm` is the
/// normal step law's output (positive toward the wall); `compensated_*` is the rebuilt wall
/// point of in-contact periods of the loop, and `path_sample` the rejection filter's verdict
/// on it (`kept`, `rejected:<reason>`, or empty outside the loop's contact);
/// `normal_force_n` is the controlled force F·n̂ along the wall normal `normal_x/y` the
/// controller used (`force_n` without friction compensation), `mu_estimate` its friction
/// estimate, `mu_std_error` that estimate's standard error (empty before two sliding
/// samples) and `mu_steering` the μ that turned the normal (μ̂ once sure, the reading off
/// the first slide's start before, 0 before either); `true_force_*` and `probe_*` are the ground truth of the plant: the force the
/// wall exerted on the probe and where the probe's centre was.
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
                row.normal_force_n.to_string(),
                row.wall_normal_t.x.to_string(),
                row.wall_normal_t.y.to_string(),
                row.friction.mu.to_string(),
                row.friction
                    .std_error
                    .map_or(String::new(), |e| e.to_string()),
                row.friction.steering_mu.to_string(),
                row.true_force_t.x.to_string(),
                row.true_force_t.y.to_string(),
                mm(row.probe_centre_t.x),
                mm(row.probe_centre_t.y),
            ])?;
        }
    }
    writer.flush()
}

/// Metres as a millimetre string, shortest exact decimal of the scaled value.
fn mm(metres: f64) -> String {
    (metres * 1e3).to_string()
}
