//! The chain plant's joint drives as a real arm has them ([`JointDrives`]): a motor behind
//! each joint with its own inertia, servoed on its own encoder's whole counts through a
//! position loop of a given bandwidth, its reference slewed at the motor's top speed, its
//! torque limited and stepped by the D/A converter, and coupled to the link through a
//! transmission with a dead band (backlash) and a torsional spring (the joint's give). The
//! encoder sits on the motor: what the link does beyond the transmission it does not see.
//!
//! One step of `dt` is solved implicitly, as the ideal arm's servos are: every spring and
//! damper (servo, transmission) is taken at the end of the step. The motors' equations are
//! diagonal, so each motor's rate is eliminated in closed form and the links' rates come out
//! of one 5×5 Cholesky, as without drives. Which servos saturate and which transmissions
//! are engaged is found by trying (an active set, as the ideal servos' saturation is).

use nalgebra::{Complex, Matrix5, Vector5};

use super::drive::{JointDrives, ServoTuning};
use super::servo::{SERVO_DAMPING, SERVO_STIFFNESS, ServoIntegrators, ServoTargets};
use crate::robot::JOINT_COUNT;

/// Integral time of a tuned position loop, in units of 1/ωₙ: the integrator's corner a
/// decade below the loop's natural frequency, so that it takes out the gravity load without
/// moving the bandwidth.
const INTEGRAL_TIME_PER_NATURAL_PERIOD: f64 = 10.0;
/// The most rounds of trying which servos saturate and which transmissions engage.
const MAX_ACTIVE_SET_ROUNDS: usize = 12;

/// A joint whose motor and link lag their command by more than the trip angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowingError {
    /// The joint, 0 (base) … 4 (wrist roll).
    pub joint: usize,
    /// The command minus the encoder, rad.
    pub lag_rad: f64,
    /// The trip angle, rad.
    pub trip_rad: f64,
}

/// The motors, their servos and transmissions, and what they are doing.
#[derive(Debug, Clone)]
pub struct DriveState {
    config: JointDrives,
    /// Servo stiffness, N·m/rad, and damping, N·m·s/rad, per joint.
    stiffness: [f64; JOINT_COUNT],
    damping: [f64; JOINT_COUNT],
    max_torque: [f64; JOINT_COUNT],
    /// The transmissions' damping, N·m·s/rad.
    transmission_damping: [f64; JOINT_COUNT],
    /// Motor angles and rates, joint side, rad and rad/s (the link's on a rigid joint).
    motor_q: [f64; JOINT_COUNT],
    motor_qd: [f64; JOINT_COUNT],
    /// The servos' reference after the rate limit, rad.
    reference: [f64; JOINT_COUNT],
    integrators: ServoIntegrators,
    targets: ServoTargets,
    /// Which side of its dead band each transmission bears on (+1, −1), or none.
    engaged: [Option<f64>; JOINT_COUNT],
    /// The first following error that tripped the drives.
    tripped: Option<FollowingError>,
}

/// A torque at the end of a step, linear in the rates there: the servo's τ = a − b·ω⁺ (ω⁺
/// its motor's rate), the transmission's τ = a + b·(ω⁺ − q̇⁺) (q̇⁺ its link's).
#[derive(Debug, Clone, Copy)]
struct Linear {
    a: f64,
    b: f64,
}

