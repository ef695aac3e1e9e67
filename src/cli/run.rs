//! `scorbot-sim run`: one scenario on its plant, scored against the exact contour.

use crate::plant::SpringWallPlant;
use crate::report::{self, Metrics};
use crate::runner::{self, RunRecord};
use crate::scenario::{PlantKind, Scenario};
use crate::world::{World, WorldError};

/// Runs `scenario`, prints its summary, and returns whether it met its goal; an error if
/// the world could not be built from the scenario.
pub fn run(scenario: &Scenario) -> Result<bool, WorldError> {
    let mut controller = scenario.controller.clone();
    let (record, plant_name) = match scenario.spec.plant.kind {
        PlantKind::Ideal => {
            let mut plant = SpringWallPlant::new(
                scenario.workpiece.contour().clone(),
                scenario.stiffness_n_per_m,
                scenario.tool_radius_m,
                scenario.start_t,
            );
            let record = runner::run(&mut controller, &mut plant, scenario.max_duration_s);
            (record, "ideal spring plant")
        }
        PlantKind::Rapier => {
            let mut world = World::new(
                scenario.world_config(),
                &scenario.workpiece,
                scenario.tool_start_t(),
            )?;
            let record: RunRecord =
                runner::run(&mut controller, &mut world, scenario.max_duration_s);
            (record, "rapier world")
        }
    };
    let metrics = report::compute(
        &record,
        &scenario.workpiece,
        &scenario.filter,
        &scenario.compensation,
    );
    print!(
        "{}",
        summary(scenario, controller.step_law().name(), plant_name, &metrics)
    );
    Ok(metrics.completed)
}

/// A short, human-readable summary of a run.
fn summary(scenario: &Scenario, law: &str, plant: &str, m: &Metrics) -> String {
    let mut text = format!(
        "scenario {} ({law} law, {plant}, k = {:.0} N/m)\n",
        scenario.name(),
        scenario.stiffness_n_per_m
    );
    let outcome = match &m.stop_reason {
        None => "completed".to_owned(),
        Some(reason) => format!("NOT completed: {reason}"),
    };
    text += &format!(
        "  outcome           {outcome} at t = {:.2} s ({} periods)\n",
        m.sim_time_s, m.control_periods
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
