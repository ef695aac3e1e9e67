//! What each imperfection of a real arm does to a scenario's law (`scorbot-sim
//! drive-effects`): the scenario on the ideal arm, then with each effect of a `[drive]`
//! preset alone (latency, servos, encoder counts, D/A steps, joint give, backlash), then with
//! the whole preset, each replayed on its own plant and scored by the same metrics as `run`.
//! An engineer readying a law for a real arm reads off which effect it does not survive.

use serde::Serialize;

use crate::replay;
use crate::scenario::{DrivePreset, DriveSpec, Scenario};

/// One effect of a preset: a name and the part of the preset's `[drive]` values it keeps.
#[derive(Debug, Clone, Copy)]
struct Effect {
    name: &'static str,
    keep: fn(&DriveSpec) -> DriveSpec,
}

/// The effects, each alone, in the order the table shows them. Give and backlash keep the
/// motors' inertia, without which a transmission cannot be apart from its motor; backlash
/// keeps the give, the stiffness where its dead band closes.
const EFFECTS: [Effect; 6] = [
    Effect {
        name: "latency (command and sensor delays, jitter)",
        keep: |p| DriveSpec {
            command_delay_ms: p.command_delay_ms,
            command_jitter_ms: p.command_jitter_ms,
            sensor_delay_ms: p.sensor_delay_ms,
            sensor_jitter_ms: p.sensor_jitter_ms,
            ..DriveSpec::default()
        },
    },
    Effect {
        name: "servos (bandwidth, motor inertia, limits, trip)",
        keep: |p| DriveSpec {
            servo_bandwidth_hz: p.servo_bandwidth_hz,
            servo_damping_ratio: p.servo_damping_ratio,
            motor_inertia_kg_m2: p.motor_inertia_kg_m2,
            max_torque_n_m: p.max_torque_n_m,
            max_rate_deg_s: p.max_rate_deg_s,
            following_error_trip_deg: p.following_error_trip_deg,
            ..DriveSpec::default()
        },
    },
    Effect {
        name: "encoder counts",
        keep: |p| DriveSpec {
            encoder_counts: p.encoder_counts,
            ..DriveSpec::default()
        },
    },
    Effect {
        name: "D/A steps",
        keep: |p| DriveSpec {
            dac_bits: p.dac_bits,
            ..DriveSpec::default()
        },
    },
    Effect {
        name: "joint give",
        keep: |p| DriveSpec {
            motor_inertia_kg_m2: p.motor_inertia_kg_m2,
            joint_stiffness_n_m_per_rad: p.joint_stiffness_n_m_per_rad,
            joint_damping_ratio: p.joint_damping_ratio,
            ..DriveSpec::default()
        },
    },
    Effect {
        name: "backlash (with the give)",
        keep: |p| DriveSpec {
            motor_inertia_kg_m2: p.motor_inertia_kg_m2,
            joint_stiffness_n_m_per_rad: p.joint_stiffness_n_m_per_rad,
            joint_damping_ratio: p.joint_damping_ratio,
            backlash_deg: p.backlash_deg,
            ..DriveSpec::default()
        },
    },
];

/// One row: the scenario's first law on the arm with `arm` on.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EffectRow {
    /// What is on: `ideal arm`, an effect alone, or `the whole preset`.
    pub arm: String,
    /// Whether the run met its goal.
    pub completed: bool,
    /// Why not, if it did not (or why it could not run).
    pub stop_reason: Option<String>,
    /// Force RMS error over the loop, N.
    pub force_rms_error_n: f64,
    /// Largest |e| over the loop, N.
    pub force_max_abs_error_n: f64,
    /// Path RMS error, mm.
    pub path_rms_mm: f64,
    /// Largest path error away from sharp corners, mm.
    pub path_away_max_mm: f64,
    /// Simulated time of the run, s.
    pub loop_time_s: f64,
    /// Contact losses.
    pub contact_losses: usize,
}

/// The scenario's variants: the ideal arm, each effect of `preset` alone, the whole preset,
/// with their labels. Whatever `[drive]` the scenario has is replaced.
pub fn variants(
    scenario: &Scenario,
    preset: DrivePreset,
) -> Vec<(String, Result<Scenario, String>)> {
    let values = preset.spec();
    let with = |drive: DriveSpec| {
        let mut spec = scenario.spec.clone();
        spec.drive = drive;
        Scenario::from_spec(&scenario.path, spec).map_err(|e| e.to_string())
    };
    std::iter::once(("ideal arm".to_owned(), with(DriveSpec::default())))
        .chain(
            EFFECTS
                .iter()
                .map(|effect| (effect.name.to_owned(), with((effect.keep)(&values)))),
        )
        .chain(std::iter::once((
            format!("the whole preset ({})", preset.key()),
            with(DriveSpec {
                preset: Some(preset),
                ..DriveSpec::default()
            }),
        )))
        .collect()
}

/// Replays every variant of [`variants`] on `workers` threads: a row each, in order.
pub fn effects(scenario: &Scenario, preset: DrivePreset, workers: usize) -> Vec<EffectRow> {
    let variants = variants(scenario, preset);
    crate::parallel::map(&variants, workers, |(arm, variant)| {
        let failed = |reason: String| EffectRow {
            arm: arm.clone(),
            completed: false,
            stop_reason: Some(reason),
            force_rms_error_n: f64::NAN,
            force_max_abs_error_n: f64::NAN,
            path_rms_mm: f64::NAN,
            path_away_max_mm: f64::NAN,
            loop_time_s: f64::NAN,
            contact_losses: 0,
        };
        let run = match variant {
            Err(reason) => return failed(format!("could not run: {reason}")),
            Ok(variant) => match replay::replay(variant, &mut ()) {
                Err(error) => return failed(format!("could not run: {error}")),
                Ok(mut runs) if !runs.is_empty() => runs.remove(0),
                Ok(_) => return failed("could not run: no controller".to_owned()),
            },
        };
        let m = &run.metrics;
        EffectRow {
            arm: arm.clone(),
            completed: m.completed,
            stop_reason: m.stop_reason.clone(),
            force_rms_error_n: m.force.rms_error_n,
            force_max_abs_error_n: m.force.max_abs_error_n,
            path_rms_mm: m.path.rms_error_mm,
            path_away_max_mm: m.path.max_error_away_from_sharp_corners_mm,
            loop_time_s: m.sim_time_s,
            contact_losses: m.contact_loss.count,
        }
    })
}

/// The rows as a Markdown table.
pub fn table(rows: &[EffectRow]) -> String {
    use crate::report::{table_end, table_number};
    let mut out = "| arm | end | force RMS N | max abs error N | path RMS mm | path away max mm | loop time s | contact losses |\n|---|---|---|---|---|---|---|---|\n".to_owned();
    for row in rows {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
            row.arm,
            table_end(row.stop_reason.as_deref()),
            table_number(row.force_rms_error_n, 4),
            table_number(row.force_max_abs_error_n, 3),
            table_number(row.path_rms_mm, 4),
            table_number(row.path_away_max_mm, 4),
            table_number(row.loop_time_s, 2),
            row.contact_losses,
        ));
    }
    out
}
