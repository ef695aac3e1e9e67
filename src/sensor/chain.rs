//! The sensor's signal chain, stage by stage, after the physics step.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::config::{ChannelConfig, SensorConfig, SensorConfigError};
use crate::controller::Wrench;

/// A simulated wrist force/torque sensor.
///
/// Each physics step it receives the physical wrench the tool applies to the sensor
/// (expressed in the sensor frame S, about its origin) and runs it through:
///
/// 1. offset: + bias + drift · t (strain-gauge zero offset);
/// 2. amplifier: first-order low-pass, discretised exactly for the step length;
/// 3. ADC: sampled at the sample rate (the reading holds between samples); each sample gets
///    white Gaussian noise from a seeded ChaCha8 stream, is clamped to ±range and rounded to
///    the resolution;
/// 4. tare: a stored zero, itself on the resolution grid, is subtracted.
///
/// The same seed and the same inputs give the same readings, bit for bit.
#[derive(Debug, Clone)]
pub struct WrenchSensor {
    config: SensorConfig,
    rng: ChaCha8Rng,
    amplifier: Option<[f64; 6]>,
    sample_index: u64,
    held: [f64; 6],
    tare: [f64; 6],
}

impl WrenchSensor {
    /// A sensor with `config`, its noise drawn from the stream seeded by `seed`.
    pub fn new(config: SensorConfig, seed: u64) -> Result<Self, SensorConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            rng: ChaCha8Rng::seed_from_u64(seed),
            amplifier: None,
            sample_index: 0,
            held: [0.0; 6],
            tare: [0.0; 6],
        })
    }

    /// The configuration in force.
    pub fn config(&self) -> &SensorConfig {
        &self.config
    }

    /// Advances the chain over one physics step ending at `time_s`, of length `dt_s`, during
    /// which `physical_s` acted; returns the reading after tare.
    ///
    /// The amplifier starts settled on the first input (the sensor was powered long before).
    pub fn step(&mut self, time_s: f64, dt_s: f64, physical_s: &Wrench) -> Wrench {
        let analog = self.offset_signal(time_s, physical_s);
        let amplifier = self.amplifier.get_or_insert(analog);
        let tau = self.config.low_pass_time_constant_s;
        let alpha = if tau > 0.0 {
            1.0 - (-dt_s / tau).exp()
        } else {
            1.0
        };
        for (out, input) in amplifier.iter_mut().zip(analog) {
            *out += alpha * (input - *out);
        }
        let filtered = *amplifier;
        let period = 1.0 / self.config.sample_rate_hz;
        // A sample is due at every whole period; the tolerance absorbs the rounding of time
        // stamps built by repeated addition.
        while self.sample_index as f64 * period <= time_s + 1e-9 * period.max(dt_s) {
            self.sample(&filtered);
            self.sample_index += 1;
        }
        self.reading()
    }

    /// The current reading, after tare.
    pub fn reading(&self) -> Wrench {
        let value = |i: usize| self.held[i] - self.tare[i];
        Wrench {
            force: Vector3::new(value(0), value(1), value(2)),
            torque: Vector3::new(value(3), value(4), value(5)),
        }
    }

    /// The current reading before tare (what the ADC holds).
    pub fn raw_reading(&self) -> Wrench {
        Wrench {
            force: Vector3::new(self.held[0], self.held[1], self.held[2]),
            torque: Vector3::new(self.held[3], self.held[4], self.held[5]),
        }
    }

    /// Stores `zero` (a raw reading, or the mean of several) as the tare, rounded to the
    /// resolution grid so that tared readings stay whole multiples of the resolution.
    pub fn tare(&mut self, zero: &Wrench) {
        let values = [
            zero.force.x,
            zero.force.y,
            zero.force.z,
            zero.torque.x,
            zero.torque.y,
            zero.torque.z,
        ];
        for (i, value) in values.into_iter().enumerate() {
            self.tare[i] = quantise(value, self.channel(i).resolution);
        }
    }

    fn channel(&self, index: usize) -> &ChannelConfig {
        if index < 3 {
            &self.config.force
        } else {
            &self.config.torque
        }
    }

    fn offset_signal(&self, time_s: f64, physical: &Wrench) -> [f64; 6] {
        let inputs = [
            physical.force.x,
            physical.force.y,
            physical.force.z,
            physical.torque.x,
            physical.torque.y,
            physical.torque.z,
        ];
        let mut signal = [0.0; 6];
        for (i, (out, input)) in signal.iter_mut().zip(inputs).enumerate() {
            let channel = self.channel(i);
            let axis = i % 3;
            *out = input + channel.bias[axis] + channel.drift_per_s[axis] * time_s;
        }
        signal
    }

    fn sample(&mut self, filtered: &[f64; 6]) {
        for (i, &value) in filtered.iter().enumerate() {
            let channel = *self.channel(i);
            let noise: f64 = StandardNormal.sample(&mut self.rng);
            let noisy = value + channel.noise_std * noise;
            let clamped = noisy.clamp(-channel.range, channel.range);
            self.held[i] = quantise(clamped, channel.resolution);
        }
    }
}

/// `value` rounded to the nearest whole multiple of `resolution` (unchanged if it is 0).
fn quantise(value: f64, resolution: f64) -> f64 {
    if resolution > 0.0 {
        (value / resolution).round() * resolution
    } else {
        value
    }
}
