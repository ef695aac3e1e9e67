//! The tracking law: find the wall, press on it with the set force, and travel along it until
//! the loop closes — without knowing the contour.

use nalgebra::{Point2, Rotation2, Vector2, Vector3};

use super::controller::{ControlStep, Controller};
use super::direction::TravelDirection;
use super::error::{ConfigError, Derived, Relation, check, check_against};
use super::feed::{Feed, FeedConfig, first_order};
use super::friction::{
    self, FrictionCompensation, FrictionConfig, FrictionIdentification, SlideDetector,
};
use super::interface::{CartesianCommand, HardwareInterface, Measurement};
use super::normal_law::NormalLaw;
use super::phase::{FinishReason, Phase, StopReason};
use super::sliding_onset::OnsetInput;
use super::stiffness::{StiffnessConfig, StiffnessEstimator, StiffnessSource};
use super::units::STANDARD_GRAVITY;

/// When the contour counts as traced.
///
/// The reference is where contact first *settled*: the first tracking period whose force
/// error is within [`SETTLED_FRACTION`] of the set point. The tool comes back to the wall at
/// that same force, so at the same depth F/k into the compliance, whatever F and k are; the
/// point where the force first crossed the contact threshold lies F/k shallower, and with a
/// high set point or a soft contact the returning tool would pass it farther away than any
/// closing distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopClosure {
    /// The tool must first get this far from the reference before a return counts, m.
    /// Default 10 mm.
    pub arm_distance_m: f64,
    /// The loop closes when the tool, back within this distance of the reference, has
    /// passed it along the wall, m. Default 1 mm.
    pub close_distance_m: f64,
    /// Path length (in contact) required before a return counts, m; an operator who knows the
    /// part's size may set it to most of the perimeter. Default 0.
    pub min_travel_m: f64,
    /// Finish once this much path (in contact) has been travelled, even without a return, m.
    /// For open runs along a wall. Default: none.
    pub max_travel_m: Option<f64>,
}

/// Contact counts as settled once |e| is within this fraction of the set point (the same 5 %
/// the report uses for the contact transient).
pub const SETTLED_FRACTION: f64 = 0.05;

impl Default for LoopClosure {
    fn default() -> Self {
        Self {
            arm_distance_m: 0.010,
            close_distance_m: 0.001,
            min_travel_m: 0.0,
            max_travel_m: None,
        }
    }
}

/// Every parameter of the tracking law, SI units, task frame T.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingConfig {
    /// Contact force set point F_set, N. Default 0.55 kgf = 5.3937 N (the paper's).
    pub setpoint_n: f64,
    /// Control period, s: each command spans one period. Default 10 ms.
    pub period_s: f64,
    /// Travel direction around the pocket. Default counter-clockwise.
    pub direction: TravelDirection,
    /// Direction to search for the wall in, in the task plane (normalised on construction).
    /// Default −y.
    pub search_direction_t: Vector2<f64>,
    /// In-plane force at which contact is declared, N. Default 0.5 N (five counts of the
    /// paper's 0.01 kgf sensor).
    pub contact_threshold_n: f64,
    /// In-plane force below which contact counts as lost, N (hysteresis below the threshold).
    /// Default 0.2 N.
    pub contact_lost_n: f64,
    /// Safety stop above this in-plane force, N. Default 20 N.
    pub max_force_n: f64,
    /// Safety stop if no wall is found within this distance of the start, m. Default 0.1 m.
    pub max_approach_distance_m: f64,
    /// Safety stop if contact stays lost longer than this, s. Default 1 s.
    pub max_contact_loss_s: f64,
    /// Safety stop if the tool centre is reported farther than this from where it started, m
    /// (a wild or corrupt pose). Default 0.5 m.
    pub max_excursion_m: f64,
    /// Time constant of the approach speed's first-order ramp, s: the arm accelerates
    /// smoothly toward the search speed instead of jumping to it, so the tool's own inertia
    /// does not show up on the sensor as a contact. Default 50 ms.
    pub approach_smoothing_s: f64,
    /// Tangential feed rule.
    pub feed: FeedConfig,
    /// When the run is complete.
    pub loop_closure: LoopClosure,
    /// How the wall normal is found when the wall has friction.
    pub friction: FrictionConfig,
    /// Whether and how the contact stiffness is identified online.
    pub stiffness: StiffnessConfig,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        Self {
            setpoint_n: 0.55 * STANDARD_GRAVITY,
            period_s: 0.010,
            direction: TravelDirection::CounterClockwise,
            search_direction_t: Vector2::new(0.0, -1.0),
            contact_threshold_n: 0.5,
            contact_lost_n: 0.2,
            max_force_n: 20.0,
            max_approach_distance_m: 0.1,
            max_contact_loss_s: 1.0,
            max_excursion_m: 0.5,
            approach_smoothing_s: 0.050,
            feed: FeedConfig::default(),
            loop_closure: LoopClosure::default(),
            friction: FrictionConfig::default(),
            stiffness: StiffnessConfig::default(),
        }
    }
}

