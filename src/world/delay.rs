//! The interface's two delays: the way of a command to the servos ([`CommandDelay`]) and the
//! age of the sensor reading a read hands over ([`SensorDelay`]). Both plants keep them, so
//! a law meets the same latency on the ideal spring plant as on the rapier world.

use std::collections::VecDeque;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::controller::Wrench;

/// Two times closer than this are one time, s: a time that is a whole number of steps in
/// decimals may differ from a sum of them in its last bits.
const SAME_TIME_S: f64 = 1e-9;

/// The random stream of the commands' jitter, apart from the sensor noise's (stream 0).
const COMMAND_JITTER_STREAM: u64 = 1;
/// The random stream of the sensor readings' jitter.
const SENSOR_JITTER_STREAM: u64 = 2;

/// A delay of `delay_s` plus a uniform draw in `[0, jitter_s)` from a seeded stream.
#[derive(Debug, Clone)]
struct Latency {
    delay_s: f64,
    jitter_s: f64,
    rng: ChaCha8Rng,
}

impl Latency {
    fn new(delay_s: f64, jitter_s: f64, seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Self {
            delay_s,
            jitter_s,
            rng,
        }
    }

    fn draw_s(&mut self) -> f64 {
        if self.jitter_s > 0.0 {
            self.delay_s + self.jitter_s * self.rng.random::<f64>()
        } else {
            self.delay_s
        }
    }
}

/// One command's ramp as it acts: `delta` spread linearly over `duration_s` from `start_s`.
#[derive(Debug, Clone, Copy)]
struct Ramp {
    start_s: f64,
    duration_s: f64,
    delta: Vector3<f64>,
}

/// The commands on their way to the servos: each command's ramp starts acting its delay
/// after it was written, in the order they were written (a late command does not overtake
/// the one before it). What acts at a time is the sum of every ramp's part done by then.
#[derive(Debug, Clone)]
pub struct CommandDelay {
    latency: Latency,
    /// Ramps still acting or still to act, in order.
    ramps: VecDeque<Ramp>,
    /// The sum of the ramps done, m.
    done: Vector3<f64>,
    /// When the last ramp written starts acting, s.
    last_start_s: f64,
}

impl CommandDelay {
    /// A delay of `delay_s` plus up to `jitter_s` (uniform, seeded by `seed`), s.
    pub fn new(delay_s: f64, jitter_s: f64, seed: u64) -> Self {
        Self {
            latency: Latency::new(delay_s, jitter_s, seed, COMMAND_JITTER_STREAM),
            ramps: VecDeque::new(),
            done: Vector3::zeros(),
            last_start_s: f64::NEG_INFINITY,
        }
    }

    /// A command written at `written_s` (s): `delta` (m, any frame) over `duration_s`.
    pub fn push(&mut self, written_s: f64, duration_s: f64, delta: Vector3<f64>) {
        let start_s = (written_s + self.latency.draw_s()).max(self.last_start_s);
        self.last_start_s = start_s;
        self.ramps.push_back(Ramp {
            start_s,
            duration_s,
            delta,
        });
    }

    /// The displacement the commands have made by `time_s` (s), m: the ramps done and the
    /// part of those under way. Times must not go back; ramps done are folded into the sum.
    pub fn acting_at(&mut self, time_s: f64) -> Vector3<f64> {
        while let Some(ramp) = self.ramps.front() {
            if time_s + SAME_TIME_S >= ramp.start_s + ramp.duration_s {
                self.done += ramp.delta;
                self.ramps.pop_front();
            } else {
                break;
            }
        }
        let mut acting = self.done;
        for ramp in &self.ramps {
            let since_s = time_s - ramp.start_s;
            if since_s <= SAME_TIME_S {
                break;
            }
            acting += ramp.delta * (since_s / ramp.duration_s).min(1.0);
        }
        acting
    }
}

/// The sensor's readings kept for a read to hand over one of an age: the newest reading
/// taken at least the delay before the read (the oldest kept, early in a run).
#[derive(Debug, Clone)]
pub struct SensorDelay {
    latency: Latency,
    /// Readings with their time, s, oldest first.
    readings: VecDeque<(f64, Wrench)>,
}

impl SensorDelay {
    /// A reading age of `delay_s` plus up to `jitter_s` (uniform, seeded by `seed`), s.
    pub fn new(delay_s: f64, jitter_s: f64, seed: u64) -> Self {
        Self {
            latency: Latency::new(delay_s, jitter_s, seed, SENSOR_JITTER_STREAM),
            readings: VecDeque::new(),
        }
    }

    /// Keeps the reading taken at `time_s` (s), in time order.
    pub fn record(&mut self, time_s: f64, reading: Wrench) {
        self.readings.push_back((time_s, reading));
    }

    /// The reading handed over by a read at `time_s`: the newest taken at least its age
    /// before (the oldest kept, if none is that old). Readings no later read can want are
    /// dropped: reads come in time order, and none is older than the delay plus the jitter.
    pub fn reading_at(&mut self, time_s: f64) -> Wrench {
        let oldest_wanted_s = time_s - self.latency.delay_s - self.latency.jitter_s;
        while self.readings.len() > 1 && self.readings[1].0 <= oldest_wanted_s + SAME_TIME_S {
            self.readings.pop_front();
        }
        let taken_by_s = time_s - self.latency.draw_s();
        self.readings
            .iter()
            .rev()
            .find(|(taken_s, _)| *taken_s <= taken_by_s + SAME_TIME_S)
            .or(self.readings.front())
            .map_or_else(Wrench::default, |&(_, reading)| reading)
    }
}
