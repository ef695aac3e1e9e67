//! The documented range of every numeric scenario key: what a real rig could have, in the
//! key's own unit. A value outside its range is bad input naming the key, checked before
//! anything is built, allocated or run; the key table of docs/scenarios.md shows the same
//! ranges (a test holds the two together).

use super::{FuzzySetsSpec, ScenarioSpec};
use crate::workpiece::SegmentSpec;

/// The range of one numeric key, bounds included, in the key's unit.
#[derive(Debug, Clone, Copy)]
pub struct KeyRange {
    /// Dotted key; `[]` stands for the index of an array element or of a workpiece segment.
    pub key: &'static str,
    /// Smallest allowed value.
    pub min: f64,
    /// Largest allowed value.
    pub max: f64,
    values: fn(&ScenarioSpec) -> Vec<Option<f64>>,
}

impl KeyRange {
    /// The range as docs/scenarios.md writes it: `[min, max]`.
    pub fn describe(&self) -> String {
        format!("[{}, {}]", self.min, self.max)
    }
}

/// Shorthands for the value accessors of [`RANGES`].
fn one(value: f64) -> Vec<Option<f64>> {
    vec![Some(value)]
}

fn many(values: &[f64]) -> Vec<Option<f64>> {
    values.iter().copied().map(Some).collect()
}

fn segments(spec: &ScenarioSpec, field: fn(&SegmentSpec) -> Option<f64>) -> Vec<Option<f64>> {
    spec.workpiece
        .segments
        .iter()
        .flatten()
        .map(field)
        .collect()
}

macro_rules! range {
    ($key:literal, $min:expr, $max:expr, |$s:ident| $values:expr) => {
        KeyRange {
            key: $key,
            min: $min,
            max: $max,
            values: |$s: &ScenarioSpec| $values,
        }
    };
}

