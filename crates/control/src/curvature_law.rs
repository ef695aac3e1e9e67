//! Contour following with the curvature fed forward: velocity-based hybrid force/velocity
//! control in the task frame aligned with the measured normal, after De Schutter and
//! Bruyninckx's model-based contour following ("Compliant robot motion II: a control
//! approach based on external control loops", IJRR 1988, and Bruyninckx and De Schutter,
//! "Specification of force-controlled actions in the task frame formalism", 1996).
//!
//! Along the normal, the force loop is the PI law ([`PiLaw`]): v_n = Kp·e + Ki·∫e. Along the
//! tangent, the feed. What the law adds is the contour's orientation θ̂ and curvature κ̂,
//! estimated online from the turning of the measured normal along the travelled arc
//! ([`ContourEstimator`]), fed forward twice:
//!
//! - **into the tangent**: a period's travel Δs = v·T is commanded along the tangent of the
//!   middle of the coming arc, turned ahead by κ̂·Δs/2, rather than along the tangent where the
//!   tool stands. On an arc of radius ρ that chord ends on the arc; the tangent where the tool
//!   stands would end Δs²/(2ρ) off it, into a pocket's wall or away from a boss, an error the
//!   force loop would otherwise have to take out every period (with Kp alone, a steady force
//!   error of magnitude Δs²/(2ρ·Kp·T)).
//! - **into the feed**: the feed is held to v ≤ √(a_max / |κ̂|), a lateral acceleration the
//!   contact can follow, so the feed may stay high on straights and slows where the estimated
//!   curvature says so.
//!
//! The turn fed forward is bounded by the tightest bend the law believes in (`min_radius`),
//! so a sharp corner, where the normal jumps, is not read as a curvature without limit.

use nalgebra::Vector2;

use super::contour_estimate::{ContourEstimate, ContourEstimator, ContourEstimatorConfig};
use super::error::{ConfigError, check};
use super::pi_law::{PiGains, PiLaw};

/// The curvature law's parameters beyond the PI gains of its normal loop, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvatureConfig {
    /// The contour estimate's filter.
    pub estimator: ContourEstimatorConfig,
    /// The largest lateral acceleration the feed may ask on a bend, m/s² (> 0): the feed is
    /// held to √(a / |κ̂|).
    pub max_lateral_accel_m_s2: f64,
}

impl Default for CurvatureConfig {
    /// The estimator's defaults and 1 m/s² (30 mm/s on a 0.9 mm bend, 100 mm/s on 10 mm: the
    /// feed slows only on bends far tighter than the paper's).
    fn default() -> Self {
        Self {
            estimator: ContourEstimatorConfig::default(),
            max_lateral_accel_m_s2: 1.0,
        }
    }
}

/// The curvature law: the PI normal loop with the contour's estimate fed forward.
#[derive(Debug, Clone, PartialEq)]
pub struct CurvatureLaw {
    pi: PiLaw,
    estimator: ContourEstimator,
    max_lateral_accel_m_s2: f64,
}

impl CurvatureLaw {
    /// The law with the normal loop's `gains` at `period_s` and `config`, rejecting
    /// parameters that are not finite and positive.
    pub fn new(
        gains: PiGains,
        config: CurvatureConfig,
        period_s: f64,
    ) -> Result<Self, ConfigError> {
        check(
            "curvature.max_lateral_accel",
            config.max_lateral_accel_m_s2,
            |v| v > 0.0,
            "must be > 0",
        )?;
        Ok(Self {
            pi: PiLaw::new(gains, period_s)?,
            estimator: ContourEstimator::new(config.estimator)?,
            max_lateral_accel_m_s2: config.max_lateral_accel_m_s2,
        })
    }

    /// The normal loop's gains.
    pub fn gains(&self) -> &PiGains {
        self.pi.gains()
    }

