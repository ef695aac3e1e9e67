//! Fault injection on the link, seeded: a shim between a side and its socket that delays,
//! drops and reorders the datagrams that side sends. Both sides use it for what they send,
//! so faults given to both are faults in both directions.
//!
//! Each datagram handed to [`FaultyLink::submit`] draws three numbers from its own ChaCha8
//! stream, always three, so the fates of the n-th datagram depend only on the seed and n:
//! - lost with probability `loss`;
//! - otherwise delayed by `latency + U(0, jitter)` of link time (simulated time: a 10 ms
//!   latency at `--pace 10` is 1 ms of wall clock, so the loop sees the latency it would at
//!   real time);
//! - and with probability `reorder` held back until the next datagram is submitted, then
//!   released just after it.
//!
//! Jitter reorders datagrams on its own when it exceeds the gap between two of them, as a
//! real network does.

use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

/// The faults to inject, as given on the command line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultConfig {
    /// One-way delay of every datagram, link time, s.
    pub latency_s: f64,
    /// Extra delay drawn uniformly in [0, jitter], link time, s.
    pub jitter_s: f64,
    /// Fraction of datagrams lost, 0–1.
    pub loss: f64,
    /// Fraction of datagrams held back behind the next one, 0–1.
    pub reorder: f64,
    /// Seed of the fault stream.
    pub seed: u64,
}

/// The longest latency or jitter accepted, s: beyond it nothing would work anyway.
pub const MAX_DELAY_S: f64 = 10.0;

/// A fault setting out of its range, naming the flag.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{flag} {value}: {want}")]
pub struct FaultError {
    /// The command-line flag.
    pub flag: &'static str,
    /// The value given.
    pub value: f64,
    /// What is accepted.
    pub want: &'static str,
}

impl FaultConfig {
    /// No faults at all.
    pub fn none(seed: u64) -> Self {
        Self {
            latency_s: 0.0,
            jitter_s: 0.0,
            loss: 0.0,
            reorder: 0.0,
            seed,
        }
    }

    /// Checks every setting's range: delays finite in [0, 10 s], fractions in [0, 1].
    pub fn validate(&self) -> Result<(), FaultError> {
        let delay = |flag, value: f64| {
            if (0.0..=MAX_DELAY_S).contains(&value) {
                Ok(())
            } else {
                Err(FaultError {
                    flag,
                    value: value * 1e3,
                    want: "must be a delay from 0 to 10000 ms",
                })
            }
        };
        let fraction = |flag, value: f64| {
            if (0.0..=1.0).contains(&value) {
                Ok(())
            } else {
                Err(FaultError {
                    flag,
                    value,
                    want: "must be a fraction from 0 to 1",
                })
            }
        };
        delay("--link-latency-ms", self.latency_s)?;
        delay("--link-jitter-ms", self.jitter_s)?;
        fraction("--link-loss", self.loss)?;
        fraction("--link-reorder", self.reorder)
    }
}

/// What became of a submitted datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fate {
    /// Dropped.
    Lost,
    /// Queued, due after its delay.
    Delayed,
    /// Held back behind the next datagram.
    Held,
}

#[derive(Debug)]
struct Pending<T> {
    due: Instant,
    order: u64,
    item: T,
}

/// The shim: datagrams in, datagrams due out. `T` is what a datagram is to its side (the
/// bytes and where they go).
#[derive(Debug)]
pub struct FaultyLink<T> {
    config: FaultConfig,
    /// Wall-clock seconds per second of link time (1 / pace).
    wall_per_link_s: f64,
    rng: ChaCha8Rng,
    queue: Vec<Pending<T>>,
    held: Option<(Duration, T)>,
    order: u64,
}

impl<T> FaultyLink<T> {
    /// A shim injecting `config`, with link time running `pace` times faster than the wall
    /// clock.
    pub fn new(config: FaultConfig, pace: f64) -> Self {
        Self {
            config,
            wall_per_link_s: 1.0 / pace,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            queue: Vec::new(),
            held: None,
            order: 0,
        }
    }

    /// Runs link time `pace` times the wall clock from now on (delays already queued keep
    /// theirs).
    pub fn set_pace(&mut self, pace: f64) {
        self.wall_per_link_s = 1.0 / pace;
    }

