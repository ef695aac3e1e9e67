//! What stands between the controller and the arm's links on a real arm, SI units: the
//! interface's latency (a command acts some time after it was written, a sensor reading is
//! some time old when it is handed over), and the joint drives (servo bandwidth, the motors'
//! inertia, torque and rate limits, a following-error trip, encoder counts, the D/A
//! converter's steps, backlash and the transmission's give).
//!
//! [`DriveConfig::IDEAL`] is the arm every figure before it was made on: no latency, today's
//! stiff servos, exact encoders, rigid joints. Each effect is off until it is set, and an
//! arm with none set is stepped by the very arithmetic of the ideal arm.

use crate::robot::JOINT_COUNT;

/// The interface's latency and the joint drives of a real arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveConfig {
    /// From a command's write to the moment its ramp starts acting on the servos, s (≥ 0;
    /// any value, not only whole control periods: the command waits in the arm's input
    /// queue across physics steps).
    pub command_delay_s: f64,
    /// Each command's delay is `command_delay_s` plus a uniform draw in `[0, jitter)`, s;
    /// commands still act in the order they were written.
    pub command_jitter_s: f64,
    /// The age of the sensor reading the controller is handed, s (≥ 0): the reading taken
    /// that long before the read, at the sensor's sample rate.
    pub sensor_delay_s: f64,
    /// Each read's sensor age is `sensor_delay_s` plus a uniform draw in `[0, jitter)`, s.
    pub sensor_jitter_s: f64,
    /// The joint drives, or `None` for the ideal arm's stiff servos and rigid joints.
    pub joints: Option<JointDrives>,
}

/// The joint drives, joint by joint (base, shoulder, elbow, wrist pitch, wrist roll). Angles
/// and rates are joint-side (the motor's through its gearing), so a motor encoder's counts
/// are given per joint revolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointDrives {
    /// The position loops' tuning, or `None` for the ideal arm's fixed stiff gains.
    pub servo: Option<[ServoTuning; JOINT_COUNT]>,
    /// The motor's rotor and gearing inertia reflected to the joint, kg·m² (≥ 0; > 0 where
    /// the joint has give or backlash).
    pub motor_inertia_kg_m2: [f64; JOINT_COUNT],
    /// The largest torque the drive gives, N·m, or `None` for the URDF's effort limits.
    pub max_torque_n_m: Option<[f64; JOINT_COUNT]>,
    /// The motor's top speed at the joint, rad/s (infinite: none). The servo's reference is
    /// slewed at this rate; a command faster than it lags, and the lag is a following error.
    pub max_rate_rad_s: [f64; JOINT_COUNT],
    /// The lag of the encoder behind the command at which the drive stops the arm, rad
    /// (infinite: never).
    pub following_error_trip_rad: [f64; JOINT_COUNT],
    /// Encoder counts per joint revolution (0: exact encoders). What the encoders read, and
    /// so the measured tool pose, the servos and the path rebuild, are whole counts.
    pub encoder_counts_per_rev: [f64; JOINT_COUNT],
    /// The D/A converter's bits over the drive's torque range ±`max_torque` (0: none): the
    /// torque each servo commands is a whole step of 2·max/2^bits.
    pub dac_bits: u32,
    /// The dead band between motor and link, rad (total lost motion, ≥ 0).
    pub backlash_rad: [f64; JOINT_COUNT],
    /// The transmission's torsional stiffness between the motor (and its encoder) and the
    /// link, N·m/rad (infinite: rigid).
    pub joint_stiffness_n_m_per_rad: [f64; JOINT_COUNT],
    /// The transmission's damping as a ratio of the critical damping of the motor against
    /// the link through that stiffness (≥ 0).
    pub joint_damping_ratio: f64,
}

/// One joint's position loop, given as a designer gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoTuning {
    /// The closed loop's −3 dB bandwidth from command to encoder, Hz (> 0).
    pub bandwidth_hz: f64,
    /// The damping ratio of the loop's proportional-derivative pair (> 0).
    pub damping_ratio: f64,
}

impl DriveConfig {
    /// The ideal arm: no latency, the stiff servos, exact encoders, rigid joints.
    pub const IDEAL: Self = Self {
        command_delay_s: 0.0,
        command_jitter_s: 0.0,
        sensor_delay_s: 0.0,
        sensor_jitter_s: 0.0,
        joints: None,
    };

    /// Whether commands reach the servos late.
    pub fn delays_commands(&self) -> bool {
        self.command_delay_s > 0.0 || self.command_jitter_s > 0.0
    }

    /// Whether the sensor reading is handed over late.
    pub fn delays_sensor(&self) -> bool {
        self.sensor_delay_s > 0.0 || self.sensor_jitter_s > 0.0
    }
}

impl Default for DriveConfig {
    fn default() -> Self {
        Self::IDEAL
    }
}

impl JointDrives {
    /// Joint drives that change nothing: the ideal arm's gains, no motor inertia, no limits
    /// beyond the URDF's, exact encoders, rigid joints. A start for the effects to be set on.
    pub const NONE: Self = Self {
        servo: None,
        motor_inertia_kg_m2: [0.0; JOINT_COUNT],
        max_torque_n_m: None,
        max_rate_rad_s: [f64::INFINITY; JOINT_COUNT],
        following_error_trip_rad: [f64::INFINITY; JOINT_COUNT],
        encoder_counts_per_rev: [0.0; JOINT_COUNT],
        dac_bits: 0,
        backlash_rad: [0.0; JOINT_COUNT],
        joint_stiffness_n_m_per_rad: [f64::INFINITY; JOINT_COUNT],
        joint_damping_ratio: 0.1,
    };

    /// Whether joint `i` has a transmission apart from its motor: give or backlash.
    pub fn is_compliant(&self, i: usize) -> bool {
        self.joint_stiffness_n_m_per_rad[i].is_finite() || self.backlash_rad[i] > 0.0
    }

    /// The angle the encoder of joint `i` reads for a motor at `angle_rad`: the nearest
    /// whole count (the angle itself with exact encoders).
    pub fn encoder_reading(&self, i: usize, angle_rad: f64) -> f64 {
        let counts = self.encoder_counts_per_rev[i];
        if counts > 0.0 {
            let count_rad = std::f64::consts::TAU / counts;
            (angle_rad / count_rad).round() * count_rad
        } else {
            angle_rad
        }
    }
}