impl DriveState {
    /// The drives of an arm whose motors stand at `q0` (rad), holding it against gravity by
    /// the joint torques `hold` (N·m), its joint-space mass matrix there `mass` (kg·m²), with
    /// the URDF's effort limits `effort` (N·m), for physics steps of `dt` (s): the servos'
    /// integral action already gives the hold, and each transmission is wound by it, as an
    /// arm stands still after homing. Returns the drives and where the links hang then (rad):
    /// the motors' angles less each transmission's wind.
    pub fn new(
        config: JointDrives,
        mass: &Matrix5<f64>,
        effort: [f64; JOINT_COUNT],
        q0: &[f64; JOINT_COUNT],
        hold: &[f64; JOINT_COUNT],
        dt: f64,
    ) -> (Self, [f64; JOINT_COUNT]) {
        let inertia: [f64; JOINT_COUNT] =
            std::array::from_fn(|i| mass[(i, i)] + config.motor_inertia_kg_m2[i]);
        let (stiffness, damping, integral_time_s) = match config.servo {
            None => (SERVO_STIFFNESS, SERVO_DAMPING, None),
            Some(tuning) => {
                let gains: [(f64, f64, f64); JOINT_COUNT] =
                    std::array::from_fn(|i| servo_gains(&tuning[i], inertia[i], dt));
                (
                    gains.map(|g| g.0),
                    gains.map(|g| g.1),
                    Some(gains.map(|g| g.2)),
                )
            }
        };
        let transmission_damping = std::array::from_fn(|i| {
            let (motor, link) = (config.motor_inertia_kg_m2[i], mass[(i, i)]);
            let k = config.joint_stiffness_n_m_per_rad[i];
            if k.is_finite() && motor > 0.0 {
                2.0 * config.joint_damping_ratio * (k * motor * link / (motor + link)).sqrt()
            } else {
                0.0
            }
        });
        let engaged = std::array::from_fn(|i| {
            let side = if hold[i] < 0.0 { -1.0 } else { 1.0 };
            config.is_compliant(i).then_some(side)
        });
        let mut integrators = match integral_time_s {
            None => ServoIntegrators::default(),
            Some(times) => ServoIntegrators::with_integral_times(times),
        };
        integrators.preload(std::array::from_fn(|i| hold[i] / stiffness[i]));
        let wind: [f64; JOINT_COUNT] = std::array::from_fn(|i| match engaged[i] {
            Some(side) => {
                hold[i] / config.joint_stiffness_n_m_per_rad[i]
                    + side * config.backlash_rad[i] / 2.0
            }
            None => 0.0,
        });
        let drives = Self {
            config,
            stiffness,
            damping,
            max_torque: config.max_torque_n_m.unwrap_or(effort),
            transmission_damping,
            motor_q: *q0,
            motor_qd: [0.0; JOINT_COUNT],
            reference: *q0,
            integrators,
            targets: ServoTargets {
                angle: *q0,
                rate: [0.0; JOINT_COUNT],
            },
            engaged,
            tripped: None,
        };
        (drives, std::array::from_fn(|i| q0[i] - wind[i]))
    }

    /// The motors' angles as simulated, rad: what exact encoders would read.
    pub fn motor_angles(&self) -> [f64; JOINT_COUNT] {
        self.motor_q
    }

    /// What the encoders read, rad: the motors' angles in whole counts.
    pub fn encoders(&self) -> [f64; JOINT_COUNT] {
        std::array::from_fn(|i| self.config.encoder_reading(i, self.motor_q[i]))
    }

    /// The first following error that tripped the drives, if one has.
    pub fn tripped(&self) -> Option<FollowingError> {
        self.tripped
    }

    /// Sets the servos towards the commanded angles `q` (rad) at rates `rate` (rad/s) for
    /// the next step of `dt` (s): the reference slewed at the motors' top speed, the
    /// integral action on the encoders, and the following error checked.
    pub fn set_targets(&mut self, q: &[f64; JOINT_COUNT], rate: &[f64; JOINT_COUNT], dt: f64) {
        let encoders = self.encoders();
        let mut slewed_rate = *rate;
        for i in 0..JOINT_COUNT {
            let max_step = self.config.max_rate_rad_s[i] * dt;
            if max_step.is_finite() {
                let step = (q[i] - self.reference[i]).clamp(-max_step, max_step);
                self.reference[i] += step;
                if step.abs() == max_step {
                    slewed_rate[i] = step / dt;
                }
            } else {
                self.reference[i] = q[i];
            }
            let lag = q[i] - encoders[i];
            let trip = self.config.following_error_trip_rad[i];
            if self.tripped.is_none() && lag.abs() > trip {
                self.tripped = Some(FollowingError {
                    joint: i,
                    lag_rad: lag,
                    trip_rad: trip,
                });
            }
        }
        self.targets = self
            .integrators
            .targets(&self.reference, &slewed_rate, &encoders, dt);
    }

