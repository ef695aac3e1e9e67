//! Finding the wall normal when the wall has friction, from what a real rig measures: the
//! wrist force and the encoder path of the tool centre.
//!
//! A probe sliding along a wall with Coulomb friction μ feels F = F_n (n̂ − μ ŝ), ŝ the
//! sliding direction: the force leans against the motion by φ = atan μ. The paper's law takes
//! F̂ for the normal, so it holds |F| (not F_n) at the set point, steers a tangent tilted by φ
//! off the wall, and radius compensation misplaces the wall by r(1 − cos φ) across it and
//! r·sin φ along it.
//!
//! - [`FrictionCompensation::Velocity`]: the tangent is the measured direction of motion, the
//!   normal perpendicular to it on the force's side; below a speed threshold (a corner, a
//!   stop) the force direction stands in.
//! - [`FrictionCompensation::Estimated`]: μ is estimated online while sliding, by recursive
//!   least squares with exponential forgetting on the regression f_t = μ·f_n (the force's
//!   components against and across the motion), and the normal is the force direction turned
//!   by atan μ̂ toward the motion, once the estimate is sure (20 samples, standard error
//!   ≤ 0.02); before, by the μ read off the start of the first slide
//!   ([`super::sliding_onset`]), and before that, the force direction; the normal turns
//!   onto a new μ at a bounded rate. μ is a property of the two surfaces, slow to change, so
//!   the estimate holds through corners and stops where the motion direction is unknown or
//!   noisy; forgetting (λ = 0.995 per sample, a memory of about 200 samples, 2 s at 100 Hz)
//!   follows a change of material. A scalar RLS is the exact least-squares fit of the
//!   weighted history, cheap and allocation-free; a Kalman filter on a random-walk μ is the
//!   same recursion with another name for λ.

use nalgebra::Vector2;

use super::direction::TravelDirection;
use super::error::{ConfigError, check};
use super::feed::first_order;
use super::sliding_onset::{MU_MAX, SlidingOnset};

/// How the tracking law finds the wall normal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FrictionCompensation {
    /// The paper's law: the normal is the force direction.
    #[default]
    None,
    /// The normal is perpendicular to the measured motion (the force direction when slow).
    Velocity,
    /// The force direction turned by atan μ̂ toward the motion, μ̂ estimated while sliding.
    Estimated,
}

impl FrictionCompensation {
    /// The name scenarios and reports use: `none`, `velocity`, `estimated`.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Velocity => "velocity",
            Self::Estimated => "estimated",
        }
    }
}

/// Parameters of the friction compensation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionConfig {
    /// Which compensation. Default none (the paper's law).
    pub compensation: FrictionCompensation,
    /// The tool must move at least this fast along the wall for its motion to give the
    /// tangent (and to feed the estimator), m/s. Default 2 mm/s.
    pub min_speed_m_s: f64,
    /// RLS forgetting factor λ per sample, in (0, 1]. Default 0.995.
    pub forgetting: f64,
}

impl Default for FrictionConfig {
    fn default() -> Self {
        Self {
            compensation: FrictionCompensation::None,
            min_speed_m_s: 0.002,
            forgetting: 0.995,
        }
    }
}

impl FrictionConfig {
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        check(
            "friction.min_speed_m_s",
            self.min_speed_m_s,
            |v| v > 0.0,
            "must be > 0",
        )?;
        check(
            "friction.forgetting",
            self.forgetting,
            |v| v > 0.0 && v <= 1.0,
            "must be in (0, 1]",
        )?;
        Ok(())
    }
}

/// The estimate of μ and how sure it is (the default: no sample yet, μ̂ = 0).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrictionEstimate {
    /// μ̂ (0 before any sliding sample).
    pub mu: f64,
    /// Standard error of μ̂ from the residuals and the information collected, or `None`
    /// before two samples.
    pub std_error: Option<f64>,
    /// Sliding samples used so far.
    pub samples: usize,
    /// The μ that turned the wall normal this period: μ̂ once it is sure, the μ read off the
    /// start of the first slide before, 0 before either (and always without the `estimated`
    /// compensation).
    pub steering_mu: f64,
}

/// Recursive least squares of μ in f_t = μ·f_n, with exponential forgetting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionEstimator {
    forgetting: f64,
    mu: f64,
    /// P = (Σ λ^(n−i) f_n,i²)⁻¹, 1/N².
    covariance: f64,
    /// Exponentially weighted mean of the squared residuals, N².
    residual_power: f64,
    samples: usize,
}

