//! The simulated wrist force/torque sensor: what it physically measures is computed by the
//! world from the physics; this module is the signal chain after it — offset and drift,
//! amplifier low-pass, sampling, noise, saturation, quantisation and tare — each a small
//! stage with its own parameter.

mod chain;
mod config;

pub use chain::WrenchSensor;
pub use config::{ChannelConfig, SensorConfig, SensorConfigError};
