//! PI force control: the classical velocity-based external force loop.
//!
//! The normal velocity toward the wall answers the force error e = F_set − F_n (N):
//!
//! ```text
//! v_k = Kp·e_k + Ki·I_k,   I_k = I_{k−1} + e_k·T   (in contact, unless winding up)
//! step_k = clamp(v_k, ±v_max)·T
//! ```
//!
//! Kp in m/(s·N), Ki in m/(s²·N), T the control period. The integrator is frozen out of
//! contact (approach, recovery) so free space does not wind it up, and it does not integrate
//! while the output is saturated in the error's direction (conditional integration). Against a
//! contact of stiffness k the loop gain per period is g = Kp·k·T and the integral's h =
//! Ki·k·T²; the closed loop `z² − (2 − g − h)·z + (1 − g) = 0` is stable for 0 < g < 2 and
//! 0 < h < 4 − 2g. After Siciliano and Villani, "Robot Force Control" (1999), ch. 5, and
//! Zeng and Hemami's survey of force control (1997).

use super::error::{ConfigError, check};

/// The PI law's parameters, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiGains {
    /// Proportional gain Kp, m/(s·N) (> 0).
    pub kp_m_per_s_n: f64,
    /// Integral gain Ki, m/(s²·N) (≥ 0).
    pub ki_m_per_s2_n: f64,
    /// The largest normal speed commanded, m/s (> 0): the approach speed from free space.
    pub max_speed_m_s: f64,
}

impl PiGains {
    /// Default gains for a contact of `stiffness_n_per_m` at `period_s`: loop gain
    /// g = Kp·k·T = 0.3 and integral time Kp/Ki = 10 periods (h = 0.03: the closed-loop poles
    /// at |z| = 0.84), 20 mm/s at most.
    pub fn for_contact(stiffness_n_per_m: f64, period_s: f64) -> Self {
        let kp = 0.3 / (stiffness_n_per_m * period_s);
        Self {
            kp_m_per_s_n: kp,
            ki_m_per_s2_n: kp / (10.0 * period_s),
            max_speed_m_s: 0.020,
        }
    }
}

/// The PI force law with its integrator.
#[derive(Debug, Clone, PartialEq)]
pub struct PiLaw {
    gains: PiGains,
    period_s: f64,
    /// ∫e dt over the periods in contact, N·s.
    integral_n_s: f64,
}

impl PiLaw {
    /// The law for `gains` at `period_s`, rejecting gains that are not finite and positive
    /// (Ki may be 0: a P law).
    pub fn new(gains: PiGains, period_s: f64) -> Result<Self, ConfigError> {
        let positive = |v: f64| v > 0.0;
        check("pi.kp", gains.kp_m_per_s_n, positive, "must be > 0")?;
        check("pi.ki", gains.ki_m_per_s2_n, |v| v >= 0.0, "must be >= 0")?;
        check("pi.max_speed", gains.max_speed_m_s, positive, "must be > 0")?;
        check("period_s", period_s, positive, "must be > 0")?;
        Ok(Self {
            gains,
            period_s,
            integral_n_s: 0.0,
        })
    }

    /// The gains in force.
    pub fn gains(&self) -> &PiGains {
        &self.gains
    }

    /// The signed normal step for the error `error_n` (N), m, positive toward the wall;
    /// `in_contact` lets the integrator run.
    pub fn step_m(&mut self, error_n: f64, in_contact: bool) -> f64 {
        let PiGains {
            kp_m_per_s_n: kp,
            ki_m_per_s2_n: ki,
            max_speed_m_s: max,
        } = self.gains;
        let integrated = self.integral_n_s + error_n * self.period_s;
        let speed = kp * error_n + ki * integrated;
        let winding_up = speed.abs() > max && speed * error_n > 0.0;
        let speed = if in_contact && !winding_up {
            self.integral_n_s = integrated;
            speed
        } else {
            kp * error_n + ki * self.integral_n_s
        };
        speed.clamp(-max, max) * self.period_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: f64 = 5000.0;
    const T: f64 = 0.01;

    /// The force of a probe on a spring wall of stiffness K stepped by the law from half the
    /// set point (inside the speed limit, so the loop is linear), against the closed-loop
    /// recursion written out by hand.
    #[test]
    fn on_a_spring_wall_it_follows_the_closed_loop_recursion_and_settles_without_offset() {
        let gains = PiGains::for_contact(K, T);
        let mut law = PiLaw::new(gains, T).unwrap();
        let setpoint = 5.3937;
        let (g, h) = (gains.kp_m_per_s_n * K * T, gains.ki_m_per_s2_n * K * T * T);
        assert!((g - 0.3).abs() < 1e-12 && (h - 0.03).abs() < 1e-12);
        // By hand: e_k = F − k·x_k; I_k = I_{k−1} + e_k·T; x_{k+1} = x_k + T·(Kp·e_k + Ki·I_k).
        let start = 0.5 * setpoint / K;
        let (mut x, mut x_hand, mut integral) = (start, start, 0.0_f64);
        for _ in 0..400 {
            let error = setpoint - K * x;
            x += law.step_m(error, true);
            let e = setpoint - K * x_hand;
            integral += e * T;
            let v = gains.kp_m_per_s_n * e + gains.ki_m_per_s2_n * integral;
            assert!(v.abs() < gains.max_speed_m_s);
            x_hand += v * T;
            assert!((x - x_hand).abs() < 1e-15);
        }
        assert!((K * x - setpoint).abs() < 1e-9, "{}", K * x);
    }

    #[test]
    fn out_of_contact_the_integrator_is_frozen_and_the_speed_capped() {
        let gains = PiGains::for_contact(K, T);
        let mut law = PiLaw::new(gains, T).unwrap();
        for _ in 0..100 {
            assert_eq!(law.step_m(5.0, false), gains.max_speed_m_s * T);
        }
        assert_eq!(law.integral_n_s, 0.0);
        // Saturated toward the wall in contact: no wind-up either.
        for _ in 0..100 {
            law.step_m(1e6, true);
        }
        assert_eq!(law.integral_n_s, 0.0);
        assert_eq!(law.step_m(0.0, true), 0.0);
    }

    #[test]
    fn bad_gains_name_their_parameter() {
        let mut gains = PiGains::for_contact(K, T);
        gains.kp_m_per_s_n = 0.0;
        let err = PiLaw::new(gains, T).unwrap_err();
        assert!(err.to_string().starts_with("pi.kp:"), "{err}");
        gains = PiGains::for_contact(K, T);
        gains.ki_m_per_s2_n = f64::NAN;
        assert!(
            PiLaw::new(gains, T)
                .unwrap_err()
                .to_string()
                .starts_with("pi.ki:")
        );
    }
}
