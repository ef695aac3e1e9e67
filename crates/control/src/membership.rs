//! Trapezoidal membership functions: the building block of the fuzzy sets.

use super::error::ConfigError;

/// A trapezoidal membership function μ(x) on the real line.
///
/// μ rises linearly from 0 at `a` to 1 at `b`, stays 1 up to `c`, and falls linearly to 0 at
/// `d`; it is 0 outside `[a, d]`. A triangle has `b == c`; a left shoulder has `a == b`, a
/// right shoulder `c == d`. The unit of `x` is the unit of the universe the set lives on
/// (newtons for force-error sets, metres for step sets).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trapezoid {
    /// Left foot: μ(a) = 0 (or 1 when `a == b`).
    pub a: f64,
    /// Left shoulder: μ(b) = 1.
    pub b: f64,
    /// Right shoulder: μ(c) = 1.
    pub c: f64,
    /// Right foot: μ(d) = 0 (or 1 when `c == d`).
    pub d: f64,
}

impl Trapezoid {
    /// A trapezoid with feet `a`, `d` and shoulders `b`, `c`.
    pub const fn new(a: f64, b: f64, c: f64, d: f64) -> Self {
        Self { a, b, c, d }
    }

    /// A triangle with feet `a`, `c` and its peak at `b`.
    pub const fn triangle(a: f64, b: f64, c: f64) -> Self {
        Self::new(a, b, b, c)
    }

    /// Checks that the breakpoints are finite and sorted; `name` names the set in the error.
    pub(crate) fn validate(&self, name: &str) -> Result<(), ConfigError> {
        let points = self.breakpoints_x();
        if let Some(index) = points.iter().position(|x| !x.is_finite()) {
            return Err(ConfigError::NonFinite {
                parameter: format!("{name}[{index}]"),
            });
        }
        if points.windows(2).any(|w| w[0] > w[1]) {
            return Err(ConfigError::UnsortedBreakpoints {
                set: name.to_owned(),
                breakpoints: points,
            });
        }
        if self.a == self.d {
            return Err(ConfigError::EmptySupport {
                set: name.to_owned(),
            });
        }
        Ok(())
    }

    /// The four breakpoints `[a, b, c, d]`.
    pub fn breakpoints_x(&self) -> [f64; 4] {
        [self.a, self.b, self.c, self.d]
    }

    /// Membership μ(x) ∈ [0, 1].
    pub fn membership(&self, x: f64) -> f64 {
        if x < self.a || x > self.d {
            0.0
        } else if x < self.b {
            (x - self.a) / (self.b - self.a)
        } else if x <= self.c {
            1.0
        } else {
            (self.d - x) / (self.d - self.c)
        }
    }

    /// The membership function as its exact breakpoints `(x, μ)`, left to right, with
    /// coincident points merged (a shoulder has three points, a triangle three).
    pub fn breakpoints(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        let points = [
            (self.a, if self.a == self.b { 1.0 } else { 0.0 }),
            (self.b, 1.0),
            (self.c, 1.0),
            (self.d, if self.c == self.d { 1.0 } else { 0.0 }),
        ];
        points
            .into_iter()
            .enumerate()
            .filter(move |&(i, (x, mu))| i == 0 || (x, mu) != points[i - 1])
            .map(|(_, p)| p)
    }

    /// The linear pieces of μ as `(x0, μ0, x1, μ1)` with `x0 < x1`; zero-width pieces are
    /// skipped. The function is 0 outside the pieces.
    pub(crate) fn pieces(&self) -> [Option<LinearPiece>; 3] {
        let piece = |x0: f64, mu0: f64, x1: f64, mu1: f64| {
            (x1 > x0).then_some(LinearPiece { x0, mu0, x1, mu1 })
        };
        [
            piece(self.a, 0.0, self.b, 1.0),
            piece(self.b, 1.0, self.c, 1.0),
            piece(self.c, 1.0, self.d, 0.0),
        ]
    }
}

/// One straight piece of a piecewise-linear membership function, from `(x0, mu0)` to
/// `(x1, mu1)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LinearPiece {
    pub x0: f64,
    pub mu0: f64,
    pub x1: f64,
    pub mu1: f64,
}

impl LinearPiece {
    /// Slope dμ/dx.
    pub fn slope(&self) -> f64 {
        (self.mu1 - self.mu0) / (self.x1 - self.x0)
    }

    /// Whether `x` lies strictly inside the piece.
    pub fn contains_strictly(&self, x: f64) -> bool {
        x > self.x0 && x < self.x1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_membership_matches_hand_values() {
        let t = Trapezoid::new(0.0, 1.0, 3.0, 5.0);
        assert_eq!(t.membership(-0.1), 0.0);
        assert_eq!(t.membership(0.25), 0.25);
        assert_eq!(t.membership(2.0), 1.0);
        assert_eq!(t.membership(4.5), 0.25);
        assert_eq!(t.membership(5.1), 0.0);
    }

    #[test]
    fn shoulders_are_one_at_their_flat_end() {
        let left = Trapezoid::new(-5.0, -5.0, -3.0, -1.0);
        assert_eq!(left.membership(-5.0), 1.0);
        assert_eq!(left.membership(-2.0), 0.5);
        let points: Vec<_> = left.breakpoints().collect();
        assert_eq!(points, vec![(-5.0, 1.0), (-3.0, 1.0), (-1.0, 0.0)]);
    }

    #[test]
    fn triangle_breakpoints_merge_the_peak() {
        let t = Trapezoid::triangle(-1.0, 0.0, 1.0);
        let points: Vec<_> = t.breakpoints().collect();
        assert_eq!(points, vec![(-1.0, 0.0), (0.0, 1.0), (1.0, 0.0)]);
    }

    #[test]
    fn validation_names_the_set() {
        let err = Trapezoid::new(0.0, 2.0, 1.0, 3.0)
            .validate("PM")
            .unwrap_err();
        assert!(err.to_string().contains("PM"), "{err}");
        let err = Trapezoid::new(0.0, f64::NAN, 1.0, 3.0)
            .validate("ZO")
            .unwrap_err();
        assert!(err.to_string().contains("ZO[1]"), "{err}");
    }
}
