//! μ read off the start of the first slide, for the few tenths of a second before the
//! sliding estimate ([`super::friction::FrictionEstimator`]) is sure.
//!
//! At rest against the wall, with no tangential feed, no friction acts and the force is
//! normal to the wall. Once the tool is fed along the wall, kinetic friction turns the force
//! by φ = atan μ against the motion; when the force holds its direction again, the angle it
//! turned through since rest is φ. The reading needs no sliding direction (the estimator's
//! smoothed encoder motion takes two smoothing time constants to warm up), only the force at
//! rest and the force once steady, so it is sure after about 0.1 s of sliding.
//!
//! Its bias is the wall's own turn over the slide it took, s/R (s at most
//! [`ONSET_MAX_SLIDE_M`]), and any static friction left in the force at rest by an approach
//! that was not square to the wall; both are bounded by φ, so the onset reading is never
//! further from the normal than the paper's law, and the sliding estimate replaces it as soon
//! as it is sure.

use nalgebra::Vector2;

use super::direction::TravelDirection;

/// The largest μ the steering believes: the scenario's range, beyond any real pair of
/// materials.
pub(crate) const MU_MAX: f64 = 1.5;

/// How long the force must hold its direction, within [`ONSET_STEADY_SPREAD_RAD`], for the
/// onset to read μ, s. Friction builds over the flexure's slip, about 0.1 s on the paper's
/// rig at 0.3 (16.7° at 170°/s): a window of 50 ms sees a building force turn by several
/// degrees, a steady one only by the sensor's quantisation (±1° at 5 N).
const ONSET_STEADY_S: f64 = 0.05;

/// Widest spread of the force direction over the steady window, rad (2°).
const ONSET_STEADY_SPREAD_RAD: f64 = 2.0 * std::f64::consts::PI / 180.0;

/// The onset reading is abandoned if the tool slides this far before the force steadies,
/// m: by then a curved wall may have turned under it (3 mm on a 10 mm arc is 17°).
pub(crate) const ONSET_MAX_SLIDE_M: f64 = 3e-3;

/// Where the reading is.
#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    /// No contact at rest seen yet, or the last slide broke off before its force steadied.
    Waiting,
    /// In contact with no tangential feed: `normal` is the force direction (unit).
    AtRest { normal: Vector2<f64> },
    /// Fed along the wall since rest.
    Sliding {
        /// The force direction at rest (unit).
        normal: Vector2<f64>,
        /// Distance slid since rest, m.
        slid_m: f64,
        /// The force's turn from rest over the current window, rad.
        window: Window,
    },
    /// μ has been read; it holds for the rest of the run.
    Read { mu: f64 },
}

/// The force's turn from the rest normal over consecutive periods: its range and mean.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Window {
    min_rad: f64,
    max_rad: f64,
    sum_rad: f64,
    periods: usize,
}

impl Window {
    fn starting_at(angle_rad: f64) -> Self {
        Self {
            min_rad: angle_rad,
            max_rad: angle_rad,
            sum_rad: angle_rad,
            periods: 1,
        }
    }

    /// Adds a period's angle, or starts over from it if the spread would grow too wide.
    fn push(self, angle_rad: f64) -> Self {
        let min_rad = self.min_rad.min(angle_rad);
        let max_rad = self.max_rad.max(angle_rad);
        if max_rad - min_rad > ONSET_STEADY_SPREAD_RAD {
            return Self::starting_at(angle_rad);
        }
        Self {
            min_rad,
            max_rad,
            sum_rad: self.sum_rad + angle_rad,
            periods: self.periods + 1,
        }
    }

    fn mean_rad(&self) -> f64 {
        self.sum_rad / self.periods as f64
    }
}

/// What the tool did last period, as the controller commanded and measured it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct OnsetInput {
    /// The in-plane force, task frame, N (non-zero: the tool is in contact).
    pub force_t: Vector2<f64>,
    /// The last command fed the tool along the wall at least at the sliding speed.
    pub fed: bool,
    /// The last command fed the tool not at all.
    pub at_rest: bool,
    /// The encoder distance the tool moved last period, m.
    pub moved_m: f64,
}

