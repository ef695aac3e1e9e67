//! The normal step law: how far to move toward (or away from) the wall for a force error.

use super::error::{ConfigError, check};
use super::fuzzy::FuzzyStepLaw;

/// The paper's baseline for Fig. 7: a fixed step magnitude whatever the error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantStep {
    step_m: f64,
}

impl ConstantStep {
    /// A constant step of `step_m` metres per control period (> 0).
    pub fn new(step_m: f64) -> Result<Self, ConfigError> {
        let step_m = check("constant_step_m", step_m, |v| v > 0.0, "must be > 0")?;
        Ok(Self { step_m })
    }

    /// The step magnitude, m.
    pub fn step_magnitude_m(&self) -> f64 {
        self.step_m
    }
}

/// The law that turns the force error e = F_set − |F| (N) into a signed normal step (m per
/// control period): positive means toward the wall.
#[derive(Debug, Clone, PartialEq)]
#[expect(
    clippy::large_enum_variant,
    reason = "one law per controller, built once; boxing would only add an indirection to update()"
)]
pub enum StepLaw {
    /// Self-tuning: the magnitude comes from fuzzy inference on e.
    Fuzzy(FuzzyStepLaw),
    /// Constant magnitude, sign of e.
    Constant(ConstantStep),
}

impl StepLaw {
    /// Signed step for a force error, m. Zero error gives zero step for either law.
    pub fn step_m(&self, error_n: f64) -> f64 {
        match self {
            Self::Fuzzy(law) => law.step_m(error_n),
            Self::Constant(law) => {
                if error_n == 0.0 {
                    0.0
                } else {
                    error_n.signum() * law.step_magnitude_m()
                }
            }
        }
    }

    /// Short name for reports: `fuzzy` or `constant`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Fuzzy(_) => "fuzzy",
            Self::Constant(_) => "constant",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_step_follows_the_sign_of_the_error() {
        let law = StepLaw::Constant(ConstantStep::new(2e-5).unwrap());
        assert_eq!(law.step_m(3.0), 2e-5);
        assert_eq!(law.step_m(-0.01), -2e-5);
        assert_eq!(law.step_m(0.0), 0.0);
    }

    #[test]
    fn constant_step_must_be_positive() {
        let err = ConstantStep::new(0.0).unwrap_err();
        assert!(err.to_string().starts_with("constant_step_m:"), "{err}");
        assert!(ConstantStep::new(f64::NAN).is_err());
    }
}
