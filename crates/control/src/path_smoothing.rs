//! Smoothing the probe centre, with no lag, before radius compensation adds the radius.
//!
//! Radius compensation finds each wall point from the probe's centre q̂ = p + c·F (the
//! measured tool centre p and the flexure's deflection c·F), so the force sensor's noise σ_F
//! moves it by c·σ_F, sample by sample: about 10 µm at 0.04 N through a 4 N/mm flexure, and
//! the largest of a few thousand such errors is three to four times that. The probe's true
//! centre rides the wall, a smooth curve, even where the arm jerks and the force jumps with it
//! (the two jumps cancel in q̂), so q̂ can be smoothed where the force could not be without
//! blurring real steps. The path is rebuilt after the run, so each sample can see the samples
//! after it as well as those before: the smoothing has no lag at all.

use nalgebra::{Matrix3, Vector2, Vector3};

use super::error::{ConfigError, check};

/// Relative allowance for rounding at a window's edges.
const EDGE_ROUNDING: f64 = 1e-9;

/// Smooths the probe centres of a run's kept samples before radius compensation adds the
/// radius.
///
/// Each kept sample's centre is replaced by the value, at its own time, of a quadratic
/// least-squares fit in time over the kept samples of its stretch (a run of consecutive kept
/// samples) within ±h of it: a Savitzky–Golay filter of order 2 on the samples' own time
/// stamps, each coordinate on its own. Inside a stretch the window is centred on the sample
/// (zero phase); within h of a stretch's end it holds the samples on the stretch's side only,
/// and the fit is still exact for a path quadratic in time. So a path that is linear or
/// quadratic in time within the window (a straight wall at any feed, an arc to second order)
/// is left exactly as it is, everywhere, and a smoothed centre never mixes samples across a
/// rejected one (a sharp corner, a glitch, a lost contact). Rejected samples are not changed.
///
/// On evenly spaced samples, white noise leaves with its variance multiplied by the fit's
/// weight on the sample itself: 3(3m² + 3m − 1) / ((2m + 3)(2m + 1)(2m − 1)) with 2m + 1
/// samples centred on it (0.207 for m = 5, 0.108 for m = 10), and 3(3N² − 3N + 2) /
/// (N(N + 1)(N + 2)) at a stretch's end with N samples on one side (0.580 for N = 11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathSmoothing {
    half_window_s: f64,
}

impl PathSmoothing {
    /// No smoothing: every sample is compensated on its own (the paper's).
    pub const NONE: Self = Self { half_window_s: 0.0 };

    /// Smoothing over ±`half_window_s` (s, ≥ 0; 0 is [`Self::NONE`]).
    pub fn new(half_window_s: f64) -> Result<Self, ConfigError> {
        check(
            "compensation.path_smoothing_s",
            half_window_s,
            |v| v >= 0.0,
            "must be >= 0",
        )?;
        Ok(Self { half_window_s })
    }

    /// The probe centres of a run's samples (m, task plane), each kept one smoothed over its
    /// stretch; `times_s` (s, ascending), `centres` and `kept` (whether the rejection filter
    /// kept the sample) are one entry per sample.
    ///
    /// # Panics
    ///
    /// If the three slices differ in length.
    pub fn smooth(
        &self,
        times_s: &[f64],
        centres: &[Vector2<f64>],
        kept: &[bool],
    ) -> Vec<Vector2<f64>> {
        assert!(
            times_s.len() == centres.len() && centres.len() == kept.len(),
            "one time, centre and kept flag per sample"
        );
        let mut smoothed = centres.to_vec();
        if self.half_window_s == 0.0 {
            return smoothed;
        }
        let mut start = 0;
        while start < kept.len() {
            if !kept[start] {
                start += 1;
                continue;
            }
            let end = start
                + kept[start..]
                    .iter()
                    .position(|&k| !k)
                    .unwrap_or(kept.len() - start);
            self.smooth_stretch(
                &times_s[start..end],
                &centres[start..end],
                &mut smoothed[start..end],
            );
            start = end;
        }
        smoothed
    }

