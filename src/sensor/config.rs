//! Parameters of the simulated wrist force/torque sensor's signal chain.
//!
//! The paper's sensor is a NITTA UFS 3012A with an EE-161 amplifier, resolution 0.01 kgf; no
//! public datasheet was found, so every other default below is a stated assumption.

use thiserror::Error;

use crate::units::STANDARD_GRAVITY as KGF;

/// The signal chain applied to the physical wrench, per channel group (force or torque).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelConfig {
    /// ADC resolution: readings are whole multiples of it, N or N·m. 0 disables quantisation.
    pub resolution: f64,
    /// Standard deviation of the white electronic noise added to each sample, N or N·m.
    pub noise_std: f64,
    /// Constant offset at power-up, per axis, N or N·m (a tare removes it).
    pub bias: [f64; 3],
    /// Linear drift of the offset, per axis, N/s or N·m/s.
    pub drift_per_s: [f64; 3],
    /// Saturation: readings are clamped to ±range, N or N·m (> 0; infinite for none).
    pub range: f64,
}

/// Everything the sensor model needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorConfig {
    /// The three force channels.
    pub force: ChannelConfig,
    /// The three torque channels.
    pub torque: ChannelConfig,
    /// Time constant of the amplifier's first-order low-pass, s. 0 disables it.
    pub low_pass_time_constant_s: f64,
    /// ADC sample rate, Hz: the reading holds between samples.
    pub sample_rate_hz: f64,
}

impl Default for SensorConfig {
    /// - Force resolution 0.01 kgf = 0.0980665 N (the paper's).
    /// - Force noise 0.02 N (0.2 count), torque noise 0.2 mN·m: assumptions for a
    ///   strain-gauge sensor.
    /// - Bias (0.3, −0.2, 0.5) N and (5, −3, 2) mN·m at power-up, drift 0.1 mN/s per axis
    ///   (about 0.1 % of full scale per hour): assumptions; a tare at start removes the bias.
    /// - Range ±30 kgf (294 N) and ±3 N·m: assumptions for a 30 kgf-class sensor.
    /// - Amplifier low-pass τ = 0.5 ms (about 320 Hz), ADC at 1 kHz: assumptions.
    fn default() -> Self {
        Self {
            force: ChannelConfig {
                resolution: 0.01 * KGF,
                noise_std: 0.02,
                bias: [0.3, -0.2, 0.5],
                drift_per_s: [1e-4, 1e-4, 1e-4],
                range: 30.0 * KGF,
            },
            torque: ChannelConfig {
                resolution: 0.001,
                noise_std: 0.0002,
                bias: [0.005, -0.003, 0.002],
                drift_per_s: [1e-5, 1e-5, 1e-5],
                range: 3.0,
            },
            low_pass_time_constant_s: 0.0005,
            sample_rate_hz: 1000.0,
        }
    }
}

impl SensorConfig {
    /// An ideal sensor: no quantisation, noise, bias, drift, filter or saturation; sampled at
    /// `sample_rate_hz`.
    pub fn ideal(sample_rate_hz: f64) -> Self {
        let channel = ChannelConfig {
            resolution: 0.0,
            noise_std: 0.0,
            bias: [0.0; 3],
            drift_per_s: [0.0; 3],
            range: f64::INFINITY,
        };
        Self {
            force: channel,
            torque: channel,
            low_pass_time_constant_s: 0.0,
            sample_rate_hz,
        }
    }

    /// Checks every parameter, naming the first bad one.
    pub fn validate(&self) -> Result<(), SensorConfigError> {
        for (group, channel) in [("force", &self.force), ("torque", &self.torque)] {
            let non_negative = [
                ("resolution", channel.resolution),
                ("noise_std", channel.noise_std),
            ];
            for (name, value) in non_negative {
                if !(value.is_finite() && value >= 0.0) {
                    return Err(SensorConfigError::new(
                        group,
                        name,
                        value,
                        "a finite number >= 0",
                    ));
                }
            }
            if channel.range.is_nan() || channel.range <= 0.0 {
                return Err(SensorConfigError::new(group, "range", channel.range, "> 0"));
            }
            for (name, values) in [("bias", channel.bias), ("drift_per_s", channel.drift_per_s)] {
                if let Some(&value) = values.iter().find(|v| !v.is_finite()) {
                    return Err(SensorConfigError::new(group, name, value, "finite"));
                }
            }
        }
        let tau = self.low_pass_time_constant_s;
        if !(tau.is_finite() && tau >= 0.0) {
            return Err(SensorConfigError::new(
                "",
                "low_pass_time_constant_s",
                tau,
                "a finite number >= 0",
            ));
        }
        let rate = self.sample_rate_hz;
        if !(rate.is_finite() && rate > 0.0) {
            return Err(SensorConfigError::new(
                "",
                "sample_rate_hz",
                rate,
                "a finite number > 0",
            ));
        }
        Ok(())
    }
}

/// A sensor parameter that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{parameter}: {value} must be {expected}")]
pub struct SensorConfigError {
    /// Dotted parameter name, e.g. `force.noise_std`.
    pub parameter: String,
    /// The value given.
    pub value: f64,
    /// What it must be.
    pub expected: &'static str,
}

impl SensorConfigError {
    fn new(group: &str, name: &str, value: f64, expected: &'static str) -> Self {
        let parameter = if group.is_empty() {
            name.to_owned()
        } else {
            format!("{group}.{name}")
        };
        Self {
            parameter,
            value,
            expected,
        }
    }
}