/// Prior covariance of μ̂ per N² of regressor: a flat prior (μ̂ starts at 0 and the first
/// samples decide).
const PRIOR_COVARIANCE: f64 = 1e3;

impl FrictionEstimator {
    /// An estimator with no samples, μ̂ = 0.
    pub fn new(forgetting: f64) -> Self {
        Self {
            forgetting,
            mu: 0.0,
            covariance: PRIOR_COVARIANCE,
            residual_power: 0.0,
            samples: 0,
        }
    }

    /// One sliding sample: `normal_n` = F·n̂ (across the motion, on the force's side),
    /// `friction_n` = −F·ŝ (against the motion), N.
    pub fn update(&mut self, normal_n: f64, friction_n: f64) {
        let innovation = friction_n - self.mu * normal_n;
        let gain =
            self.covariance * normal_n / (self.forgetting + normal_n * normal_n * self.covariance);
        self.mu += gain * innovation;
        self.covariance = (self.covariance - gain * normal_n * self.covariance) / self.forgetting;
        // The residual after the update: the misfit of the data to the estimate, not to the
        // prior (the flat prior's first innovation is the whole friction force).
        let residual = friction_n - self.mu * normal_n;
        let weight = 1.0 - self.forgetting.min(0.999);
        self.residual_power = if self.samples == 0 {
            residual * residual
        } else {
            (1.0 - weight) * self.residual_power + weight * residual * residual
        };
        self.samples += 1;
    }

    /// The estimate now, steering with `steering_mu`.
    fn estimate_steering(&self, steering_mu: f64) -> FrictionEstimate {
        FrictionEstimate {
            mu: self.mu,
            std_error: self.std_error(),
            samples: self.samples,
            steering_mu,
        }
    }

    /// The estimate now (`steering_mu` is μ̂ once it is sure, 0 before).
    pub fn estimate(&self) -> FrictionEstimate {
        self.estimate_steering(self.confident_mu().unwrap_or(0.0))
    }

    /// The standard error of μ̂ from the residuals and the information collected, once there
    /// are two samples.
    fn std_error(&self) -> Option<f64> {
        (self.samples >= 2).then(|| (self.covariance * self.residual_power).max(0.0).sqrt())
    }

    /// μ̂, clamped to what the steering believes, once it is sure.
    fn confident_mu(&self) -> Option<f64> {
        let confident = self.samples >= MU_CONFIDENT_SAMPLES
            && self
                .std_error()
                .is_some_and(|e| e <= MU_CONFIDENT_STD_ERROR);
        confident.then(|| self.mu.clamp(0.0, MU_MAX))
    }
}

/// Time constant of the smoothing of the encoder motion that gives the sliding direction, s.
/// Each period's motion also holds the normal correction (a 3 µm dither against 100 µm of
/// feed on the set point, tens of µm in a transient): unsmoothed, its direction swings by
/// degrees from period to period, and a normal taken from it steers the feed by the same.
const SLIDE_SMOOTHING_S: f64 = 0.1;

/// The motion counts as sliding along the wall only while it leans at most this far into the
/// wall (cosine of 90° + 60°, from the force): friction up to μ = 1.5 leans the force 56°
/// against the motion, while a tool pressing into the wall moves against the force.
const SLIDE_MAX_COS_TO_FORCE: f64 = -0.866;

/// μ̂ steers the normal only once its standard error is this small; before, the onset
/// reading does, or none (the paper's law). The first samples of a slide include the break
/// from sticking, whose friction is no estimate of μ.
const MU_CONFIDENT_STD_ERROR: f64 = 0.02;

/// μ̂ steers the normal only after this many sliding samples: a handful of samples fit one
/// parameter almost exactly, and their residuals say nothing yet about the noise.
const MU_CONFIDENT_SAMPLES: usize = 20;

/// A slide along the wall, as the encoder path and the force saw it over the last periods.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Slide {
    /// The smoothed motion over a period, m.
    pub motion_t: Vector2<f64>,
    /// The force smoothed alike, N: on an arc both turn with the same lag, so the angle
    /// between them (which is atan μ) survives the smoothing.
    pub force_t: Vector2<f64>,
    /// Whether the force's direction has held still (a straight wall or a wide arc) for
    /// [`SLIDE_STRAIGHT_RUN_S`]: only then does the slide feed the friction estimate.
    pub straight: bool,
}

