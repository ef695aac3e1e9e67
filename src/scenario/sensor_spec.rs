//! The `[sensor]` table: the wrist sensor's signal chain in the units of a datasheet (kgf for
//! the force channels, as the paper's sensor is specified; N·m, ms, Hz otherwise). Used when
//! `plant.sensor = "realistic"`; the defaults are [`SensorConfig::default`]'s, stated
//! assumptions because the NITTA UFS 3012A datasheet is not public.

use serde::{Deserialize, Serialize};

use crate::sensor::{ChannelConfig, SensorConfig, SensorConfigError};
use crate::units::STANDARD_GRAVITY;

/// `[sensor]`: every field is optional.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSpec {
    /// Force resolution (quantisation step), kgf. Default 0.01 (the paper's).
    pub force_resolution_kgf: f64,
    /// Force noise standard deviation per sample, N. Default 0.02.
    pub force_noise_n: f64,
    /// Force offset at power-up, sensor axes, N. Default [0.3, -0.2, 0.5].
    pub force_bias_n: [f64; 3],
    /// Force offset drift, sensor axes, N/s. Default 1e-4 each.
    pub force_drift_n_per_s: [f64; 3],
    /// Force saturation, ± kgf. Default 30.
    pub force_range_kgf: f64,
    /// Torque resolution, N·m. Default 0.001.
    pub torque_resolution_n_m: f64,
    /// Torque noise standard deviation per sample, N·m. Default 0.0002.
    pub torque_noise_n_m: f64,
    /// Torque offset at power-up, sensor axes, N·m. Default [0.005, -0.003, 0.002].
    pub torque_bias_n_m: [f64; 3],
    /// Torque offset drift, sensor axes, N·m/s. Default 1e-5 each.
    pub torque_drift_n_m_per_s: [f64; 3],
    /// Torque saturation, ± N·m. Default 3.
    pub torque_range_n_m: f64,
    /// Amplifier first-order low-pass time constant, ms (0: none). Default 0.5.
    pub low_pass_ms: f64,
    /// ADC sample rate, Hz. Default 1000.
    pub sample_rate_hz: f64,
    /// Whether the sensor is tared once the arm has settled at the start, as an operator
    /// zeroes it: the tare takes out the bias and the tool's weight. Default true; false
    /// leaves both in every reading (a cell that logs the raw sensor).
    pub tare: bool,
}

impl Default for SensorSpec {
    fn default() -> Self {
        let c = SensorConfig::default();
        Self {
            force_resolution_kgf: c.force.resolution / STANDARD_GRAVITY,
            force_noise_n: c.force.noise_std,
            force_bias_n: c.force.bias,
            force_drift_n_per_s: c.force.drift_per_s,
            force_range_kgf: c.force.range / STANDARD_GRAVITY,
            torque_resolution_n_m: c.torque.resolution,
            torque_noise_n_m: c.torque.noise_std,
            torque_bias_n_m: c.torque.bias,
            torque_drift_n_m_per_s: c.torque.drift_per_s,
            torque_range_n_m: c.torque.range,
            low_pass_ms: c.low_pass_time_constant_s * 1e3,
            sample_rate_hz: c.sample_rate_hz,
            tare: true,
        }
    }
}

impl SensorSpec {
    /// The signal chain in SI units, validated; an error names the `[sensor]` key.
    pub fn to_config(&self) -> Result<SensorConfig, (String, String)> {
        let config = SensorConfig {
            force: ChannelConfig {
                resolution: self.force_resolution_kgf * STANDARD_GRAVITY,
                noise_std: self.force_noise_n,
                bias: self.force_bias_n,
                drift_per_s: self.force_drift_n_per_s,
                range: self.force_range_kgf * STANDARD_GRAVITY,
            },
            torque: ChannelConfig {
                resolution: self.torque_resolution_n_m,
                noise_std: self.torque_noise_n_m,
                bias: self.torque_bias_n_m,
                drift_per_s: self.torque_drift_n_m_per_s,
                range: self.torque_range_n_m,
            },
            low_pass_time_constant_s: self.low_pass_ms * 1e-3,
            sample_rate_hz: self.sample_rate_hz,
        };
        config.validate().map_err(|e| self.translate(&e))?;
        Ok(config)
    }

    /// The `[sensor]` key and message of a signal-chain error, in the key's unit.
    fn translate(&self, error: &SensorConfigError) -> (String, String) {
        let (key, value) = match error.parameter.as_str() {
            "force.resolution" => ("force_resolution_kgf", self.force_resolution_kgf),
            "force.noise_std" => ("force_noise_n", self.force_noise_n),
            "force.range" => ("force_range_kgf", self.force_range_kgf),
            "force.bias" => ("force_bias_n", error.value),
            "force.drift_per_s" => ("force_drift_n_per_s", error.value),
            "torque.resolution" => ("torque_resolution_n_m", self.torque_resolution_n_m),
            "torque.noise_std" => ("torque_noise_n_m", self.torque_noise_n_m),
            "torque.range" => ("torque_range_n_m", self.torque_range_n_m),
            "torque.bias" => ("torque_bias_n_m", error.value),
            "torque.drift_per_s" => ("torque_drift_n_m_per_s", error.value),
            "low_pass_time_constant_s" => ("low_pass_ms", self.low_pass_ms),
            _ => ("sample_rate_hz", self.sample_rate_hz),
        };
        (
            format!("sensor.{key}"),
            format!("{value} must be {}", error.expected),
        )
    }
}