    /// Smooths one stretch of consecutive kept samples into `out`.
    fn smooth_stretch(&self, times_s: &[f64], centres: &[Vector2<f64>], out: &mut [Vector2<f64>]) {
        let reach = self.half_window_s;
        // The window's edges allow for rounding in the time stamps, so that a sample h away
        // on either side is in it on both sides alike.
        let edge = reach * (1.0 + EDGE_ROUNDING);
        let mut low = 0;
        for (i, &t) in times_s.iter().enumerate() {
            while times_s[low] < t - edge {
                low += 1;
            }
            let high = i + times_s[i..].partition_point(|&u| u <= t + edge);
            if let Some(centre) =
                quadratic_value_at(t, reach, &times_s[low..high], &centres[low..high])
            {
                out[i] = centre;
            }
        }
    }
}

impl Default for PathSmoothing {
    fn default() -> Self {
        Self::NONE
    }
}

/// The value at `t` of the least-squares quadratic in time through the samples, or `None`
/// when fewer than three samples (or a degenerate spread of times) cannot fix one. Times are
/// taken relative to `t` and scaled by `reach` so the normal equations stay well conditioned.
fn quadratic_value_at(
    t: f64,
    reach: f64,
    times_s: &[f64],
    values: &[Vector2<f64>],
) -> Option<Vector2<f64>> {
    if times_s.len() < 3 || reach <= 0.0 {
        return None;
    }
    let mut normal = Matrix3::zeros();
    let mut right_x = Vector3::zeros();
    let mut right_y = Vector3::zeros();
    for (&u, value) in times_s.iter().zip(values) {
        let tau = (u - t) / reach;
        let basis = Vector3::new(1.0, tau, tau * tau);
        normal += basis * basis.transpose();
        right_x += basis * value.x;
        right_y += basis * value.y;
    }
    let cholesky = normal.cholesky()?;
    let (fit_x, fit_y) = (cholesky.solve(&right_x), cholesky.solve(&right_y));
    Some(Vector2::new(fit_x[0], fit_y[0]))
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD: f64 = 0.01;

    fn times(n: usize) -> Vec<f64> {
        (0..n).map(|k| 3.0 + k as f64 * PERIOD).collect()
    }

    fn all_kept(n: usize) -> Vec<bool> {
        vec![true; n]
    }

    #[test]
    fn a_path_quadratic_in_time_is_left_as_it_is() {
        // A straight wall run at a feed that rises and falls, as the adaptive feed does.
        let t = times(200);
        let centres: Vec<_> = t
            .iter()
            .map(|&u| {
                Vector2::new(
                    0.1 + 0.01 * u - 0.0007 * u * u,
                    0.005 - 0.0003 * (u - 4.0).powi(2),
                )
            })
            .collect();
        let smoothing = PathSmoothing::new(0.1).unwrap();
        for (out, exact) in smoothing
            .smooth(&t, &centres, &all_kept(200))
            .iter()
            .zip(&centres)
        {
            assert!((out - exact).norm() < 1e-12, "{out} against {exact}");
        }
    }

    #[test]
    fn an_arc_at_the_feed_keeps_its_radius() {
        // The probe centre on the tightest arc of the paper's part (r 10 wall, r 5 probe: a
        // 5 mm path) at 10 mm/s. The quadratic's error is of fourth order in the angle the
        // window spans (0.1 rad each side): R·(ωh)⁴/24 ≈ 0.02 µm.
        let (radius, speed) = (0.005, 0.010);
        let omega = speed / radius;
        let t = times(300);
        let centres: Vec<_> = t
            .iter()
            .map(|&u| Vector2::new((omega * u).cos(), (omega * u).sin()) * radius)
            .collect();
        let smoothed = PathSmoothing::new(0.05)
            .unwrap()
            .smooth(&t, &centres, &all_kept(300));
        let worst = smoothed
            .iter()
            .map(|c| (c.norm() - radius).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.05e-6, "{worst} m off the arc");
    }

    #[test]
    fn white_noise_leaves_with_the_centre_weight_of_its_variance() {
        // The smoothed value of a unit impulse at the centre is the fit's centre weight w₀;
        // the weights' squares sum to w₀ as well, the variance factor of white noise.
        for (m, half_window) in [(5usize, 0.05), (10, 0.1)] {
            let n = 101;
            let t = times(n);
            let centre = n / 2;
            let smoothing = PathSmoothing::new(half_window).unwrap();
            let impulse_at = |k: usize| {
                let mut centres = vec![Vector2::zeros(); n];
                centres[k] = Vector2::new(1.0, 0.0);
                smoothing.smooth(&t, &centres, &all_kept(n))[centre].x
            };
            let weights: Vec<f64> = (0..n).map(impulse_at).collect();
            let m_f = m as f64;
            let expected = 3.0 * (3.0 * m_f * m_f + 3.0 * m_f - 1.0)
                / ((2.0 * m_f + 3.0) * (2.0 * m_f + 1.0) * (2.0 * m_f - 1.0));
            let in_window = weights.iter().filter(|w| w.abs() > 1e-12).count();
            assert_eq!(in_window, 2 * m + 1);
            assert!((weights[centre] - expected).abs() < 1e-9);
            let variance: f64 = weights.iter().map(|w| w * w).sum();
            assert!(
                (variance - expected).abs() < 1e-9,
                "{variance} vs {expected}"
            );
            assert!((weights.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn a_rejected_sample_splits_the_stretches_and_stays_as_it_was() {
        // The centre stands still on either side of a rejected sample (a probe wedged in a
        // corner, then on the next wall): each side must come out exactly as it went in, and
        // the rejected sample too.
        let n = 120;
        let t = times(n);
        let step = 60;
        let centres: Vec<_> = (0..n)
            .map(|k| Vector2::new(0.0, if k <= step { 0.005 } else { 0.007 }))
            .collect();
        let mut kept = all_kept(n);
        kept[step] = false;
        let smoothed = PathSmoothing::new(0.2).unwrap().smooth(&t, &centres, &kept);
        for (k, (out, exact)) in smoothed.iter().zip(&centres).enumerate() {
            assert!((out - exact).norm() < 1e-15, "sample {k}: {out}");
        }
    }

    #[test]
    fn at_a_stretch_s_end_the_window_holds_its_own_side() {
        // The weights on a stretch's first sample, from the impulses at each sample: its own
        // weight is the one-sided fit's 3(3N² − 3N + 2) / (N(N + 1)(N + 2)) with N = m + 1,
        // the squares sum to it, and no weight reaches past h.
        let (n, m) = (60, 10);
        let t = times(n);
        let smoothing = PathSmoothing::new(m as f64 * PERIOD).unwrap();
        let weights: Vec<f64> = (0..n)
            .map(|k| {
                let mut centres = vec![Vector2::zeros(); n];
                centres[k] = Vector2::new(1.0, 0.0);
                smoothing.smooth(&t, &centres, &all_kept(n))[0].x
            })
            .collect();
        let big_n = (m + 1) as f64;
        let expected = 3.0 * (3.0 * big_n * big_n - 3.0 * big_n + 2.0)
            / (big_n * (big_n + 1.0) * (big_n + 2.0));
        assert!(
            (weights[0] - expected).abs() < 1e-9,
            "{} vs {expected}",
            weights[0]
        );
        let variance: f64 = weights.iter().map(|w| w * w).sum();
        assert!((variance - expected).abs() < 1e-9);
        assert!(weights[m + 1..].iter().all(|w| *w == 0.0));
    }

    #[test]
    fn none_and_bad_windows() {
        let t = times(10);
        let centres: Vec<_> = (0..10).map(|k| Vector2::new(k as f64, 1.0)).collect();
        assert_eq!(
            PathSmoothing::NONE.smooth(&t, &centres, &all_kept(10)),
            centres
        );
        assert_eq!(PathSmoothing::default(), PathSmoothing::NONE);
        for bad in [-0.01, f64::NAN, f64::INFINITY] {
            assert!(PathSmoothing::new(bad).is_err(), "{bad}");
        }
    }
}