impl TrackingConfig {
    fn validate(&self) -> Result<(), ConfigError> {
        let positive = |v: f64| v > 0.0;
        check("setpoint_n", self.setpoint_n, positive, "must be > 0")?;
        check("period_s", self.period_s, positive, "must be > 0")?;
        let search = self.search_direction_t;
        check("search_direction_t.x", search.x, |_| true, "")?;
        check("search_direction_t.y", search.y, |_| true, "")?;
        check(
            "search_direction_t",
            search.norm(),
            positive,
            "must not be zero",
        )?;
        check(
            "contact_threshold_n",
            self.contact_threshold_n,
            positive,
            "must be > 0",
        )?;
        check_against(
            "contact_threshold_n",
            self.contact_threshold_n,
            Derived {
                relation: Relation::Below,
                bound: self.setpoint_n,
                what: "the set point",
                set_by: &["setpoint_n"],
            },
        )?;
        check(
            "contact_lost_n",
            self.contact_lost_n,
            positive,
            "must be > 0",
        )?;
        check_against(
            "contact_lost_n",
            self.contact_lost_n,
            Derived {
                relation: Relation::AtMost,
                bound: self.contact_threshold_n,
                what: "the contact threshold",
                set_by: &["contact_threshold_n"],
            },
        )?;
        check_against(
            "max_force_n",
            self.max_force_n,
            Derived {
                relation: Relation::Above,
                bound: self.setpoint_n,
                what: "the set point",
                set_by: &["setpoint_n"],
            },
        )?;
        check(
            "max_approach_distance_m",
            self.max_approach_distance_m,
            positive,
            "must be > 0",
        )?;
        check(
            "max_contact_loss_s",
            self.max_contact_loss_s,
            positive,
            "must be > 0",
        )?;
        check(
            "max_excursion_m",
            self.max_excursion_m,
            positive,
            "must be > 0",
        )?;
        self.feed.validate()?;
        self.friction.validate()?;
        self.stiffness.validate()?;
        let closure = &self.loop_closure;
        check(
            "loop_closure.close_distance_m",
            closure.close_distance_m,
            positive,
            "must be > 0",
        )?;
        check_against(
            "loop_closure.close_distance_m",
            closure.close_distance_m,
            Derived {
                relation: Relation::Above,
                bound: self.feed.max_speed_m_s * self.period_s,
                what: "one period's travel at the full feed, or the tool can step over it",
                set_by: &["feed.max_speed_m_s", "period_s"],
            },
        )?;
        check_against(
            "loop_closure.arm_distance_m",
            closure.arm_distance_m,
            Derived {
                relation: Relation::Above,
                bound: closure.close_distance_m,
                what: "the closing distance",
                set_by: &["loop_closure.close_distance_m"],
            },
        )?;
        check(
            "loop_closure.min_travel_m",
            closure.min_travel_m,
            |v| v >= 0.0,
            "must be >= 0",
        )?;
        if let Some(max_travel) = closure.max_travel_m {
            check(
                "loop_closure.max_travel_m",
                max_travel,
                positive,
                "must be > 0",
            )?;
        }
        Ok(())
    }
}