/// Every numeric key's range. Sizes that set a count (steps, periods, samples, facets) are
/// bounded here; [`super::Scenario::from_spec`] also bounds the counts they derive.
pub const RANGES: &[KeyRange] = &[
    range!("workpiece.origin_mm[]", -1000.0, 1000.0, |s| many(
        &s.workpiece.origin_mm
    )),
    range!("workpiece.rotation_deg", -360.0, 360.0, |s| one(s
        .workpiece
        .rotation_deg)),
    range!("workpiece.wall_height_mm", 1.0, 200.0, |s| one(s
        .workpiece
        .wall_height_mm)),
    range!("workpiece.floor_z_mm", -500.0, 1000.0, |s| one(s
        .workpiece
        .floor_z_mm)),
    range!("workpiece.feature_window_mm", 0.0, 100.0, |s| one(s
        .workpiece
        .feature_window_mm)),
    range!("workpiece.placement_error_mm[]", -50.0, 50.0, |s| many(
        &s.workpiece.placement_error_mm
    )),
    range!("workpiece.placement_error_deg", -10.0, 10.0, |s| one(s
        .workpiece
        .placement_error_deg)),
    range!("workpiece.start_mm[]", -1000.0, 1000.0, |s| {
        many(&s.workpiece.start_mm.unwrap_or_default())
    }),
    range!("workpiece.heading_deg", -360.0, 360.0, |s| vec![
        s.workpiece.heading_deg
    ]),
    range!("workpiece.segments[].line_mm", 0.001, 2000.0, |s| segments(
        s,
        |g| g.line_mm
    )),
    range!("workpiece.segments[].arc_radius_mm", 0.001, 1000.0, |s| {
        segments(s, |g| g.arc_radius_mm)
    }),
    range!("workpiece.segments[].sweep_deg", -360.0, 360.0, |s| {
        segments(s, |g| g.sweep_deg)
    }),
    range!("workpiece.segments[].corner_deg", -179.0, 179.0, |s| {
        segments(s, |g| g.corner_deg)
    }),
    range!("tool.radius_mm", 0.5, 25.0, |s| one(s.tool.radius_mm)),
    range!("tool.calibrated_radius_mm", 0.5, 25.0, |s| vec![
        s.tool.calibrated_radius_mm
    ]),
    range!("tool.centre_height_mm", 0.5, 200.0, |s| one(s
        .tool
        .centre_height_mm)),
    range!("controller.setpoint_kgf", 0.05, 3.0, |s| one(s
        .controller
        .setpoint_kgf)),
    range!("controller.rate_hz", 10.0, 2000.0, |s| one(s
        .controller
        .rate_hz)),
    range!("controller.search_direction[]", -1000.0, 1000.0, |s| {
        many(&s.controller.search_direction)
    }),
    range!("controller.constant_step_mm", 0.0001, 1.0, |s| one(s
        .controller
        .constant_step_mm)),
    range!("controller.pi.kp_mm_s_per_n", 0.001, 1000.0, |s| vec![
        s.controller.pi.kp_mm_s_per_n
    ]),
    range!("controller.pi.ki_mm_s2_per_n", 0.0, 100000.0, |s| vec![
        s.controller.pi.ki_mm_s2_per_n
    ]),
    range!("controller.pi.max_speed_mm_s", 0.1, 1000.0, |s| vec![
        s.controller.pi.max_speed_mm_s
    ]),
    range!("controller.admittance.mass_kg", 0.001, 10000.0, |s| vec![
        s.controller.admittance.mass_kg
    ]),
    range!(
        "controller.admittance.damping_n_s_per_m",
        0.1,
        1000000.0,
        |s| vec![s.controller.admittance.damping_n_s_per_m]
    ),
    range!(
        "controller.admittance.max_speed_mm_s",
        0.1,
        1000.0,
        |s| vec![s.controller.admittance.max_speed_mm_s]
    ),
    range!(
        "controller.curvature.angle_noise_deg",
        0.01,
        45.0,
        |s| vec![s.controller.curvature.angle_noise_deg]
    ),
    range!(
        "controller.curvature.curvature_walk_per_mm3",
        1e-9,
        1.0,
        |s| vec![s.controller.curvature.curvature_walk_per_mm3]
    ),
    range!("controller.curvature.min_radius_mm", 0.1, 1000.0, |s| vec![
        s.controller.curvature.min_radius_mm
    ]),
    range!(
        "controller.curvature.max_lateral_accel_mm_s2",
        1.0,
        1e7,
        |s| vec![s.controller.curvature.max_lateral_accel_mm_s2]
    ),
    range!("controller.contact_threshold_n", 0.01, 50.0, |s| {
        one(s.controller.contact_threshold_n)
    }),
    range!("controller.contact_lost_n", 0.01, 50.0, |s| one(s
        .controller
        .contact_lost_n)),
    range!("controller.max_force_n", 0.1, 300.0, |s| vec![
        s.controller.max_force_n
    ]),
    range!("controller.max_approach_distance_mm", 1.0, 1000.0, |s| {
        one(s.controller.max_approach_distance_mm)
    }),
    range!("controller.max_contact_loss_s", 0.01, 60.0, |s| one(s
        .controller
        .max_contact_loss_s)),
    range!("controller.max_excursion_mm", 1.0, 2000.0, |s| one(s
        .controller
        .max_excursion_mm)),
    range!("controller.approach_smoothing_ms", 0.0, 1000.0, |s| {
        one(s.controller.approach_smoothing_ms)
    }),
    range!("controller.friction_min_speed_mm_s", 0.01, 100.0, |s| {
        one(s.controller.friction_min_speed_mm_s)
    }),
    range!(
        "controller.stiffness_loading_speed_mm_s",
        0.01,
        100.0,
        |s| { one(s.controller.stiffness_loading_speed_mm_s) }
    ),
    range!(
        "controller.stiffness_sure_relative_error",
        0.0001,
        0.5,
        |s| { one(s.controller.stiffness_sure_relative_error) }
    ),
    range!("controller.path_smoothing_s", 0.0, 1.0, |s| one(s
        .controller
        .path_smoothing_s)),
    range!("controller.friction_forgetting", 0.9, 1.0, |s| one(s
        .controller
        .friction_forgetting)),
    range!("controller.feed.max_speed_mm_s", 1e-6, 100.0, |s| one(s
        .controller
        .feed
        .max_speed_mm_s)),
    range!("controller.feed.slowdown_error_n", 0.01, 100.0, |s| {
        vec![s.controller.feed.slowdown_error_n]
    }),
    range!("controller.feed.smoothing_ms", 0.0, 1000.0, |s| one(s
        .controller
        .feed
        .smoothing_ms)),
    range!(
        "controller.loop_closure.arm_distance_mm",
        0.1,
        1000.0,
        |s| { one(s.controller.loop_closure.arm_distance_mm) }
    ),
    range!(
        "controller.loop_closure.close_distance_mm",
        0.01,
        100.0,
        |s| { one(s.controller.loop_closure.close_distance_mm) }
    ),
    range!(
        "controller.loop_closure.min_travel_mm",
        0.0,
        100_000.0,
        |s| { one(s.controller.loop_closure.min_travel_mm) }
    ),
    range!(
        "controller.loop_closure.max_travel_mm",
        0.1,
        100_000.0,
        |s| { vec![s.controller.loop_closure.max_travel_mm] }
    ),
    range!("controller.fuzzy.error_universe_n", 0.01, 300.0, |s| {
        fuzzy(s, |f| vec![f.error_universe_n])
    }),
    range!("controller.fuzzy.nb_n[]", -300.0, 300.0, |s| fuzzy(
        s,
        |f| f.nb_n.to_vec()
    )),
    range!("controller.fuzzy.nm_n[]", -300.0, 300.0, |s| fuzzy(
        s,
        |f| f.nm_n.to_vec()
    )),
    range!("controller.fuzzy.zo_n[]", -300.0, 300.0, |s| fuzzy(
        s,
        |f| f.zo_n.to_vec()
    )),
    range!("controller.fuzzy.pm_n[]", -300.0, 300.0, |s| fuzzy(
        s,
        |f| f.pm_n.to_vec()
    )),
    range!("controller.fuzzy.pb_n[]", -300.0, 300.0, |s| fuzzy(
        s,
        |f| f.pb_n.to_vec()
    )),
    range!("controller.fuzzy.s_mm[]", 0.0, 10.0, |s| fuzzy(s, |f| f
        .s_mm
        .to_vec())),
    range!("controller.fuzzy.m_mm[]", 0.0, 10.0, |s| fuzzy(s, |f| f
        .m_mm
        .to_vec())),
    range!("controller.fuzzy.b_mm[]", 0.0, 10.0, |s| fuzzy(s, |f| f
        .b_mm
        .to_vec())),
    range!("plant.stiffness_n_per_mm", 0.1, 1000.0, |s| one(s
        .plant
        .stiffness_n_per_mm)),
    range!("plant.calibrated_stiffness_n_per_mm", 0.1, 1000.0, |s| {
        vec![s.plant.calibrated_stiffness_n_per_mm]
    }),
    range!(
        "plant.calibrated_stiffness_std_error_n_per_mm",
        0.0,
        1000.0,
        |s| vec![s.plant.calibrated_stiffness_std_error_n_per_mm]
    ),
    range!("plant.friction", 0.0, 1.5, |s| one(s.plant.friction)),
    range!("plant.physics_step_ms", 0.1, 10.0, |s| one(s
        .plant
        .physics_step_ms)),
    range!("plant.solver_substeps", 1.0, 64.0, |s| one(
        s.plant.solver_substeps as f64
    )),
    range!("plant.solver_iterations", 1.0, 64.0, |s| vec![
        s.plant.solver_iterations.map(|n| n as f64)
    ]),
    range!("sensor.force_resolution_kgf", 0.0, 1.0, |s| one(s
        .sensor
        .force_resolution_kgf)),
    range!("sensor.force_noise_n", 0.0, 10.0, |s| one(s
        .sensor
        .force_noise_n)),
    range!("sensor.force_bias_n[]", -100.0, 100.0, |s| many(
        &s.sensor.force_bias_n
    )),
    range!("sensor.force_drift_n_per_s[]", -1.0, 1.0, |s| many(
        &s.sensor.force_drift_n_per_s
    )),
    range!("sensor.force_range_kgf", 0.1, 1000.0, |s| one(s
        .sensor
        .force_range_kgf)),
    range!("sensor.torque_resolution_n_m", 0.0, 1.0, |s| one(s
        .sensor
        .torque_resolution_n_m)),
    range!("sensor.torque_noise_n_m", 0.0, 1.0, |s| one(s
        .sensor
        .torque_noise_n_m)),
    range!("sensor.torque_bias_n_m[]", -10.0, 10.0, |s| many(
        &s.sensor.torque_bias_n_m
    )),
    range!("sensor.torque_drift_n_m_per_s[]", -0.1, 0.1, |s| {
        many(&s.sensor.torque_drift_n_m_per_s)
    }),
    range!("sensor.torque_range_n_m", 0.01, 100.0, |s| one(s
        .sensor
        .torque_range_n_m)),
    range!("sensor.low_pass_ms", 0.0, 100.0, |s| one(s
        .sensor
        .low_pass_ms)),
    range!("sensor.sample_rate_hz", 10.0, 100_000.0, |s| one(s
        .sensor
        .sample_rate_hz)),
    range!("drive.command_delay_ms", 0.0, 1000.0, |s| vec![
        s.drive.command_delay_ms
    ]),
    range!("drive.command_jitter_ms", 0.0, 1000.0, |s| vec![
        s.drive.command_jitter_ms
    ]),
    range!("drive.sensor_delay_ms", 0.0, 1000.0, |s| vec![
        s.drive.sensor_delay_ms
    ]),
    range!("drive.sensor_jitter_ms", 0.0, 1000.0, |s| vec![
        s.drive.sensor_jitter_ms
    ]),
    range!("drive.servo_bandwidth_hz[]", 0.5, 500.0, |s| drive(
        s.drive.servo_bandwidth_hz
    )),
    range!("drive.servo_damping_ratio[]", 0.1, 5.0, |s| drive(
        s.drive.servo_damping_ratio
    )),
    range!("drive.motor_inertia_kg_m2[]", 0.0, 100.0, |s| drive(
        s.drive.motor_inertia_kg_m2
    )),
    range!("drive.max_torque_n_m[]", 0.01, 10000.0, |s| drive(
        s.drive.max_torque_n_m
    )),
    range!("drive.max_rate_deg_s[]", 0.1, 100000.0, |s| drive(
        s.drive.max_rate_deg_s
    )),
    range!("drive.following_error_trip_deg[]", 0.001, 360.0, |s| {
        drive(s.drive.following_error_trip_deg)
    }),
    range!("drive.encoder_counts[]", 16.0, 1e9, |s| drive(
        s.drive.encoder_counts
    )),
    range!("drive.dac_bits", 1.0, 32.0, |s| vec![
        s.drive.dac_bits.map(f64::from)
    ]),
    range!("drive.backlash_deg[]", 0.0, 10.0, |s| drive(
        s.drive.backlash_deg
    )),
    range!("drive.joint_stiffness_n_m_per_rad[]", 1.0, 1e9, |s| {
        drive(s.drive.joint_stiffness_n_m_per_rad)
    }),
    range!("drive.joint_damping_ratio", 0.0, 10.0, |s| vec![
        s.drive.joint_damping_ratio
    ]),
    range!("run.start_mm[]", -1000.0, 1000.0, |s| many(&s.run.start_mm)),
    range!("run.max_duration_s", 0.1, 3600.0, |s| one(s
        .run
        .max_duration_s)),
    range!("report.feature_margin_s", 0.0, 60.0, |s| one(s
        .report
        .feature_margin_s)),
];

