//! `scorbot-sim run`: one scenario on its plant, scored against the exact contour, its
//! outputs written into a folder.

use std::path::Path;

use indicatif::{ProgressBar, ProgressStyle};

use super::outputs::{self, ReplayError, Viewer};
use super::stdout::{out, outln};
use crate::replay::LawRun;
use crate::scenario::Scenario;

/// Runs `scenario` into `dir`, prints each run's summary and the files written, and returns
/// whether every run met its goal.
pub fn run(scenario: &Scenario, dir: &Path, viewer: &Viewer) -> Result<bool, ReplayError> {
    let progress = ProgressBar::new_spinner().with_style(
        ProgressStyle::with_template("{spinner} {prefix} {msg} [{elapsed}]")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    progress.set_prefix(scenario.name().to_owned());
    let replayed = outputs::replay_into(scenario, dir, viewer, &progress, None);
    progress.finish_and_clear();
    let replayed = replayed?;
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
    Ok(replayed.runs.iter().all(|r| r.metrics.completed))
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
    text += &format!(
        "  outcome           {outcome} at t = {:.2} s ({} periods, {} physics steps, {:.2} s wall, {:.0}x real time)\n",
        m.sim_time_s,
        m.control_periods,
        run.physics_steps,
        run.wall_time_s,
        run.real_time_factor()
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
    for (name, f) in &m.features {
        text += &format!(
            "  feature {name:<9} force {:.3}–{:.3} N, RMS error {:.4} N, path max {:.4} mm\n",
            f.min_force_n, f.peak_force_n, f.rms_error_n, f.path_max_error_mm
        );
    }
    text
}
