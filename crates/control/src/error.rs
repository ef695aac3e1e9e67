//! Errors raised while configuring the controller.

use thiserror::Error;

/// A controller parameter that cannot be used. Each variant names the offending parameter
/// so that a scenario loader can point the user at the right key.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConfigError {
    /// A parameter is NaN or infinite.
    #[error("{parameter}: must be a finite number")]
    NonFinite {
        /// Dotted name of the parameter.
        parameter: String,
    },
    /// A membership function's breakpoints are not in ascending order.
    #[error("{set}: breakpoints {breakpoints:?} must be in ascending order (a <= b <= c <= d)")]
    UnsortedBreakpoints {
        /// Name of the fuzzy set.
        set: String,
        /// The breakpoints as given.
        breakpoints: [f64; 4],
    },
    /// A membership function has zero width.
    #[error("{set}: the set has zero width (a == d)")]
    EmptySupport {
        /// Name of the fuzzy set.
        set: String,
    },
    /// Some input in the universe belongs to no input set.
    #[error("error sets leave e = {error_n} N uncovered (between {left} and {right})")]
    Uncovered {
        /// A force error that no set covers, N.
        error_n: f64,
        /// The set on the left of the gap.
        left: String,
        /// The set on the right of the gap.
        right: String,
    },
    /// A step set reaches below zero: step sizes are magnitudes.
    #[error("{set}: step sizes must not be negative (foot at {value} m)")]
    NegativeStep {
        /// Name of the step set.
        set: String,
        /// The offending breakpoint, m.
        value: f64,
    },
    /// A parameter is outside its allowed range.
    #[error("{parameter}: {value} is out of range ({expected})")]
    OutOfRange {
        /// Dotted name of the parameter.
        parameter: String,
        /// The value given.
        value: f64,
        /// What the parameter must satisfy.
        expected: &'static str,
    },
    /// A parameter is on the wrong side of a bound other parameters set: the value it needs
    /// and which parameters to change, for a key the user may never have written.
    #[error("{parameter}: {value} must be {} {bound} ({what}, set by {})", relation.words(), set_by.join(" and "))]
    OutOfDerivedRange {
        /// Dotted name of the parameter.
        parameter: String,
        /// The value given.
        value: f64,
        /// How it must compare with the bound.
        relation: Relation,
        /// The bound, in the parameter's unit.
        bound: f64,
        /// What the bound is, in words.
        what: &'static str,
        /// The parameters that set the bound.
        set_by: &'static [&'static str],
    },
}

/// How a parameter must compare with a bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Relation {
    /// Strictly above it.
    Above,
    /// Strictly below it.
    Below,
    /// At most it.
    AtMost,
}

impl Relation {
    /// The relation in words: `above`, `below`, `at most`.
    pub fn words(self) -> &'static str {
        match self {
            Self::Above => "above",
            Self::Below => "below",
            Self::AtMost => "at most",
        }
    }

    fn holds(self, value: f64, bound: f64) -> bool {
        match self {
            Self::Above => value > bound,
            Self::Below => value < bound,
            Self::AtMost => value <= bound,
        }
    }
}

/// A bound that other parameters set, for [`check_against`].
pub(crate) struct Derived {
    /// How the parameter must compare with the bound.
    pub relation: Relation,
    /// The bound, in the parameter's unit.
    pub bound: f64,
    /// What the bound is, in words.
    pub what: &'static str,
    /// The parameters that set it.
    pub set_by: &'static [&'static str],
}

/// Returns `value` if it is finite and on the right side of `derived`'s bound, otherwise the
/// error naming the bound and the parameters that set it.
pub(crate) fn check_against(
    parameter: &str,
    value: f64,
    derived: Derived,
) -> Result<f64, ConfigError> {
    if !value.is_finite() {
        return Err(ConfigError::NonFinite {
            parameter: parameter.to_owned(),
        });
    }
    if !derived.relation.holds(value, derived.bound) {
        return Err(ConfigError::OutOfDerivedRange {
            parameter: parameter.to_owned(),
            value,
            relation: derived.relation,
            bound: derived.bound,
            what: derived.what,
            set_by: derived.set_by,
        });
    }
    Ok(value)
}

/// Returns `value` if it is finite and satisfies `ok`, otherwise the matching error.
pub(crate) fn check(
    parameter: &str,
    value: f64,
    ok: impl Fn(f64) -> bool,
    expected: &'static str,
) -> Result<f64, ConfigError> {
    if !value.is_finite() {
        return Err(ConfigError::NonFinite {
            parameter: parameter.to_owned(),
        });
    }
    if !ok(value) {
        return Err(ConfigError::OutOfRange {
            parameter: parameter.to_owned(),
            value,
            expected,
        });
    }
    Ok(value)
}