    /// The links' rates at the end of a step of `dt` (s) for links at `q` (rad), with `mass`
    /// M(q) (the joints' own damping on its diagonal) and `momentum` M·q̇ plus the bias and
    /// load torques' impulse over the step; the motors are stepped with them. Not finite
    /// when the step cannot be solved.
    pub fn step(
        &mut self,
        mass: &Matrix5<f64>,
        momentum: &Vector5<f64>,
        q: &[f64; JOINT_COUNT],
        dt: f64,
    ) -> Vector5<f64> {
        let encoders = self.encoders();
        let mut fixed_torque: [Option<f64>; JOINT_COUNT] = [None; JOINT_COUNT];
        let mut solution = None;
        for _ in 0..MAX_ACTIVE_SET_ROUNDS {
            let Some(step) = self.solve(mass, momentum, q, &encoders, &fixed_torque, dt) else {
                return Vector5::repeat(f64::NAN);
            };
            let changed = self.revise(&step, q, &mut fixed_torque, dt);
            solution = Some(step);
            if !changed {
                break;
            }
        }
        let Some(mut step) = solution else {
            return Vector5::repeat(f64::NAN);
        };
        if self.config.dac_bits > 0 {
            let levels = 2.0_f64.powi(self.config.dac_bits as i32);
            let quantised: [Option<f64>; JOINT_COUNT] = std::array::from_fn(|i| {
                let max = self.max_torque[i];
                let lsb = 2.0 * max / levels;
                Some(((step.servo_torque[i] / lsb).round() * lsb).clamp(-max, max))
            });
            match self.solve(mass, momentum, q, &encoders, &quantised, dt) {
                Some(quantised) => step = quantised,
                None => return Vector5::repeat(f64::NAN),
            }
        }
        for (i, &link_q) in q.iter().enumerate() {
            if self.config.is_compliant(i) {
                self.motor_qd[i] = step.motor_rate[i];
                self.motor_q[i] += step.motor_rate[i] * dt;
            } else {
                self.motor_qd[i] = step.link_rate[i];
                self.motor_q[i] = link_q + step.link_rate[i] * dt;
            }
        }
        step.link_rate
    }

    /// The servo's torque at the end of the step as a function of its motor's rate.
    fn servo(&self, i: usize, encoder: f64, fixed: Option<f64>, dt: f64) -> Linear {
        match fixed {
            Some(torque) => Linear { a: torque, b: 0.0 },
            None => {
                let (k, d) = (self.stiffness[i], self.damping[i]);
                Linear {
                    a: k * (self.targets.angle[i] - encoder) + (dt * k + d) * self.targets.rate[i],
                    b: dt * k + d,
                }
            }
        }
    }

    /// The transmission's torque on the link at the end of the step, a + b·(ω⁺ − q̇⁺).
    fn transmission(&self, i: usize, q: &[f64; JOINT_COUNT], dt: f64) -> Linear {
        match self.engaged[i] {
            None => Linear { a: 0.0, b: 0.0 },
            Some(side) => {
                let k = self.config.joint_stiffness_n_m_per_rad[i];
                let half_band = self.config.backlash_rad[i] / 2.0;
                Linear {
                    a: k * (self.motor_q[i] - q[i] - side * half_band),
                    b: dt * k + self.transmission_damping[i],
                }
            }
        }
    }

    /// One implicit step with the servos in `fixed_torque` held at their torques and the
    /// transmissions engaged as they are.
    fn solve(
        &self,
        mass: &Matrix5<f64>,
        momentum: &Vector5<f64>,
        q: &[f64; JOINT_COUNT],
        encoders: &[f64; JOINT_COUNT],
        fixed_torque: &[Option<f64>; JOINT_COUNT],
        dt: f64,
    ) -> Option<DriveStep> {
        let mut lhs = *mass;
        let mut rhs = *momentum;
        let servos: [Linear; JOINT_COUNT] =
            std::array::from_fn(|i| self.servo(i, encoders[i], fixed_torque[i], dt));
        let springs: [Linear; JOINT_COUNT] = std::array::from_fn(|i| self.transmission(i, q, dt));
        // Each motor's rate is ω⁺ = α + β·q̇⁺ of its own link's.
        let mut alpha = [0.0; JOINT_COUNT];
        let mut beta = [0.0; JOINT_COUNT];
        for i in 0..JOINT_COUNT {
            let (servo, spring) = (servos[i], springs[i]);
            let motor_inertia = self.config.motor_inertia_kg_m2[i];
            if self.config.is_compliant(i) {
                let den = motor_inertia + dt * (servo.b + spring.b);
                alpha[i] = (motor_inertia * self.motor_qd[i] + dt * (servo.a - spring.a)) / den;
                beta[i] = dt * spring.b / den;
                lhs[(i, i)] += dt * spring.b * (1.0 - beta[i]);
                rhs[i] += dt * (spring.a + spring.b * alpha[i]);
            } else {
                lhs[(i, i)] += motor_inertia + dt * servo.b;
                rhs[i] += motor_inertia * self.motor_qd[i] + dt * servo.a;
                beta[i] = 1.0;
            }
        }
        let link_rate = lhs.cholesky()?.solve(&rhs);
        let motor_rate: [f64; JOINT_COUNT] =
            std::array::from_fn(|i| alpha[i] + beta[i] * link_rate[i]);
        let servo_torque = std::array::from_fn(|i| servos[i].a - servos[i].b * motor_rate[i]);
        let transmission_torque =
            std::array::from_fn(|i| springs[i].a + springs[i].b * (motor_rate[i] - link_rate[i]));
        Some(DriveStep {
            link_rate,
            motor_rate,
            servo_torque,
            transmission_torque,
        })
    }

