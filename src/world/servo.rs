//! The joint servos both arm plants share: their gains, torque limits and integral action.
//! Each plant applies the resulting PD law implicitly at the end of the step, as rapier's
//! force-based joint motors do.

/// Joint servo gains (stiffness N·m/rad, damping N·m·s/rad) per axis, base … roll: chosen
/// for about 50–200 Hz joint bandwidth with the URDF inertias, as a stiff harmonic-drive
/// servo. The URDF effort is the torque limit.
pub const SERVO_STIFFNESS: [f64; 5] = [2.0e5, 2.0e5, 1.0e5, 2.0e4, 2.0e3];
/// See [`SERVO_STIFFNESS`].
pub const SERVO_DAMPING: [f64; 5] = [1.5e3, 1.0e3, 4.0e2, 30.0, 1.0];
/// Integral time of the servos' integral action, s: removes the gravity sag.
const SERVO_INTEGRAL_TIME_S: f64 = 0.1;

/// What the servos aim at over the next step, per joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoTargets {
    /// The PD law's set point (the commanded angle plus the integral action), rad.
    pub angle: [f64; 5],
    /// The commanded rate (velocity feed-forward), rad/s.
    pub rate: [f64; 5],
}

/// The servos' integral action, joint by joint.
#[derive(Debug, Clone)]
pub struct ServoIntegrators {
    integral: [f64; 5],
    /// Each joint's integral time, s.
    integral_time_s: [f64; 5],
}

impl Default for ServoIntegrators {
    /// The ideal arm's: [`SERVO_INTEGRAL_TIME_S`] on every joint.
    fn default() -> Self {
        Self::with_integral_times([SERVO_INTEGRAL_TIME_S; 5])
    }
}

impl ServoIntegrators {
    /// Integral action with each joint's integral time, s (> 0).
    pub fn with_integral_times(integral_time_s: [f64; 5]) -> Self {
        Self {
            integral: [0.0; 5],
            integral_time_s,
        }
    }

    /// Sets each joint's integral action to `offset` (rad): the set point's lead that holds
    /// a load from the start.
    pub fn preload(&mut self, offset: [f64; 5]) {
        self.integral = offset;
    }

    /// The targets for one step of `dt` (s) towards commanded angles `q` and rates `rate`
    /// from the `measured` angles (rad): the error is integrated over the step and added to
    /// the set point.
    pub fn targets(
        &mut self,
        q: &[f64; 5],
        rate: &[f64; 5],
        measured: &[f64; 5],
        dt: f64,
    ) -> ServoTargets {
        for i in 0..5 {
            self.integral[i] += (q[i] - measured[i]) * dt / self.integral_time_s[i];
        }
        ServoTargets {
            angle: std::array::from_fn(|i| q[i] + self.integral[i]),
            rate: *rate,
        }
    }
}
