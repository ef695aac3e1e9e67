//! The force noise σ by maximum likelihood from the residuals at the fit, with the sensor's
//! quantisation in the likelihood: a recorded count y (a multiple of the resolution q, in
//! the sensor's axes) of an expected value x is the rounding of x + δ + σ·z, z standard
//! normal, so
//!
//! P(y | x) = Φ((y + q/2 − x − δ)/σ) − Φ((y − q/2 − x − δ)/σ),
//!
//! where δ, one per axis, is what the expected value misses by a constant (the tare's own
//! rounding, a bias left). A noise well under one count is still found: the expected values
//! cross the counts' edges along the run, and how often a reading falls on the far side of
//! an edge tells σ. With q = 0 the likelihood is the normal density and σ the residuals'
//! standard deviation. The standard error is the profile likelihood's curvature at its
//! peak.

use libm::erfc;

/// σ and its standard error, N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseEstimate {
    /// The maximum-likelihood σ, N.
    pub sigma_n: f64,
    /// Its standard error from the likelihood's curvature, N.
    pub std_error_n: f64,
}

/// Iterations of each golden-section search: (√5 − 1)/2 to the 60th is 3e-13 of the interval.
const GOLDEN_ITERATIONS: usize = 60;

/// The maximum-likelihood σ within `bounds` (N, low > 0 taken as at least 1e-9) of the
/// readings `recorded` (N, sensor axes, whole multiples of `resolution_n`) given their
/// expected values `expected`.
pub fn estimate(
    recorded: &[[f64; 3]],
    expected: &[[f64; 3]],
    resolution_n: f64,
    bounds: [f64; 2],
) -> NoiseEstimate {
    let axes: Vec<Vec<(f64, f64)>> = (0..3)
        .map(|a| {
            recorded
                .iter()
                .zip(expected)
                .map(|(y, x)| (y[a], x[a]))
                .collect()
        })
        .collect();
    let profile = |log_sigma: f64| -> f64 {
        let sigma = log_sigma.exp();
        axes.iter()
            .map(|pairs| best_offset_likelihood(pairs, sigma, resolution_n))
            .sum()
    };
    let low = bounds[0].max(1e-9).ln();
    let high = bounds[1].max(bounds[0].max(1e-9) * (1.0 + 1e-12)).ln();
    let log_sigma = maximise(&profile, low, high);
    let sigma_n = log_sigma.exp();
    // The curvature in σ itself, by central differences of a step of 1e-3 σ.
    let h = 1e-3 * sigma_n;
    let at = |s: f64| profile(s.ln());
    let curvature = (at(sigma_n + h) - 2.0 * at(sigma_n) + at(sigma_n - h)) / (h * h);
    NoiseEstimate {
        sigma_n,
        std_error_n: if curvature < 0.0 {
            (-1.0 / curvature).sqrt()
        } else {
            f64::INFINITY
        },
    }
}

/// The log-likelihood of one axis's (reading, expected) pairs at `sigma`, at its best
/// offset δ.
fn best_offset_likelihood(pairs: &[(f64, f64)], sigma: f64, resolution: f64) -> f64 {
    if pairs.is_empty() {
        return 0.0;
    }
    let mean = pairs.iter().map(|(y, x)| y - x).sum::<f64>() / pairs.len() as f64;
    let likelihood = |delta: f64| -> f64 {
        pairs
            .iter()
            .map(|&(y, x)| log_probability(y - x - delta, sigma, resolution))
            .sum()
    };
    // The likelihood is log-concave in δ; the best δ lies within a count (or 5σ) of the
    // residuals' mean.
    let reach = resolution.max(5.0 * sigma);
    likelihood(maximise(&likelihood, mean - reach, mean + reach))
}