    /// Revises the active set after `step`: a servo past its limit holds it; a transmission
    /// that would pull across its dead band lets go; one whose motor closes the band bears
    /// on that side. Whether anything changed.
    fn revise(
        &mut self,
        step: &DriveStep,
        q: &[f64; JOINT_COUNT],
        fixed_torque: &mut [Option<f64>; JOINT_COUNT],
        dt: f64,
    ) -> bool {
        let mut changed = false;
        for i in 0..JOINT_COUNT {
            if fixed_torque[i].is_none() && step.servo_torque[i].abs() > self.max_torque[i] {
                fixed_torque[i] = Some(self.max_torque[i].copysign(step.servo_torque[i]));
                changed = true;
            }
            let half_band = self.config.backlash_rad[i] / 2.0;
            if !self.config.is_compliant(i) || half_band == 0.0 {
                continue;
            }
            match self.engaged[i] {
                Some(side) if step.transmission_torque[i] * side < 0.0 => {
                    self.engaged[i] = None;
                    changed = true;
                }
                None => {
                    let gap =
                        self.motor_q[i] + dt * step.motor_rate[i] - q[i] - dt * step.link_rate[i];
                    if gap.abs() > half_band {
                        self.engaged[i] = Some(gap.signum());
                        changed = true;
                    }
                }
                Some(_) => {}
            }
        }
        changed
    }
}

/// One step's solution.
#[derive(Debug, Clone, Copy)]
struct DriveStep {
    link_rate: Vector5<f64>,
    motor_rate: [f64; JOINT_COUNT],
    servo_torque: [f64; JOINT_COUNT],
    transmission_torque: [f64; JOINT_COUNT],
}

/// The servo gains for `tuning` on a joint of `inertia` (kg·m²) stepped at `dt` (s):
/// stiffness J·ωₙ² (N·m/rad), damping 2ζ·J·ωₙ (N·m·s/rad) and integral time
/// [`INTEGRAL_TIME_PER_NATURAL_PERIOD`]/ωₙ (s), with ωₙ chosen so that the closed loop's
/// −3 dB bandwidth is the tuning's.
fn servo_gains(tuning: &ServoTuning, inertia: f64, dt: f64) -> (f64, f64, f64) {
    let omega_n = natural_frequency(tuning, dt);
    (
        inertia * omega_n * omega_n,
        2.0 * tuning.damping_ratio * inertia * omega_n,
        INTEGRAL_TIME_PER_NATURAL_PERIOD / omega_n,
    )
}

/// The natural frequency ωₙ (rad/s) whose position loop has the tuning's −3 dB bandwidth:
/// the servo on a unit inertia J, τ = K·e + D′·ė + (K/Tᵢ)·∫e with K = ωₙ², D′ = 2ζωₙ
/// plus the implicit step's dt·K, Tᵢ = 10/ωₙ, commanded with its rate fed forward, has the
/// closed loop H(s) = C(s) / (s² + C(s)), C(s) = K + D′s + K/(Tᵢs); |H(jω_b)| = 1/√2 is
/// solved for ωₙ by bisection (|H(jω_b)| grows with ωₙ).
fn natural_frequency(tuning: &ServoTuning, dt: f64) -> f64 {
    let omega_b = std::f64::consts::TAU * tuning.bandwidth_hz;
    let gain_at_bandwidth = |omega_n: f64| {
        let k = omega_n * omega_n;
        let d = 2.0 * tuning.damping_ratio * omega_n + dt * k;
        let ti = INTEGRAL_TIME_PER_NATURAL_PERIOD / omega_n;
        let s = Complex::new(0.0, omega_b);
        let c = Complex::new(k, 0.0) + s * d + Complex::new(k, 0.0) / (s * ti);
        (c / (s * s + c)).norm()
    };
    let (mut low, mut high) = (omega_b / 50.0, omega_b * 50.0);
    for _ in 0..100 {
        let mid = (low * high).sqrt();
        if gain_at_bandwidth(mid) < std::f64::consts::FRAC_1_SQRT_2 {
            low = mid;
        } else {
            high = mid;
        }
    }
    (low * high).sqrt()
}
