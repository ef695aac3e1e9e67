//! The command latency by cross-correlation, found before anything is searched: the recorded
//! tool-centre velocity against the velocity of a replay of the same commands on a cell
//! with no latency. The commands' own timing, the servos' lag and the period's ramp are in
//! both, so what separates them is the latency alone; the correlation's peak, refined by a
//! parabola through it and its neighbours, gives it to a fraction of a control period.

use nalgebra::{Point3, Vector2};

/// The lag, s, by which `recorded`'s motion follows `reference`'s (both tool-centre positions
/// one control period `period_s` apart), searched from 0 to `max_lag_s`; `None` when either
/// never moves.
pub fn lag_s(
    recorded: &[Point3<f64>],
    reference: &[Point3<f64>],
    period_s: f64,
    max_lag_s: f64,
) -> Option<f64> {
    let velocity = |points: &[Point3<f64>]| -> Vec<Vector2<f64>> {
        points.windows(2).map(|w| (w[1] - w[0]).xy()).collect()
    };
    let recorded = velocity(recorded);
    let reference = velocity(reference);
    let n = recorded.len().min(reference.len());
    let max_lag = ((max_lag_s / period_s).ceil() as usize).min(n.saturating_sub(1));
    let correlation: Vec<f64> = (0..=max_lag)
        .map(|lag| {
            (0..n - lag)
                .map(|k| recorded[k + lag].dot(&reference[k]))
                .sum()
        })
        .collect();
    let (peak, &best) = correlation
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    if best <= 0.0 {
        return None;
    }
    let fraction = if peak > 0 && peak < max_lag {
        let (left, right) = (correlation[peak - 1], correlation[peak + 1]);
        let curvature = left - 2.0 * best + right;
        if curvature < 0.0 {
            (0.5 * (left - right) / curvature).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    } else {
        0.0
    };
    Some((peak as f64 + fraction) * period_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A path of steps whose speed changes every few periods, as a law's commands do.
    fn path(delay_periods: usize) -> Vec<Point3<f64>> {
        let speeds = [0.0, 1.0, 3.0, 2.0, 0.5, 4.0, 1.0, 0.0, 2.5, 1.5];
        let steps: Vec<f64> = std::iter::repeat_n(0.0, delay_periods)
            .chain(
                speeds
                    .iter()
                    .flat_map(|&s| std::iter::repeat_n(s * 1e-5, 7)),
            )
            .collect();
        let mut x = 0.0;
        let mut points = vec![Point3::origin()];
        for step in steps {
            x += step;
            points.push(Point3::new(x, 0.5 * x, 0.0));
        }
        points
    }

    #[test]
    fn the_lag_of_a_delayed_copy_is_its_delay() {
        let reference = path(0);
        for delay in [0, 1, 3, 5] {
            let recorded = path(delay);
            let lag = lag_s(&recorded, &reference, 0.01, 0.1).unwrap();
            assert!(
                (lag - 0.01 * delay as f64).abs() < 1e-3,
                "delay {delay}: {lag}"
            );
        }
    }

    #[test]
    fn no_motion_has_no_lag() {
        let still = vec![Point3::origin(); 20];
        assert_eq!(lag_s(&still, &still, 0.01, 0.1), None);
    }
}
