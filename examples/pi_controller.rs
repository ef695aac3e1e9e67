//! Your own controller on the rig, without forking: a plain PI force law with the paper's
//! tangent-from-force tracking, written against the open controller interface of the
//! `scorbot-control` crate and handed to the rig's whole command line.
//!
//! ```sh
//! cargo run --release --example pi_controller -- run scenarios/fig08_path.toml --out runs/pi
//! ```
//!
//! writes what `scorbot-sim run` writes (trace.csv, metrics.json, the figures,
//! recording.rrd), scored by the same code; `sweep run`, `sweep run-one` (what Slurm and
//! HyperQueue launch), `suite` and `control` take this law too.
//!
//! The law, once per period T in the task plane: n̂ = F/|F| is the wall normal (the force's
//! direction, as the paper takes it), e = F_set − |F|, and the tool moves by
//! `−n̂ · v_n · T + t̂ · v_feed · T` with the normal velocity v_n = Kp·e + Ki·∫e toward the
//! wall (the integral frozen out of contact and clamped, the anti-windup) and t̂ the tangent
//! for the travel direction. Before contact it moves along the search direction; after
//! losing contact it stops feeding and presses back toward the last wall; it finishes when
//! it is back where its contact first settled.

use std::process::ExitCode;

use nalgebra::{Point2, Vector2, Vector3};
use scorbot_control::{
    BoxedController, CartesianCommand, ControlStep, Controller, FinishReason, Measurement, Phase,
    StopReason, TravelDirection,
};
use scorbot_sim::scenario::Scenario;

/// The PI law's gains and limits, SI units.
#[derive(Debug, Clone, Copy)]
struct PiGains {
    /// Normal velocity per newton of force error, m/(s·N).
    kp: f64,
    /// Normal velocity per newton-second of integrated error, m/(s²·N).
    ki: f64,
    /// The largest normal velocity the integral alone may command, m/s (anti-windup).
    integral_limit_m_s: f64,
}

impl PiGains {
    /// Gains for a contact of stiffness `k` (N/m) sampled every `period_s`: the force answers
    /// a normal velocity v with Ḟ = k·v, so Kp = 0.3 / (k·T) closes the proportional loop at
    /// 30 % of the force error a period, well inside the stability bound of 2, and the
    /// integral's corner sits a decade below it.
    fn for_contact(k: f64, period_s: f64) -> Self {
        let kp = 0.3 / (k * period_s);
        Self {
            kp,
            ki: kp * 0.03 / period_s,
            integral_limit_m_s: 0.005,
        }
    }
}

/// A PI force law that follows an unknown contour.
#[derive(Debug, Clone)]
struct PiForceLaw {
    gains: PiGains,
    period_s: f64,
    setpoint_n: f64,
    contact_n: f64,
    max_force_n: f64,
    feed_m_s: f64,
    approach_m_s: f64,
    search_t: Vector2<f64>,
    direction: TravelDirection,
    integral_n_s: f64,
    normal_t: Vector2<f64>,
    lost_since_s: Option<f64>,
    reference_t: Option<Point2<f64>>,
    armed: bool,
    phase: Phase,
}

impl PiForceLaw {
    /// The law for `scenario`: its period, set point, feed, search and travel directions and
    /// believed stiffness.
    fn for_scenario(scenario: &Scenario) -> Self {
        let config = scenario.controller.config();
        let stiffness = 1.0 / scenario.compensation.compliance_m_per_n;
        Self {
            gains: PiGains::for_contact(stiffness, config.period_s),
            period_s: config.period_s,
            setpoint_n: config.setpoint_n,
            contact_n: config.contact_threshold_n,
            max_force_n: config.max_force_n,
            feed_m_s: config.feed.max_speed_m_s,
            approach_m_s: 0.005,
            search_t: config.search_direction_t.normalize(),
            direction: config.direction,
            integral_n_s: 0.0,
            normal_t: Vector2::zeros(),
            lost_since_s: None,
            reference_t: None,
            armed: false,
            phase: Phase::Approach,
        }
    }

