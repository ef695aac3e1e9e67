//! `scorbot-sim run`: one scenario on its plant, scored against the exact contour, its
//! outputs written into a folder.

use std::path::Path;

use indicatif::{ProgressBar, ProgressStyle};

use super::outputs::{self, ReplayError, Replayed, Viewer};
use super::stdout::{out, outln};
use crate::controller::StiffnessSource;
use crate::replay::{ControllerSource, LawRun};
use crate::report::StiffnessStats;
use crate::scenario::Scenario;

/// Runs `scenario` with the controllers `source` makes into `dir`, prints each run's summary
/// and the files written, and returns whether every run met its goal.
pub fn run(
    scenario: &Scenario,
    source: &dyn ControllerSource,
    dir: &Path,
    viewer: &Viewer,
) -> Result<bool, ReplayError> {
    let progress = ProgressBar::new_spinner().with_style(
        ProgressStyle::with_template("{spinner} {prefix} {msg} [{elapsed}]")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    progress.set_prefix(scenario.name().to_owned());
    let replayed = outputs::replay_into(scenario, source, dir, viewer, &progress, None);
    progress.finish_and_clear();
    let replayed = replayed?;
    print_replayed(scenario, dir, &replayed);
    Ok(replayed.runs.iter().all(|r| r.metrics.completed))
}

/// Prints each run's summary and the files written into `dir`.
pub(super) fn print_replayed(scenario: &Scenario, dir: &Path, replayed: &Replayed) {
    if let Some(note) = closing_note(scenario) {
        outln!("{note}");
    }
    for run in &replayed.runs {
        out!("{}", summary(scenario, run));
    }
    outln!("  outputs in {}:", dir.display());
    for file in &replayed.files {
        let name = file.file_name().map_or_else(
            || file.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        outln!("    {name}");
    }
}

/// What closing the scenario's contour onto its start changed, when its segments left a gap
/// (at most 1 µm): one line naming the lines and the changes, µm.
fn closing_note(scenario: &Scenario) -> Option<String> {
    let closing = scenario.workpiece.contour().closing();
    if closing.changes.is_empty() {
        return None;
    }
    let changes: Vec<String> = closing
        .changes
        .iter()
        .map(|c| format!("segments[{}].line_mm {:+.4} µm", c.index, c.delta * 1e6))
        .collect();
    Some(format!(
        "note: {}: workpiece.segments end {:.4} µm from the start; closed by {}",
        scenario.path.display(),
        closing.gap * 1e6,
        changes.join(", ")
    ))
}

/// With the stiffness identified online: the estimate against the plant's, and the stiffness
/// the path was rebuilt with (the stated fallback when the estimate never became sure).
fn stiffness_line(s: &StiffnessStats) -> Option<String> {
    if s.source != StiffnessSource::Estimated.name() {
        return None;
    }
    let estimate = match (
        s.estimate_n_per_mm,
        s.estimate_std_error_n_per_mm,
        s.estimate_error_percent,
    ) {
        (Some(k), Some(se), Some(error)) => format!(
            "k̂ {k:.4} ± {se:.4} N/mm ({error:+.2} % against the plant's {} N/mm)",
            s.true_n_per_mm
        ),
        (Some(k), _, _) => format!("k̂ {k:.4} N/mm"),
        _ => "no estimate".to_owned(),
    };
    let used = match s.time_to_sure_s {
        Some(t) if s.sure => format!(
            "sure {t:.2} s after first contact; the path used {:.4} N/mm",
            s.used_n_per_mm
        ),
        _ => format!(
            "never sure; the path used the believed {} N/mm",
            s.used_n_per_mm
        ),
    };
    Some(format!("  stiffness         {estimate}, {used}\n"))
}

/// A short, human-readable summary of a run.
pub(super) fn summary(scenario: &Scenario, run: &LawRun) -> String {
    let m = &run.metrics;
    let plant = scenario.spec.plant.kind.description();
    let mut text = format!(
        "scenario {} ({} law, {plant}, k = {:.0} N/m)\n",
        scenario.name(),
        run.law,
        scenario.stiffness_n_per_m
    );
    let outcome = match &m.stop_reason {
        None => "completed".to_owned(),
        Some(reason) => format!("NOT completed: {reason}"),
    };
    let cost = match run.cost {
        Some(cost) => format!(
            ", {} physics steps, {:.2} s wall, {:.0}x real time",
            cost.physics_steps,
            cost.wall_time_s,
            run.real_time_factor().unwrap_or_default()
        ),
        None => ", scored from a trace".to_owned(),
    };
    text += &format!(
        "  outcome           {outcome} at t = {:.2} s ({} periods{cost})\n",
        m.sim_time_s, m.control_periods,
    );
    if let Some(fc) = &m.first_contact {
        text += &format!(
            "  first contact     t = {:.2} s, peak {:.3} N (overshoot {:.3} N)\n",
            fc.time_s, fc.peak_force_n, fc.overshoot_n
        );
    }
    text += &format!(
        "  force             set point {:.4} N, RMS error {:.4} N, max |error| {:.4} N, mean {:.4} N\n",
        m.force_setpoint_n, m.force.rms_error_n, m.force.max_abs_error_n, m.force.mean_n
    );
    text += &format!(
        "  walls             RMS error {:.4} N, max |error| {:.4} N\n",
        m.walls.rms_error_n, m.walls.max_abs_error_n
    );
    text += &format!(
        "  contact losses    {} ({:.3} s)\n",
        m.contact_loss.count, m.contact_loss.total_s
    );
    text += &format!(
        "  path              RMS {:.4} mm, max {:.4} mm; away from sharp corners RMS {:.4} mm, max {:.4} mm; {} samples, {} rejected\n",
        m.path.rms_error_mm,
        m.path.max_error_mm,
        m.path.rms_error_away_from_sharp_corners_mm,
        m.path.max_error_away_from_sharp_corners_mm,
        m.path.samples,
        m.path.rejected
    );
    if let Some(line) = stiffness_line(&m.stiffness) {
        text += &line;
    }
    for (name, f) in &m.features {
        text += &format!(
            "  feature {name:<9} force {:.3}–{:.3} N, RMS error {:.4} N, path max {:.4} mm\n",
            f.min_force_n, f.peak_force_n, f.rms_error_n, f.path_max_error_mm
        );
    }
    text
}