/// ln P(reading | expected) for a residual `r` = reading − expected − δ.
fn log_probability(r: f64, sigma: f64, resolution: f64) -> f64 {
    if resolution <= 0.0 {
        let z = r / sigma;
        return -0.5 * z * z - sigma.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln();
    }
    let upper = (r + 0.5 * resolution) / sigma;
    let lower = (r - 0.5 * resolution) / sigma;
    // Φ(u) − Φ(l), from whichever tail keeps its digits.
    let probability = if lower > 0.0 {
        0.5 * (erfc(lower / std::f64::consts::SQRT_2) - erfc(upper / std::f64::consts::SQRT_2))
    } else if upper < 0.0 {
        0.5 * (erfc(-upper / std::f64::consts::SQRT_2) - erfc(-lower / std::f64::consts::SQRT_2))
    } else {
        1.0 - 0.5
            * (erfc(upper / std::f64::consts::SQRT_2) + erfc(-lower / std::f64::consts::SQRT_2))
    };
    probability.max(1e-300).ln()
}

/// The argument of `f`'s maximum on [low, high], by golden sections (`f` unimodal there).
fn maximise(f: &dyn Fn(f64) -> f64, mut low: f64, mut high: f64) -> f64 {
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    let mut a = high - ratio * (high - low);
    let mut b = low + ratio * (high - low);
    let (mut fa, mut fb) = (f(a), f(b));
    for _ in 0..GOLDEN_ITERATIONS {
        if fa < fb {
            low = a;
            a = b;
            fa = fb;
            b = low + ratio * (high - low);
            fb = f(b);
        } else {
            high = b;
            b = a;
            fb = fa;
            a = high - ratio * (high - low);
            fa = f(a);
        }
    }
    0.5 * (low + high)
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;

    use super::*;

    /// Readings of expected values sweeping the counts, with noise σ and an offset, rounded
    /// to `q`.
    fn readings(sigma: f64, offset: f64, q: f64, n: usize) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let expected: Vec<[f64; 3]> = (0..n)
            .map(|k| {
                let x = 5.0 * (k as f64 * 0.013).sin();
                [x, -0.7 * x, 0.1 * x]
            })
            .collect();
        let recorded = expected
            .iter()
            .map(|x| {
                x.map(|v| {
                    let noisy = v + offset + sigma * rng.sample::<f64, _>(StandardNormal);
                    if q > 0.0 {
                        (noisy / q).round() * q
                    } else {
                        noisy
                    }
                })
            })
            .collect();
        (recorded, expected)
    }

    #[test]
    fn a_noise_under_a_count_is_found_through_the_quantisation() {
        // The paper's sensor: 0.0981 N counts, 0.02 N of noise, a tenth of a count off.
        let q = crate::sensor::SensorConfig::default().force.resolution;
        let (recorded, expected) = readings(0.02, 0.01, q, 4000);
        let estimate = estimate(&recorded, &expected, q, [0.001, 1.0]);
        assert!(
            (estimate.sigma_n - 0.02).abs() < 0.1 * 0.02,
            "σ̂ = {} ± {}",
            estimate.sigma_n,
            estimate.std_error_n
        );
        // The error bar covers the truth and is of the order a sample of 12 000 gives.
        assert!((estimate.sigma_n - 0.02).abs() < 3.0 * estimate.std_error_n);
        assert!(estimate.std_error_n < 0.002, "{}", estimate.std_error_n);
    }

    #[test]
    fn without_quantisation_the_noise_is_the_residuals_deviation() {
        let (recorded, expected) = readings(0.05, 0.0, 0.0, 2000);
        let estimate = estimate(&recorded, &expected, 0.0, [0.001, 1.0]);
        let residuals: Vec<f64> = recorded
            .iter()
            .zip(&expected)
            .flat_map(|(y, x)| (0..3).map(move |a| y[a] - x[a]))
            .collect();
        // The normal likelihood's σ̂ is the deviation about each axis's own mean.
        let by_axis: f64 = (0..3)
            .map(|a| {
                let r: Vec<f64> = residuals.iter().skip(a).step_by(3).copied().collect();
                let mean = r.iter().sum::<f64>() / r.len() as f64;
                r.iter().map(|v| (v - mean).powi(2)).sum::<f64>()
            })
            .sum::<f64>()
            / residuals.len() as f64;
        assert!(
            (estimate.sigma_n - by_axis.sqrt()).abs() < 1e-6,
            "{} against {}",
            estimate.sigma_n,
            by_axis.sqrt()
        );
    }
}
