//! Carrying the paper's fuzzy sets to another operating point, and the loop-gain check that
//! says whether a set of sets regulates a spring contact without overshoot.
//!
//! Against a spring of stiffness k the force error evolves, period by period, as
//! e ← e − k·Δ(e). The ratio g(e) = k·|Δ(e)|/|e| is the fraction of the error one period
//! removes: within (0, 1) the error shrinks without changing sign (no overshoot). The paper's
//! sets were sized for one point (0.55 kgf, about 5 kN/m, 100 Hz). Scaling the error sets by
//! s_F = F_set/F_paper and the step sets by c = min(1, s_F · k_paper/k) · min(1,
//! rate_paper/rate) gives g_new(e) = min(1, k/(s_F · k_paper)) · min(1, rate_paper/rate) ·
//! g_paper(e/s_F): the paper's gain curve over an error axis stretched with the set point,
//! never a larger gain per period. The steps never grow beyond the paper's, so no speed
//! (approach, corrections) exceeds the paper's 36 mm/s: on a soft contact or at a high set
//! point, larger steps would swing the probe on its flexure hard enough for its own inertia
//! to read as a contact (at 1.5 kgf on 2 N/mm they would approach at 245 mm/s). Above 100 Hz
//! the steps shrink to keep the paper's speeds in mm/s.

use super::fuzzy::{FuzzySets, FuzzyStepLaw};
use super::membership::Trapezoid;
use super::units::STANDARD_GRAVITY;

/// Where a controller runs: the force set point, the stiffness of the compliance in the loop
/// and the control rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatingPoint {
    /// Force set point, N.
    pub setpoint_n: f64,
    /// Stiffness of the contact as the controller sees it (sensor flexure, tool, wall), N/m.
    pub stiffness_n_per_m: f64,
    /// Control rate, Hz.
    pub rate_hz: f64,
}

/// The smallest |e| at which the paper's sets are held to the no-overshoot property at the
/// paper's point, N. Below it only S fires and its 3.3 µm step is a dither of ±0.017 N at
/// 5 kN/m: the loop cannot remove a smaller error, only sit inside that band.
const PAPER_GAIN_FLOOR_N: f64 = 0.02;

/// Uniform samples of |e| per side in [`FuzzyStepLaw`] gain checks (the sets' breakpoints
/// are added to them).
const GAIN_SAMPLES: usize = 2000;

impl OperatingPoint {
    /// The paper's point, where [`FuzzySets::default`] was sized: 0.55 kgf, 5 kN/m, 100 Hz.
    pub const PAPER: Self = Self {
        setpoint_n: 0.55 * STANDARD_GRAVITY,
        stiffness_n_per_m: 5000.0,
        rate_hz: 100.0,
    };

    /// Factor on the error axis from the paper's point to this one: F_set / F_paper.
    pub fn error_scale(&self) -> f64 {
        self.setpoint_n / Self::PAPER.setpoint_n
    }

    /// Factor on the step sizes from the paper's point to this one:
    /// min(1, s_F · k_paper/k) · min(1, rate_paper/rate).
    pub fn step_scale(&self) -> f64 {
        let paper = Self::PAPER;
        let depth_scale = self.error_scale() * (paper.stiffness_n_per_m / self.stiffness_n_per_m);
        depth_scale.min(1.0) * (paper.rate_hz / self.rate_hz).min(1.0)
    }

    /// The |e| from which a step law is held to the no-overshoot property, N: the paper's
    /// 0.02 N scaled with the set point.
    pub fn gain_floor_n(&self) -> f64 {
        PAPER_GAIN_FLOOR_N * self.error_scale()
    }
}

impl FuzzySets {
    /// The paper's sets ([`FuzzySets::default`]) carried to `point`: error sets scaled by
    /// [`OperatingPoint::error_scale`], step sets by [`OperatingPoint::step_scale`]. At the
    /// paper's own point both factors are exactly 1 and the sets are the defaults.
    pub fn for_operating_point(point: OperatingPoint) -> Self {
        Self::default().scaled(point.error_scale(), point.step_scale())
    }

    /// These sets with every error breakpoint (and the universe) times `error_scale` and
    /// every step breakpoint times `step_scale`.
    pub fn scaled(&self, error_scale: f64, step_scale: f64) -> Self {
        let scale = |t: &Trapezoid, s: f64| Trapezoid::new(t.a * s, t.b * s, t.c * s, t.d * s);
        Self {
            error_universe_n: self.error_universe_n * error_scale,
            error_sets_n: self.error_sets_n.each_ref().map(|t| scale(t, error_scale)),
            step_sets_m: self.step_sets_m.each_ref().map(|t| scale(t, step_scale)),
        }
    }
}

/// The loop gain k·|Δ(e)|/|e| of a step law against a spring, at its extremes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainRange {
    /// The smallest gain found, and the error where it is, N.
    pub min: (f64, f64),
    /// The largest gain found, and the error where it is, N.
    pub max: (f64, f64),
}

impl GainRange {
    /// Whether every period removes part of the error without overshoot: 0 < gain < 1.
    pub fn is_overshoot_free(&self) -> bool {
        self.min.0 > 0.0 && self.max.0 < 1.0
    }
}

