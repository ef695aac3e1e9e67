//! The tangential feed rule: how fast to travel along the wall.

use super::error::{ConfigError, check};

/// Parameters of the adaptive feed.
///
/// The rule: the target speed falls linearly with the force error,
/// `v* = v_max · max(0, 1 − |e| / e_slow)`, so the tool stops travelling while the contact
/// is far off its set point and runs at full speed on a steady contact; the commanded speed
/// follows `v*` through a first-order filter of time constant `smoothing_s`, so the speed
/// changes smoothly (a feed that jumps with the error makes the force oscillate). The time to
/// trace a contour therefore adapts to it: long on corners, short on straight walls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedConfig {
    /// Full feed on a steady contact, m/s. Default 10 mm/s.
    pub max_speed_m_s: f64,
    /// Force error at which the target feed reaches zero, N. Default 2.5 N.
    pub slowdown_error_n: f64,
    /// Time constant of the feed's first-order smoothing, s. Default 50 ms.
    pub smoothing_s: f64,
}

impl Default for FeedConfig {
    fn default() -> Self {
        Self {
            max_speed_m_s: 0.010,
            slowdown_error_n: 2.5,
            smoothing_s: 0.050,
        }
    }
}

impl FeedConfig {
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        check(
            "feed.max_speed_m_s",
            self.max_speed_m_s,
            |v| v > 0.0,
            "must be > 0",
        )?;
        check(
            "feed.slowdown_error_n",
            self.slowdown_error_n,
            |v| v > 0.0,
            "must be > 0",
        )?;
        check(
            "feed.smoothing_s",
            self.smoothing_s,
            |v| v >= 0.0,
            "must be >= 0",
        )?;
        Ok(())
    }

    /// The target feed for a force error, before smoothing, m/s.
    pub fn target_speed_m_s(&self, error_n: f64) -> f64 {
        self.max_speed_m_s * (1.0 - error_n.abs() / self.slowdown_error_n).max(0.0)
    }
}

/// The feed's state: the smoothed speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Feed {
    config: FeedConfig,
    speed_m_s: f64,
}

impl Feed {
    pub fn new(config: FeedConfig) -> Self {
        Self {
            config,
            speed_m_s: 0.0,
        }
    }

    /// Advances the smoothed speed by one period of `period_s` toward the target for
    /// `error_n`, held to at most `limit_m_s` (the law's own limit, infinite for most), and
    /// returns it, m/s.
    pub fn update(&mut self, error_n: f64, limit_m_s: f64, period_s: f64) -> f64 {
        let target = self.config.target_speed_m_s(error_n).min(limit_m_s);
        self.speed_m_s = first_order(self.speed_m_s, target, period_s, self.config.smoothing_s);
        self.speed_m_s
    }

    /// Stops the feed at once (contact lost, approach, stop).
    pub fn halt(&mut self) {
        self.speed_m_s = 0.0;
    }
}

/// One period of a first-order lag of time constant `tau_s` from `value` toward `target`
/// (backward Euler: `value + T/(τ + T) · (target − value)`; τ = 0 jumps to the target).
pub(crate) fn first_order(value: f64, target: f64, period_s: f64, tau_s: f64) -> f64 {
    value + period_s / (tau_s + period_s) * (target - value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn target_speed_falls_linearly_with_the_error() {
        let config = FeedConfig::default();
        assert_eq!(config.target_speed_m_s(0.0), 0.010);
        assert!((config.target_speed_m_s(-1.25) - 0.005).abs() < 1e-15);
        assert_eq!(config.target_speed_m_s(3.0), 0.0);
    }

    #[test]
    fn smoothing_is_a_first_order_lag() {
        // After n periods of a constant target the speed is v*(1 - (1 - α)^n), α = dt/(τ+dt).
        let config = FeedConfig::default();
        let mut feed = Feed::new(config);
        let dt = 0.01;
        let mut v = 0.0;
        for _ in 0..20 {
            v = feed.update(0.0, f64::INFINITY, dt);
        }
        let alpha = dt / (config.smoothing_s + dt);
        let want = config.max_speed_m_s * (1.0 - (1.0f64 - alpha).powi(20));
        assert!((v - want).abs() < 1e-15);
    }
}