    /// The normal velocity toward the wall for the force error `error_n`, m/s, integrating
    /// while in contact.
    fn normal_velocity(&mut self, error_n: f64, in_contact: bool) -> f64 {
        if in_contact {
            let limit = self.gains.integral_limit_m_s / self.gains.ki;
            self.integral_n_s = (self.integral_n_s + error_n * self.period_s).clamp(-limit, limit);
        }
        self.gains.kp * error_n + self.gains.ki * self.integral_n_s
    }

    /// Whether the loop has closed at `position`: back within 1 mm of where the contact first
    /// settled, after going at least 10 mm away.
    fn closed(&mut self, position: Point2<f64>) -> bool {
        let Some(reference) = self.reference_t else {
            return false;
        };
        let distance = (position - reference).norm();
        self.armed |= distance > 0.010;
        self.armed && distance < 0.001
    }
}

impl Controller for PiForceLaw {
    fn name(&self) -> &str {
        "pi"
    }

    fn period_s(&self) -> f64 {
        self.period_s
    }

    fn setpoint_n(&self) -> f64 {
        self.setpoint_n
    }

    fn update(&mut self, measurement: &Measurement) -> ControlStep {
        let hold = CartesianCommand::hold(self.period_s);
        if matches!(self.phase, Phase::Finished(_) | Phase::Stopped(_)) {
            return ControlStep::from_command(measurement, self.setpoint_n, self.phase, hold);
        }
        let force_t = measurement.force_t().xy();
        let force_n = force_t.norm();
        let position = measurement.tool_centre_t.xy();
        if force_n > self.max_force_n {
            self.phase = Phase::Stopped(StopReason::OverForce { force_n });
            return ControlStep::from_command(measurement, self.setpoint_n, self.phase, hold);
        }
        let in_contact = force_n >= self.contact_n;
        let error_n = self.setpoint_n - force_n;
        let displacement = if in_contact {
            self.normal_t = force_t / force_n;
            self.lost_since_s = None;
            self.phase = Phase::Tracking;
            if self.reference_t.is_none() && error_n.abs() < 0.05 * self.setpoint_n {
                self.reference_t = Some(position);
            }
            if self.closed(position) {
                self.phase = Phase::Finished(FinishReason::LoopClosed);
                return ControlStep::from_command(measurement, self.setpoint_n, self.phase, hold);
            }
            let v_n = self.normal_velocity(error_n, true);
            let tangent = self.direction.tangent(self.normal_t);
            (-self.normal_t * v_n + tangent * self.feed_m_s) * self.period_s
        } else if self.normal_t == Vector2::zeros() {
            self.search_t * self.approach_m_s * self.period_s
        } else {
            let since = *self.lost_since_s.get_or_insert(measurement.time_s);
            if measurement.time_s - since > 1.0 {
                self.phase = Phase::Stopped(StopReason::ContactLost {
                    duration_s: measurement.time_s - since,
                });
                return ControlStep::from_command(measurement, self.setpoint_n, self.phase, hold);
            }
            self.phase = Phase::Recovering { since_s: since };
            -self.normal_t * self.normal_velocity(error_n, false) * self.period_s
        };
        let command = CartesianCommand {
            displacement_t: Vector3::new(displacement.x, displacement.y, 0.0),
            duration_s: self.period_s,
        };
        ControlStep {
            wall_normal_t: self.normal_t,
            ..ControlStep::from_command(measurement, self.setpoint_n, self.phase, command)
        }
    }
}

/// The rig's controllers for `scenario`: this law alone.
fn pi_controllers(scenario: &Scenario) -> Result<Vec<BoxedController>, String> {
    Ok(vec![Box::new(PiForceLaw::for_scenario(scenario))])
}

fn main() -> ExitCode {
    scorbot_sim::cli::main_with(&pi_controllers)
}