    /// Hands a datagram to the link at wall time `now`.
    pub fn submit(&mut self, item: T, now: Instant) -> Fate {
        let lost = self.rng.random::<f64>() < self.config.loss;
        let jitter = self.rng.random::<f64>() * self.config.jitter_s;
        let held = self.rng.random::<f64>() < self.config.reorder;
        if lost {
            return Fate::Lost;
        }
        let delay =
            Duration::from_secs_f64((self.config.latency_s + jitter) * self.wall_per_link_s);
        let released = self.held.take();
        let fate = if held && released.is_none() {
            self.held = Some((delay, item));
            Fate::Held
        } else {
            self.push(now + delay, item);
            Fate::Delayed
        };
        if let Some((held_delay, held_item)) = released {
            // Out just after the one that overtook it, and never before its own delay.
            self.push(now + held_delay.max(delay), held_item);
        }
        fate
    }

    fn push(&mut self, due: Instant, item: T) {
        self.queue.push(Pending {
            due,
            order: self.order,
            item,
        });
        self.order += 1;
    }

    /// The datagrams due by `now`, in the order they go out.
    pub fn take_due(&mut self, now: Instant) -> Vec<T> {
        let (mut due, later): (Vec<_>, Vec<_>) = self.queue.drain(..).partition(|p| p.due <= now);
        self.queue = later;
        due.sort_by_key(|p| (p.due, p.order));
        due.into_iter().map(|p| p.item).collect()
    }

    /// When the next queued datagram is due, if any.
    pub fn next_due(&self) -> Option<Instant> {
        self.queue.iter().map(|p| p.due).min()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fates(config: FaultConfig, count: u8) -> Vec<Fate> {
        let mut link = FaultyLink::<u8>::new(config, 1.0);
        let now = Instant::now();
        (0..count).map(|i| link.submit(i, now)).collect()
    }

    #[test]
    fn the_same_seed_gives_the_same_fates_and_another_seed_others() {
        let config = FaultConfig {
            loss: 0.3,
            reorder: 0.3,
            ..FaultConfig::none(5)
        };
        assert_eq!(fates(config, 200), fates(config, 200));
        assert_ne!(
            fates(config, 200),
            fates(FaultConfig { seed: 6, ..config }, 200)
        );
    }

    #[test]
    fn the_loss_fraction_is_the_fraction_lost() {
        let config = FaultConfig {
            loss: 0.05,
            ..FaultConfig::none(1)
        };
        let lost = fates(config, 200)
            .into_iter()
            .chain((0..40).flat_map(|s| fates(FaultConfig { seed: s, ..config }, 200)))
            .filter(|f| *f == Fate::Lost)
            .count();
        // 8200 draws at p = 0.05: mean 410, standard deviation 20.
        assert!((330..=490).contains(&lost), "{lost}");
    }

    #[test]
    fn a_held_datagram_goes_out_just_after_the_next_one() {
        let config = FaultConfig {
            reorder: 1.0,
            ..FaultConfig::none(2)
        };
        let mut link = FaultyLink::new(config, 1.0);
        let now = Instant::now();
        assert_eq!(link.submit(vec![0], now), Fate::Held);
        assert!(link.take_due(now).is_empty());
        // The next one cannot be held while another is: it goes out, then the held one.
        assert_eq!(link.submit(vec![1], now), Fate::Delayed);
        assert_eq!(link.take_due(now), vec![vec![1], vec![0]]);
    }

    #[test]
    fn latency_is_link_time_scaled_by_the_pace() {
        let config = FaultConfig {
            latency_s: 0.010,
            ..FaultConfig::none(3)
        };
        let mut link = FaultyLink::new(config, 10.0);
        let now = Instant::now();
        link.submit(vec![7], now);
        assert!(link.take_due(now).is_empty());
        assert_eq!(link.next_due(), Some(now + Duration::from_millis(1)));
        assert_eq!(link.take_due(now + Duration::from_millis(1)), vec![vec![7]]);
    }

    #[test]
    fn out_of_range_settings_name_their_flag() {
        let bad = [
            (
                FaultConfig {
                    loss: 1.5,
                    ..FaultConfig::none(0)
                },
                "--link-loss",
            ),
            (
                FaultConfig {
                    reorder: f64::NAN,
                    ..FaultConfig::none(0)
                },
                "--link-reorder",
            ),
            (
                FaultConfig {
                    latency_s: -0.001,
                    ..FaultConfig::none(0)
                },
                "--link-latency-ms",
            ),
            (
                FaultConfig {
                    jitter_s: f64::INFINITY,
                    ..FaultConfig::none(0)
                },
                "--link-jitter-ms",
            ),
        ];
        for (config, flag) in bad {
            assert_eq!(config.validate().map_err(|e| e.flag), Err(flag));
        }
        assert_eq!(FaultConfig::none(0).validate(), Ok(()));
    }
}