    /// The signed normal step for `error_n` (N), m, positive toward the wall: the PI loop.
    pub fn step_m(&mut self, error_n: f64, in_contact: bool) -> f64 {
        self.pi.step_m(error_n, in_contact)
    }

    /// Takes the wall normal in use this period and the arc travelled since the last one.
    pub fn observe_wall(&mut self, normal_t: Vector2<f64>, arc_m: f64) {
        self.estimator.update(normal_t, arc_m);
    }

    /// Forgets the contour (the contact was lost).
    pub fn lose_wall(&mut self) {
        self.estimator.reset();
    }

    /// The contour estimate, once a normal has been measured in this contact.
    pub fn estimate(&self) -> Option<ContourEstimate> {
        self.estimator.estimate()
    }

    /// The curvature fed forward, 1/m: the estimate, bounded by the tightest bend believed.
    fn curvature_fed_forward(&self) -> f64 {
        let limit = 1.0 / self.estimator.config().min_radius_m;
        self.estimate()
            .map_or(0.0, |e| e.curvature_per_m.clamp(-limit, limit))
    }

    /// The angle to turn the tangent ahead by for a travel of `travel_m` this period, rad
    /// (counter-clockwise positive): half the turn of the coming arc.
    pub fn turn_ahead_rad(&self, travel_m: f64) -> f64 {
        self.curvature_fed_forward() * travel_m / 2.0
    }

    /// The fastest feed the estimated curvature allows, m/s (infinite on a straight).
    pub fn feed_limit_m_s(&self) -> f64 {
        let kappa = self.curvature_fed_forward().abs();
        if kappa > 0.0 {
            (self.max_lateral_accel_m_s2 / kappa).sqrt()
        } else {
            f64::INFINITY
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> CurvatureLaw {
        CurvatureLaw::new(
            PiGains::for_contact(5000.0, 0.01),
            CurvatureConfig::default(),
            0.01,
        )
        .unwrap()
    }

    #[test]
    fn on_a_known_arc_the_tangent_turns_ahead_by_half_the_coming_turn_and_the_feed_slows() {
        let mut law = law();
        assert_eq!(law.turn_ahead_rad(0.0003), 0.0);
        assert_eq!(law.feed_limit_m_s(), f64::INFINITY);
        // 60 mm round a 15 mm arc without noise.
        let kappa = 1.0 / 0.015;
        for i in 0..200 {
            let angle = 0.2 + kappa * 0.0003 * f64::from(i);
            law.observe_wall(Vector2::new(angle.cos(), angle.sin()), 0.0003);
        }
        let turn = law.turn_ahead_rad(0.0003);
        assert!((turn - kappa * 0.0003 / 2.0).abs() < 1e-6, "{turn}");
        let limit = law.feed_limit_m_s();
        assert!((limit - (1.0 / kappa).sqrt()).abs() < 1e-3, "{limit}");
        law.lose_wall();
        assert_eq!(law.turn_ahead_rad(0.0003), 0.0);
    }

    #[test]
    fn a_sharp_corner_is_fed_forward_no_tighter_than_the_tightest_bend() {
        let mut law = law();
        law.observe_wall(Vector2::new(0.0, 1.0), 0.0003);
        // The normal jumps 90° in one period of 0.3 mm: a 0.19 mm "radius".
        law.observe_wall(Vector2::new(-1.0, 0.0), 0.0003);
        let limit = 1.0 / ContourEstimatorConfig::default().min_radius_m;
        assert!(law.turn_ahead_rad(0.0003).abs() <= limit * 0.0003 / 2.0 + 1e-15);
    }

    #[test]
    fn bad_parameters_are_refused_naming_them() {
        let config = CurvatureConfig {
            max_lateral_accel_m_s2: -1.0,
            ..CurvatureConfig::default()
        };
        let error =
            CurvatureLaw::new(PiGains::for_contact(5000.0, 0.01), config, 0.01).unwrap_err();
        assert!(
            error.to_string().contains("curvature.max_lateral_accel"),
            "{error}"
        );
    }
}