/// A `[drive]` key's values, one per joint, if it is given.
fn drive(values: Option<[f64; 5]>) -> Vec<Option<f64>> {
    values.map_or_else(Vec::new, |values| many(&values))
}

fn fuzzy(spec: &ScenarioSpec, field: fn(&FuzzySetsSpec) -> Vec<f64>) -> Vec<Option<f64>> {
    spec.controller
        .fuzzy
        .as_ref()
        .map(|sets| field(sets).into_iter().map(Some).collect())
        .unwrap_or_default()
}

/// The range of the dotted key `key` (`plant.friction`, `sensor.force_bias_n[1]`), if it has
/// one: an index in the key matches the `[]` of its range.
pub fn range_of(key: &str) -> Option<&'static KeyRange> {
    let mut general = String::with_capacity(key.len());
    let mut rest = key;
    while let Some(open) = rest.find('[') {
        general.push_str(&rest[..=open]);
        match rest[open..].find(']') {
            Some(close) => rest = &rest[open + close..],
            None => return None,
        }
    }
    general.push_str(rest);
    RANGES.iter().find(|range| range.key == general)
}

/// The first value of `spec` outside its key's range: the key (indices filled in) and the
/// message.
pub fn check(spec: &ScenarioSpec) -> Result<(), (String, String)> {
    for range in RANGES {
        for (index, value) in (range.values)(spec).into_iter().enumerate() {
            let Some(value) = value else { continue };
            if (range.min..=range.max).contains(&value) {
                continue;
            }
            let key = range.key.replacen("[]", &format!("[{index}]"), 1);
            let message = if value.is_finite() {
                format!("{value} must be between {} and {}", range.min, range.max)
            } else {
                format!(
                    "{value} must be a finite number between {} and {}",
                    range.min, range.max
                )
            };
            return Err((key, message));
        }
    }
    Ok(())
}
