//! Unit constants shared by the controller, the simulator's sensor and the scenario files,
//! which speak the paper's kgf while everything inside is SI.

/// Standard gravity, m/s²: 1 kgf = 9.80665 N.
pub const STANDARD_GRAVITY: f64 = 9.806_65;