/// Reads μ from the force's turn between rest and the first steady slide.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SlidingOnset {
    state: State,
}

impl SlidingOnset {
    /// Nothing seen yet.
    pub(crate) fn new() -> Self {
        Self {
            state: State::Waiting,
        }
    }

    /// μ, once read.
    pub(crate) fn mu(&self) -> Option<f64> {
        match self.state {
            State::Read { mu } => Some(mu),
            _ => None,
        }
    }

    /// Contact was lost: a slide in progress no longer reads μ (a μ already read stays).
    pub(crate) fn lose_contact(&mut self) {
        if !matches!(self.state, State::Read { .. }) {
            self.state = State::Waiting;
        }
    }

    /// One period in contact, travelling in `direction`, every `period_s` seconds.
    pub(crate) fn update(&mut self, input: OnsetInput, direction: TravelDirection, period_s: f64) {
        let force_direction = input.force_t / input.force_t.norm();
        self.state = match self.state {
            State::Read { mu } => State::Read { mu },
            _ if input.at_rest => State::AtRest {
                normal: force_direction,
            },
            State::AtRest { normal } if input.fed => State::Sliding {
                normal,
                slid_m: input.moved_m,
                window: Window::starting_at(turn_rad(normal, force_direction)),
            },
            State::Sliding {
                normal,
                slid_m,
                window,
            } if input.fed => {
                let slid_m = slid_m + input.moved_m;
                let window = window.push(turn_rad(normal, force_direction));
                if slid_m > ONSET_MAX_SLIDE_M {
                    State::Waiting
                } else if window.periods as f64 * period_s >= ONSET_STEADY_S {
                    // Counter-clockwise travel turns the force counter-clockwise from the
                    // normal (the tangent is the normal turned −90°); clockwise, the other way.
                    let phi = match direction {
                        TravelDirection::CounterClockwise => window.mean_rad(),
                        TravelDirection::Clockwise => -window.mean_rad(),
                    };
                    State::Read {
                        mu: phi.tan().clamp(0.0, MU_MAX),
                    }
                } else {
                    State::Sliding {
                        normal,
                        slid_m,
                        window,
                    }
                }
            }
            State::Sliding { .. } => State::Waiting,
            other => other,
        };
    }
}