/// The slide counts only while the force's direction stays within this of its smoothed
/// direction (cosine of 2°): where it turns (corners, tight arcs) the smoothed motion and
/// force lag the wall's tangent, and the friction they show is biased by the lag.
const SLIDE_MIN_COS_TO_SMOOTHED_FORCE: f64 = 0.999_39;

/// The force's direction must have held for this long before the slide feeds the estimate,
/// s (three smoothing time constants): the smoothing remembers what came before, and while
/// friction builds (or the wall turns) the tool also moves into the wall, which tilts the
/// smoothed motion and shows as friction. After three time constants 5 % of the smoothing's
/// weight is older than the straight run; after two it was 14 %, and at μ = 0.6 μ̂ came in
/// at 0.66, 2.4° of normal for a second.
const SLIDE_STRAIGHT_RUN_S: f64 = 3.0 * SLIDE_SMOOTHING_S;

/// Tells from the encoder path whether, and which way, the tool slides along the wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SlideDetector {
    /// The filter's running sums, started from zero.
    smoothed: Option<Slide>,
    /// The weight the sums have gathered, 1 − (1 − a)ⁿ after n periods.
    weight: f64,
    /// Periods smoothed since the slide began.
    periods: usize,
    /// Periods since the force's direction last left its smoothed one by more than 2°.
    straight_periods: usize,
}

impl SlideDetector {
    /// Nothing seen yet.
    pub(crate) fn new() -> Self {
        Self {
            smoothed: None,
            weight: 0.0,
            periods: 0,
            straight_periods: 0,
        }
    }

    /// Takes the last period's encoder motion (`None` at the first period) and the force,
    /// and returns the smoothed slide if the tool slides: `steady` when the tool was fed
    /// along the wall last period, at least at the minimum speed, on a loaded contact; the smoothed motion at least the minimum speed and along the wall, not into
    /// it; and the smoothing warmed up over two time constants. Out of steady sliding the
    /// smoothing restarts.
    pub(crate) fn update(
        &mut self,
        motion_t: Option<Vector2<f64>>,
        steady: bool,
        force_t: Vector2<f64>,
        config: &FrictionConfig,
        period_s: f64,
    ) -> Option<Slide> {
        let Some(motion) = motion_t.filter(|_| steady) else {
            self.smoothed = None;
            self.periods = 0;
            self.weight = 0.0;
            self.straight_periods = 0;
            return None;
        };
        self.periods += 1;
        // An exponentially weighted mean over the slide so far: the filter starts from zero
        // and its output is divided by the weight it has gathered, 1 − (1 − a)ⁿ, so the first
        // period weighs what its age says rather than the whole history before it (the
        // first period of a slide still carries the contact's settling, a step into the wall).
        let smooth = |old: Vector2<f64>, new: Vector2<f64>| {
            Vector2::new(
                first_order(old.x, new.x, period_s, SLIDE_SMOOTHING_S),
                first_order(old.y, new.y, period_s, SLIDE_SMOOTHING_S),
            )
        };
        let old = self.smoothed.unwrap_or(Slide {
            motion_t: Vector2::zeros(),
            force_t: Vector2::zeros(),
            straight: false,
        });
        self.weight = first_order(self.weight, 1.0, period_s, SLIDE_SMOOTHING_S);
        let sums = Slide {
            motion_t: smooth(old.motion_t, motion),
            force_t: smooth(old.force_t, force_t),
            straight: false,
        };
        self.smoothed = Some(sums);
        let mut slide = Slide {
            motion_t: sums.motion_t / self.weight,
            force_t: sums.force_t / self.weight,
            straight: false,
        };
        let length = slide.motion_t.norm();
        let force = slide.force_t.norm();
        let along_wall = force > 0.0
            && slide.motion_t.dot(&slide.force_t) >= SLIDE_MAX_COS_TO_FORCE * length * force;
        let holding = force > 0.0
            && slide.force_t.dot(&force_t)
                >= SLIDE_MIN_COS_TO_SMOOTHED_FORCE * force * force_t.norm();
        self.straight_periods = if holding {
            self.straight_periods + 1
        } else {
            0
        };
        slide.straight = self.straight_periods as f64 * period_s >= SLIDE_STRAIGHT_RUN_S;
        let warm = self.periods as f64 * period_s >= 2.0 * SLIDE_SMOOTHING_S;
        (warm && length >= config.min_speed_m_s * period_s && along_wall).then_some(slide)
    }
}

