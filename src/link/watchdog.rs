//! The watchdog both sides of the link keep: how many periods of silence, and at least how
//! long on the wall clock, before a stop.

/// The default watchdog: periods without a valid command (robot side) or a fresh state
/// (controller side) before a stop.
pub const DEFAULT_WATCHDOG_PERIODS: u32 = 3;

/// The default least wall-clock time of either watchdog, s.
pub const DEFAULT_WATCHDOG_MIN_S: f64 = 0.020;

/// A side's watchdog.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Watchdog {
    /// Periods without a valid command (robot side) or a fresh state (controller side)
    /// before the stop.
    pub periods: u32,
    /// The least wall-clock time of that silence before the stop, s: at a high pace the
    /// watchdog's periods are shorter than the operating system's scheduling hiccups
    /// (several ms on a loaded machine). Default 20 ms, below the 30 ms of three 10 ms
    /// periods at real time.
    pub min_s: f64,
}