/// The compliant contour-tracking controller.
///
/// | input (per period, [`Measurement`]) | unit | frame |
/// |---|---|---|
/// | time stamp | s | — |
/// | tool-centre position | m | T |
/// | sensor wrench, rotated by the sensor pose | N | S → T |
///
/// | output ([`ControlStep`]) | unit | frame |
/// |---|---|---|
/// | tool-centre displacement over the next period (z = 0) | m | T |
/// | phase, error, normal step, feed, wall normal | N, m, m/s | T |
///
/// The law, in contact: the wall normal n̂ is the direction of the in-plane force (the paper
/// ignores friction, so the force is normal to the wall), or with friction compensation the
/// normal [`super::friction`] finds, and e = F_set − F·n̂; the normal correction is
/// `−n̂ · step(e)` (toward the wall when the force is too low, away when too high); the feed is
/// `t̂ · v · period` with t̂ = n̂ turned by ∓90° for the travel direction and v from the
/// adaptive feed rule. The z component of every command is zero: the tool keeps its height.
///
/// `update` is deterministic, allocates nothing and reads no clock: time comes in with the
/// measurement.
#[derive(Debug, Clone)]
pub struct TrackingController {
    config: TrackingConfig,
    search_t: Vector2<f64>,
    law: NormalLaw,
    feed: Feed,
    phase: Phase,
    start_t: Option<Point2<f64>>,
    first_contact_t: Option<Point2<f64>>,
    /// Where contact first settled, and the travel tangent there: the loop's reference.
    closure_reference_t: Option<(Point2<f64>, Vector2<f64>)>,
    last_position_t: Option<Point2<f64>>,
    last_time_s: Option<f64>,
    wall_normal_t: Vector2<f64>,
    approach_speed_m_s: f64,
    travelled_m: f64,
    armed: bool,
    friction: FrictionIdentification,
    slide: SlideDetector,
    /// The feed commanded last period, m/s, and the force error then, N: motion counts as
    /// sliding along the wall only while the tool was fed along it on a steady contact.
    last_feed_m_s: f64,
    last_error_n: f64,
    stiffness: StiffnessEstimator,
}

/// The contact counts as loaded for the sliding detector while |e| is within this fraction
/// of the set point. Coulomb's ratio F_t / F_n = μ holds at any normal load, so the band only
/// keeps out the first loading and a contact coming off; the slide's own tests (the force
/// holding its direction, the motion along the wall) keep out corners and transients. It must
/// take in the error the unlearned friction itself causes: until μ̂ is known the tangent leans
/// off the wall by atan μ, and at high feed the loop settles there (1.35 N, a quarter of the
/// set point, at 40 mm/s round the Fig. 8 part with μ = 0.3), so a band of 0.2 shut out the
/// very slides μ̂ had to be learned from.
const STEADY_FRACTION: f64 = 0.5;

/// A measured force within this fraction of the set point (a part per billion) is at the set
/// point: e = 0, and both step laws take no step. Below it the difference is the arithmetic of
/// the frame change, not the measurement: a quantised reading at the set point's count (0.55
/// kgf is 55 counts of 0.01 kgf), turned from the sensor frame into the task frame, comes back
/// with rounding of about 10⁻¹⁶ of F, and short by F·ε²/2 when the sensor is tilted by ε out of
/// the task plane (10⁻¹² of F at the simulated arm's µrad tilts). Taking sign(e) of that
/// residue made the laws step ±Δx(0⁺) at every period the reading sat at the set point, and the
/// force RMS hang on the rounding. A part per billion is far below what any force sensor
/// resolves (the paper's count is 1.8 % of its set point) and covers tilts up to 45 µrad.
pub const SETPOINT_MATCH_FRACTION: f64 = 1e-9;