/// What the friction compensation knows of μ: the sliding estimate and the onset reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FrictionIdentification {
    /// Recursive least squares over steady, straight slides.
    pub estimator: FrictionEstimator,
    /// The reading off the start of the first slide.
    pub onset: SlidingOnset,
    /// The angle the normal is turned from the force by now, atan of the μ that steers, rad:
    /// it follows atan μ̂ (or the onset reading) at most [`STEERING_RATE_RAD_S`] fast.
    steering_rad: f64,
}

/// How fast the steering may turn the normal, rad/s (600°/s, 6° a period at 100 Hz). A
/// jump of the normal is a step of the controlled force F·n̂, which the law answers with a
/// step in position: at μ = 0.49 taking the onset reading (29°) at once stepped it by 1.13 N;
/// turned in at 600°/s, 0.55 N, for 0.02° more normal-angle RMS over fig08_friction's loop
/// (300°/s: 0.53 N and 0.06° more; 1000°/s: 0.67 N).
const STEERING_RATE_RAD_S: f64 = 600.0 * std::f64::consts::PI / 180.0;

impl FrictionIdentification {
    /// Nothing known yet.
    pub(crate) fn new(config: &FrictionConfig) -> Self {
        Self {
            estimator: FrictionEstimator::new(config.forgetting),
            onset: SlidingOnset::new(),
            steering_rad: 0.0,
        }
    }

    /// Turns the steering one period of `period_s` toward atan of the μ known best (μ̂ once
    /// sure, else the onset reading, else 0), and returns the angle, rad.
    fn steer(&mut self, period_s: f64) -> f64 {
        let mu = self.estimator.confident_mu().or(self.onset.mu());
        let target = mu.unwrap_or(0.0).atan();
        let most = STEERING_RATE_RAD_S * period_s;
        self.steering_rad += (target - self.steering_rad).clamp(-most, most);
        self.steering_rad
    }

    /// The estimate now, with the μ that steers.
    pub(crate) fn estimate(&self) -> FrictionEstimate {
        self.estimator.estimate_steering(self.steering_rad.tan())
    }
}

/// The wall normal (unit, from the wall into the pocket) the compensation gives for the
/// in-plane force `force_t` (non-zero), the slide if the tool slid steadily, the travel
/// direction and what is known of μ, once a control period of `period_s`. Updates the
/// estimator with the slide, and the steering.
pub(crate) fn wall_normal(
    compensation: FrictionCompensation,
    force_t: Vector2<f64>,
    slide: Option<Slide>,
    direction: TravelDirection,
    identification: &mut FrictionIdentification,
    period_s: f64,
) -> Vector2<f64> {
    let force_direction = force_t / force_t.norm();
    let axes = slide.map(|slide| {
        let along = slide.motion_t / slide.motion_t.norm();
        let across = Vector2::new(-along.y, along.x);
        let across = if across.dot(&slide.force_t) < 0.0 {
            -across
        } else {
            across
        };
        (along, across, slide.force_t, slide.straight)
    });
    match compensation {
        FrictionCompensation::None => force_direction,
        FrictionCompensation::Velocity => axes.map_or(force_direction, |(_, n, _, _)| n),
        FrictionCompensation::Estimated => {
            if let Some((along, across, force, true)) = axes {
                identification
                    .estimator
                    .update(force.dot(&across), -force.dot(&along));
            }
            // Until μ is known, the paper's normal: the motion would give a better one on a
            // straight wall, but on a position-servoed arm the encoders report the commanded
            // motion, so a normal taken from it steers its own next command and, at μ = 0.5,
            // dived 0.6 mm into the wall within 0.1 s (measured).
            normal_turned(force_direction, identification.steer(period_s), direction)
        }
    }
}

/// The wall normal under a force of direction `force_direction` (unit) sliding with
/// friction `mu` in `direction`: the force leans against the motion by φ = atan μ, so the
/// normal is the force turned back toward the motion, by −φ for counter-clockwise travel (the
/// tangent is the normal turned −90°) and by +φ for clockwise.
pub fn normal_under_friction(
    force_direction: Vector2<f64>,
    mu: f64,
    direction: TravelDirection,
) -> Vector2<f64> {
    normal_turned(force_direction, mu.atan(), direction)
}