impl FuzzyStepLaw {
    /// The gain k·|Δ(e)|/|e| against a spring of `stiffness_n_per_m`, over
    /// `from_error_n` ≤ |e| ≤ the error universe, both signs: sampled on a uniform grid of
    /// 2000 points per side plus every error-set breakpoint (where the curve has its kinks).
    pub fn gain_range(&self, stiffness_n_per_m: f64, from_error_n: f64) -> GainRange {
        let edge = self.sets().error_universe_n;
        let from = from_error_n.clamp(0.0, edge);
        let uniform =
            (0..=GAIN_SAMPLES).map(|i| from + (edge - from) * i as f64 / GAIN_SAMPLES as f64);
        let breakpoints = self
            .sets()
            .error_sets_n
            .iter()
            .flat_map(Trapezoid::breakpoints_x)
            .map(f64::abs)
            .filter(|e| (from..=edge).contains(e));
        let mut range = GainRange {
            min: (f64::INFINITY, 0.0),
            max: (f64::NEG_INFINITY, 0.0),
        };
        for magnitude in uniform.chain(breakpoints).filter(|e| *e > 0.0) {
            for e in [magnitude, -magnitude] {
                let gain = stiffness_n_per_m * self.step_magnitude_m(e) / magnitude;
                if gain < range.min.0 {
                    range.min = (gain, e);
                }
                if gain > range.max.0 {
                    range.max = (gain, e);
                }
            }
        }
        range
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_point_keeps_the_default_sets_bit_for_bit() {
        assert_eq!(
            FuzzySets::for_operating_point(OperatingPoint::PAPER),
            FuzzySets::default()
        );
    }

    #[test]
    fn the_paper_sets_are_overshoot_free_at_the_paper_point_only_up_to_about_5_4_kn_per_m() {
        let law = FuzzyStepLaw::new(FuzzySets::default()).unwrap();
        let floor = OperatingPoint::PAPER.gain_floor_n();
        let at_paper = law.gain_range(5000.0, floor);
        assert!(at_paper.is_overshoot_free(), "{at_paper:?}");
        assert!(
            at_paper.max.0 > 0.9 && at_paper.max.0 < 0.93,
            "{at_paper:?}"
        );
        // The documented limit of the unscaled sets: a stiffer contact overshoots.
        assert!(!law.gain_range(5600.0, floor).is_overshoot_free());
    }

    #[test]
    fn scaled_sets_have_the_paper_gain_curve_on_a_stretched_error_axis() {
        let paper = FuzzyStepLaw::new(FuzzySets::default()).unwrap();
        let point = OperatingPoint {
            setpoint_n: 1.5 * STANDARD_GRAVITY,
            stiffness_n_per_m: 20_000.0,
            rate_hz: 50.0,
        };
        let scaled = FuzzyStepLaw::new(FuzzySets::for_operating_point(point)).unwrap();
        let s = point.error_scale();
        for e in [-4.0, -1.0, -0.25, 0.05, 0.3, 1.7, 4.9] {
            let paper_gain = 5000.0 * paper.step_magnitude_m(e) / e.abs();
            let gain = 20_000.0 * scaled.step_magnitude_m(e * s) / (e * s).abs();
            assert!(
                (gain - paper_gain).abs() < 1e-12 * paper_gain,
                "{e}: {gain} vs {paper_gain}"
            );
        }
    }

    #[test]
    fn on_a_soft_contact_the_steps_stay_the_papers_and_the_gain_drops() {
        let point = OperatingPoint {
            setpoint_n: 1.5 * STANDARD_GRAVITY,
            stiffness_n_per_m: 2000.0,
            rate_hz: 100.0,
        };
        let sets = FuzzySets::for_operating_point(point);
        assert_eq!(sets.step_sets_m, FuzzySets::default().step_sets_m);
        let law = FuzzyStepLaw::new(sets).unwrap();
        let gain = law.gain_range(2000.0, point.gain_floor_n());
        assert!(gain.is_overshoot_free(), "{gain:?}");
        // The gain curve is the paper's times k / (s_F · k_paper) = 0.147.
        let paper = FuzzyStepLaw::new(FuzzySets::default())
            .unwrap()
            .gain_range(5000.0, OperatingPoint::PAPER.gain_floor_n());
        let factor = 2000.0 / (point.error_scale() * 5000.0);
        assert!(
            (gain.max.0 - factor * paper.max.0).abs() < 1e-3 * paper.max.0,
            "{gain:?}"
        );
    }

    #[test]
    fn above_the_paper_rate_steps_shrink_to_keep_the_speeds() {
        let point = OperatingPoint {
            rate_hz: 400.0,
            ..OperatingPoint::PAPER
        };
        let sets = FuzzySets::for_operating_point(point);
        let b = &sets.step_sets_m[2];
        assert!((b.d - 0.5e-3 / 4.0).abs() < 1e-18, "{b:?}");
        assert_eq!(sets.error_universe_n, FuzzySets::default().error_universe_n);
    }
}