impl TrackingController {
    /// Builds the controller with the normal law `law` (a [`StepLaw`](super::StepLaw)
    /// converts), rejecting invalid parameters with an error naming them.
    pub fn new(config: TrackingConfig, law: impl Into<NormalLaw>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            search_t: config.search_direction_t.normalize(),
            feed: Feed::new(config.feed),
            config,
            law: law.into(),
            phase: Phase::Approach,
            start_t: None,
            first_contact_t: None,
            closure_reference_t: None,
            last_position_t: None,
            last_time_s: None,
            wall_normal_t: Vector2::zeros(),
            approach_speed_m_s: 0.0,
            travelled_m: 0.0,
            armed: false,
            friction: FrictionIdentification::new(&config.friction),
            slide: SlideDetector::new(),
            last_feed_m_s: 0.0,
            last_error_n: f64::INFINITY,
            stiffness: StiffnessEstimator::new(config.stiffness, config.setpoint_n),
        })
    }

    /// The configuration in force.
    pub fn config(&self) -> &TrackingConfig {
        &self.config
    }

    /// The normal law in force.
    pub fn law(&self) -> &NormalLaw {
        &self.law
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Where contact was first made (tool centre, task plane), once it has been.
    pub fn first_contact_t(&self) -> Option<Point2<f64>> {
        self.first_contact_t
    }

    /// Where contact first settled (tool centre, task plane): the point the loop closes
    /// on, once there is one.
    pub fn closure_reference_t(&self) -> Option<Point2<f64>> {
        self.closure_reference_t.map(|(point, _)| point)
    }

    /// One read → update → write cycle on `hardware`; returns what was read and decided.
    pub fn cycle<H: HardwareInterface>(
        &mut self,
        hardware: &mut H,
    ) -> Result<(Measurement, ControlStep), H::Error> {
        let measurement = hardware.read()?;
        let step = self.update(&measurement);
        hardware.write(&step.command)?;
        Ok((measurement, step))
    }

    /// Decides the command for the next period from one measurement.
    pub fn update(&mut self, measurement: &Measurement) -> ControlStep {
        let time_s = measurement.time_s;
        if self.phase.is_terminal() {
            return self.hold(time_s, 0.0, 0.0);
        }
        if !measurement.is_finite() {
            let last_good_time_s = self.last_time_s.unwrap_or(0.0);
            return self.stop(last_good_time_s, 0.0, StopReason::NonFiniteInput);
        }
        if self.last_time_s.is_some_and(|last| time_s <= last) {
            return self.stop(time_s, 0.0, StopReason::TimeNotIncreasing { time_s });
        }
        self.last_time_s = Some(time_s);

        let position = measurement.tool_centre_t.xy();
        let start = *self.start_t.get_or_insert(position);
        let excursion = (position - start).norm();
        if excursion > self.config.max_excursion_m {
            return self.stop(
                time_s,
                0.0,
                StopReason::OutOfWorkspace {
                    distance_m: excursion,
                },
            );
        }
        let force_t = measurement.force_t().xy();
        let force_n = force_t.norm();
        if force_n > self.config.max_force_n {
            return self.stop(time_s, force_n, StopReason::OverForce { force_n });
        }
        let motion = self.last_position_t.map(|last| position - last);
        if let (Some(motion), Phase::Tracking | Phase::Recovering { .. }) = (motion, self.phase) {
            self.travelled_m += motion.norm();
        }
        self.last_position_t = Some(position);
        let steady = self.phase == Phase::Tracking
            && self.last_feed_m_s >= self.config.friction.min_speed_m_s
            && self.last_error_n.abs() <= STEADY_FRACTION * self.config.setpoint_n;
        let sliding = self.slide.update(
            motion,
            steady,
            force_t,
            &self.config.friction,
            self.config.period_s,
        );

        let in_contact = match self.phase {
            Phase::Tracking => force_n >= self.config.contact_lost_n,
            _ => force_n >= self.config.contact_threshold_n,
        };
        let mut normal_force_n = force_n;
        let estimating = self.config.friction.compensation == FrictionCompensation::Estimated;
        if in_contact && estimating {
            self.friction.onset.update(
                OnsetInput {
                    force_t,
                    fed: self.last_feed_m_s >= self.config.friction.min_speed_m_s,
                    at_rest: self.last_feed_m_s == 0.0,
                    moved_m: motion.map_or(0.0, |m| m.norm()),
                },
                self.config.direction,
                self.config.period_s,
            );
        }
        if in_contact {
            self.wall_normal_t = friction::wall_normal(
                self.config.friction.compensation,
                force_t,
                sliding,
                self.config.direction,
                &mut self.friction,
                self.config.period_s,
            );
            if self.config.friction.compensation != FrictionCompensation::None {
                normal_force_n = force_t.dot(&self.wall_normal_t);
            }
            if self.estimating_stiffness() {
                self.stiffness.update(position, force_t, self.wall_normal_t);
            }
            self.law
                .observe_wall(self.wall_normal_t, motion.map_or(0.0, |m| m.norm()));
            if self.first_contact_t.is_none() {
                self.first_contact_t = Some(position);
            }
            self.phase = Phase::Tracking;
            let error_n = self.force_error_n(normal_force_n);
            if self.closure_reference_t.is_none()
                && error_n.abs() <= SETTLED_FRACTION * self.config.setpoint_n
            {
                let tangent = self.config.direction.tangent(self.wall_normal_t);
                self.closure_reference_t = Some((position, tangent));
            }
            if let Some(reason) = self.finish_reason(position) {
                self.phase = Phase::Finished(reason);
                return self.hold(time_s, force_n, normal_force_n);
            }
        } else {
            self.friction.onset.lose_contact();
            self.stiffness.end_stretch();
            self.law.lose_wall();
            match self.phase {
                Phase::Approach if excursion > self.config.max_approach_distance_m => {
                    let reason = StopReason::NoContactFound {
                        distance_m: excursion,
                    };
                    return self.stop(time_s, force_n, reason);
                }
                Phase::Approach => {}
                Phase::Recovering { since_s }
                    if time_s - since_s > self.config.max_contact_loss_s =>
                {
                    let reason = StopReason::ContactLost {
                        duration_s: time_s - since_s,
                    };
                    return self.stop(time_s, force_n, reason);
                }
                Phase::Recovering { .. } => {}
                _ => self.phase = Phase::Recovering { since_s: time_s },
            }
        }

        let error_n = self.force_error_n(normal_force_n);
        let mut law_step_m = self.law.step_m(error_n, self.phase == Phase::Tracking);
        let period = self.config.period_s;
        let loading_gently = self.loading_gently();
        if loading_gently {
            law_step_m = law_step_m.min(self.config.stiffness.loading_speed_m_s * period);
        }
        let (displacement, normal_step_m, feed_m_s) = match self.phase {
            Phase::Tracking => {
                let feed = if loading_gently {
                    self.feed.halt();
                    0.0
                } else {
                    self.feed.update(error_n, self.law.feed_limit_m_s(), period)
                };
                let travel_m = feed * period;
                let here = self.config.direction.tangent(self.wall_normal_t);
                // Along the tangent of the coming arc's middle, for a law that estimates it.
                let turn = self.law.turn_ahead_rad(travel_m);
                let tangent = if turn == 0.0 {
                    here
                } else {
                    Rotation2::new(turn) * here
                };
                let d = -self.wall_normal_t * law_step_m + tangent * feed * period;
                (d, law_step_m, feed)
            }
            Phase::Recovering { .. } => {
                self.feed.halt();
                (-self.wall_normal_t * law_step_m, law_step_m, 0.0)
            }
            _ => {
                self.feed.halt();
                self.approach_speed_m_s = first_order(
                    self.approach_speed_m_s,
                    law_step_m / period,
                    period,
                    self.config.approach_smoothing_s,
                );
                let step = self.approach_speed_m_s * period;
                (self.search_t * step, step, 0.0)
            }
        };
        self.last_feed_m_s = feed_m_s;
        self.last_error_n = error_n;
        ControlStep {
            time_s,
            phase: self.phase,
            force_n,
            normal_force_n,
            error_n,
            normal_step_m,
            feed_m_s,
            wall_normal_t: self.wall_normal_t,
            travelled_m: self.travelled_m,
            friction: self.friction.estimate(),
            stiffness: self.stiffness.estimate(),
            command: CartesianCommand {
                displacement_t: Vector3::new(displacement.x, displacement.y, 0.0),
                duration_s: self.config.period_s,
            },
        }
    }

    /// Whether the contact stiffness is being identified.
    fn estimating_stiffness(&self) -> bool {
        self.config.stiffness.source == StiffnessSource::Estimated
    }

    /// Whether the law loads the contact at the bounded rate, straight into the wall and
    /// without feeding along it: identifying the stiffness, not sure yet, in contact and
    /// before contact first settled (the rise the estimate learns from, free of sliding).
    /// Later, a bound on the step toward the wall would cost contact at convex corners.
    fn loading_gently(&self) -> bool {
        self.estimating_stiffness()
            && !self.stiffness.is_sure()
            && self.phase == Phase::Tracking
            && self.closure_reference_t.is_none()
    }

    /// Whether the run is complete at `position` (in contact).
    fn finish_reason(&mut self, position: Point2<f64>) -> Option<FinishReason> {
        let closure = &self.config.loop_closure;
        if closure
            .max_travel_m
            .is_some_and(|max| self.travelled_m >= max)
        {
            return Some(FinishReason::TravelDone);
        }
        let (reference, tangent) = self.closure_reference_t?;
        let offset = position - reference;
        let distance = offset.norm();
        if distance > closure.arm_distance_m {
            self.armed = true;
        }
        let closed = self.armed
            && self.travelled_m >= closure.min_travel_m
            && distance <= closure.close_distance_m
            && offset.dot(&tangent) >= 0.0;
        closed.then_some(FinishReason::LoopClosed)
    }

    /// The force error e = F_set − F_n, N: zero when F_n is at the set point to within
    /// [`SETPOINT_MATCH_FRACTION`].
    fn force_error_n(&self, normal_force_n: f64) -> f64 {
        let setpoint_n = self.config.setpoint_n;
        let error_n = setpoint_n - normal_force_n;
        if error_n.abs() <= SETPOINT_MATCH_FRACTION * setpoint_n {
            0.0
        } else {
            error_n
        }
    }

    fn stop(&mut self, time_s: f64, force_n: f64, reason: StopReason) -> ControlStep {
        self.phase = Phase::Stopped(reason);
        self.hold(time_s, force_n, force_n)
    }

    /// A zero command in the current (terminal) phase.
    fn hold(&mut self, time_s: f64, force_n: f64, normal_force_n: f64) -> ControlStep {
        self.feed.halt();
        self.last_feed_m_s = 0.0;
        let error_n = if normal_force_n.is_finite() {
            self.force_error_n(normal_force_n)
        } else {
            0.0
        };
        ControlStep {
            time_s,
            phase: self.phase,
            force_n,
            normal_force_n,
            error_n,
            normal_step_m: 0.0,
            feed_m_s: 0.0,
            wall_normal_t: self.wall_normal_t,
            travelled_m: self.travelled_m,
            friction: self.friction.estimate(),
            stiffness: self.stiffness.estimate(),
            command: CartesianCommand::hold(self.config.period_s),
        }
    }
}

/// The paper's controller on the open interface: named after its step law (`fuzzy`,
/// `constant`).
impl Controller for TrackingController {
    fn name(&self) -> &str {
        self.law.name()
    }

    fn period_s(&self) -> f64 {
        self.config.period_s
    }

    fn setpoint_n(&self) -> f64 {
        self.config.setpoint_n
    }

    fn friction_compensation(&self) -> FrictionCompensation {
        self.config.friction.compensation
    }

    fn update(&mut self, measurement: &Measurement) -> ControlStep {
        TrackingController::update(self, measurement)
    }
}