/// The force direction (unit) turned back toward the motion by `phi` (rad, φ = atan μ).
fn normal_turned(
    force_direction: Vector2<f64>,
    phi: f64,
    direction: TravelDirection,
) -> Vector2<f64> {
    let angle = match direction {
        TravelDirection::CounterClockwise => -phi,
        TravelDirection::Clockwise => phi,
    };
    let (sin, cos) = angle.sin_cos();
    Vector2::new(
        cos * force_direction.x - sin * force_direction.y,
        sin * force_direction.x + cos * force_direction.y,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic noise for the synthetic data: a fixed linear-congruential sequence
    /// mapped to roughly N(0, 1) by summing uniforms (the controller has no randomness).
    fn noise(state: &mut u64) -> f64 {
        (0..12)
            .map(|_| {
                *state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (*state >> 11) as f64 / (1u64 << 53) as f64
            })
            .sum::<f64>()
            - 6.0
    }

    #[test]
    fn the_estimate_converges_on_noisy_sliding_data() {
        for mu in [0.1, 0.3, 0.6] {
            let mut estimator = FrictionEstimator::new(0.995);
            let mut state = 7;
            for i in 0..200 {
                // Normal load wandering around 5.4 N, 0.035 N of noise on each component.
                let normal = 5.4 + 0.3 * (i as f64 * 0.1).sin() + 0.035 * noise(&mut state);
                let friction = mu * normal + 0.035 * noise(&mut state);
                estimator.update(normal, friction);
            }
            let estimate = estimator.estimate();
            assert!((estimate.mu - mu).abs() < 0.005, "{mu}: {estimate:?}");
            let std_error = estimate.std_error.unwrap();
            assert!(std_error > 0.0 && std_error < 0.005, "{mu}: {estimate:?}");
        }
    }

    #[test]
    fn forgetting_follows_a_change_of_material() {
        let mut estimator = FrictionEstimator::new(0.995);
        for _ in 0..500 {
            estimator.update(5.0, 0.1 * 5.0);
        }
        for _ in 0..1000 {
            estimator.update(5.0, 0.4 * 5.0);
        }
        // Exponentially weighted least squares: the 500 old samples weigh
        // λ^1000 (1 − λ^500) / (1 − λ^1500) of the whole (the prior is negligible).
        let lambda: f64 = 0.995;
        let old = lambda.powi(1000) * (1.0 - lambda.powi(500)) / (1.0 - lambda.powi(1500));
        let expected = 0.1 * old + 0.4 * (1.0 - old);
        let mu = estimator.estimate().mu;
        assert!((mu - expected).abs() < 1e-6, "{mu} vs {expected}");
        assert!((mu - 0.4).abs() < 0.002, "{mu}");
    }

    #[test]
    fn the_normal_is_the_force_turned_back_toward_the_motion() {
        // A wall along x below the tool (normal +y), travelled counter-clockwise: the tool
        // slides +x and friction leans the force toward −x.
        let mu: f64 = 0.3;
        let force = Vector2::new(-mu, 1.0) * 5.0;
        let motion = Some(Slide {
            motion_t: Vector2::new(1e-4, 0.0),
            force_t: force,
            straight: true,
        });
        let mut identification = FrictionIdentification::new(&FrictionConfig::default());
        let direction = TravelDirection::CounterClockwise;
        let velocity = wall_normal(
            FrictionCompensation::Velocity,
            force,
            motion,
            direction,
            &mut identification,
            0.01,
        );
        assert!(
            (velocity - Vector2::new(0.0, 1.0)).norm() < 1e-12,
            "{velocity}"
        );
        for _ in 0..50 {
            wall_normal(
                FrictionCompensation::Estimated,
                force,
                motion,
                direction,
                &mut identification,
                0.01,
            );
        }
        // Then with no motion at all the estimate still turns the force onto the normal.
        // Exact data leave only the flat prior's pull on μ̂: 1 / (P0 Σ f_n²) < 1e-6.
        let mu_hat = identification.estimate().mu;
        assert!((mu_hat - mu).abs() < 1e-6, "μ̂ = {mu_hat}");
        let estimated = wall_normal(
            FrictionCompensation::Estimated,
            force,
            None,
            direction,
            &mut identification,
            0.01,
        );
        let expected = normal_under_friction(force / force.norm(), mu_hat, direction);
        assert!((estimated - expected).norm() < 1e-15, "{estimated}");
        assert!(
            (estimated - Vector2::new(0.0, 1.0)).norm() < 1e-6,
            "{estimated}"
        );
        let none = wall_normal(
            FrictionCompensation::None,
            force,
            motion,
            direction,
            &mut identification,
            0.01,
        );
        assert!((none - force / force.norm()).norm() < 1e-15);
    }
}
