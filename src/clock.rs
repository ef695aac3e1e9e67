//! The plants' simulated clock: time as a count of equal steps, so that the k-th period of a
//! 100 Hz loop reads `k / 100` (`0.07`, not the `0.07000000000000001` that adding 0.01 seven
//! times gives), the same in the trace, the metrics and on the link's wire.

/// Simulated time as a whole number of steps of one length since the last change of length:
/// `now = base + ticks / rate` when the step is a whole rate's period (1 ms is 1000 Hz), else
/// `base + ticks × step`. A division by an exact integer rate is correctly rounded, so a
/// time that is a whole number of steps is the double nearest its decimal value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimClock {
    /// Time at the last change of step length, s.
    base_s: f64,
    /// Steps of `step_s` since then.
    ticks: u64,
    /// The current step length, s (0 before the first step).
    step_s: f64,
    /// `1 / step_s` when it is a whole number of hertz, else `None`.
    rate_hz: Option<f64>,
}

impl Default for SimClock {
    fn default() -> Self {
        Self::new()
    }
}

impl SimClock {
    /// A clock at t = 0.
    pub fn new() -> Self {
        Self {
            base_s: 0.0,
            ticks: 0,
            step_s: 0.0,
            rate_hz: None,
        }
    }

    /// The time now, s.
    pub fn now_s(&self) -> f64 {
        let since_base = match self.rate_hz {
            Some(rate) => self.ticks as f64 / rate,
            None => self.ticks as f64 * self.step_s,
        };
        self.base_s + since_base
    }

    /// Advances by `steps` steps of `step_s` seconds each.
    pub fn advance(&mut self, steps: u64, step_s: f64) {
        if step_s != self.step_s {
            self.base_s = self.now_s();
            self.ticks = 0;
            self.step_s = step_s;
            self.rate_hz = whole_rate_hz(step_s);
        }
        self.ticks += steps;
    }
}

/// `1 / step_s` when it is within 1e-12 (relative) of a whole number of hertz.
fn whole_rate_hz(step_s: f64) -> Option<f64> {
    let rate = (1.0 / step_s).round();
    (rate >= 1.0 && (rate * step_s - 1.0).abs() <= 1e-12).then_some(rate)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_whole_number_of_periods_reads_as_its_decimal() {
        let mut clock = SimClock::new();
        for k in 1..=100_000_u32 {
            clock.advance(1, 0.01);
            // The decimal k/100, parsed: the double nearest it.
            let decimal: f64 = format!("{}.{:02}", k / 100, k % 100).parse().unwrap();
            assert_eq!(clock.now_s(), decimal, "period {k}");
        }
    }

    #[test]
    fn physics_steps_and_periods_agree_on_the_period_boundaries() {
        let mut fine = SimClock::new();
        let mut coarse = SimClock::new();
        for _ in 0..5000 {
            fine.advance(10, 0.001);
            coarse.advance(1, 0.01);
            assert_eq!(fine.now_s(), coarse.now_s());
        }
    }

    #[test]
    fn a_step_that_is_no_whole_rate_and_a_change_of_step_keep_the_sum() {
        let mut clock = SimClock::new();
        clock.advance(3, 0.0007);
        assert!((clock.now_s() - 0.0021).abs() < 1e-18);
        clock.advance(2, 0.01);
        assert!((clock.now_s() - 0.0221).abs() < 1e-15);
    }
}