/// The signed angle from `from` to `to` (both unit), counter-clockwise positive, rad.
fn turn_rad(from: Vector2<f64>, to: Vector2<f64>) -> f64 {
    from.perp(&to).atan2(from.dot(&to))
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD_S: f64 = 0.01;

    fn input(force_t: Vector2<f64>, feed: f64) -> OnsetInput {
        OnsetInput {
            force_t,
            fed: feed >= 0.002,
            at_rest: feed == 0.0,
            moved_m: feed * PERIOD_S,
        }
    }

    /// A wall along x below the tool (normal +y): at rest the force is the normal; fed
    /// along the wall, friction builds over `build_s` and turns the force by atan μ.
    fn slide(mu: f64, build_s: f64, direction: TravelDirection, noise_rad: f64) -> SlidingOnset {
        let mut onset = SlidingOnset::new();
        let normal = Vector2::new(0.0, 1.0);
        for _ in 0..5 {
            onset.update(input(normal * 5.4, 0.0), direction, PERIOD_S);
        }
        let sign = match direction {
            TravelDirection::CounterClockwise => 1.0,
            TravelDirection::Clockwise => -1.0,
        };
        for i in 1..=40 {
            let built = (i as f64 * PERIOD_S / build_s).min(1.0);
            let dither = if i % 2 == 0 { noise_rad } else { -noise_rad };
            let angle = sign * mu.atan() * built + dither;
            let force = Vector2::new(-angle.sin(), angle.cos()) * 5.4;
            onset.update(input(force, 0.009), direction, PERIOD_S);
        }
        onset
    }

    #[test]
    fn the_turn_from_rest_to_a_steady_slide_is_atan_mu() {
        for direction in [
            TravelDirection::CounterClockwise,
            TravelDirection::Clockwise,
        ] {
            for mu in [0.1, 0.3, 0.6] {
                // Friction at once: the steady window holds atan μ exactly.
                let read = slide(mu, PERIOD_S, direction, 0.0).mu().expect("read");
                assert!((read - mu).abs() < 1e-12, "{direction:?} {mu}: {read}");
                // Friction building over 0.1 s: a slow build (5.7° at μ = 0.1) may hold
                // within the window's 2° before it is whole, so the reading is within 2°.
                let read = slide(mu, 0.1, direction, 0.0).mu().expect("read");
                let off = (read.atan() - mu.atan()).abs();
                assert!(off <= ONSET_STEADY_SPREAD_RAD, "{direction:?} {mu}: {read}");
            }
        }
    }

    #[test]
    fn quantisation_noise_averages_out_of_the_reading() {
        // ±0.8° of alternating noise on the direction: the window's mean cancels it.
        let noise = 0.8f64.to_radians();
        let read = slide(0.3, 0.1, TravelDirection::CounterClockwise, noise)
            .mu()
            .expect("read");
        assert!((read - 0.3).abs() < 0.005, "{read}");
    }

    #[test]
    fn a_force_still_turning_is_not_read() {
        // Friction building over 0.3 s turns the force 16.7° at 56°/s, 2.8° per 50 ms: no
        // window holds within 2° until it is built.
        let mut onset = SlidingOnset::new();
        let normal = Vector2::new(0.0, 1.0);
        onset.update(
            input(normal * 5.4, 0.0),
            TravelDirection::CounterClockwise,
            PERIOD_S,
        );
        for i in 1..=25 {
            let angle = 0.3f64.atan() * (i as f64 * PERIOD_S / 0.3);
            let force = Vector2::new(-angle.sin(), angle.cos()) * 5.4;
            onset.update(
                input(force, 0.009),
                TravelDirection::CounterClockwise,
                PERIOD_S,
            );
        }
        assert_eq!(onset.mu(), None);
    }

    #[test]
    fn a_force_leaning_forward_reads_no_friction() {
        // Clockwise travel with the force turned counter-clockwise: not friction (a wall
        // curving away), so μ = 0, not a negative μ.
        let mut onset = SlidingOnset::new();
        let normal = Vector2::new(0.0, 1.0);
        onset.update(
            input(normal * 5.4, 0.0),
            TravelDirection::Clockwise,
            PERIOD_S,
        );
        let angle = 0.3f64.atan();
        let force = Vector2::new(-angle.sin(), angle.cos()) * 5.4;
        for _ in 0..10 {
            onset.update(input(force, 0.009), TravelDirection::Clockwise, PERIOD_S);
        }
        assert_eq!(onset.mu(), Some(0.0));
    }

    #[test]
    fn a_long_slide_without_a_steady_force_is_abandoned_and_a_broken_slide_restarts() {
        let mut onset = SlidingOnset::new();
        let normal = Vector2::new(0.0, 1.0);
        let direction = TravelDirection::CounterClockwise;
        onset.update(input(normal * 5.4, 0.0), direction, PERIOD_S);
        // A force swinging between 3° and 17° every period never steadies; 4 mm of it abandons the reading.
        for i in 0..40 {
            let angle = if i % 2 == 0 { 0.05 } else { 0.3 };
            let force = Vector2::new(-f64::sin(angle), f64::cos(angle)) * 5.4;
            onset.update(input(force, 0.01), direction, PERIOD_S);
        }
        assert_eq!(onset.state, State::Waiting);
        // A steady force after that is not read without a new rest.
        let angle = 0.3f64.atan();
        let force = Vector2::new(-angle.sin(), angle.cos()) * 5.4;
        for _ in 0..10 {
            onset.update(input(force, 0.009), direction, PERIOD_S);
        }
        assert_eq!(onset.mu(), None);
        // Contact lost mid-slide: back to waiting.
        onset.update(input(normal * 5.4, 0.0), direction, PERIOD_S);
        onset.update(input(force, 0.009), direction, PERIOD_S);
        onset.lose_contact();
        assert_eq!(onset.state, State::Waiting);
    }
}
