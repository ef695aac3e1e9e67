//! Admittance control: a virtual mass–damper along the wall normal, driven by the force
//! error.
//!
//! ```text
//! M·a + D·v = e          (e = F_set − F_n, N; v the normal velocity toward the wall, m/s)
//! v_k = (v_{k−1} + T·e_k / M) / (1 + T·D / M)     (implicit Euler, stable for any T)
//! step_k = clamp(v_k, ±v_max)·T
//! ```
//!
//! M in kg, D in N·s/m. There is no virtual spring: the set point is a force, so the law
//! integrates the error like the PI law does, with the mass as a low-pass on the commanded
//! speed. In free space (e = F_set) the speed tends to F_set / D. Against a contact of
//! stiffness k the closed loop M·ẍ + D·ẋ + k·x = F_set has ω = √(k/M) and ζ = D / (2√(kM)).
//! After the conventions of ros2_controllers' `admittance_controller` and FZI's
//! `cartesian_controllers` (mass, damping, stiffness per axis; here one axis, no stiffness).

use super::error::{ConfigError, check};

/// The admittance law's parameters, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdmittanceGains {
    /// Virtual mass M, kg (> 0).
    pub mass_kg: f64,
    /// Virtual damping D, N·s/m (> 0).
    pub damping_n_s_per_m: f64,
    /// The largest normal speed commanded, m/s (> 0).
    pub max_speed_m_s: f64,
}

impl AdmittanceGains {
    /// Default parameters for a contact of `stiffness_n_per_m` at `period_s`: ω·T = 0.3 and
    /// critical damping (ζ = 1), 20 mm/s at most.
    pub fn for_contact(stiffness_n_per_m: f64, period_s: f64) -> Self {
        let omega = 0.3 / period_s;
        let mass = stiffness_n_per_m / (omega * omega);
        Self {
            mass_kg: mass,
            damping_n_s_per_m: 2.0 * (stiffness_n_per_m * mass).sqrt(),
            max_speed_m_s: 0.020,
        }
    }
}

/// The admittance law with its velocity state.
#[derive(Debug, Clone, PartialEq)]
pub struct AdmittanceLaw {
    gains: AdmittanceGains,
    period_s: f64,
    /// The virtual body's velocity toward the wall, m/s.
    speed_m_s: f64,
}

impl AdmittanceLaw {
    /// The law for `gains` at `period_s`, rejecting parameters that are not finite and
    /// positive.
    pub fn new(gains: AdmittanceGains, period_s: f64) -> Result<Self, ConfigError> {
        let positive = |v: f64| v > 0.0;
        check("admittance.mass", gains.mass_kg, positive, "must be > 0")?;
        check(
            "admittance.damping",
            gains.damping_n_s_per_m,
            positive,
            "must be > 0",
        )?;
        check(
            "admittance.max_speed",
            gains.max_speed_m_s,
            positive,
            "must be > 0",
        )?;
        check("period_s", period_s, positive, "must be > 0")?;
        Ok(Self {
            gains,
            period_s,
            speed_m_s: 0.0,
        })
    }

    /// The parameters in force.
    pub fn gains(&self) -> &AdmittanceGains {
        &self.gains
    }

    /// The signed normal step for the error `error_n` (N), m, positive toward the wall.
    pub fn step_m(&mut self, error_n: f64) -> f64 {
        let AdmittanceGains {
            mass_kg: m,
            damping_n_s_per_m: d,
            max_speed_m_s: max,
        } = self.gains;
        let t = self.period_s;
        let speed = (self.speed_m_s + t * error_n / m) / (1.0 + t * d / m);
        self.speed_m_s = speed.clamp(-max, max);
        self.speed_m_s * t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: f64 = 5000.0;
    const T: f64 = 0.01;

    #[test]
    fn defaults_are_critically_damped_at_a_third_of_the_rate() {
        let g = AdmittanceGains::for_contact(K, T);
        let omega = (K / g.mass_kg).sqrt();
        let zeta = g.damping_n_s_per_m / (2.0 * (K * g.mass_kg).sqrt());
        assert!((omega * T - 0.3).abs() < 1e-12 && (zeta - 1.0).abs() < 1e-12);
    }

    #[test]
    fn in_free_space_the_speed_tends_to_the_set_point_over_the_damping() {
        let mut gains = AdmittanceGains::for_contact(K, T);
        gains.max_speed_m_s = 1.0;
        let mut law = AdmittanceLaw::new(gains, T).unwrap();
        let setpoint = 5.3937;
        let mut step = 0.0;
        for _ in 0..2000 {
            step = law.step_m(setpoint);
        }
        assert!((step / T - setpoint / gains.damping_n_s_per_m).abs() < 1e-12);
    }

    #[test]
    fn on_a_spring_wall_it_settles_on_the_set_point_without_overshoot() {
        let gains = AdmittanceGains::for_contact(K, T);
        let mut law = AdmittanceLaw::new(gains, T).unwrap();
        let setpoint = 5.3937;
        let mut x = 0.0_f64;
        let mut peak = 0.0_f64;
        for _ in 0..600 {
            x += law.step_m(setpoint - K * x);
            peak = peak.max(K * x);
        }
        assert!((K * x - setpoint).abs() < 1e-6, "{}", K * x);
        // Critically damped in continuous time; the one-period sampling adds a little.
        assert!(peak < setpoint * 1.05, "peak {peak} N");
    }

    #[test]
    fn bad_parameters_name_their_parameter() {
        let mut gains = AdmittanceGains::for_contact(K, T);
        gains.mass_kg = -1.0;
        let err = AdmittanceLaw::new(gains, T).unwrap_err();
        assert!(err.to_string().starts_with("admittance.mass:"), "{err}");
    }
}
